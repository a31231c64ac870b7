"""Lines of sight through material the views measured the skin of.

The model's mesh holds only what its planes cut, so a line of sight from a candidate to a
hidden stretch of contour can pass between two planes through a wall that every view saw.
Each view's free-space map (crossview.model.carving) holds the nearest surface it measured
along each of its beams at the range image's own resolution, between the planes too. A point
just behind such a surface (within a thin shell) is inside the material: a line of sight that
crosses such a shell is blocked. Points far behind a surface are unknown, not solid (a view
sees one side of a part; its far side may be empty), so only the shell counts.

A map holds the nearest range of each bin *and its neighbours* (so that carving never claims
free space a view did not see): at a rim its near surface reaches a bin past the edge, and a
line of sight grazing past the rim, into a bore seen from its mouth, would cross that
borrowed shell. The test undoes the spread first (each bin the farthest of its neighbours'
stored values: a grey opening of the nearest ranges, never farther than a bin's own nearest).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy import ndimage

from ..model.carving import MIN_COS, maps_state

__all__ = ["blocked_by_skin"]

#: The shell behind a measured surface taken as material, in footprints of a map's bin at the
#: surface's range (a bin is about two pixels wide): thick enough that a line of sight sampled
#: every half shell cannot step over it, thin against the concavities it looks into.
SHELL_BINS = 1.5


def blocked_by_skin(points, targets, maps, skip, box_lo, box_hi) -> np.ndarray:
    """Which lines of sight from ``points`` to ``targets`` cross the skin some view measured.

    Parameters
    ----------
    points, targets : (N, 3) float64, model units
        Each line runs from a point (a probe on hidden contour) to its target (a candidate).
    maps : sequence of FreeSpaceMap
    skip : (N,) float64, model units
        Samples nearer than this to their point are not tested (the hidden contour itself lies
        just behind the surfaces that hid it).
    box_lo, box_hi : (3,) float, model units
        Only samples inside this box are tested (outside, nothing was measured that matters).

    Returns
    -------
    (N,) bool
    """
    P = np.ascontiguousarray(points, np.float64).reshape(-1, 3)
    T = np.ascontiguousarray(targets, np.float64).reshape(-1, 3)
    if not len(P) or not maps:
        return np.zeros(len(P), bool)
    packed = maps_state(list(maps))  # (the database's layout: 18 numbers a map, its bins in one array)
    meta, shapes = packed["free_meta"], packed["free_shape"]
    offsets = np.concatenate([[0], np.cumsum(shapes[:, 0] * shapes[:, 1])]).astype(np.int64)
    # (65535, no evidence, is the largest value: a bin beside one holds none either, which
    # undoes the spread into a silhouette's background too)
    q = np.concatenate([ndimage.maximum_filter(m.q, size=3, mode="nearest").ravel() for m in maps])
    skip = np.ascontiguousarray(np.broadcast_to(np.asarray(skip, np.float64), (len(P),)))
    return _blocked(P, T, skip, np.asarray(box_lo, np.float64), np.asarray(box_hi, np.float64),
                    meta, shapes, offsets, q, SHELL_BINS)


@njit(cache=True, nogil=True)
def _shell_hit(x, y, z, t, meta, shapes, offsets, q, shell_bins):
    for m in range(meta.shape[0]):
        dx, dy, dz = x - meta[m, 0], y - meta[m, 1], z - meta[m, 2]
        r = np.sqrt(dx * dx + dy * dy + dz * dz)
        da = dx * meta[m, 9] + dy * meta[m, 10] + dz * meta[m, 11]
        if not da > MIN_COS * r:
            continue
        gu = (dx * meta[m, 3] + dy * meta[m, 4] + dz * meta[m, 5]) / da
        gv = (dx * meta[m, 6] + dy * meta[m, 7] + dz * meta[m, 8]) / da
        u = np.floor((gu - meta[m, 12]) / meta[m, 14])
        v = np.floor((gv - meta[m, 13]) / meta[m, 15])
        nu, nv = shapes[m, 0], shapes[m, 1]
        if u < 0 or v < 0 or u >= nu or v >= nv:
            continue
        b = q[offsets[m] + np.int64(u) * nv + np.int64(v)]
        if b == 65535:
            continue
        R = meta[m, 16] + b * meta[m, 17]
        shell = shell_bins * max(meta[m, 14], meta[m, 15]) * R
        # (a probe lies on hidden contour, which may run just behind the skin that hid it: a
        # shell counts only once the line is two shells away from its probe)
        if R < r < R + shell and t > 2.0 * shell:
            return True
    return False


@njit(cache=True, nogil=True)
def _blocked(P, T, skip, lo, hi, meta, shapes, offsets, q, shell_bins):
    n = P.shape[0]
    out = np.zeros(n, np.bool_)
    # the sampling step: half the thinnest shell any map gives at the nearest range it holds
    # (at least a 4096th of the box's diagonal: a view with a return at range 0 must not
    # make the walk endless)
    step = np.inf
    for m in range(meta.shape[0]):
        step = min(step, 0.5 * shell_bins * min(meta[m, 14], meta[m, 15]) * meta[m, 16])
    diag = np.sqrt((hi[0] - lo[0]) ** 2 + (hi[1] - lo[1]) ** 2 + (hi[2] - lo[2]) ** 2)
    step = max(step, diag / 4096.0, 1e-12)
    for i in range(n):
        dx, dy, dz = T[i, 0] - P[i, 0], T[i, 1] - P[i, 1], T[i, 2] - P[i, 2]
        L = np.sqrt(dx * dx + dy * dy + dz * dz)
        if not L > skip[i]:
            continue
        ux, uy, uz = dx / L, dy / L, dz / L
        # the part of the line inside the box
        t0, t1 = skip[i], L
        for a, d, b0, b1 in ((P[i, 0], ux, lo[0], hi[0]), (P[i, 1], uy, lo[1], hi[1]), (P[i, 2], uz, lo[2], hi[2])):
            if d == 0.0:
                if a < b0 or a > b1:
                    t1 = -1.0
                continue
            s0, s1 = (b0 - a) / d, (b1 - a) / d
            if s0 > s1:
                s0, s1 = s1, s0
            t0, t1 = max(t0, s0), min(t1, s1)
        t = t0
        while t <= t1:
            if _shell_hit(P[i, 0] + t * ux, P[i, 1] + t * uy, P[i, 2] + t * uz, t, meta, shapes, offsets, q, shell_bins):
                out[i] = True
                break
            t += step
    return out
