"""Fusion of curve sections on one plane: pieces of contour, merged view by view.

A *piece* is an oriented polyline in the plane's (u, v) coordinates (material
on its left) with, per point, an information weight (1 / variance of its
position across the contour), its sensor footprint and position sigma. A
plane's contour is a list of pieces; closed pieces are finished loops.

Merging a new observation (a curve from one view) into a plane:

1. Each new point is *overlapping* when it lies within the joint tolerance
   ``3 * sqrt(sigma_new^2 + sigma_old^2) + footprint_new + footprint_old``
   of an existing piece running the same way (tangents agree: thin walls,
   whose two faces run opposite ways, never merge), and not more than its
   footprint past an open piece's end (there it extends the piece).
2. Overlapping stretches are redundant: their information is folded into the
   existing points (weighted averages towards the new curve), then dropped.
3. New stretches extend a piece past its head or tail, join two pieces, close
   a loop, or stand alone when they touch nothing.
"""

from __future__ import annotations

import itertools
import weakref

import numpy as np
from numba import njit

from .._workers import worker
from ._close_walk import KEPT as _KEPT, NOT_SCREENED, SPUR, SPUR_SHARE, TOL_SCALE, TO_PYTHON as _TO_PYTHON
from ._close_walk import finish_view as _finish_view
from ._kernels import polyline_length
from ._merge_walk import merge_view as _merge_view

__all__ = ["Piece", "compact_pieces", "merge_curve", "merge_view"]

#: Tangents of two observations of the same stretch agree at least this well (cosine).
SAME_WAY = 0.3
#: Overlap/free runs shorter than this many points are absorbed by their neighbours (noise).
_MIN_RUN = 3
#: A run ending within this many points of a piece's end counts as reaching that end.
_END_SLACK = 3


class Piece:
    """One oriented stretch of contour on a plane (mutable, owned by the model).

    Points are (N, 2) plane coordinates; ``w`` their information weights
    (sums of 1 / sigma^2 over the observations), ``sig`` the position sigma
    across the contour, ``fp`` the sensor footprint there. Between updates the
    model stores them compactly (:meth:`compact`: float32 points and weights,
    float16 footprints and sigmas).
    """

    __slots__ = ("pts", "w", "fp", "sig", "closed", "head", "tail", "simplified", "_length")

    def __init__(self, pts, w, fp, sig=None, closed=False, head="missing", tail="missing"):
        self.pts = np.asarray(pts)
        self.w = np.asarray(w)
        self.fp = np.asarray(fp)
        # position sigma across the contour; without one, that of the weights
        self.sig = 1.0 / np.sqrt(np.asarray(self.w, float)) if sig is None else np.asarray(sig)
        self.closed = bool(closed)
        self.head = head  # end reason at the first point
        self.tail = tail  # end reason at the last point
        # its vertices were simplified and none added since (folds only move them)
        self.simplified = False
        self._length = None  # (weak reference to pts, closed, length) of the points it was measured on

    @property
    def nbytes(self) -> int:
        return self.pts.nbytes + self.w.nbytes + self.fp.nbytes + self.sig.nbytes

    def compact(self, tolerance: float | None = None) -> "Piece":
        """Store in float32/float16, first dropping vertices within ``tolerance`` (default a
        quarter of the median position sigma) of the polyline through the others
        (Douglas-Peucker; an open piece keeps its end points as measured). A piece simplified
        before and only folded since (no new vertices) is not simplified again."""
        compact_pieces([self], tolerance)
        return self

    def __len__(self):
        return len(self.pts)

    @property
    def length(self) -> float:
        """Length along the points (and the closing segment of a loop), model units."""
        # Kept while the piece holds the same arrays: an update gives a piece it changes new
        # ones and never writes into them, and the completeness sums every piece's length
        # after every view, most of them unchanged. (A weak reference: the points a piece
        # held before, often a view of a whole merge's arena, are not kept alive by it.)
        c = self._length
        if c is None or c[0]() is not self.pts or c[1] != self.closed:
            c = self._length = (weakref.ref(self.pts), self.closed,
                                float(polyline_length(as_f64(self.pts), self.closed)))
        return c[2]

    def __getstate__(self):
        # (every slot but the length's cache, whose weak reference does not pickle: a model
        # moved between Dask workers, or sent to a process, travels as its arrays)
        return {k: getattr(self, k) for k in self.__slots__ if k != "_length"}

    def __setstate__(self, state):
        for k, v in state.items():
            setattr(self, k, v)
        self._length = None

    def copy(self) -> "Piece":
        return Piece(self.pts.copy(), self.w.copy(), self.fp.copy(), self.sig.copy(), self.closed, self.head,
                     self.tail)

    def twin(self) -> "Piece":
        """A new piece on the same arrays: what a trial merge may change without touching this
        one (a merge or a compaction gives a piece new arrays and never writes into its
        arrays, so only the object need be new)."""
        return Piece(self.pts, self.w, self.fp, self.sig, self.closed, self.head, self.tail)

    def sub(self, a: int, b: int) -> "Piece":
        """Points a..b-1 as an open piece (ends inherit where they are the piece's own ends)."""
        return Piece(self.pts[a:b], self.w[a:b], self.fp[a:b], self.sig[a:b], False,
                     self.head if a == 0 else "missing", self.tail if b == len(self) else "missing")


