"""Numba kernels of the per-plane merge (no input checks; callers in pieces.py check and convert).

Consecutive points of a curve are near consecutive segments of the curve they
overlap, so most nearest-segment queries follow the last answer along the
polyline. The others are exact searches over chunks of 16 segments, skipping
chunks whose bounding box is farther than the best so far; and a point whose
exact distance is known bounds its successors' (minus the step between them),
so a new stretch far from every piece costs a subtraction per point.
"""

from __future__ import annotations

import numpy as np
from numba import njit, types


#: Segments per chunk of the two-level search (a box per chunk).
_CHUNK = 16


@njit(cache=True)
def _chunk_boxes(P, nxt):
    """Bounding box of each run of _CHUNK consecutive segments g -> nxt[g]: (C, 4) xmin, ymin, xmax, ymax."""
    m = P.shape[0]
    C = (m + _CHUNK - 1) // _CHUNK
    box = np.empty((C, 4))
    for c in range(C):
        x0 = y0 = np.inf
        x1 = y1 = -np.inf
        for g in range(c * _CHUNK, min((c + 1) * _CHUNK, m)):
            for v in (g, nxt[g]):
                x0 = min(x0, P[v, 0])
                y0 = min(y0, P[v, 1])
                x1 = max(x1, P[v, 0])
                y1 = max(y1, P[v, 1])
        box[c, 0] = x0
        box[c, 1] = y0
        box[c, 2] = x1
        box[c, 3] = y1
    return box


@njit(cache=True, inline="always")  # (called per point: inlined, 6% off the merge, same results)
def _track(x, y, P, nxt, prev, g0, W):
    """Descend from segment g0 along its polyline to the nearest segment (at most W steps each way).

    Returns (g, t, distance, found): found is False when the descent ran W steps
    without reaching a minimum (then the caller searches exactly).
    """
    j = nxt[g0]
    if j == g0:  # an open polyline's last vertex: start from the segment before it
        g0 = prev[g0]
        j = nxt[g0]
        if j == g0:
            return -1, 0.0, np.inf, False
    bt, best = _seg_project(x, y, P[g0, 0], P[g0, 1], P[j, 0], P[j, 1])
    at = g0
    for direction in range(2):
        g = at
        for step in range(W + 1):
            h = nxt[g] if direction == 0 else prev[g]
            k = nxt[h]
            if h == g or k == h or h == at and step > 0:
                break
            t, d = _seg_project(x, y, P[h, 0], P[h, 1], P[k, 0], P[k, 1])
            if d >= best:
                break
            if step == W:
                return h, t, d, False
            best, at, bt, g = d, h, t, h
    return at, bt, best, True


@njit(cache=True, inline="always")
def _seg_project(px, py, ax, ay, bx, by):
    """(t, distance) of the closest point on segment a-b to p."""
    dx = bx - ax
    dy = by - ay
    L2 = dx * dx + dy * dy
    t = 0.0
    if L2 > 0:
        t = ((px - ax) * dx + (py - ay) * dy) / L2
        t = min(max(t, 0.0), 1.0)
    cx = ax + t * dx - px
    cy = ay + t * dy - py
    return t, np.sqrt(cx * cx + cy * cy)


# one signature for every caller (read-only points take writable ones too): without it numba
# compiled four variants, for the literal 0 and -1 some callers pass and for writable points
@njit(types.Tuple((types.int64, types.float64, types.float64))(
    types.float64, types.float64, types.Array(types.float64, 2, "C", readonly=True), types.Array(types.int64, 1, "C"),
    types.Array(types.float64, 2, "C"), types.int64, types.int64, types.int64, types.float64, types.float64),
    cache=True)
