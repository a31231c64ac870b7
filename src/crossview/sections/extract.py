"""Cross-section curves from one range image, found in the device frame.

The range data stay in their 2-D array; each plane becomes a field over the
same pixels and the curve runs where the object's samples cross it, at
sub-pixel precision. Only the solved curve points are transformed to the
modeling frame. See ../shared/notes/device-frame-math.md and
docs/sections.md for the algebra.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from .._workers import worker
from ..errors import InputError
from ..rangeimage import RangeImage
from . import _pixels, _tracing
from .result import Sections
from .table import CurveTable
from .ends import EndReason
from .planes import ParallelPlanes, PlaneFamily, as_family
from ..sensors.devices import DeviceModel, GridDevice

__all__ = ["extract_sections", "DEFAULT_MAX_INCIDENCE"]

#: Neighbouring samples farther apart than ``r * dtheta / cos(max_incidence)`` lie on
#: different surfaces (a jump edge). Degrees; a sensor model's default (measured grids: 75).
DEFAULT_MAX_INCIDENCE = DeviceModel.max_incidence
#: Tile edge (pixels) for restricting non-parallel planes to the pixels near them.
_TILE = 16
#: Samples within this fraction of their range (8 float32 ulps) of a plane count as on it.
_EPS_REL = 8.0 * float(np.finfo(np.float32).eps)


class _Geometry(NamedTuple):
    """A device's beams as the kernels read them (cached per device)."""

    ang_h: np.ndarray  #: (H, W - 1) float32 angle between row neighbours' beams (a grid's: robust)
    ang_v: np.ndarray  #: (H - 1, W) float32 angle between column neighbours' beams
    axes: np.ndarray  #: (TH, TW, 3) float64 each tile of cells' cone axis
    halfsin: np.ndarray  #: (TH, TW) float64 sine of half its cone's angle
    soa: tuple  #: the beams' x, y and z, each (H, W) float32 (kept apart so kernels vectorise)
    handedness: int  #: +1 or -1 (see _handedness)


class _Context(NamedTuple):
    """One view's extraction: its ranges, its device's geometry and the jump rule."""

    ranges: np.ndarray  #: (H, W) float32; NaN = no return
    geometry: _Geometry
    sec_max: float  #: 1 / cos(max_incidence)
    slack: float  #: jump slack, view units
    blocked: np.ndarray  #: (H, W) bool jump-edge pixels given by the caller, or (1, 1) for none


class _Active(NamedTuple):
    """find_active_cells' output: the usable cells a plane's levels cross, row-major."""

    rows: np.ndarray
    cols: np.ndarray
    k0: np.ndarray  #: first level crossing each cell
    count: np.ndarray  #: levels crossing it
    kinds: np.ndarray  #: -1 a full cell, else its missing corner (0..3 = a..d)
    row_start: np.ndarray  #: (H,) where each row's cells start


class _Traced(NamedTuple):
    """The tracing's curves as one table: points with offsets, per curve its level (or plane),
    closed flag and end reasons (EndReason codes)."""

    pts: np.ndarray  #: (P, 3) float64 device points
    pix: np.ndarray  #: (P, 2) float64 sub-pixel (row, col)
    rng: np.ndarray  #: (P,) float64 ranges
    offsets: np.ndarray  #: (C + 1,) int64
    level: np.ndarray  #: (C,) int64 level (sorted) or plane index
    closed: np.ndarray  #: (C,) bool
    reasons: np.ndarray  #: (C, 2) int8


