"""The next views: candidates ranked by the unseen contour each is expected to close."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError, InputError
from ..sensors import PinholeDevice, Sensor, SphericalDevice
from .occlusion import blocked_by_skin
from .probes import gap_probes

__all__ = ["PlannedView", "plan_views"]


@dataclass(frozen=True)
class PlannedView:
    """One ranked candidate: the sensor to place next and what the model expects it to close.

    Attributes
    ----------
    sensor : Sensor
    gain : float, model units
        Gap length expected to close: each gap the candidate sees counts its length times the
        share of the contour it may hide that its probes stand for, those in the field, in
        range, facing the candidate and not hidden behind the measured surface.
    gaps : int
        Gaps it sees at least in part.
    rank : int
        0 for the best.

    Examples
    --------
    >>> import crossview as cv
    >>> scene = cv.load_scene("examples/seed.toml")
    >>> model = cv.CrossSectionModel(cv.parse_planes("z:10:50:20"))
    >>> _ = model.update(scene.scan()[0])
    >>> (best,) = cv.plan_views(model, cv.ring_candidates([0, 0, 30], 300.0, 6, scene.sensors[0]))
    >>> best.rank, best.gaps > 0, isinstance(best.sensor, cv.Sensor)
    (0, True, True)
    """

    sensor: Sensor
    gain: float
    gaps: int
    rank: int


def _in_field(device, x) -> np.ndarray:
    """(N,) bool: device-frame points inside the device's field of view."""
    z = x[:, 2]
    if isinstance(device, PinholeDevice):
        with np.errstate(divide="ignore", invalid="ignore"):
            u = device.fx * x[:, 0] / z + device.cx
            v = device.fy * x[:, 1] / z + device.cy
        return (z > 0) & (u >= -0.5) & (u <= device.cols - 0.5) & (v >= -0.5) & (v <= device.rows - 0.5)
    if isinstance(device, SphericalDevice):
        r = np.linalg.norm(x, axis=1)
        alpha = np.degrees(np.arcsin(np.clip(x[:, 1] / np.maximum(r, 1e-300), -1, 1)))
        beta = np.degrees(np.arctan2(x[:, 0], z))
        a0, a1 = sorted(device.alpha)
        b0, b1 = sorted(device.beta)
        return (alpha >= a0) & (alpha <= a1) & (beta >= b0) & (beta <= b1)
    raise InputError(f"candidates: a {device.type} device cannot be planned for (spherical or pinhole)")


