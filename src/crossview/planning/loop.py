"""The on-line loop in simulation: scan, update, plan the next view, until complete."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .candidates import aimed_sensor, sphere_candidates
from .plan import plan_views

__all__ = ["AutoStep", "auto_model"]


@dataclass(frozen=True)
class AutoStep:
    """One view of the loop: the sensor used, the gain the plan expected of it (None for the
    first), and the model's completeness and closed planes after it."""

    sensor: object
    expected: float | None
    completeness: float
    closed_planes: int


def template_target(scene):
    """(template sensor, look_at point, stand-off): the scene's first sensor, the point on its
    boresight nearest the scene's centre, and its distance from there."""
    if not scene.sensors:
        raise InputError("scene: auto needs a [[sensor]] as the template (type, resolution, field, distance)")
    s = scene.sensors[0]
    lo, hi = scene.solid.bounds
    centre = 0.5 * (np.asarray(lo) + np.asarray(hi))
    p, b = np.asarray(s.pose.translation, float), np.asarray(s.pose.rotation, float)[:, 2]
    d = float(np.dot(centre - p, b))
    if not d > 0:
        raise InputError(f"sensor {s.name!r}: the scene lies behind it; auto aims the template at the scene")
    return s, p + d * b, d


def auto_model(scene, add, max_views: int, count: int = 200, elevation=(-90.0, 90.0), floor=None,
               progress=None) -> list[AutoStep]:
    """Model ``scene`` view by view, each next view the one :func:`plan_views` ranks first.

    Parameters
    ----------
    scene : Scene
        Its first sensor is the template: type, resolution, field of view, and its distance to
        the point it looks at; the candidates lie on the sphere of that radius around it (the
        band ``elevation``, ``count`` of them over the whole sphere), the first view at the
        template's own position.
    add : callable(RangeImage) -> CrossSectionModel
        Fuses a view and returns the model after it (``ModelDatabase.add`` then ``.model``,
        or a :class:`CrossSectionModel`'s update).
    max_views : int
    floor : float, optional
        Candidates below this height are unreachable.
    progress : callable(AutoStep), optional

    Returns
    -------
    list of AutoStep
        Stops when the model is complete, after ``max_views``, or when no candidate is
        expected to close anything more.
    """
    if not (isinstance(max_views, (int, np.integer)) and max_views >= 1):
        raise InputError(f"--max-views: expected a positive whole number, got {max_views!r}")
    template, target, radius = template_target(scene)
    cands = sphere_candidates(target, radius, count, template, elevation)
    steps, sensor, expected = [], aimed_sensor(template, template.pose.translation, target, "view-1"), None
    while True:
        model = add(scene.scan_sensor(sensor))
        step = AutoStep(sensor, expected, model.completeness, model.closed_planes)
        steps.append(step)
        if progress is not None:
            progress(step)
        if model.complete or len(steps) >= max_views or not cands:
            return steps
        (best,) = plan_views(model, cands, n=1, floor=floor)
        if best.gain <= 0:
            return steps
        cands = [c for c in cands if c is not best.sensor]
        s = best.sensor
        sensor = type(s)(f"view-{len(steps) + 1}", s.device, s.pose, s.max_range, s.noise)
        expected = best.gain
