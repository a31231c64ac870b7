"""The triangulation sensor simulated on the r-buffer's Embree scene: the geometric mode (rays
only) and the image mode (the camera's frames, the stripe found in them).

docs/triangulation.md writes out the geometry and the missing-data rule. In short, for mirror
step k and camera row i the light plane and the row's plane of camera rays meet in a line
(the element's "stripe line"); the surface points on it are the candidates; one is measured
if the laser lights it (nothing between it and the laser) and the camera sees it (nothing
between it and the optical centre), the nearest to the camera where several are.
"""

from __future__ import annotations

import warnings
from typing import NamedTuple

import numpy as np

from ..errors import InputError
from ..geometry import Pose
from ..sensors.triangulation import REASONS, TriangulationDevice, stripe_angle, triangulate
from . import _stripe
from .raycast import RBuffer

__all__ = ["SweepResult", "sweep", "stripe_frames"]

MEASURED, LASER_SHADOW, CAMERA_OCCLUSION, BOTH, NO_SURFACE, UNDETECTED = range(len(REASONS))
#: Surface points looked for along one stripe line (a line crossing more surfaces than this
#: in the camera's field keeps the first ones).
_MAX_HITS = 16
#: A run of stripe pixels shorter than this is noise, not stripe (image mode).
_MIN_RUN = 2
#: Pixels between a run's peak and its centre of mass beyond which it is not one stripe on one
#: surface (image mode; a symmetric profile has them together, whatever the threshold cut).
_SKEW = 0.2


class SweepResult(NamedTuple):
    """One sweep: per element (mirror step, camera row) of the range image."""

    points: np.ndarray  # (steps, image_rows, 3) float64 sensor frame, NaN = none
    reasons: np.ndarray  # (steps, image_rows) uint8, codes of REASONS
    object_ids: np.ndarray  # (steps, image_rows) int16, -1 = none


def sweep(rbuffer: RBuffer, device: TriangulationDevice, pose: Pose, max_range: float = np.inf) -> SweepResult:
    """Simulate one sweep of ``device`` at ``pose`` in ``rbuffer``'s scene.

    Parameters
    ----------
    rbuffer : RBuffer
    device : TriangulationDevice
        Its ``mode`` chooses the path: "geometric" (rays) or "image" (frames).
    pose : Pose
        Sensor (camera) frame to modeling frame.
    max_range : float, scene units
        Points at or beyond it from the optical centre are no surface.

    Returns
    -------
    SweepResult
    """
    if not isinstance(device, TriangulationDevice):
        raise InputError(f"sweep: expected a TriangulationDevice, got {type(device).__name__}")
    geo = _geometric(rbuffer, device, pose, max_range)
    if device.mode == "geometric":
        return geo
    cols = _image_columns(rbuffer, device, pose, max_range)
    k, i = np.meshgrid(np.arange(device.steps), np.arange(device.image_rows), indexing="ij")
    pts = triangulate(device, k, cols, i)
    far = ~(np.linalg.norm(pts, axis=-1) < max_range)
    pts[far] = np.nan
    found = np.isfinite(pts).all(axis=-1)
    reasons = geo.reasons.copy()
    reasons[found] = MEASURED
    reasons[~found & (geo.reasons == MEASURED)] = UNDETECTED
    ids = np.where(found, geo.object_ids, -1).astype(np.int16)
    return SweepResult(pts, reasons, ids)


def _margin(rbuffer: RBuffer, pose: Pose) -> float:
    lo, hi = rbuffer.bounds
    size = float(np.linalg.norm(hi - lo)) + float(np.linalg.norm(pose.translation - (lo + hi) / 2))
    return 1e-5 * size


