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

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from ..geometry.polyline import segment_distance

__all__ = ["Piece", "merge_curve", "close_small_gaps"]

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

    __slots__ = ("pts", "w", "fp", "sig", "closed", "head", "tail")

    def __init__(self, pts, w, fp, sig=None, closed=False, head="missing", tail="missing"):
        self.pts = np.asarray(pts)
        self.w = np.asarray(w)
        self.fp = np.asarray(fp)
        # position sigma across the contour; without one, that of the weights
        self.sig = 1.0 / np.sqrt(np.asarray(self.w, float)) if sig is None else np.asarray(sig)
        self.closed = bool(closed)
        self.head = head  # end reason at the first point
        self.tail = tail  # end reason at the last point

    @property
    def nbytes(self) -> int:
        return self.pts.nbytes + self.w.nbytes + self.fp.nbytes + self.sig.nbytes

    def compact(self, tolerance: float = 0.0) -> "Piece":
        """Store in float32/float16; a closed loop first drops vertices within ``tolerance``
        of the polyline through the others (Douglas-Peucker)."""
        pts, w, fp = self.pts, self.w, self.fp
        if pts.dtype == np.float32 and w.dtype == np.float32:
            return self  # untouched since it was last compacted
        if self.closed and tolerance > 0 and len(pts) > 8:
            keep = _simplify_closed(np.asarray(pts, float), tolerance)
            pts, w, fp, sig = pts[keep], w[keep], fp[keep], self.sig[keep]
        else:
            sig = self.sig
        self.pts = np.ascontiguousarray(pts, np.float32)
        self.w = np.ascontiguousarray(w, np.float32)
        self.fp = np.ascontiguousarray(fp, np.float16)
        self.sig = np.ascontiguousarray(sig, np.float16)
        return self

    def __len__(self):
        return len(self.pts)

    @property
    def length(self) -> float:
        q = np.vstack([self.pts, self.pts[:1]]) if self.closed else self.pts
        return float(np.linalg.norm(np.diff(q, axis=0), axis=1).sum()) if len(q) > 1 else 0.0

    def copy(self) -> "Piece":
        return Piece(self.pts.copy(), self.w.copy(), self.fp.copy(), self.sig.copy(), self.closed, self.head,
                     self.tail)

    def sub(self, a: int, b: int) -> "Piece":
        """Points a..b-1 as an open piece (ends inherit where they are the piece's own ends)."""
        return Piece(self.pts[a:b], self.w[a:b], self.fp[a:b], self.sig[a:b], False,
                     self.head if a == 0 else "missing", self.tail if b == len(self) else "missing")


def _concat(parts, closed=False):
    parts = [p for p in parts if len(p)]
    head = parts[0].head
    tail = parts[-1].tail
    return Piece(np.vstack([np.asarray(p.pts, float) for p in parts]),
                 np.concatenate([np.asarray(p.w, float) for p in parts]),
                 np.concatenate([np.asarray(p.fp, float) for p in parts]),
                 np.concatenate([np.asarray(p.sig, float) for p in parts]), closed,
                 head if not closed else "", tail if not closed else "")


def _tangents(pts, closed):
    n = len(pts)
    if n < 2:
        return np.zeros((n, 2))
    if closed:
        t = np.roll(pts, -1, axis=0) - np.roll(pts, 1, axis=0)
    else:
        t = np.empty_like(pts)
        t[1:-1] = pts[2:] - pts[:-2]
        t[0] = pts[1] - pts[0]
        t[-1] = pts[-1] - pts[-2]
    norm = np.linalg.norm(t, axis=1, keepdims=True)
    return t / np.where(norm > 0, norm, 1.0)


def _smooth_runs(flags: np.ndarray) -> np.ndarray:
    """Flip runs shorter than _MIN_RUN that sit between two runs of the other kind."""
    f = flags.copy()
    n = len(f)
    if n < 2 * _MIN_RUN:
        return f
    edges = np.flatnonzero(np.diff(f.astype(np.int8))) + 1
    bounds = np.concatenate([[0], edges, [n]])
    for a, b in zip(bounds[:-1], bounds[1:]):
        if b - a < _MIN_RUN and a > 0 and b < n:
            f[a:b] = not f[a]
    return f


