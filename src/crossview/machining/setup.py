"""The part as the machine sees it: the model's solid in millimetres, turned so that the chosen
side faces the spindle (+z), and, for a model with gaps, its unseen material kept as stock.

The machine frame: the model frame rotated so that ``up`` becomes +z (and turned over about x
for the second setup), scaled from the model's units to millimetres times ``scale``. Nothing
is translated: the G-code's coordinates are the model's, turned and scaled.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import NamedTuple

import numpy as np
import shapely
import shapely.ops

from ..errors import InputError, ModelIncompleteError
from ..model.unseen import unseen_region
from ..solids import from_triangles

__all__ = ["Setup", "machine_frame", "part_solid", "UP_AXES"]

#: Millimetres per model unit, by the model's ``units`` (a model without units is taken as mm).
_MM = {None: 1.0, "mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4, "inch": 25.4, "um": 1e-3}
UP_AXES = ("+x", "-x", "+y", "-y", "+z", "-z")
#: Sampling of the unseen region on an open plane, machine millimetres.
_UNSEEN_CELL = 0.5


class Setup(NamedTuple):
    rotation: np.ndarray  # (3, 3): model frame to machine frame (before scaling)
    scale: float  # machine mm per model unit
    up: str
    flip: bool


def machine_frame(model, up: str = "+z", flip: bool = False, scale: float = 1.0) -> Setup:
    """The rotation and scale from the model's frame to the machine's (docs/machining.md)."""
    if up not in UP_AXES:
        raise InputError(f"up: {up!r}: expected one of {', '.join(UP_AXES)}")
    if not (isinstance(scale, (int, float)) and np.isfinite(scale) and scale > 0):
        raise InputError(f"scale: must be a positive number, got {scale!r}")
    units = getattr(model, "units", None)
    if units not in _MM:
        raise InputError(f"machine: the model's units {units!r} are not known (known: "
                         f"{', '.join(k for k in _MM if k)})")
    axis = "xyz".index(up[1])
    sign = 1.0 if up[0] == "+" else -1.0
    # a proper rotation taking the up axis to +z: a cyclic permutation of the axes, and for a
    # minus side a half turn about the new x
    perm = [(axis + 1) % 3, (axis + 2) % 3, axis]
    R = np.zeros((3, 3))
    for row, col in enumerate(perm):
        R[row, col] = 1.0
    if sign < 0:
        R = np.diag([1.0, -1.0, -1.0]) @ R
    if flip:
        R = np.diag([1.0, -1.0, -1.0]) @ R
    return Setup(R, float(_MM[units] * scale), up, bool(flip))


def part_solid(model, setup: Setup, allow_gaps: bool = False, stock_margin: float = 2.0):
    """(solid in the machine frame, unseen report): the model's watertight mesh; with gaps,
    refused, or with ``allow_gaps`` each open plane's contours replaced by the region no view
    has seen empty there (within the measured box grown by ``stock_margin`` mm), kept as
    stock."""
    unseen = []
    if model.complete:
        mesh = model.to_mesh()
    else:
        open_planes = [k for k in range(len(model.planes)) if not model.plane_closed(k)]
        if not allow_gaps:
            shown = ", ".join(str(k) for k in open_planes[:20]) + (" ..." if len(open_planes) > 20 else "")
            raise ModelIncompleteError(f"machine: the model has gaps on {len(open_planes)} planes ({shown}); "
                                       f"unseen material cannot be machined safely (--allow-gaps leaves it "
                                       f"as stock)")
        filled, unseen = _filled(model, open_planes, stock_margin / setup.scale, _UNSEEN_CELL / setup.scale)
        from ..model.mesh import contours_to_mesh

        mesh = contours_to_mesh(filled)
        for u in unseen:
            u["stock_area"] *= setup.scale ** 2
    M = np.hstack([setup.scale * setup.rotation, np.zeros((3, 1))])
    part = from_triangles(mesh.vertices, mesh.faces, name="the model").transformed(M)
    return part, unseen


def _filled(model, open_planes, margin, cell):
    """A stand-in for the model in which every open plane holds closed loops around all the
    material it may have: what no view saw empty, with the measured loops."""
    from ..sections.planes import ParallelPlanes

    if not isinstance(model.planes, ParallelPlanes):
        raise InputError("machine --allow-gaps: needs a parallel plane family")
    loops = {k: [c.points2d for c in model[k] if c.closed] for k in range(len(model.planes))}
    # the box of everything measured, on every plane (the planes of a parallel family share
    # their u and v axes, so a point's plane coordinates are the same on each)
    allp = np.vstack([c.points2d for j in range(len(model.planes)) for c in model[j]])
    box = np.array([allp.min(axis=0) - margin, allp.max(axis=0) + margin])
    report = []
    for k in open_planes:
        if not len(model[k]):
            raise ModelIncompleteError(f"machine --allow-gaps: plane {k} holds no contour at all; the model "
                                       f"says nothing about the material there")
        region = unseen_region(model, k, box, cell)
        measured = _loops_region(loops[k])
        keep = shapely.intersection(shapely.union(region, measured), shapely.box(*box.ravel()))
        # closed by a cell (the cells' corners that touch diagonally: the mesh's loops must not
        # touch one another) and rid of the grid's collinear vertices
        keep = keep.buffer(cell, quad_segs=4).buffer(-cell, quad_segs=4).simplify(cell / 10)
        keep = _one_loop(keep, cell)
        loops[k] = [np.asarray(shapely.geometry.polygon.orient(keep, sign=1.0).exterior.coords)[:-1]]
        gaps = model.gaps(k)
        report.append({"plane": int(k), "gaps": len(gaps), "gap_length": float(sum(g.length for g in gaps)),
                       "stock_area": float(keep.area)})
    curves = {k: [SimpleNamespace(closed=True, points2d=np.asarray(r, float)) for r in rs] for k, rs in loops.items()}
    return _Stand(model.planes, curves), report


def _one_loop(region, cell):
    """One polygon without holes holding ``region``: its holes filled and its islands joined
    to the largest part by corridors two cells wide. More stock is kept, never less; and
    the mesh's tiling meets one loop on the plane, whatever its neighbours hold (islands of
    unseen space beside the part tile badly against them)."""
    parts = sorted((p for p in shapely.get_parts(region) if p.geom_type == "Polygon" and p.area > cell * cell),
                   key=lambda p: -p.area)
    if not parts:
        raise ModelIncompleteError("machine --allow-gaps: an open plane's unseen region is empty")
    main = shapely.Polygon(parts[0].exterior)
    for p in parts[1:]:
        p = shapely.Polygon(p.exterior)
        if shapely.within(p, main):
            continue
        a, b = shapely.ops.nearest_points(main, p)
        corridor = shapely.LineString([a, b]).buffer(cell, quad_segs=2)
        main = shapely.union_all([main, p, corridor])
        main = shapely.Polygon(max(shapely.get_parts(main), key=lambda q: q.area).exterior)
    # a ring that touches itself (GEOS's offsets may pinch) shares a vertex the mesh cannot
    # tell apart: grown a hair, the pinch closes (into a hole, filled) or opens
    main = main.buffer(cell / 20, quad_segs=2)
    main = shapely.Polygon(max(shapely.get_parts(main), key=lambda q: q.area).exterior)
    return shapely.remove_repeated_points(main.simplify(cell / 20), cell / 100)


def _loops_region(loops):
    """The material the closed loops bound (even-odd: a loop inside another is a hole), made
    valid (a measured loop may touch itself)."""
    region = shapely.Polygon()
    for p in loops:
        if len(p) >= 3:
            region = shapely.symmetric_difference(region, shapely.make_valid(shapely.Polygon(p)))
    return region


class _Stand:
    """The little of a model that :func:`~crossview.model.mesh.contours_to_mesh` reads."""

    complete = True

    def __init__(self, planes, curves):
        self.planes = planes
        self._curves = curves

    def __len__(self):
        return len(self.planes)

    def __getitem__(self, k):
        return self._curves[int(k)]

    def plane_closed(self, k):
        return True

    @property
    def closed_planes(self):
        return len(self.planes)
