"""Numba kernels of the device-frame extraction, pass 2: tracing the crossings into curves,
and the curves' points to the modeling frame. Conventions: ``_pixels.py``."""

from __future__ import annotations

import numpy as np
from numba import njit

# (numba compiles these codes in as constants and caches by this file's own stamp: the codes
# are ends.EndReason's, fixed, so a cache can never hold other ones)
from ._pixels import BORDER, BOUND, CLOSED, MISSING, apart, cell_state
from ._tables import SEGMENTS, TRIANGLES

# Neighbour across edge e: (d_row, d_col, the same edge seen from the neighbour).
_NB = np.array([[-1, 0, 2], [0, 1, 3], [1, 0, 0], [0, -1, 1]], np.int64)


@njit(cache=True, inline="always")
def _end_reason(r, dx, dy, dz, ang_h, ang_v, sec_max, slack, blocked, ni, nj):
    H, W = r.shape
    if ni < 0 or nj < 0 or ni >= H - 1 or nj >= W - 1:
        return BORDER
    s = cell_state(r, dx, dy, dz, ang_h, ang_v, sec_max, slack, blocked, ni, nj)
    return s if s != 0 else BOUND


@njit(cache=True)
def _saddle_centre(r, dx, dy, dz, n, c0, eps_rel, i, j, L):
    """1 if the mean of a saddle cell's four samples lies above level L (rare: called for saddles only)."""
    fm = 0.0
    rm = 0.0
    for (a, b) in ((i, j), (i, j + 1), (i + 1, j + 1), (i + 1, j)):
        ra = np.float64(r[a, b])
        fm += ra * (n[0] * dx[a, b] + n[1] * dy[a, b] + n[2] * dz[a, b]) + c0
        rm += ra
    return 1 if 0.25 * fm > L + eps_rel * 0.25 * rm else 0


