"""A design surface ready for closest-point queries: dense samples in a k-d tree (scipy) to
find each query's neighbourhood, exact point-triangle distances to decide it."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..solids import Solid

__all__ = ["SurfaceIndex"]


class SurfaceIndex:
    """Closest points on a closed triangle mesh.

    Parameters
    ----------
    solid : Solid
        The design, in its own frame.
    spacing : float, units, optional
        Sample spacing (default: the solid's size / 400).

    Notes
    -----
    Each triangle is sampled on a grid of about ``spacing``; a query takes its ``k`` nearest
    samples' triangles and the exact closest point among them (Ericson's region test). The
    true closest triangle is among them as long as the query lies nearer to the surface than
    the triangles are wide, which the dense samples make so for every query of interest (a
    measured point within millimetres of its design).
    """

    def __init__(self, solid: Solid, spacing: float | None = None):
        import trimesh

        V, F = solid.triangles()
        V = np.asarray(V, np.float64)
        size = float(np.linalg.norm(np.ptp(V, axis=0)))
        self.spacing = size / 400 if spacing is None else float(spacing)
        # no triangle longer than a few samples: a long thin one (a cone's side, from its base
        # to its tip) would otherwise be nearest to a query by none of its samples
        V, F = trimesh.remesh.subdivide_to_size(V, np.asarray(F, np.int64), max_edge=4 * self.spacing,
                                                max_iter=30)
        self.vertices = np.asarray(V, np.float64)
        self.faces = np.asarray(F, np.int64)
        tri = self.vertices[self.faces]
        self._a, self._b, self._c = tri[:, 0], tri[:, 1], tri[:, 2]
        n = np.cross(self._b - self._a, self._c - self._a)
        area2 = np.linalg.norm(n, axis=1)
        self.normals = n / np.where(area2 > 0, area2, 1.0)[:, None]
        pts, owner = _sample(tri, area2 / 2, self.spacing)
        self.samples, self.owner = pts, owner
        self._tree = cKDTree(pts)

    def nearest_samples(self, points, bound: float = np.inf):
        """(distance, sample normal, sample point) of each point's nearest sample (fast; ICP).
        Points with no sample within ``bound`` get distance inf (and the first sample)."""
        d, i = self._tree.query(np.asarray(points, np.float64), k=1, distance_upper_bound=bound, workers=-1)
        i = np.where(np.isfinite(d), i, 0)
        return d, self.normals[self.owner[i]], self.samples[i]

    def closest(self, points, k: int = 16):
        """Exact closest points: (closest (N, 3), signed distance (N,), face (N,)).

        The sign is positive outside the solid (along the closest face's outward normal; at
        an edge or corner, along the mean normal of the faces that share the closest point).

        Each point's candidates are its ``k`` nearest samples' triangles; where those samples
        do not reach past the closest point found by two sample spacings (a triangle nearer
        could have no sample among them: slivers, a query far from the surface), the point is
        tried again with four times as many, up to 1024.
        """
        p = np.asarray(points, np.float64).reshape(-1, 3)
        cp = np.empty_like(p)
        dist = np.empty(len(p))
        face = np.empty(len(p), np.int64)
        todo = np.arange(len(p))
        while len(todo):
            cp[todo], dist[todo], face[todo], reach = self._closest(p[todo], k)
            short = reach < np.abs(dist[todo]) + 2 * self.spacing
            if k >= 1024 or not short.any():
                break
            todo, k = todo[short], min(4 * k, 1024)
        return cp, dist, face

    def _closest(self, p, k):
        sd, idx = self._tree.query(p, k=k, workers=-1)
        faces = self.owner[idx]  # (N, k)
        a, b, c = self._a[faces], self._b[faces], self._c[faces]
        q = _closest_on_triangles(p[:, None, :], a, b, c)
        d2 = np.sum((q - p[:, None, :]) ** 2, axis=2)
        best = np.argmin(d2, axis=1)
        rows = np.arange(len(p))
        cp = q[rows, best]
        dist = np.sqrt(d2[rows, best])
        # the sign: the faces (among the candidates) that reach the closest point vote with
        # their normals, so that a point outside a convex edge is outside for both faces
        near = d2 <= (d2[rows, best] + 1e-12 * (1 + d2[rows, best]))[:, None]
        nsum = np.einsum("nk,nkj->nj", near.astype(float), self.normals[faces])
        side = np.einsum("nj,nj->n", nsum, p - cp)
        return cp, np.where(side < 0, -dist, dist), faces[rows, best], sd[:, -1]


def _sample(tri, areas, spacing):
    """Points on every triangle, about ``spacing`` apart, and their triangle's index."""
    n = np.maximum(1, np.ceil(np.sqrt(2 * areas) / spacing)).astype(np.int64)  # subdivisions per edge
    n = np.minimum(n, 400)
    pts, owner = [], []
    for m in np.unique(n):
        sel = np.flatnonzero(n == m)
        i, j = np.meshgrid(np.arange(m + 1), np.arange(m + 1), indexing="ij")
        keep = i + j <= m
        u, v = (i[keep] / m), (j[keep] / m)  # barycentric grid, corners included
        w = 1 - u - v
        t = tri[sel]
        P = w[None, :, None] * t[:, None, 0] + u[None, :, None] * t[:, None, 1] + v[None, :, None] * t[:, None, 2]
        pts.append(P.reshape(-1, 3))
        owner.append(np.repeat(sel, len(u)))
    return np.vstack(pts), np.concatenate(owner)


def _closest_on_triangles(p, a, b, c):
    """Closest points on triangles (a, b, c) to p, broadcast (Ericson, Real-Time Collision
    Detection, 5.1.5), vectorised."""
    ab, ac, ap = b - a, c - a, p - a
    d1 = np.sum(ab * ap, -1)
    d2 = np.sum(ac * ap, -1)
    bp = p - b
    d3 = np.sum(ab * bp, -1)
    d4 = np.sum(ac * bp, -1)
    cp = p - c
    d5 = np.sum(ab * cp, -1)
    d6 = np.sum(ac * cp, -1)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = 1.0 / (va + vb + vc)
        v = vb * denom
        w = vc * denom
        out = a + ab * v[..., None] + ac * w[..., None]  # inside the face
        # edges
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    e_ab = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
    e_ac = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
    e_bc = (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0)
    out = np.where(e_bc[..., None], b + (c - b) * np.nan_to_num(t_bc)[..., None], out)
    out = np.where(e_ac[..., None], a + ac * np.nan_to_num(t_ac)[..., None], out)
    out = np.where(e_ab[..., None], a + ab * np.nan_to_num(t_ab)[..., None], out)
    # vertices
    v_a = (d1 <= 0) & (d2 <= 0)
    v_b = (d3 >= 0) & (d4 <= d3)
    v_c = (d6 >= 0) & (d5 <= d6)
    out = np.where(v_c[..., None], c, out)
    out = np.where(v_b[..., None], b, out)
    out = np.where(v_a[..., None], a, out)
    return out
