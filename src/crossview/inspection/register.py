"""Registration of measured contour points to a design surface: a global start from the two
solids' moments (every candidate their principal axes allow), then a robust point-to-plane
ICP with a similarity transform.

The transform found maps the design into the model's frame: ``x_model = s R x_design + t``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import GeometryError, InputError
from .moments import Moments
from .surface import SurfaceIndex

__all__ = ["Similarity", "Registration", "register"]

#: Scale range a free registration accepts (the issue's parts: 0.5x to 2x).
SCALE_RANGE = (0.5, 2.0)
#: Principal second moments closer than this (relative) are one degenerate axis pair: the
#: rotation about the remaining axis is searched, not read from the axes.
_DEGENERATE = 0.04
#: Angles tried about a degenerate axis (and about every axis for a near-isotropic part).
_SWEEP_DEG = 15.0


class Similarity(NamedTuple):
    """x -> scale * rotation @ x + translation."""

    rotation: np.ndarray  # (3, 3)
    translation: np.ndarray  # (3,)
    scale: float

    def apply(self, x):
        return self.scale * np.asarray(x, float) @ self.rotation.T + self.translation

    def inverse(self) -> "Similarity":
        Ri = self.rotation.T
        return Similarity(Ri, -(Ri @ self.translation) / self.scale, 1.0 / self.scale)

    def matrix(self) -> np.ndarray:
        M = np.eye(4)
        M[:3, :3] = self.scale * self.rotation
        M[:3, 3] = self.translation
        return M


class Registration(NamedTuple):
    transform: Similarity  # design -> model
    rms: float  # RMS point-to-surface residual of the points kept, units
    kept: float  # fraction of the points the robust weights kept
    sigma: dict  # one-sigma uncertainty: rotation_deg (3,), translation (3,), scale
    candidates: int  # global starts tried


def _rot(axis, deg):
    """The rotation by ``deg`` degrees about ``axis``."""
    a = np.asarray(axis, float)
    return Rotation.from_rotvec(a / np.linalg.norm(a) * math.radians(deg)).as_matrix()


def _starts(mm: Moments, mc: Moments, scale: float):
    """Candidate rotations design -> model from the principal axes: the four proper sign
    choices, and a sweep about any axis whose two partners' moments coincide (a part turned
    about its axis of symmetry looks the same to its moments)."""
    wm, Um = mm.axes()
    wc, Uc = mc.axes()
    signs = [np.diag(d) for d in ([1, 1, 1], [-1, -1, 1], [-1, 1, -1], [1, -1, -1])]
    close = [abs(wc[i] - wc[j]) <= _DEGENERATE * max(wc[i], wc[j]) for i, j in ((0, 1), (1, 2))]
    base = [Um @ D @ Uc.T for D in signs]
    if close[0] and close[1]:  # near-isotropic: about every axis
        turns = [_rot(ax, a) for ax in np.eye(3) for a in np.arange(0, 360, 2 * _SWEEP_DEG)]
        return [R @ T for R in base for T in turns]
    if close[0] or close[1]:
        lone = 2 if close[0] else 0  # the axis whose moment stands apart
        axis = Uc[:, lone]
        return [R @ _rot(axis, a) for R in base[:2] for a in np.arange(0, 360, _SWEEP_DEG)]
    return base


def _weights(r, c):
    """Tukey's biweight: full weight at 0, none beyond c."""
    x = np.clip(np.abs(r) / c, 0, 1)
    return (1 - x * x) ** 2


def _icp(P, surf: SurfaceIndex, T: Similarity, free_scale: bool, iterations: int, size: float):
    """Point-to-plane ICP of model points P against the design surface, solving each step for
    a small similarity in the design's frame (Gauss-Newton, Tukey weights).

    The weights' reach starts at 5% of the part's size and shrinks each step to a first floor,
    0.2% of the size; once the fit has settled there, to 4.7 robust sigmas of the residuals.
    (A tight trim from the start lets a wrong scale hide the very faces that would correct it;
    the first floor keeps a face a few tenths of a millimetre off in the fit until it is not,
    and the last leaves out what the measurement itself got wrong at sharp edges, where
    contours cut corners, and the defects.) Returns (T design -> model, rms, kept, normal
    matrix)."""
    G = T.inverse()  # model -> design
    A = G.scale * G.rotation
    b = G.translation.copy()
    floor = 0.002 * size
    reach = 0.05 * size
    settled = False
    r = w = y = n = None
    for it in range(iterations + 1):
        y = P @ A.T + b
        d, n, q = surf.nearest_samples(y, bound=3 * max(reach, floor))
        ok = np.isfinite(d)
        r = np.where(ok, np.einsum("ij,ij->i", n, y - q), np.inf)
        fin = np.abs(r[ok])
        mad = 1.4826 * np.median(fin) if len(fin) else 0.0
        c = max(reach, 4.685 * mad, floor) if not settled else max(reach, 4.685 * mad, 1e-5 * size)
        w = np.where(ok, _weights(np.where(ok, r, 0), c), 0.0)
        if it == iterations or w.sum() < 12:
            break
        rr = np.where(ok, r, 0.0)
        J = np.hstack([np.cross(y, n), n, (np.einsum("ij,ij->i", n, y))[:, None]])
        if not free_scale:
            J = J[:, :6]
        H = (J * w[:, None]).T @ J
        g = -(J * w[:, None]).T @ rr
        try:
            x = np.linalg.solve(H + 1e-12 * np.trace(H) * np.eye(len(H)), g)
        except np.linalg.LinAlgError:
            break
        om, dl = x[:3], x[3:6]
        sg = x[6] if free_scale else 0.0
        theta = np.linalg.norm(om)
        dR = Rotation.from_rotvec(om).as_matrix()
        A = (1 + sg) * dR @ A
        b = (1 + sg) * dR @ b + dl
        small = theta < 1e-7 and np.linalg.norm(dl) < 1e-7 * size and abs(sg) < 1e-7
        if settled:
            reach *= 0.8  # from the first floor down to the residuals' own spread, gently
            if reach < 4.685 * mad and theta < 1e-10 and np.linalg.norm(dl) < 1e-10 * size and abs(sg) < 1e-10:
                iterations = it + 1  # converged: one more pass to measure
        else:
            reach = max(0.6 * reach, floor)
            settled = reach == floor and small
    scale = float(np.cbrt(np.linalg.det(A))) if free_scale else 1.0
    U, _, Vt = np.linalg.svd(A / scale)
    G = Similarity(U @ Vt, b, scale)
    keep = w > 0
    rr = np.where(np.isfinite(r), r, 0.0)
    rms = math.sqrt(float(np.sum(w * rr * rr) / max(w.sum(), 1e-12))) if keep.any() else math.inf
    J = np.hstack([np.cross(y, n), n, (np.einsum("ij,ij->i", n, y))[:, None]])
    if not free_scale:
        J = J[:, :6]
    H = (J * w[:, None]).T @ J
    return G.inverse(), rms, float(keep.mean()), H


