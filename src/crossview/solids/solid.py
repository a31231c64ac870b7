"""A solid: a closed, oriented triangle mesh held by manifold3d, with its exact properties.

manifold3d does the Boolean operations and the exact slices. The mesh *is* the ground truth:
a solid's volume, area and sections are those of its tessellation, and the tessellation is
fine enough (1e-4 of the object's size by default) that it differs from the ideal shape by
less than that.
"""

from __future__ import annotations

import manifold3d as mf
import numpy as np
import shapely

from ..errors import GeometryError, InputError
from ..geometry import Plane

__all__ = ["Solid", "DEFAULT_TOLERANCE", "vector"]

#: Default tessellation tolerance, relative to an object's largest dimension.
DEFAULT_TOLERANCE = 1e-4


class Solid:
    """A closed solid (a manifold3d ``Manifold``) with exact properties.

    Solids are immutable: transforms and Boolean operations return new solids.
    Lengths are in the scene's units.

    Examples
    --------
    >>> import crossview as cv
    >>> block = cv.box([0, 0, 0], [10, 20, 30])
    >>> block.volume, block.section(cv.Plane([0, 0, 0], [0, 0, 1])).area
    (6000.0, 200.0)
    """

    __slots__ = ("_m", "_tri")

    def __init__(self, manifold: mf.Manifold):
        if manifold.status() != mf.Error.NoError:
            raise GeometryError(f"solid: manifold3d reports {manifold.status().name}")
        self._m = manifold
        self._tri = None

    @property
    def manifold(self) -> mf.Manifold:
        return self._m

    # -- exact properties ---------------------------------------------------
    @property
    def volume(self) -> float:
        """Enclosed volume, units^3."""
        return float(self._m.volume())

    @property
    def surface_area(self) -> float:
        """Boundary area, units^2."""
        return float(self._m.surface_area())

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) float64: min corner, max corner. NaN for an empty solid."""
        if self._m.is_empty():
            return np.full((2, 3), np.nan)
        return np.asarray(self._m.bounding_box(), float).reshape(2, 3)

    @property
    def is_empty(self) -> bool:
        return bool(self._m.is_empty())

    @property
    def num_triangles(self) -> int:
        return int(self._m.num_tri())

    def triangles(self) -> tuple[np.ndarray, np.ndarray]:
        """The tessellation: vertices (V, 3) float64 and faces (F, 3) int64, outward CCW (read-only)."""
        if self._tri is None:
            m = self._m.to_mesh64()
            v = np.ascontiguousarray(np.asarray(m.vert_properties, float)[:, :3])
            f = np.ascontiguousarray(np.asarray(m.tri_verts, np.int64))
            v.setflags(write=False)
            f.setflags(write=False)
            self._tri = (v, f)
        return self._tri

    def to_trimesh(self):
        import trimesh

        v, f = self.triangles()
        return trimesh.Trimesh(v, f, process=False)

    def section(self, plane: Plane) -> shapely.MultiPolygon:
        """The exact cross-section on ``plane``, in the plane's 2-D coordinates.

        Returns
        -------
        shapely.MultiPolygon
            Polygons with holes in (u, v) plane coordinates, model units; empty
            where the plane misses the solid.

        Notes
        -----
        manifold3d slices with the closed lower half-space: a plane containing a
        face that bounds the solid from below includes that face, one
        containing a face that bounds it from above gives nothing there.
        """
        F = plane.frame
        M = np.hstack([F.T, (-F.T @ plane.origin)[:, None]])
        cs = self._m.transform(M).slice(0.0)
        polys = []
        for part in cs.decompose():
            rings = [np.asarray(r, float) for r in part.to_polygons()]
            if not rings:
                continue
            areas = [_ring_area(r) for r in rings]
            k = int(np.argmax(areas))
            holes = [r for i, r in enumerate(rings) if i != k]
            polys.append(shapely.Polygon(rings[k], holes))
        return shapely.MultiPolygon(polys)

    def slab(self, normal, low: float, high: float) -> "Solid":
        """The part of the solid with ``low <= dot(unit normal, X) <= high`` (manifold3d trims)."""
        n = vector(normal, "normal")
        length = np.linalg.norm(n)
        if length == 0 or not low <= high:
            raise InputError(f"slab: needs a non-zero normal and low <= high, got {normal!r}, {low!r}, {high!r}")
        n = n / length
        m = self._m.trim_by_plane(tuple(n), float(low)).trim_by_plane(tuple(-n), -float(high))
        return Solid(m)

    # -- transforms -------------------------------------------------------
    def transformed(self, matrix) -> "Solid":
        """Apply a (4, 4) or (3, 4) affine matrix (rigid motion and/or scaling)."""
        M = np.asarray(matrix, float)
        if M.shape == (4, 4):
            M = M[:3]
        if M.shape != (3, 4) or not np.all(np.isfinite(M)):
            raise InputError(f"transform: expected a finite 3x4 or 4x4 matrix, got shape {M.shape}")
        if abs(np.linalg.det(M[:, :3])) < 1e-300:
            raise InputError("transform: the matrix is singular")
        return Solid(self._m.transform(M))

    def translated(self, offset) -> "Solid":
        return Solid(self._m.translate(tuple(float(x) for x in offset)))

    def rotated(self, rotation) -> "Solid":
        """Rotate about the origin by a (3, 3) rotation matrix."""
        return self.transformed(np.hstack([np.asarray(rotation, float), np.zeros((3, 1))]))

    def scaled(self, factor) -> "Solid":
        f = np.broadcast_to(np.asarray(factor, float), (3,))
        if np.any(f <= 0) or not np.all(np.isfinite(f)):
            raise InputError(f"scale: factors must be positive and finite, got {f.tolist()}")
        return Solid(self._m.scale(tuple(f)))

    # -- Boolean operators (crossview.solids.union and the others for many operands) --
    def __or__(self, other: "Solid") -> "Solid":
        return Solid(mf.Manifold.batch_boolean([self._m, _operand(other, "|")._m], mf.OpType.Add))

    def __sub__(self, other: "Solid") -> "Solid":
        return Solid(mf.Manifold.batch_boolean([self._m, _operand(other, "-")._m], mf.OpType.Subtract))

    def __and__(self, other: "Solid") -> "Solid":
        return Solid(mf.Manifold.batch_boolean([self._m, _operand(other, "&")._m], mf.OpType.Intersect))

    def __repr__(self):
        return f"<Solid {self.num_triangles} triangles, volume {self.volume:.6g}>"


def _ring_area(r: np.ndarray) -> float:
    x, y = r[:, 0], r[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _operand(other, op: str) -> "Solid":
    if not isinstance(other, Solid):
        raise InputError(f"solid {op} ...: the other operand must be a Solid, got {type(other).__name__}")
    return other


def vector(value, name: str, n: int = 3) -> np.ndarray:
    """``value`` as (n,) finite float64, or an InputError naming ``name``."""
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected {n} numbers, got {value!r}") from None
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise InputError(f"{name}: expected {n} finite numbers, got {value!r}")
    return v
