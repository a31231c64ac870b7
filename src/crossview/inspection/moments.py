"""Volume, centroid and second moments: of a cross-section model from its contours, of a
solid from its triangles. They give the registration its start without any feature picked."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..errors import InputError

__all__ = ["Moments", "model_moments", "solid_moments"]


class Moments(NamedTuple):
    """Mass properties of a solid of unit density, units of the model."""

    volume: float
    centroid: np.ndarray  # (3,)
    covariance: np.ndarray  # (3, 3): the second central moments over the volume

    def axes(self):
        """(eigenvalues ascending (3,), eigenvectors as columns (3, 3), right-handed)."""
        w, U = np.linalg.eigh(self.covariance)
        if np.linalg.det(U) < 0:
            U[:, 2] = -U[:, 2]
        return w, U


def _polygon_moments(P):
    """Signed area and first and second area moments of a closed polygon (N, 2) about its
    plane's origin: (A, Su, Sv, Suu, Svv, Suv), the integrals of 1, u, v, u^2, v^2, uv."""
    u, v = P[:, 0], P[:, 1]
    u1, v1 = np.roll(u, -1), np.roll(v, -1)
    c = u * v1 - u1 * v
    A = c.sum() / 2
    Su = ((u + u1) * c).sum() / 6
    Sv = ((v + v1) * c).sum() / 6
    Suu = ((u * u + u * u1 + u1 * u1) * c).sum() / 12
    Svv = ((v * v + v * v1 + v1 * v1) * c).sum() / 12
    Suv = ((u * v1 + 2 * u * v + 2 * u1 * v1 + u1 * v) * c).sum() / 24
    return np.array([A, Su, Sv, Suu, Svv, Suv])


def model_moments(model) -> Moments:
    """A parallel-plane model's mass properties from its contours (trapezoidal rule along the
    planes; material on the curves' left, as the model keeps it).

    Open pieces count as closed by their chord (tail to head): an incomplete model's moments
    are an estimate, good enough to start a registration that the surface then refines.
    """
    planes = model.planes
    if not hasattr(planes, "heights"):
        raise InputError("moments: only defined for a parallel plane family")
    h = np.asarray(planes.heights, float)
    per = np.zeros((len(planes), 10))  # volume density, first (3), second (6) moments per unit height
    for k in range(len(planes)):
        pl = planes[k]
        m = np.zeros(6)
        for c in model[k]:
            if len(c.points2d) >= 3:
                m += _polygon_moments(np.asarray(c.points2d, float))
        A, Su, Sv, Suu, Svv, Suv = m
        e1, e2 = pl.frame[:, 0], pl.frame[:, 1]
        o = np.asarray(pl.origin, float)
        first = A * o + Su * e1 + Sv * e2
        g = Su * e1 + Sv * e2
        second = (A * np.outer(o, o) + np.outer(o, g) + np.outer(g, o) + Suu * np.outer(e1, e1)
                  + Svv * np.outer(e2, e2) + Suv * (np.outer(e1, e2) + np.outer(e2, e1)))
        per[k] = [A, *first, *second[np.triu_indices(3)]]
    order = np.argsort(h)
    h, per = h[order], per[order]
    if len(h) < 2:
        raise InputError("moments: the model needs at least two planes")
    w = np.zeros(len(h))
    dh = np.diff(h)
    w[:-1] += dh / 2
    w[1:] += dh / 2
    tot = w @ per
    V = tot[0]
    if not V > 0:
        raise InputError("moments: the model encloses no volume (no closed or chord-closed contour)")
    c = tot[1:4] / V
    S = np.zeros((3, 3))
    S[np.triu_indices(3)] = tot[4:]
    S = S + np.triu(S, 1).T
    return Moments(float(V), c, S / V - np.outer(c, c))


def solid_moments(solid) -> Moments:
    """A closed mesh's exact mass properties (tetrahedra from the origin, signed)."""
    V, F = solid.triangles()
    a, b, c = (np.asarray(V, float)[F[:, i]] for i in range(3))
    vol = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6
    total = vol.sum()
    if not total > 0:
        raise InputError("moments: the solid encloses no volume")
    s = a + b + c
    centroid = (vol[:, None] * s).sum(axis=0) / 4 / total
    second = (np.einsum("n,ni,nj->ij", vol, a, a) + np.einsum("n,ni,nj->ij", vol, b, b)
              + np.einsum("n,ni,nj->ij", vol, c, c) + np.einsum("n,ni,nj->ij", vol, s, s)) / 20
    return Moments(float(total), centroid, second / total - np.outer(centroid, centroid))
