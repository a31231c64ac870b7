"""Fusion beyond one machine: the per-scan extraction as a map, the per-plane fusion as a
reduce by blocks of planes, on Dask distributed (docs/distributed.md)."""

from .fusion import fuse_distributed, plane_blocks

__all__ = ["fuse_distributed", "plane_blocks"]