def as_f64(a):
    """``a`` as the kernels take it: float64, C-contiguous and read-only. Numba compiles a
    function once per argument type, and a read-only array is a type of its own: kernels fed
    both the model's (frozen) arrays and fresh ones were compiled twice, seconds each on a
    first run. (A read-only view costs nothing; the kernels never write their inputs.)"""
    b = np.ascontiguousarray(a, np.float64)
    if b.flags.writeable:
        b = b.view()
        b.flags.writeable = False
    return b


def concat_pieces(parts, closed=False):
    parts = [p for p in parts if len(p)]
    n = sum(len(p) for p in parts)
    pts, w, fp, sig = np.empty((n, 2)), np.empty(n), np.empty(n), np.empty(n)
    at = 0
    for p in parts:  # slice assignment converts float32/float16 on the way
        b = at + len(p)
        pts[at:b], w[at:b], fp[at:b], sig[at:b] = p.pts, p.w, p.fp, p.sig
        at = b
    return Piece(pts, w, fp, sig, closed, parts[0].head if not closed else "", parts[-1].tail if not closed else "")


def merge_curve(pieces: list, new: Piece) -> tuple[list, float]:
    """Merge one new observation into a plane's pieces.

    Returns
    -------
    pieces : list of Piece
        The plane's pieces after the merge (closed loops included).
    new_length : float
        Length of the new observation that was not seen before (model units).

    Notes
    -----
    :func:`merge_view` of one plane and one curve: the pieces stacked, the new points
    classified and their overlaps folded in
    (:func:`~crossview.model._kernels.merge_core`), then its runs walked, free runs
    extending, joining or closing pieces or standing alone
    (:func:`~crossview.model._merge_walk.merge_view`).
    """
    (out, length), = merge_view({0: pieces}, {0: [new]}).values()
    return out, length