def _nearest_segment(x, y, P, nxt, box, lo, hi, at, bt, best):
    """Exact nearest segment g -> nxt[g] with lo <= g < hi: (g, t, distance); g = -1 if none.

    Chunks whose box is farther than the best so far are skipped; (at, bt, best) is a
    known candidate to beat (at = -1, best = inf when there is none).
    """
    for c in range(lo // _CHUNK, (hi + _CHUNK - 1) // _CHUNK):
        ox = max(box[c, 0] - x, x - box[c, 2], 0.0)
        oy = max(box[c, 1] - y, y - box[c, 3], 0.0)
        if ox * ox + oy * oy >= best * best:
            continue
        for g in range(max(c * _CHUNK, lo), min((c + 1) * _CHUNK, hi)):
            j = nxt[g]
            if j == g:
                continue
            t, d = _seg_project(x, y, P[g, 0], P[g, 1], P[j, 0], P[j, 1])
            if d < best:
                best = d
                at = g
                bt = t
    return at, bt, best


@njit(cache=True, nogil=True)
def merge_core(npts, nw, nfp, nsig, P, Pw, Pfp, Psig, starts, closed, same_way, min_run, end_slack):
    """Classify a new observation against a plane's pieces and fold its overlaps in.

    Parameters: the new points (n, 2) with weights, footprints and sigmas; the
    pieces concatenated (P (m, 2), Pw, Pfp, Psig), their ``starts`` (K + 1,) and
    ``closed`` (K,) flags. P, Pw and Psig are updated in place by the folds.

    Returns ``runs`` (R, 4) int64 rows (is_overlap, piece, i0, i1) and, per new
    point, ``index_of`` (its nearest vertex's index within its piece, -1 if far).

    The steps, each a kernel of its own: link the pieces' vertices (owner, previous,
    next); 1. flag each new point overlapping the piece it is nearest to; 2. flip runs
    of flags too short to mean anything; 3. cut the flags into runs, one piece each;
    4. fold each overlapping run into its piece's points.
    """
    owner, prev, nxt = _piece_links(starts, closed, P.shape[0])
    box = _chunk_boxes(P, nxt)
    ov, near = _overlap_flags(npts, nfp, nsig, P, Pfp, Psig, prev, nxt, box, same_way)
    if npts.shape[0] >= 2 * min_run:
        ov = _flip_short_runs(ov, min_run)
    runs, index_of = _overlap_runs(ov, near, owner, starts, closed, end_slack)
    _fold_runs(runs, npts, nw, nfp, nsig, near, P, Pw, Pfp, Psig, starts)
    return runs, index_of


@njit(cache=True, nogil=True)
def _piece_links(starts, closed, m):
    """(owner, prev, nxt) (m,) per vertex: its piece, and the vertices before and after it
    along the piece (a loop wraps round; an open piece's ends point at themselves)."""
    owner = np.empty(m, np.int64)
    prev = np.empty(m, np.int64)
    nxt = np.empty(m, np.int64)
    for k in range(closed.shape[0]):
        a, b = starts[k], starts[k + 1]
        for g in range(a, b):
            owner[g] = k
            prev[g] = g - 1
            nxt[g] = g + 1
        prev[a] = b - 1 if closed[k] else a
        nxt[b - 1] = a if closed[k] else b - 1
    return owner, prev, nxt


@njit(cache=True, nogil=True)
def _overlap_flags(npts, nfp, nsig, P, Pfp, Psig, prev, nxt, box, same_way):
    """Step 1: (ov, near) (n,): whether each new point overlaps the piece it is nearest to
    (within the joint tolerance of the nearest segment, running the same way, and not more
    than its footprint beyond an open piece's end), and that segment's nearer vertex (-1
    for a point farther than every tolerance from every piece)."""
    n = npts.shape[0]
    m = P.shape[0]
    # the largest joint tolerance: a point farther than it from every segment overlaps nothing
    smax_n = 0.0
    fmax_n = 0.0
    for i in range(n):
        smax_n = max(smax_n, nsig[i])
        fmax_n = max(fmax_n, nfp[i])
    smax_p = 0.0
    fmax_p = 0.0
    for g in range(m):
        smax_p = max(smax_p, Psig[g])
        fmax_p = max(fmax_p, Pfp[g])
    tol_max = 3.0 * np.sqrt(smax_n ** 2 + smax_p ** 2) + fmax_n + fmax_p
    ov = np.zeros(n, np.bool_)
    near = np.full(n, -1, np.int64)
    g = -1
    lb = -1.0  # a lower bound on the current point's distance to every segment
    t = 0.0
    d = np.inf
    for i in range(n):
        x = npts[i, 0]
        y = npts[i, 1]
        if i > 0:
            lb -= np.sqrt((x - npts[i - 1, 0]) ** 2 + (y - npts[i - 1, 1]) ** 2)
        if lb > tol_max:
            continue  # still far from every piece: new ground (most of a new view's points)
        # consecutive points are near consecutive segments: follow the last one; when lost,
        # search exactly (the tracked answer is the bound to beat)
        if g >= 0:
            g, t, d, inside = _track(x, y, P, nxt, prev, g, 4)
            e = g if t < 0.5 else nxt[g]
            if not (inside and d <= 0.5 * (3.0 * np.sqrt(nsig[i] ** 2 + Psig[e] ** 2) + nfp[i] + Pfp[e])):
                g, t, d = _nearest_segment(x, y, P, nxt, box, 0, m, g, t, d)
        else:
            g, t, d = _nearest_segment(x, y, P, nxt, box, 0, m, -1, 0.0, np.inf)
        lb = d
        if g < 0:
            continue
        j = nxt[g]
        e = g if t < 0.5 else j  # the segment's nearer vertex
        near[i] = e
        tol = 3.0 * np.sqrt(nsig[i] ** 2 + Psig[e] ** 2) + nfp[i] + Pfp[e]
        if d > tol:
            continue
        if (t >= 1.0 and nxt[j] == j) or (t <= 0.0 and prev[g] == g):
            # nearest to an open piece's end vertex: a point more than a footprint beyond the
            # end (along the end segment) extends the piece, it does not overlap it
            sx = P[j, 0] - P[g, 0]
            sy = P[j, 1] - P[g, 1]
            sl = np.sqrt(sx * sx + sy * sy)
            if sl > 0:
                along = ((x - P[g, 0]) * sx + (y - P[g, 1]) * sy) / sl
                beyond = along - sl if t >= 1.0 else -along
                if beyond > nfp[i]:
                    continue
        if n >= 5:
            ia = max(i - 1, 0)
            ib = min(i + 1, n - 1)
            tx = npts[ib, 0] - npts[ia, 0]
            ty = npts[ib, 1] - npts[ia, 1]
            ux = P[j, 0] - P[g, 0]
            uy = P[j, 1] - P[g, 1]
            nt = np.sqrt(tx * tx + ty * ty) * np.sqrt(ux * ux + uy * uy)
            if nt <= 0 or (tx * ux + ty * uy) <= same_way * nt:
                continue
        ov[i] = True
    return ov, near


@njit(cache=True, nogil=True)
def _flip_short_runs(ov, min_run):
    """Step 2: the flags with every run shorter than ``min_run`` between two runs of the other
    kind flipped (noise at the tolerance's edge), all judged on the flags as given."""
    n = ov.shape[0]
    f = ov.copy()
    a = 0
    while a < n:
        b = a + 1
        while b < n and ov[b] == ov[a]:
            b += 1
        if b - a < min_run and a > 0 and b < n:
            for i in range(a, b):
                f[i] = not ov[a]
        a = b
    return f


@njit(cache=True, nogil=True)
def _overlap_runs(ov, near, owner, starts, closed, end_slack):
    """Step 3: (runs (R, 4), index_of (n,)): the new points cut into runs (is_overlap, piece,
    i0, i1): an overlap stays with one piece, and is cut where it passes from an open piece's
    tail onto its head. A point flipped on by step 2 but near nothing cannot overlap (``ov``
    is cleared there). ``index_of`` is each point's nearest vertex within its piece."""
    n = ov.shape[0]
    index_of = np.full(n, -1, np.int64)
    piece_of = np.full(n, -1, np.int64)
    for i in range(n):
        g = near[i]
        if g >= 0:
            piece_of[i] = owner[g]
            index_of[i] = g - starts[owner[g]]
        elif ov[i]:
            ov[i] = False
    runs = np.empty((n, 4), np.int64)
    R = 0
    i = 0
    while i < n:
        j = i
        if ov[i]:
            k = piece_of[i]
            size = starts[k + 1] - starts[k]
            j += 1
            while j < n and ov[j] and piece_of[j] == k and not (
                    (not closed[k]) and size > 8 * end_slack
                    and index_of[j - 1] >= size - 1 - end_slack and index_of[j] <= end_slack):
                j += 1
            runs[R, 0] = 1
            runs[R, 1] = k
        else:
            while j < n and not ov[j]:
                j += 1
            runs[R, 0] = 0
            runs[R, 1] = -1
        runs[R, 2] = i
        runs[R, 3] = j
        R += 1
        i = j
    return runs[:R], index_of


@njit(cache=True, nogil=True)
def _fold_runs(runs, npts, nw, nfp, nsig, near, P, Pw, Pfp, Psig, starts):
    """Step 4: each overlapping run (of two points or more) folded into its piece: every vertex
    of the piece within the joint tolerance of the run's stretch moves to the weighted mean of
    itself and its nearest point on the stretch (weights add; an end vertex of the stretch is
    not moved by the stretch's own end), and the piece's sigmas follow its weights."""
    n = npts.shape[0]
    m = P.shape[0]
    R = runs.shape[0]
    has_ov = False
    for r in range(R):
        if runs[r, 0] == 1 and runs[r, 3] - runs[r, 2] >= 2:
            has_ov = True
    if not has_ov:
        return
    med_sig = np.median(nsig)
    med_fp = np.median(nfp)
    nnxt = np.arange(1, n + 1)
    nnxt[n - 1] = n - 1
    nprev = np.arange(-1, n - 1)
    nprev[0] = 0
    nbox = _chunk_boxes(npts, nnxt)
    # the classification's answers, inverted: a new point next to each vertex (a simplified
    # piece's vertices lie many new points apart, beyond a short track)
    hint = np.full(m, -1, np.int64)
    for i in range(n):
        if near[i] >= 0 and hint[near[i]] < 0:
            hint[near[i]] = i
    for r in range(R):
        if runs[r, 0] != 1 or runs[r, 3] - runs[r, 2] < 2:
            continue
        k = runs[r, 1]
        a = max(runs[r, 2] - 1, 0)
        b = min(runs[r, 3] + 1, n)
        L = b - a
        bx0 = np.inf
        by0 = np.inf
        bx1 = -np.inf
        by1 = -np.inf
        for i in range(a, b):
            bx0 = min(bx0, npts[i, 0])
            by0 = min(by0, npts[i, 1])
            bx1 = max(bx1, npts[i, 0])
            by1 = max(by1, npts[i, 1])
        any_cov = False
        v = -1
        for g in range(starts[k], starts[k + 1]):
            tol = 3.0 * np.sqrt(Psig[g] ** 2 + med_sig ** 2) + Pfp[g] + med_fp
            x = P[g, 0]
            y = P[g, 1]
            if x < bx0 - tol or x > bx1 + tol or y < by0 - tol or y > by1 + tol:
                continue
            found = False
            if hint[g] >= 0:  # a new point that found this vertex nearest: start beside it
                v = min(max(hint[g], a), b - 2)
            if v >= 0:
                v, t, d, inside = _track(x, y, npts, nnxt, nprev, v, 4)
                # the window may stray outside the stretch a..b-1: then search exactly
                found = inside and d <= 0.5 * tol and a <= v < b - 1
            if not found:
                v, t, d = _nearest_segment(x, y, npts, nnxt, nbox, a, b - 1, -1, 0.0, np.inf)
            if v < 0:
                continue
            s = v - a
            if d > tol or (s == 0 and t == 0.0) or (s == L - 2 and t == 1.0):
                continue
            cx = npts[a + s, 0] + t * (npts[a + s + 1, 0] - npts[a + s, 0])
            cy = npts[a + s, 1] + t * (npts[a + s + 1, 1] - npts[a + s, 1])
            wq = (1.0 - t) * nw[a + s] + t * nw[a + min(s + 1, L - 1)]
            tot = Pw[g] + wq
            P[g, 0] = (x * Pw[g] + cx * wq) / tot
            P[g, 1] = (y * Pw[g] + cy * wq) / tot
            Pw[g] = tot
            any_cov = True
        if any_cov:
            for g in range(starts[k], starts[k + 1]):
                Psig[g] = np.sqrt(1.0 / Pw[g])


@njit(cache=True)
def polyline_length(pts, closed):
    n = pts.shape[0]
    total = 0.0
    for i in range(n - 1):
        total += np.sqrt((pts[i + 1, 0] - pts[i, 0]) ** 2 + (pts[i + 1, 1] - pts[i, 1]) ** 2)
    if closed and n > 1:
        total += np.sqrt((pts[0, 0] - pts[n - 1, 0]) ** 2 + (pts[0, 1] - pts[n - 1, 1]) ** 2)
    return total


@njit(cache=True, nogil=True)
def any_far(pts, P, starts, closed, thresh, same_way, min_way):
    """Whether any of ``pts`` (an ordered polyline) lies farther than ``thresh`` from every
    segment of the pieces, or (with ``same_way`` > -1 and at least ``min_way`` points) mostly
    nearest to segments running another way (cosine of the angle between their directions,
    over +-3 points, at most ``same_way``, at more than half the points).

    A point's distance to the segment followed from its predecessor's bounds its true
    distance from above: only points that look far are measured against every segment.
    """
    m = P.shape[0]
    n = pts.shape[0]
    nxt = np.arange(1, m + 1)
    prev = np.arange(-1, m - 1)
    for k in range(closed.shape[0]):
        a, b = starts[k], starts[k + 1]
        nxt[b - 1] = a if closed[k] else b - 1
        prev[a] = b - 1 if closed[k] else a
    box = _chunk_boxes(P, nxt)
    g = -1
    other = 0  # points nearest to a segment running another way
    for i in range(n):
        x = pts[i, 0]
        y = pts[i, 1]
        d = np.inf
        if g >= 0:
            g, t, d, inside = _track(x, y, P, nxt, prev, g, 8)
        if d > thresh:
            g, t, d = _nearest_segment(x, y, P, nxt, box, 0, m, -1, 0.0, np.inf)
            if g < 0 or d > thresh:
                return True
        if same_way > -1.0 and n >= min_way:  # a few points' tangents say little: nearness decides
            ia = max(i - 3, 0)  # a wide window: fragments are noisy
            ib = min(i + 3, n - 1)
            tx = pts[ib, 0] - pts[ia, 0]
            ty = pts[ib, 1] - pts[ia, 1]
            j = nxt[g]
            ux = P[j, 0] - P[g, 0]
            uy = P[j, 1] - P[g, 1]
            nt = np.sqrt(tx * tx + ty * ty) * np.sqrt(ux * ux + uy * uy)
            if nt > 0 and tx * ux + ty * uy <= same_way * nt:
                other += 1
    return 2 * other > n


@njit(cache=True, nogil=True)
def observation_weights(q, sensor2d, ranges, offsets, has_ends, step, sigma_r, leap):
    """Footprint, position sigma and weight of each point of a view's new curves.

    ``q`` (N, 2) plane coordinates of all the curves, one after the other (curve c is
    ``offsets[c]:offsets[c + 1]``), ``sensor2d`` (C, 2) the sensor's position in curve c's
    plane coordinates (a point's in-plane beam is q minus it), ``has_ends`` (C,) whether
    curve c is open. A range error moves a point across the contour by sigma_r / cos(angle
    between beam and contour normal); the last three points at each end of an open curve are
    down-weighted (grazing samples and mixed pixels live there). ``leaps`` (C,) counts each curve's segments longer
    than ``leap`` footprints.
    """
    N = q.shape[0]
    fp = np.empty(N)
    sig = np.empty(N)
    w = np.empty(N)
    leaps = np.zeros(offsets.shape[0] - 1, np.int64)
    for c in range(offsets.shape[0] - 1):
        lo, hi = offsets[c], offsets[c + 1]
        n = hi - lo
        for i in range(lo, hi):
            fp[i] = ranges[i] * step
            a = max(i - 1, lo)
            b = min(i + 1, hi - 1)
            tx = q[b, 0] - q[a, 0]
            ty = q[b, 1] - q[a, 1]
            tn = max(np.sqrt(tx * tx + ty * ty), 1e-12)
            bx = q[i, 0] - sensor2d[c, 0]
            by = q[i, 1] - sensor2d[c, 1]
            bn = max(np.sqrt(bx * bx + by * by), 1e-12)
            cos = abs(bx * -ty + by * tx) / (tn * bn)
            cos = min(max(cos, 0.1), 1.0)
            sig[i] = np.sqrt((sigma_r / cos) ** 2 + (0.05 * fp[i]) ** 2)
            w[i] = 1.0 / sig[i] ** 2
        if has_ends[c]:
            for i, f in enumerate((0.25, 0.5, 0.75)):
                if i < n // 2:
                    w[lo + i] *= f
                    w[hi - 1 - i] *= f
        # segments longer than leap x the larger footprint of their ends (the closing one too)
        for i in range(lo, hi):
            j = i + 1 if i + 1 < hi else lo
            if j == lo and has_ends[c]:
                break
            L = np.sqrt((q[j, 0] - q[i, 0]) ** 2 + (q[j, 1] - q[i, 1]) ** 2)
            if L > leap * max(fp[i], fp[j]):
                leaps[c] += 1
    return fp, sig, w, leaps


@njit(cache=True, nogil=True)
def redundancy_candidates(P, sig, fp, off, closed, fresh):
    """The open pieces worth testing for redundancy (tidy._redundancy_candidates), ascending.

    ``P`` (N, 2), ``sig`` and ``fp`` (N,) the pieces' points, one piece after the other
    (piece k is ``off[k]:off[k + 1]``), ``closed`` and ``fresh`` (K,) bool. A piece's reach is
    3 sigma + 2 footprints (its largest); a candidate's threshold is its reach plus the
    largest of the others' (pieces of two points or more); it must be open, changed or meeting
    a changed piece's box within the threshold, and its first, middle and last points each
    within the threshold of another piece's box.
    """
    n = closed.shape[0]
    out = np.empty(n, np.int64)
    if n < 2:
        return out[:0]
    box = np.full((n, 4), np.nan)
    reach = np.zeros(n)
    r = np.full(n, -np.inf)
    for k in range(n):
        a, b = off[k], off[k + 1]
        if b <= a:
            continue
        x0, y0, x1, y1 = P[a, 0], P[a, 1], P[a, 0], P[a, 1]
        s, f = sig[a], fp[a]
        for g in range(a + 1, b):
            x0 = min(x0, P[g, 0])
            x1 = max(x1, P[g, 0])
            y0 = min(y0, P[g, 1])
            y1 = max(y1, P[g, 1])
            s = max(s, sig[g])
            f = max(f, fp[g])
        box[k, 0], box[k, 1], box[k, 2], box[k, 3] = x0, y0, x1, y1
        reach[k] = 3.0 * s + 2.0 * f
        if b - a >= 2:
            r[k] = reach[k]
    m = 0
    last = P.shape[0] - 1
    for a in range(n):
        size = off[a + 1] - off[a]
        if closed[a] or size < 1:
            continue
        best = -np.inf
        for b in range(n):
            if b != a and r[b] > best:
                best = r[b]
        th = reach[a] + best
        if not np.isfinite(th):
            continue
        # its first, middle and last points each within reach of another piece's box
        covered = True
        for j in range(3):
            i = off[a] if j == 0 else (off[a] + size // 2 if j == 1 else off[a + 1] - 1)
            i = min(max(i, 0), last)
            x, y = P[i, 0], P[i, 1]
            hit = False
            for b in range(n):
                if b != a and off[b + 1] - off[b] >= 2 and box[b, 0] - th <= x <= box[b, 2] + th \
                        and box[b, 1] - th <= y <= box[b, 3] + th:
                    hit = True
                    break
            if not hit:
                covered = False
                break
        if not covered:
            continue
        ok = fresh[a]
        if not ok:
            for b in range(n):
                if b != a and off[b + 1] - off[b] >= 2 and fresh[b] and box[b, 0] <= box[a, 2] + th \
                        and box[b, 2] >= box[a, 0] - th and box[b, 1] <= box[a, 3] + th and box[b, 3] >= box[a, 1] - th:
                    ok = True
                    break
        if ok:
            out[m] = a
            m += 1
    return out[:m]
