"""Primitive solids (box, sphere, ellipsoid, cone, cylinder, torus) and closed meshes from files.

Curved primitives are tessellated so that no point of the ideal surface lies farther than the
tolerance from the mesh; the tolerance is absolute, or relative to the object's size.
"""

from __future__ import annotations

import math
from pathlib import Path

import manifold3d as mf
import numpy as np

from ..errors import FileFormatError, GeometryError, InputError
from ..limits import MAX_TRIANGLES
from .solid import DEFAULT_TOLERANCE, Solid, vector

__all__ = ["box", "sphere", "ellipsoid", "cylinder", "cone", "torus", "mesh", "circle_segments"]


# -- tessellation --------------------------------------------------------------
# Triangles one solid may have (crossview.limits.MAX_TRIANGLES): a sphere at the default
# tessellation has about 2 000, at a tessellation of 1e-6 about 1.2 million, at 1e-7 twelve
# million and gigabytes. Checked from the tessellation before anything is built.


def _check_triangles(estimate: float, name: str, tolerance: float, size: float) -> None:
    if estimate > MAX_TRIANGLES:
        raise InputError(f"{name}: a tessellation tolerance of {tolerance:.3g} ({tolerance / size:.3g} of its size) "
                         f"makes about {estimate:.3g} triangles, more than the {MAX_TRIANGLES:,} a solid may have; "
                         f"use a coarser tessellation")


def circle_segments(radius: float, tolerance: float) -> int:
    """Segments of an inscribed polygon whose sagitta stays under ``tolerance``."""
    if radius <= tolerance:
        return 8
    a = math.acos(1.0 - tolerance / radius)
    if a < 1e-15:  # a tolerance below float resolution: more segments than any limit allows
        return 1 << 60
    n = math.ceil(math.pi / a)
    return max(8, n + (-n) % 4)


def _tolerance(size: float, tolerance: float | None, relative: float | None) -> float:
    if tolerance is not None:
        if not tolerance > 0:
            raise InputError(f"tolerance: must be positive, got {tolerance!r}")
        return float(tolerance)
    rel = DEFAULT_TOLERANCE if relative is None else relative
    if not rel > 0:
        raise InputError(f"relative tolerance: must be positive, got {rel!r}")
    return rel * size


def _positive(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InputError(f"{name}: expected a number, got {value!r}")
    if not (value > 0 and math.isfinite(value)):
        raise InputError(f"{name}: must be positive and finite, got {value!r}")
    return float(value)


def _z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation taking +z to the unit vector ``axis``."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(z.dot(axis))
    if c > 1 - 1e-15:
        return np.eye(3)
    if c < -1 + 1e-15:
        return np.diag([1.0, -1.0, -1.0])
    k = np.cross(z, axis)
    s = np.linalg.norm(k)
    k /= s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * K + (1 - c) * K @ K


def _place(m: mf.Manifold, base, axis, name: str) -> Solid:
    a = vector(axis, f"{name}.axis")
    n = np.linalg.norm(a)
    if n == 0:
        raise InputError(f"{name}.axis: must not be zero")
    R = _z_to(a / n)
    return Solid(m.transform(np.hstack([R, vector(base, f"{name}.base")[:, None]])))


# -- primitives --------------------------------------------------------------
def box(center, size, *, name: str = "box") -> Solid:
    """Axis-aligned box. ``size`` (3,) full edge lengths, model units.

    Examples
    --------
    >>> import crossview as cv
    >>> cv.box([0, 0, 5], [10, 20, 10]).bounds.tolist()
    [[-5.0, -10.0, 0.0], [5.0, 10.0, 10.0]]
    """
    s = vector(size, f"{name}.size")
    if np.any(s <= 0):
        raise InputError(f"{name}.size: edge lengths must be positive, got {s.tolist()}")
    return Solid(mf.Manifold.cube(tuple(s), center=True).translate(tuple(vector(center, f"{name}.center"))))


def sphere(center, radius, *, tolerance=None, relative_tolerance=None, name: str = "sphere") -> Solid:
    """Sphere, tessellated so that no point of its surface is further than the tolerance inside.

    Examples
    --------
    >>> import math, crossview as cv
    >>> abs(cv.sphere([0, 0, 0], 10).volume / (4 / 3 * math.pi * 1000) - 1) < 1e-3  # a fine tessellation
    True
    """
    r = _positive(radius, f"{name}.radius")
    return Solid(_geodesic_sphere(r, _tolerance(2 * r, tolerance, relative_tolerance), name).translate(
        tuple(vector(center, f"{name}.center"))))


def _geodesic_sphere(r: float, tol: float, name: str = "sphere") -> mf.Manifold:
    # manifold3d's sphere refines an octahedron; its facets sit deeper than a
    # circle's chords with the same count, so measure and refine until it fits.
    n = circle_segments(r, tol)
    _check_triangles(0.5 * n * n, name, tol, 2 * r)  # n segments round: about n^2 / 2 triangles
    while True:
        s = mf.Manifold.sphere(r, n)
        v, f = Solid(s).triangles()
        e1, e2 = v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]
        nrm = np.cross(e1, e2)
        depth = r - np.abs(np.einsum("ij,ij->i", nrm, v[f[:, 0]])) / np.linalg.norm(nrm, axis=1)
        if depth.max() <= tol or n > 4096:
            return s
        n = int(n * math.sqrt(depth.max() / tol) * 1.05) + 4
        _check_triangles(0.5 * n * n, name, tol, 2 * r)


