"""Free-space evidence: where a view's beams passed through, nothing can be.

A view that measured a surface at range r along a beam saw empty space along
that beam up to r. A contour fragment that another view's beams went through
is not on the object (mixed pixels at silhouettes, stray returns, a badly
registered scan): the model drops it (:meth:`CrossSectionModel.update`).

Each fused view leaves a small :class:`FreeSpaceMap`: its ranges binned by beam
direction on a gnomonic grid about the device's mean beam (the same for any
device, grids of real scanners included; each pixel's bin is computed once per
device), conservative at every step (the nearest range of each bin and its
neighbours, rounded towards the sensor), 16 bits per bin.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit
from scipy import ndimage

from ..errors import InputError
from ..rangeimage import RangeImage
from .pieces import Piece

__all__ = ["FreeSpaceMap", "carve"]

#: Seen-through points are cut only in runs at least this long (single points may be noise).
CARVE_RUN = 3
#: Carving tolerance: 3 position sigmas plus this many footprints (two views' samples of one
#: surface lie a footprint or two apart, more where they were registered a little apart).
CARVE_FP = 2.0
#: Bins per axis at most (bins are about two pixels wide, fewer when this caps them).
MAX_BINS = 256
#: Views whose beams spread wider than this from their mean direction leave no map (cosine).
MIN_COS = 0.2
_NONE = np.uint16(65535)


@dataclass(frozen=True, eq=False)
class FreeSpaceMap:
    """The free space one view saw, as nearest ranges binned by beam direction.

    Attributes
    ----------
    origin : (3,) float64, model units
        The beams' origin (the sensor) in the modeling frame.
    axes : (3, 3) float64
        Rows e1, e2, a: the map's frame in the modeling frame (a = the device's mean beam).
    lo, step : (2,) float64
        Gnomonic coordinates (d.e1 / d.a, d.e2 / d.a) of bin (0, 0)'s corner, and bin size.
    r0, scale : float
        Stored range = r0 + q * scale (model units); q = 65535 where the view gave no evidence.
    q : (nu, nv) uint16
    """

    origin: np.ndarray
    axes: np.ndarray
    lo: np.ndarray
    step: np.ndarray
    r0: float
    scale: float
    q: np.ndarray

    @property
    def nbytes(self) -> int:
        return self.q.nbytes + 8 * 18

    @classmethod
    def from_view(cls, view: RangeImage) -> "FreeSpaceMap | None":
        """The map of one view, or None when its beams spread too wide for one gnomonic grid."""
        bins = _device_bins(view.device)
        if bins is None:
            return None
        n, lo, step = bins.n, bins.lo, bins.step
        R = np.asarray(view.pose.rotation, np.float64)
        near, r_lo, r_hi = _bin_nearest(np.ascontiguousarray(view.ranges, np.float32).reshape(-1), bins.index,
                                        int(n[0]) * int(n[1]))
        if not np.isfinite(r_lo):
            return None  # no return at all: no evidence
        near = near.reshape(int(n[0]), int(n[1]))
        # keep the box of bins that hold a return (a view rarely fills its device's field)
        rows = np.flatnonzero(np.isfinite(near).any(axis=1))
        cols = np.flatnonzero(np.isfinite(near).any(axis=0))
        near = near[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]
        lo = lo + np.array([rows[0], cols[0]]) * step
        empty = ~np.isfinite(near)
        # The nearest of each bin and its neighbours: a contour point lies between two adjacent
        # pixels, which may fall in neighbouring bins, and across a depth edge a nearer surface
        # reaches into the bin between its samples. So no point is ever in front of its own view.
        near = ndimage.minimum_filter(near, size=3, mode="nearest")
        r0 = float(r_lo)
        scale = max((float(r_hi) - r0) / 65534.0, 1e-12)
        q = np.floor((near - r0) / scale)  # rounded towards the sensor: never claims more free space
        q = np.where(empty | ~np.isfinite(q), _NONE, np.clip(q, 0, 65534)).astype(np.uint16)
        # the map's frame turns with the view (a rigid motion of view and points changes nothing)
        return cls(np.asarray(view.pose.translation, float).copy(), bins.axes @ R.T, lo, step, r0, scale, q)

    def seen_through(self, points: np.ndarray, tolerance) -> np.ndarray:
        """Which ``points`` (N, 3) lie more than ``tolerance`` (model units; scalar or (N,)) in
        front of the surface this view saw along their beam: (N,) bool, False where it holds no
        evidence."""
        pts = np.ascontiguousarray(points, np.float64).reshape(-1, 3)
        return self.mark_seen(pts, tolerance, np.zeros(len(pts), bool))

    def mark_seen(self, points: np.ndarray, tolerance, seen: np.ndarray) -> np.ndarray:
        """:meth:`seen_through` ORed into ``seen`` (N,) bool, in place (C-contiguous; returned):
        the points already marked are not looked at, so an OR over the views' maps, the
        carving's and the completeness', costs less with each map that saw a point."""
        pts = np.ascontiguousarray(points, np.float64).reshape(-1, 3)
        tol = np.ascontiguousarray(np.broadcast_to(np.asarray(tolerance, np.float64), (len(pts),)))
        if seen.shape != (len(pts),) or seen.dtype != np.bool_ or not seen.flags.c_contiguous:
            raise InputError(f"mark_seen: seen must be a C-contiguous ({len(pts)},) bool array, got "
                             f"{seen.dtype} {seen.shape}")
        _seen_through(pts, tol, self.origin, self.axes, self.lo, self.step, self.r0, self.scale, self.q, seen)
        return seen


def maps_state(maps: list) -> dict:
    """Plain arrays for :meth:`CrossSectionModel.state` (keys free_meta, free_shape, free_q)."""
    meta = np.array([np.concatenate([m.origin, m.axes.ravel(), m.lo, m.step, [m.r0, m.scale]]) for m in maps],
                    np.float64).reshape(-1, 18)
    shape = np.array([m.q.shape for m in maps], np.int64).reshape(-1, 2)
    q = np.concatenate([m.q.ravel() for m in maps]) if maps else np.zeros(0, np.uint16)
    return {"free_meta": meta, "free_shape": shape, "free_q": q.astype(np.uint16)}


def maps_from_state(state) -> list:
    if "free_meta" not in state:
        return []  # a state from before free-space maps: no evidence
    out = []
    at = 0
    for row, (nu, nv) in zip(np.asarray(state["free_meta"]), np.asarray(state["free_shape"])):
        q = np.asarray(state["free_q"][at:at + nu * nv], np.uint16).reshape(nu, nv)
        at += nu * nv
        out.append(FreeSpaceMap(row[:3].copy(), row[3:12].reshape(3, 3).copy(), row[12:14].copy(),
                                row[14:16].copy(), float(row[16]), float(row[17]), q))
    return out


class _Bins(NamedTuple):
    """A device's gnomonic binning of its beams (see :func:`_device_bins`)."""

    axes: np.ndarray  # (3, 3) rows e1, e2, a in the device frame
    lo: np.ndarray  # (2,) gnomonic coordinates of the first bin's corner
    step: np.ndarray  # (2,) bin size
    n: np.ndarray  # (2,) int64 bins along each axis
    index: np.ndarray  # (H * W,) int32 flat bin of each pixel, -1 where no beam