def merge_view(pieces_by_plane: dict, new_by_plane: dict, fresh: dict | None = None, _rows: int | None = None) -> dict:
    """Each plane's new observations merged into its pieces, in order, in one kernel call (a
    large view's planes in two, on two threads).

    Parameters
    ----------
    pieces_by_plane : dict
        {plane: [Piece, ...]}, the pieces now (every plane of ``new_by_plane``).
    new_by_plane : dict
        {plane: [Piece, ...]}, the new observations, merged one after the other.
    fresh : dict, optional
        {plane: [bool, ...]}, whether each of the plane's pieces changed since it was last
        tidied. Given, every plane the view grew is then closed and joined as
        :func:`~crossview.model.tidy.close_small_gaps` (given those flags) does, in the same
        kernel call.

    Returns
    -------
    dict
        {plane: (pieces after the merges, length of new contour)}, in ``new_by_plane``'s order;
        with ``fresh``, {plane: (pieces, length, state, first)}: state 0 where the view did not
        grow the plane (no new contour, and the same pieces in the same order: nothing to
        tidy), 1 where the plane's gaps were closed here, 2 where they are left for
        close_small_gaps (a spur's polygon test, which shapely makes, would decide); for a
        plane closed here, ``first`` is the index of the piece
        :func:`~crossview.model.tidy.absorb_redundant`'s loop starts its work at (its
        ``start``), -1 where it would change nothing; elsewhere NOT_SCREENED (-2).

    Notes
    -----
    A piece no overlap touched is returned as it was (the same object and arrays); one an
    overlap folded into is the same object with the folded points, weights and sigmas
    (float64); the others are new pieces. Python touches a piece only to keep it, give it its
    folded points or build it: merged curve by curve in Python, the stacking, the walk of the
    runs and the pieces built along it were about half of the merge's time.
    """
    out = {}
    planes = []
    close = fresh is not None
    for k, news in new_by_plane.items():
        if not news:
            # (nothing new: as it was)
            out[k] = (list(pieces_by_plane[k]), 0.0) + ((_KEPT, NOT_SCREENED) if close else ())
        elif len(news) == 1 and not any(len(p) >= 2 for p in pieces_by_plane[k]):
            # (nothing to merge into: the curve stands alone, as it is)
            out[k] = ([news[0]], news[0].length) + ((_TO_PYTHON, NOT_SCREENED) if close else ())
        else:
            planes.append(k)
    if not planes:
        return out
    codes = {"missing": 0, "": 1}
    for p in itertools.chain(*(pieces_by_plane[k] for k in planes), *(new_by_plane[k] for k in planes)):
        for label in (p.head, p.tail):
            if label not in codes:
                codes[label] = len(codes)
    labels = list(codes)
    flags = fresh if close else None
    split = _halves(planes, pieces_by_plane, new_by_plane) if _rows is None else None
    if split is None:
        parts = [_merge_part(planes, pieces_by_plane, new_by_plane, flags, codes, _rows)]
    else:
        # Planes merge apart (each slot of the kernel sees its own plane only): the two halves
        # of the planes, balanced by their points, on two threads (the kernels release the GIL).
        first, second = planes[:split], planes[split:]
        pending = worker("merge").submit(_merge_part, second, pieces_by_plane, new_by_plane, flags, codes, None)
        parts = [_merge_part(first, pieces_by_plane, new_by_plane, flags, codes, None), pending.result()]
    for part in parts:
        _unpack(part, labels, close, out)
    return {k: out[k] for k in new_by_plane}


#: Below this many points (pieces' and new curves' together) one thread merges every plane
#: (handing half to another thread costs about 0.1 ms).
_SPLIT_MIN = 20000


def _halves(planes: list, pieces_by_plane: dict, new_by_plane: dict) -> int | None:
    """Where to cut ``planes`` so that both halves hold about as many points, or None when
    one thread is enough."""
    if len(planes) < 2:
        return None
    sizes = np.array([sum(len(p) for p in pieces_by_plane[k]) + sum(len(q) for q in new_by_plane[k])
                      for k in planes], np.int64)
    total = int(sizes.sum())
    if total < _SPLIT_MIN:
        return None
    ends = np.cumsum(sizes)
    i = int(np.searchsorted(ends, total / 2.0))  # (plane i holds the middle point)
    cut = i + 1 if 2 * int(ends[i]) - total < total - 2 * (int(ends[i]) - int(sizes[i])) else i
    return min(max(cut, 1), len(planes) - 1)


