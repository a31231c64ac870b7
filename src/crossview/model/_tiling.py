"""Tiling between the contours of adjacent parallel planes (the kernel of model/mesh.py).

No input checks here: mesh.contours_to_mesh gives a parallel family and the model's curves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from scipy.spatial import cKDTree

from ..errors import GeometryError
from ..geometry.polyline import signed_area

# where the bridges that join a side's loops sit between the two planes (fractions of the
# step from the lower plane): apart, so that two sides' bridges never share a position
_LOWER_BRIDGE, _UPPER_BRIDGE = 1.0 / 3.0, 2.0 / 3.0
_ALIGN_SAMPLES, _ALIGN_STARTS = 48, 96


@dataclass
class _Loop:
    level: int
    ids: np.ndarray  # (n,) vertex ids
    xy: np.ndarray  # (n, 2) plane coordinates, float64
    closed: bool
    sign: int = 0  # +1 outer (counter-clockwise), -1 hole
    face: object = None  # shapely: the region the loop bounds directly (closed loops)
    polygon: object = None


class Stack:
    """The curves of a parallel family's planes in height order, and the mesh's vertices."""

    def __init__(self, family, order):
        self.order = np.asarray(order)
        self.level_of = {int(k): i for i, k in enumerate(self.order)}
        self.origins = np.stack([family.planes[int(k)].origin for k in self.order])
        p0 = family.planes[int(self.order[0])]
        self.uv = np.vstack([p0.u, p0.v])  # (2, 3): parallel planes share their frame
        self.normal = np.asarray(family.normal, float)
        self.levels = [[] for _ in self.order]
        self._chunks = []
        self._n = 0

    # -- vertices ---------------------------------------------------------------
    def _new_vertices(self, level: float, xy: np.ndarray) -> np.ndarray:
        i = int(np.floor(level))
        f = level - i
        o = self.origins[i] if f == 0 else self.origins[i] + f * (self.origins[i + 1] - self.origins[i])
        self._chunks.append(o + xy @ self.uv)
        ids = np.arange(self._n, self._n + len(xy))
        self._n += len(xy)
        return ids

    @property
    def vertices(self) -> np.ndarray:
        return np.vstack(self._chunks) if self._chunks else np.zeros((0, 3))

    def add(self, k: int, points2d, closed: bool) -> None:
        xy = np.asarray(points2d, np.float64)
        # repeated points make zero-area triangles (and vertices a file round trip merges)
        keep = np.ones(len(xy), bool)
        keep[1:] = np.any(xy[1:] != xy[:-1], axis=1)
        xy = xy[keep]
        if closed and len(xy) > 1 and np.all(xy[0] == xy[-1]):
            xy = xy[:-1]
        if len(xy) < (3 if closed else 2):
            return
        i = self.level_of[k]
        self.levels[i].append(_Loop(i, self._new_vertices(i, xy), xy, closed))

    # -- faces ------------------------------------------------------------------
    def faces(self, open_curves: bool, closed_planes) -> np.ndarray:
        for loops in self.levels:
            _nest([lp for lp in loops if lp.closed])
        out = []
        up = [np.zeros(len(lv), bool) for lv in self.levels]  # tiled to the plane above
        down = [np.zeros(len(lv), bool) for lv in self.levels]
        for i in range(len(self.levels) - 1):
            lower = [j for j, lp in enumerate(self.levels[i]) if lp.closed]
            upper = [j for j, lp in enumerate(self.levels[i + 1]) if lp.closed]
            for comp_a, comp_b in _components(self.levels[i], self.levels[i + 1], lower, upper):
                tri, comp_a, comp_b = self._band(i, comp_a, comp_b)
                out.append(tri)
                up[i][comp_a] = True
                down[i + 1][comp_b] = True
            if open_curves:
                out.extend(_strips(self.levels[i], self.levels[i + 1], up[i], down[i + 1]))
        last = len(self.levels) - 1
        for i, loops in enumerate(self.levels):
            for side, tiled, nbr in ((+1, up[i], i + 1), (-1, down[i], i - 1)):
                if open_curves and 0 <= nbr <= last and not closed_planes[nbr]:
                    continue  # the plane beyond is open: what lies between was not seen whole
                free = [lp for j, lp in enumerate(loops) if lp.closed and not tiled[j]]
                if free:
                    out.append(self._caps(free, side))
        return np.vstack(out).astype(np.int64) if out else np.zeros((0, 3), np.int64)

    def _band(self, i, comp_a, comp_b):
        """The triangles between a group of loops of level i and their partners on level i + 1,
        and which loops of each they tile (all, unless the branching fell back)."""
        lower = [self.levels[i][j] for j in comp_a]
        upper = [self.levels[i + 1][j] for j in comp_b]
        if len(lower) == len(upper) == 1:
            return _tile_closed(lower[0].ids, lower[0].xy, upper[0].ids, upper[0].xy, True), comp_a, comp_b
        s_ids, s_xy = self._join(lower, i + _LOWER_BRIDGE)
        t_ids, t_xy = self._join(upper, i + _UPPER_BRIDGE)
        tri = _tile_closed(s_ids, s_xy, t_ids, t_xy, False)
        if _manifold(tri):
            return tri, comp_a, comp_b
        # A bridged loop too small for the other side's spacing got no vertex of its own (one
        # vertex fanned to both ends of its bridge): tile the largest loops of the two sides
        # alone; the others are capped on their planes (flat, watertight).
        a = int(np.argmax([abs(lp.polygon.area) for lp in lower]))
        b = int(np.argmax([abs(lp.polygon.area) for lp in upper]))
        tri = _tile_closed(lower[a].ids, lower[a].xy, upper[b].ids, upper[b].xy, True)
        return tri, [comp_a[a]], [comp_b[b]]

    def _join(self, loops, bridge_level):
        """One closed sequence through all ``loops`` (same orientation): each further loop is
        joined at its nearest vertex pair by a bridge out and back through a new vertex
        between the planes; a bridge end is never used twice (the vertex stays manifold)."""
        loops = sorted(loops, key=lambda lp: -abs(lp.polygon.area))
        ids, xy = list(loops[0].ids), loops[0].xy
        usable = np.ones(len(ids), bool)
        rest = loops[1:]
        while rest:
            tree = cKDTree(xy[usable])
            where = np.flatnonzero(usable)
            best = None
            for r, lp in enumerate(rest):
                d, nearest = tree.query(lp.xy)
                q = int(np.argmin(d))
                if best is None or d[q] < best[0]:
                    best = (d[q], r, int(where[nearest[q]]), q)
            _, r, p, q = best
            lp = rest.pop(r)
            mid = 0.5 * (xy[p] + lp.xy[q])
            m = int(self._new_vertices(bridge_level, mid[None])[0])
            cyc = np.r_[np.arange(q, len(lp.ids)), np.arange(0, q + 1)]
            ids = ids[:p + 1] + [m] + lp.ids[cyc].tolist() + [m] + ids[p:]
            xy = np.vstack([xy[:p + 1], mid[None], lp.xy[cyc], mid[None], xy[p:]])
            usable = np.r_[usable[:p], False, False, np.r_[False, np.ones(len(lp.ids) - 1, bool), False], False,
                           False, usable[p + 1:]]
        return np.asarray(ids), xy

    def _caps(self, loops, side):
        """Flat faces on the loops' plane over the region they bound (nesting by parity),
        facing ``side`` (+1: along the normal) for outer loops, the other way for holes."""
        inside = _containment(loops)  # (the loops went through _nest: their polygons are made)
        depth = inside.sum(axis=1)
        out = []
        for a, lp in enumerate(loops):
            if depth[a] % 2:
                continue
            holes = [h for b, h in enumerate(loops) if depth[b] == depth[a] + 1 and inside[b, a]]
            rings = [lp] + holes
            xy = np.vstack([r.xy for r in rings])
            tri = _triangulate(shapely.Polygon(lp.xy, [h.xy for h in holes]), xy)
            ids = np.concatenate([r.ids for r in rings])[tri]
            e1, e2 = xy[tri[:, 1]] - xy[tri[:, 0]], xy[tri[:, 2]] - xy[tri[:, 0]]
            ccw = (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) > 0
            # counter-clockwise in (u, v) faces along u x v; the cap should face side * sign
            along = np.dot(np.cross(self.uv[0], self.uv[1]), self.normal) > 0
            want_ccw = (side * lp.sign > 0) == along
            flip = ccw != want_ccw
            ids[flip] = ids[flip][:, ::-1]
            out.append(ids)
        return np.vstack(out) if out else np.zeros((0, 3), np.int64)


def _triangulate(polygon, xy):
    """(T, 3) rows of ``xy`` triangulating the polygon whose rings are ``xy``'s points, none
    added and none left out (GEOS's constrained Delaunay; ear clipping drops collinear points,
    which would leave the cap's edges unshared)."""
    try:
        tris = shapely.get_parts(shapely.constrained_delaunay_triangles(polygon))
    except shapely.errors.GEOSException as exc:  # (GEOS gives up on some self-touching rings)
        raise GeometryError(f"to_mesh: a cap of {len(xy)} contour points does not triangulate ({exc})") from None
    corners = shapely.get_coordinates(shapely.get_exterior_ring(tris)).reshape(len(tris), 4, 2)[:, :3]
    d, idx = cKDTree(xy).query(corners.reshape(-1, 2))
    holes = shapely.get_num_interior_rings(polygon)
    if d.max(initial=0.0) > 0 or len(tris) != len(xy) + 2 * holes - 2:
        # (a loop that touches itself or another: the cap cannot be made of the points as they are)
        raise GeometryError(f"to_mesh: a cap of {len(xy)} contour points and {holes} holes does not "
                            f"triangulate onto its own points ({len(tris)} triangles)")
    return idx.reshape(-1, 3)


# -- nesting and pairing ------------------------------------------------------------
def _nest(loops):
    """Each closed loop's orientation, polygon and face (its polygon less the loops directly
    inside it): the regions that pair loops across planes."""
    if not loops:
        return
    for lp in loops:
        lp.sign = 1 if signed_area(lp.xy) > 0 else -1
        lp.polygon = shapely.make_valid(shapely.Polygon(lp.xy))
    inside = _containment(loops)
    for a, lp in enumerate(loops):
        children = [b for b in range(len(loops)) if inside[b, a] and not (inside[b] & inside[:, a]).any()]
        face = lp.polygon
        if children:
            face = shapely.difference(face, shapely.union_all([loops[b].polygon for b in children]))
        lp.face = face


def _containment(loops):
    """(L, L) bool: [a, b] when loop a lies inside loop b (loops on one plane do not cross)."""
    L = len(loops)
    probe = np.array([shapely.get_coordinates(shapely.point_on_surface(lp.polygon))[0] if not lp.polygon.is_empty
                      else lp.xy[0] for lp in loops])
    area = np.array([abs(lp.polygon.area) for lp in loops])
    inside = np.zeros((L, L), bool)
    for b, lp in enumerate(loops):
        shapely.prepare(lp.polygon)
        inside[:, b] = shapely.contains_xy(lp.polygon, probe[:, 0], probe[:, 1]) & (area < area[b])
    np.fill_diagonal(inside, False)
    return inside


def _components(lower_loops, upper_loops, lower, upper):
    """Groups of loops (indices into each level) that pair across the band: same orientation,
    overlapping faces, closed under the pairing (a loop that splits, loops that merge)."""
    if not lower or not upper:
        return []
    fa = np.array([lower_loops[j].face for j in lower], dtype=object)
    fb = np.array([upper_loops[j].face for j in upper], dtype=object)
    tree = shapely.STRtree(fb)
    ia, ib = tree.query(fa, predicate="intersects")
    if not len(ia):
        return []
    sa = np.array([lower_loops[j].sign for j in lower])[ia]
    sb = np.array([upper_loops[j].sign for j in upper])[ib]
    ia, ib = ia[sa == sb], ib[sa == sb]
    keep = shapely.area(shapely.intersection(fa[ia], fb[ib])) > 0
    ia, ib = ia[keep], ib[keep]
    # union-find over len(lower) + len(upper) nodes
    parent = np.arange(len(lower) + len(upper))

    def root(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a, b in zip(ia, ib):
        ra, rb = root(a), root(len(lower) + b)
        if ra != rb:
            parent[rb] = ra
    groups = {}
    for a in np.unique(ia):
        groups.setdefault(root(a), ([], []))[0].append(lower[a])
    for b in np.unique(ib):
        groups.setdefault(root(len(lower) + b), ([], []))[1].append(upper[b])
    return list(groups.values())


# -- tiling -------------------------------------------------------------------------
def _params(xy, closed=True):
    """Normalised arc length at each vertex after the first, (n,) ending at 1 (closed: the
    return to the first vertex; open: the last vertex, (n - 1,))."""
    seg = np.linalg.norm(np.diff(np.vstack([xy, xy[:1]]) if closed else xy, axis=0), axis=1)
    seg = np.maximum(seg, 1e-12)
    c = np.cumsum(seg)
    return c / c[-1]


def _at(xy, params_closed, p):
    """Points of a closed polyline at parameters p (0..1)."""
    t = np.r_[0.0, params_closed]
    ring = np.vstack([xy, xy[:1]])
    return np.column_stack([np.interp(p, t, ring[:, 0]), np.interp(p, t, ring[:, 1])])


def _merge(n_s, n_t, sig, tau, s_ids, t_ids, wrap):
    """Triangles from merging two sequences' parameters: an S step makes (s_i, s_i+1, t_j), a
    T step (s_i, t_j+1, t_j)."""
    kind = np.r_[np.zeros(len(sig), bool), np.ones(len(tau), bool)]  # True: a T step
    ev = np.argsort(np.r_[sig, tau], kind="stable")
    kind = kind[ev]
    i = np.cumsum(~kind) - (~kind)  # S steps before each event
    j = np.cumsum(kind) - kind
    if wrap:
        si, si1, tj, tj1 = s_ids[i % n_s], s_ids[(i + 1) % n_s], t_ids[j % n_t], t_ids[(j + 1) % n_t]
    else:
        si, si1 = s_ids[np.minimum(i, n_s - 1)], s_ids[np.minimum(i + 1, n_s - 1)]
        tj, tj1 = t_ids[np.minimum(j, n_t - 1)], t_ids[np.minimum(j + 1, n_t - 1)]
    return np.where(kind[:, None], np.column_stack([si, tj1, tj]), np.column_stack([si, si1, tj]))


def _project(q, xy, params, closed=True):
    """Parameter (0..1) of the point of the polyline ``xy`` nearest to each of ``q``
    (``params`` from :func:`_params` with the same ``closed``)."""
    n = len(xy)
    t = np.r_[0.0, params[:-1]] if closed else np.r_[0.0, params]  # each vertex's parameter
    _, v = cKDTree(xy).query(q)
    best_d = np.full(len(q), np.inf)
    best_p = np.zeros(len(q))
    for a in ((v - 1) % n, v) if closed else (np.maximum(v - 1, 0), np.minimum(v, n - 2)):
        b = (a + 1) % n
        e = xy[b] - xy[a]
        f = np.clip(np.einsum("ij,ij->i", q - xy[a], e) / np.maximum(np.einsum("ij,ij->i", e, e), 1e-300), 0, 1)
        d = np.linalg.norm(xy[a] + f[:, None] * e - q, axis=1)
        tb = np.where(b == 0, 1.0, t[b])
        better = d < best_d
        best_d = np.where(better, d, best_d)
        best_p = np.where(better, t[a] + f * (tb - t[a]), best_p)
    return best_p


def _manifold(tri) -> bool:
    """No edge of a band in more than two of its triangles."""
    e = np.sort(np.vstack([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    key = e[:, 0] * (int(e.max(initial=0)) + 1) + e[:, 1]
    return np.unique(key, return_counts=True)[1].max(initial=0) <= 2


def _tile_closed(s_ids, s_xy, t_ids, t_xy, follow_shape: bool):
    """A band of triangles between two closed sequences of the same orientation, S below:
    len(S) + len(T) triangles.

    T's start is chosen to bring the two arc-length parametrisations closest (least squares
    over samples), then the two sequences are merged by their parameters. With
    ``follow_shape`` (one loop on each side), each S vertex takes the parameter of its
    nearest point on T instead of its own arc length (made nondecreasing, near its own
    across T's start): where both planes' curves have one shape but not one spacing (a
    corner, a long straight edge), the triangles follow the shape. Joined (bridged) loops
    keep arc length: nearest points would all fall on one of the loops."""
    sig, tau = _params(s_xy), _params(t_xy)
    p = np.arange(_ALIGN_SAMPLES) / _ALIGN_SAMPLES
    S = _at(s_xy, sig, p)
    starts = np.unique(np.linspace(0, len(t_ids) - 1, min(len(t_ids), _ALIGN_STARTS)).round().astype(int))
    t0 = np.r_[0.0, tau[:-1]][starts]  # the parameter of each candidate start vertex
    T = _at(t_xy, tau, ((p[None, :] + t0[:, None]) % 1.0).ravel()).reshape(len(starts), -1, 2)
    r = int(starts[np.argmin(((T - S[None]) ** 2).sum(axis=(1, 2)))])
    t_ids, t_xy = np.roll(t_ids, -r), np.roll(t_xy, -r, axis=0)
    tau = _params(t_xy)
    if not follow_shape:
        return _merge(len(s_ids), len(t_ids), sig, tau, s_ids, t_ids, wrap=True)
    phi = _project(np.roll(s_xy, -1, axis=0), t_xy, tau)  # S[1], ..., S[n - 1], S[0]
    phi += np.round(sig - phi)  # the turn nearest the arc-length guess (across T's start)
    phi = np.clip(np.maximum.accumulate(phi), 0.0, 1.0)
    phi[-1] = 1.0
    return _merge(len(s_ids), len(t_ids), phi, tau, s_ids, t_ids, wrap=True)


def _strips(lower, upper, tiled_up, tiled_down):
    """Open mode: each open curve tiled to a curve of the other plane over the stretch where
    the two run side by side (each vertex within four point spacings of the other curve).
    A loop already tiled to that side is left out, and a stretch of a curve is tiled once
    (the longest stretches first), so that no edge has more than two triangles."""
    cands = []
    for a, la in enumerate(lower):
        for b, lb in enumerate(upper):
            if (la.closed and lb.closed) or (la.closed and tiled_up[a]) or (lb.closed and tiled_down[b]):
                continue
            got = _strip(la, lb)
            if got is not None:
                cands.append((len(got[0]) + len(got[1]), a, b, got))
    used_a = [np.zeros(len(lp.ids), bool) for lp in lower]  # edge i: vertices i, i + 1
    used_b = [np.zeros(len(lp.ids), bool) for lp in upper]
    out = []
    for _, a, b, (ia, ib, tri) in sorted(cands, key=lambda c: -c[0]):
        if used_a[a][ia[:-1]].any() or used_b[b][ib[:-1]].any():
            continue
        used_a[a][ia[:-1]] = True
        used_b[b][ib[:-1]] = True
        out.append(tri)
    return out


def _strip(la, lb):
    ta, tb = cKDTree(la.xy), cKDTree(lb.xy)
    spacing = max(np.median(np.linalg.norm(np.diff(la.xy, axis=0), axis=1)),
                  np.median(np.linalg.norm(np.diff(lb.xy, axis=0), axis=1)))
    reach = 4.0 * spacing
    da, ja = tb.query(la.xy)
    near_a = da <= reach
    if near_a.sum() < 2:
        return None
    a0, a1 = _longest_run(near_a, la.closed)
    # the partner stretch: from the nearest vertex of the run's first point to its last's
    b0, b1 = int(ja[a0]), int(ja[a1])
    if (a1 < a0 and not la.closed) or (b1 < b0 and not lb.closed):
        return None  # not running the same way: no strip
    ia = _run(a0, a1, len(la.ids))
    ib = _run(b0, b1, len(lb.ids))
    if len(ia) < 2 or len(ib) < 2:
        return None
    sa, sb = la.xy[ia], lb.xy[ib]
    tau = _params(sb, closed=False)
    # by the nearest points, as for a pair of loops (long straight edges sampled differently)
    phi = np.clip(np.maximum.accumulate(_project(sa[1:], sb, tau, closed=False)), 0.0, 1.0)
    phi[-1] = 1.0
    return ia, ib, _merge(len(ia), len(ib), phi, tau, la.ids[ia], lb.ids[ib], wrap=False)


def _longest_run(mask, closed):
    """First and last index of the longest run of True (wrapping when closed)."""
    n = len(mask)
    if mask.all():
        return (0, n - 1)
    m = np.roll(mask, -int(np.argmin(mask))) if closed else mask
    shift = int(np.argmin(mask)) if closed else 0
    d = np.diff(np.r_[0, m.astype(np.int8), 0])
    starts, stops = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    k = int(np.argmax(stops - starts))
    return ((starts[k] + shift) % n, (stops[k] - 1 + shift) % n)


def _run(a0, a1, n):
    """Indices a0 .. a1, wrapping past n - 1 (a closed curve's run)."""
    return np.arange(a0, a1 + 1) if a1 >= a0 else np.r_[np.arange(a0, n), np.arange(0, a1 + 1)]