def _score(rms, kept):
    """Lower is better: the residual of the points kept, over the share kept (a start that
    explains few points is no good however tight those few fit)."""
    return rms / max(kept, 1e-3) ** 2


def register(points, surface: SurfaceIndex, model_m: Moments | None, design_m: Moments, scale: str = "free",
             seed: int = 0) -> Registration:
    """The similarity that maps the design onto the measured points.

    Parameters
    ----------
    points : (N, 3) float, units, model frame
        Measured contour points.
    surface : SurfaceIndex
        The design's surface, design frame.
    model_m, design_m : Moments
        The model's moments (from its contours; None: from the points' spread alone) and
        the design's.
    scale : {"free", "fixed"}
        Free: a uniform scale between 0.5 and 2 is estimated; fixed: 1.
    seed : int
        For the subsample the global search uses.

    Returns
    -------
    Registration
        Raises GeometryError when no candidate fits (every start's residual far above the
        points' spread), with the best residual in the message.
    """
    if scale not in ("free", "fixed"):
        raise InputError(f"scale: {scale!r} is not one of free, fixed")
    P = np.asarray(points, float)
    if P.ndim != 2 or P.shape[1] != 3 or len(P) < 20:
        raise InputError(f"points: need at least 20 (N, 3) model points, got shape {P.shape}")
    free = scale == "free"
    if model_m is None:
        c = P.mean(axis=0)
        model_m = Moments(1.0, c, np.cov((P - c).T))
    s0 = 1.0
    if free:
        s0 = float(np.cbrt(model_m.volume / design_m.volume))
        if not (SCALE_RANGE[0] / 1.05 <= s0 <= SCALE_RANGE[1] * 1.05):
            s0 = float(np.sqrt(np.trace(model_m.covariance) / np.trace(design_m.covariance)))
        s0 = float(np.clip(s0, *SCALE_RANGE))
    rng = np.random.default_rng(seed)
    sub = P[rng.choice(len(P), size=min(len(P), 1500), replace=False)]
    starts = _starts(model_m, design_m, s0)
    size = 4 * s0 * float(np.sqrt(np.trace(design_m.covariance)))  # about the part's extent, model units
    scored = []
    for R in starts:
        t = model_m.centroid - s0 * R @ design_m.centroid
        T, rms, kept, _ = _icp(sub, surface, Similarity(R, t, s0), free, 15, size)
        scored.append((_score(rms, kept), T))
    scored.sort(key=lambda x: x[0])
    best = []
    fine = P if len(P) <= 20000 else P[rng.choice(len(P), size=20000, replace=False)]
    # the best starts refined on more points: the best, and the next two where they scored
    # within 3x of it (a near-symmetric part's candidates)
    for _, T in [x for x in scored[:3] if x[0] <= 3 * scored[0][0]]:
        T2, rms, kept, H = _icp(fine, surface, T, free, 60, size)
        if free and not (SCALE_RANGE[0] / 1.01 <= T2.scale <= SCALE_RANGE[1] * 1.01):
            continue
        best.append((_score(rms, kept), T2, rms, kept, H))
    if not best:
        raise GeometryError("register: no start converged to a scale between 0.5 and 2")
    best.sort(key=lambda x: x[0])
    _, T, rms, kept, H = best[0]
    sig = rms
    if not kept > 0.5:
        raise GeometryError(f"register: no fit found (the best start keeps {kept:.0%} of the points within "
                            f"reach of the design, RMS residual {rms:.3g})")
    # one-sigma uncertainty of the step's parameters (design frame): rotation about each axis,
    # translation, relative scale; reported in the model's frame for the translation
    try:
        cov = sig ** 2 * np.linalg.inv(H)
    except np.linalg.LinAlgError:
        cov = np.full((len(H), len(H)), np.inf)
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    sigma = {"rotation_deg": np.degrees(sd[:3]).tolist(), "translation": (T.scale * sd[3:6]).tolist(),
             "scale": float(T.scale * sd[6]) if free else 0.0}
    return Registration(T, rms, kept, sigma, len(starts))