def _merge_part(planes: list, pieces_by_plane: dict, new_by_plane: dict, fresh, codes: dict, rows):
    """The merge kernels on ``planes`` (their pieces and curves stacked): (planes, input pieces,
    gathered columns, piece table, slots' starts, new lengths, states, first redundant pieces)."""
    old = [p for k in planes for p in pieces_by_plane[k]]
    news = [q for k in planes for q in new_by_plane[k]]
    P, Pw, Pfp, Psig, pstarts = _columns(old)
    N, Nw, Nfp, Nsig, nstarts = _columns(news)
    slot_pieces = np.array([0, *itertools.accumulate(len(pieces_by_plane[k]) for k in planes)], np.int64)
    slot_curves = np.array([0, *itertools.accumulate(len(new_by_plane[k]) for k in planes)], np.int64)
    arena, used, table, slot_out, slot_len = _merge_view(
        P, Pw, Pfp, Psig, pstarts, np.array([p.closed for p in old], np.bool_),
        np.array([codes[p.head] for p in old], np.int64), np.array([codes[p.tail] for p in old], np.int64),
        slot_pieces, N, Nw, Nfp, Nsig, nstarts, np.array([q.closed for q in news], np.bool_),
        np.array([codes[q.head] for q in news], np.int64), np.array([codes[q.tail] for q in news], np.int64),
        slot_curves, SAME_WAY, _MIN_RUN, _END_SLACK, 0, 1,
        # (room for the pieces, the curves and a stack of both, twice; a test's ``_rows=1`` makes
        # every array grow)
        2 * (len(P) + len(N)) + 64 if rows is None else int(rows))
    close = fresh is not None
    flags = np.array([f for k in planes for f in fresh[k]] if close else [], np.bool_)
    A, Aw, Afp, Asig, table, slot_out, state, first = _finish_view(arena, used, table, slot_out, slot_len, slot_pieces,
                                                                   flags, close, TOL_SCALE, SPUR, SPUR_SHARE, 1)
    return planes, old, (A, Aw, Afp, Asig), table, slot_out, slot_len, state, first


def _unpack(part, labels: list, close: bool, out: dict) -> None:
    """A :func:`_merge_part`'s pieces per plane into ``out``: an untouched input piece as it
    was, a touched one given its folded points, the others made from the gathered columns."""
    planes, old, (A, Aw, Afp, Asig), table, slot_out, slot_len, state, first = part
    rows = iter(table.tolist())  # (start, stop, closed, head, tail, origin, touched)
    for k, n_out, length, st, f in zip(planes, np.diff(slot_out).tolist(), slot_len.tolist(), state.tolist(),
                                       first.tolist()):
        pieces = []
        for a, b, c, h, t, o, u in itertools.islice(rows, n_out):
            if o >= 0:
                p = old[o]
                if u == 1:  # (folded into: its points, weights and sigmas as the fold left them)
                    p.pts, p.w, p.sig = A[a:b], Aw[a:b], Asig[a:b]
                elif u:  # (closed on itself, untouched before: rows a:b of its own arrays, as they are)
                    p = Piece(p.pts[a:b], p.w[a:b], p.fp[a:b], p.sig[a:b], True, "", "")
            else:
                p = Piece(A[a:b], Aw[a:b], Afp[a:b], Asig[a:b], bool(c), labels[h], labels[t])
            pieces.append(p)
        out[k] = (pieces, length) + ((st, f) if close else ())


def _columns(pieces: list) -> tuple:
    """The pieces' columns stacked as float64 (points (N, 2), weights, footprints, sigmas) and
    their starts (K + 1,) int64, as the kernels take them."""
    starts = np.array([0, *itertools.accumulate(len(p) for p in pieces)], np.int64)
    if not pieces:
        return (as_f64(np.zeros((0, 2))), *(as_f64(np.zeros(0)) for _ in range(3)), starts)
    return (as_f64(np.concatenate([p.pts for p in pieces], dtype=np.float64)),
            *(as_f64(np.concatenate([getattr(p, c) for p in pieces], dtype=np.float64)) for c in ("w", "fp", "sig")),
            starts)


#: Points at each end of an open piece kept as measured (the merge judges ends by point counts).
_END_KEEP = 4 * _END_SLACK


