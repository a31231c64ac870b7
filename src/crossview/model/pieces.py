"""Fusion of curve sections on one plane: pieces of contour, merged view by view.

A *piece* is an oriented polyline in the plane's (u, v) coordinates (material
on its left) with, per point, an information weight (1 / variance of its
position across the contour), its sensor footprint and position sigma. A
plane's contour is a list of pieces; closed pieces are finished loops.

Merging a new observation (a curve from one view) into a plane:

1. Each new point is *overlapping* when it lies within the joint tolerance
   ``3 * sqrt(sigma_new^2 + sigma_old^2) + footprint_new + footprint_old``
   of an existing piece running the same way (tangents agree: thin walls,
   whose two faces run opposite ways, never merge).
2. Overlapping stretches are redundant: their information is folded into the
   existing points (weighted averages towards the new curve), then dropped.
3. New stretches extend a piece past its head or tail, join two pieces, close
   a loop, or stand alone when they touch nothing.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import shapely
from numba import njit

from ..errors import InputError
from ._kernels import any_far, median, merge_core, polyline_length

__all__ = ["Piece", "merge_curve", "close_small_gaps", "absorb_redundant", "absorb_alongside_loops"]

#: Tangents of two observations of the same stretch agree at least this well (cosine).
_SAME_WAY = 0.3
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
        pts, w, fp = self.pts, self.w, self.fp
        if pts.dtype == np.float32 and w.dtype == np.float32:
            return self  # untouched since it was last compacted
        sig = self.sig
        if not self.simplified and len(pts) > (8 if self.closed else 3 * _END_KEEP):
            if tolerance is None:
                tolerance = 0.25 * float(median(_f64(sig)))
            if tolerance > 0:
                keep = _simplify(pts, tolerance, self.closed)
                pts, w, fp, sig = pts[keep], w[keep], fp[keep], sig[keep]
        self.pts = np.ascontiguousarray(pts, np.float32)
        self.w = np.ascontiguousarray(w, np.float32)
        self.fp = np.ascontiguousarray(fp, np.float16)
        self.sig = np.ascontiguousarray(sig, np.float16)
        self.simplified = True
        return self

    def __len__(self):
        return len(self.pts)

    @property
    def length(self) -> float:
        return float(polyline_length(_f64(self.pts), self.closed))

    def copy(self) -> "Piece":
        return Piece(self.pts.copy(), self.w.copy(), self.fp.copy(), self.sig.copy(), self.closed, self.head,
                     self.tail)

    def sub(self, a: int, b: int) -> "Piece":
        """Points a..b-1 as an open piece (ends inherit where they are the piece's own ends)."""
        return Piece(self.pts[a:b], self.w[a:b], self.fp[a:b], self.sig[a:b], False,
                     self.head if a == 0 else "missing", self.tail if b == len(self) else "missing")


def _f64(a):
    return np.ascontiguousarray(a, np.float64)


def _concat(parts, closed=False):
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
    """
    open_or_closed = [p for p in pieces if len(p) >= 2]
    if not open_or_closed:
        return [new], new.length
    # The pieces as one float64 array each; the fold updates them in place.
    starts = np.array([0, *itertools.accumulate(len(p) for p in open_or_closed)], np.int64)
    P = np.concatenate([p.pts for p in open_or_closed]).astype(np.float64)
    Pw = np.concatenate([p.w for p in open_or_closed]).astype(np.float64)
    Pfp = np.concatenate([p.fp for p in open_or_closed]).astype(np.float64)
    Psig = np.concatenate([p.sig for p in open_or_closed]).astype(np.float64)
    closed = np.array([p.closed for p in open_or_closed])
    runs, index_of = merge_core(_f64(new.pts), _f64(new.w), _f64(new.fp), _f64(new.sig), P, Pw, Pfp, Psig,
                                starts, closed, _SAME_WAY, _MIN_RUN, _END_SLACK)
    for k, p in enumerate(open_or_closed):
        a, b = starts[k], starts[k + 1]
        p.pts, p.w, p.sig = P[a:b], Pw[a:b], Psig[a:b]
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
            new_length += float(polyline_length(_f64(new.pts[i0:i1]), False))
            if chain is not None:
                tail = free.tail
                result[chain] = _concat([result[chain], free.sub(1, len(free))])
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
            if at_head and chain is None:
                head = pending_head.head
                result[k] = _concat([pending_head.sub(0, len(pending_head) - 1), result[k].sub(j0, len(result[k]))])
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
            result[chain] = _concat([result[chain], p.sub(j0 + shift[k] + 1, len(p))])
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


def _simplify(pts: np.ndarray, tol: float, closed: bool) -> np.ndarray:
    """Indices of a polyline's vertices kept by Douglas-Peucker at ``tol`` (an open one keeps
    its first and last _END_KEEP points)."""
    return np.flatnonzero(_dp(np.ascontiguousarray(pts, np.float64), float(tol), closed, _END_KEEP))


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
        for i in range(a + 1, b):
            if L == 0.0:
                d = np.sqrt((pts[i, 0] - px) ** 2 + (pts[i, 1] - py) ** 2)
            else:
                d = abs(dx * (pts[i, 1] - py) - dy * (pts[i, 0] - px)) / L
            if d > worst:
                worst, at = d, i
        if worst > tol:
            keep[at] = True
            stack[top, 0], stack[top, 1] = a, at
            top += 1
            stack[top, 0], stack[top, 1] = at, b
            top += 1
    return keep


def absorb_redundant(pieces: list) -> list:
    """Drop open pieces that another piece already covers (every point within the joint tolerance).

    Their information is folded into the covering piece first. Fragments of a
    few points (noise near an edge) are judged by nearness alone.
    """
    out = list(pieces)
    a = 0
    while a < len(out):
        p = out[a]
        if p.closed or len(out) < 2:
            a += 1
            continue
        others = [q for b, q in enumerate(out) if b != a and len(q) >= 2]
        if not others:
            a += 1
            continue
        # cheap test first: a piece with a point beyond any tolerance of the others is not redundant
        reach = max(3.0 * float(q.sig.max()) + 2.0 * float(q.fp.max()) for q in others)
        starts = np.zeros(len(others) + 1, np.int64)
        np.cumsum([len(q) for q in others], out=starts[1:])
        if any_far(_f64(p.pts), np.concatenate([q.pts for q in others]).astype(np.float64), starts,
                   np.array([q.closed for q in others]),
                   3.0 * float(p.sig.max()) + 2.0 * float(p.fp.max()) + reach, -2.0, 0):
            a += 1
            continue
        merged, grown = merge_curve([q.copy() for q in others], p)
        if grown == 0.0 and len(merged) == len(others):
            out = merged  # p added nothing: it was redundant (and is folded in)
            a = 0
            continue
        a += 1
    return out


def close_small_gaps(pieces: list, tol_scale: float = 2.0) -> list:
    """Close a piece whose tail lies within its ends' tolerance of its own head; join
    tail-to-head neighbours. Where the ends themselves are farther apart but the last and
    first stretches of one tolerance's length pass within it (a silhouette's mixed pixels
    running past a tip, both ends overshooting), the overshoots are cut and the rest joined."""
    out = list(pieces)
    changed = True
    while changed:
        changed = False
        # (head x, head y, head fp, head sig, tail x, tail y, tail fp, tail sig) as floats: scalar work
        ends = [None if p.closed or len(p) < 2 else
                tuple(float(v) for v in (*p.pts[0], p.fp[0], p.sig[0], *p.pts[-1], p.fp[-1], p.sig[-1]))
                for p in out]
        for trim in (False, True):
            for a, p in enumerate(out):
                e = ends[a]
                if e is None or len(p) < 3:
                    continue
                tol = tol_scale * (e[6] + e[2]) + 3 * math.hypot(e[7], e[3])
                gap = math.hypot(e[4] - e[0], e[5] - e[1])
                if gap <= (3 * tol if trim else tol) and p.length > 4 * tol:  # (trimmed: ends within 3 tol)
                    cut = _overshoots(p, p, tol) if trim else (len(p) - 1, 0)
                    if cut is not None:
                        q = p.sub(cut[1], cut[0] + 1)
                        out[a] = Piece(q.pts, q.w, q.fp, q.sig, True, "", "")
                        changed = True
                        break
                for b, q in enumerate(out):
                    f = ends[b]
                    if b == a or f is None:
                        continue
                    tol = tol_scale * (e[6] + f[2]) + 3 * math.hypot(e[7], f[3])
                    gap = math.hypot(e[4] - f[0], e[5] - f[1])
                    if gap > (3 * tol if trim else tol):
                        continue
                    cut = _overshoots(p, q, tol) if trim else (len(p) - 1, 0)
                    if cut is not None:
                        head, tail = p.head, q.tail
                        out[a] = _concat([p.sub(0, cut[0] + 1), q.sub(cut[1], len(q))])
                        out[a].head, out[a].tail = head, tail
                        del out[b]
                        changed = True
                        break
                if changed:
                    break
            if changed:
                break
    return out


def _overshoots(p: Piece, q: Piece, tol: float):
    """(i, j): the closest pair of a vertex of ``p``'s last stretch and one of ``q``'s first
    (each ``tol`` long along the piece), when within ``tol`` of each other, leaving each piece
    at least three points; else None."""
    m = _ZONE_MAX
    P = _f64(p.pts[-m:])  # the end zones are a few points long: never walk whole pieces
    Q = _f64(q.pts[:m])
    back = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(P[::-1], axis=0).T))])
    fwd = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(Q, axis=0).T))])
    na = int(np.searchsorted(back, tol, side="right"))
    nb = int(np.searchsorted(fwd, tol, side="right"))
    if p is q:
        na = min(na, len(p) // 3)
        nb = min(nb, len(p) // 3)
    else:
        na = min(na, len(p) - 2)
        nb = min(nb, len(q) - 2)
    if na < 1 or nb < 1:
        return None
    A = P[len(P) - na:]
    d = np.hypot(A[:, None, 0] - Q[None, :nb, 0], A[:, None, 1] - Q[None, :nb, 1])
    i, j = np.unravel_index(int(np.argmin(d)), d.shape)
    if d[i, j] > tol:
        return None
    return len(p) - na + int(i), int(j)


#: At most this many points of each end are searched for an overshoot.
_ZONE_MAX = 64


#: How many joint tolerances from a closed loop a parallel open fragment may run and still be
#: taken as a duplicate of it (misregistered views of one stretch of surface).
ALONGSIDE = 4.0


#: Fragments with fewer points are judged alongside a loop by nearness alone (their tangents are noise).
ALONGSIDE_MIN_WAY = 16


def absorb_alongside_loops(pieces: list, scale: float = ALONGSIDE, outside: str = "absorb") -> list:
    """Drop open pieces that run alongside a closed loop of the plane, the same way, within
    ``scale`` joint tolerances everywhere.

    A loop closed by several views is their consensus; a fragment running parallel to it a
    little beyond the merge tolerance is one view's misregistered (or mixed-pixel) copy of the
    same stretch. Fragments running the other way (the far face of a thin wall) are kept.

    ``outside`` says what becomes of a fragment alongside a loop but outside its material (on
    the side the loop calls empty): ``"absorb"`` it like the others, ``"keep"`` it (the
    views' free space has not judged it yet), or ``"splice"`` it into the loop in place of the
    stretch it runs beside. The model is the union of what the views saw: a surface a view
    measured outside a loop, and no view saw through, is the object's; the loop's stretch
    inside it is a misregistered or short-cut copy.
    """
    if outside not in _OUTSIDE:
        raise InputError(f"outside: {outside!r} is not one of {', '.join(_OUTSIDE)}")
    loops = [q for q in pieces if q.closed and len(q) >= 3]
    if not loops or all(p.closed for p in pieces):
        return pieces
    starts = np.zeros(len(loops) + 1, np.int64)
    np.cumsum([len(q) for q in loops], out=starts[1:])
    P = np.concatenate([q.pts for q in loops]).astype(np.float64)
    flags = np.ones(len(loops), bool)
    reach = max(3.0 * float(q.sig.max()) + float(q.fp.max()) for q in loops)
    out = []
    spliced = {}
    for p in pieces:
        if not p.closed and len(p) >= 2:
            joint = 3.0 * float(np.median(p.sig)) + float(np.median(p.fp)) + reach
            if not any_far(_f64(p.pts), P, starts, flags, scale * joint, _SAME_WAY, ALONGSIDE_MIN_WAY):
                if outside == "absorb" or len(p) < _SPLICE_MIN:
                    continue
                k = _outside_of(p, loops, joint)
                if k is None:
                    continue
                if outside == "keep":
                    out.append(p)
                    continue
                loop = spliced.get(k, loops[k])
                done = _splice(loop, p, scale * joint)
                if done is not None:
                    spliced[k] = done
                continue
        out.append(p)
    if spliced:
        by_id = {id(q): spliced[k] for k, q in enumerate(loops) if k in spliced}
        out = [by_id.get(id(q), q) for q in out]
    return out


_OUTSIDE = ("absorb", "keep", "splice")
#: Fragments with fewer points are absorbed, never spliced (their side of the loop is noise:
#: splicing fragments of 4+ points made 32 bunny loops stray > 0.5 mm, against 27).
_SPLICE_MIN = ALONGSIDE_MIN_WAY


def _outside_of(p: Piece, loops: list, joint: float):
    """The loop that fragment ``p`` runs outside of (most of its points out of that loop's
    material, farther than ``joint`` from it), or None."""
    q = _f64(p.pts)
    mid = q[len(q) // 2]
    k = int(np.argmin([np.min(np.hypot(*(_f64(L.pts) - mid).T)) for L in loops]))
    L = _f64(loops[k].pts)
    inside = _inside_polygon(q, L)
    ccw = 0.5 * float(np.sum(L[:, 0] * np.roll(L[:, 1], -1) - np.roll(L[:, 0], -1) * L[:, 1])) > 0
    out_of_material = inside != ccw  # a CCW outline holds its inside, a CW hole its outside
    d = _distances_to_loop(q, L)
    if np.mean(out_of_material & (d > joint)) > 0.5:
        return k
    return None


def _inside_polygon(q: np.ndarray, L: np.ndarray) -> np.ndarray:
    return shapely.contains_xy(shapely.Polygon(L).buffer(0), q[:, 0], q[:, 1])


def _distances_to_loop(q: np.ndarray, L: np.ndarray) -> np.ndarray:
    return shapely.distance(shapely.points(q), shapely.LinearRing(L))


def _splice(loop: Piece, frag: Piece, reach: float):
    """``loop`` with the stretch between the vertices nearest ``frag``'s ends replaced by
    ``frag`` (which runs the loop's way), or None when that stretch is not one ``frag`` runs
    beside (its ends farther than ``reach``, or much longer than ``frag``)."""
    L = _f64(loop.pts)
    n = len(L)
    d0 = np.hypot(*(L - _f64(frag.pts[0])).T)
    d1 = np.hypot(*(L - _f64(frag.pts[-1])).T)
    i0, i1 = int(np.argmin(d0)), int(np.argmin(d1))
    if d0[i0] > reach or d1[i1] > reach:
        return None
    seg = np.hypot(*(np.roll(L, -1, axis=0) - L).T)
    stretch = (np.cumsum(np.roll(seg, -i0))[(i1 - i0) % n - 1] if (i1 - i0) % n else 0.0)
    if stretch > 2.0 * frag.length + 2.0 * reach or stretch > 0.5 * seg.sum():
        return None
    keep = list((i1 + 1 + np.arange((i0 - i1 - 1) % n)) % n)  # the rest of the loop, its own way
    F = _f64(frag.pts)
    # Loop vertices next to the junctions that would make the outline turn back on itself
    # (the replaced stretch ran inside the fragment's ends) go with the stretch.
    while len(keep) > 2 and np.dot(L[keep[0]] - F[-1], L[keep[1]] - L[keep[0]]) < 0:
        keep.pop(0)
    while len(keep) > 2 and np.dot(L[keep[-1]] - L[keep[-2]], F[0] - L[keep[-1]]) < 0:
        keep.pop()
    if len(keep) < 3:
        return None
    keep = np.array(keep)
    rest = Piece(loop.pts[keep], loop.w[keep], loop.fp[keep], loop.sig[keep])
    return _concat([frag, rest], closed=True)