def extract_sections(view: RangeImage, planes, *, max_incidence: float | None = None,
                     jump_slack: float | None = None, jump_edges=None) -> Sections:
    """Curve sections of one range image on every plane of a family.

    Parameters
    ----------
    view : RangeImage
        Ranges (H, W) float32 in ``view.units``; NaN = no return.
    planes : ParallelPlanes, GuidePlanes, RadialPlanes, Plane or sequence of Plane
        The cross-section planes, in the modeling frame.
    max_incidence : float, degrees, optional
        Steepest surface accepted between neighbouring samples: two neighbours
        farther apart in 3-D than ``r * dtheta / cos(max_incidence) +
        jump_slack`` are across a jump edge, and no curve joins them
        (``dtheta``: their beams' angle, for a measured grid the grid's local
        step). Default: the device's ``max_incidence`` (85 for sensor models,
        75 for measured grids; docs/sections.md says why).
    jump_slack : float, view units, optional
        Allowance for range noise in the jump test. Default: 4.25 times the
        noise sigma the view records (0 for a noise-free view).
    jump_edges : (H, W) bool, optional
        Pixels known to lie on jump edges (e.g. :func:`jump_edge_map`); no
        curve passes through a cell touching one.

    Returns
    -------
    Sections
        ``sections[k]`` is plane k's list of :class:`Curve` (modeling-frame
        points, plane coordinates, closed flag, end reasons).

    Notes
    -----
    - A sample is above plane k when its signed height exceeds the plane's by
      more than a few float32 ulps of range; a sample on the plane counts as
      below. A plane containing a face of the object thus gives the section
      just above that face, everywhere alike.
    - Curves never cross a cell with a missing sample or a jump edge: they end
      there, with end reason "missing" or "jump"; at the image border,
      "border"; at a guide plane's radius, "bound".
    - Orientation: material to the left, seen from the plane's +normal. It
      follows from the image's handedness alone: every surface a sensor sees
      faces it, so one sign per view orients every curve (no guessing from
      closed loops).
    - Cost: for a parallel family one pass over the pixels plus the output;
      for other families, per plane, only the tiles of pixels whose points
      can lie near it.

    Examples
    --------
    >>> import numpy as np, crossview as cv
    >>> view = cv.RangeImage.from_depth(np.full((16, 16), 100.0), 20, 20, 7.5, 7.5)  # a wall 100 units ahead
    >>> sections = cv.extract_sections(view, cv.parse_planes("x:0:0:1"))
    >>> pts = sections[0][0].points  # the wall's line on the plane x = 0
    >>> bool(np.allclose(pts[:, 0], 0.0) and np.allclose(pts[:, 2], 100.0))
    True
    """
    if not isinstance(view, RangeImage):
        raise InputError(f"view: expected a RangeImage, got {type(view).__name__}")
    family = as_family(planes)
    if max_incidence is None:
        max_incidence = view.device.max_incidence
    if not (isinstance(max_incidence, (int, float)) and 0 < max_incidence < 90):
        raise InputError(f"max_incidence: must lie strictly between 0 and 90 degrees, got {max_incidence!r}")
    if jump_slack is None:
        jump_slack = _noise_slack(view)
    elif not (jump_slack >= 0 and math.isfinite(jump_slack)):
        raise InputError(f"jump_slack: must be a non-negative number, got {jump_slack!r}")
    blocked = np.zeros((1, 1), np.bool_)
    if jump_edges is not None:
        blocked = np.ascontiguousarray(jump_edges, dtype=np.bool_)
        if blocked.shape != view.shape:
            raise InputError(f"jump_edges: shape {blocked.shape} differs from the view's {view.shape}")
    H, W = view.shape
    if H < 2 or W < 2:
        raise InputError(f"view: needs at least 2 x 2 pixels, got {H} x {W}")
    geo = _device_geometry(view.device)
    r = view.ranges
    sec_max = 1.0 / math.cos(math.radians(max_incidence))
    R, t = view.pose.rotation, view.pose.translation
    ctx = _Context(r, geo, sec_max, float(jump_slack), blocked)
    if isinstance(family, ParallelPlanes):
        raw = _parallel(ctx, family, R, t)
    else:
        raw = _general(ctx, family, R, t)
    return _assemble(view, family, raw, R, t, -geo.handedness)


def _noise_slack(view: RangeImage) -> float:
    n = view.noise
    if n is None:
        return 0.0
    r = float(np.nanmax(view.ranges)) if view.valid.any() else 0.0
    sigma = n.sigma + n.sigma_proportional * r + n.sigma_incidence * math.tan(math.radians(80.0))
    return 4.25 * sigma + n.quantization