def _project(points, poly):
    """Closest points on polyline ``poly`` (M, 2) to ``points`` (P, 2).

    Returns (closest (P, 2), segment index (P,), parameter t (P,), distance (P,)).
    The nearest vertex (a KD-tree) picks the two candidate segments around it.
    """
    m = len(poly)
    _, v = cKDTree(poly).query(points)
    s0 = np.clip(v - 1, 0, m - 2)
    s1 = np.clip(v, 0, m - 2)
    out = []
    for s in (s0, s1):
        a = poly[s]
        ab = poly[s + 1] - a
        L2 = np.einsum("ij,ij->i", ab, ab)
        t = np.clip(np.einsum("ij,ij->i", points - a, ab) / np.where(L2 > 0, L2, 1.0), 0, 1)
        c = a + t[:, None] * ab
        out.append((c, s, t, np.linalg.norm(points - c, axis=1)))
    pick = out[1][3] < out[0][3]
    closest = np.where(pick[:, None], out[1][0], out[0][0])
    seg = np.where(pick, out[1][1], out[0][1])
    t = np.where(pick, out[1][2], out[0][2])
    d = np.where(pick, out[1][3], out[0][3])
    return closest, seg, t, d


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
    # Nearest existing point for every new point, over all pieces of the plane.
    all_pts = np.vstack([p.pts for p in open_or_closed])
    owner = np.concatenate([np.full(len(p), k) for k, p in enumerate(open_or_closed)])
    local = np.concatenate([np.arange(len(p)) for p in open_or_closed])
    _, nearest = cKDTree(all_pts).query(new.pts)
    piece_of = owner[nearest]
    index_of = local[nearest]
    t_new = _tangents(new.pts, False)
    t_all = np.vstack([_tangents(p.pts, p.closed) for p in open_or_closed])
    # Each vertex's neighbours along its own piece (global indices; ends point to themselves).
    starts = np.cumsum([0] + [len(p) for p in open_or_closed])
    prev = np.arange(len(all_pts)) - 1
    nxt = np.arange(len(all_pts)) + 1
    for k, p in enumerate(open_or_closed):
        a, b = starts[k], starts[k + 1]
        prev[a] = b - 1 if p.closed else a
        nxt[b - 1] = a if p.closed else b - 1
    g = nearest
    dist = np.minimum(segment_distance(new.pts, all_pts[prev[g]], all_pts[g]),
                      segment_distance(new.pts, all_pts[g], all_pts[nxt[g]]))
    sig_all = np.concatenate([p.sig for p in open_or_closed])
    fp_all = np.concatenate([p.fp for p in open_or_closed])
    tol = 3.0 * np.hypot(new.sig, sig_all[g]) + new.fp + fp_all[g]
    # Tangents of a fragment of a few points say little: there, nearness alone decides.
    same_way = (np.einsum("ij,ij->i", t_new, t_all[g]) > _SAME_WAY) | (len(new) < 5)
    overlap = _smooth_runs((dist <= tol) & same_way)
    # A run of overlap must stay with one piece: split runs where the nearest piece changes.
    runs = []  # (is_overlap, piece index or -1, i0, i1)
    i = 0
    n = len(new)
    while i < n:
        j = i
        if overlap[i]:
            k = piece_of[i]
            j += 1
            # stay with one piece; cut where the curve passes from its tail onto its own head
            size = len(open_or_closed[k])
            while j < n and overlap[j] and piece_of[j] == k and not (
                    not open_or_closed[k].closed and size > 8 * _END_SLACK
                    and index_of[j - 1] >= size - 1 - _END_SLACK and index_of[j] <= _END_SLACK):
                j += 1
            runs.append((True, int(k), i, j))
        else:
            while j < n and not overlap[j]:
                j += 1
            runs.append((False, -1, i, j))
        i = j
    # Fold the overlapping observations into the existing points.
    for is_ov, k, i0, i1 in runs:
        if is_ov and i1 - i0 >= 2:
            _fold(open_or_closed[k], new, i0, i1)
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
    for is_ov, k, i0, i1 in runs:
        if not is_ov:
            free = new.sub(max(i0 - 1, 0), min(i1 + 1, n))
            free.head = "missing" if i0 > 0 else new.head
            free.tail = "missing" if i1 < n else new.tail
            new_length += new.sub(i0, i1).length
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