@functools.lru_cache(maxsize=8)
def _device_bins(device) -> "_Bins | None":
    """Each pixel's gnomonic bin for one device (devices are immutable; views share them).

    The map's axes in the device frame: a = the mean beam, e1 = the device's x axis made
    perpendicular to it, e2 = a x e1. Returns the binning, or None when the beams spread more
    than MIN_COS allows.
    """
    if device.spread_beyond(MIN_COS):
        return None  # (known without the beams: a terrestrial scanner's full turn)
    d = np.asarray(device.directions(), np.float64).reshape(-1, 3)
    # (a whole-array test first: the per-beam one, along rows of three, took 0.1 s for a 4 Mpx
    # scanner whose beams all have a direction)
    ok = np.ones(len(d), bool) if np.isfinite(d).all() else np.isfinite(d).all(axis=1)
    if ok.sum() < 16:
        return None
    # (the beams with a direction, copied once and only when some have none: a 4 Mpx
    # scanner's three copies were half a second of fresh pages)
    dok = d if ok.all() else d[ok]
    a = dok.mean(axis=0)
    a /= np.linalg.norm(a)
    if (dok @ a).min() < MIN_COS:
        return None
    e1 = next(x - (x @ a) * a for x in np.eye(3) if np.linalg.norm(x - (x @ a) * a) > 0.1)
    e1 /= np.linalg.norm(e1)
    axes = np.vstack([e1, np.cross(a, e1), a])
    loc = dok @ axes.T
    g = loc[:, :2] / loc[:, 2:3]
    lo, hi = g.min(axis=0), g.max(axis=0)
    # bins about two pixels wide (gnomonic steps are angles near the axis, larger off it)
    px = max(device.angular_step(), 1e-9)
    n = np.clip(np.ceil((hi - lo) / (2.0 * px)), 8, MAX_BINS).astype(np.int64)
    step = np.maximum((hi - lo) / n, 1e-12)
    ij = np.minimum(((g - lo) / step).astype(np.int64), n - 1)
    index = np.full(len(d), -1, np.int32)
    index[ok] = (ij[:, 0] * n[1] + ij[:, 1]).astype(np.int32)
    return _Bins(axes, lo, step, n, index)