def _geometric(rbuffer, dev, pose, max_range):
    K, H = dev.steps, dev.image_rows
    th = stripe_angle(dev, np.arange(K))[:, None] * np.ones((1, H))
    yp = ((np.arange(H) - dev.cy) * dev.aspect_ratio_y)[None, :] * np.ones((K, 1))
    f = dev.focal_length
    n = np.stack([np.cos(th), np.zeros_like(th), np.sin(th)], -1)  # light plane n . X = h
    h = dev.baseline * np.cos(th) + dev.offset * np.sin(th)
    m = np.stack([np.zeros_like(th), np.full_like(th, f), -yp], -1)  # row plane m . X = 0
    u = np.cross(n, m)
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    nm = np.einsum("...j,...j", n, m)
    mm = np.einsum("...j,...j", m, m)
    alpha = h * mm / (mm - nm ** 2)
    X0 = alpha[..., None] * n - (alpha * nm / mm)[..., None] * m
    t0, t1 = _clip(dev, pose, rbuffer, X0, u)
    flat = lambda a: a.reshape(K * H, *a.shape[2:])  # noqa: E731
    X0, u, t0, t1 = flat(X0), flat(u), flat(t0), flat(t1)
    R, T = pose.rotation, pose.translation
    eps = _margin(rbuffer, pose)
    hits = np.full((K * H, _MAX_HITS), np.nan)  # t along the line
    faces = np.full((K * H, _MAX_HITS), -1, np.int64)
    live = np.flatnonzero(t1 > t0)
    start = t0.copy()
    for s in range(_MAX_HITS):
        if not len(live):
            break
        o = (X0[live] + start[live, None] * u[live]) @ R.T + T
        t, face = rbuffer.first_hits(o, u[live] @ R.T, reach=t1[live] - start[live])
        ok = np.isfinite(t)
        idx = live[ok]
        hits[idx, s] = start[idx] + t[ok]
        faces[idx, s] = face[ok]
        start[idx] = hits[idx, s] + 10 * eps
        live = idx
    has = np.isfinite(hits)
    e, s = np.nonzero(has)
    Q = X0[e] + hits[e, s, None] * u[e]  # sensor frame
    laser = dev.laser
    fwd = np.stack([-np.sin(th), np.zeros_like(th), np.cos(th)], -1).reshape(-1, 3)[e]
    Qw = Q @ R.T + T
    lit = (np.einsum("ij,ij->i", Q - laser, fwd) > 0) & ~rbuffer.blocked(np.broadcast_to(pose.apply(laser), Qw.shape),
                                                                          Qw, eps)
    seen = ~rbuffer.blocked(np.broadcast_to(T, Qw.shape), Qw, eps)
    rng = np.linalg.norm(Q, axis=1)
    good = lit & seen & (rng < max_range)
    # the nearest good candidate of each element
    best = np.full(K * H, np.inf)
    np.minimum.at(best, e[good], rng[good])
    pick = good & (rng == best[e])
    points = np.full((K * H, 3), np.nan)
    ids = np.full(K * H, -1, np.int16)
    points[e[pick]] = Q[pick]
    ids[e[pick]] = rbuffer.face_objects[faces[e[pick], s[pick]]]
    reasons = np.full(K * H, NO_SURFACE, np.uint8)
    near = rng < max_range
    any_lit_hidden = np.zeros(K * H, bool)
    any_seen_unlit = np.zeros(K * H, bool)
    any_lit_hidden[e[lit & ~seen & near]] = True
    any_seen_unlit[e[seen & ~lit & near]] = True
    reasons[any_seen_unlit] = LASER_SHADOW
    reasons[any_lit_hidden] = CAMERA_OCCLUSION
    reasons[any_seen_unlit & any_lit_hidden] = BOTH
    reasons[e[pick]] = MEASURED
    return SweepResult(points.reshape(K, H, 3), reasons.reshape(K, H), ids.reshape(K, H))


def _clip(dev, pose, rbuffer, X0, u):
    """The stretch [t0, t1] of each stripe line X0 + t u inside the camera's field (between the
    image's outer column edges, in front of the optical centre) and the scene's bounding
    sphere; t1 <= t0 where there is none."""
    lo_tan = (-0.5 - dev.cx) * dev.aspect_ratio_x / dev.focal_length
    hi_tan = (dev.image_cols - 0.5 - dev.cx) * dev.aspect_ratio_x / dev.focal_length
    t0 = np.full(X0.shape[:-1], -np.inf)
    t1 = np.full(X0.shape[:-1], np.inf)

    def half(a, c):  # a + t c >= 0
        nonlocal t0, t1
        with np.errstate(divide="ignore", invalid="ignore"):
            r = -a / c
        t0 = np.where(c > 0, np.maximum(t0, r), t0)
        t1 = np.where(c < 0, np.minimum(t1, r), t1)
        t1 = np.where((c == 0) & (a < 0), -np.inf, t1)

    x, z, ux, uz = X0[..., 0], X0[..., 2], u[..., 0], u[..., 2]
    half(x - lo_tan * z, ux - lo_tan * uz)
    half(hi_tan * z - x, hi_tan * uz - ux)
    half(z - 1e-3 * dev.focal_length, uz)
    lo, hi = rbuffer.bounds
    c = pose.apply_inverse((lo + hi) / 2)
    radius = np.linalg.norm(hi - lo) / 2 * (1 + 1e-6)
    w = X0 - c
    bq = np.einsum("...j,...j", w, u)
    disc = bq ** 2 - (np.einsum("...j,...j", w, w) - radius ** 2)
    root = np.sqrt(np.where(disc > 0, disc, 0.0))
    t0 = np.maximum(t0, -bq - root)
    t1 = np.where(disc > 0, np.minimum(t1, -bq + root), -np.inf)
    return t0, t1


