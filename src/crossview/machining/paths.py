"""Z-level toolpaths from a model: roughing by contour-parallel clearing, finishing by
waterlines; the part's sections (exact slices of the model's mesh, manifold3d) offset by the
tool's shape (shapely buffers), so that a ball or bull tool touches the surface, never cuts it.

Coordinates: the model's frame, z up (the tool comes from +z); a move is (code, x, y, z, i, j)
with code 0 rapid, 1 feed, 2 clockwise arc, 3 counter-clockwise arc (RS-274's G0-G3), i, j
the arc's centre relative to its start.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import shapely

from ..errors import InputError
from ..solids import Solid, box
from .regions import QUAD_SEGS as _QUAD_SEGS, Regions as _Regions
from .setup import Setup, machine_frame, part_solid
from .tools import Tool

__all__ = ["Stock", "Toolpath", "toolpaths", "part_of"]

_CLEARANCE = 2.0  # above the stock's top, model units: where rapids end and feeds begin
#: A face is flat where the part's section at its height and the one this much above differ
#: by an area (facing cuts down to the face and no deeper than this into a slope).
_FACE_EPS = 1e-3
#: Scallop height a ball or bull mill's facing rings may leave between them, model units.
_FACE_SCALLOP = 0.05


class Stock(NamedTuple):
    lo: np.ndarray  # (3,)
    hi: np.ndarray  # (3,)


class Toolpath(NamedTuple):
    moves: np.ndarray  # (M, 6): code, x, y, z, i, j
    kinds: list  # per move: "rapid", "plunge", "rough", "finish", "lead"
    tool: Tool
    stock: Stock
    safe_z: float
    summary: dict
    undercuts: list  # (height, area) where material hides under an overhang
    unseen: list  # per open plane (allow_gaps): plane, gaps, gap_length (model units), stock_area (mm^2: kept)
    setup: "Setup"  # the machine frame: rotation and scale from the model's


def part_of(model, cavity: bool = False, stock: Stock | None = None, up: str = "+z", flip: bool = False,
            scale: float = 1.0, allow_gaps: bool = False) -> Solid:
    """The solid the tool must not cut, in the machine frame (:func:`machine_frame`): the
    model's (a complete model's watertight mesh; with ``allow_gaps``, its open planes filled
    with what no view saw empty), or for a cavity the stock block less the part."""
    part, _ = part_solid(model, machine_frame(model, up, flip, scale), allow_gaps)
    if cavity:
        if stock is None:
            raise InputError("cavity: needs the stock block")
        return box((stock.lo + stock.hi) / 2, stock.hi - stock.lo) - part
    return part


def _stock(spec, part: Solid, cavity: bool) -> Stock:
    lo, hi = part.bounds
    if spec is None or spec == "auto":
        # a cavity: the part sunk into the block, its top at the block's top face (the parting
        # plane), 10 mm of block around and under it
        if cavity:
            return Stock(lo - [10.0, 10.0, 10.0], hi + [10.0, 10.0, 0.0])
        return Stock(lo - [2.0, 2.0, 0.0], hi + [2.0, 2.0, 1.0])
    if isinstance(spec, Stock):
        return spec
    s = str(spec)
    if not s.startswith("box:"):
        raise InputError(f"--stock: {spec!r}: expected auto or box:X,Y,Z (the block's size, centred on the part, "
                         f"its bottom at the part's)")
    try:
        size = np.array([float(v) for v in s[4:].split(",")])
    except ValueError:
        raise InputError(f"--stock: {spec!r}: the sizes must be numbers") from None
    if size.shape != (3,) or np.any(size <= 0):
        raise InputError(f"--stock: {spec!r}: expected three positive sizes X,Y,Z")
    c = (lo + hi) / 2
    if cavity:  # (its top at the part's top: the parting plane)
        st = Stock(np.array([c[0] - size[0] / 2, c[1] - size[1] / 2, hi[2] - size[2]]),
                   np.array([c[0] + size[0] / 2, c[1] + size[1] / 2, hi[2]]))
    else:
        st = Stock(np.array([c[0] - size[0] / 2, c[1] - size[1] / 2, lo[2]]),
                   np.array([c[0] + size[0] / 2, c[1] + size[1] / 2, lo[2] + size[2]]))
    if np.any(st.lo > lo + 1e-9) or np.any(st.hi < hi - 1e-9):
        raise InputError(f"--stock: {spec!r}: the block does not hold the part ({np.ptp([lo, hi], axis=0).round(3).tolist()})")
    return st


def _rings(geom, holes_too: bool = True, climb: bool = True):
    """Boundary rings of a polygonal geometry, each (N, 2) closed (first = last), oriented for
    climb milling with a clockwise spindle: outer rings clockwise, holes counter-clockwise
    (the region outside a region's outer ring on the tool's left); reversed for conventional
    milling."""
    out = []
    for p in shapely.get_parts(geom):
        if p.is_empty or p.geom_type != "Polygon":
            continue
        p = shapely.geometry.polygon.orient(p, sign=-1.0 if climb else 1.0)
        out.append(np.asarray(p.exterior.coords))
        if holes_too:
            out.extend(np.asarray(r.coords) for r in p.interiors)
    return [r for r in out if len(r) >= 4]


class _Writer:
    def __init__(self, safe_z, top_z):
        self.moves, self.kinds = [], []
        self.safe_z, self.top_z = safe_z, top_z
        self.at = None

    def add(self, code, x, y, z, kind, i=0.0, j=0.0):
        self.moves.append((code, x, y, z, i, j))
        self.kinds.append(kind)
        self.at = (x, y, z)

    def travel_to(self, x, y, z):
        """Retract, rapid over, rapid down to just above the stock, feed down to z: no rapid
        ever ends in or passes through stock."""
        if self.at is not None and self.at[2] < self.safe_z:
            self.add(0, self.at[0], self.at[1], self.safe_z, "rapid")
        self.add(0, x, y, self.safe_z, "rapid")
        self.add(0, x, y, self.top_z, "rapid")
        self.add(1, x, y, z, "plunge")

    def polyline(self, P, z, kind):
        for x, y in P:
            self.add(1, float(x), float(y), z, kind)


def _ramp_loop(w: _Writer, ring, z_from, z, angle_deg=3.0, kind="rough"):
    """Cut a closed ring at depth z, entering by a ramp down along the ring from z_from (the
    level above, already cut) at ``angle_deg``, and finishing the ramp's stretch at depth."""
    seg = np.linalg.norm(np.diff(ring, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = cum[-1]
    ramp = min((z_from - z) / math.tan(math.radians(angle_deg)), total)
    w.travel_to(float(ring[0, 0]), float(ring[0, 1]), z_from)
    for k in range(1, len(ring)):
        zz = z if ramp <= 0 else max(z, z_from - (z_from - z) * min(cum[k] / ramp, 1.0))
        w.add(1, float(ring[k, 0]), float(ring[k, 1]), zz, kind)
    # the ramped stretch once more at full depth
    for k in range(1, len(ring)):
        if cum[k - 1] >= ramp:
            break
        w.add(1, float(ring[k, 0]), float(ring[k, 1]), z, kind)


def _lead_arc(p0, t, n, r, entering):
    """A quarter circle of radius r tangent to the loop at p0 (tangent t, n the side away from
    the part): (start or end point, centre, code 2/3)."""
    c = p0 + r * n
    rel = p0 - c
    ccw = (-rel[1] * t[0] + rel[0] * t[1]) > 0  # moving along t at p0 turns counter-clockwise about c
    ang = math.pi / 2 * (1 if ccw else -1)
    rot = (lambda a: np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]))
    other = c + (rot(-ang) if entering else rot(ang)) @ rel
    return other, c, 3 if ccw else 2


