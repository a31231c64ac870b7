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

from ._ray_walls import ray_walls

__all__ = ["gap_depths", "gap_depths_of_planes", "hidden_lengths"]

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

    The same values as a call per plane: each probe is judged by each map on its own, so the
    planes' probes meet each map in one pass (a call per plane and map was a third of a real
    scan's completeness: 2,800 calls a view for the Buddha's fifteen).
    """
    geo = [_probes(plane, pieces, pairs, extent) if pairs else None for plane, pieces, pairs in items]
    live = [g for g in geo if g is not None]
    # which gaps open into a concavity: their outer half disc seen empty
    for g, seen in zip(live, _seen_many([(g["probe_xyz"], g["probe_tol"]) for g in live], free_maps)):
        g["mouth"] = seen.reshape(len(g["r"]), -1)[:, [1, 2, 3, 5, 6, 7, 8, 9]].mean(axis=1) >= 0.5
    # far sides: outward, to the first sample seen empty, at most the cap
    rays = [_far_rays(g) for g in live]
    for g, ray, hit in zip(live, rays, _seen_many([r for r in rays if r is not None], free_maps, skip_none=rays)):
        g["out_depth"] = np.zeros(len(g["r"]))
        if ray is not None:
            far = g["far"]
            hit = hit.reshape(len(far), SAMPLES)
            first = np.where(hit.any(axis=1), hit.argmax(axis=1), SAMPLES)  # samples before the first seen one
            g["out_depth"][far] = first / SAMPLES * g["cap"][far]
    parts = [_depths(g) for g in live]  # (each plane's mouths, and its gaps' rectangles and depths)
    once = iter(_once_many([rect for _, rect in parts]))
    mouths = iter([m for m, _ in parts])
    return [(np.zeros(0, bool), np.zeros(0)) if g is None else (next(mouths), next(once)) for g in geo]


def _probes(plane, pieces, pairs, extent) -> dict:
    """One plane's gaps: their chords' frames, and the probes of their outer half discs in
    the modeling frame."""
    t = np.array([p.pts[-1] for p, _, _ in pairs], float)
    h = np.array([q.pts[0] for _, q, _ in pairs], float)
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
    return {"plane": plane, "pieces": pieces, "t": t, "h": h, "r": r, "outward": outward, "mid": mid, "tol": tol,
            "cap": np.maximum(r, float(extent)),  # how far a far side may run out
            "probe_xyz": plane.to_3d(probes.reshape(-1, 2)), "probe_tol": np.repeat(tol, probes.shape[1])}


def _far_rays(g: dict):
    """(samples in the modeling frame, their tolerances) along the far sides' outward
    normals, or None when every gap of the plane is a mouth."""
    far = g["far"] = np.flatnonzero(~g["mouth"])
    if not len(far):
        return None
    s = (np.arange(1, SAMPLES + 1) / SAMPLES)[None, :, None] * g["cap"][far, None, None]
    ray = g["mid"][far, None, :] + s * g["outward"][far, None, :]
    return g["plane"].to_3d(ray.reshape(-1, 2)), np.repeat(g["tol"][far], SAMPLES)


def _depths(g: dict) -> tuple:
    """(mouth, (t, h, normal, depth)) of one plane's gaps, their probes judged: the depths
    before :func:`_once_many` counts each stretch of unseen space once."""
    pieces, mid, outward, tol, mouth = g["pieces"], g["mid"], g["outward"], g["tol"], g["mouth"]
    allp = np.vstack([np.asarray(p.pts, float) for p in pieces])
    starts = np.zeros(len(pieces) + 1, np.int64)
    np.cumsum([len(p) for p in pieces], out=starts[1:])
    walls = (allp, starts, np.array([p.closed for p in pieces], bool))
    box = (allp.min(axis=0), allp.max(axis=0))
    # every gap, inward: to the first measured contour or the pieces' box (a mouth's concavity;
    # and a far side's chord may cross the concavity it hides, from deep on one wall to the
    # mouth of the other, the hidden contour then lying on the material's side)
    across = float(np.hypot(*(allp.max(axis=0) - allp.min(axis=0))))
    in_depth = _to_wall(mid, -outward, np.full(len(mid), across), 2 * tol, walls, box)
    # (and outward, too, the missing contour cannot run through a measured one)
    out_depth = _to_wall(mid, outward, g["out_depth"], 2 * tol, walls, None)
    inward = mouth | (in_depth > out_depth)
    depth = np.where(inward, in_depth, out_depth)
    return mouth, (g["t"], g["h"], np.where(inward, -1.0, 1.0)[:, None] * outward, depth)


def _to_wall(mid, direction, reach, skip, walls, box) -> np.ndarray:
    """(G,) distances from each ``mid`` (G, 2) along its ``direction`` (unit) to the first
    measured contour beyond ``skip``, at most ``reach`` (and within ``box``, ``(lo, hi)``, when
    given; 0 for a ray that lies outside it). ``walls``: the plane's pieces as (points,
    offsets, closed). One kernel pass for all the gaps of a plane (a GEOS intersection per
    plane, and before that per gap, was most of a real scan's completeness)."""
    pts, starts, closed = walls
    lo, hi = box if box is not None else (np.zeros(2), np.zeros(2))
    return ray_walls(np.ascontiguousarray(mid, np.float64), np.ascontiguousarray(direction, np.float64),
                     np.ascontiguousarray(skip, np.float64), np.ascontiguousarray(reach, np.float64),
                     pts, starts, closed, lo, hi, box is not None)


def _once(t, h, normal, depth) -> np.ndarray:
    """``depth`` with each stretch of unseen space counted once: gaps whose swept rectangles
    (chord by depth, along ``normal``) overlap look into the same space (the tails and heads
    of a part seen from one side are paired across its front, and each such pair looks at
    the same far side); of each overlapping group only the deepest keeps its depth (the
    first among equals)."""
    (out,) = _once_many([(t, h, normal, depth)])
    return out


def _once_many(planes) -> list:
    """:func:`_once` of many planes, ``(t, h, normal, depth)`` each: the candidate pairs found
    plane by plane, GEOS's predicates and the grouping run once for all (a call per plane
    was a third of a real scan's completeness once the rays had moved into a kernel)."""
    outs = [depth.copy() for *_, depth in planes]
    corners, firsts, seconds, deeps = [], [], [], []
    at = 0
    for t, h, normal, depth in planes:
        deep = np.flatnonzero(depth > 0)
        if len(deep) < 2:
            deeps.append(None)
            continue
        c = np.stack([t[deep], h[deep], h[deep] + depth[deep, None] * normal[deep],
                      t[deep] + depth[deep, None] * normal[deep]], axis=1)
        n = len(deep)
        if n <= _PAIRS_MAX:
            # the pairs whose boxes meet, all at once (an area of overlap needs them to)
            lo, hi = c.min(axis=1), c.max(axis=1)
            a, b = _upper_pairs(n)
            meet = np.all(lo[a] <= hi[b], axis=1) & np.all(lo[b] <= hi[a], axis=1)
            a, b = a[meet], b[meet]
        else:
            a, b = shapely.STRtree(shapely.polygons(c)).query(shapely.polygons(c), predicate="intersects")
            a, b = a[a < b], b[a < b]
        corners.append(c)
        firsts.append(a + at)
        seconds.append(b + at)
        deeps.append((at, deep))
        at += n
    if not at:
        return outs
    rects = shapely.polygons(np.concatenate(corners))
    a, b = np.concatenate(firsts), np.concatenate(seconds)
    # An area of overlap is an intersection of the interiors: GEOS's exact predicates, not an
    # overlay per pair (the Buddha's fifteen views: 15 thousand overlays, a tenth of the
    # completeness' time). A pair that only touches shares no area.
    shapely.prepare(rects)
    overlap = shapely.intersects(rects[a], rects[b]) & ~shapely.touches(rects[a], rects[b])
    graph = coo_matrix((np.ones(int(overlap.sum()), np.int8), (a[overlap], b[overlap])), shape=(at, at))
    _, group = connected_components(graph, directed=False)
    depth_all = np.concatenate([planes[i][3][d[1]] for i, d in enumerate(deeps) if d is not None])
    # each group's deepest keeps its depth: the first of the group sorted deepest first, then
    # by position (np.argmax's first among equals)
    order = np.lexsort((np.arange(at), -depth_all, group))
    keep = np.zeros(at, bool)
    keep[order[np.concatenate([[True], group[order][1:] != group[order][:-1]])]] = True
    for out, d in zip(outs, deeps):
        if d is not None:
            start, deep = d
            out[deep[~keep[start:start + len(deep)]]] = 0.0
    return outs


@functools.lru_cache(maxsize=_PAIRS_MAX)
def _upper_pairs(n: int) -> tuple:
    """np.triu_indices(n, 1), kept (a plane's gap count repeats from plane to plane)."""
    a, b = np.triu_indices(n, 1)
    a.flags.writeable = b.flags.writeable = False
    return a, b


def _seen_many(parts, free_maps, skip_none=None) -> list:
    """Which points some view saw empty, for each ``(xyz (N, 3), tol (N,))`` of ``parts``,
    all of them against each map at once: a (N,) bool per part. ``skip_none``: a list of
    the same parts with None where a plane has none (those get None back)."""
    if not parts:
        return [None] * len(skip_none or [])
    sizes = [len(x) for x, _ in parts]
    xyz = np.concatenate([x for x, _ in parts])
    tol = np.concatenate([t for _, t in parts])
    seen = np.zeros(len(xyz), bool)
    for m in free_maps:
        seen |= m.seen_through(xyz, tol)
    out = np.split(seen, np.cumsum(sizes)[:-1])
    if skip_none is None:
        return out
    it = iter(out)
    return [None if r is None else next(it) for r in skip_none]