@njit(cache=True, nogil=True)
def trace_curves(band, r, dx, dy, dz, n, c0, eps_rel, ang_h, ang_v, sec_max, slack, blocked, levels,
                 rows, cols, k0s, counts, kinds, row_start, starts, visited, k_lo, k_hi):
    """Pass 2: follow every crossing segment of levels k_lo <= k < k_hi into ordered polylines.

    ``starts`` (M + 1,) is the prefix sum of ``counts`` (cell a's entries are
    starts[a]:starts[a + 1], one per level it spans) and ``visited`` (2 * starts[M],)
    bool the walk's marks, shared by calls on disjoint level ranges (each marks
    only its own levels' entries, so two threads may trace two ranges at once).

    Returns
    -------
    pts (P, 3) float64 device points; pix (P, 2) float64 (row, col) sub-pixel
    positions; rng (P,) float64 interpolated ranges; offsets (C + 1,) int64;
    level (C,) int64 sorted-level index; closed (C,) bool; reasons (C, 2) int8
    (start, end; CLOSED for closed curves).

    Notes
    -----
    From an unvisited segment the walk goes backwards to the chain's start (or
    once round a loop), then forwards to its end, so every segment is visited
    once. It is written out in one function on purpose: numba calls that
    pass many arrays cost about 100 ns each, which would dominate. Edge 4 is
    a triangle cell's diagonal: a curve that reaches it ends there (reason
    MISSING); its records carry edge code 4 + missing corner.
    """
    H, W = band.shape
    M = rows.shape[0]
    n_entries = 0  # this range's entries: the capacity of the walk's buffers
    for a in range(M):
        n_entries += max(min(k0s[a] + counts[a], k_hi) - max(k0s[a], k_lo), 0)
    # Crossings found by the walk, as (cell row, cell col, edge code, level); points come after.
    cap = 4 * n_entries + 16
    rec = np.empty((cap, 4), np.int64)
    back = np.empty((2 * n_entries + 2, 4), np.int64)
    offsets = np.empty(n_entries + 1, np.int64)
    level = np.empty(n_entries, np.int64)
    closed = np.empty(n_entries, np.bool_)
    reasons = np.empty((n_entries, 2), np.int8)
    n_rec = 0
    n_cur = 0
    offsets[0] = 0
    n_rows = row_start.shape[0]
    for a0 in range(M):
        i0 = rows[a0]
        j0 = cols[a0]
        kind0 = kinds[a0]
        for k in range(max(k0s[a0], k_lo), min(k0s[a0] + counts[a0], k_hi)):
            L = levels[k]
            for s0 in range(1 if kind0 >= 0 else 2):
                if visited[2 * (starts[a0] + k - k0s[a0]) + s0]:
                    continue
                case0 = ((k < band[i0, j0]) | ((k < band[i0, j0 + 1]) << 1)
                         | ((k < band[i0 + 1, j0 + 1]) << 2) | ((k < band[i0 + 1, j0]) << 3))
                if kind0 >= 0:
                    e_in0 = TRIANGLES[kind0, case0, 0]
                    e_out0 = TRIANGLES[kind0, case0, 1]
                else:
                    cen0 = 0
                    if case0 == 5 or case0 == 10:
                        cen0 = _saddle_centre(r, dx, dy, dz, n, c0, eps_rel, i0, j0, L)
                    e_in0 = SEGMENTS[case0, cen0, s0, 0]
                    e_out0 = SEGMENTS[case0, cen0, s0, 1]
                if e_in0 < 0:
                    continue
                visited[2 * (starts[a0] + k - k0s[a0]) + s0] = True
                is_closed = False
                start_reason = CLOSED
                end_reason = CLOSED
                n_back = 0
                for direction in range(2):  # 0: backwards from the first segment, 1: forwards from it
                    if direction == 1:
                        if is_closed:
                            break
                        # the backward records, reversed, come first; then the first segment's entry
                        for b in range(n_back - 1, -1, -1):
                            for c in range(4):
                                rec[n_rec, c] = back[b, c]
                            n_rec += 1
                    ci, cj, ca, cs, ckind, c_in, c_out = i0, j0, a0, s0, kind0, e_in0, e_out0
                    if direction == 1:
                        rec[n_rec, 0] = ci
                        rec[n_rec, 1] = cj
                        rec[n_rec, 2] = c_in if c_in < 4 else 4 + ckind
                        rec[n_rec, 3] = k
                        n_rec += 1
                    while True:
                        e = c_in if direction == 0 else c_out
                        found = False
                        na = -1
                        reason = MISSING
                        if e != 4:  # edge 4, a triangle's diagonal: the data end here
                            ni = ci + _NB[e, 0]
                            nj = cj + _NB[e, 1]
                            ne = _NB[e, 2]
                            if 0 <= ni < H - 1 and 0 <= nj < W - 1:
                                if ni == ci:  # same row: the neighbour, if active, is next in the list
                                    cand = ca + (nj - cj)
                                    if 0 <= cand < M and rows[cand] == ni and cols[cand] == nj:
                                        na = cand
                                else:
                                    lo = row_start[ni]
                                    end = row_start[ni + 1] if ni + 1 < n_rows else M
                                    hi = end
                                    while lo < hi:
                                        mid = (lo + hi) >> 1
                                        if cols[mid] < nj:
                                            lo = mid + 1
                                        else:
                                            hi = mid
                                    if lo < end and cols[lo] == nj:
                                        na = lo
                            if na >= 0 and k0s[na] <= k < k0s[na] + counts[na]:
                                nkind = kinds[na]
                                nse = ((k < band[ni, nj]) | ((k < band[ni, nj + 1]) << 1)
                                       | ((k < band[ni + 1, nj + 1]) << 2) | ((k < band[ni + 1, nj]) << 3))
                                # the neighbour's segment that continues through the shared edge
                                if nkind >= 0:
                                    ns = 0
                                    n_in = TRIANGLES[nkind, nse, 0]
                                    n_out = TRIANGLES[nkind, nse, 1]
                                    found = (n_out if direction == 0 else n_in) == ne
                                else:
                                    ncen = 0
                                    if nse == 5 or nse == 10:
                                        ncen = _saddle_centre(r, dx, dy, dz, n, c0, eps_rel, ni, nj, L)
                                    ns = 0 if SEGMENTS[nse, ncen, 0, 1 - direction] == ne else 1
                                    n_in = SEGMENTS[nse, ncen, ns, 0]
                                    n_out = SEGMENTS[nse, ncen, ns, 1]
                                    found = True
                            if not found:
                                reason = _end_reason(r, dx, dy, dz, ang_h, ang_v, sec_max, slack, blocked, ni, nj)
                        if not found:
                            if direction == 0:
                                start_reason = reason
                            else:
                                end_reason = reason
                                rec[n_rec, 0] = ci
                                rec[n_rec, 1] = cj
                                rec[n_rec, 2] = e if e < 4 else 4 + ckind
                                rec[n_rec, 3] = k
                                n_rec += 1
                            break
                        if ni == i0 and nj == j0 and ns == s0:  # round a loop, back at the first segment
                            is_closed = True
                            break
                        ci, cj, ca, cs, ckind, c_in, c_out = ni, nj, na, ns, nkind, n_in, n_out
                        visited[2 * (starts[ca] + k - k0s[ca]) + cs] = True
                        if direction == 0:
                            back[n_back, 0] = ci
                            back[n_back, 1] = cj
                            back[n_back, 2] = c_in if c_in < 4 else 4 + ckind
                            back[n_back, 3] = k
                            n_back += 1
                        else:
                            rec[n_rec, 0] = ci
                            rec[n_rec, 1] = cj
                            rec[n_rec, 2] = c_in if c_in < 4 else 4 + ckind
                            rec[n_rec, 3] = k
                            n_rec += 1
                if is_closed:
                    # the loop from the first segment on: its entry, then the others in forward order
                    rec[n_rec, 0] = i0
                    rec[n_rec, 1] = j0
                    rec[n_rec, 2] = e_in0 if e_in0 < 4 else 4 + kind0
                    rec[n_rec, 3] = k
                    n_rec += 1
                    for b in range(n_back - 1, -1, -1):
                        for c in range(4):
                            rec[n_rec, c] = back[b, c]
                        n_rec += 1
                level[n_cur] = k
                closed[n_cur] = is_closed
                reasons[n_cur, 0] = start_reason
                reasons[n_cur, 1] = end_reason
                n_cur += 1
                offsets[n_cur] = n_rec
    pts, pix, rng = _crossing_points(rec[:n_rec], r, dx, dy, dz, n, c0, levels, ang_h, ang_v, sec_max, slack)
    return pts, pix, rng, offsets[: n_cur + 1], level[:n_cur], closed[:n_cur], reasons[:n_cur]


