"""Numba kernels of the device-frame extraction, pass 1: over the pixels (bands, cells, tiles).

Pass 2, the tracing, is in ``_tracing.py``.

Conventions of every kernel here (no checks: the public function checks):

- A pixel's sample height above a plane family's reference is
  ``f = r * (n . u) + c0`` (r its range, u its unit beam, n the family's
  normal in the device frame); ``levels`` (K,) float64, sorted ascending,
  are the planes' heights on that scale.
- A sample is *above* level k when ``f > levels[k] + eps_rel * r`` (the tie
  rule: a sample on the plane, to within a few float32 ulps of its range,
  counts as below it). ``band = #levels it is above``, or -1 for no return;
  the levels crossing a cell are then ``min(band) .. max(band) - 1`` of its
  corners.
- A cell (i, j) has corners a = (i, j), b = (i, j+1), c = (i+1, j+1),
  d = (i+1, j); it is usable when its four samples are valid and none of its
  four edges is a jump edge.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .ends import EndReason

# End reasons as the kernels write them: the codes of ends.EndReason (numba reads these
# globals as constants when it compiles; the codes are fixed, files store them).
CLOSED, MISSING, JUMP, BORDER, BOUND = (int(EndReason.NONE), int(EndReason.MISSING), int(EndReason.JUMP),
                                        int(EndReason.BORDER), int(EndReason.BOUND))


@njit(cache=True, nogil=True)
def band_field(r, dx, dy, dz, n, c0, levels_ext, lut, lut_lo, lut_w, eps_rel, tile_mask, tile, band):
    """band[i, j] = number of levels the sample lies above (-1 = no return), on the marked tiles.

    dx, dy, dz (H, W) float32: the beams' components (kept apart so the loop
    vectorises); levels_ext (K + 1,) the sorted levels and +inf; lut[b] the
    first level at or above ``lut_lo + b * lut_w``, with ``lut_w`` no larger
    than the smallest gap between levels, so one comparison finishes the search.
    """
    H, W = r.shape
    TH, TW = tile_mask.shape
    top = lut.shape[0] - 1
    n0, n1, n2 = n[0], n[1], n[2]
    for ti in range(TH):
        for tj in range(TW):
            if not tile_mask[ti, tj]:
                continue
            for i in range(ti * tile, min(ti * tile + tile + 1, H)):
                for j in range(tj * tile, min(tj * tile + tile + 1, W)):
                    ri = np.float64(r[i, j])
                    x = ri * (n0 * dx[i, j] + n1 * dy[i, j] + n2 * dz[i, j]) + c0 - eps_rel * ri
                    q = (x - lut_lo) / lut_w
                    b = 0 if not (q > 0.0) else (top if q >= top else int(q))
                    k = lut[b]
                    k += 1 if levels_ext[k] < x else 0
                    band[i, j] = k if ri > 0.0 else -1


@njit(cache=True, nogil=True)
def band_field_uniform(r, dx, dy, dz, n, c0, first, inv_step, count, eps_rel, tile_mask, tile, band):
    """band_field for evenly spaced levels ``first + k / inv_step``: pure arithmetic, vectorises.

    The number of levels below x is ``clip(ceil((x - first) * inv_step), 0, count)``.
    """
    H, W = r.shape
    TH, TW = tile_mask.shape
    n0, n1, n2 = n[0], n[1], n[2]
    top = np.float64(count)
    for ti in range(TH):
        for tj in range(TW):
            if not tile_mask[ti, tj]:
                continue
            for i in range(ti * tile, min(ti * tile + tile + 1, H)):
                for j in range(tj * tile, min(tj * tile + tile + 1, W)):
                    ri = np.float64(r[i, j])
                    x = ri * (n0 * dx[i, j] + n1 * dy[i, j] + n2 * dz[i, j]) + c0 - eps_rel * ri
                    q = min(max(np.ceil((x - first) * inv_step), 0.0), top)
                    band[i, j] = np.int32(q) if ri > 0.0 else -1


@njit(cache=True, nogil=True)
def candidate_indices(band, tile_mask, tile, r0, r1):
    """The cells (flat index i * (W - 1) + j, ascending) of cell rows r0 <= i < r1 in the
    tiles of ``tile_mask`` where at least three corners are valid and their bands differ. A
    list, not a flag per cell of the image: a plane of a general family touches a few
    tiles of a large image, and zeroing and scanning a whole image's flags per plane cost
    more than tracing its curves."""
    H, W = band.shape
    TH, TW = tile_mask.shape
    big = np.int32(2 ** 30)
    n = 0
    for ti in range(TH):
        for tj in range(TW):
            if tile_mask[ti, tj]:
                n += tile * tile
    out = np.empty(n, np.int64)
    cols = np.empty(TW, np.int64)  # the marked tiles of a tile row, found once for its rows
    m = 0
    for ti in range(TH):
        i_lo = max(ti * tile, r0)
        i_hi = min(min((ti + 1) * tile, H - 1), r1)
        if i_lo >= i_hi:
            continue
        # (every pixel row asking every tile of its tile row for its mark was 8x the cells'
        # own work: a 4 Mpx scan's plane touches 50 of 16384 tiles)
        nt = 0
        for tj in range(TW):
            if tile_mask[ti, tj]:
                cols[nt] = tj
                nt += 1
        for i in range(i_lo, i_hi):
            for q in range(nt):
                tj = cols[q]
                for j in range(tj * tile, min((tj + 1) * tile, W - 1)):
                    ba = band[i, j]
                    bb = band[i, j + 1]
                    bc = band[i + 1, j + 1]
                    bd = band[i + 1, j]
                    if ba == bb and bb == bc and bc == bd:
                        continue  # (most cells: one band, or no return at all; 2x faster tested first)
                    hi = max(max(ba, bb), max(bc, bd))
                    lo = min(min(ba if ba >= 0 else big, bb if bb >= 0 else big),
                             min(bc if bc >= 0 else big, bd if bd >= 0 else big))
                    n_bad = (ba < 0) + (bb < 0) + (bc < 0) + (bd < 0)
                    if (lo < hi) and (n_bad <= 1):
                        out[m] = i * (W - 1) + j
                        m += 1
    return out[:m]


@njit(cache=True)
def clear_tiles(tile_mask, tile, band):
    H, W = band.shape
    TH, TW = tile_mask.shape
    for ti in range(TH):
        for tj in range(TW):
            if tile_mask[ti, tj]:
                for i in range(ti * tile, min(ti * tile + tile + 1, H)):
                    for j in range(tj * tile, min(tj * tile + tile + 1, W)):
                        band[i, j] = -1


#: A step longer than this many lateral spacings (1 / cos 75 degrees) whose neighbours on
#: the same line of pixels both change the range by under a third of its own change is a
#: jump edge even where ``max_incidence`` allows it: a surface inclined that steeply to the
#: beams spaces every sample alike, while a lone long step is a depth discontinuity (an
#: occluding edge in front of a farther surface) whose chord would run through space no
#: beam saw.
LONE_SEC = 1.0 / math.cos(math.radians(75.0))
#: How many times both its neighbours' range steps a step's must be to stand alone (range
#: steps, not 3-D lengths: beyond 75 degrees a step is nearly along its beams, and the test
#: reads one array, not four: with 3-D lengths the rule cost 20-25% of a seed view's
#: extraction, with range steps in a kernel of their own 7-10%, written out here 0-4%).
LONE_RATIO = 3.0


@njit(cache=True, inline="always")
def apart(r, dx, dy, dz, i0, j0, i1, j1, spacing, sec_max, slack):
    """True when two valid samples are farther apart in 3-D than one surface allows.

    ``spacing`` is the angle (radians) between the two pixels' beams, so
    ``min(r0, r1) * spacing`` is the samples' lateral spacing at their range; a
    surface inclined by ``theta`` to the beams spaces them ``1 / cos(theta)``
    times that. ``sec_max = 1 / cos(max_incidence)``; ``slack`` allows for noise.
    The distance is the samples' own (float64), whatever the beams' accuracy.
    A step beyond ``LONE_SEC`` spacings is also apart when it is a lone leap
    (``sec_max > LONE_SEC`` only): the samples one further along the same line,
    before (i0, j0) and after (i1, j1), both returned, and the range changes
    from them to (i0, j0) and (i1, j1) each under ``1 / LONE_RATIO`` of
    ``|r1 - r0|``.
    """
    ra = np.float64(r[i0, j0])
    rb = np.float64(r[i1, j1])
    ex = ra * dx[i0, j0] - rb * dx[i1, j1]
    ey = ra * dy[i0, j0] - rb * dy[i1, j1]
    ez = ra * dz[i0, j0] - rb * dz[i1, j1]
    d2 = ex * ex + ey * ey + ez * ez
    lateral = min(ra, rb) * spacing
    near = lateral * min(sec_max, LONE_SEC) + slack
    if d2 <= near * near:  # most pairs: one surface under either rule
        return False
    lim = lateral * sec_max + slack
    if d2 > lim * lim:
        return True
    if sec_max <= LONE_SEC:
        return False
    # a lone leap: the range steps that continue this one on its line, before and after it,
    # both returned and short beside it (a grazing surface's long steps come in runs)
    H, W = r.shape
    ai = 2 * i0 - i1
    aj = 2 * j0 - j1
    bi = 2 * i1 - i0
    bj = 2 * j1 - j0
    if ai < 0 or aj < 0 or bi < 0 or bj < 0 or ai >= H or aj >= W or bi >= H or bj >= W:
        return False
    short = abs(rb - ra) / LONE_RATIO
    rs = np.float64(r[ai, aj])
    rt = np.float64(r[bi, bj])
    return rs > 0.0 and rt > 0.0 and abs(ra - rs) < short and abs(rt - rb) < short


@njit(cache=True, inline="always")
def cell_state(r, dx, dy, dz, ang_h, ang_v, sec_max, slack, blocked, i, j):
    """0 usable, MISSING if a corner has no return, JUMP if an edge is a jump edge.

    ``blocked`` (H, W) bool marks pixels on jump edges found by other means
    (a Laplacian map); a (1, 1) array means none.
    """
    if not (r[i, j] > 0 and r[i, j + 1] > 0 and r[i + 1, j + 1] > 0 and r[i + 1, j] > 0):
        return MISSING
    if blocked.shape[0] > 1 and (blocked[i, j] or blocked[i, j + 1] or blocked[i + 1, j + 1]
                                 or blocked[i + 1, j]):
        return JUMP
    if (apart(r, dx, dy, dz, i, j, i, j + 1, ang_h[i, j], sec_max, slack)
            or apart(r, dx, dy, dz, i + 1, j, i + 1, j + 1, ang_h[i + 1, j], sec_max, slack)
            or apart(r, dx, dy, dz, i, j, i + 1, j, ang_v[i, j], sec_max, slack)
            or apart(r, dx, dy, dz, i, j + 1, i + 1, j + 1, ang_v[i, j + 1], sec_max, slack)):
        return JUMP
    return 0


@njit(cache=True, nogil=True)
def find_active_cells(band, r, dx, dy, dz, ang_h, ang_v, sec_max, slack, blocked, candidates):
    """Pass 1: of the candidate cells (sorted flat ids), the usable ones, with their level ranges.

    A cell is usable with four valid corners and no jump on its four edges, or
    with three (a triangle: the missing corner's two edges are dropped and the
    diagonal between its neighbours closes it) and no jump on the triangle's
    sides.

    Returns (rows, cols, k0, count, kinds (M,) int64 and row_start (H,) int64):
    kinds is -1 for a full cell, else the missing corner (0..3 = a..d);
    active cells are sorted row-major, row i's are ``row_start[i]:row_start[i + 1]``.
    """
    # Hot loop: written out by hand, since numba calls with many array arguments cost ~100 ns each.
    H, W = band.shape
    m_all = candidates.shape[0]
    rows = np.empty(m_all, np.int64)
    cols = np.empty(m_all, np.int64)
    k0s = np.empty(m_all, np.int64)
    counts = np.empty(m_all, np.int64)
    kinds = np.empty(m_all, np.int64)
    row_start = np.zeros(H, np.int64)
    use_blocked = blocked.shape[0] > 1
    m = 0
    w1 = W - 1
    i = 0
    row_end = w1
    for q in range(m_all):
        cid = candidates[q]
        while cid >= row_end:  # candidates are sorted: step rows instead of dividing
            i += 1
            row_end += w1
        j = cid - (row_end - w1)
        ra = r[i, j]
        rb = r[i, j + 1]
        rc = r[i + 1, j + 1]
        rd = r[i + 1, j]
        va = ra > 0
        vb = rb > 0
        vc = rc > 0
        vd = rd > 0
        if use_blocked and (blocked[i, j] or blocked[i, j + 1] or blocked[i + 1, j + 1] or blocked[i + 1, j]):
            continue
        # each side is checked when both its corners are valid
        if va and vb and apart(r, dx, dy, dz, i, j, i, j + 1, ang_h[i, j], sec_max, slack):
            continue
        if vd and vc and apart(r, dx, dy, dz, i + 1, j, i + 1, j + 1, ang_h[i + 1, j], sec_max, slack):
            continue
        if va and vd and apart(r, dx, dy, dz, i, j, i + 1, j, ang_v[i, j], sec_max, slack):
            continue
        if vb and vc and apart(r, dx, dy, dz, i, j + 1, i + 1, j + 1, ang_v[i, j + 1], sec_max, slack):
            continue
        kind = -1
        if not va:
            kind = 0
        elif not vb:
            kind = 1
        elif not vc:
            kind = 2
        elif not vd:
            kind = 3
        if kind >= 0:  # the diagonal that closes the triangle
            diag = np.sqrt(ang_h[i, j] ** 2 + ang_v[i, j] ** 2)
            if kind == 0 or kind == 2:
                if apart(r, dx, dy, dz, i, j + 1, i + 1, j, diag, sec_max, slack):
                    continue
            elif apart(r, dx, dy, dz, i, j, i + 1, j + 1, diag, sec_max, slack):
                continue
        big = np.int64(2 ** 40)
        ba = band[i, j]
        bb = band[i, j + 1]
        bc = band[i + 1, j + 1]
        bd = band[i + 1, j]
        lo = min(min(ba if ba >= 0 else big, bb if bb >= 0 else big), min(bc if bc >= 0 else big, bd if bd >= 0 else big))
        hi = max(max(ba, bb), max(bc, bd))
        rows[m] = i
        cols[m] = j
        k0s[m] = lo
        counts[m] = hi - lo
        kinds[m] = kind
        row_start[i + 1] += 1
        m += 1
    for i in range(1, H):
        row_start[i] += row_start[i - 1]
    return rows[:m], cols[:m], k0s[:m], counts[:m], kinds[:m], row_start


@njit(cache=True)
def tile_spheres(r, tile_axes, tile_halfsin, tile, centres, radii):
    """Per tile (its pixels plus one more row and column): a sphere holding its device points.

    A point rho * u with rho in [rmin, rmax] and u within the tile's cone lies
    within ``rmax * 2 sin(theta / 2) + (rmax - rmin) / 2`` of ``axis * (rmin + rmax) / 2``.
    Tiles without returns get radius -1.
    """
    H, W = r.shape
    TH, TW = radii.shape
    for ti in range(TH):
        for tj in range(TW):
            lo = np.inf
            hi = -np.inf
            for i in range(ti * tile, min(ti * tile + tile + 1, H)):
                for j in range(tj * tile, min(tj * tile + tile + 1, W)):
                    v = r[i, j]
                    if v < lo:
                        lo = v
                    if v > hi:
                        hi = v
            if not (hi >= lo):
                radii[ti, tj] = -1.0
                continue
            m = 0.5 * (lo + hi)
            for a in range(3):
                centres[ti, tj, a] = tile_axes[ti, tj, a] * m
            radii[ti, tj] = hi * 2.0 * tile_halfsin[ti, tj] + 0.5 * (hi - lo)


@njit(cache=True, nogil=True)
def group_spheres(centres, radii, group):
    """Spheres holding the tile spheres (:func:`tile_spheres`) of each ``group`` x ``group``
    block of tiles: (centres (GH, GW, 3), radii (GH, GW)), radius -1 for a block of no valid
    tile. The radius is widened by a millionth of itself and of the centre's size, far beyond
    its rounding, so a tile within reach of a plane always has its block within reach too."""
    TH, TW = radii.shape
    GH, GW = -(-TH // group), -(-TW // group)
    gc = np.zeros((GH, GW, 3))
    gr = np.full((GH, GW), -1.0)
    for a in range(GH):
        for b in range(GW):
            n = 0
            sx = sy = sz = 0.0
            for ti in range(a * group, min(a * group + group, TH)):
                for tj in range(b * group, min(b * group + group, TW)):
                    if radii[ti, tj] >= 0:
                        sx += centres[ti, tj, 0]
                        sy += centres[ti, tj, 1]
                        sz += centres[ti, tj, 2]
                        n += 1
            if n == 0:
                continue
            cx, cy, cz = sx / n, sy / n, sz / n
            reach = 0.0
            for ti in range(a * group, min(a * group + group, TH)):
                for tj in range(b * group, min(b * group + group, TW)):
                    if radii[ti, tj] >= 0:
                        e = np.sqrt((centres[ti, tj, 0] - cx) ** 2 + (centres[ti, tj, 1] - cy) ** 2
                                    + (centres[ti, tj, 2] - cz) ** 2)
                        reach = max(reach, e + radii[ti, tj])
            gc[a, b, 0], gc[a, b, 1], gc[a, b, 2] = cx, cy, cz
            gr[a, b] = reach * (1 + 1e-6) + 1e-6 * (abs(cx) + abs(cy) + abs(cz))
    return gc, gr


@njit(cache=True, nogil=True)
def tiles_near(centres, radii, gcentres, gradii, group, n, d, slack, mask):
    """mask[ti, tj] = tile (ti, tj)'s sphere (:func:`tile_spheres`) meets the plane
    ``n . x + d = 0`` to within its radius plus ``slack``; returns how many do. The tiles of a
    block whose sphere (:func:`group_spheres`) is out of reach are not looked at (a plane of a
    general family touches about 50 of a 4 Mpx scan's 16384 tiles: testing every tile took
    40 us a plane, 18 ms of a tunnel scan's 499 planes)."""
    TH, TW = radii.shape
    GH, GW = gradii.shape
    n0, n1, n2 = n[0], n[1], n[2]
    count = 0
    for a in range(GH):
        for b in range(GW):
            gr = gradii[a, b]
            far = not (gr >= 0 and abs(gcentres[a, b, 0] * n0 + gcentres[a, b, 1] * n1 + gcentres[a, b, 2] * n2
                                       + d) <= gr + slack)
            for ti in range(a * group, min(a * group + group, TH)):
                for tj in range(b * group, min(b * group + group, TW)):
                    if far:
                        mask[ti, tj] = False
                        continue
                    rad = radii[ti, tj]
                    ok = rad >= 0 and abs(centres[ti, tj, 0] * n0 + centres[ti, tj, 1] * n1
                                          + centres[ti, tj, 2] * n2 + d) <= rad + slack
                    mask[ti, tj] = ok
                    count += ok
    return count


@njit(cache=True, inline="always")
def _median7(x0, x1, x2, x3, x4, x5, x6):
    """The middle of seven finite values: a sorting network's (Knuth, TAOCP 5.3.4: 16
    comparators, depth 6; checked on every 0-1 input), written out on scalars."""
    x0, x6 = min(x0, x6), max(x0, x6)
    x2, x3 = min(x2, x3), max(x2, x3)
    x4, x5 = min(x4, x5), max(x4, x5)
    x0, x2 = min(x0, x2), max(x0, x2)
    x1, x4 = min(x1, x4), max(x1, x4)
    x3, x6 = min(x3, x6), max(x3, x6)
    x0, x1 = min(x0, x1), max(x0, x1)
    x2, x5 = min(x2, x5), max(x2, x5)
    x3, x4 = min(x3, x4), max(x3, x4)
    x1, x2 = min(x1, x2), max(x1, x2)
    x4, x6 = min(x4, x6), max(x4, x6)
    x2, x3 = min(x2, x3), max(x2, x3)
    x4, x5 = min(x4, x5), max(x4, x5)
    x1, x2 = min(x1, x2), max(x1, x2)
    x3, x4 = min(x3, x4), max(x3, x4)
    x5, x6 = min(x5, x6), max(x5, x6)
    return x3


@njit(cache=True, nogil=True)
def median_along(a, half, axis):
    """Median of the finite values of ``a`` (H, W) float32 within ``half`` pixels along ``axis``
    (0: rows, 1: columns); NaN where the window holds none."""
    H, W = a.shape
    out = np.empty_like(a)
    buf = np.empty(2 * half + 1, np.float32)
    for i in range(H):
        for j in range(W):
            if half == 3 and (3 <= (i if axis == 0 else j) < (H if axis == 0 else W) - 3):
                # (a whole window of seven, the usual case: its values through the network when
                # all are finite; the same middle value as the insertion sort below gives)
                if axis == 0:
                    v0, v1, v2, v3 = a[i - 3, j], a[i - 2, j], a[i - 1, j], a[i, j]
                    v4, v5, v6 = a[i + 1, j], a[i + 2, j], a[i + 3, j]
                else:
                    v0, v1, v2, v3 = a[i, j - 3], a[i, j - 2], a[i, j - 1], a[i, j]
                    v4, v5, v6 = a[i, j + 1], a[i, j + 2], a[i, j + 3]
                if (v0 == v0 and v1 == v1 and v2 == v2 and v3 == v3 and v4 == v4 and v5 == v5
                        and v6 == v6):
                    out[i, j] = _median7(v0, v1, v2, v3, v4, v5, v6)
                    continue
            m = 0
            for d in range(-half, half + 1):
                ii = i + d if axis == 0 else i
                jj = j + d if axis == 1 else j
                if 0 <= ii < H and 0 <= jj < W:
                    v = a[ii, jj]
                    if v == v:  # finite (the angles are never infinite)
                        k = m  # insertion sort: the window is short
                        while k > 0 and buf[k - 1] > v:
                            buf[k] = buf[k - 1]
                            k -= 1
                        buf[k] = v
                        m += 1
            if m == 0:
                out[i, j] = np.nan
            elif m % 2 == 1:
                out[i, j] = buf[m // 2]
            else:
                out[i, j] = 0.5 * (buf[m // 2 - 1] + buf[m // 2])
    return out
