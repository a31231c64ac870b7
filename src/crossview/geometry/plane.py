"""A plane with its own 2-D coordinate system."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = ["Plane"]


def _default_u(normal: np.ndarray) -> np.ndarray:
    # The modeling axis least aligned with the normal, projected onto the plane:
    # for normal +z this gives u = +x, v = +y.
    axis = np.eye(3)[int(np.argmin(np.abs(normal)))]
    u = axis - axis.dot(normal) * normal
    return u / np.linalg.norm(u)


@dataclass(frozen=True, eq=False)
class Plane:
    """The plane through ``origin`` with unit ``normal``, and its 2-D frame.

    Parameters
    ----------
    origin : (3,) float64, model units
        A point of the plane; (0, 0) of the plane's 2-D coordinates.
    normal : (3,) float64
        Normal direction (normalised here). The plane is ``dot(normal, X - origin) = 0``.
    u : (3,) float64, optional
        First in-plane axis. Default: the modeling axis least aligned with the
        normal, projected onto the plane (for a +z normal, u = +x, v = +y).

    Notes
    -----
    ``v = normal x u``, so (u, v, normal) is right-handed and a curve that is
    counter-clockwise in (u, v) is counter-clockwise seen from +normal.

    Examples
    --------
    >>> import crossview as cv
    >>> p = cv.Plane([0, 0, 30], [0, 0, 1])
    >>> p.to_3d([[1.0, 2.0]]).tolist()  # plane coordinates (u, v) to the modeling frame
    [[1.0, 2.0, 30.0]]
    """

    origin: np.ndarray
    normal: np.ndarray
    u: np.ndarray = None

    def __post_init__(self):
        o = np.asarray(self.origin, dtype=float).reshape(-1)
        n = np.asarray(self.normal, dtype=float).reshape(-1)
        if o.shape != (3,) or n.shape != (3,) or not (np.all(np.isfinite(o)) and np.all(np.isfinite(n))):
            raise InputError(f"plane: origin and normal must be 3 finite numbers, got {o.tolist()}, {n.tolist()}")
        nn = np.linalg.norm(n)
        if nn == 0:
            raise InputError("plane normal: must not be zero")
        n = n / nn
        if self.u is None:
            u = _default_u(n)
        else:
            u = np.asarray(self.u, dtype=float).reshape(-1)
            u = u - u.dot(n) * n
            if u.shape != (3,) or np.linalg.norm(u) < 1e-12:
                raise InputError(f"plane u: must be a 3-vector not parallel to the normal, got {self.u!r}")
            u = u / np.linalg.norm(u)
        v = np.cross(n, u)
        uv = np.stack([u, v])  # (2, 3): rows u, v
        for a in (o, n, u, v, uv):
            a.setflags(write=False)
        object.__setattr__(self, "origin", o)
        object.__setattr__(self, "normal", n)
        object.__setattr__(self, "u", u)
        object.__setattr__(self, "_v", v)
        object.__setattr__(self, "_uv", uv)

    @property
    def v(self) -> np.ndarray:
        """(3,) float64: second in-plane axis, normal x u."""
        return self._v

    @property
    def uv(self) -> np.ndarray:
        """(2, 3) float64, read-only: the rows u and v (plane coordinates are ``(X - origin) @ uv.T``)."""
        return self._uv

    @property
    def frame(self) -> np.ndarray:
        """(3, 3) float64 rotation whose columns are u, v, normal."""
        return np.column_stack([self.u, self._v, self.normal])

    @property
    def offset(self) -> float:
        """The offset D of the plane's equation ``dot(normal, X) + D = 0``."""
        return -float(self.normal.dot(self.origin))

    def signed_distance(self, points) -> np.ndarray:
        """(..., 3) points to (...,) signed distances along the normal."""
        return (np.asarray(points, float) - self.origin) @ self.normal

    def to_2d(self, points) -> np.ndarray:
        """(..., 3) model points to (..., 2) plane coordinates (projection onto the plane)."""
        return (np.asarray(points, float) - self.origin) @ self._uv.T

    def to_3d(self, points2d) -> np.ndarray:
        """(..., 2) plane coordinates to (..., 3) model points."""
        return self.origin + np.asarray(points2d, float) @ self._uv

    def __repr__(self):
        return f"Plane(origin={self.origin.tolist()}, normal={self.normal.tolist()})"