def _finish_loop(w: _Writer, ring, z, forbidden, lead_r):
    """A waterline loop with tangent arc lead-in and lead-out where they stay clear of the part."""
    P = ring[:-1]
    p0 = P[0]
    t = P[1] - p0
    t = t / np.linalg.norm(t)
    n = np.array([-t[1], t[0]])
    # the side away from the part: where the forbidden region is not
    probe = shapely.points(p0 + 0.5 * lead_r * n)
    if shapely.contains(forbidden, probe):
        n = -n
    ok = lead_r > 0
    if ok:
        s, c, code = _lead_arc(p0, t, n, lead_r, entering=True)
        e, ce, code_e = _lead_arc(p0, t, n, lead_r, entering=False)
        arc_pts = [c + lead_r * np.array([math.cos(a), math.sin(a)]) for a in np.linspace(0, 2 * math.pi, 48)]
        ok = not shapely.intersects(forbidden.buffer(-1e-6), shapely.LineString(arc_pts))
    if ok:
        w.travel_to(float(s[0]), float(s[1]), z)
        w.add(code, float(p0[0]), float(p0[1]), z, "lead", float(c[0] - s[0]), float(c[1] - s[1]))
    else:
        w.travel_to(float(p0[0]), float(p0[1]), z)
    w.polyline(ring[1:], z, "finish")
    if ok:
        w.add(code_e, float(e[0]), float(e[1]), z, "lead", float(ce[0] - p0[0]), float(ce[1] - p0[1]))


