"""A curve section: the value type of one curve on one plane."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..geometry.polyline import signed_area
from .ends import END_REASONS

__all__ = ["Curve", "END_REASONS"]


@dataclass(frozen=True, eq=False)
class Curve:
    """One curve section on one plane.

    Attributes
    ----------
    points : (N, 3) float64, model units
        Modeling-frame points, ordered. Closed curves do not repeat their first point.
    points2d : (N, 2) float64, model units
        The same points in the plane's (u, v) coordinates.
    closed : bool
    end_reasons : tuple of str
        ``(start, end)`` for an open curve, each one of :data:`END_REASONS`;
        ``()`` for a closed curve.
    plane : int
        Index of the curve's plane in its family.
    pixels : (N, 2) float64
        Sub-pixel (row, col) of each point in the range image it came from.
    ranges : (N,) float64, model units
        Range from the sensor to each point (for weighting observations).
    view : str
        Name of the range image it came from.

    Notes
    -----
    Orientation: the object's material lies to the left of the direction of
    travel, seen from the plane's +normal. Closed outer boundaries are
    therefore counter-clockwise in (u, v), holes clockwise.

    Examples
    --------
    >>> import numpy as np, crossview as cv
    >>> view = cv.RangeImage.from_depth(np.full((16, 16), 100.0), 20, 20, 7.5, 7.5)  # a wall 100 units ahead
    >>> (curve,) = cv.extract_sections(view, cv.parse_planes("y:0:0:1"))[0]
    >>> curve.closed, curve.end_reasons, bool(np.allclose(curve.points[:, 2], 100.0))
    (False, ('border', 'border'), True)
    """

    points: np.ndarray
    points2d: np.ndarray
    closed: bool
    end_reasons: tuple
    plane: int
    pixels: np.ndarray
    ranges: np.ndarray
    view: str = ""

    def __post_init__(self):
        for name in ("points", "points2d", "pixels", "ranges"):
            a = np.asarray(getattr(self, name), dtype=np.float64)
            if a.flags.writeable:  # someone else's array: take a private copy, then freeze it
                a = a.copy()
                a.setflags(write=False)
            object.__setattr__(self, name, a)
        if self.closed and self.end_reasons:
            raise InputError("curve: a closed curve has no end reasons")
        if not self.closed and (len(self.end_reasons) != 2 or any(r not in END_REASONS for r in self.end_reasons)):
            raise InputError(f"curve end_reasons: expected two of {', '.join(END_REASONS)}, got {self.end_reasons!r}")

    def __len__(self) -> int:
        return len(self.points)

    @property
    def length(self) -> float:
        """Polyline length in the plane, model units (closing segment included when closed)."""
        p = self.points2d
        if len(p) < 2:
            return 0.0
        q = np.vstack([p, p[:1]]) if self.closed else p
        return float(np.linalg.norm(np.diff(q, axis=0), axis=1).sum())

    @property
    def signed_area(self) -> float:
        """Shoelace area in (u, v); positive for counter-clockwise. 0 for open curves."""
        if not self.closed or len(self.points2d) < 3:
            return 0.0
        return signed_area(self.points2d)

    def reversed(self) -> "Curve":
        return Curve(self.points[::-1], self.points2d[::-1], self.closed, tuple(reversed(self.end_reasons)),
                     self.plane, self.pixels[::-1], self.ranges[::-1], self.view)

    def to_dict(self) -> dict:
        d = {"closed": self.closed, "points": self.points.tolist()}
        if not self.closed:
            d["end_reasons"] = list(self.end_reasons)
        return d

    def __repr__(self):
        state = "closed" if self.closed else f"open {self.end_reasons[0]}..{self.end_reasons[1]}"
        return f"<Curve plane {self.plane}, {len(self)} points, {state}, length {self.length:.4g}>"