def ellipsoid(center, radii, *, tolerance=None, relative_tolerance=None, name: str = "ellipsoid") -> Solid:
    """Axis-aligned ellipsoid with semi-axes ``radii`` (3,).

    Examples
    --------
    >>> import math, crossview as cv
    >>> abs(cv.ellipsoid([0, 0, 0], [1, 2, 3]).volume / (4 / 3 * math.pi * 6) - 1) < 1e-3
    True
    """
    r = vector(radii, f"{name}.radii")
    if np.any(r <= 0):
        raise InputError(f"{name}.radii: must be positive, got {r.tolist()}")
    rmax = float(r.max())
    tol = _tolerance(2 * rmax, tolerance, relative_tolerance)
    unit = _geodesic_sphere(1.0, tol / rmax, name)
    return Solid(unit.scale(tuple(r)).translate(tuple(vector(center, f"{name}.center"))))


def _radii(value, name: str) -> np.ndarray:
    """A radius: one number (circular) or two (elliptic, along the local x and y)."""
    if isinstance(value, (list, tuple, np.ndarray)):
        r = vector(value, name, 2)
    else:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"{name}: expected a number or [rx, ry], got {value!r}")
        r = np.array([float(value)] * 2)
    if np.any(r < 0) or not np.all(np.isfinite(r)):
        raise InputError(f"{name}: must be non-negative, got {value!r}")
    return r


def cone(base, axis, height, radius_bottom, radius_top, *, tolerance=None, relative_tolerance=None,
         name: str = "cone") -> Solid:
    """Truncated cone (circular or elliptic) from ``base`` along ``axis``.

    Parameters
    ----------
    base : (3,) float, model units
        Centre of the bottom face.
    axis : (3,) float
        Direction from the bottom to the top face (normalised here).
    height : float, model units
    radius_bottom, radius_top : float or (2,) float, model units
        Radii of the end faces; a pair [rx, ry] gives an elliptic section whose
        rx lies along the local x axis (the modeling x axis for a +z axis; rotate
        the object to turn it). Either end may be 0 (an apex), not both.

    Examples
    --------
    >>> import math, crossview as cv
    >>> exact = math.pi * 10 / 3 * (5 ** 2 + 5 * 2 + 2 ** 2)  # a frustum of radii 5 and 2, height 10
    >>> abs(cv.cone([0, 0, 0], [0, 0, 1], 10, 5, 2).volume / exact - 1) < 1e-3
    True
    """
    h = _positive(height, f"{name}.height")
    rb = _radii(radius_bottom, f"{name}.radius_bottom")
    rt = _radii(radius_top, f"{name}.radius_top")
    if rb.max() == 0 and rt.max() == 0:
        raise InputError(f"{name}: radius_bottom and radius_top cannot both be zero")
    flip = rb.min() == 0  # manifold3d extrudes from a non-degenerate bottom
    lo, hi = (rt, rb) if flip else (rb, rt)
    if (lo.min() == 0) or (hi.min() == 0 and hi.max() > 0):
        raise InputError(f"{name}: an elliptic end radius must have both components positive")
    size = max(h, 2 * rb.max(), 2 * rt.max())
    tol = _tolerance(size, tolerance, relative_tolerance)
    n = circle_segments(max(rb.max(), rt.max()), tol)
    _check_triangles(4.0 * n, name, tol, size)  # sides and two caps
    section = mf.CrossSection.circle(1.0, n).scale(tuple(lo))
    m = mf.Manifold.extrude(section, h, scale_top=tuple(hi / lo))
    if flip:
        m = m.mirror((0, 0, 1)).translate((0, 0, h))
    return _place(m, base, axis, name)