def plan_views(model, candidates, n: int = 1, standoff: float | None = None, floor: float | None = None,
               max_incidence: float | None = None) -> list[PlannedView]:
    """Rank candidate sensors by the unseen contour each is expected to close, from the model alone.

    Parameters
    ----------
    model : CrossSectionModel
    candidates : sequence of Sensor
        From :func:`sphere_candidates`, :func:`ring_candidates`, a file
        (:func:`~crossview.planning.candidates_from_file`), or any list.
    n : int, optional
        How many views to plan: the best, then (greedily) the best for the gaps it leaves,
        and so on; each candidate at most once.
    standoff : float, model units, optional
        Candidates nearer than this to the model's bounding box are unreachable (default: a
        tenth of the box's largest side; 0 keeps all).
    floor : float, optional
        Candidates below this height (model z) are unreachable (a table, a turntable).
    max_incidence : float, degrees, optional
        A probe counts for a candidate whose line of sight meets its outward side within this
        angle of its normal. Default: each candidate's own device's ``max_incidence``, the
        steepest surface its sections keep (85 for sensor models, 75 for measured grids;
        docs/sections.md): beyond it the surface is grazed and its returns are jump edges.

    Returns
    -------
    list of PlannedView
        Best first; ties go to the candidate that faces the probes it sees most squarely
        (each probe's weight in its gap's length, times ``(cos i - cos max_incidence) /
        (1 - cos max_incidence)`` at its incidence i), then to the one listed first. Fewer
        than ``n`` when fewer candidates are reachable; a gain of 0 when a candidate sees no
        gap.

    Notes
    -----
    Each gap's hidden contour is probed at five points (:func:`~crossview.planning.probes.gap_probes`:
    inside a concavity's mouth, or along the curve a far side's ends point along). A probe
    counts for a candidate when it lies in the candidate's field and range, faces it within
    ``max_incidence``, and the line of sight meets neither the model's open mesh (one batch of
    Embree rays) nor the skin any view measured (:mod:`crossview.planning.occlusion`); it
    counts for the share of its gap's hidden contour it stands for (a mouth's wall probes for
    its walls, its floor probes for its floor). The true scene is never consulted.

    Examples
    --------
    >>> import crossview as cv
    >>> scene = cv.load_scene("examples/seed.toml")
    >>> model = cv.CrossSectionModel(cv.parse_planes("z:10:50:10"))
    >>> _ = model.update(scene.scan()[0])
    >>> template = scene.sensors[0]
    >>> ring = cv.ring_candidates([0, 0, 30], 300.0, 8, template, elevation=20)
    >>> best = cv.plan_views(model, ring)[0]
    >>> best.gain > 0, best.sensor.name != "ring-0"
    (True, True)
    """
    cands = list(candidates)
    if not cands:
        raise InputError("candidates: none given")
    for s in cands:
        if not isinstance(s, Sensor):
            raise InputError(f"candidates: expected Sensor values, got {type(s).__name__}")
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise InputError(f"n: expected a positive whole number, got {n!r}")
    if max_incidence is None:
        incidence = np.array([float(s.device.max_incidence) for s in cands])
    elif isinstance(max_incidence, (int, float)) and 0 < max_incidence < 90:
        incidence = np.full(len(cands), float(max_incidence))
    else:
        raise InputError(f"max_incidence: must lie strictly between 0 and 90 degrees, got {max_incidence!r}")
    lo, hi = (np.asarray(b, float) for b in model.bounds) if model.num_points else (np.zeros(3), np.zeros(3))
    if standoff is None:
        standoff = 0.1 * float(np.max(hi - lo)) if model.num_points else 0.0
    pos = np.array([s.pose.translation for s in cands], float)
    reach = np.ones(len(cands), bool)
    if model.num_points and standoff > 0:
        outside = np.maximum(np.maximum(lo - pos, pos - hi), 0.0)
        reach &= np.linalg.norm(outside, axis=1) >= standoff
    if floor is not None:
        reach &= pos[:, 2] >= float(floor)
    probes, owner, outward, lengths, skip, weights = gap_probes(model)
    seen = np.zeros((len(cands), len(probes)), bool)
    if len(probes):
        mesh = _occluder(model)
        pad = 0.05 * float(np.max(hi - lo))
        reachable = [s for s, r in zip(cands, reach) if r]
        cos_max = np.cos(np.radians(incidence[reach]))
        seen[reach] = _visible(reachable, probes, outward, mesh, cos_max, model.free_space, skip, lo - pad, hi + pad)
        if not seen.any() and model.free_space:
            # the measured skin hides every probe from every candidate: rather than stop, plan
            # as if it hid none (the skin test is a bound; a gap left is worth a try)
            seen[reach] = _visible(reachable, probes, outward, mesh, cos_max)
    # a gap's share: the part of its hidden contour its seen probes stand for; gain = length x share
    G = len(lengths)
    share = np.zeros((len(cands), G))
    for g in range(G):
        mine = owner == g
        share[:, g] = seen[:, mine] @ weights[mine] if np.any(mine) else 0.0
    left = np.ones(G)  # what remains unseen of each gap, as views are picked
    out, used = [], np.zeros(len(cands), bool)
    for rank in range(min(n, int(reach.sum()))):
        gain = (share * (left * lengths)[None, :]).sum(axis=1)
        gain[~reach | used] = -1.0
        best = float(gain.max())
        tied = np.flatnonzero(gain >= best - 1e-9 * max(1.0, best))
        i = int(tied[0])
        if len(tied) > 1 and best > 0:
            # ties (every candidate that sees all of a far side's probes, say) go to the one
            # that faces what it sees most squarely, then to the one listed first
            square = _squareness([cands[j] for j in tied], probes, outward, incidence[tied], seen[tied])
            i = int(tied[np.argmax(square @ (weights * (left * lengths)[owner]))])
        used[i] = True
        out.append(PlannedView(cands[i], float(max(gain[i], 0.0)), int((share[i] > 0).sum()), rank))
        left *= 1.0 - share[i]
    return out