def _camera_surface(rbuffer, dev, pose):
    """Per camera pixel: the surface point it sees (sensor frame, NaN = none), how it moves
    across the pixel's width (dV/dcol on the hit triangle's plane), the laser's brightness on
    it (0 in the laser's shadow) and the ambient brightness."""
    cam = dev.camera()
    d = cam.directions()
    t, face = rbuffer.first_hits(np.broadcast_to(pose.translation, (d.size // 3, 3)),
                                 d.reshape(-1, 3) @ pose.rotation.T)
    V = d.reshape(-1, 3) * t[:, None]
    ok = np.isfinite(t)
    nrm = np.zeros_like(V)
    nrm[ok] = rbuffer.face_normals[face[ok]] @ pose.rotation  # to the sensor frame
    to_laser = dev.laser - V
    dist = np.linalg.norm(to_laser, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos_l = np.einsum("ij,ij->i", nrm, to_laser) / dist
        cos_c = -np.einsum("ij,ij->i", nrm, V) / np.linalg.norm(V, axis=1)
    lit = np.zeros(len(V), bool)
    Vw = V[ok] @ pose.rotation.T + pose.translation
    lit[ok] = ~rbuffer.blocked(np.broadcast_to(pose.apply(dev.laser), Vw.shape), Vw, _margin(rbuffer, pose))
    ref = float(np.median(dist[ok])) if ok.any() else 1.0
    # a light sheet spreads in one direction: its irradiance falls as 1 / distance
    E = np.where(lit & (cos_l > 0), dev.laser_power * np.clip(cos_l, 0, 1) * ref / dist, 0.0)
    A = np.where(ok, dev.ambient * np.clip(cos_c, 0, 1), 0.0)
    # V = t r on the plane nrm . X = nrm . V, r the pixel's ray (x_plane, y_plane, f) scaled to
    # unit length: dV/dcol = t' r + t r' with r' the ray's change per column
    r = d.reshape(-1, 3)
    dr = np.zeros_like(r)
    dr[:, 0] = dev.aspect_ratio_x / dev.focal_length * r[:, 2]  # (unit rays: x_plane / f = x / z)
    with np.errstate(invalid="ignore", divide="ignore"):
        nr = np.einsum("ij,ij->i", nrm, r)
        dt = -t * np.einsum("ij,ij->i", nrm, dr) / nr
    G = dt[:, None] * r + t[:, None] * dr
    G[~ok | ~np.isfinite(G).all(axis=1)] = 0.0
    V[~ok] = np.nan
    shape = (dev.image_rows, dev.image_cols)
    return V.reshape(*shape, 3), G.reshape(*shape, 3), E.reshape(shape), A.reshape(shape)


def _camera(rbuffer, dev, pose):
    """What both the sweep and a single step's frames start from: the camera's surface (NaN
    made 0 for the kernels), its motion across pixels, the laser's and the ambient brightness,
    the frame without laser."""
    V, G, E, A = _camera_surface(rbuffer, dev, pose)
    z = V[..., 2][np.isfinite(V[..., 2])]
    V = np.ascontiguousarray(np.nan_to_num(V, nan=0.0))
    return V, G, E, A, _stripe.background_frame(A, dev.camera_noise, dev.seed, dev.steps), z


def _image_columns(rbuffer, dev, pose, max_range):
    V, G, E, A, bg, z = _camera(rbuffer, dev, pose)
    if len(z):
        width = dev.stripe_width * dev.focal_length / (float(np.median(z)) * dev.aspect_ratio_x)
        if width < 2.5:
            warnings.warn(f"stripe_width: {dev.stripe_width:g} is {width:.1f} pixels wide in the image at the "
                          f"scene's median depth; a stripe narrower than 2.5 pixels is often lost (runs under "
                          f"{_MIN_RUN} pixels are taken for noise)", stacklevel=3)
    return _stripe.sweep_columns(V, G, E, A, bg, dev.camera_noise, dev.seed, stripe_angle(dev, np.arange(dev.steps)),
                                 dev.baseline, dev.offset, dev.focal_length, dev.aspect_ratio_x, dev.cx,
                                 8.0 / dev.stripe_width ** 2, dev.threshold, _MIN_RUN, _SKEW,
                                 # the difference of two frames' noise: sigma sqrt(2); past 8 of those, < 1e-15
                                 dev.threshold >= 8 * np.sqrt(2) * dev.camera_noise)


def stripe_frames(rbuffer: RBuffer, device: TriangulationDevice, pose: Pose, step: int):
    """The camera's two frames at mirror ``step``: without and with the laser, (image_rows,
    image_cols) uint8 each, as the image mode sees them (the same noise)."""
    if not (isinstance(step, (int, np.integer)) and 0 <= step < device.steps):
        raise InputError(f"step: expected an integer in 0 .. {device.steps - 1}, got {step!r}")
    V, G, E, A, bg, _ = _camera(rbuffer, device, pose)
    th = float(stripe_angle(device, step))
    nx, nz = np.cos(th), np.sin(th)
    on = _stripe.laser_frame(V, G, E, A, device.camera_noise, device.seed, int(step), nx, nz,
                             device.baseline * nx + device.offset * nz, -nz, nx, device.baseline, device.offset,
                             8.0 / device.stripe_width ** 2)
    return bg.astype(np.uint8), on.astype(np.uint8)