def toolpaths(model, tool: Tool, stock="auto", step_down: float = 0.5, stepover: float = 0.4,
              allowance: float = 0.3, finish: bool = True, cavity: bool = False, flip: bool = False,
              up: str = "+z", scale: float = 1.0, allow_gaps: bool = False, climb: bool = True,
              feeds=None) -> Toolpath:
    """Roughing and finishing toolpaths for a 3-axis mill from +z.

    Parameters
    ----------
    model : CrossSectionModel
        Complete (a model with gaps is refused: ModelIncompleteError names the planes).
    tool : Tool
    stock : "auto", "box:X,Y,Z" or Stock
        The raw block (auto: the part's box grown by 2 mm around and 1 mm on top).
    step_down : float, units
        Depth of each roughing level.
    stepover : float
        Roughing stepover, as a fraction of the tool's diameter (at most 0.9: wider is
        full-width slotting).
    allowance : float, units
        Material left on the part by roughing, for the finish.
    finish : bool
        Add waterlines at the model's planes (z families) or every step-down.
    cavity : bool
        Cut the part's shape as a pocket into the stock (a mould).
    flip : bool
        The second setup: the part turned upside down (180 degrees about x), machined from the
        new +z.
    up : {"+x", "-x", "+y", "-y", "+z", "-z"}
        The model's axis that faces the spindle (the machine's +z).
    scale : float
        The machined part's size over the model's; the model's ``units`` are converted to
        millimetres first (m, cm, mm, in; a model without units is taken as mm).
    allow_gaps : bool
        Machine a model with gaps: on each open plane, what no view has seen empty is kept as
        stock (``Toolpath.unseen`` lists those planes).
    climb : bool
        Climb milling with a clockwise spindle (M3): each finishing pass with the part on the
        tool's right; False reverses every ring (conventional milling).
    feeds : dict, optional
        ``cut``, ``plunge`` (mm / min), ``rapid``, ``spindle`` (rpm).

    Returns
    -------
    Toolpath
        Moves in the machine frame, millimetres (``Toolpath.setup``: the rotation and scale
        from the model's frame).

    Examples
    --------
    >>> import crossview as cv
    >>> from crossview.machining import Tool, gcode_text
    >>> eyes = [cv.Sensor(f"v{k}", cv.SphericalDevice(96, 96, (-15, 15), (-15, 15)),
    ...                   cv.Pose(cv.look_at_rotation(p, [0, 0, 5], [0, 0, 1]), p))
    ...         for k, p in enumerate([[120, 40, 60], [-120, -40, 60], [40, -120, 60], [-40, 120, 60]])]
    >>> model = cv.CrossSectionModel(cv.parse_planes("z:0.5:9.5:1"))
    >>> for v in cv.Scene([("part", cv.box([0, 0, 5], [30, 20, 10]))], eyes).scan():
    ...     _ = model.update(v)
    >>> tp = cv.toolpaths(model, Tool("flat", 6), step_down=2.5, stepover=0.5)
    >>> float(tp.stock.hi[2]), tp.summary["tool"]  # 1 mm of stock above the top plane
    (10.5, 'flat 6')
    >>> gcode_text(tp).splitlines()[0].startswith("(")
    True
    """
    for k, v, lo in (("step_down", step_down, 0), ("allowance", allowance, -1)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > lo):
            raise InputError(f"{k}: must be a {'positive' if lo == 0 else 'non-negative'} number, got {v!r}")
    if not (isinstance(stepover, (int, float)) and 0 < stepover <= 0.9):
        raise InputError(f"stepover: a fraction of the tool's diameter in (0, 0.9], got {stepover!r} (wider is "
                         f"full-width slotting)")
    if step_down > tool.flute_length:
        raise InputError(f"step_down: {step_down:g} is deeper than the tool's flute length {tool.flute_length:g}")
    feeds = {"cut": 600.0, "plunge": 150.0, "rapid": 3000.0, "spindle": 12000.0, **(feeds or {})}
    setup = machine_frame(model, up, flip, scale)
    part, unseen = part_solid(model, setup, allow_gaps)
    st = _stock(stock, part, cavity)
    solid = box((st.lo + st.hi) / 2, st.hi - st.lo) - part if cavity else part
    plo, phi = solid.bounds
    top = float(st.hi[2])
    bottom = float(plo[2]) if not cavity else float(part.bounds[0][2])
    levels = list(np.arange(top - step_down, bottom + allowance - 1e-9, -step_down))
    if not levels or levels[-1] > bottom + allowance + 1e-9:
        levels.append(bottom + allowance)
    fin_levels = _finish_levels(model, setup, bottom, float(phi[2]), step_down) if finish else []
    regions = _Regions(solid, bottom, float(phi[2]), levels + fin_levels + [z + _FACE_EPS for z in fin_levels])
    safe = top + _CLEARANCE + 5.0
    w = _Writer(safe, top + _CLEARANCE)
    outline = shapely.box(st.lo[0], st.lo[1], st.hi[0], st.hi[1]).buffer(tool.radius, quad_segs=_QUAD_SEGS)
    step = stepover * tool.diameter
    block = shapely.box(st.lo[0], st.lo[1], st.hi[0], st.hi[1])
    edge = shapely.boundary(block)
    z_prev = top
    A_prev = None
    for z in levels:
        F = regions.forbidden(z, tool, allowance)
        A = shapely.difference(outline, F)
        # Each level's region within the one above's: true of the exact offsets (more material
        # lies above a lower level), but GEOS's buffers are exact to about 0.02 mm only, and a
        # ring reaching beyond the level above's by that much cuts a sliver as tall as every
        # level above it at once.
        if A_prev is not None:
            A = shapely.intersection(A, A_prev)
        A_prev = A
        loops = []
        k = 0
        while True:
            g = A.buffer(-k * step, quad_segs=_QUAD_SEGS) if k else A
            if g.is_empty:
                break
            loops.extend(_rings(g, climb=climb))
            k += 1
            if k > 10000:
                break
        # from the stock's edge inwards: each loop meets what the one before it left, at most
        # one stepover wide
        # (signed distance to the stock's edge: loops out in the air first, then inwards)
        loops.sort(key=lambda r: float(shapely.distance(edge, shapely.LineString(r))) * (
            1 if shapely.within(shapely.LineString(r), block) else -1))
        inside = [r for r in loops if shapely.distance(shapely.LineString(r), block) < tool.radius - 1e-9]
        for r in inside:
            _ramp_loop(w, r, min(z_prev, top), z)
        z_prev = z
    # facing a ball or bull mill leaves scallops between its rings: rings close enough that they
    # stay under _FACE_SCALLOP (a flat mill's bottom leaves none)
    rc = tool.corner
    face_step = step if rc == 0 else min(step, 2 * math.sqrt(max(2 * rc * _FACE_SCALLOP - _FACE_SCALLOP ** 2, 0.0)))
    for n, z in enumerate(fin_levels):  # (from the top down)
        if n == 0:  # the top: what lies right under the highest waterline (a top cap)
            _face(w, regions, z, z, tool, outline, face_step, block, climb)
        if n + 1 < len(fin_levels):
            _face(w, regions, z, fin_levels[n + 1], tool, outline, face_step, block, climb)
        F = regions.forbidden(z, tool, 0.0)
        for r in _rings(F, climb=climb):
            if shapely.intersects(shapely.LineString(r), block):  # (a cavity's block: its outside is air)
                _finish_loop(w, r, z, F, 0.5 * tool.radius)
    if w.at is not None:
        w.add(0, w.at[0], w.at[1], safe, "rapid")
    moves = np.array(w.moves, float) if w.moves else np.zeros((0, 6))
    summary = _summary(moves, w.kinds, feeds, st, solid, tool)
    under = regions.undercuts(min_area=0.01 * tool.diameter ** 2, slack=0.02)
    return Toolpath(moves, w.kinds, tool, st, safe, {**summary, "feeds": feeds}, under, unseen, setup)


