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
from typing import NamedTuple

import numpy as np
from numba import njit

from ._kernels import merge_core, polyline_length

__all__ = ["Piece", "compact_pieces", "merge_curve"]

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

    __slots__ = ("pts", "w", "fp", "sig", "closed", "head", "tail", "simplified")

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
        return float(polyline_length(as_f64(self.pts), self.closed))

    def copy(self) -> "Piece":
        return Piece(self.pts.copy(), self.w.copy(), self.fp.copy(), self.sig.copy(), self.closed, self.head,
                     self.tail)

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


def merge_curve(pieces: list, new: Piece, buffer: dict | None = None) -> tuple[list, float]:
    """Merge one new observation into a plane's pieces.

    ``buffer`` (a dict the caller keeps for one plane over consecutive merges) lets a merge
    reuse the previous one's concatenated arrays when that merge only folded points in.

    Returns
    -------
    pieces : list of Piece
        The plane's pieces after the merge (closed loops included).
    new_length : float
        Length of the new observation that was not seen before (model units).

    Notes
    -----
    The steps: the pieces stacked as one array each (:func:`_stacked`); the kernel classifies
    the new points, cuts them into runs and folds the overlapping ones in
    (:func:`~crossview.model._kernels.merge_core`); the pieces folded into take the folded
    arrays (and only they: the others keep theirs, so the model can tell what a view
    touched); then the runs are walked, free runs extending, joining or closing pieces or
    standing alone (:func:`_connect`).
    """
    open_or_closed = [p for p in pieces if len(p) >= 2]
    if not open_or_closed:
        return [new], new.length
    st = _stacked(open_or_closed, buffer)
    runs, index_of = merge_core(as_f64(new.pts), as_f64(new.w), as_f64(new.fp), as_f64(new.sig), st.pts, st.w, st.fp,
                                st.sig, st.starts, st.closed, SAME_WAY, _MIN_RUN, _END_SLACK)
    # (a curve has a few runs: a set of their pieces, not np.unique's sort of a masked copy,
    # 6 us of the 70 a merge takes)
    for k in sorted({k for is_ov, k, _, _ in runs.tolist() if is_ov == 1}):
        p = open_or_closed[k]
        a, b = st.starts[k], st.starts[k + 1]
        p.pts, p.w, p.sig = st.pts[a:b], st.w[a:b], st.sig[a:b]
    if buffer is not None:
        buffer.pop("arrays", None)
    if len(runs) == 1 and runs[0, 0] == 1:
        # all of it seen before, along one piece: folded in, nothing to connect (most curves of
        # a view that sees again what earlier views saw)
        if buffer is not None:
            buffer["arrays"] = ([(p, p.pts, p.w, p.sig, p.fp) for p in open_or_closed], st)
        return list(open_or_closed), 0.0
    return _connect(open_or_closed, new, runs, index_of)


class _Stack(NamedTuple):
    """A plane's pieces as one float64 array per column, piece k at ``starts[k]:starts[k + 1]``."""

    starts: np.ndarray  # (K + 1,) int64
    pts: np.ndarray  # (N, 3)
    w: np.ndarray  # (N,)
    fp: np.ndarray  # (N,)
    sig: np.ndarray  # (N,)
    closed: np.ndarray  # (K,) bool


def _stacked(pieces: list, buffer: dict | None) -> _Stack:
    """The pieces stacked for the kernel to fold into in place; the buffer's stack when it still
    is exactly these pieces' (the same objects viewing the same arrays)."""
    held = buffer.get("arrays") if buffer is not None else None
    if held is not None and len(held[0]) == len(pieces) and all(
            h[0] is p and h[1] is p.pts and h[2] is p.w and h[3] is p.sig and h[4] is p.fp
            for h, p in zip(held[0], pieces)):
        return held[1]  # the last fold wrote into these, and the pieces view them
    starts = np.array([0, *itertools.accumulate(len(p) for p in pieces)], np.int64)
    P = np.concatenate([p.pts for p in pieces], dtype=np.float64)  # (one pass: copy and convert)
    Pw = np.concatenate([p.w for p in pieces], dtype=np.float64)
    Pfp = np.concatenate([p.fp for p in pieces], dtype=np.float64)
    Psig = np.concatenate([p.sig for p in pieces], dtype=np.float64)
    return _Stack(starts, P, Pw, Pfp, Psig, np.array([p.closed for p in pieces]))