@njit(cache=True, nogil=True)
def _bin_nearest(ranges, index, size):
    """The nearest range of the valid pixels in each bin (inf where none), and the smallest
    and largest range."""
    near = np.full(size, np.inf)
    r_lo = np.inf
    r_hi = -np.inf
    for i in range(ranges.shape[0]):
        r = ranges[i]
        b = index[i]
        if b < 0 or not np.isfinite(r):
            continue
        if r < near[b]:
            near[b] = r
        r_lo = min(r_lo, r)
        r_hi = max(r_hi, r)
    return near, r_lo, r_hi


@njit(cache=True, nogil=True)
def _seen_through(pts, tol, origin, axes, lo, step, r0, scale, q, seen):
    """ORs into ``seen`` which points this map saw empty; points already seen are skipped (an
    OR over many maps then costs a flag's read for each point an earlier map saw)."""
    nu, nv = q.shape
    for i in range(pts.shape[0]):
        if seen[i]:
            continue
        dx = pts[i, 0] - origin[0]
        dy = pts[i, 1] - origin[1]
        dz = pts[i, 2] - origin[2]
        r = np.sqrt(dx * dx + dy * dy + dz * dz)
        da = dx * axes[2, 0] + dy * axes[2, 1] + dz * axes[2, 2]
        if not da > MIN_COS * r:
            continue  # behind the sensor or beyond the map's cone
        gu = (dx * axes[0, 0] + dy * axes[0, 1] + dz * axes[0, 2]) / da
        gv = (dx * axes[1, 0] + dy * axes[1, 1] + dz * axes[1, 2]) / da
        u = np.floor((gu - lo[0]) / step[0])
        v = np.floor((gv - lo[1]) / step[1])
        if u < 0 or v < 0 or u >= nu or v >= nv:
            continue
        b = q[np.int64(u), np.int64(v)]
        if b == 65535:
            continue
        seen[i] = r < r0 + b * scale - tol[i]


