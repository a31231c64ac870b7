"""Numba kernel of the second tidy rule's screen, :func:`~crossview.model.tidy.absorb_redundant`,
on a plane's pieces as the merge's arena holds them (no input checks;
:func:`~crossview.model._close_walk.finish_view` calls it for every plane it closed).

absorb_redundant tries its candidates one after the other; a candidate with a point farther
than its threshold from every other piece (``any_far``) is passed over and changes nothing.
So the first candidate that passes that test is where its loop starts doing work, and a plane
where none passes is left as it is. :func:`first_redundant` finds that candidate with the
same screen, thresholds and test, in the same order; on a view of the seed most grown planes
have none (about 40 a view had their candidates screened in Python, two merged).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._kernels import any_far, redundancy_candidates
from ._merge_walk import CLOSED, START, STOP


@njit(cache=True, nogil=True)
def _column_max(arena, a, b, col):
    m = arena[a, col]
    for g in range(a + 1, b):
        m = max(m, arena[g, col])
    return m


@njit(cache=True, nogil=True)
def first_redundant(arena, rows, fresh):
    """The index (into ``rows``) of the first piece absorb_redundant's loop would fold or
    drop work on, or -1 where it would leave the plane as it is.

    ``rows`` (K, 7) the plane's pieces (the merge's table columns; their points are arena rows
    ``START:STOP``, columns x, y, weight, footprint, sigma), ``fresh`` (K,) whether each
    changed since the plane was last tidied. The candidates are
    :func:`~crossview.model._kernels.redundancy_candidates`' (ascending, as the loop takes
    them); each is tested as the loop tests it: its threshold its own 3 sigma + 2 footprints
    plus the largest of the other pieces' of two points or more, against those pieces' points.
    """
    K = rows.shape[0]
    if K < 2:
        return -1
    open_ = False
    for i in range(K):
        open_ = open_ or rows[i, CLOSED] == 0
    if not open_:
        return -1
    n = 0
    for i in range(K):
        n += rows[i, STOP] - rows[i, START]
    P = np.empty((n, 2))
    sig = np.empty(n)
    fp = np.empty(n)
    off = np.zeros(K + 1, np.int64)
    closed = np.empty(K, np.bool_)
    g = 0
    for i in range(K):
        for j in range(rows[i, START], rows[i, STOP]):
            P[g, 0] = arena[j, 0]
            P[g, 1] = arena[j, 1]
            fp[g] = arena[j, 3]
            sig[g] = arena[j, 4]
            g += 1
        off[i + 1] = g
        closed[i] = rows[i, CLOSED] != 0
    cands = redundancy_candidates(P, sig, fp, off, closed, fresh)
    if cands.shape[0] == 0:
        return -1
    reach = np.full(K, -np.inf)
    for b in range(K):
        a0, a1 = rows[b, START], rows[b, STOP]
        if a1 - a0 >= 2:
            reach[b] = 3.0 * _column_max(arena, a0, a1, 4) + 2.0 * _column_max(arena, a0, a1, 3)
    for c in range(cands.shape[0]):
        a = cands[c]
        best = -np.inf
        m = 0
        count = 0
        for b in range(K):
            if b != a and off[b + 1] - off[b] >= 2:
                best = max(best, reach[b])
                m += off[b + 1] - off[b]
                count += 1
        a0, a1 = rows[a, START], rows[a, STOP]
        thresh = 3.0 * _column_max(arena, a0, a1, 4) + 2.0 * _column_max(arena, a0, a1, 3) + best
        Q = np.empty((m, 2))
        starts = np.zeros(count + 1, np.int64)
        qclosed = np.empty(count, np.bool_)
        g = 0
        t = 0
        for b in range(K):
            if b != a and off[b + 1] - off[b] >= 2:
                for j in range(off[b], off[b + 1]):
                    Q[g, 0] = P[j, 0]
                    Q[g, 1] = P[j, 1]
                    g += 1
                qclosed[t] = closed[b]
                t += 1
                starts[t] = g
        if not any_far(P[off[a]:off[a + 1]], Q, starts, qclosed, thresh, -2.0, 0):
            return a
    return -1