def _connect(open_or_closed: list, new: Piece, runs, index_of) -> tuple[list, float]:
    """Walk a new curve's runs in order: a free run after an overlap that reached a piece's
    tail extends that piece; one before an overlap that starts at a piece's head extends the
    head; an overlap reaching another piece's head from a chain joins the two, its own head
    closes the loop; a free run touching nothing stands alone. Whether an overlap reaches a
    head or tail is judged on the pieces as they were before this merge (``sizes``,
    ``index_of``), shifted by what the walk prepended (``shift``).

    Returns (the plane's pieces, the length of the new curve not seen before)."""
    n = len(new)
    # Connect: walk the runs; free runs extend, join or stand alone. Whether an overlap
    # reaches a piece's head or tail is judged on the pieces as they were before this merge.
    result = list(open_or_closed)
    sizes = [len(p) for p in open_or_closed]
    shift = [0] * len(result)  # points prepended to each piece during this merge
    alive = [True] * len(result)
    joined_into = {}
    new_length = 0.0
    chain = None  # the piece the walk is extending, after an overlap that reached its tail
    pending_head = None  # a free run before the first overlap
    for is_ov, k, i0, i1 in runs.tolist():
        if not is_ov:
            free = new.sub(max(i0 - 1, 0), min(i1 + 1, n))
            free.head = "missing" if i0 > 0 else new.head
            free.tail = "missing" if i1 < n else new.tail
            new_length += float(polyline_length(as_f64(new.pts[i0:i1]), False))
            if chain is not None:
                tail = free.tail
                result[chain] = concat_pieces([result[chain], free.sub(1, len(free))])
                result[chain].tail = tail
            else:
                pending_head = free
            continue
        orig = open_or_closed[k]
        j0 = int(index_of[i0])
        j1 = int(index_of[i1 - 1])
        at_head = not orig.closed and j0 <= _END_SLACK
        at_tail = not orig.closed and j1 >= sizes[k] - 1 - _END_SLACK
        if not alive[k]:
            # k was joined onto the end of `joined_into[k]` earlier in this walk: its tail is that piece's tail
            if pending_head is not None:
                result.append(pending_head)
                alive.append(True)
                shift.append(0)
                sizes.append(len(pending_head))
                pending_head = None
            chain = joined_into[k] if (at_tail and joined_into[k] == chain) else None
            continue
        if pending_head is not None:
            if at_head and chain is None and shift[k] > 0:
                pass  # k's head was extended earlier in this walk: this run lies along what it covers
            elif at_head and chain is None:
                head = pending_head.head
                result[k] = concat_pieces([pending_head.sub(0, len(pending_head) - 1), result[k].sub(j0, len(result[k]))])
                result[k].head = head
                shift[k] += len(pending_head) - 1 - j0
            else:
                result.append(pending_head)
                alive.append(True)
                shift.append(0)
                sizes.append(len(pending_head))
            pending_head = None
        if chain is not None and at_head:
            if chain == k:
                # the walk came back to its own head: drop the head points it re-observed, close the loop
                p = result[k]
                loop = p.sub(j0 + shift[k] + 1, len(p))
                result[k] = Piece(loop.pts, loop.w, loop.fp, loop.sig, True, "", "")
                chain = None
                continue
            # the walk extended `chain` up to this piece's head: join them
            p = result[k]
            tail = p.tail
            result[chain] = concat_pieces([result[chain], p.sub(j0 + shift[k] + 1, len(p))])
            result[chain].tail = tail
            alive[k] = False
            joined_into[k] = chain
            chain = chain if at_tail else None
            continue
        chain = k if at_tail else None
    if pending_head is not None:
        result.append(pending_head)
        alive.append(True)
    return [p for p, a in zip(result, alive) if a and len(p) >= 2], new_length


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
    starts = np.array([0, *itertools.accumulate(len(p) for p in todo)], np.int64)
    pts = np.concatenate([p.pts for p in todo], dtype=np.float64)
    w = np.concatenate([p.w for p in todo], dtype=np.float64)
    fp = np.concatenate([p.fp for p in todo], dtype=np.float64)
    sig = np.concatenate([p.sig for p in todo], dtype=np.float64)
    closed = np.array([p.closed for p in todo], np.bool_)
    simplify = np.array([not p.simplified and len(p) > (8 if p.closed else 3 * _END_KEEP) for p in todo], np.bool_)
    # (a tolerance of 0 or less keeps every vertex)
    keep = _dp_kept_many(as_f64(pts), as_f64(sig), starts, closed, simplify, _END_KEEP,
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
