"""Candidates TOML files (``crossview plan --candidates``): kind, centre, radius, count, elevation, sensor."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import SceneError
from .candidates import aimed_sensor, ring_candidates, sphere_candidates

__all__ = ["candidates_from_file", "KINDS"]

KINDS = ("sphere", "ring", "list")
_KEYS = {"kind", "centre", "radius", "count", "elevation", "phase", "floor", "standoff", "sensor", "view"}


def candidates_from_file(path) -> tuple[list, dict]:
    """(candidates, options) from a candidates file.

    The file: ``kind`` (``sphere``, ``ring`` or ``list``); for a sphere ``centre``, ``radius``,
    ``count`` and optionally ``elevation = [low, high]`` (degrees); for a ring ``centre``,
    ``radius``, ``count``, ``elevation`` (degrees) and ``phase``; for a list, ``[[view]]``
    tables with ``position`` and ``look_at``. A ``[sensor]`` table is the template, as a scene
    file writes a sensor (``type``, ``rows``, ``cols`` and the field; no position needed).
    ``floor`` and ``standoff`` (optional) are passed to :func:`plan_views` as options.
    """
    from .._files import read_toml
    from ..scene import parse_sensor

    data = read_toml(path, "candidates file", SceneError)
    p = Path(path)
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise SceneError(f"{p}: {unknown[0]}: unknown key (allowed: {', '.join(sorted(_KEYS))})")
    kind = data.get("kind")
    if kind not in KINDS:
        raise SceneError(f"{p}: kind: expected one of {', '.join(KINDS)}, got {kind!r}")
    raw = data.get("sensor")
    if not isinstance(raw, dict):
        raise SceneError(f"{p}: sensor: expected a [sensor] table (the candidates' template)")
    raw = {"name": "template", "position": [0.0, 0.0, 0.0], "look_at": [0.0, 1.0, 0.0], **raw}
    template = parse_sensor(raw, f"{p}: sensor")

    def need(key):
        if key not in data:
            raise SceneError(f"{p}: {key}: missing (a {kind} needs it)")
        return data[key]

    if kind == "sphere":
        cands = sphere_candidates(need("centre"), float(need("radius")), int(need("count")), template,
                                  tuple(data.get("elevation", (-90.0, 90.0))))
    elif kind == "ring":
        cands = ring_candidates(need("centre"), float(need("radius")), int(need("count")), template,
                                float(data.get("elevation", 0.0)), float(data.get("phase", 0.0)))
    else:
        views = need("view")
        if not isinstance(views, list) or not views:
            raise SceneError(f"{p}: view: expected [[view]] tables with position and look_at")
        cands = []
        for k, v in enumerate(views):
            if not isinstance(v, dict) or "position" not in v or "look_at" not in v:
                raise SceneError(f"{p}: view[{k}]: expected position and look_at")
            cands.append(aimed_sensor(template, np.asarray(v["position"], float), np.asarray(v["look_at"], float),
                                      str(v.get("name", f"view-{k}"))))
    options = {k: float(data[k]) for k in ("floor", "standoff") if k in data}
    return cands, options
