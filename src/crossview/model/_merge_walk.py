"""Numba kernel of a view's merge: every plane's new curves into its pieces in one call (no
input checks; :func:`crossview.model.pieces.merge_view` checks, stacks and unpacks).

A plane's pieces live as row ranges of one growing *arena*, an (R, 5) float64 array of points,
weights, footprints and sigmas. Each new curve is merged as :func:`~crossview.model.pieces.merge_curve`
describes: the pieces stacked back to back, classified and folded by
:func:`~crossview.model._kernels.merge_core`, then the runs walked (:func:`_walk`). A piece taken
from another (a *sub*) is a narrower range of the same rows; a joined one (a *concat*) is a copy
of its parts at the arena's end.

A plane's pieces are rows of a (K, 7) int64 table: their rows in the arena (start, stop), closed
flag, end codes (head, tail: ``missing`` and ``empty`` given by the caller), *origin* (the index
of the input piece it still is, or -1 for a piece made during the merge) and whether an overlap
run touched it (its points then as the fold left them). The caller keeps an untouched input
piece as it was, gives a touched one the folded points, weights and sigmas, and makes the
others anew.

(Rows are copied element by element, and a plane's pieces kept as one arena and one table
rather than a column each: written with slice assignments, whose error messages numba
compiles, and a returned array a column, the kernel compiled in 20 s beside the 5 s of the
merge kernel it calls; so, in 15 s.)
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._kernels import merge_core, polyline_length

# the piece table's columns
START, STOP, CLOSED, HEAD, TAIL, ORIGIN, TOUCHED = range(7)


@njit(cache=True, nogil=True)
def _room(arena, used, need):
    """The arena with room for ``need`` more rows after ``used`` (doubled when full)."""
    if used + need <= arena.shape[0]:
        return arena
    cap = max(2 * arena.shape[0], used + need)
    bigger = np.empty((cap, 5))
    _copy_rows(bigger, 0, arena, 0, used)
    return bigger


@njit(cache=True, nogil=True)
def _copy_rows(dst, at, src, a, b):
    """Rows a:b of ``src`` into ``dst`` from row ``at`` on, element by element (a slice
    assignment compiles numba's shape-mismatch messages: seconds of a first run)."""
    for i in range(a, b):
        for j in range(src.shape[1]):
            dst[at, j] = src[i, j]
        at += 1
    return at


@njit(cache=True, nogil=True)
def _slice(a, b, n):
    """Python's ``[a:b]`` bounds on a sequence of ``n``: (start, stop), stop >= start."""
    if a < 0:
        a = max(a + n, 0)
    if b < 0:
        b = max(b + n, 0)
    a = min(a, n)
    b = min(b, n)
    return a, max(a, b)


@njit(cache=True, nogil=True)
def concat_rows(arena, used, a0, a1, b0, b1):
    """Rows a0:a1 then b0:b1 as one new range at the arena's end: (arena, used, start)."""
    arena = _room(arena, used, (a1 - a0) + (b1 - b0))
    start = used
    used = _copy_rows(arena, used, arena, a0, a1)
    used = _copy_rows(arena, used, arena, b0, b1)
    return arena, used, start


@njit(cache=True, nogil=True)
def _walk(work, u0, n, head, tail, runs, index_of, npts, arena, used, end_slack, missing, empty):
    """Walk a new curve's runs in order: a free run after an overlap that reached a piece's
    tail extends that piece; one before an overlap that starts at a piece's head extends the
    head; an overlap reaching another piece's head from a chain joins the two, its own head
    closes the loop; a free run touching nothing stands alone. Whether an overlap reaches a
    head or tail is judged on the pieces as they were before this curve (``work``,
    ``index_of``), shifted by what the walk prepended (``shift``).

    The curve is copied at rows ``u0:u0 + n`` (its free runs are ranges of that copy). Returns
    the pieces after it (two points or more), the new contour's length and the arena."""
    K = work.shape[0]
    R = runs.shape[0]
    res = np.empty((K + R + 1, 7), np.int64)
    _copy_rows(res, 0, work, 0, K)
    alive = np.ones(K + R + 1, np.bool_)
    shift = np.zeros(K, np.int64)
    joined_into = np.full(K, -1, np.int64)
    count = K
    grown = 0.0
    chain = -1
    pending = np.zeros((1, 7), np.int64)
    has_pending = False
    for r in range(R):
        is_ov, k, i0, i1 = runs[r, 0], runs[r, 1], runs[r, 2], runs[r, 3]
        if is_ov == 0:
            fs, fe = u0 + max(i0 - 1, 0), u0 + min(i1 + 1, n)
            ft = missing if i1 < n else tail
            grown += polyline_length(npts[i0:i1], False)
            if chain >= 0:
                # extends the chain's piece: concat(it, free.sub(1, len(free))), its tail the run's
                a, b = _slice(1, fe - fs, fe - fs)
                arena, used, start = concat_rows(arena, used, res[chain, START], res[chain, STOP], fs + a, fs + b)
                res[chain, START], res[chain, STOP], res[chain, CLOSED] = start, used, 0
                res[chain, TAIL], res[chain, ORIGIN] = ft, -1
            else:
                pending[0, START], pending[0, STOP], pending[0, CLOSED] = fs, fe, 0
                pending[0, HEAD], pending[0, TAIL], pending[0, ORIGIN], pending[0, TOUCHED] = (
                    missing if i0 > 0 else head), ft, -1, 0
                has_pending = True
            continue
        j0 = index_of[i0]
        j1 = index_of[i1 - 1]
        open_k = work[k, CLOSED] == 0
        at_head = open_k and j0 <= end_slack
        at_tail = open_k and j1 >= work[k, STOP] - work[k, START] - 1 - end_slack
        if not alive[k]:
            # k was joined onto another piece earlier in this walk: its tail is that piece's
            if has_pending:
                _copy_rows(res, count, pending, 0, 1)
                count += 1
                has_pending = False
            chain = joined_into[k] if (at_tail and joined_into[k] == chain) else -1
            continue
        if has_pending:
            if at_head and chain < 0 and shift[k] > 0:
                pass  # k's head was extended earlier in this walk: this run lies along what it covers
            elif at_head and chain < 0:
                # extends k's head: concat(pending.sub(0, len - 1), k.sub(j0, len)), its head the run's
                L = pending[0, STOP] - pending[0, START]
                a, b = _slice(0, L - 1, L)
                Lk = res[k, STOP] - res[k, START]
                c, d = _slice(j0, Lk, Lk)
                arena, used, start = concat_rows(arena, used, pending[0, START] + a, pending[0, START] + b,
                                             res[k, START] + c, res[k, START] + d)
                # (an empty part drops out: with none of k left, the tail is the run's sub's)
                res[k, TAIL] = res[k, TAIL] if d > c else missing
                res[k, START], res[k, STOP], res[k, CLOSED] = start, used, 0
                res[k, HEAD], res[k, ORIGIN] = pending[0, HEAD], -1
                shift[k] += L - 1 - j0
            else:
                _copy_rows(res, count, pending, 0, 1)
                count += 1
            has_pending = False
        if chain >= 0 and at_head:
            Lk = res[k, STOP] - res[k, START]
            a, b = _slice(j0 + shift[k] + 1, Lk, Lk)
            if chain == k:
                # back at its own head: the loop, without the head points observed again
                res[k, START], res[k, STOP] = res[k, START] + a, res[k, START] + b
                res[k, CLOSED], res[k, HEAD], res[k, TAIL], res[k, ORIGIN] = 1, empty, empty, -1
                chain = -1
                continue
            # the chain's piece reached this piece's head: join them
            arena, used, start = concat_rows(arena, used, res[chain, START], res[chain, STOP], res[k, START] + a,
                                         res[k, START] + b)
            res[chain, START], res[chain, STOP], res[chain, CLOSED] = start, used, 0
            res[chain, TAIL], res[chain, ORIGIN] = res[k, TAIL], -1
            alive[k] = False
            joined_into[k] = chain
            chain = chain if at_tail else -1
            continue
        chain = k if at_tail else -1
    if has_pending:
        _copy_rows(res, count, pending, 0, 1)
        count += 1
    m = 0
    for i in range(count):
        if alive[i] and res[i, STOP] - res[i, START] >= 2:
            for j in range(7):
                res[m, j] = res[i, j]
            m += 1
    return res[:m], grown, arena, used


@njit(cache=True, nogil=True)
def _two_or_more(work):
    """The table's pieces of two points or more (itself when all are)."""
    m = 0
    for i in range(work.shape[0]):
        m += work[i, STOP] - work[i, START] >= 2
    if m == work.shape[0]:
        return work
    out = np.empty((m, 7), np.int64)
    m = 0
    for i in range(work.shape[0]):
        if work[i, STOP] - work[i, START] >= 2:
            m = _copy_rows(out, m, work, i, i + 1)
    return out


@njit(cache=True, nogil=True)
def gather_rows(arena, table, pick):
    """The rows of the table's pieces ``pick`` (bool, one a piece) as contiguous columns
    (points (m, 2), weights, footprints, sigmas) and each piece's start in them (K + 1,),
    an empty range for a piece not picked."""
    K = table.shape[0]
    m = 0
    for i in range(K):
        if pick[i]:
            m += table[i, STOP] - table[i, START]
    P = np.empty((m, 2))
    Pw = np.empty(m)
    Pfp = np.empty(m)
    Psig = np.empty(m)
    starts = np.empty(K + 1, np.int64)
    g = 0
    for i in range(K):
        starts[i] = g
        if pick[i]:
            for j in range(table[i, START], table[i, STOP]):
                P[g, 0] = arena[j, 0]
                P[g, 1] = arena[j, 1]
                Pw[g] = arena[j, 2]
                Pfp[g] = arena[j, 3]
                Psig[g] = arena[j, 4]
                g += 1
    starts[K] = g
    return P, Pw, Pfp, Psig, starts


@njit(cache=True, nogil=True)
def _put(arena, used, P, Pw, Pfp, Psig, a, b):
    """Rows a:b of the columns at the arena's end: (arena, used)."""
    arena = _room(arena, used, b - a)
    for g in range(a, b):
        arena[used, 0] = P[g, 0]
        arena[used, 1] = P[g, 1]
        arena[used, 2] = Pw[g]
        arena[used, 3] = Pfp[g]
        arena[used, 4] = Psig[g]
        used += 1
    return arena, used


@njit(cache=True, nogil=True)
def merge_view(P, Pw, Pfp, Psig, pstarts, pclosed, phead, ptail, slot_pieces, N, Nw, Nfp, Nsig, nstarts, nclosed,
               nhead, ntail, slot_curves, same_way, min_run, end_slack, missing, empty, rows):
    """Every slot's (plane's) new curves merged into its pieces, in order.

    Pieces k at rows ``pstarts[k]:pstarts[k + 1]`` of P.. (slot s: pieces ``slot_pieces[s]`` to
    ``slot_pieces[s + 1] - 1``), with closed flags and end codes; curves c at
    ``nstarts[c]:nstarts[c + 1]`` of N.. (slot s: curves ``slot_curves[s]`` on). Returns the
    arena, its rows used, the result pieces' table (rows into the arena; slot s's pieces
    ``slot_out[s]:slot_out[s + 1]``) and each slot's new contour length, as
    :func:`~crossview.model._close_walk.finish_view` takes them. The arena and the result
    table start with ``rows`` rows (at least one) and double when full.
    """
    S = slot_pieces.shape[0] - 1
    arena = np.empty((max(rows, 1), 5))
    used = 0
    out = np.empty((max(rows, 1), 7), np.int64)
    n_out = 0
    slot_out = np.zeros(S + 1, np.int64)
    slot_len = np.zeros(S, np.float64)
    for s in range(S):
        # the slot's pieces of two points or more (merge_curve merges into those only)
        K = 0
        for k in range(slot_pieces[s], slot_pieces[s + 1]):
            K += pstarts[k + 1] - pstarts[k] >= 2
        work = np.zeros((K, 7), np.int64)
        i = 0
        for k in range(slot_pieces[s], slot_pieces[s + 1]):
            if pstarts[k + 1] - pstarts[k] < 2:
                continue
            work[i, START] = used
            arena, used = _put(arena, used, P, Pw, Pfp, Psig, pstarts[k], pstarts[k + 1])
            work[i, STOP], work[i, CLOSED], work[i, HEAD], work[i, TAIL] = used, pclosed[k], phead[k], ptail[k]
            work[i, ORIGIN] = k
            i += 1
        total = 0.0
        for c in range(slot_curves[s], slot_curves[s + 1]):
            c0, c1 = nstarts[c], nstarts[c + 1]
            n = c1 - c0
            work = _two_or_more(work)  # (a lone curve of one point, below: merge_curve merges into those only)
            if work.shape[0] == 0:
                # nothing to merge into: the curve stands alone, as it is
                work = np.zeros((1, 7), np.int64)
                work[0, START] = used
                arena, used = _put(arena, used, N, Nw, Nfp, Nsig, c0, c1)
                work[0, STOP], work[0, CLOSED], work[0, HEAD], work[0, TAIL] = used, nclosed[c], nhead[c], ntail[c]
                work[0, ORIGIN] = -1
                total += polyline_length(N[c0:c1], nclosed[c])
                continue
            Q, Qw, Qfp, Qsig, starts = gather_rows(arena, work, np.ones(work.shape[0], np.bool_))
            closed = np.empty(work.shape[0], np.bool_)
            for i in range(work.shape[0]):
                closed[i] = work[i, CLOSED] != 0
            npts = N[c0:c1]
            runs, index_of = merge_core(npts, Nw[c0:c1], Nfp[c0:c1], Nsig[c0:c1], Q, Qw, Qfp, Qsig, starts, closed,
                                        same_way, min_run, end_slack)
            # the folded stack is the pieces' rows from now on
            base = used
            arena, used = _put(arena, used, Q, Qw, Qfp, Qsig, 0, Q.shape[0])
            for i in range(work.shape[0]):
                work[i, START], work[i, STOP] = base + starts[i], base + starts[i + 1]
            for r in range(runs.shape[0]):
                if runs[r, 0] == 1:
                    work[runs[r, 1], TOUCHED] = 1
            if runs.shape[0] == 1 and runs[0, 0] == 1:
                continue  # all of it seen before, along one piece: folded in
            # the curve's own copy, which its free runs are taken from
            u0 = used
            arena, used = _put(arena, used, N, Nw, Nfp, Nsig, c0, c1)
            work, grown, arena, used = _walk(work, u0, n, nhead[c], ntail[c], runs, index_of, npts, arena, used,
                                             end_slack, missing, empty)
            total += grown
        K = work.shape[0]
        if n_out + K > out.shape[0]:
            bigger = np.empty((max(2 * out.shape[0], n_out + K), 7), np.int64)
            _copy_rows(bigger, 0, out, 0, n_out)
            out = bigger
        n_out = _copy_rows(out, n_out, work, 0, K)
        slot_out[s + 1] = n_out
        slot_len[s] = total
    return arena, used, out[:n_out], slot_out, slot_len
