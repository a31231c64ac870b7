"""The curve table: many curves on a plane family as one coordinate array plus offsets."""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, InputError
from .curves import Curve
from .ends import EndReason

__all__ = ["CurveTable"]

FORMAT = "crossview-curve-table"


def _frozen(a, dtype=None, shape_tail=None, name="array"):
    """``a`` read-only: as it is when it already is (the table's makers freeze what they hand
    over), else a frozen copy of its own (a caller's writable array stays the caller's)."""
    b = np.asarray(a, dtype=dtype) if dtype is not None else np.asarray(a)
    base = getattr(b.base, "flags", None)
    if b.flags.writeable or (base is not None and base.writeable):
        b = b.copy()
    if shape_tail is not None and b.shape[1:] != shape_tail:
        raise InputError(f"curve table {name}: expected shape (n, {', '.join(map(str, shape_tail))}), got {b.shape}")
    b.setflags(write=False)
    return b


def _mine(a: np.ndarray) -> np.ndarray:
    """A fresh array nobody else holds, frozen (so the table need not copy it again)."""
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class CurveTable:
    """Curves on the planes of a family, all in one table (shapely 2's ragged arrays, trimesh's
    paths): the points of curve c are rows ``offsets[c]:offsets[c + 1]`` of every per-point array.

    Attributes
    ----------
    offsets : (C + 1,) int64
        ``offsets[0] == 0``, ``offsets[-1] == N``; nondecreasing.
    plane : (C,) int32
        Each curve's plane index in its family.
    closed : (C,) bool
        Closed curves do not repeat their first point.
    ends : (C, 2) int8
        :class:`~crossview.sections.EndReason` codes of each curve's start and end
        (``NONE`` for a closed curve).
    points2d : (N, 2) float, model units
        The plane's (u, v) coordinates of every point.
    points : (N, 3) float64, model units, or None
        The same points in the modeling frame.
    columns : dict of str -> (N, ...) arrays
        Further per-point values (the extraction's ``pixels`` (N, 2) and ``ranges`` (N,),
        the model's ``weight``, ``footprint`` and ``sigma``), each with a row per point.

    Notes
    -----
    A value: every array is read-only. The curves keep the material on their left seen from
    their plane's +normal (docs/sections.md). :meth:`curve` and ``Sections[k]`` give the same
    curves as :class:`~crossview.sections.Curve` objects viewing these arrays.
    """

    offsets: np.ndarray
    plane: np.ndarray
    closed: np.ndarray
    ends: np.ndarray
    points2d: np.ndarray
    points: np.ndarray | None = None
    columns: dict = field(default_factory=dict)

    def __post_init__(self):
        off = _frozen(self.offsets, np.int64, name="offsets")
        C = len(off) - 1
        if C < 0 or off[0] != 0 or np.any(np.diff(off) < 0):
            raise InputError("curve table offsets: must start at 0 and never decrease")
        q = np.asarray(self.points2d)
        if q.dtype.kind != "f":
            q = q.astype(np.float64)
        q = _frozen(q, shape_tail=(2,), name="points2d") if len(q) else _frozen(np.zeros((0, 2)))
        N = int(off[-1])
        if len(q) != N:
            raise InputError(f"curve table: offsets end at {N}, points2d has {len(q)} rows")
        plane = _frozen(self.plane, np.int32, name="plane")
        closed = _frozen(self.closed, bool, name="closed")
        ends = _frozen(np.asarray(self.ends, np.int8).reshape(-1, 2), name="ends")
        if not (len(plane) == len(closed) == len(ends) == C):
            raise InputError(f"curve table: {C} curves by offsets, plane/closed/ends have "
                             f"{len(plane)}/{len(closed)}/{len(ends)}")
        if ends.size and (ends.min() < 0 or ends.max() > max(EndReason)):
            raise InputError(f"curve table ends: codes must be EndReason values 0..{int(max(EndReason))}")
        P = None
        if self.points is not None:
            P = _frozen(self.points, np.float64, shape_tail=(3,), name="points") if N else _frozen(np.zeros((0, 3)))
            if len(P) != N:
                raise InputError(f"curve table: points has {len(P)} rows, points2d {N}")
        cols = {}
        for k, v in dict(self.columns).items():
            a = _frozen(v, name=f"column {k!r}")
            if len(a) != N:
                raise InputError(f"curve table column {k!r}: {len(a)} rows, the table has {N} points")
            cols[str(k)] = a
        for k, v in (("offsets", off), ("plane", plane), ("closed", closed), ("ends", ends), ("points2d", q),
                     ("points", P), ("columns", cols)):
            object.__setattr__(self, k, v)

    # -- sizes ------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.offsets) - 1

    @property
    def num_points(self) -> int:
        return int(self.offsets[-1])

    @property
    def sizes(self) -> np.ndarray:
        """(C,) int64 points per curve."""
        return np.diff(self.offsets)

    # -- making tables ----------------------------------------------------------
    @classmethod
    def empty(cls, with_points: bool = True) -> "CurveTable":
        return cls(np.zeros(1, np.int64), np.zeros(0, np.int32), np.zeros(0, bool), np.zeros((0, 2), np.int8),
                   np.zeros((0, 2)), np.zeros((0, 3)) if with_points else None)

    @classmethod
    def from_curves(cls, curves) -> "CurveTable":
        """A table of :class:`~crossview.sections.Curve` objects, in their order."""
        curves = list(curves)
        if not curves:
            return cls.empty()
        sizes = [len(c) for c in curves]
        cols = {"pixels": np.concatenate([c.pixels for c in curves]), "ranges": np.concatenate([c.ranges for c in curves])}
        return cls(np.concatenate([[0], np.cumsum(sizes)]), [c.plane for c in curves], [c.closed for c in curves],
                   [[int(EndReason.of(e)) for e in (c.end_reasons or ("", ""))] for c in curves],
                   np.concatenate([c.points2d for c in curves]), np.concatenate([c.points for c in curves]), cols)

    def take(self, index) -> "CurveTable":
        """The curves ``index`` (an int array or a bool mask over curves), in that order."""
        idx = np.arange(len(self))[index] if np.asarray(index).dtype == bool else np.asarray(index, np.int64)
        sizes = self.sizes[idx]
        rows = (np.repeat(self.offsets[idx] - np.concatenate([[0], np.cumsum(sizes)[:-1]]), sizes)
                + np.arange(int(sizes.sum()))) if len(idx) else np.zeros(0, np.int64)
        return CurveTable(np.concatenate([[0], np.cumsum(sizes)]), self.plane[idx], self.closed[idx], self.ends[idx],
                          _mine(self.points2d[rows]), None if self.points is None else _mine(self.points[rows]),
                          {k: _mine(v[rows]) for k, v in self.columns.items()})

    @staticmethod
    def concat(tables) -> "CurveTable":
        """One table of several (each one's curves after the one before's; the same columns)."""
        tables = list(tables)
        if not tables:
            return CurveTable.empty()
        base = np.cumsum([0] + [t.num_points for t in tables[:-1]])
        with_points = all(t.points is not None for t in tables)
        keys = set.intersection(*(set(t.columns) for t in tables))
        return CurveTable(np.concatenate([[0]] + [t.offsets[1:] + b for t, b in zip(tables, base)]),
                          np.concatenate([t.plane for t in tables]), np.concatenate([t.closed for t in tables]),
                          np.concatenate([t.ends for t in tables]), np.concatenate([t.points2d for t in tables]),
                          np.concatenate([t.points for t in tables]) if with_points else None,
                          {k: np.concatenate([t.columns[k] for t in tables]) for k in sorted(keys)})

    # -- reading ------------------------------------------------------------------
    def end_labels(self, c: int) -> tuple:
        """Curve c's end reasons as labels, () for a closed curve."""
        if self.closed[c]:
            return ()
        a, b = self.ends[c].tolist()
        return EndReason.label_of(a), EndReason.label_of(b)

    def of_plane(self, k: int) -> np.ndarray:
        """Indices of the curves on plane k, in table order."""
        return np.flatnonzero(self.plane == k)

    def curve(self, c: int, view: str = ""):
        """Curve c as a :class:`~crossview.sections.Curve` (viewing the table's arrays)."""
        sl = slice(int(self.offsets[c]), int(self.offsets[c + 1]))
        n = sl.stop - sl.start
        pix = self.columns.get("pixels")
        rng = self.columns.get("ranges")
        return Curve(self.points[sl] if self.points is not None else np.full((n, 3), np.nan), self.points2d[sl],
                     bool(self.closed[c]), self.end_labels(c), int(self.plane[c]),
                     pix[sl] if pix is not None else np.full((n, 2), np.nan),
                     rng[sl] if rng is not None else np.full(n, np.nan), view)

    def to_shapely(self, plane: int | None = None):
        """The curves (of one plane, or all) as shapely geometries in plane coordinates: open
        curves LineStrings, closed ones LinearRings (which repeat their first point).

        The open curves' ``points2d`` and ``offsets`` are shapely 2's ragged array of
        LineStrings as they are (``shapely.from_ragged_array(LINESTRING, points2d, (offsets,))``);
        shapely has no ragged form of rings, so both kinds are made by one vectorised call each.
        """
        import shapely

        t = self if plane is None else self.take(self.of_plane(plane))
        out = np.empty(len(t), dtype=object)
        for is_closed, make in ((False, shapely.linestrings), (True, shapely.linearrings)):
            sel = np.flatnonzero(t.closed == is_closed)
            if len(sel):
                part = t.take(sel)
                out[sel] = make(part.points2d.astype(np.float64), indices=np.repeat(np.arange(len(sel)), part.sizes))
        return out

    @classmethod
    def from_shapely(cls, geometries, plane, ends=EndReason.MISSING) -> "CurveTable":
        """A table of 2-D curves given as shapely LineStrings and LinearRings (the inverse of
        :meth:`to_shapely`; rings become closed curves).

        Parameters
        ----------
        geometries : sequence of shapely LineString or LinearRing, plane (u, v), model units
        plane : int or (C,) int
            The plane index of every curve, or of each.
        ends : EndReason, optional
            The end reason given to both ends of the open curves (a drawn curve does not know
            why it stops); closed curves get ``NONE``.

        Returns
        -------
        CurveTable
            Without 3-D points (only the family knows where its planes are).
        """
        import shapely

        g = np.asarray(list(geometries), dtype=object)
        if len(g) == 0:
            return cls.empty(with_points=False)
        kinds = shapely.get_type_id(g)
        ok = (kinds == shapely.GeometryType.LINESTRING) | (kinds == shapely.GeometryType.LINEARRING)
        if not ok.all():
            i = int(np.flatnonzero(~ok)[0])
            raise InputError(f"curve table from shapely: geometry {i} is a {getattr(g[i], 'geom_type', type(g[i]).__name__)}"
                             " (valid: LineString, LinearRing)")
        closed = kinds == shapely.GeometryType.LINEARRING
        coords = shapely.get_coordinates(g)
        sizes = shapely.get_num_coordinates(g).astype(np.int64)
        keep = np.ones(len(coords), bool)
        keep[np.cumsum(sizes)[closed] - 1] = False  # a ring's repeated first point
        off = np.concatenate([[0], np.cumsum(sizes - closed)])
        plane = np.broadcast_to(np.asarray(plane, np.int32), (len(g),))
        code = np.where(closed, EndReason.NONE, EndReason(ends)).astype(np.int8)
        return cls(off, plane, closed, np.stack([code, code], axis=1), coords[keep])

    # -- files -----------------------------------------------------------------
    def to_arrays(self) -> dict:
        """Plain arrays (an .npz's contents): offsets, plane, closed, ends, points2d, points (when
        known) and ``col_<name>`` for each column."""
        d = {"offsets": self.offsets, "plane": self.plane, "closed": self.closed, "ends": self.ends,
             "points2d": self.points2d}
        if self.points is not None:
            d["points"] = self.points
        d.update({f"col_{k}": v for k, v in self.columns.items()})
        return d

    @classmethod
    def from_arrays(cls, d: dict) -> "CurveTable":
        missing = [k for k in ("offsets", "plane", "closed", "ends", "points2d") if k not in d]
        if missing:
            raise InputError(f"curve table: missing array {missing[0]!r}")
        return cls(d["offsets"], d["plane"], d["closed"], d["ends"], d["points2d"], d.get("points"),
                   {k[4:]: v for k, v in d.items() if k.startswith("col_")})

    def save(self, path) -> None:
        """Write the table as an .npz (numpy alone reads it), whole or not at all."""
        from .._files import atomic_write

        arrays = {"format": np.array(FORMAT), **self.to_arrays()}
        atomic_write(Path(path), lambda fh: np.savez(fh, **arrays))

    @classmethod
    def load(cls, path) -> "CurveTable":
        p = Path(path)
        try:
            with np.load(io.BytesIO(p.read_bytes()), allow_pickle=False) as f:
                d = {k: f[k] for k in f.files}
        except FileNotFoundError:
            raise FileFormatError(f"{p}: curve table file not found") from None
        except Exception as exc:  # numpy and zipfile raise many types for damaged bytes
            raise FileFormatError(f"{p}: not a readable curve table ({type(exc).__name__})") from None
        if str(d.pop("format", "")) != FORMAT:
            raise FileFormatError(f"{p}: not a crossview curve table (format is not {FORMAT!r})")
        try:
            return cls.from_arrays(d)
        except InputError as exc:
            raise FileFormatError(f"{p}: {exc}") from None

    def __repr__(self):
        return f"<CurveTable {len(self)} curves, {self.num_points} points, columns {sorted(self.columns)}>"
