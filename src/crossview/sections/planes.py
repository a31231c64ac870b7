"""Cross-section plane families in the modeling frame.

A family is an ordered sequence of :class:`~crossview.geometry.Plane` values,
each with its own 2-D frame (origin, u, v). Three kinds:

- :class:`ParallelPlanes`: planes normal to a straight guide line;
- :class:`GuidePlanes`: planes perpendicular to a guide curve, one every
  arc-length step, each bounded to a radius around its guide point;
- :class:`RadialPlanes`: planes through an axis (the turntable case).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..geometry import Plane
from ..limits import MAX_PLANES

__all__ = ["PlaneFamily", "ParallelPlanes", "GuidePlanes", "RadialPlanes", "PlaneList", "as_family", "check_plane_count"]


def _vec3(value, name):
    try:
        v = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected 3 numbers, got {value!r}") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise InputError(f"{name}: expected 3 finite numbers, got {value!r}")
    return v


class PlaneFamily:
    """Base of plane families: a sequence of planes, with an optional bound per plane."""

    kind = ""

    def __len__(self) -> int:
        return len(self.planes)

    def __getitem__(self, k) -> Plane:
        return self.planes[k]

    def __iter__(self):
        return iter(self.planes)

    @property
    def bounds(self):
        """(K,) float64 radius around each plane's origin beyond which curves are cut, or None."""
        return None

    @functools.cached_property
    def _frames(self):
        """Every plane's (u, v) stacked (K, 2, 3), origins (K, 3), and whether all share (u, v)."""
        uv = np.array([np.vstack([p.u, p.v]) for p in self.planes], np.float64).reshape(-1, 2, 3)
        origins = np.array([p.origin for p in self.planes], np.float64).reshape(-1, 3)
        for a in (uv, origins):
            a.setflags(write=False)
        return uv, origins, bool(len(uv) and np.all(uv == uv[0]))

    def frames(self) -> tuple:
        """(uv (K, 2, 3), origins (K, 3)) float64, model units, read-only: every plane's
        in-plane axes (rows u, v; plane coordinates are ``(X - origin) @ uv[k].T``) and origin,
        made once per family."""
        uv, origins, _ = self._frames
        return uv, origins

    def to_3d(self, plane, points2d) -> np.ndarray:
        """Plane.to_3d for many points at once, each on its own plane.

        plane : (N,) int, the plane of each point; points2d : (N, 2) float64, plane coordinates.
        Returns (N, 3) float64, modeling frame.
        """
        uv, origins, shared = self._frames
        q = np.asarray(points2d, float)
        if shared:  # a parallel family: one pair of axes for all
            return q @ uv[0] + origins[plane]
        return np.einsum("ni,nij->nj", q, uv[plane]) + origins[plane]

    def to_2d_all(self, point) -> np.ndarray:
        """(K, 2) float64: the (3,) ``point``'s coordinates in every plane's (u, v), plane k's
        as ``self[k].to_2d(point)``. An in-plane vector from the point to a point with plane
        coordinates q on plane k is ``q - to_2d_all(point)[k]``."""
        uv, origins, _ = self._frames
        return np.einsum("kij,kj->ki", uv, np.asarray(point, float).reshape(1, 3) - origins)

    def to_dict(self) -> dict:
        raise NotImplementedError


