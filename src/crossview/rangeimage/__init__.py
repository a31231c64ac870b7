"""Range images: the value type and its files."""

from .image import RangeImage
from .io import load_view, save_view, write_ply_grid, write_png16

__all__ = ["RangeImage", "load_view", "save_view", "write_ply_grid", "write_png16"]