def _squareness(sensors, probes, normals, incidence, seen) -> np.ndarray:
    """(S, P) float in [0, 1]: how squarely each sensor faces each probe it sees, 1 head on and
    0 at its ``max_incidence`` (degrees, (S,)); 0 for the probes it does not see."""
    cos = np.array([_sight(s, probes, normals)[4] for s in sensors]).reshape(len(sensors), len(probes))
    cm = np.cos(np.radians(np.asarray(incidence, float)))[:, None]
    return np.where(seen, np.clip((cos - cm) / (1.0 - cm), 0.0, 1.0), 0.0)


def _occluder(model):
    """The model's mesh for the lines of sight (open while the model is incomplete), or None
    where the family is not parallel or a cap does not triangulate (then the measured skin
    alone blocks them)."""
    if not hasattr(model.planes, "heights"):
        return None
    try:
        return model.to_mesh(open=not model.complete)
    except GeometryError as exc:
        warnings.warn(f"plan_views: the model's mesh is not used for occlusion ({exc})", stacklevel=3)
        return None


def _sight(sensor, probes, normals) -> tuple:
    """From one sensor to each probe: (centre (3,), offsets (P, 3), distances (P,), unit
    directions (P, 3), and the cosine at which each probe's surface faces the sensor (P,))."""
    c = np.asarray(sensor.pose.translation, float)
    d = probes - c
    dist = np.linalg.norm(d, axis=1)
    u = d / dist[:, None]
    return c, d, dist, u, -np.einsum("ij,ij->i", u, normals)


def _visible(sensors, probes, normals, mesh, cos_max, maps=(), skip=None, box_lo=None, box_hi=None) -> np.ndarray:
    """(S, P) bool: probe p seen by sensor s (field, range, facing within ``cos_max[s]``, nothing
    measured between: neither the model's mesh nor, within the box, the skin any view measured)."""
    out = np.zeros((len(sensors), len(probes)), bool)
    origins, dirs, where, far = [], [], [], []
    for i, s in enumerate(sensors):
        c, d, dist, u, facing = _sight(s, probes, normals)
        ok = facing >= cos_max[i]  # the probe's surface faces the sensor
        ok &= dist <= s.max_range
        ok &= _in_field(s.device, d @ np.asarray(s.pose.rotation, float))  # device frame: R^T (p - c)
        out[i] = ok
        idx = np.flatnonzero(ok)
        origins.append(np.repeat(c[None], len(idx), 0))
        dirs.append(u[idx])
        where.append(np.column_stack([np.full(len(idx), i), idx]))
        far.append(dist[idx])
    if maps and out.any():
        W0 = np.vstack(where)
        P_ = probes[W0[:, 1]]
        C_ = np.vstack(origins)
        hit = blocked_by_skin(P_, C_, maps, skip[W0[:, 1]], box_lo, box_hi)
        out[W0[hit, 0], W0[hit, 1]] = False
        keep = ~hit
        origins, dirs, where, far = [C_[keep]], [np.vstack(dirs)[keep]], [W0[keep]], [np.concatenate(far)[keep]]
    if mesh is None or not len(mesh.faces) or not out.any():
        return out
    from trimesh.ray.ray_pyembree import RayMeshIntersector

    O, D, W, F = np.vstack(origins), np.vstack(dirs), np.vstack(where), np.concatenate(far)
    hits, rays = RayMeshIntersector(mesh).intersects_location(O, D, multiple_hits=False)[:2]
    if len(rays):  # (one batch of Embree rays for every candidate)
        blocked = np.linalg.norm(hits - O[rays], axis=1) < F[rays] * 0.995
        r = rays[blocked]
        out[W[r, 0], W[r, 1]] = False
    return out