@dataclass(frozen=True, eq=False)
class ParallelPlanes(PlaneFamily):
    """Parallel planes along a straight guide line.

    Parameters
    ----------
    normal : (3,) float
        Direction of the guide line (normalised here).
    heights : (K,) float, model units
        Plane k is the set of points p with ``dot(normal, p - origin) = heights[k]``
        (with the normal as given: a non-unit normal scales the distances);
        distinct, in any order.
    origin : (3,) float, model units

    Notes
    -----
    Plane k's 2-D frame has its origin at the foot of ``origin`` on the plane;
    its u axis is the modeling axis least aligned with the normal, projected
    (normal +z: u = +x, v = +y). Heights need not be sorted or evenly spaced.

    Examples
    --------
    >>> import crossview as cv
    >>> planes = cv.ParallelPlanes.from_range([0, 0, 1], 0.0, 10.0, 2.5)
    >>> planes.heights.tolist(), planes[1].origin.tolist()
    ([0.0, 2.5, 5.0, 7.5, 10.0], [0.0, 0.0, 2.5])
    """

    normal: np.ndarray
    heights: np.ndarray
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    kind = "parallel"

    def __post_init__(self):
        n = _vec3(self.normal, "normal")
        length = np.linalg.norm(n)
        if length == 0:
            raise InputError("normal: must not be zero")
        try:
            h = np.asarray(self.heights, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise InputError(f"heights: expected numbers, got {self.heights!r}") from None
        if h.size == 0 or not np.all(np.isfinite(h)):
            raise InputError("heights: expected at least one finite height")
        if len(np.unique(h)) != len(h):
            dup = h[np.flatnonzero(np.diff(np.sort(h)) == 0)[0]]
            raise InputError(f"heights: {dup!r} is given twice (each plane once)")
        o = _vec3(self.origin, "origin")
        unit = n / length
        dist = h / length
        planes = tuple(Plane(o + d * unit, unit) for d in dist)
        for a in (unit, dist, o):
            a.setflags(write=False)
        object.__setattr__(self, "normal", unit)
        object.__setattr__(self, "heights", dist)
        object.__setattr__(self, "origin", o)
        object.__setattr__(self, "planes", planes)

    @classmethod
    def from_range(cls, normal, start: float, stop: float, step: float, origin=(0.0, 0.0, 0.0), *,
                   max_planes: int | None = MAX_PLANES):
        """Heights start, start + step, ... up to stop (included when it falls on the step);
        more than ``max_planes`` of them (None: any number) are refused before any is made."""
        for k, v in (("start", start), ("stop", stop), ("step", step)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"{k}: expected a finite number, got {v!r}")
        if step <= 0:
            raise InputError(f"step: must be positive, got {step!r}")
        if stop < start:
            raise InputError(f"stop: must not be below start ({stop!r} < {start!r})")
        count = int(math.floor((stop - start) / step + 1e-9)) + 1
        check_plane_count(count, max_planes, f"{start:g} to {stop:g} every {step:g}")
        return cls(normal, start + step * np.arange(count), origin)

    def to_dict(self) -> dict:
        return {"family": self.kind, "normal": self.normal.tolist(), "origin": self.origin.tolist(),
                "heights": self.heights.tolist()}


@dataclass(frozen=True, eq=False)
class RadialPlanes(PlaneFamily):
    """Planes through an axis, at given angles about it.

    Parameters
    ----------
    axis_point : (3,) float, model units
        A point of the axis; each plane's 2-D origin.
    axis : (3,) float
        Axis direction (normalised). Each plane's v axis.
    angles : (K,) float, degrees
        Angle of each plane about the axis, from ``reference``, right-handed.
        A plane at angle a is the same as at a + 180: use [0, 180).
    reference : (3,) float, optional
        Direction of angle 0 (projected perpendicular to the axis); default:
        the modeling axis least aligned with ``axis``.

    Notes
    -----
    Plane k contains the axis and the radial direction
    ``r_k = cos(a_k) e0 + sin(a_k) (axis x e0)``; its frame is u = r_k, v = axis,
    normal = r_k x axis.

    Examples
    --------
    >>> import crossview as cv
    >>> planes = cv.RadialPlanes.evenly([0, 0, 0], [0, 0, 1], 4)  # four half-planes about z
    >>> len(planes)
    4
    """

    axis_point: np.ndarray
    axis: np.ndarray
    angles: np.ndarray
    reference: np.ndarray | None = None
    kind = "radial"

    def __post_init__(self):
        p = _vec3(self.axis_point, "axis_point")
        a = _vec3(self.axis, "axis")
        if np.linalg.norm(a) == 0:
            raise InputError("axis: must not be zero")
        a = a / np.linalg.norm(a)
        ang = np.asarray(self.angles, dtype=float).reshape(-1)
        if ang.size == 0 or not np.all(np.isfinite(ang)):
            raise InputError("angles: expected at least one finite angle (degrees)")
        ref = np.eye(3)[int(np.argmin(np.abs(a)))] if self.reference is None else _vec3(self.reference, "reference")
        e0 = ref - ref.dot(a) * a
        if np.linalg.norm(e0) < 1e-9:
            raise InputError("reference: must not be parallel to the axis")
        e0 /= np.linalg.norm(e0)
        e1 = np.cross(a, e0)
        planes = []
        for t in np.radians(ang):
            r = math.cos(t) * e0 + math.sin(t) * e1
            planes.append(Plane(p, np.cross(r, a), u=r))
        object.__setattr__(self, "axis_point", p)
        object.__setattr__(self, "axis", a)
        object.__setattr__(self, "angles", ang)
        object.__setattr__(self, "reference", e0)
        object.__setattr__(self, "planes", tuple(planes))

    @classmethod
    def evenly(cls, axis_point, axis, count: int, reference=None, *, max_planes: int | None = MAX_PLANES):
        """``count`` planes evenly spread over 180 degrees."""
        if isinstance(count, bool) or not isinstance(count, int) or count <= 0:
            raise InputError(f"count: must be a positive integer, got {count!r}")
        check_plane_count(count, max_planes, "count")
        return cls(axis_point, axis, np.arange(count) * 180.0 / count, reference)

    def to_dict(self) -> dict:
        return {"family": self.kind, "axis_point": self.axis_point.tolist(), "axis": self.axis.tolist(),
                "angles": self.angles.tolist(), "reference": self.reference.tolist()}


@dataclass(frozen=True, eq=False)
class GuidePlanes(PlaneFamily):
    """Planes perpendicular to a guide curve, one every arc-length step.

    Parameters
    ----------
    points : (M, 3) float, model units
        The guide curve's vertices (a polyline), or its control points when
        ``spline`` is True (an interpolating cubic spline through them).
    step : float, model units
        Arc length between planes; the first plane is at the curve's start.
    radius : float, model units
        Each plane is bounded to this distance from its guide point: curve
        points further away are cut off (ending with reason "bound").
    spline : bool
    start : float, model units
        Arc length of the first plane (default 0).

    Notes
    -----
    Plane k's origin is the guide point at arc length ``start + k * step``,
    its normal the curve's tangent there. Its u axis is carried along the
    curve by parallel transport (a rotation-minimising frame) from the
    modeling axis least aligned with the first tangent, so u does not twist.

    Examples
    --------
    >>> import numpy as np, crossview as cv
    >>> guide = np.array([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0]])  # a straight guide along x
    >>> planes = cv.GuidePlanes(guide, step=25.0, radius=10.0)
    >>> len(planes), planes[1].normal.tolist(), planes[1].origin.tolist()
    (5, [1.0, 0.0, 0.0], [25.0, 0.0, 0.0])
    """

    points: np.ndarray
    step: float
    radius: float
    spline: bool = False
    start: float = 0.0
    #: More planes than this are refused before any is made (None: any number).
    max_planes: int | None = field(default=MAX_PLANES, compare=False, repr=False)
    kind = "guide"

    def __post_init__(self):
        try:
            P = np.asarray(self.points, dtype=float)
        except (TypeError, ValueError):
            raise InputError("points: expected an (M, 3) array of numbers") from None
        if P.ndim != 2 or P.shape[1] != 3 or len(P) < 2 or not np.all(np.isfinite(P)):
            raise InputError(f"points: expected at least two finite 3-D points, got shape {P.shape}")
        for k in ("step", "radius"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0 and math.isfinite(v)):
                raise InputError(f"{k}: must be a positive number, got {v!r}")
        seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
        if np.any(seg == 0):
            raise InputError("points: consecutive guide points must differ")
        origins, tangents = (_sample_spline if self.spline else _sample_polyline)(P, float(self.step), float(self.start),
                                                                                  self.max_planes)
        if len(origins) == 0:
            raise InputError(f"start: {self.start!r} lies beyond the guide curve's length")
        planes = []
        u = None
        for o, t in zip(origins, tangents):
            if u is None:
                axis = np.eye(3)[int(np.argmin(np.abs(t)))]
                u = axis - axis.dot(t) * t
            else:
                u = u - u.dot(t) * t  # parallel transport: project the previous u
                if np.linalg.norm(u) < 1e-9:
                    axis = np.eye(3)[int(np.argmin(np.abs(t)))]
                    u = axis - axis.dot(t) * t
            u = u / np.linalg.norm(u)
            planes.append(Plane(o, t, u=u))
        P.setflags(write=False)
        object.__setattr__(self, "points", P)
        object.__setattr__(self, "planes", tuple(planes))

    @property
    def bounds(self):
        return np.full(len(self.planes), float(self.radius))

    def to_dict(self) -> dict:
        return {"family": self.kind, "points": self.points.tolist(), "step": self.step, "radius": self.radius,
                "spline": self.spline, "start": self.start}


def check_plane_count(count: int, max_planes: int | None, what: str) -> None:
    """Refuse a family of more than ``max_planes`` planes (None: no limit) before making it."""
    if max_planes is not None and count > max_planes:
        raise InputError(f"{what}: {count:,} planes, more than the {max_planes:,} allowed "
                         f"(crossview.limits.MAX_PLANES; the command line's --max-planes raises it)")


def _sample_count(start, length, step, max_planes):
    if length >= start:
        check_plane_count(int(math.floor((length - start) / step + 1e-9)) + 1, max_planes, f"step {step:g}")


def _sample_polyline(P, step, start, max_planes=MAX_PLANES):
    seg = np.diff(P, axis=0)
    length = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(length)])
    _sample_count(start, cum[-1], step, max_planes)
    s = np.arange(start, cum[-1] + 1e-9 * cum[-1], step)
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    f = (s - cum[k]) / length[k]
    origins = P[k] + f[:, None] * seg[k]
    tangents = seg[k] / length[k][:, None]
    return origins, tangents


