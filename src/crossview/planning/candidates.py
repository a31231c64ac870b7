"""Candidate sensor positions for the next view: a sphere, a turntable ring, a list."""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..geometry import Pose, look_at_rotation
from ..sensors import Sensor

__all__ = ["sphere_candidates", "ring_candidates", "aimed_sensor"]


def aimed_sensor(template: Sensor, position, look_at, name: str) -> Sensor:
    """``template``'s device, range limit and noise at ``position``, its boresight on ``look_at``
    (up: +z, or +y where the boresight is vertical)."""
    p, t = np.asarray(position, float), np.asarray(look_at, float)
    d = t - p
    if not np.linalg.norm(d) > 0:
        raise InputError(f"{name}: the position is the look_at point")
    up = [0.0, 0.0, 1.0] if abs(d[2]) < 0.999 * np.linalg.norm(d) else [0.0, 1.0, 0.0]
    return Sensor(name, template.device, Pose(look_at_rotation(p, t, up), p), template.max_range, template.noise)


def _check(center, radius, count, template):
    c = np.asarray(center, float).reshape(-1)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise InputError(f"centre: expected 3 finite numbers, got {center!r}")
    if not (math.isfinite(radius) and radius > 0):
        raise InputError(f"radius: must be positive, got {radius!r}")
    if not (isinstance(count, (int, np.integer)) and count >= 1):
        raise InputError(f"count: expected a positive whole number, got {count!r}")
    if not isinstance(template, Sensor):
        raise InputError(f"template: expected a Sensor (its device, range limit and noise), got {type(template).__name__}")
    return c


def sphere_candidates(center, radius: float, count: int, template: Sensor, elevation=(-90.0, 90.0)) -> list[Sensor]:
    """``count`` positions spread evenly over the sphere (or the band of it between two
    elevations) around ``center``, each looking at it.

    Parameters
    ----------
    center : (3,) float, model units
    radius : float, model units
        Distance of every candidate from ``center`` (the template's stand-off, typically).
    count : int
        Candidates over the whole sphere; a band keeps those that fall in it (Fibonacci
        lattice: every candidate has about the same share of the sphere).
    template : Sensor
        Device, range limit and noise of the candidates.
    elevation : (2,) float, degrees, optional
        Band above the xy plane through ``center`` (-90 .. 90; a hemisphere: (0, 90)).

    Returns
    -------
    list of Sensor
        Named ``sphere-0``, ``sphere-1``, ... in lattice order.

    Examples
    --------
    >>> import crossview as cv
    >>> eye = cv.Sensor("t", cv.SphericalDevice(32, 32, (-10, 10), (-10, 10)), cv.Pose.identity())
    >>> top = cv.sphere_candidates([0, 0, 0], 200.0, 100, eye, elevation=(0, 90))
    >>> 40 <= len(top) <= 60, all(s.pose.translation[2] >= 0 for s in top)
    (True, True)
    """
    c = _check(center, radius, count, template)
    lo, hi = (float(e) for e in elevation)
    if not -90.0 <= lo <= hi <= 90.0:
        raise InputError(f"elevation: expected [low, high] degrees within -90..90, got {list(elevation)!r}")
    i = np.arange(count) + 0.5
    z = 1.0 - 2.0 * i / count
    phi = i * math.pi * (3.0 - math.sqrt(5.0))
    r = np.sqrt(1.0 - z * z)
    dirs = np.column_stack([r * np.cos(phi), r * np.sin(phi), z])
    el = np.degrees(np.arcsin(np.clip(z, -1, 1)))
    keep = np.flatnonzero((el >= lo - 1e-9) & (el <= hi + 1e-9))
    return [aimed_sensor(template, c + radius * dirs[k], c, f"sphere-{k}") for k in keep]


def ring_candidates(center, radius: float, count: int, template: Sensor, elevation: float = 0.0,
                    phase: float = 0.0) -> list[Sensor]:
    """A turntable's ring: ``count`` positions evenly around the z axis through ``center``, at
    ``elevation`` degrees above its xy plane, the first at azimuth ``phase`` degrees from +x.

    Examples
    --------
    >>> import crossview as cv
    >>> eye = cv.Sensor("t", cv.SphericalDevice(32, 32, (-10, 10), (-10, 10)), cv.Pose.identity())
    >>> ring = cv.ring_candidates([0, 0, 0], 100.0, 4, eye)
    >>> [s.pose.translation.round(6).tolist()[:2] for s in ring][:2]
    [[100.0, 0.0], [0.0, 100.0]]
    """
    c = _check(center, radius, count, template)
    e = math.radians(float(elevation))
    if not -math.pi / 2 <= e <= math.pi / 2:
        raise InputError(f"elevation: expected degrees within -90..90, got {elevation!r}")
    out = []
    for k in range(count):
        a = math.radians(float(phase) + 360.0 * k / count)
        p = c + radius * np.array([math.cos(a) * math.cos(e), math.sin(a) * math.cos(e), math.sin(e)])
        out.append(aimed_sensor(template, p, c, f"ring-{k}"))
    return out