@njit(cache=True, nogil=True)
def _crossing_points(rec, r, dx, dy, dz, n, c0, levels, ang_h, ang_v, sec_max, slack):
    """Sub-pixel crossing of each (cell row, cell col, edge, level) record.

    Along the image line through the edge's samples p, q, their outer
    neighbours a (before p) and b (after q), when valid and on the same
    surface, give a curve X(t) through the samples: Catmull-Rom through
    a, p, q, b, or the parabola through a, p, q or p, q, b when only one is
    usable (curve ends). The crossing is the root of n . X(t) + c0 = L in
    [0, 1], by Newton from the linear root; without neighbours it is the
    linear root on the chord p-q. Curved surfaces seen at grazing incidence
    are where the chord cuts deep (error about s^2 / (8 rho) for sample
    spacing s); the polynomial follows them.
    """
    H, W = r.shape
    m = rec.shape[0]
    pts = np.empty((m, 3))
    pix = np.empty((m, 2))
    rng = np.empty(m)
    n0, n1, n2 = n[0], n[1], n[2]
    for q in range(m):
        i = rec[q, 0]
        j = rec[q, 1]
        e = rec[q, 2]
        L = levels[rec[q, 3]]
        # edge e joins pixels p -> q: 0 top (a-b), 1 right (b-c), 2 bottom (d-c), 3 left (a-d);
        # 4 + m a triangle's diagonal: b-d when corner a or c is missing, a-c when b or d is
        if e < 4:
            pi = i + (1 if e == 2 else 0)
            pj = j + (1 if e == 1 else 0)
            qi = i + (0 if e == 0 else 1)
            qj = j + (0 if e == 3 else 1)
        elif e == 4 or e == 6:
            pi, pj, qi, qj = i, j + 1, i + 1, j
        else:
            pi, pj, qi, qj = i, j, i + 1, j + 1
        di = qi - pi
        dj = qj - pj
        rp = np.float64(r[pi, pj])
        rq = np.float64(r[qi, qj])
        px, py, pz = rp * dx[pi, pj], rp * dy[pi, pj], rp * dz[pi, pj]
        qx, qy, qz = rq * dx[qi, qj], rq * dy[qi, qj], rq * dz[qi, qj]
        fp = n0 * px + n1 * py + n2 * pz + c0
        fq = n0 * qx + n1 * qy + n2 * qz + c0
        lam = (L - fp) / (fq - fp) if fq != fp else 0.5
        lam = min(max(lam, 0.0), 1.0)
        ai, aj = pi - di, pj - dj
        bi, bj = qi + di, qj + dj
        # a-p and q-b usable: both samples returned, and no jump between them
        use_a = False
        ra = 0.0
        if e < 4 and 0 <= ai < H and 0 <= aj < W:
            ra = np.float64(r[ai, aj])
            if ra > 0:
                g = ang_h[ai, min(aj, pj)] if di == 0 else ang_v[min(ai, pi), aj]
                use_a = not apart(r, dx, dy, dz, ai, aj, pi, pj, g, sec_max, slack)
        use_b = False
        rb = 0.0
        if e < 4 and 0 <= bi < H and 0 <= bj < W:
            rb = np.float64(r[bi, bj])
            if rb > 0:
                g = ang_h[qi, min(qj, bj)] if di == 0 else ang_v[min(qi, bi), qj]
                use_b = not apart(r, dx, dy, dz, qi, qj, bi, bj, g, sec_max, slack)
        t = lam
        if use_a or use_b:
            ax = ay = az = bx = by = bz = 0.0
            if use_a:
                ax, ay, az = ra * dx[ai, aj], ra * dy[ai, aj], ra * dz[ai, aj]
            if use_b:
                bx, by, bz = rb * dx[bi, bj], rb * dy[bi, bj], rb * dz[bi, bj]
            # (scalars, not 3-vectors: with the early stop below, about 10% of the pass)
            if use_a and use_b:  # Catmull-Rom through A, P, Q, B
                k1x, k1y, k1z = 0.5 * (qx - ax), 0.5 * (qy - ay), 0.5 * (qz - az)
                k2x = 0.5 * (2 * ax - 5 * px + 4 * qx - bx)
                k2y = 0.5 * (2 * ay - 5 * py + 4 * qy - by)
                k2z = 0.5 * (2 * az - 5 * pz + 4 * qz - bz)
                k3x = 0.5 * (-ax + 3 * px - 3 * qx + bx)
                k3y = 0.5 * (-ay + 3 * py - 3 * qy + by)
                k3z = 0.5 * (-az + 3 * pz - 3 * qz + bz)
            elif use_a:  # parabola through A (t = -1), P (0), Q (1)
                k1x, k1y, k1z = 0.5 * (qx - ax), 0.5 * (qy - ay), 0.5 * (qz - az)
                k2x = 0.5 * (qx - 2 * px + ax)
                k2y = 0.5 * (qy - 2 * py + ay)
                k2z = 0.5 * (qz - 2 * pz + az)
                k3x = k3y = k3z = 0.0
            else:  # parabola through P (0), Q (1), B (2)
                k1x = 0.5 * (-bx + 4 * qx - 3 * px)
                k1y = 0.5 * (-by + 4 * qy - 3 * py)
                k1z = 0.5 * (-bz + 4 * qz - 3 * pz)
                k2x = 0.5 * (bx - 2 * qx + px)
                k2y = 0.5 * (by - 2 * qy + py)
                k2z = 0.5 * (bz - 2 * qz + pz)
                k3x = k3y = k3z = 0.0
            g0 = n0 * px + n1 * py + n2 * pz + c0 - L
            g1 = n0 * k1x + n1 * k1y + n2 * k1z
            g2 = n0 * k2x + n1 * k2y + n2 * k2z
            g3 = n0 * k3x + n1 * k3y + n2 * k3z
            for _ in range(4):
                fv = ((g3 * t + g2) * t + g1) * t + g0
                dv = (3 * g3 * t + 2 * g2) * t + g1
                if dv == 0.0:
                    break
                tn = t - fv / dv
                if tn == t:  # converged: the iterations left would repeat this one exactly
                    break
                t = tn
            if 0.0 <= t <= 1.0 and abs(t - lam) < 0.5:
                x = ((k3x * t + k2x) * t + k1x) * t + px
                y = ((k3y * t + k2y) * t + k1y) * t + py
                z = ((k3z * t + k2z) * t + k1z) * t + pz
                pts[q, 0] = x
                pts[q, 1] = y
                pts[q, 2] = z
                pix[q, 0] = pi + t * di
                pix[q, 1] = pj + t * dj
                rng[q] = np.sqrt(x ** 2 + y ** 2 + z ** 2)
                continue
        # On the chord between the two samples: on the plane, since f is linear in the point.
        pts[q, 0] = (1.0 - lam) * px + lam * qx
        pts[q, 1] = (1.0 - lam) * py + lam * qy
        pts[q, 2] = (1.0 - lam) * pz + lam * qz
        pix[q, 0] = pi + lam * di
        pix[q, 1] = pj + lam * dj
        rng[q] = (1.0 - lam) * rp + lam * rq
    return pts, pix, rng


