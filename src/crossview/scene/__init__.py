"""Scenes: solids, Boolean operations, scene files."""

from . import solids
from .solids import (Solid, box, cone, cylinder, difference, ellipsoid, intersection, mesh, sphere, torus,
                     union)
from .scene import Scene, load_scene

__all__ = ["solids", "Solid", "box", "cone", "cylinder", "difference", "ellipsoid", "intersection", "mesh",
           "sphere", "torus", "union", "Scene", "load_scene"]
