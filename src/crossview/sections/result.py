"""The curve sections of one view: its curve table, and per plane a list of Curve views of it."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .curves import Curve
from .table import CurveTable

__all__ = ["Sections"]


class Sections:
    """The curve sections of one range image on every plane of a family.

    ``sections[k]`` is plane k's list of :class:`Curve`; ``len(sections)`` is
    the number of planes; ``sections.table`` all the curves as one
    :class:`~crossview.sections.CurveTable`, in the order they were traced
    (the lists are views of it, each plane's curves in that order, made when
    first asked for).

    Parameters
    ----------
    planes : PlaneFamily
    curves : CurveTable, or one list of Curve per plane
    view, units : str

    Examples
    --------
    >>> import numpy as np, crossview as cv
    >>> view = cv.RangeImage.from_depth(np.full((16, 16), 100.0), 20, 20, 7.5, 7.5)  # a wall 100 units ahead
    >>> sections = cv.extract_sections(view, cv.parse_planes("y:-20:20:10"))
    >>> len(sections), [len(sections[k]) for k in range(len(sections))]  # a curve on each plane
    (5, [1, 1, 1, 1, 1])
    """

    def __init__(self, planes, curves, view: str = "", units: str = ""):
        self.planes = planes
        if isinstance(curves, CurveTable):
            table = curves
            if len(table) and (table.plane.min() < 0 or table.plane.max() >= len(planes)):
                raise InputError(f"sections: curves on plane {int(table.plane.max())}, the family has {len(planes)}")
        else:
            lists = [list(c) for c in curves]
            if len(lists) != len(planes):
                raise InputError("sections: one curve list per plane is needed")
            table = CurveTable.from_curves([c for cs in lists for c in cs])
            # a curve lies on the plane of its list (whatever its own ``plane`` says)
            table = CurveTable(table.offsets, np.repeat(np.arange(len(lists)), [len(cs) for cs in lists]),
                               table.closed, table.ends, table.points2d, table.points, table.columns)
        self.table = table
        self._lists: dict[int, list] = {}
        self.view = view
        self.units = units

    def __len__(self) -> int:
        return len(self.planes)

    def __getitem__(self, k) -> list[Curve]:
        k = range(len(self))[k]  # (negative indices; out of range raises IndexError)
        if k not in self._lists:
            self._lists[k] = [self.table.curve(int(c), self.view) for c in self.table.of_plane(k)]
        return self._lists[k]

    def __iter__(self):
        return (self[k] for k in range(len(self)))

    @property
    def curves(self) -> list[Curve]:
        """All curves, plane by plane."""
        return [c for k in range(len(self)) for c in self[k]]

    @property
    def num_points(self) -> int:
        return self.table.num_points

    def to_dict(self) -> dict:
        """JSON-ready: {"format": "crossview-sections", "version": 1, ...}."""
        return {
            "format": "crossview-sections",
            "version": 1,
            "units": self.units,
            "view": self.view,
            "family": self.planes.to_dict() if hasattr(self.planes, "to_dict") else None,
            "planes": [
                {"index": k, "origin": p.origin.tolist(), "normal": p.normal.tolist(), "u": p.u.tolist(),
                 "curves": [c.to_dict() for c in self[k]]}
                for k, p in enumerate(self.planes)
            ],
        }

    def __repr__(self):
        return f"<Sections of {self.view!r}: {len(self)} planes, {len(self.table)} curves, {self.num_points} points>"
