"""Readers of real scanners' range data: each gives RangeImages on the file's own grid."""

from .ply import read_conf, read_ply_grid

__all__ = ["read_conf", "read_ply_grid"]
