"""Numba kernels of the first tidy rule, :func:`~crossview.model.tidy.close_small_gaps`, for
every plane a view's merge grew, in the merge's own arena (no input checks;
:func:`crossview.model.pieces.merge_view` stacks and unpacks).

:func:`finish_view` takes the arena and piece table the merge kernel
(:func:`~crossview.model._merge_walk.merge_view`) leaves and, per plane the view grew, closes
and joins its pieces as close_small_gaps does, in the same order and with the same tests. One
test it does not make: whether a stretch cut off a loop is a *spur* (most of it outside the
loop's material, a polygon test shapely makes). Where that test would decide, the plane is
left as the merge left it and marked for close_small_gaps in Python; the pieces, plane by
plane, are the same either way.

Beside the merge's table columns (:mod:`~crossview.model._merge_walk`), a piece closed on
itself from an input piece nothing touched is marked ``touched = 2`` with its rows relative
to that input piece: Python then makes it from the input's own arrays, as close_small_gaps
makes it (a view of them, stored values and dtypes kept, so that the compaction treats it as
it treats close_small_gaps' piece).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._absorb_screen import first_redundant
from ._merge_walk import CLOSED, HEAD, ORIGIN, START, STOP, TAIL, TOUCHED, concat_rows, gather_rows

#: At most this many points of each end are searched for an overshoot.
ZONE_MAX = 64
#: A spur (an end's stretch that leaves the loop and ends in nothing) is at most this many
#: join tolerances long, measured along the piece.
SPUR = 8.0
#: ... and at most this share of the piece's length (a small loop is not a spur's stem).
SPUR_SHARE = 0.1
#: Ends join within this many footprints of each other (plus three sigmas: tidy._join_tol).
TOL_SCALE = 2.0

#: The plane states :func:`finish_view` returns: left as it was (the view did not grow it),
#: closed here, left for close_small_gaps in Python.
KEPT, CLOSED_HERE, TO_PYTHON = 0, 1, 2
#: :func:`finish_view`'s first redundant piece of a plane it did not close.
NOT_SCREENED = -2
#: ``touched`` of a piece closed on itself from an input piece nothing touched (rows relative
#: to that piece).
_SUB = 2


@njit(cache=True, nogil=True)
def join_screen(E, scale, new, sizes, self_tol, self_gap, spur):
    """close_small_gaps' screen of one pass over a plane's pieces: (gaps, tols) as
    :func:`pair_gaps` makes them, a gap between two unchanged pieces inf (judged before);
    and per pass (row 0: joins, row 1: trimmed overshoots) which pieces may close on
    themselves (``own``) and which have anything to try (``todo``: ``own``, or a head within
    the pass's reach of their tail); pieces of fewer than three points have neither."""
    gaps, tols = pair_gaps(E, scale)
    n = E.shape[0]
    for a in range(n):
        if not new[a]:
            for b in range(n):
                if not new[b]:
                    gaps[a, b] = np.inf
    own = np.zeros((2, n), np.bool_)
    todo = np.zeros((2, n), np.bool_)
    for trim in range(2):
        for a in range(n):
            if sizes[a] < 3:
                continue
            reach = (spur + 1) * self_tol[a] if trim else self_tol[a]
            own[trim, a] = new[a] and self_gap[a] <= reach
            hit = own[trim, a]
            for b in range(n):
                if hit:
                    break
                hit = gaps[a, b] <= (3 * tols[a, b] if trim else tols[a, b])
            todo[trim, a] = hit
    return gaps, tols, own, todo


@njit(cache=True, nogil=True)
def pair_gaps(E, scale):
    """(gaps, tols) (n, n) from the pieces' end rows (tidy._ends_rows): the distance from
    piece a's tail to piece b's head and their join tolerance (tidy._join_tol, with
    np.hypot); gaps inf where a == b, and both gaps inf and tolerances -inf where either
    piece has no ends."""
    n = E.shape[0]
    gaps = np.full((n, n), np.inf)
    tols = np.full((n, n), -np.inf)
    for a in range(n):
        for b in range(n):
            # (NaN anywhere, as in a row without ends, leaves the defaults: np.minimum keeps it)
            t = scale * (E[a, 6] + E[b, 2]) + 3 * np.hypot(np.minimum(E[a, 7], E[a, 6]), np.minimum(E[b, 3], E[b, 2]))
            if np.isfinite(t):
                tols[a, b] = t
            if a != b:
                g = np.hypot(E[a, 4] - E[b, 0], E[a, 5] - E[b, 1])
                if np.isfinite(g):
                    gaps[a, b] = g
    return gaps, tols


@njit(cache=True)
def overshoot_kernel(P, Q, tol, reach, np_, nq, same):
    """tidy._overshoots on the end zones: P the last points of p, Q the first of q (at most
    ZONE_MAX each); (-1, -1) for none."""
    # points of P's last stretch: walking back from its end while the path is within tol
    na = 0
    acc = 0.0
    k = P.shape[0] - 1
    while k > 0:
        acc += np.sqrt((P[k, 0] - P[k - 1, 0]) ** 2 + (P[k, 1] - P[k - 1, 1]) ** 2)
        if acc > tol:
            break
        na += 1
        k -= 1
    na += 1  # the end point itself (searchsorted(back, tol, "right") counts it)
    nb = 0
    acc = 0.0
    for k in range(Q.shape[0] - 1):
        acc += np.sqrt((Q[k + 1, 0] - Q[k, 0]) ** 2 + (Q[k + 1, 1] - Q[k, 1]) ** 2)
        if acc > reach:
            break
        nb += 1
    nb += 1
    na = min(na, P.shape[0])
    nb = min(nb, Q.shape[0])
    if same:
        na = min(na, np_ // 3)
        nb = min(nb, np_ // 3)
    else:
        na = min(na, np_ - 2)
        nb = min(nb, nq - 2)
    if na < 1 or nb < 1:
        return -1, -1
    best = np.inf
    bi = -1
    bj = -1
    for a in range(P.shape[0] - na, P.shape[0]):
        for b in range(nb):
            d = np.sqrt((P[a, 0] - Q[b, 0]) ** 2 + (P[a, 1] - Q[b, 1]) ** 2)
            if d < best:
                best = d
                bi = a
                bj = b
    if best > tol:
        return -1, -1
    return np_ - P.shape[0] + bi, bj


# (the small helpers are inlined: finish_view compiled in 13 s so, 15-16 s without)
@njit(cache=True, nogil=True, inline="always")
def _zone(arena, a, b, backwards):
    """Points a:b of the arena as a fresh (m, 2) array, in reverse order when ``backwards``."""
    Z = np.empty((b - a, 2))
    for i in range(b - a):
        r = b - 1 - i if backwards else a + i
        Z[i, 0] = arena[r, 0]
        Z[i, 1] = arena[r, 1]
    return Z


@njit(cache=True, nogil=True, inline="always")
def _overshoots(arena, p0, p1, q0, q1, tol, reach, same):
    """tidy._overshoots of the pieces at rows p0:p1 and q0:q1."""
    m = ZONE_MAX
    P = _zone(arena, max(p1 - m, p0), p1, False)
    Q = _zone(arena, q0, min(q0 + m, q1), False)
    return overshoot_kernel(P, Q, tol, reach, p1 - p0, q1 - q0, same)


@njit(cache=True, nogil=True)
def _spur_to_judge(arena, p0, p1, tol, spur, spur_share, length):
    """Whether tidy._spur_cut of the piece at rows p0:p1 reaches its polygon test: an end's
    last stretch meets the piece near the other end, cutting off two points or more."""
    n = p1 - p0
    if n < 9:
        return False
    reach = min(spur * tol, spur_share * length)
    m = ZONE_MAX
    for side in range(2):
        if side == 0:
            P = _zone(arena, max(p1 - m, p0), p1, False)
            Q = _zone(arena, p0, min(p0 + m, p1), False)
        else:  # (the reversed piece: its last points are the piece's first, backwards)
            P = _zone(arena, p0, min(p0 + m, p1), True)
            Q = _zone(arena, max(p1 - m, p0), p1, True)
        i, j = overshoot_kernel(P, Q, tol, reach, n, n, True)
        if i >= 0 and j >= 2:  # (the spur's points: j either way)
            return True
    return False


@njit(cache=True, nogil=True, inline="always")
def _doubles_back(arena, p0, p1, q0, q1, slack):
    """tidy._doubles_back of the pieces at rows p0:p1 and q0:q1."""
    gx, gy = arena[q0, 0] - arena[p1 - 1, 0], arena[q0, 1] - arena[p1 - 1, 1]
    k = min(3, p1 - p0 - 1)
    tx, ty = arena[p1 - 1, 0] - arena[p1 - 1 - k, 0], arena[p1 - 1, 1] - arena[p1 - 1 - k, 1]
    k = min(3, q1 - q0 - 1)
    hx, hy = arena[q0 + k, 0] - arena[q0, 0], arena[q0 + k, 1] - arena[q0, 1]
    back_t = (gx * tx + gy * ty) < -slack * math.hypot(tx, ty)
    back_h = (gx * hx + gy * hy) < -slack * math.hypot(hx, hy)
    return back_t and back_h


@njit(cache=True, nogil=True, inline="always")
def _length(arena, a, b):
    """The open polyline's length through points a:b (kernels.polyline_length's sum)."""
    total = 0.0
    for i in range(a, b - 1):
        total += np.sqrt((arena[i + 1, 0] - arena[i, 0]) ** 2 + (arena[i + 1, 1] - arena[i, 1]) ** 2)
    return total


@njit(cache=True, nogil=True, inline="always")
def _join_tol(E, a, b, scale):
    """tidy._join_tol from piece a's tail to piece b's head (end rows E)."""
    return scale * (E[a, 6] + E[b, 2]) + 3 * math.hypot(min(E[a, 7], E[a, 6]), min(E[b, 3], E[b, 2]))


@njit(cache=True, nogil=True)
def _close_plane(arena, used, work, fresh, scale, spur, spur_share, empty):
    """close_small_gaps of one plane's pieces (table rows ``work``, ``fresh`` a flag each):
    (table, base, arena, used, done); ``done`` False where a spur's polygon test would decide
    (the table then is the input's). A piece closed from an input piece nothing touched is
    marked ``_SUB``, its rows still the arena's; ``base`` holds that input's first row."""
    out = work.copy()
    fr = fresh.copy()
    base = np.zeros(out.shape[0], np.int64)  # (an input piece's first row, for a piece closed from it)
    n = out.shape[0]
    changed = True
    while changed:
        changed = False
        E = np.full((n, 8), np.nan)
        sizes = np.empty(n, np.int64)
        self_tol = np.full(n, -np.inf)
        self_gap = np.full(n, np.inf)
        for a in range(n):
            s0, s1 = out[a, START], out[a, STOP]
            sizes[a] = s1 - s0
            if out[a, CLOSED] == 0 and s1 - s0 >= 2:
                t = s1 - 1  # (the rows' columns: x, y, weight, footprint, sigma)
                E[a, 0], E[a, 1], E[a, 2], E[a, 3] = arena[s0, 0], arena[s0, 1], arena[s0, 3], arena[s0, 4]
                E[a, 4], E[a, 5], E[a, 6], E[a, 7] = arena[t, 0], arena[t, 1], arena[t, 3], arena[t, 4]
                self_tol[a] = _join_tol(E, a, a, scale)
                self_gap[a] = math.hypot(E[a, 4] - E[a, 0], E[a, 5] - E[a, 1])
        gaps, tols, owns, todos = join_screen(E, scale, fr[:n], sizes, self_tol, self_gap, spur)
        for trim in range(2):
            for a in range(n):
                if not todos[trim, a]:
                    continue
                p0, p1 = out[a, START], out[a, STOP]
                tol, gap = self_tol[a], self_gap[a]
                if owns[trim, a] and _length(arena, p0, p1) > 4 * tol:
                    i, j = -1, -1
                    if not trim:
                        if not _doubles_back(arena, p0, p1, p0, p1, E[a, 2] + E[a, 6]):
                            i, j = p1 - p0 - 1, 0
                    else:  # overshoots: ends within 3 tol; a spur's tip within its length of the other end
                        if gap <= 3 * tol:
                            i, j = _overshoots(arena, p0, p1, p0, p1, tol, tol, True)
                        if i < 0 and _spur_to_judge(arena, p0, p1, tol, spur, spur_share, _length(arena, p0, p1)):
                            return work.copy(), np.zeros(work.shape[0], np.int64), arena, used, False
                    if i >= 0:
                        if out[a, ORIGIN] >= 0 and out[a, TOUCHED] == 0:
                            base[a] = p0  # (made from the input piece's own arrays)
                            out[a, TOUCHED] = _SUB
                        elif out[a, TOUCHED] != _SUB:
                            out[a, ORIGIN] = -1
                        out[a, START], out[a, STOP] = p0 + j, p0 + i + 1
                        out[a, CLOSED], out[a, HEAD], out[a, TAIL] = 1, empty, empty
                        fr[a] = True
                        changed = True
                        break
                # the heads near enough to this tail
                for b in range(n):
                    if not (gaps[a, b] <= (3 * tols[a, b] if trim else tols[a, b])):
                        continue
                    q0, q1 = out[b, START], out[b, STOP]
                    tol = _join_tol(E, a, b, scale)
                    i, j = -1, -1
                    if trim:
                        i, j = _overshoots(arena, p0, p1, q0, q1, tol, tol, False)
                    elif not _doubles_back(arena, p0, p1, q0, q1, E[a, 6] + E[b, 2]):
                        i, j = p1 - p0 - 1, 0
                    if i >= 0:
                        head, tail = out[a, HEAD], out[b, TAIL]
                        arena, used, start = concat_rows(arena, used, p0, p0 + i + 1, q0 + j, q1)
                        out[a, START], out[a, STOP], out[a, CLOSED] = start, used, 0
                        out[a, HEAD], out[a, TAIL], out[a, ORIGIN], out[a, TOUCHED] = head, tail, -1, 0
                        fr[a] = True
                        for c in range(b, n - 1):
                            for col in range(7):
                                out[c, col] = out[c + 1, col]
                            fr[c] = fr[c + 1]
                            base[c] = base[c + 1]
                        n -= 1
                        changed = True
                        break
                if changed:
                    break
            if changed:
                break
    return out[:n].copy(), base[:n].copy(), arena, used, True


@njit(cache=True, nogil=True)
def finish_view(arena, used, table, slot_out, slot_len, slot_pieces, fresh, close, scale, spur, spur_share, empty):
    """The merge kernel's result as the caller unpacks it: with ``close``, every plane (slot)
    the view grew (new contour, or its pieces no longer the input's, in order) closed and
    joined as close_small_gaps does (``fresh``: a flag per input piece, changed since the last
    tidy); then the pieces made or changed gathered as contiguous columns (points, weights,
    footprints, sigmas), the table's ranges into them (a piece marked ``_SUB``: into its input
    piece). Returns the columns, the table, slot_out, each slot's state (KEPT,
    CLOSED_HERE or TO_PYTHON) and, for a slot closed here, the piece absorb_redundant's loop
    starts its work at (:func:`~crossview.model._absorb_screen.first_redundant`; -1: none),
    else NOT_SCREENED."""
    S = slot_out.shape[0] - 1
    state = np.zeros(S, np.int64)
    first = np.full(S, NOT_SCREENED, np.int64)
    if close:
        # (closing and joining never adds a piece: the planes' tables fit in the table's rows)
        merged = np.empty_like(table)
        m = 0
        lo = 0
        for s in range(S):
            hi = slot_out[s + 1]  # (its rows in the merge's table; slot_out[s + 1] becomes its end in merged)
            rows = table[lo:hi]
            lo = hi
            K = rows.shape[0]
            same = K == slot_pieces[s + 1] - slot_pieces[s]
            for i in range(K):
                same = same and rows[i, ORIGIN] == slot_pieces[s] + i
            if slot_len[s] > 0 or not same:
                fr = np.ones(K, np.bool_)
                for i in range(K):
                    if rows[i, ORIGIN] >= 0 and rows[i, TOUCHED] == 0:
                        fr[i] = fresh[rows[i, ORIGIN]]
                closed, base, arena, used, done = _close_plane(arena, used, rows, fr, scale, spur, spur_share, empty)
                state[s] = CLOSED_HERE if done else TO_PYTHON
                if done:
                    # (absorb_redundant's screen, on the pieces as the caller will hold them: a
                    # piece is changed unless it is an input piece nothing touched)
                    fr = np.ones(closed.shape[0], np.bool_)
                    for i in range(closed.shape[0]):
                        if closed[i, ORIGIN] >= 0 and closed[i, TOUCHED] == 0:
                            fr[i] = fresh[closed[i, ORIGIN]]
                    first[s] = first_redundant(arena, closed, fr)
                for a in range(closed.shape[0]):
                    if closed[a, TOUCHED] == _SUB:
                        closed[a, START] -= base[a]
                        closed[a, STOP] -= base[a]
                rows = closed
            for i in range(rows.shape[0]):
                for col in range(7):
                    merged[m, col] = rows[i, col]
                m += 1
            slot_out[s + 1] = m
        table = merged[:m]
    pick = np.empty(table.shape[0], np.bool_)
    for i in range(table.shape[0]):
        pick[i] = table[i, ORIGIN] < 0 or table[i, TOUCHED] == 1
    P, Pw, Pfp, Psig, starts = gather_rows(arena, table, pick)
    for i in range(table.shape[0]):
        if table[i, TOUCHED] != _SUB:
            table[i, START], table[i, STOP] = starts[i], starts[i + 1]
    return P, Pw, Pfp, Psig, table, slot_out, state, first
