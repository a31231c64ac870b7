"""How much contour a gap can hide, bounded from what the views saw.

A gap's chord (the straight distance from the tail it starts at to the head it runs to) is
the least contour it can hide. An unseen concavity hides far more than the width of its
mouth, and a part's unseen far side more than the width of its shadow. What bounds either
is the space between the gap's ends that no view has seen empty: the missing contour runs
somewhere in it. The bound taken here is that of a contour running straight out from the
chord and back, as deep as that space goes (``chord + 2 depth``), measured along the
chord's normal from its midpoint:

- a *mouth*, a gap whose outer side some view saw empty, opens a concavity into the
  material: the concavity can run in, through space no view saw, as far as the first
  measured contour (its floor, or the part's far side);
- a *far side*, a gap whose outer side no view saw empty: the part may go on outwards as
  far as the first point some view saw empty, but no further than the largest section
  the model holds is wide (or the chord, if longer): the far side of a part seen from one
  side only is bounded by nothing the views saw, and a part no deeper than its sections
  are wide is assumed (docs/model.md). A far side is also measured inward, as a mouth is,
  and the deeper of the two taken: a chord may cross the concavity it hides (from deep on
  one wall to the mouth of the other), its missing contour then on the material's side.

Gaps that look into the same unseen space (their swept rectangles overlap: the pieces of a
part seen from one side, paired across its front, all look at its one far side) count it
once, the deepest of them.
"""

from __future__ import annotations

import numpy as np
import shapely

__all__ = ["gap_depths", "hidden_lengths"]

#: Samples along a far side's outward normal (its depth is resolved to a 64th of its cap).
SAMPLES = 64
#: Gaps of a plane up to which their rectangles' pairs are screened as arrays (beyond: a tree).
_PAIRS_MAX = 256


def hidden_lengths(plane, pieces, pairs, free_maps, extent: float = 0.0) -> np.ndarray:
    """Length of contour each gap on one plane can hide: ``chord + 2 depth`` (model units);
    the arguments as :func:`gap_depths` takes them."""
    _, depth = gap_depths(plane, pieces, pairs, free_maps, extent)
    return np.array([c for _, _, c in pairs], float) + 2 * depth


