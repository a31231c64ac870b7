"""Kernel: whether pairs of convex quadrilaterals share interior, decided where floating
point can decide it.

What :func:`crossview.model.hidden._once_all` asked of GEOS for each pair of gap rectangles
whose boxes meet (``intersects and not touches``: an area in common), as a separating-axis
test with certified orientation signs: GEOS's prepared predicates took 7 ms of a real scan's
completeness for some fifteen hundred pairs (the Buddha's last views). A pair the test cannot certify (a vertex on,
or within rounding of, the other's edge line: rectangles that touch, or share an edge's
line) is left to GEOS, so the answers are GEOS's own.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Shewchuk's error bound for orient2d's determinant in floating point, (3 + 16 eps) eps with
#: eps = 2**-53 ("Adaptive precision floating-point arithmetic and fast robust geometric
#: predicates", 1997): beyond it the sign of the computed determinant is the exact one's.
_CCW_ERR = (3.0 + 16.0 * 2.0 ** -53) * 2.0 ** -53

#: The verdicts.
APART, OVERLAP, UNDECIDED = 0, 1, -1


@njit(cache=True, inline="always")
def _orient(ax, ay, bx, by, cx, cy):
    """Sign of the turn a -> b -> c: 1 left, -1 right, 0 when rounding could flip it."""
    left = (bx - ax) * (cy - ay)
    right = (by - ay) * (cx - ax)
    det = left - right
    bound = _CCW_ERR * (abs(left) + abs(right))
    if det > bound:
        return 1
    if -det > bound:
        return -1
    return 0


@njit(cache=True, nogil=True)
def quad_overlaps(corners, first, second):
    """(K,) int8 verdicts for the pairs ``first[k]``, ``second[k]`` of ``corners`` (Q, 4, 2)
    float64: OVERLAP where the two quadrilaterals' interiors meet, APART where they do not,
    UNDECIDED where an orientation sign is within rounding of zero or a quadrilateral is not
    certainly convex with a positive area (the caller asks an exact predicate then).

    Two convex polygons' interiors are disjoint exactly when some edge of one has the other
    wholly on the closed outer side of its line (the edges of their Minkowski difference are
    parallel to theirs), so the test runs over the eight edges.
    """
    nq = corners.shape[0]
    wind = np.zeros(nq, np.int64)  # each quadrilateral's turn sign, 0 when not certain and convex
    for q in range(nq):
        s = 0
        for i in range(4):
            a, b, c = i, (i + 1) % 4, (i + 2) % 4
            o = _orient(corners[q, a, 0], corners[q, a, 1], corners[q, b, 0], corners[q, b, 1],
                        corners[q, c, 0], corners[q, c, 1])
            if o == 0 or (s != 0 and o != s):
                s = 0
                break
            s = o
        wind[q] = s
    k = first.shape[0]
    out = np.empty(k, np.int8)
    for n in range(k):
        p, q = first[n], second[n]
        if wind[p] == 0 or wind[q] == 0:
            out[n] = UNDECIDED
            continue
        verdict = OVERLAP
        for side in range(2):
            e, o = (p, q) if side == 0 else (q, p)
            for i in range(4):
                j = (i + 1) % 4
                ax, ay = corners[e, i, 0], corners[e, i, 1]
                bx, by = corners[e, j, 0], corners[e, j, 1]
                inner = False  # some vertex of the other certainly on the inner side
                unsure = False
                for v in range(4):
                    t = wind[e] * _orient(ax, ay, bx, by, corners[o, v, 0], corners[o, v, 1])
                    if t > 0:
                        inner = True
                        break
                    if t == 0:
                        unsure = True
                if inner:
                    continue
                if unsure:
                    verdict = UNDECIDED  # (unless another edge certainly separates them)
                else:
                    verdict = APART
                    break
            if verdict == APART:
                break
        out[n] = verdict
    return out
