"""Solids: primitives, meshes from files, Boolean operations and exact properties (manifold3d)."""

from .booleans import difference, intersection, union
from .primitives import box, circle_segments, cone, cylinder, ellipsoid, from_triangles, mesh, sphere, torus
from .solid import DEFAULT_TOLERANCE, Solid

__all__ = ["Solid", "DEFAULT_TOLERANCE", "box", "sphere", "ellipsoid", "cylinder", "cone", "torus", "mesh",
           "union", "difference", "intersection", "circle_segments", "from_triangles"]