def _face(w: _Writer, regions: _Regions, z: float, z_below: float, tool: Tool, outline, step, block, climb):
    """Face what the level below leaves exposed to the tool at z: the part's material from z_below
    up with nothing at z or above it (the top of a face between two waterlines, a top cap), where a
    disc of half the tool's radius fits. With its bottom at z the tool cuts nothing lower, so
    the face keeps at most the levels' spacing; waterlines alone only outline such areas."""
    j = int(np.searchsorted(regions.H, z_below - 1e-9))
    k = int(np.searchsorted(regions.H, z + _FACE_EPS - 1e-9))
    if j >= len(regions.H):
        return
    above = regions.shadow[k] if k < len(regions.H) else shapely.MultiPolygon()
    # (everything between the two levels, not only the section at the lower: a sliver of
    # material may lie wholly between them)
    exposed = shapely.difference(regions.shadow[j], above) if not above.is_empty else regions.shadow[j]
    if exposed.is_empty or exposed.buffer(-tool.radius / 2).is_empty:
        return
    # (the tool's bottom at z cuts nothing above z + _FACE_EPS: the sections from there up forbid)
    allowed = shapely.difference(outline, regions.forbidden(z, tool, 0.0, above=z + _FACE_EPS))
    target = shapely.intersection(allowed, exposed.buffer(tool.radius, quad_segs=_QUAD_SEGS))
    n = 0
    while not target.is_empty and n < 10000:
        g = target.buffer(-n * step, quad_segs=_QUAD_SEGS) if n else target
        if g.is_empty:
            break
        for r in _rings(g, climb=climb):
            if shapely.distance(shapely.LineString(r), block) < tool.radius:
                w.travel_to(float(r[0, 0]), float(r[0, 1]), z)
                w.polyline(r[1:], z, "finish")
        n += 1


