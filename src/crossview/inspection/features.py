"""Features of a design's section (circles and lines) and their fits to measured points."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["design_features", "fit_circle", "fit_line", "measure_features"]

#: A vertex turning by less than this (degrees) continues a line; a circle's vertices turn by
#: more, all the same way, by about the same angle.
_STRAIGHT_DEG = 0.5
_ARC_MAX_DEG = 25.0


def fit_circle(P):
    """(centre (2,), radius, RMS radial residual) of 2-D points: Kasa's algebraic fit, then
    Gauss-Newton on the geometric distances."""
    P = np.asarray(P, float)
    A = np.column_stack([2 * P, np.ones(len(P))])
    rhs = np.sum(P * P, axis=1)
    sol, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    c = sol[:2]
    r = math.sqrt(max(sol[2] + c @ c, 0.0))
    for _ in range(20):
        d = P - c
        dist = np.linalg.norm(d, axis=1)
        dist[dist == 0] = 1e-12
        res = dist - r
        J = np.column_stack([-d / dist[:, None], -np.ones(len(P))])
        step, *_ = np.linalg.lstsq(J, -res, rcond=None)
        c = c + step[:2]
        r = r + step[2]
        if np.linalg.norm(step) < 1e-12 * (1 + r):
            break
    res = np.linalg.norm(P - c, axis=1) - r
    return c, float(r), float(np.sqrt(np.mean(res ** 2)))


def fit_line(P):
    """(point (2,), unit direction (2,), straightness) of 2-D points: total least squares;
    straightness is the peak-to-valley of the residuals across the line."""
    P = np.asarray(P, float)
    c = P.mean(axis=0)
    _, _, Vt = np.linalg.svd(P - c, full_matrices=False)
    d = Vt[0]
    res = (P - c) @ np.array([-d[1], d[0]])
    return c, d, float(np.ptp(res)) if len(res) else 0.0


def design_features(rings, min_line: float):
    """Lines and circular arcs of a design section's rings ((N, 2) closed polygons, plane
    coordinates): each as a dict with "kind", its geometry, and the ring's vertex run that
    makes it ("ring", "start", "count").

    A line is a run of segments turning by under 0.5 degree at each vertex, at least
    ``min_line`` long; a circle, a run of at least six short segments turning the same way by
    0.5-25 degrees each whose vertices lie on one circle within 0.5% of its radius (a
    tessellated cylinder, cone or bore cut by the plane), "full" when it is the whole ring.
    """
    out = []
    for ri, R in enumerate(rings):
        R = np.asarray(R, float)
        if len(R) >= 2 and np.allclose(R[0], R[-1]):
            R = R[:-1]
        R = _drop_collinear(R)
        n = len(R)
        if n < 3:
            continue
        seg = np.roll(R, -1, axis=0) - R  # segment i: vertex i -> i + 1
        L = np.linalg.norm(seg, axis=1)
        ang = np.degrees(np.arctan2(seg[:, 1], seg[:, 0]))
        turn = (np.roll(ang, -1) - ang + 180) % 360 - 180  # at vertex i + 1, from segment i to i + 1
        straight = np.abs(turn) < _STRAIGHT_DEG
        arcish = (np.abs(turn) >= _STRAIGHT_DEG) & (np.abs(turn) <= _ARC_MAX_DEG)
        # lines: chains of segments joined by straight vertices
        for start, count in _chains(straight, n):
            idx = [(start + j) % n for j in range(count)]
            length = float(L[idx].sum())
            if length >= min_line:
                a, b = R[idx[0]], R[(idx[-1] + 1) % n]
                d = (b - a) / np.linalg.norm(b - a)
                out.append({"kind": "line", "ring": ri, "start": idx[0], "count": count, "point": (a + b) / 2,
                            "direction": d, "length": length, "a": a, "b": b})
        # circles: runs of arc-like vertices turning one way
        for sign in (1, -1):
            mask = arcish & (np.sign(turn) == sign)
            for start, count in _chains(mask, n):
                if count < 6:
                    continue
                full = bool(mask.all())
                vidx = [(start + j) % n for j in range(min(count + 1, n))]
                c, r, rms = fit_circle(R[vidx])
                if rms > 5e-3 * r:
                    continue
                out.append({"kind": "circle", "ring": ri, "start": vidx[0], "count": len(vidx), "centre": c,
                            "radius": r, "full": bool(full), "vertices": R[vidx], "ccw": sign > 0})
    return out


def _turns(R):
    seg = np.roll(R, -1, axis=0) - R
    ang = np.degrees(np.arctan2(seg[:, 1], seg[:, 0]))
    return np.roll((np.roll(ang, -1) - ang + 180) % 360 - 180, 1)  # at vertex i, from segment i - 1 to i


def _drop_collinear(R):
    """The ring without its vertices that turn by under 0.5 degree (a mesh's slice puts one
    wherever the plane crosses a triangle's diagonal)."""
    for _ in range(len(R)):
        if len(R) < 4:
            return R
        keep = np.abs(_turns(R)) >= _STRAIGHT_DEG
        if keep.all():
            return R
        R = R[keep] if keep.sum() >= 3 else R[:3]
    return R


def _chains(joint_ok, n):
    """(first segment, segment count) of the cyclic chains of segments whose joints all pass:
    ``joint_ok[i]`` joins segment i to segment i + 1; a segment whose joints both fail is a
    chain of its own."""
    if joint_ok.all():
        return [(0, n)]
    breaks = np.flatnonzero(~joint_ok)  # a chain ends at segment b, the next starts at b + 1
    out = []
    for j, b in enumerate(breaks):
        nxt = breaks[(j + 1) % len(breaks)]
        first = (b + 1) % n
        count = (nxt - b) % n or n
        out.append((int(first), int(count)))
    return out


def _distance_to_feature(P, f):
    if f["kind"] == "line":
        a, b = f["a"], f["b"]
        ab = b - a
        t = np.clip(((P - a) @ ab) / (ab @ ab), 0, 1)
        return np.linalg.norm(P - (a + t[:, None] * ab), axis=1)
    V = f["vertices"]
    d = np.abs(np.linalg.norm(P - f["centre"], axis=1) - f["radius"])
    if f["full"]:
        return d
    # an arc: points beyond its ends are as far as the nearest end
    ang = np.arctan2(*(P - f["centre"]).T[::-1])
    va = np.arctan2(*(V - f["centre"]).T[::-1])
    lo, hi = (va[0], va[-1]) if f["ccw"] else (va[-1], va[0])  # the arc runs counter-clockwise lo -> hi
    inside = ((ang - lo) % (2 * np.pi)) <= ((hi - lo) % (2 * np.pi))
    ends = np.minimum(np.linalg.norm(P - V[0], axis=1), np.linalg.norm(P - V[-1], axis=1))
    return np.where(inside, d, ends)


def measure_features(features, P, reach: float):
    """Each design feature with the fit of the measured points (N, 2) it is the nearest feature
    to, within ``reach``; None where fewer than 5 (circles) or 3 (lines) points are its."""
    if not features or len(P) == 0:
        return [None] * len(features)
    D = np.stack([_distance_to_feature(P, f) for f in features], axis=1)
    owner = np.argmin(D, axis=1)
    near = D[np.arange(len(P)), owner] <= reach
    out = []
    for i, f in enumerate(features):
        Q = P[near & (owner == i)]
        if f["kind"] == "circle" and len(Q) >= 5:
            c, r, rms = fit_circle(Q)
            out.append({"centre": c, "radius": r, "rms": rms, "points": int(len(Q))})
        elif f["kind"] == "line" and len(Q) >= 3:
            c, d, flat = fit_line(Q)
            if d @ f["direction"] < 0:
                d = -d
            out.append({"point": c, "direction": d, "straightness": flat, "points": int(len(Q))})
        else:
            out.append(None)
    return out
