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

import functools

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ._quad_overlap import OVERLAP, UNDECIDED, quad_overlaps
from ._ray_walls import ray_walls

__all__ = ["gap_depths", "gap_depths_of_planes", "gap_depths_with_evidence", "hidden_lengths", "seen_by"]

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
    (out,) = gap_depths_of_planes([(plane, pieces, pairs)], free_maps, extent)
    return out


def gap_depths_of_planes(items, free_maps, extent: float = 0.0) -> list:
    """:func:`gap_depths` of many planes at once: ``items`` a sequence of ``(plane, pieces,
    pairs)``, the maps and ``extent`` shared; a ``(mouth, depth)`` per item, in order.

    The same values as a call per plane: every plane's gaps go through each step as one set
    of arrays (each probe judged by each map on its own, each ray against its own plane's
    pieces, each gap's rectangle against its own plane's), where a call per plane, and per
    plane and map, cost more than the work (2,800 calls a view for the Buddha's fifteen).
    """
    return gap_depths_with_evidence(items, free_maps, extent)[0]


def gap_depths_with_evidence(items, free_maps, extent: float = 0.0) -> tuple[list, list]:
    """:func:`gap_depths_of_planes`, and per item the points the maps judged: ``(xyz, tol,
    seen)``, (M, 3) modeling-frame points, (M,) their tolerances (model units) and (M,) bool
    whether some map saw them empty (``seen_through``).

    The depths follow from the pieces, ``extent`` and these verdicts alone, and a verdict is
    an OR over the maps: with more maps, an item whose points no further map sees keeps its
    depths (:func:`seen_by`), and only the others need working out again.
    """
    sizes = np.array([len(pairs) for _, _, pairs in items], np.int64)
    bounds = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)  # each plane's gaps
    nothing = (np.zeros((0, 3)), np.zeros(0), np.zeros(0, bool))
    if not bounds[-1]:
        return [(np.zeros(0, bool), np.zeros(0)) for _ in items], [nothing for _ in items]
    live = np.flatnonzero(sizes)
    every = [g for _, _, pairs in items for g in pairs]
    t = np.array([p.pts[-1] for p, _, _ in every], float)
    h = np.array([q.pts[0] for _, q, _ in every], float)
    d = h - t
    r = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)
    along = d / r[:, None]
    outward = np.column_stack([along[:, 1], -along[:, 0]])  # the right of tail -> head: away from the material
    mid = 0.5 * (t + h)
    angles = np.array([np.pi / 8, np.pi / 4, np.pi / 2, 3 * np.pi / 4, 7 * np.pi / 8])
    radii = [0.25, 0.5]
    dirs = np.cos(angles)[None, :, None] * along[:, None, :] + np.sin(angles)[None, :, None] * outward[:, None, :]
    probes = np.concatenate([mid[:, None, :] + f * r[:, None, None] * dirs for f in radii], axis=1)
    tol = r / SAMPLES
    cap = np.maximum(r, float(extent))  # how far a far side may run out
    # which gaps open into a concavity: their outer half disc seen empty (each plane's probes
    # to the modeling frame by its own plane, as a call per plane made them)
    xyz = np.concatenate([items[k][0].to_3d(probes[bounds[k]:bounds[k + 1]].reshape(-1, 2)) for k in live])
    probe_tol = np.repeat(tol, probes.shape[1])
    seen = seen_by(xyz, probe_tol, free_maps)
    mouth = seen.reshape(len(r), -1)[:, [1, 2, 3, 5, 6, 7, 8, 9]].mean(axis=1) >= 0.5
    judged = [(xyz, probe_tol, seen, bounds * probes.shape[1])]  # (points, tolerances, verdicts, each plane's)
    # far sides: outward, to the first sample seen empty, at most the cap
    out_depth = np.zeros(len(r))
    far = np.flatnonzero(~mouth)
    if len(far):
        s = (np.arange(1, SAMPLES + 1) / SAMPLES)[None, :, None] * cap[far, None, None]
        ray = mid[far, None, :] + s * outward[far, None, :]
        cut = np.searchsorted(far, bounds)  # each plane's far sides
        xyz = np.concatenate([items[k][0].to_3d(ray[cut[k]:cut[k + 1]].reshape(-1, 2)) for k in live
                              if cut[k + 1] > cut[k]])
        ray_tol = np.repeat(tol[far], SAMPLES)
        hit = seen_by(xyz, ray_tol, free_maps)
        judged.append((xyz, ray_tol, hit, cut * SAMPLES))
        hit = hit.reshape(len(far), SAMPLES)
        first = np.where(hit.any(axis=1), hit.argmax(axis=1), SAMPLES)  # samples before the first seen one
        out_depth[far] = first / SAMPLES * cap[far]
    evidence = [tuple(np.concatenate([arrays[n][at[k]:at[k + 1]] for *arrays, at in judged]) for n in range(3))
                if sizes[k] else nothing for k in range(len(items))]
    # every gap, inward: to the first measured contour or its plane's box of pieces (a mouth's
    # concavity; and a far side's chord may cross the concavity it hides, from deep on one
    # wall to the mouth of the other, the hidden contour then lying on the material's side)
    pieces = [q for k in live for q in items[k][1]]
    pts = np.concatenate([np.asarray(q.pts, float) for q in pieces])
    starts = np.zeros(len(pieces) + 1, np.int64)
    np.cumsum([len(q) for q in pieces], out=starts[1:])
    first_piece = np.concatenate([[0], np.cumsum([len(items[k][1]) for k in live])]).astype(np.int64)
    at = starts[first_piece[:-1]]  # each live plane's first point
    lo, hi = np.minimum.reduceat(pts, at, axis=0), np.maximum.reduceat(pts, at, axis=0)
    plane_of = np.repeat(np.arange(len(live)), sizes[live])  # each gap's live plane
    span = np.column_stack([first_piece[:-1], first_piece[1:]])[plane_of]
    walls = (pts, starts, np.array([q.closed for q in pieces], bool))
    across = np.hypot(*(hi - lo).T)[plane_of]
    in_depth = _to_wall(mid, -outward, across, 2 * tol, walls, (lo[plane_of], hi[plane_of]), span)
    # (and outward, too, the missing contour cannot run through a measured one)
    out_depth = _to_wall(mid, outward, out_depth, 2 * tol, walls, None, span)
    inward = mouth | (in_depth > out_depth)
    depth = _once_all(t, h, np.where(inward, -1.0, 1.0)[:, None] * outward, np.where(inward, in_depth, out_depth),
                      bounds)
    return [(mouth[a:b], depth[a:b]) for a, b in zip(bounds[:-1], bounds[1:])], evidence