def _fold(p: Piece, new: Piece, i0: int, i1: int) -> None:
    """Weighted average of piece p's points with the new observation's stretch i0..i1."""
    seg = new.pts[max(i0 - 1, 0):min(i1 + 1, len(new))]
    wseg = new.w[max(i0 - 1, 0):min(i1 + 1, len(new))]
    if len(seg) < 2:
        return
    pts = np.array(p.pts, float)  # a private copy: piece arrays may be views shared with others
    sig = np.asarray(p.sig, float)
    fp = np.asarray(p.fp, float)
    tol = 3.0 * np.hypot(sig, np.median(new.sig)) + fp + np.median(new.fp)
    # Only points within their tolerance of the stretch's bounding box can be covered by it.
    lo, hi = seg.min(axis=0), seg.max(axis=0)
    near = np.all((pts >= lo - tol[:, None]) & (pts <= hi + tol[:, None]), axis=1)
    if not near.any():
        return
    closest, s, t, d = _project(pts[near], seg)
    covered = (d <= tol[near]) & ~(((s == 0) & (t == 0)) | ((s == len(seg) - 2) & (t == 1)))
    if not covered.any():
        return
    wq = np.where(covered, (1 - t) * wseg[s] + t * wseg[np.minimum(s + 1, len(wseg) - 1)], 0.0)
    w = np.asarray(p.w, float)
    total = w.copy()
    total[near] += wq
    pts[near] = (pts[near] * w[near, None] + closest * wq[:, None]) / total[near, None]
    p.pts = pts
    p.sig = np.sqrt(1.0 / total)
    p.w = total


def _simplify_closed(pts: np.ndarray, tol: float) -> np.ndarray:
    """Indices of a closed polyline's vertices kept by Douglas-Peucker at ``tol``."""
    return np.flatnonzero(_dp_closed(np.ascontiguousarray(pts, np.float64), float(tol)))


@njit(cache=True)
def _dp_closed(pts, tol):
    n = pts.shape[0]
    keep = np.zeros(n, np.bool_)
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
    stack = np.empty((2 * n + 4, 2), np.int64)
    top = 0
    stack[top, 0], stack[top, 1] = 0, far
    top += 1
    stack[top, 0], stack[top, 1] = far, n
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
        # cheap test first: a piece far (beyond any tolerance plus a segment) from the others is not redundant
        pts = np.vstack([q.pts for q in others]).astype(float)
        reach = max(float(np.max(3.0 * np.asarray(q.sig, float) + 2.0 * np.asarray(q.fp, float))) for q in others)
        seg = max(float(np.max(np.linalg.norm(np.diff(np.asarray(q.pts, float), axis=0), axis=1))) for q in others)
        if cKDTree(pts).query(np.asarray(p.pts, float))[0].max() > 3.0 * np.max(p.sig) + 2.0 * np.max(p.fp) + reach + seg:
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
    """Close a piece whose tail lies within its ends' tolerance of its own head; join tail-to-head neighbours."""
    out = list(pieces)
    changed = True
    while changed:
        changed = False
        for a, p in enumerate(out):
            if p.closed or len(p) < 3:
                continue
            tol = tol_scale * (p.fp[-1] + p.fp[0]) + 3 * np.hypot(p.sig[-1], p.sig[0])
            if np.linalg.norm(p.pts[-1] - p.pts[0]) <= tol and p.length > 4 * tol:
                out[a] = Piece(p.pts, p.w, p.fp, p.sig, True, "", "")
                changed = True
                break
            for b, q in enumerate(out):
                if b == a or q.closed or len(q) < 2:
                    continue
                tol = tol_scale * (p.fp[-1] + q.fp[0]) + 3 * np.hypot(p.sig[-1], q.sig[0])
                if np.linalg.norm(p.pts[-1] - q.pts[0]) <= tol:
                    out[a] = _concat([p, q])
                    del out[b]
                    changed = True
                    break
            if changed:
                break
    return out
