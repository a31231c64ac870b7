"""Plane-family specs for the command line: ``AXIS:START:STOP:STEP`` or a TOML file.

A TOML family file has a ``family`` key and that family's parameters::

    family = "parallel"          # normal, origin; heights or start/stop/step
    normal = [0, 0, 1]
    start = 0.25
    stop = 59.75
    step = 0.5

    family = "radial"            # axis_point, axis; angles (degrees) or count; reference
    axis_point = [0, 0, 0]
    axis = [0, 0, 1]
    count = 36

    family = "guide"             # points (or file, a CSV of x,y,z rows); step; radius; spline
    points = [[0, 0, 0], [100, 0, 0], [150, 50, 0]]
    step = 5.0
    radius = 40.0
    spline = true

See docs/sections.md.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from .._files import read_toml
from ..errors import FileFormatError, InputError
from ..limits import MAX_PLANES
from .planes import GuidePlanes, ParallelPlanes, RadialPlanes, check_plane_count

__all__ = ["parse_planes", "AXES", "FAMILIES"]

AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
FAMILIES = ("parallel", "radial", "guide")
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_AXIS_SPEC = re.compile(rf"^([xyzXYZ]):({_NUMBER}):({_NUMBER}):({_NUMBER})$")


def parse_planes(spec, max_planes: int | None = MAX_PLANES):
    """A plane family from ``AXIS:START:STOP:STEP`` (AXIS one of x, y, z) or a TOML file path
    (a str or a path object).

    STOP is included when it falls on the step (to 1e-9 of a step). A family of more than
    ``max_planes`` planes (default :data:`crossview.limits.MAX_PLANES`; None: any number) is
    refused before any plane is made.

    Examples
    --------
    >>> import crossview as cv
    >>> planes = cv.parse_planes("z:0.25:59.75:0.5")  # AXIS:START:STOP:STEP, STOP included
    >>> len(planes), float(planes.heights[60])
    (120, 30.25)
    """
    if isinstance(spec, os.PathLike):
        spec = os.fspath(spec)
    if not isinstance(spec, str) or not spec:
        raise InputError(f"planes: expected AXIS:START:STOP:STEP or a TOML file, got {spec!r}")
    m = _AXIS_SPEC.match(spec.strip())
    if m:
        axis, start, stop, step = m.group(1).lower(), *map(float, m.groups()[1:])
        try:
            return ParallelPlanes.from_range(AXES[axis], start, stop, step, max_planes=max_planes)
        except InputError as exc:
            raise InputError(f"planes {spec!r}: {exc}") from None
    p = Path(spec)
    if ":" in spec and not p.exists():
        raise InputError(f"planes {spec!r}: expected AXIS:START:STOP:STEP with AXIS one of x, y, z and three numbers")
    if not p.is_file():
        raise FileFormatError(f"{p}: plane family file not found (or give AXIS:START:STOP:STEP)")
    data = read_toml(p, "plane family file")
    try:
        return family_from_dict(data, base_dir=p.parent, max_planes=max_planes)
    except InputError as exc:
        raise InputError(f"{p}: {exc}") from None


def family_from_dict(data: dict, base_dir: Path = Path("."), max_planes: int | None = MAX_PLANES):
    """A plane family from a table (the TOML file's contents, or ``family.to_dict()``);
    ``max_planes`` as in :func:`parse_planes`."""
    if not isinstance(data, dict):
        raise InputError(f"planes: expected a table, got {type(data).__name__}")
    data = dict(data)
    kind = data.pop("family", None)
    if kind not in FAMILIES:
        raise InputError(f"family: {kind!r} is not one of {', '.join(FAMILIES)}")
    allowed = {
        "parallel": {"normal", "origin", "heights", "start", "stop", "step"},
        "radial": {"axis_point", "axis", "angles", "count", "reference"},
        "guide": {"points", "file", "step", "radius", "spline", "start"},
    }[kind]
    for key in data:
        if key not in allowed:
            raise InputError(f"{key}: unknown key for a {kind} family (allowed: {', '.join(sorted(allowed))})")
    if kind == "parallel":
        if "normal" not in data:
            raise InputError("normal: missing")
        origin = data.get("origin", [0.0, 0.0, 0.0])
        if "heights" in data:
            if any(k in data for k in ("start", "stop", "step")):
                raise InputError("heights: give either heights or start/stop/step, not both")
            h = data["heights"]
            if isinstance(h, (list, tuple)):
                check_plane_count(len(h), max_planes, "heights")
            return ParallelPlanes(data["normal"], h, origin)
        for k in ("start", "stop", "step"):
            if k not in data:
                raise InputError(f"{k}: missing (or give heights)")
        return ParallelPlanes.from_range(data["normal"], data["start"], data["stop"], data["step"], origin,
                                         max_planes=max_planes)
    if kind == "radial":
        for k in ("axis_point", "axis"):
            if k not in data:
                raise InputError(f"{k}: missing")
        if ("angles" in data) == ("count" in data):
            raise InputError("angles: give either angles (degrees) or count")
        if "count" in data:
            return RadialPlanes.evenly(data["axis_point"], data["axis"], data["count"], data.get("reference"),
                                       max_planes=max_planes)
        if isinstance(data["angles"], (list, tuple)):
            check_plane_count(len(data["angles"]), max_planes, "angles")
        return RadialPlanes(data["axis_point"], data["axis"], data["angles"], data.get("reference"))
    if ("points" in data) == ("file" in data):
        raise InputError("points: give either points or file (a CSV of x, y, z rows)")
    for k in ("step", "radius"):
        if k not in data:
            raise InputError(f"{k}: missing")
    points = data.get("points")
    if "file" in data:
        path = base_dir / data["file"]
        try:
            points = np.loadtxt(path, delimiter=",", ndmin=2)
        except (OSError, ValueError) as exc:
            raise FileFormatError(f"{path}: cannot read guide points ({exc})") from None
    spline = data.get("spline", False)
    if not isinstance(spline, bool):
        raise InputError(f"spline: expected true or false, got {spline!r}")
    start = data.get("start", 0.0)
    if isinstance(start, bool) or not isinstance(start, (int, float)) or not math.isfinite(start) or start < 0:
        raise InputError(f"start: must be a non-negative number, got {start!r}")
    return GuidePlanes(points, data["step"], data["radius"], spline, float(start), max_planes=max_planes)