def compact_pieces(pieces, tolerance: float | None = None) -> None:
    """:meth:`Piece.compact` for many pieces at once, in place: one kernel call and one
    conversion per column for them all (``tolerance`` as compact takes it).

    Notes
    -----
    A view's fusion compacts a few hundred pieces of 100-200 points; one at a time, the
    fancy indexing and the four dtype conversions of each took about twice the
    simplification itself. The pieces' columns are stacked as float64 (exact for their
    float32 and float16 values), simplified piece by piece by the kernel, gathered and
    converted once, then copied out piece by piece (copies, not views of the stack: a loop
    left untouched for many views would otherwise keep its view's whole stack alive).
    """
    # (a piece stored since it was last compacted is left as it is)
    todo = [p for p in pieces if not (p.pts.dtype == np.float32 and p.w.dtype == np.float32)]
    if not todo:
        return
    pts, w, fp, sig, starts = _columns(todo)
    closed = np.array([p.closed for p in todo], np.bool_)
    simplify = np.array([not p.simplified and len(p) > (8 if p.closed else 3 * _END_KEEP) for p in todo], np.bool_)
    # (a tolerance of 0 or less keeps every vertex)
    keep = _dp_kept_many(pts, sig, starts, closed, simplify, _END_KEEP,
                         0.0 if tolerance is None else float(tolerance), tolerance is None)
    kept = np.zeros(len(keep) + 1, np.int64)
    np.cumsum(keep, out=kept[1:])
    ends = kept[starts]  # (where each piece's kept vertices start: an empty piece keeps none)
    # (compress, not a[keep]: numpy's boolean indexing branches on every flag, and the
    # simplification's flags follow no pattern; compress gathers the same values 5-10x sooner)
    pts32, w32 = pts.compress(keep, axis=0).astype(np.float32), w.compress(keep).astype(np.float32)
    fp16, sig16 = fp.compress(keep).astype(np.float16), sig.compress(keep).astype(np.float16)
    for p, a, b in zip(todo, ends[:-1].tolist(), ends[1:].tolist()):
        p.pts, p.w, p.fp, p.sig = pts32[a:b].copy(), w32[a:b].copy(), fp16[a:b].copy(), sig16[a:b].copy()
        p.simplified = True


@njit(cache=True, nogil=True)
def _dp_kept_many(pts, sig, starts, closed, simplify, end_keep, tol, auto):
    """(N,) bool: the vertices of the stacked pieces (piece k at ``starts[k]:starts[k + 1]``)
    that :meth:`Piece.compact` keeps: every one of a piece not to ``simplify``, else those
    Douglas-Peucker keeps at ``tol``, or (``auto``) at a quarter of the median of the piece's
    ``sig``; every vertex where that tolerance is not positive."""
    keep = np.ones(pts.shape[0], np.bool_)
    for k in range(closed.shape[0]):
        if not simplify[k]:
            continue
        a, b = starts[k], starts[k + 1]
        t = 0.25 * np.median(sig[a:b]) if auto else tol
        if t > 0:
            keep[a:b] = _dp(pts[a:b], t, closed[k], end_keep)
    return keep


@njit(cache=True, nogil=True)
def _dp(pts, tol, closed, end_keep):
    n = pts.shape[0]
    keep = np.zeros(n, np.bool_)
    stack = np.empty((2 * n + 4, 2), np.int64)
    top = 0
    if closed:
        # split the loop at vertex 0 and the vertex farthest from it; simplify each half
        far = 0
        best = -1.0
        for i in range(n):
            d = (pts[i, 0] - pts[0, 0]) ** 2 + (pts[i, 1] - pts[0, 1]) ** 2
            if d > best:
                best = d
                far = i
        keep[0] = True
        keep[far] = True
        stack[top, 0], stack[top, 1] = 0, far
        top += 1
        stack[top, 0], stack[top, 1] = far, n
        top += 1
    else:
        keep[:end_keep] = True
        keep[n - end_keep:] = True
        stack[top, 0], stack[top, 1] = end_keep - 1, n - end_keep
        top += 1
    while top > 0:
        top -= 1
        a, b = stack[top, 0], stack[top, 1]
        if b - a < 2:
            continue
        px, py = pts[a, 0], pts[a, 1]
        qx, qy = pts[b % n, 0], pts[b % n, 1]
        dx, dy = qx - px, qy - py
        L = np.sqrt(dx * dx + dy * dy)
        worst, at = -1.0, -1
        if L == 0.0:
            for i in range(a + 1, b):
                d = np.sqrt((pts[i, 0] - px) ** 2 + (pts[i, 1] - py) ** 2)
                if d > worst:
                    worst, at = d, i
        else:
            for i in range(a + 1, b):  # the largest cross product is the farthest point: divide once
                d = abs(dx * (pts[i, 1] - py) - dy * (pts[i, 0] - px))
                if d > worst:
                    worst, at = d, i
            worst /= L
        if worst > tol:
            keep[at] = True
            stack[top, 0], stack[top, 1] = a, at
            top += 1
            stack[top, 0], stack[top, 1] = at, b
            top += 1
    return keep