@lru_cache(maxsize=8)
def _device_geometry(device):
    """Beams, neighbour angles and tile cones of a device model (cached: they never change)."""
    ang_h, ang_v = device.neighbour_angles()
    if isinstance(device, GridDevice):
        ang_h, ang_v = _robust_steps(ang_h, 1), _robust_steps(ang_v, 0)
    H, W = device.shape
    TH, TW = -(-(H - 1) // _TILE), -(-(W - 1) // _TILE)  # tiles of cells: a tile's pixels and one more
    cone_axes, angles = device.beam_cones(_TILE, overlap=1)
    axes = np.ascontiguousarray(cone_axes[:TH, :TW])
    halfsin = np.sin(angles[:TH, :TW] / 2) * (1 + 1e-9) + 1e-12
    soa = tuple(device.components_f32())
    for a in (ang_h, ang_v, axes, halfsin, *soa):
        a.setflags(write=False)
    return _Geometry(ang_h, ang_v, axes, halfsin, soa, _handedness(device))


#: Half-width (pixels) of the medians that estimate a measured grid's beam steps.
_STEP_HALF = 3


def _robust_steps(ang: np.ndarray, axis: int) -> np.ndarray:
    """A measured grid's angles between neighbouring beams, as its sampling gives them.

    ``ang`` (H, W - 1) or (H - 1, W) float32, radians: the angles between the points'
    directions of neighbours along ``axis`` (1: along rows, 0: along columns).

    A grid's beams are its points' directions from one viewpoint, and for many scanners that
    viewpoint is estimated (a Cyberware head translates; an E57 scan may be resampled). At a
    depth step the two points' directions then differ by more than the beams do, and the
    step's own size would widen the test meant to catch it. The sampling varies slowly over
    the grid, so the median of the valid steps in a 7 x 7 window stands for the beams' step
    there; a jump is one edge among many. The window's median is taken as a median along the
    edges' own direction (where a depth step is one edge of seven), then across.
    """
    a = np.ascontiguousarray(ang, np.float32)
    if not np.isfinite(a).any():
        return ang
    a = _pixels.median_along(a, _STEP_HALF, axis)
    return _pixels.median_along(a, _STEP_HALF, 1 - axis)


#: Cells of a grid above which its handedness is read on a subsample of about this many.
_HANDED_MAX = 1 << 14


def _handedness(device) -> int:
    """+1 when (d(beam)/d(col) x d(beam)/d(row)) . beam > 0 over the grid (x right, y down, z ahead), else -1.

    The marching-squares tables leave the "above" side on the left in image
    coordinates. On a surface seen from the front, that side maps to the
    material side of the plane's section one way for a right-handed image
    layout and the other way for a mirrored one (a reversed scan direction, a
    grid stored bottom row first), the same for every curve of the view.
    """
    # (a large grid's sign read on every k-th row and column: the median of sixteen thousand
    # cross products is theirs; a 4 Mpx scanner's first scan spent 0.9 s here on every cell, 0.37 s
    # on a million, and a 348 x 473 measured Buddha scan 25 ms on every cell against 2 ms now)
    H, W = device.shape
    k = max(1, int(math.ceil(math.sqrt(H * W / _HANDED_MAX))))
    r0, r1, c0, c1 = np.arange(0, H - 1, k), np.arange(1, H, k), np.arange(0, W - 1, k), np.arange(1, W, k)
    d0 = device.directions_at(r0, c0)  # (d[:-1:k, :-1:k], d[:-1:k, 1::k] and d[1::k, :-1:k])
    s = np.einsum("ijk,ijk->ij", np.cross(device.directions_at(r0, c1) - d0, device.directions_at(r1, c0) - d0), d0)
    s = s[np.isfinite(s)]
    if s.size == 0:
        return 1
    return 1 if np.median(s) > 0 else -1


def _levels_lut(levels: np.ndarray):
    """Bins no wider than the smallest gap between distinct levels: each holds at most one level,
    so the kernel's look-up plus one comparison finds the first level at or above a value
    (ParallelPlanes refuses equal heights).
    """
    lo, hi = float(levels[0]), float(levels[-1])
    span = hi - lo
    if span <= 0:
        return np.zeros(1, np.int64), lo, 1.0
    gaps = np.diff(levels)
    gaps = gaps[gaps > 0]
    w = float(gaps.min())
    nbins = int(span / w) + 2
    if nbins > 1 << 22:
        raise InputError(f"planes: heights too close together for their span ({w:.3g} apart over {span:.3g})")
    edges = lo + w * np.arange(nbins)
    return np.searchsorted(levels, edges, side="left").astype(np.int64), lo, w


def _trace(ctx: _Context, n_dev, c0, levels, tile_mask, tile, band) -> _Traced:
    r, geo, sec_max, slack, blocked = ctx
    ang_h, ang_v, soa = geo.ang_h, geo.ang_v, geo.soa
    H, W = r.shape
    step = _uniform_step(levels)
    if step is None:
        lut, lut_lo, lut_w = _levels_lut(levels)
        levels_ext = np.append(levels, np.inf)
    def cells(mask, size, rows):
        """band on the tiles of ``mask``, then the active cells among cell rows ``rows``."""
        if step is not None:
            _pixels.band_field_uniform(r, *soa, n_dev, c0, float(levels[0]), 1.0 / step, len(levels), _EPS_REL,
                                       mask, size, band)
        else:
            _pixels.band_field(r, *soa, n_dev, c0, levels_ext, lut, lut_lo, lut_w, _EPS_REL, mask, size, band)
        return _Active(*_pixels.find_active_cells(band, r, *soa, ang_h, ang_v, sec_max, slack, blocked,
                                                  _pixels.candidate_indices(band, mask, size, rows[0], rows[1])))

    if tile_mask.size == 1 and H * W >= _HALVES_MIN and H >= 64:
        # A large image in one pass: its upper and lower halves on two threads (each writes its
        # own rows of band and flags, and the one row both write gets the same values).
        half = (H + 1) // 2
        upper_tiles = np.zeros((2, -(-W // half)), np.bool_)
        upper_tiles[0] = True
        upper = worker("trace").submit(cells, upper_tiles, half, (0, half))
        lower = cells(~upper_tiles, half, (half, H - 1))
        active = _join_active(upper.result(), lower)
    else:
        active = cells(tile_mask, tile, (0, H - 1))
    counts = active.count
    starts = np.zeros(len(counts) + 1, np.int64)
    np.cumsum(counts, out=starts[1:])
    visited = np.zeros(2 * int(starts[-1]), np.bool_)

    def trace(k_lo, k_hi) -> _Traced:
        return _Traced(*_tracing.trace_curves(band, r, *soa, n_dev, c0, _EPS_REL, ang_h, ang_v, sec_max, slack,
                                              blocked, levels, *active, starts, visited, k_lo, k_hi))

    split = _level_split(active.k0, counts, len(levels))
    if split is None:
        return trace(0, len(levels))
    # Curves never leave their level: two threads trace the lower and the upper levels (the
    # kernel releases the GIL). Each plane's curves come out in the same order as from one pass.
    lower = worker("trace").submit(trace, 0, split)
    upper = trace(split, len(levels))
    return _join_traces(lower.result(), upper)


#: Images with fewer pixels are prepared on one thread.
_HALVES_MIN = 1 << 18
#: Below this many crossing entries one thread traces them all (a thread costs ~0.1 ms).
_SPLIT_MIN = 20000


def _level_split(k0s, counts, n_levels):
    """The level splitting a trace's entries in two halves, or None when it is not worth it."""
    total = int(counts.sum())
    if n_levels < 2 or total < _SPLIT_MIN:
        return None
    # entries per level: each cell spans levels k0 .. k0 + count - 1 (starts minus stops, summed)
    per_level = np.bincount(k0s, minlength=n_levels + 1) - np.bincount(k0s + counts, minlength=n_levels + 1)
    cum = np.cumsum(np.cumsum(per_level)[:n_levels])
    split = int(np.searchsorted(cum, total // 2)) + 1
    return split if 0 < split < n_levels else None


def _join_active(a: _Active, b: _Active) -> _Active:
    """The active cells of the upper cell rows ``a`` and the lower ``b`` as one (row_start
    counts the cells in the rows above each row)."""
    return _Active(*(np.concatenate([x, y]) for x, y in zip(a[:5], b[:5])), a.row_start + b.row_start)


def _join_traces(*parts: _Traced) -> _Traced:
    """One trace from several (each one's curves after the one before's)."""
    base = np.cumsum([0] + [len(p.pts) for p in parts[:-1]])
    offsets = np.concatenate([parts[0].offsets[:1]] + [p.offsets[1:] + b for p, b in zip(parts, base)])
    return _Traced(*(np.concatenate([getattr(p, f) for p in parts]) for f in ("pts", "pix", "rng")), offsets,
                   *(np.concatenate([getattr(p, f) for p in parts]) for f in ("level", "closed", "reasons")))


def _uniform_step(levels: np.ndarray):
    """The spacing of evenly spaced levels (to 1e-9 of it), 1.0 for a single level, else None."""
    if len(levels) == 1:
        return 1.0
    d = np.diff(levels)
    step = float(d.mean())
    if step > 0 and np.all(np.abs(d - step) <= 1e-9 * step):
        return step
    return None


def _parallel(ctx: _Context, family: ParallelPlanes, R, t) -> _Traced:
    """All planes in one pass: they are level sets of one height image s = N . (X - t)."""
    r = ctx.ranges
    N = family.normal
    n_dev = R.T @ N
    # Plane k: N . X = N . origin + h_k, i.e. s = N . (origin - t) + h_k.
    raw_levels = family.heights + float(N @ (family.origin - t))
    order = np.argsort(raw_levels, kind="stable")
    levels = np.ascontiguousarray(raw_levels[order])
    band = np.empty(r.shape, np.int32)
    out = _trace(ctx, n_dev, 0.0, levels, np.ones((1, 1), np.bool_), max(r.shape), band)
    return out._replace(level=order[out.level])  # sorted levels back to plane indices


#: Tiles a side of the blocks a general family's plane tests before their tiles.
_GROUP = 8


def _general(ctx: _Context, family: PlaneFamily, R, t) -> _Traced:
    """Plane by plane, each over the tiles of pixels whose points can lie near it."""
    r, axes, halfsin = ctx.ranges, ctx.geometry.axes, ctx.geometry.halfsin
    TH, TW = halfsin.shape
    centres = np.zeros((TH, TW, 3))
    radii = np.empty((TH, TW))
    _pixels.tile_spheres(r, axes, halfsin, _TILE, centres, radii)
    band = np.full(r.shape, -1, np.int32)
    zero = np.zeros(1)
    top = float(np.nanmax(r)) if np.isfinite(r).any() else 1.0
    parts = []
    mask = np.empty((TH, TW), np.bool_)  # (each plane's tiles in turn)
    g_centres, g_radii = _pixels.group_spheres(centres, radii, _GROUP)
    for k, plane in enumerate(family):
        n_dev = R.T @ plane.normal
        d = float(plane.normal @ (t - plane.origin))  # the plane is n . x + d = 0 in the device frame
        if not _pixels.tiles_near(centres, radii, g_centres, g_radii, _GROUP, n_dev, d, _EPS_REL * top, mask):
            continue
        out = _trace(ctx, n_dev, d, zero, mask, _TILE, band)
        _pixels.clear_tiles(mask, _TILE, band)
        if len(out.level):
            parts.append(out._replace(level=np.full(len(out.level), k, np.int64)))  # the plane's index
    if not parts:
        return _Traced(np.empty((0, 3)), np.empty((0, 2)), np.empty(0), np.zeros(1, np.int64),
                       np.empty(0, np.int64), np.empty(0, bool), np.empty((0, 2), np.int8))
    return _join_traces(*parts)


def _assemble(view, family, raw: _Traced, R, t, sign) -> Sections:
    """Curves in the modeling frame; ``sign`` -1 reverses every traced curve (see _handedness)."""
    pts, pix, rng, offsets, plane_of, closed, reasons = raw
    # Only the curve points ever reach the modeling frame. They lie on their planes to
    # within the tie band (a few ulps of range); projecting them makes that exact.
    sizes = np.diff(offsets)
    flip = sign < 0  # every curve reversed: its points, and its two ends
    offsets = np.asarray(offsets, np.int64)
    uvs, origins = family.frames()
    P, Q = _tracing.to_plane_frames(np.ascontiguousarray(pts, np.float64), np.ascontiguousarray(R, np.float64),
                                    np.asarray(t, np.float64), uvs, origins, np.asarray(plane_of, np.int64), offsets,
                                    flip)
    keep = sizes >= 2
    two = np.flatnonzero(sizes == 2)  # a plane that only touches a sample (a tie at a corner): no curve
    keep[two[np.all(pix[offsets[two]] == pix[offsets[two] + 1], axis=1)]] = False
    ends = np.asarray(reasons, np.int8).reshape(-1, 2)
    if flip:  # the tracing's own arrays, reversed where they are
        _tracing.reverse_curves(pix, offsets)
        _tracing.reverse_curves(rng[:, None], offsets)  # (a view: reversed in rng itself)
        ends = ends[:, ::-1]
    for a in (P, Q, pix, rng):
        a.setflags(write=False)  # (the table takes them as they are)
    table = CurveTable(offsets, plane_of, closed, ends, Q, P, {"pixels": pix, "ranges": rng})
    if not keep.all():
        table = table.take(keep)
    if family.bounds is not None:
        table = _cut_table_to_radius(table, family.bounds)
    return Sections(family, table, view=view.name, units=view.units)


def _cut_table_to_radius(table: CurveTable, bounds) -> CurveTable:
    """Each curve cut where it leaves the disc of its plane's radius ``bounds[plane]`` about the
    plane's origin, in order: the runs of its points inside the disc become open curves whose
    ends there are BOUND (a closed curve that leaves the disc is cut into open runs); a curve
    with no point inside is dropped, runs of fewer than two points too.

    The curves left whole (on a tunnel's guide planes, nearly all) are kept as they are; only
    the few that leave the disc are walked one by one (a curve table a curve cost 70 us, a 4 Mpx
    scan's thousand curves 0.1 s).
    """
    off = table.offsets
    sizes = np.diff(off)
    q = table.points2d
    inside = np.hypot(q[:, 0], q[:, 1]) <= np.asarray(bounds, np.float64)[np.repeat(table.plane, sizes)]
    count = np.concatenate([[0], np.cumsum(inside)])
    n_in = count[off[1:]] - count[off[:-1]]
    whole = (n_in == sizes) & (sizes >= 2)
    if whole.all():
        return table
    # The runs of the curves that leave the disc, each with its source curve (for the order).
    pieces, source, ends = [], [], []
    bound = int(EndReason.BOUND)
    for c in np.flatnonzero((n_in > 0) & (n_in < sizes)):
        n = int(sizes[c])
        ins = inside[off[c]:off[c + 1]]
        idx = np.arange(n)
        if table.closed[c]:  # (walked from just after an outside point: no run wraps round)
            idx = (idx + int(np.flatnonzero(~ins)[0]) + 1) % n
            first, last = bound, bound
        else:
            first, last = (int(x) for x in table.ends[c])
        ins = ins[idx]
        runs = np.flatnonzero(np.diff(np.concatenate([[0], ins.astype(np.int8), [0]])))
        for s, e in zip(runs[::2], runs[1::2]):
            if e - s >= 2:
                pieces.append(off[c] + idx[s:e])
                source.append(c)
                ends.append((first if s == 0 else bound, last if e == n else bound))
    keep = np.flatnonzero(whole)
    order = np.argsort(np.concatenate([keep, np.asarray(source, np.int64)]), kind="stable")
    sizes_out = np.concatenate([sizes[keep], [len(r) for r in pieces]]).astype(np.int64)[order]
    all_rows = [np.arange(off[c], off[c + 1]) for c in keep] + pieces
    taken = np.concatenate([all_rows[i] for i in order]) if len(order) else np.zeros(0, np.int64)
    plane = np.concatenate([table.plane[keep], table.plane[np.asarray(source, np.int64)]])[order]
    is_closed = np.concatenate([table.closed[keep], np.zeros(len(pieces), bool)])[order]
    end_codes = np.concatenate([table.ends[keep], np.asarray(ends, np.int8).reshape(-1, 2)])[order]
    return CurveTable(np.concatenate([[0], np.cumsum(sizes_out)]), plane, is_closed, end_codes, q[taken],
                      None if table.points is None else table.points[taken],
                      {k: v[taken] for k, v in table.columns.items()})