@njit(cache=True)
def to_plane_frames(pts, R, t, uvs, origins, plane_of, offsets, flip):
    """Device points of curves to each curve's plane: (P (N, 3) modeling frame, exactly on the
    plane; Q (N, 2) plane coordinates). Curve c is points offsets[c]:offsets[c + 1] on plane
    plane_of[c], whose origin is origins[plane_of[c]] and in-plane axes uvs[plane_of[c]] (rows
    u, v); with ``flip`` each curve's points are written in reverse order. One pass: numpy's
    (N, 3) x (3, 3) products and the gather of the origins cost ten times more, and a product
    that large woke OpenBLAS's threads, which then spun on the other cores (a 4 Mpx scan's
    extraction on a general family: 0.12 s of CPU each)."""
    n = pts.shape[0]
    P = np.empty((n, 3))
    Q = np.empty((n, 2))
    for c in range(plane_of.shape[0]):
        o = origins[plane_of[c]]
        uv = uvs[plane_of[c]]
        a, b = offsets[c], offsets[c + 1]
        for i in range(a, b):
            x = R[0, 0] * pts[i, 0] + R[0, 1] * pts[i, 1] + R[0, 2] * pts[i, 2] + t[0] - o[0]
            y = R[1, 0] * pts[i, 0] + R[1, 1] * pts[i, 1] + R[1, 2] * pts[i, 2] + t[1] - o[1]
            z = R[2, 0] * pts[i, 0] + R[2, 1] * pts[i, 1] + R[2, 2] * pts[i, 2] + t[2] - o[2]
            u = uv[0, 0] * x + uv[0, 1] * y + uv[0, 2] * z
            v = uv[1, 0] * x + uv[1, 1] * y + uv[1, 2] * z
            j = a + b - 1 - i if flip else i
            Q[j, 0] = u
            Q[j, 1] = v
            P[j, 0] = o[0] + u * uv[0, 0] + v * uv[1, 0]
            P[j, 1] = o[1] + u * uv[0, 1] + v * uv[1, 1]
            P[j, 2] = o[2] + u * uv[0, 2] + v * uv[1, 2]
    return P, Q


@njit(cache=True, nogil=True)
def reverse_curves(a, offsets):
    """Reverse each curve's rows of ``a`` (N, K) in place: curve c is rows offsets[c]:offsets[c + 1]
    (a fancy-index gather of the same rows costs several times more and copies)."""
    for c in range(offsets.shape[0] - 1):
        i, j = offsets[c], offsets[c + 1] - 1
        while i < j:
            for k in range(a.shape[1]):
                x = a[i, k]
                a[i, k] = a[j, k]
                a[j, k] = x
            i += 1
            j -= 1
