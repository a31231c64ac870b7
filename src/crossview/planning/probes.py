"""Where the contour a gap hides is looked for: probe points, each facing where it can be seen from.

A gap of the model (a tail to the head that follows it on its plane) hides some contour. The
planner cannot know it, only bound where it may run: behind a silhouette, along the curve
the gap's ends point along; inside a concavity whose mouth a view saw empty, on its walls and
floor (docs/planning.md).
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry.polyline import segment_foot
from ..model.pieces import SAME_WAY

__all__ = ["gap_probes"]


#: Where the hidden contour of a gap is probed: angles along a half circle over the gap's
#: chord, bulging outward (degrees from the head end; the ends themselves were seen).
_ARC = np.radians([150.0, 120.0, 90.0, 60.0, 30.0])


def gap_probes(model):
    """Five probes on the contour each gap of ``model`` may hide, each weighed by the share
    of that contour it stands for.

    Returns
    -------
    points : (P, 3) float64, model units
    owner : (P,) int
        Each probe's gap, in the order of :meth:`CrossSectionModel.gaps`.
    normals : (P, 3) float64
        The hidden surface's outward unit normal at each probe (a view must face it).
    lengths : (G,) float64, model units
        Each gap's chord.
    skip : (P,) float64, model units
        How near its probe a line of sight is not tested for measured skin (a quarter chord).
    weights : (P,) float64
        The share of its gap's hidden contour each probe stands for (a gap's weights sum to 1).

    Notes
    -----
    - A *mouth* (a gap whose outer side a view saw empty: a bore, a pocket, a slot) hides
      contour inside the concavity, as deep as the unseen space behind it goes
      (:meth:`CrossSectionModel.gap_depths`), at most twice its chord: one probe on each wall
      at half that depth, facing across, three on the floor, facing out of the mouth. A wall
      probe stands for its wall (the depth), the floor's for a third of the chord each: a
      deep bore's walls are most of what it hides, and only a view off its axis sees them.
      Unless its ends' pieces say it lies along a face (:func:`_along_a_face`: a slot's
      wall no view saw, or one seen down to where the opposite rim's shadow begins, the
      floor beyond): then the face runs on between them, probed as below.
    - Any other gap hides the contour that leaves its tail along the tail's piece and reaches
      its head along the head's: five probes on that cubic Hermite curve (each end's direction
      from the last quarter chord of its piece; tangents as long as the chord), facing the
      curve's outer side, a fifth of the contour each. A far side bulges out behind its
      silhouette; a gap from a slot's floor to its wall turns the corner between them.
      Each end's slope out of the plane (:func:`_end_slopes`, from the neighbouring planes)
      tilts the probes whose in-plane normals run as that end's: a bore's walls near its
      crown face down, as the walls of the planes below close in toward the crown.
    - A gap whose pieces give no direction: the half circle over its chord on the outer side,
      each probe facing away from its centre.
    - Curves keep the material on their left seen from their plane's +normal m, so the outer
      side of a stretch along t is ``t x m``.
    """
    gaps = model.gaps()
    mouth, depth = model.gap_depths() if gaps else (np.zeros(0, bool), np.zeros(0))
    tangents = _end_tangents(model, gaps)
    slopes = _end_slopes(model, gaps, tangents)
    pts, owner, normals, lengths, chords, weights = [], [], [], [], [], []
    for g_i, g in enumerate(gaps):
        m = np.asarray(model.planes[g.plane].normal, float)
        a, b = np.asarray(g.start, float), np.asarray(g.end, float)
        t = b - a
        L = float(np.linalg.norm(t))
        o = np.cross(t, m)
        lengths.append(g.length)
        if not (L > 0 and np.linalg.norm(o) > 0):
            continue
        t, o = t / L, o / np.linalg.norm(o)
        mid = 0.5 * (a + b)
        chords.extend([0.25 * L] * 5)
        dt, dh = tangents.get(g_i, (None, None))
        if mouth[g_i] and not _along_a_face(dt, dh, t, o):
            D = min(max(float(depth[g_i]), 0.25 * L), 2.0 * L)
            weights.extend(np.array([D, D, L / 3, L / 3, L / 3]) / (2 * D + L))
            for p, nrm in ((a - 0.5 * D * o, t), (b - 0.5 * D * o, -t), (mid - D * o - 0.25 * L * t, o),
                           (mid - D * o, o), (mid - D * o + 0.25 * L * t, o)):
                pts.append(p)
                owner.append(g_i)
                normals.append(nrm)
            continue
        weights.extend([0.2] * 5)
        st, sh = slopes.get(g_i, (0.0, 0.0))
        if dt is None:
            for th in _ARC:
                nrm = math.cos(th) * t + math.sin(th) * o
                pts.append(mid + 0.5 * L * nrm)
                owner.append(g_i)
                normals.append(nrm)
            continue
        for u in _HERMITE:
            # the cubic Hermite curve that leaves the tail along its piece and reaches the head
            # along its own: a far side bulges out behind a silhouette, a corner turns inward
            h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
            d00, d10, d01, d11 = 6 * u**2 - 6 * u, 3 * u**2 - 4 * u + 1, -6 * u**2 + 6 * u, 3 * u**2 - 2 * u
            at = h00 * a + h10 * L * dt + h01 * b + h11 * L * dh
            vel = d00 * a + d10 * L * dt + d01 * b + d11 * L * dh
            nrm = np.cross(vel, m)
            nn = np.linalg.norm(nrm)
            nrm = nrm / nn if nn > 0 else o
            # the surface's tilt out of the plane, as its ends' neighbouring planes show it, for
            # the stretches that run as those ends do (a bore's walls tilt, its floor need not)
            tilt = ((1 - u) * st * max(float(nrm @ np.cross(dt, m)), 0.0)
                    + u * sh * max(float(nrm @ np.cross(dh, m)), 0.0))
            nrm = nrm - tilt * m
            pts.append(at)
            owner.append(g_i)
            normals.append(nrm / np.linalg.norm(nrm))
    skip = np.array(chords, float)
    if not pts:
        return np.zeros((0, 3)), np.zeros(0, int), np.zeros((0, 3)), np.array(lengths, float), skip, np.zeros(0)
    return (np.array(pts), np.array(owner), np.array(normals), np.array(lengths, float), skip,
            np.array(weights, float))


#: An end's piece runs on along its gap's chord when within this angle of it (cosine, 10 degrees).
_ALONG = np.cos(np.radians(10.0))


def _along_a_face(dt, dh, t, o) -> bool:
    """Whether a gap whose outer side was seen empty lies along a face rather than across a
    concavity's mouth, judged by its ends' pieces (``dt`` leaving the tail beyond its piece,
    ``dh`` leaving the head into its piece; ``t`` the chord, ``o`` its outer side; unit
    vectors).

    A mouth's contour turns into the concavity at the tail and out of it at the head: a
    bore's rim in a face (both pieces along the chord), walls going deeper (the tail's piece
    inward, the head's outward). Two other shapes are faces:

    - an end turning away from the concavity (the tail's piece heading out, nearer ``o``
      than the chord; the head's heading into the material): a wall no view saw, from the
      floor's end to the rim, its pieces both leaving sideways;
    - a corner: one end's piece runs on along the chord (within 10 degrees) and the other's
      turns out of the mouth (the head's outward, or the tail's inward): a slot's wall seen
      down to where the opposite rim's shadow begins, and the floor beyond.
    """
    if dt is None:
        return False
    tail_in, tail_along = -(dt @ o), dt @ t
    head_out, head_along = dh @ o, dh @ t
    if -tail_in > abs(tail_along) or -head_out > abs(head_along):
        return True
    return bool((tail_along >= _ALONG and head_out > abs(head_along))
                or (head_along >= _ALONG and tail_in > abs(tail_along)))


#: Where a far side's hidden contour is probed along its Hermite curve (0 = tail, 1 = head).
_HERMITE = (1 / 6, 2 / 6, 3 / 6, 4 / 6, 5 / 6)


def _end_tangents(model, gaps) -> dict:
    """{gap: (unit direction leaving its tail, unit direction arriving at its head)}, 3-D,
    from the last and first quarter chord of the pieces that end and start it."""
    out = {}
    by_plane = {}
    for g_i, g in enumerate(gaps):
        by_plane.setdefault(g.plane, []).append(g_i)
    for k, members in by_plane.items():
        curves = [c for c in model[k] if not c.closed and len(c.points2d) > 1]
        if not curves:
            continue
        tails = model.planes.to_3d(np.full(len(curves), k), np.array([c.points2d[-1] for c in curves], float))
        heads = model.planes.to_3d(np.full(len(curves), k), np.array([c.points2d[0] for c in curves], float))
        for g_i in members:
            g = gaps[g_i]
            di, dj = np.linalg.norm(tails - g.start, axis=1), np.linalg.norm(heads - g.end, axis=1)
            i, j = int(np.argmin(di)), int(np.argmin(dj))
            if max(di[i], dj[j]) > 1e-9 * (1.0 + float(np.abs(g.start).max())):
                continue  # (an end on a one-point piece: no direction to take)
            reach = max(0.25 * g.length, 1e-9)
            dt = _direction(model.planes, k, curves[i].points2d[::-1], reach)
            dh = _direction(model.planes, k, curves[j].points2d, reach)
            if dt is not None and dh is not None:
                out[g_i] = (-dt, dh)
    return out


#: A neighbouring plane's curve shows an end's tilt when it runs the same way as the end (the
#: fusion's SAME_WAY cosine) and lies within this slope of it (the in-plane offset over the
#: planes' distance: 80 degrees out of the plane).
_MAX_SLOPE = math.tan(math.radians(80.0))


def _end_slopes(model, gaps, tangents) -> dict:
    """{gap: (tail slope, head slope)}: how fast the surface at each end of a far side moves
    out along its in-plane outward normal per unit along the plane's normal, from the nearest
    stretch running the same way on the neighbouring planes (both: their mean; one: its own;
    none: 0). The hidden surface's outward normal there is ``n - slope m`` (normalised): a
    bore's wall near its crown, whose planes' walls close in toward the crown, faces down."""
    out = {}
    K = len(model.planes)
    segs = {}

    def segments(j):
        """Plane j's curves as 3-D segments (A, B), or None."""
        if j not in segs:
            a, b = [], []
            for c in model[j]:
                p = np.asarray(c.points2d, float)
                if len(p) < 2:
                    continue
                q = np.vstack([p, p[:1]]) if c.closed else p
                a.append(q[:-1])
                b.append(q[1:])
            jj = np.full(sum(len(x) for x in a), j)
            segs[j] = (model.planes.to_3d(jj, np.vstack(a)), model.planes.to_3d(jj, np.vstack(b))) if a else None
        return segs[j]

    for g_i, (dt, dh) in tangents.items():
        g = gaps[g_i]
        k = g.plane
        m = np.asarray(model.planes[k].normal, float)
        ends = []
        for point, d in ((np.asarray(g.start, float), dt), (np.asarray(g.end, float), dh)):
            n = np.cross(d, m)
            found = []
            for j in (k - 1, k + 1):
                if not 0 <= j < K or segments(j) is None:
                    continue
                A, B = segments(j)
                AB = B - A
                L2 = np.einsum("ij,ij->i", AB, AB)
                ok = L2 > 0
                ok[ok] &= (AB[ok] @ d) / np.sqrt(L2[ok]) >= SAME_WAY
                if not ok.any():
                    continue
                off = segment_foot(point, A[ok], B[ok]) - point
                dz = off @ m
                flat = off - dz[:, None] * m
                good = np.abs(dz) > 0
                good[good] &= np.linalg.norm(flat[good], axis=1) <= _MAX_SLOPE * np.abs(dz[good])
                if not good.any():
                    continue
                i = int(np.flatnonzero(good)[np.argmin(np.linalg.norm(off[good], axis=1))])
                found.append(float(flat[i] @ n) / float(dz[i]))
            ends.append(float(np.mean(found)) if found else 0.0)
        if ends[0] or ends[1]:
            out[g_i] = (ends[0], ends[1])
    return out


def _direction(planes, k, pts2d, reach):
    """3-D unit vector from the first point of ``pts2d`` to the first one at least ``reach``
    along the polyline from it (or its last), None for a polyline of no length."""
    p = np.asarray(pts2d, float)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    if not arc[-1] > 0:
        return None
    j = min(int(np.searchsorted(arc, reach)), len(p) - 1)
    ab = planes.to_3d(np.full(2, k), p[[0, j]])
    d = ab[1] - ab[0]
    n = np.linalg.norm(d)
    return d / n if n > 0 else None
