"""Displays: intensity pictures and floating-horizon renderings of range images."""

from ._draw import INK
from .deviation import deviation_picture
from .horizon import floating_horizon
from .intensity import NO_RETURN_COLOUR, intensity_figure, intensity_image
from .model_view import model_picture, view_axes
from .plane_view import plane_picture

__all__ = ["deviation_picture", "floating_horizon", "intensity_image", "intensity_figure", "model_picture", "plane_picture", "view_axes",
           "NO_RETURN_COLOUR", "INK", "save_png"]


def save_png(array, path) -> None:
    """Write a uint8 (H, W) or (H, W, 3) picture as PNG (Pillow), whole or not at all."""
    from PIL import Image

    from .._files import atomic_write

    picture = Image.fromarray(array)
    atomic_write(path, lambda fh: picture.save(fh, format="PNG"))
