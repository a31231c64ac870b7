"""The part's material between heights, as the tool sees it from +z: the sections at dense
heights and the exact shadow of each slab between two of them (the mesh's own triangles
clipped to the slab), from which the tool's forbidden regions at any tip height follow.

Coordinates: the machine frame, z up, millimetres.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from ..geometry import Plane
from ..solids import Solid
from .tools import Tool

__all__ = []

#: Heights at which the part is sliced, per millimetre: the shadows between the samples are
#: exact, so this sets only how far a ball or bull tool's radius is over-counted within one
#: slab (docs/machining.md).
SAMPLES_PER_MM = 10
QUAD_SEGS = 16  # buffer arcs: chord error R (1 - cos(pi / 64)), 0.0036 mm at R = 3
#: A clipped triangle counts as inside the slab's sections if within this of them (its
#: corners lie on the sections' boundaries: the test needs a hair of room), mm.
_ON_BOUNDARY = 1e-4


def _polygonal(g):
    """Only the polygons of ``g``: GEOS's overlay of two valid polygonal regions may add
    zero-length lines where their edges touch, and a line buffered by the tool's radius
    would forbid a disc around no material."""
    if g.geom_type in ("Polygon", "MultiPolygon"):
        return g
    parts = shapely.get_parts(shapely.get_parts(g))  # (a collection may hold multi-parts)
    return shapely.multipolygons(parts[shapely.get_type_id(parts) == 3])


def _suffix_unions(regions) -> list:
    """For each sample, the union of its region and all above it."""
    out = [None] * len(regions)
    acc = shapely.MultiPolygon()
    for j in range(len(regions) - 1, -1, -1):
        acc = _polygonal(shapely.union(acc, regions[j])) if not regions[j].is_empty else acc
        out[j] = acc
    return out


def _clipped_pieces(V, lo: float, hi: float):
    """The triangles ``V`` (T, 3, 3) clipped to lo <= z <= hi, projected onto xy: one convex
    polygon per triangle (the hull of its corners within the slab and its edges' crossings of
    the slab's two planes). Triangles seen edge-on give no area and are dropped."""
    z = V[:, :, 2]
    pts, ok = [V[:, :, :2]], [(z >= lo) & (z <= hi)]
    for a, b in ((0, 1), (1, 2), (2, 0)):
        za, zb = z[:, a], z[:, b]
        dz = zb - za
        safe = np.where(dz == 0, 1.0, dz)
        for h in (lo, hi):
            t = (h - za) / safe
            pts.append((V[:, a, :2] + t[:, None] * (V[:, b, :2] - V[:, a, :2]))[:, None, :])
            ok.append(((dz != 0) & (t >= 0) & (t <= 1))[:, None])
    P = np.concatenate(pts, axis=1)
    M = np.concatenate(ok, axis=1)
    idx = np.nonzero(M)
    hulls = shapely.convex_hull(shapely.multipoints(P[idx], indices=idx[0]))
    return hulls[shapely.get_type_id(hulls) == 3]  # (polygons only: points and lines hold no area)


def slab_shadows(part: Solid, H, S) -> list:
    """For each slab between heights ``H[j]`` and ``H[j + 1]``: its material's shadow from +z,
    exactly (the sections ``S[j]``, ``S[j + 1]`` and every triangle of the part's mesh clipped
    to the slab that reaches beyond them); the last entry is the top section.

    Notes
    -----
    A boundary that shifts or turns between two sections sweeps what neither holds; the
    clipped triangles are that sweep. Only those not within the two sections are unioned
    (on a slope the larger section holds them all), which keeps this to a few seconds on a
    100 000-triangle part at 10 samples per mm.
    """
    v, f = part.triangles()
    T = v[f]
    zmin, zmax = T[:, :, 2].min(axis=1), T[:, :, 2].max(axis=1)
    order = np.argsort(zmin, kind="stable")
    zmin_sorted = zmin[order]
    out = []
    for j in range(len(H) - 1):
        lo, hi = float(H[j]), float(H[j + 1])
        cand = order[: np.searchsorted(zmin_sorted, hi, side="left")]
        cand = cand[zmax[cand] > lo]
        both = _polygonal(shapely.union(S[j], S[j + 1]))
        if len(cand):
            pieces = _clipped_pieces(T[cand], lo, hi)
            room = both.buffer(_ON_BOUNDARY, quad_segs=2) if not both.is_empty else both
            shapely.prepare(room)
            out_of = pieces[~shapely.within(pieces, room)] if not room.is_empty else pieces
            if len(out_of):
                both = _polygonal(shapely.union_all(np.concatenate([[both], out_of])))
        out.append(both)
    out.append(S[-1])
    return out


class Regions:
    """The part's sections at dense heights, each slab's exact shadow, and the union of all
    above each height (the part's shadow from +z)."""

    def __init__(self, part: Solid, z_lo: float, z_hi: float, extra_heights):
        n = max(2, int(math.ceil((z_hi - z_lo) * SAMPLES_PER_MM)) + 1)
        H = np.unique(np.concatenate([np.linspace(z_lo, z_hi, n), np.asarray(extra_heights, float)]))
        H = H[(H >= z_lo - 1e-9) & (H <= z_hi + 1e-9)]
        # (a slice exactly at the part's top face holds nothing: manifold3d keeps the closed lower
        # half-space; the top is cut a hair below it)
        S = [part.section(Plane([0.0, 0.0, float(min(h, z_hi - 1e-4))], [0.0, 0.0, 1.0])) for h in H]
        self.H, self.S = np.asarray(H, float), S
        self.G = slab_shadows(part, self.H, S)  # G[j]: the slab from H[j] up to H[j + 1]
        self.shadow = _suffix_unions(S)
        self._kept = _suffix_unions(self.G)  # (the tool keeps clear of these)

    def forbidden(self, z: float, tool: Tool, extra: float, above: float | None = None):
        """Where the tool's axis may not be with its tip at z: the material above z (or above
        ``above``, for a tool that may graze a face), each slab's shadow grown by the tool's
        radius at the slab's top (plus ``extra``)."""
        start = z if above is None else above
        j = int(np.searchsorted(self.H, start - 1e-9))
        if j > 0 and self.H[j if j < len(self.H) else -1] - start > 1e-9:
            j -= 1  # (start lies inside a slab: all of it counts)
        parts = []
        rc = tool.corner
        while j < len(self.H) and self.H[j] < z + rc:
            if not self.G[j].is_empty:
                # the radius at the slab's top: the largest the tool has within it
                top = self.H[j + 1] if j + 1 < len(self.H) else self.H[j]
                r = float(tool.radius_at(min(max(top - z, 0.0), tool.corner)))
                parts.append(self.G[j].buffer(r + extra, quad_segs=QUAD_SEGS))
            j += 1
        if j < len(self.H) and not self._kept[j].is_empty:
            parts.append(self._kept[j].buffer(tool.radius + extra, quad_segs=QUAD_SEGS))
        return shapely.union_all(parts) if parts else shapely.MultiPolygon()

    def undercuts(self, min_area: float, slack: float):
        """(height, area) where the part overhangs: space under material above, unreachable from
        +z (overhangs thinner than ``slack`` are the mesh's, not the part's)."""
        out = []
        for j in range(len(self.H) - 1):
            if self.shadow[j + 1].is_empty:
                continue
            a = shapely.difference(self.shadow[j + 1], self.S[j].buffer(slack)).area
            if a > min_area:
                out.append((float(self.H[j]), float(a)))
        return out
