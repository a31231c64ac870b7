"""Cross-section curves from range images, computed in the device frame."""

from .curves import END_REASONS, Curve, Sections
from .extract import extract_sections
from .planes import GuidePlanes, ParallelPlanes, PlaneFamily, RadialPlanes

__all__ = ["END_REASONS", "Curve", "Sections", "extract_sections", "GuidePlanes", "ParallelPlanes",
           "PlaneFamily", "RadialPlanes"]