def _to_wall(mid, direction, reach, skip, walls, box, span=None) -> np.ndarray:
    """(G,) distances from each ``mid`` (G, 2) along its ``direction`` (unit) to the first
    measured contour beyond ``skip``, at most ``reach`` (and within ``box``, ``(lo, hi)``, each
    (2,) or (G, 2), when given; 0 for a ray that lies outside it). ``walls``: pieces as
    (points, offsets, closed); ``span`` (G, 2): the pieces each ray meets (default all). One
    kernel pass for all the gaps (a GEOS intersection per plane, and before that per gap,
    was most of a real scan's completeness)."""
    pts, starts, closed = walls
    g = len(mid)
    if span is None:
        span = np.tile(np.array([0, len(closed)], np.int64), (g, 1))
    lo, hi = box if box is not None else (np.zeros(2), np.zeros(2))
    # (a copy, never a read-only broadcast: numba compiles once per read-only flag)
    f = (lambda a: np.array(np.broadcast_to(np.asarray(a, np.float64), (g, 2)), order="C"))
    return ray_walls(np.ascontiguousarray(mid, np.float64), np.ascontiguousarray(direction, np.float64),
                     np.ascontiguousarray(skip, np.float64), np.ascontiguousarray(reach, np.float64),
                     np.ascontiguousarray(pts, np.float64), np.ascontiguousarray(starts, np.int64),
                     np.ascontiguousarray(closed, np.bool_), np.ascontiguousarray(span, np.int64), f(lo), f(hi),
                     box is not None)


