"""Cutting tools of a 3-axis mill: flat, ball and bull (corner-radius) end mills."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = ["Tool", "parse_tool", "TOOL_KINDS"]

TOOL_KINDS = ("flat", "ball", "bull")


@dataclass(frozen=True)
class Tool:
    """An end mill.

    Parameters
    ----------
    kind : {"flat", "ball", "bull"}
    diameter : float, units
    corner : float, units
        The corner radius: 0 for a flat mill, diameter / 2 for a ball, between for a bull.
    flute_length : float, units
        The cutting length; no cut may be deeper (default 3 diameters).

    Notes
    -----
    Positions are the tool's tip (its lowest point) on its axis; :meth:`radius_at` gives the
    tool's radius at a height above the tip.
    """

    kind: str
    diameter: float
    corner: float = 0.0
    flute_length: float | None = None

    def __post_init__(self):
        if self.kind not in TOOL_KINDS:
            raise InputError(f"tool: {self.kind!r} is not one of {', '.join(TOOL_KINDS)}")
        if not (isinstance(self.diameter, (int, float)) and math.isfinite(self.diameter) and self.diameter > 0):
            raise InputError(f"tool diameter: must be a positive number, got {self.diameter!r}")
        r = self.diameter / 2
        corner = {"flat": 0.0, "ball": r}.get(self.kind, self.corner)
        if self.kind == "bull" and not (0 < corner < r):
            raise InputError(f"tool corner radius: a bull mill's must lie between 0 and {r:g}, got {self.corner!r}")
        object.__setattr__(self, "corner", float(corner))
        fl = 3 * self.diameter if self.flute_length is None else self.flute_length
        if not (isinstance(fl, (int, float)) and fl > 0):
            raise InputError(f"tool flute_length: must be a positive number, got {fl!r}")
        object.__setattr__(self, "flute_length", float(fl))

    @property
    def radius(self) -> float:
        return self.diameter / 2

    def radius_at(self, h):
        """The tool's radius at height ``h`` above its tip (NaN below the tip)."""
        h = np.asarray(h, float)
        R, rc = self.radius, self.corner
        with np.errstate(invalid="ignore"):
            corner = (R - rc) + np.sqrt(np.clip(rc * rc - (rc - h) ** 2, 0, None))
        return np.where(h < 0, np.nan, np.where(h >= rc, R, corner))

    def label(self) -> str:
        return f"{self.kind} {self.diameter:g}" + (f" r{self.corner:g}" if self.kind == "bull" else "")


def parse_tool(spec: str) -> Tool:
    """``flat:D``, ``ball:D`` or ``bull:D:R`` (diameter D, corner radius R, model units)."""
    parts = str(spec).split(":")
    kind = parts[0]
    if kind not in TOOL_KINDS:
        raise InputError(f"--tool: {spec!r}: the kind must be one of {', '.join(TOOL_KINDS)} (e.g. flat:6, "
                         f"ball:6, bull:6:1)")
    want = 3 if kind == "bull" else 2
    if len(parts) != want:
        raise InputError(f"--tool: {spec!r}: expected {'bull:D:R' if kind == 'bull' else kind + ':D'}")
    try:
        nums = [float(x) for x in parts[1:]]
    except ValueError:
        raise InputError(f"--tool: {spec!r}: the sizes must be numbers") from None
    return Tool(kind, nums[0], nums[1] if kind == "bull" else 0.0)
