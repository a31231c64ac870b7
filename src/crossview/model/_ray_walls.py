"""Kernel: how far rays from gaps' midpoints run before they meet a plane's measured contour.

What :func:`crossview.model.hidden._to_wall` asked of GEOS (a ray clipped to the pieces' box,
then cut at its first crossing of any piece), as one pass over the plane's segments per
ray: a GEOS intersection built an overlay of the rays and every piece, about a third of a
real scan's completeness (the Buddha's: some 20 rays and 300 segments a plane, 95 planes a
view).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Slack on the segment parameters (both in 0..1): a ray through a vertex, rounded, must
#: not slip between the two segments that share it.
_EPS = 1e-12


@njit(cache=True, nogil=True)
def ray_walls(mid, direction, skip, reach, pts, starts, closed, span, lo, hi, use_box):
    """(G,) distance from ``mid[i]`` to where ray i stops: its far end ``mid + reach d``,
    clipped to its box ``lo[i]``..``hi[i]`` when ``use_box`` (0 for a ray that misses the
    box), and cut at the first point of pieces ``span[i, 0]``..``span[i, 1] - 1`` (its
    plane's) it meets beyond ``skip``. Rays with ``reach <= skip`` keep ``max(reach, 0)``.

    mid, direction : (G, 2) float64 (direction unit); skip, reach : (G,) float64;
    pts : (N, 2) float64, the pieces' points one after the other, ``starts`` (P + 1,) int64
    their offsets, ``closed`` (P,) bool (a loop's last point joins its first); pieces of one
    point, and repeated points, hold no segment. span : (G, 2) int64; lo, hi : (G, 2) float64.
    """
    g = mid.shape[0]
    out = np.empty(g)
    for i in range(g):
        if not reach[i] > skip[i]:
            out[i] = max(reach[i], 0.0)
            continue
        mx, my = mid[i, 0], mid[i, 1]
        ax = mx + skip[i] * direction[i, 0]
        ay = my + skip[i] * direction[i, 1]
        bx = mx + reach[i] * direction[i, 0]
        by = my + reach[i] * direction[i, 1]
        rx, ry = bx - ax, by - ay
        # (unclipped, the reach itself, as GEOS's caller took it: gaps whose rays meet nothing
        # then tie exactly, and the first of them keeps the depth they share)
        far = reach[i]
        if use_box:
            far = np.hypot(bx - mx, by - my)  # (GEOS's clipped ray ends at b, measured from mid)
            t0, t1, inside = 0.0, 1.0, True
            for a in range(2):
                p = rx if a == 0 else ry
                s = ax if a == 0 else ay
                if p == 0.0:
                    if s < lo[i, a] or s > hi[i, a]:
                        inside = False
                else:
                    ta = (lo[i, a] - s) / p
                    tb = (hi[i, a] - s) / p
                    if ta > tb:
                        ta, tb = tb, ta
                    t0 = max(t0, ta)
                    t1 = min(t1, tb)
                    if t0 > t1:
                        inside = False
            if not inside:
                out[i] = 0.0  # (a ray outside the box: 0, whatever it meets)
                continue
            if t1 < 1.0:
                far = np.hypot(ax + t1 * rx - mx, ay + t1 * ry - my)
        rr = rx * rx + ry * ry
        for k in range(span[i, 0], span[i, 1]):
            a0, a1 = starts[k], starts[k + 1]
            if a1 - a0 < 2:
                continue
            n = a1 - a0 if closed[k] else a1 - a0 - 1
            for j in range(n):
                px, py = pts[a0 + j, 0], pts[a0 + j, 1]
                q = a0 + j + 1 if a0 + j + 1 < a1 else a0
                sx, sy = pts[q, 0] - px, pts[q, 1] - py
                if sx == 0.0 and sy == 0.0:
                    continue  # (a repeated point: GEOS drops it, and a piece of one place holds no wall)
                wx, wy = px - ax, py - ay
                den = rx * sy - ry * sx
                if den != 0.0:
                    t = (wx * sy - wy * sx) / den
                    u = (wx * ry - wy * rx) / den
                    if t < -_EPS or t > 1.0 + _EPS or u < -_EPS or u > 1.0 + _EPS:
                        continue
                    t = min(max(t, 0.0), 1.0)
                elif wx * ry - wy * rx == 0.0:  # on the ray's line: the overlap's near end
                    tp = (wx * rx + wy * ry) / rr
                    tq = ((pts[q, 0] - ax) * rx + (pts[q, 1] - ay) * ry) / rr
                    t = max(min(tp, tq), 0.0)
                    if t > min(max(tp, tq), 1.0):
                        continue
                else:
                    continue
                d = np.hypot(ax + t * rx - mx, ay + t * ry - my)
                if d < far:
                    far = d
        out[i] = far
    return out