def _sample_spline(P, step, start, max_planes=MAX_PLANES):
    from scipy.interpolate import CubicSpline

    # Parametrise by chord length, then resample by true arc length.
    t = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    cs = CubicSpline(t, P, axis=0)
    fine = np.linspace(0, t[-1], max(200, 50 * len(P)))
    dense = cs(fine)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
    _sample_count(start, arc[-1], step, max_planes)
    s = np.arange(start, arc[-1] + 1e-9 * arc[-1], step)
    param = np.interp(s, arc, fine)
    origins = cs(param)
    d = cs(param, 1)
    tangents = d / np.linalg.norm(d, axis=1, keepdims=True)
    return origins, tangents


def as_family(planes) -> "PlaneFamily":
    """A plane family from a family, one :class:`~crossview.geometry.Plane` or a sequence of them."""
    if isinstance(planes, PlaneFamily):
        return planes
    if isinstance(planes, Plane):
        planes = [planes]
    try:
        items = list(planes)
    except TypeError:
        raise InputError(f"planes: expected a plane family or planes, got {type(planes).__name__}") from None
    if not items or not all(isinstance(p, Plane) for p in items):
        raise InputError("planes: expected a plane family, a Plane, or a non-empty sequence of Planes")
    return PlaneList(tuple(items))


class PlaneList(PlaneFamily):
    """Planes given one by one: a family with no structure of its own (no bounds, no one pass)."""

    kind = "planes"

    def __init__(self, planes):
        self.planes = planes

    def to_dict(self):
        return {"family": "planes", "planes": [{"origin": p.origin.tolist(), "normal": p.normal.tolist(),
                                                "u": p.u.tolist()} for p in self.planes]}