def gap_depths(plane, pieces, pairs, free_maps, extent: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Which gaps on one plane open a concavity, and how deep the unseen space behind each goes.

    Parameters
    ----------
    plane : Plane
        The plane (``to_3d`` takes its plane coordinates to the modeling frame).
    pieces : list of Piece
        Everything the plane holds (open pieces and loops), plane coordinates.
    pairs : list of (Piece, Piece, float)
        The gaps: the piece whose tail starts the gap, the piece whose head ends it, the chord.
    free_maps : sequence of FreeSpaceMap
        The fused views' free-space evidence.
    extent : float, model units
        The largest side of the box of any plane's pieces (in its own coordinates): how far
        a far side may run out where no view saw empty space (at least the gap's chord).

    Returns
    -------
    mouth : (len(pairs),) bool
        The gaps whose outer side some view saw empty: their missing contour runs inward.
    depth : (len(pairs),) float64, model units
        How far the unseen space goes from the chord's midpoint, inward for a mouth, the
        deeper way otherwise (0 for a gap whose space another gap counts already).

    Notes
    -----
    Pieces keep the material on their left, so a gap, which continues the contour from a
    tail to a head, has the material on the left of its chord and the outside on its right.
    A gap is a mouth when at least half of eight probes over the half disc on its outer
    side (at a quarter and at half the chord from its midpoint) lie where some view saw
    empty space (a beam measured a surface more than a sixty-fourth of the chord beyond
    them). A mouth's depth runs inward to the first measured contour (any piece of the
    plane, loops included) or the edge of the pieces' box; a far side's is the deeper of
    that and the outward one: to the first sample some view saw empty or the first
    measured contour, at most ``max(chord, extent)``.
    The bound holds for concavities that run straight in and far sides that bulge out no
    further than the unseen space; a concavity that turns corners behind its mouth may
    hide more. A hole on a plane without gaps, that no view saw at all, is not counted.
    """
    if not pairs:
        return np.zeros(0, bool), np.zeros(0)
    t = np.array([p.pts[-1] for p, _, _ in pairs], float)
    h = np.array([q.pts[0] for _, q, _ in pairs], float)
    d = h - t
    r = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)
    along = d / r[:, None]
    outward = np.column_stack([along[:, 1], -along[:, 0]])  # the right of tail -> head: away from the material
    mid = 0.5 * (t + h)
    walls = shapely.MultiLineString([np.asarray(np.vstack([p.pts, p.pts[:1]]) if p.closed else p.pts, float)
                                     for p in pieces if len(p) > 1])
    allp = np.vstack([np.asarray(p.pts, float) for p in pieces])
    box = shapely.box(*allp.min(axis=0), *allp.max(axis=0))
    # which gaps open into a concavity: their outer half disc seen empty
    angles = np.array([np.pi / 8, np.pi / 4, np.pi / 2, 3 * np.pi / 4, 7 * np.pi / 8])
    radii = [0.25, 0.5]
    dirs = np.cos(angles)[None, :, None] * along[:, None, :] + np.sin(angles)[None, :, None] * outward[:, None, :]
    probes = np.concatenate([mid[:, None, :] + f * r[:, None, None] * dirs for f in radii], axis=1)
    tol = r / SAMPLES
    cap = np.maximum(r, float(extent))  # how far a far side may run out
    seen = _seen(plane, probes, np.repeat(tol, probes.shape[1]), free_maps)
    mouth = seen.reshape(len(pairs), -1)[:, [1, 2, 3, 5, 6, 7, 8, 9]].mean(axis=1) >= 0.5
    # far sides: outward, to the first sample seen empty, at most the cap
    out_depth = np.zeros(len(pairs))
    far = np.flatnonzero(~mouth)
    if len(far):
        s = (np.arange(1, SAMPLES + 1) / SAMPLES)[None, :, None] * cap[far, None, None]
        ray = mid[far, None, :] + s * outward[far, None, :]
        hit = _seen(plane, ray, np.repeat(tol[far], SAMPLES), free_maps).reshape(len(far), SAMPLES)
        first = np.where(hit.any(axis=1), hit.argmax(axis=1), SAMPLES)  # samples before the first seen one
        out_depth[far] = first / SAMPLES * cap[far]
    # every gap, inward: to the first measured contour or the pieces' box (a mouth's concavity;
    # and a far side's chord may cross the concavity it hides, from deep on one wall to the
    # mouth of the other, the hidden contour then lying on the material's side)
    across = float(np.hypot(*(allp.max(axis=0) - allp.min(axis=0))))
    in_depth = _to_wall(mid, -outward, np.full(len(pairs), across), 2 * tol, walls, box)
    # (and outward, too, the missing contour cannot run through a measured one)
    out_depth = _to_wall(mid, outward, out_depth, 2 * tol, walls, None)
    inward = mouth | (in_depth > out_depth)
    depth = np.where(inward, in_depth, out_depth)
    return mouth, _once(t, h, np.where(inward, -1.0, 1.0)[:, None] * outward, depth)


def _to_wall(mid, direction, reach, skip, walls, box) -> np.ndarray:
    """(G,) distances from each ``mid`` (G, 2) along its ``direction`` (unit) to the first
    measured contour beyond ``skip``, at most ``reach`` (and within ``box`` when given; 0 for
    a ray that lies outside it). One vectorised GEOS call for all the gaps of a plane (a
    call per gap was most of a real scan's completeness: 22 thousand of them for the
    Buddha's fifteen views)."""
    out = np.maximum(reach, 0.0)
    go = np.flatnonzero(reach > skip)
    if not len(go):
        return out
    m, d = mid[go], direction[go]
    rays = shapely.linestrings(np.stack([m + skip[go, None] * d, m + reach[go, None] * d], axis=1))
    far = reach[go].copy()
    if box is not None:
        ends, at = shapely.get_coordinates(shapely.intersection(rays, box), return_index=True)
        inside = np.full(len(go), -np.inf)
        np.maximum.at(inside, at, np.hypot(*(ends - m[at]).T))
        far = np.where(np.isfinite(inside), inside, 0.0)  # (a ray outside the box: 0, whatever it meets)
    hits, at = shapely.get_coordinates(shapely.intersection(rays, walls), return_index=True)
    if len(hits):
        first = np.full(len(go), np.inf)
        np.minimum.at(first, at, np.hypot(*(hits - m[at]).T))
        far = np.minimum(far, first)
    out[go] = far
    return out


def _once(t, h, normal, depth) -> np.ndarray:
    """``depth`` with each stretch of unseen space counted once: gaps whose swept rectangles
    (chord by depth, along ``normal``) overlap look into the same space (the tails and heads
    of a part seen from one side are paired across its front, and each such pair looks at
    the same far side); of each overlapping group only the deepest keeps its depth."""
    out = depth.copy()
    deep = np.flatnonzero(depth > 0)
    if len(deep) < 2:
        return out
    corners = np.stack([t[deep], h[deep], h[deep] + depth[deep, None] * normal[deep],
                        t[deep] + depth[deep, None] * normal[deep]], axis=1)
    rects = shapely.polygons(corners)
    n = len(deep)
    if n <= _PAIRS_MAX:
        # the pairs whose boxes meet, all at once (an area of overlap needs them to)
        lo, hi = corners.min(axis=1), corners.max(axis=1)
        a, b = np.triu_indices(n, 1)
        meet = np.all(lo[a] <= hi[b], axis=1) & np.all(lo[b] <= hi[a], axis=1)
        a, b = a[meet], b[meet]
    else:
        a, b = shapely.STRtree(rects).query(rects, predicate="intersects")
        a, b = a[a < b], b[a < b]
    # An area of overlap is an intersection of the interiors: GEOS's exact predicates, not an
    # overlay per pair (the Buddha's fifteen views: 15 thousand overlays, a tenth of the
    # completeness' time). A pair that only touches shares no area.
    shapely.prepare(rects)
    overlap = shapely.intersects(rects[a], rects[b]) & ~shapely.touches(rects[a], rects[b])
    pairs = list(zip(a[overlap].tolist(), b[overlap].tolist()))
    group = np.arange(n)

    def root(i):
        while group[i] != i:
            group[i] = group[group[i]]
            i = group[i]
        return i

    for i, j in pairs:
        group[root(i)] = root(j)
    roots = np.array([root(i) for i in range(n)])
    for r in np.unique(roots):
        members = deep[roots == r]
        keep = members[np.argmax(depth[members])]
        out[members[members != keep]] = 0.0
    return out


def _seen(plane, uv, tol, free_maps) -> np.ndarray:
    """(N,) bool: which plane points (any shape (..., 2)) some view saw empty."""
    xyz = plane.to_3d(uv.reshape(-1, 2))
    out = np.zeros(len(xyz), bool)
    for m in free_maps:
        out |= m.seen_through(xyz, tol)
    return out
