"""Readers of real scanners' range data: each gives RangeImages on the file's own grid."""

from .depth import read_depth
from .e57 import read_e57, write_e57
from .ply import read_conf, read_ply_grid

__all__ = ["read_conf", "read_depth", "read_e57", "read_ply_grid", "write_e57"]