def cylinder(base, axis, height, radius, *, tolerance=None, relative_tolerance=None, name: str = "cylinder") -> Solid:
    """Cylinder (circular, or elliptic with ``radius = [rx, ry]``) from ``base`` along ``axis``.

    Examples
    --------
    >>> import math, crossview as cv
    >>> abs(cv.cylinder([0, 0, 0], [0, 0, 1], 10, 5).volume / (math.pi * 25 * 10) - 1) < 1e-3
    True
    """
    r = _radii(radius, f"{name}.radius")
    if r.min() <= 0:
        raise InputError(f"{name}.radius: must be positive, got {radius!r}")
    return cone(base, axis, height, r, r, tolerance=tolerance, relative_tolerance=relative_tolerance, name=name)


def torus(center, axis, major_radius, minor_radius, *, tolerance=None, relative_tolerance=None,
          name: str = "torus") -> Solid:
    """Ring torus around ``axis`` through ``center``; ``minor_radius < major_radius``.

    Examples
    --------
    >>> import math, crossview as cv
    >>> abs(cv.torus([0, 0, 0], [0, 0, 1], 10, 2).volume / (2 * math.pi ** 2 * 10 * 4) - 1) < 2e-3
    True
    """
    R = _positive(major_radius, f"{name}.major_radius")
    r = _positive(minor_radius, f"{name}.minor_radius")
    if r >= R:
        raise InputError(f"{name}.minor_radius: must be less than major_radius ({r} >= {R})")
    tol = _tolerance(2 * (R + r), tolerance, relative_tolerance)
    # Half the budget to each direction of curvature: the two sagittas add up.
    n_minor = circle_segments(r, tol / 2)
    n_major = circle_segments(R + r, tol / 2)
    _check_triangles(2.0 * n_minor * n_major, name, tol, 2 * (R + r))
    m = mf.Manifold.revolve(mf.CrossSection.circle(r, n_minor).translate((R, 0.0)), n_major)
    return _place(m, center, axis, name)


def mesh(path, *, name: str = "mesh") -> Solid:
    """A closed triangle mesh from an STL, OBJ, PLY, OFF, glTF or GLB file (read by trimesh).

    Examples
    --------
    >>> import tempfile, os, trimesh, crossview as cv
    >>> path = os.path.join(tempfile.mkdtemp(), "cube.stl")
    >>> trimesh.creation.box([2, 2, 2]).export(path) and None
    >>> cv.mesh(path).volume
    8.0
    """
    import trimesh

    p = Path(path)
    if not p.is_file():
        raise FileFormatError(f"{p}: mesh file not found (object {name!r})")
    try:
        tm = trimesh.load(p, force="mesh", process=True)
    except Exception as exc:  # trimesh raises many unrelated types for bad files
        raise FileFormatError(f"{p}: cannot read mesh ({exc})") from None
    if not isinstance(tm, trimesh.Trimesh) or len(tm.faces) == 0:
        raise FileFormatError(f"{p}: holds no triangles")
    if len(tm.faces) > MAX_TRIANGLES:
        raise InputError(f"{p}: {len(tm.faces):,} triangles, more than the {MAX_TRIANGLES:,} a solid may have")
    return from_triangles(tm.vertices, tm.faces, name=str(p))


def from_triangles(vertices, faces, *, name: str = "mesh") -> Solid:
    """A solid from a closed triangle mesh's arrays ((V, 3) float, (F, 3) int); errors name
    ``name`` (a file, a model)."""
    import trimesh

    tm = trimesh.Trimesh(np.asarray(vertices, np.float64), np.asarray(faces, np.int64), process=True)
    tm.merge_vertices()
    if not tm.is_watertight:
        raise GeometryError(f"{name}: mesh is not closed (watertight), so it does not bound a solid")
    if tm.volume < 0:
        tm.invert()
    m = mf.Manifold(mf.Mesh64(np.ascontiguousarray(tm.vertices, np.float64),
                              np.ascontiguousarray(tm.faces, np.uint64)))
    if m.status() != mf.Error.NoError:
        raise GeometryError(f"{name}: not a manifold solid ({m.status().name})")
    return Solid(m)