def _finish_levels(model, setup: Setup, bottom, top, step_down):
    """The waterlines' heights: the model's planes where they are level in the machine frame
    (their normal along its z), else every step-down."""
    planes = model.planes
    n = getattr(planes, "normal", None)
    if n is not None:
        n = np.asarray(n, float)
        nz = (setup.rotation @ (n / np.linalg.norm(n)))[2]
        if abs(abs(nz) - 1) < 1e-9:
            # plane k: n . p = heights[k] + n . origin (n as given); its machine height
            # scale * (R p)_z = scale * sign(nz) * (n . p) / |n|
            d = (np.asarray(planes.heights, float) + float(np.asarray(planes.origin, float) @ n)) / np.linalg.norm(n)
            hs = setup.scale * float(np.sign(nz)) * d
            return sorted((float(h) for h in hs if bottom <= h <= top), reverse=True)
    return list(np.arange(top - step_down / 2, bottom, -step_down))


def _summary(moves, kinds, feeds, st, solid, tool):
    if not len(moves):
        return {"moves": 0}
    p = moves[:, 1:4]
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    k = np.array(kinds[1:])
    rapid = float(seg[moves[1:, 0] == 0].sum())
    plunge = float(seg[k == "plunge"].sum())
    cut = float(seg[(moves[1:, 0] != 0) & (k != "plunge")].sum())
    minutes = cut / feeds["cut"] + plunge / feeds["plunge"] + rapid / feeds["rapid"]
    stock_v = float(np.prod(st.hi - st.lo))
    return {"moves": int(len(moves)), "cut_length": cut, "plunge_length": plunge, "rapid_length": rapid,
            "minutes": minutes, "stock_volume": stock_v, "part_volume": float(solid.volume),
            "material_removed": stock_v - float(solid.volume), "tool": tool.label()}