def carve(pieces: list, planes, maps: list, changed=None) -> tuple[dict, int]:
    """Cut out of every open piece the stretches some view saw through: at least CARVE_RUN
    points in a row, each more than its tolerance (3 sigma + CARVE_FP footprints) in front of a
    surface a view measured along the same beam; a fragment seen through everywhere goes whole.
    Closed loops are kept (every view agreed with them).

    Parameters: ``pieces`` per plane (lists of Piece), the PlaneFamily, the views' maps, and
    optionally ``changed(k, piece)``: whether plane k's piece changed since the last carving.
    An unchanged piece was carved by every map but the last one then, and meets only the
    last map now (the cost of an update then does not grow with the views fused).
    Returns ({plane: its new list of pieces} for the planes cut, points removed).
    """
    if not maps:
        return {}, 0
    opened = [(k, i, p) for k, ps in enumerate(pieces) for i, p in enumerate(ps) if not p.closed]
    if not opened:
        return {}, 0
    # every open point of every plane against each map at once
    sizes = np.fromiter((len(p) for _, _, p in opened), np.int64, len(opened))
    offsets = np.zeros(len(opened) + 1, np.int64)
    np.cumsum(sizes, out=offsets[1:])
    q = np.concatenate([p.pts for _, _, p in opened]).astype(np.float64)
    pts = planes.to_3d(np.repeat(np.fromiter((k for k, _, _ in opened), np.int64, len(opened)), sizes), q)
    tol = 3.0 * np.concatenate([p.sig for _, _, p in opened]).astype(np.float64) \
        + CARVE_FP * np.concatenate([p.fp for _, _, p in opened]).astype(np.float64)
    seen = np.zeros(len(pts), bool)
    if changed is None or len(maps) == 1:
        for fmap in maps:
            fmap.mark_seen(pts, tol, seen)
    else:
        maps[-1].mark_seen(pts, tol, seen)
        fresh = np.repeat(np.fromiter((bool(changed(k, p)) for k, _, p in opened), bool, len(opened)), sizes)
        if fresh.any():
            # (the changed points picked out once, not once per map: with fifteen views the
            # copies and the masked writes were most of the carving's time)
            # (starting from the last map's verdicts, so the older maps skip what it saw)
            pf, tf, seen_f = pts[fresh], tol[fresh], seen[fresh]
            for fmap in maps[:-1]:
                fmap.mark_seen(pf, tf, seen_f)
            seen[fresh] = seen_f
    cut_mask = _long_runs_all(seen, offsets, CARVE_RUN)
    cuts = {}
    for j in np.flatnonzero(np.add.reduceat(cut_mask, offsets[:-1]) if len(cut_mask) else []):
        (k, i, p), a, b = opened[j], offsets[j], offsets[j + 1]
        cuts.setdefault(k, {})[i] = cut_mask[a:b]
    removed = 0
    out = {}
    for k, by_piece in cuts.items():
        kept = []
        for i, p in enumerate(pieces[k]):
            if i in by_piece:
                removed += int(by_piece[i].sum())
                kept.extend(_split_unseen(p, by_piece[i]))
            else:
                kept.append(p)
        out[k] = kept
    return out, removed


def _runs(flags: np.ndarray):
    """(start, stop) of each run of True in ``flags``."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], np.asarray(flags, np.int8), [0]])))
    return zip(edges[::2], edges[1::2])


def _long_runs_all(flags: np.ndarray, offsets: np.ndarray, n: int) -> np.ndarray:
    """``flags`` with, in each piece j (``flags[offsets[j]:offsets[j + 1]]``), the runs of True
    shorter than ``n`` cleared, unless the run is all of that piece (a fragment of a few points
    seen through everywhere goes too). All pieces at once, not a loop over them."""
    f = np.asarray(flags, bool)
    if not len(f):
        return f.copy()
    piece = np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))
    # a run starts at a piece's first point or where the flag changes
    start = np.ones(len(f), bool)
    start[1:] = (f[1:] != f[:-1]) | (piece[1:] != piece[:-1])
    run = np.cumsum(start) - 1
    long_run = np.bincount(run) >= n
    # a piece seen through everywhere goes whole, whatever its length
    everywhere = np.logical_and.reduceat(f, offsets[:-1]) & (np.diff(offsets) > 0)
    return f & (long_run[run] | everywhere[piece])


def _split_unseen(p: Piece, seen: np.ndarray) -> list:
    """The runs of open piece ``p`` outside ``seen``, as open pieces of CARVE_RUN points or more."""
    out = []
    for a, b in _runs(~seen):
        if b - a >= CARVE_RUN:  # shorter remnants between carved stretches are noise as well
            q = p.sub(int(a), int(b))
            q.head = q.head or "missing"
            q.tail = q.tail or "missing"
            out.append(q)
    return out