def _once(t, h, normal, depth) -> np.ndarray:
    """``depth`` with each stretch of unseen space counted once: gaps whose swept rectangles
    (chord by depth, along ``normal``) overlap look into the same space (the tails and heads
    of a part seen from one side are paired across its front, and each such pair looks at
    the same far side); of each overlapping group only the deepest keeps its depth (the
    first among equals)."""
    return _once_all(t, h, normal, depth, np.array([0, len(depth)], np.int64))


def _once_all(t, h, normal, depth, bounds) -> np.ndarray:
    """:func:`_once` of many planes' gaps, plane k's ``bounds[k]``..``bounds[k + 1] - 1``: the
    candidate pairs found plane by plane, GEOS's predicates and the grouping run once for all
    (a call per plane was a third of a real scan's completeness once the rays had moved into
    a kernel)."""
    out = depth.copy()
    deep = np.flatnonzero(depth > 0)
    if len(deep) < 2:
        return out
    corners = np.stack([t[deep], h[deep], h[deep] + depth[deep, None] * normal[deep],
                        t[deep] + depth[deep, None] * normal[deep]], axis=1)
    cut = np.searchsorted(deep, bounds)  # each plane's deep gaps
    firsts, seconds = [], []
    for a, b in zip(cut[:-1], cut[1:]):
        n = int(b - a)
        if n < 2:
            continue
        if n <= _PAIRS_MAX:
            i, j = _upper_pairs(n)
        else:
            rects = shapely.polygons(corners[a:b])
            i, j = shapely.STRtree(rects).query(rects, predicate="intersects")
            i, j = i[i < j], j[i < j]
        firsts.append(i + a)
        seconds.append(j + a)
    if not firsts:
        return out
    a, b = np.concatenate(firsts), np.concatenate(seconds)
    # the pairs whose boxes meet (an area of overlap needs them to)
    lo, hi = corners.min(axis=1), corners.max(axis=1)
    meet = np.all(lo[a] <= hi[b], axis=1) & np.all(lo[b] <= hi[a], axis=1)
    a, b = a[meet], b[meet]
    # An area of overlap is an intersection of the interiors. A separating-axis test with
    # certified signs decides most pairs (GEOS's prepared predicates over every pair were a
    # fifth of a real scan's completeness); the pairs it cannot certify, rectangles that touch
    # or nearly, go to GEOS's exact predicates (a pair that only touches shares no area).
    verdict = quad_overlaps(np.ascontiguousarray(corners, np.float64), a.astype(np.int64), b.astype(np.int64))
    overlap = verdict == OVERLAP
    ask = np.flatnonzero(verdict == UNDECIDED)
    if len(ask):
        used = np.unique(np.concatenate([a[ask], b[ask]]))
        rects = shapely.polygons(corners[used])
        shapely.prepare(rects)
        ra, rb = rects[np.searchsorted(used, a[ask])], rects[np.searchsorted(used, b[ask])]
        overlap[ask] = shapely.intersects(ra, rb) & ~shapely.touches(ra, rb)
    n = len(deep)
    graph = coo_matrix((np.ones(int(overlap.sum()), np.int8), (a[overlap], b[overlap])), shape=(n, n))
    _, group = connected_components(graph, directed=False)
    # each group's deepest keeps its depth: the first of the group sorted deepest first, then
    # by position (np.argmax's first among equals)
    order = np.lexsort((np.arange(n), -depth[deep], group))
    keep = np.zeros(n, bool)
    keep[order[np.concatenate([[True], group[order][1:] != group[order][:-1]])]] = True
    out[deep[~keep]] = 0.0
    return out


@functools.lru_cache(maxsize=_PAIRS_MAX)
def _upper_pairs(n: int) -> tuple:
    """np.triu_indices(n, 1), kept (a plane's gap count repeats from plane to plane)."""
    a, b = np.triu_indices(n, 1)
    a.flags.writeable = b.flags.writeable = False
    return a, b


def seen_by(xyz, tol, free_maps) -> np.ndarray:
    """(N,) bool: which points (N, 3), modeling frame, some map of ``free_maps`` saw empty
    (``FreeSpaceMap.seen_through`` with ``tol`` (N,), model units)."""
    seen = np.zeros(len(xyz), bool)
    for m in free_maps:
        m.mark_seen(xyz, tol, seen)
    return seen
