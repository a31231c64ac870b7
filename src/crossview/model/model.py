"""The cross-section model: contours on a plane family, updated on-line view by view."""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import linear_sum_assignment

from .._workers import worker
from ..errors import InputError
from ..geometry.polyline import signed_area
from ..rangeimage import RangeImage
from ..sections import Curve, CurveTable, EndReason, Sections, extract_sections
from ..sections.planes import as_family
from ._close_walk import KEPT, TO_PYTHON
from ._kernels import polyline_length
from .carving import FreeSpaceMap, carve, maps_from_state, maps_state
from .hidden import gap_depths_with_evidence, seen_by
from .observe import observations, range_sigma
from .pieces import Piece, as_f64, compact_pieces, merge_view
from .tidy import absorb_alongside_loops, absorb_redundant, close_small_gaps

__all__ = ["CrossSectionModel", "Gap", "UpdateSummary"]


#: Cost of a pairing that must not be chosen while any other is possible.
_NEVER = 1e30


def _could_close(p: Piece, gap: float) -> bool:
    """Whether piece ``p`` closed by the straight gap from its tail to its head encloses a region
    (isoperimetric quotient 4 pi A / P^2 of at least 0.05; a half disc's is 0.75)."""
    perimeter = p.length + gap
    if not perimeter > 0:
        return False
    x, y = p.pts[:, 0].astype(float), p.pts[:, 1].astype(float)
    twice_area = float(x[:-1] @ y[1:] - y[:-1] @ x[1:]) + float(x[-1] * y[0] - y[-1] * x[0])  # shoelace
    return 2 * np.pi * abs(twice_area) / perimeter ** 2 >= 0.05


def _code(label: str) -> int:
    """A piece end's reason as stored ("" is a closed piece's: none; an unknown label, missing)."""
    try:
        return int(EndReason.of(label))
    except KeyError:
        return int(EndReason.MISSING)


def _label(code, piece: int) -> str:
    try:
        return EndReason(int(code)).label
    except ValueError:
        raise InputError(f"model state: piece {piece} has an unknown end reason code {int(code)}") from None


#: Views with at least this many pixels have their free-space map, and (when they are new for
#: certain) their content hash, made beside the fusion (a thread's cost is ~0.1 ms; a 200 000
#: pixel grid's map, its device's bins included, ~10 ms). (The hash beside the extraction was
#: tried: no gain once the extraction runs on both cores.)
_ASIDE_MIN = 1 << 16


@dataclass(frozen=True)
class Gap:
    """An unmeasured stretch of contour between the tail of one piece and the head of the next.

    Attributes
    ----------
    plane : int
    start, end : (3,) float64, model units
        The gap's end points (the measured tail it starts from, the head it runs to).
    length : float, model units
        The straight distance between ``start`` and ``end`` (the chord: the true contour
        can only be longer). What the gap is taken to hide, for completeness, is
        :meth:`CrossSectionModel.hidden_lengths` (docs/model.md).
    reasons : (str, str)
        Why the measured pieces end there (``jump``, ``missing``, ``border``, ``bound``).

    Examples
    --------
    >>> import crossview as cv
    >>> scene = cv.load_scene("examples/seed.toml")
    >>> model = cv.CrossSectionModel(cv.parse_planes("z:30:30:1"))
    >>> _ = model.update(scene.scan()[0])  # one view sees about half of the cone
    >>> (gap,) = model.gaps()
    >>> gap.plane, gap.reasons, bool(gap.length > 0)
    (0, ('jump', 'jump'), True)
    """

    plane: int
    start: np.ndarray
    end: np.ndarray
    length: float
    reasons: tuple

    def to_dict(self) -> dict:
        return {"plane": self.plane, "start": self.start.tolist(), "end": self.end.tolist(),
                "length": self.length, "reasons": list(self.reasons)}


@dataclass(frozen=True)
class UpdateSummary:
    """What one ``update`` did; ``completeness`` is the model's just after it (worked out when
    first read: it weighs each gap against the views' free space, which costs more than the
    update itself on a model of many open planes)."""

    view: str
    skipped: bool
    seconds_extract: float
    seconds_fuse: float
    points_added: int
    new_length: float
    gaps_closed: int
    _completeness: object = field(repr=False)  # a float, or a callable giving it

    @property
    def completeness(self) -> float:
        c = self._completeness
        if callable(c):
            c = float(c())
            object.__setattr__(self, "_completeness", c)  # (once: the state it read is kept as it was)
        return c


class CrossSectionModel:
    """A cross-section model of one object on a family of planes, fused on-line.

    Parameters
    ----------
    planes : PlaneFamily (or anything ``extract_sections`` accepts)
    units : str, optional
        Fixed by the first view when not given; later views must agree.

    Notes
    -----
    ``model[k]`` is plane k's list of :class:`~crossview.sections.Curve`
    (material on the left; closed loops counter-clockwise for outer
    boundaries, clockwise for holes, seen from the plane's +normal).
    Adding a view whose ranges and pose were added before changes nothing.

    Examples
    --------
    >>> import crossview as cv
    >>> scene = cv.load_scene("examples/seed.toml")
    >>> model = cv.CrossSectionModel(cv.parse_planes("z:5:55:10"))
    >>> for view in scene.scan():
    ...     _ = model.update(view)
    >>> model.complete, abs(model.volume / scene.solid.slab([0, 0, 1], 5, 55).volume - 1) < 0.01
    (True, True)
    """

    def __init__(self, planes, units: str | None = None):
        self.planes = as_family(planes)
        self.units = units
        self._pieces: list[list[Piece]] = [[] for _ in range(len(self.planes))]
        self._seen: list[str] = []  # content hashes of the views fused, in order
        self._quick: list[str] = []  # their fingerprints (views fused since this object was made)
        self.views: list[str] = []
        self._mesh = None  # cached surface of the current state
        self._gaps: dict[int, list] = {}  # plane -> its gaps, until the plane changes
        # plane -> (its pieces' arrays, closed flags, _pair_index of them, which open ones may
        # close on themselves): gaps and completeness pair the same ends (an add asks for both)
        self._paired: dict[int, tuple] = {}
        # plane -> ((its pieces' arrays, closed flags, maps counted, extent), (mouth, depth, hidden),
        # (points the maps judged, their tolerances, verdicts): hidden.gap_depths_with_evidence)
        self._hidden: dict[int, tuple] = {}
        self._sides: dict[int, tuple] = {}  # plane -> (its pieces' points arrays, the larger side of their box)
        self._free: list[FreeSpaceMap] = []  # each fused view's free-space evidence
        # per plane, its pieces (and their points arrays) as the last update left them, tidied:
        # the next update tidies only what it changes (and what lies beside that)
        self._tidied: list[dict] = [{} for _ in range(len(self.planes))]

    # -- updating -----------------------------------------------------------
    @staticmethod
    def view_hash(view: RangeImage) -> str:
        h = hashlib.sha256()
        h.update(memoryview(np.ascontiguousarray(view.ranges)).cast("B"))  # the bytes of tobytes(), uncopied
        h.update(view.pose.matrix.tobytes())
        h.update(repr(view.device.to_dict()).encode())
        return h.hexdigest()

    @staticmethod
    def view_fingerprint(view: RangeImage) -> str:
        """A quick hash of a view's pose, device and every 7th range of every 5th row: equal
        views have equal fingerprints (different fingerprints: different views)."""
        h = hashlib.sha256()
        h.update(np.ascontiguousarray(view.ranges[::5, ::7]).tobytes())
        h.update(view.pose.matrix.tobytes())
        h.update(repr(view.device.to_dict()).encode())
        return h.hexdigest()

    def update(self, view: RangeImage, sections: Sections | None = None) -> UpdateSummary:
        """Fuse one view: S_n = S_(n-1) OR s_n on every plane; then the open pieces lose what
        any fused view saw through (free-space carving, docs/model.md)."""
        if not isinstance(view, RangeImage):
            raise InputError(f"view: expected a RangeImage, got {type(view).__name__}")
        if self.units is None:
            self.units = view.units
        elif view.units != self.units:
            raise InputError(f"view {view.name!r}: units {view.units!r} differ from the model's {self.units!r}")
        # A repeated view has a repeated fingerprint (a hash of a sample of the content). When
        # every fused view's fingerprint is known and none matches, this view is new for
        # certain, and its full content hash is taken beside the fusion instead of before it.
        quick = self.view_fingerprint(view)
        key = None
        if len(self._quick) != len(self._seen) or quick in self._quick or view.ranges.size < _ASIDE_MIN:
            key = self.view_hash(view)
            if key in self._seen:
                return UpdateSummary(view.name, True, 0.0, 0.0, 0, 0.0, 0, self._completeness_now())
        t0 = time.perf_counter()
        if sections is None:
            sections = extract_sections(view, self.planes)
        t1 = time.perf_counter()
        # The view's free-space map (a numba scatter over its pixels) and, for a view new for
        # certain, its content hash are made on the second thread while this one fuses the
        # planes (Python, one core).
        pending_key = worker("aside").submit(self.view_hash, view) if key is None else None
        pending_free = worker("aside").submit(FreeSpaceMap.from_view, view) if view.ranges.size >= _ASIDE_MIN else None
        new_by_plane = observations(sections, self.planes, view, view.device.angular_step(), range_sigma(view))
        free = pending_free if pending_free is not None else (lambda: FreeSpaceMap.from_view(view))
        summary = self.fuse_observed(view.name, view.units, new_by_plane, free,
                                     key if pending_key is None else pending_key, quick)
        return replace(summary, seconds_extract=t1 - t0, seconds_fuse=time.perf_counter() - t1)

    def fuse_observed(self, name: str, units: str, new_by_plane: dict, free, key, quick: str | None = None
                      ) -> UpdateSummary:
        """Fuse one view given as its observations: the second half of :meth:`update`, for a
        view prepared elsewhere (another process or machine; crossview.distributed).

        Parameters
        ----------
        name, units : str
            The view's name and units.
        new_by_plane : dict
            {plane index: [Piece, ...]}, the view's curves as observations
            (crossview.model.observe.observations); planes left out get nothing from this view.
        free : FreeSpaceMap, None, a callable or a future of one
            The view's free-space map (None: the view gives no map).
        key : str or a future of one
            The view's content hash (:meth:`view_hash`).
        quick : str, optional
            Its fingerprint (:meth:`view_fingerprint`).

        Notes
        -----
        Each plane is fused from its own observations and the views' free-space maps only:
        a model given only some planes' observations holds, on those planes, exactly what the
        model given them all holds (the distributed fusion relies on it).
        """
        if self.units is None:
            self.units = units
        elif units != self.units:
            raise InputError(f"view {name!r}: units {units!r} differ from the model's {self.units!r}")
        if isinstance(key, str) and key in self._seen:
            return UpdateSummary(name, True, 0.0, 0.0, 0, 0.0, 0, self._completeness_now())
        t1 = time.perf_counter()
        gaps_before = self._open_count()
        grew = set()  # planes whose pieces this view extended, joined or added to

        # (the merge kernel also closes and joins the ends of every plane the view grew, as
        # close_small_gaps would, given which pieces changed since they were last tidied)
        changed = {k: self._changed(k) for k in new_by_plane}
        merged = merge_view({k: self._pieces[k] for k in new_by_plane}, new_by_plane,
                            fresh={k: [changed[k](p) for p in self._pieces[k]] for k in new_by_plane})

        def fuse_plane(k):
            pieces, new_len, state, first = merged[k]
            added = sum(len(new) for new in new_by_plane[k])
            # A view that only saw again what the plane holds (every new point within the
            # tolerance band of a piece) averaged points in place: no piece grew, joined or
            # appeared, and the tidy rules, which judge ends and extents, have nothing new.
            if state != KEPT:
                grew.add(k)
                fresh = changed[k]  # (the same pieces' record as the merge was given: nothing tidied since)
                if state == TO_PYTHON:
                    pieces = close_small_gaps(pieces, fresh=fresh)
                # (the merge kernel screened the planes it closed for redundant pieces: -1, none)
                if state == TO_PYTHON or first >= 0:
                    pieces = absorb_redundant(pieces, fresh=fresh, start=None if state == TO_PYTHON else first)
                # fragments outside a loop wait for the views' free space (spliced after carving)
                pieces = absorb_alongside_loops(pieces, outside="keep", fresh=fresh)
            self._pieces[k] = pieces
            self._gaps.pop(k, None)
            return added, new_len

        results = [fuse_plane(k) for k in new_by_plane]
        # Loops keep the vertices that matter to a quarter of their position sigma (all the
        # view's planes at once: each plane's fusion reads its own pieces only).
        compact_pieces([p for k in new_by_plane for p in self._pieces[k]])
        if hasattr(free, "result"):
            free = free.result()
        elif callable(free):
            free = free()
        if free is not None:
            self._free.append(free)
        self._carve(grew)
        self._tidied = [{id(p): (p, p.pts) for p in ps} for ps in self._pieces]
        added = sum(a for a, _ in results)
        new_len = sum(g for _, g in results)
        self._seen.append(key.result() if hasattr(key, "result") else key)
        self._quick.append(quick)
        self.views.append(name)
        self._mesh = None
        t2 = time.perf_counter()
        closed = max(gaps_before - self._open_count(), 0)
        return UpdateSummary(name, False, 0.0, t2 - t1, added, new_len, closed, self._completeness_now())

    # -- state (for the database) ------------------------------------------------------

    def table(self) -> CurveTable:
        """The model's contours as one :class:`~crossview.sections.CurveTable` (plane
        coordinates as stored, float32; per point the information ``weight`` (float32), the
        sensor ``footprint`` and position ``sigma`` (float16); no modeling-frame points)."""
        pieces = [(k, p) for k, ps in enumerate(self._pieces) for p in ps]
        cat = (lambda arrs, dt, shape: np.concatenate([np.asarray(a, dt).reshape(shape) for a in arrs])
               if arrs else np.zeros((0,) + shape[1:], dt))
        return CurveTable(np.concatenate([[0], np.cumsum([len(p) for _, p in pieces])]).astype(np.int64),
                          [k for k, _ in pieces], [p.closed for _, p in pieces],
                          np.array([[_code(p.head), _code(p.tail)] for _, p in pieces], np.int8).reshape(-1, 2),
                          cat([p.pts for _, p in pieces], np.float32, (-1, 2)), None,
                          {"weight": cat([p.w for _, p in pieces], np.float32, (-1,)),
                           "footprint": cat([p.fp for _, p in pieces], np.float16, (-1,)),
                           "sigma": cat([p.sig for _, p in pieces], np.float16, (-1,))})

    def state(self) -> dict:
        """The fused geometry as plain arrays (one coordinate array plus offsets: the model's
        :meth:`table`), for storage.

        Keys: ``offsets`` (P + 1,) int64, ``plane`` (P,) int32, ``closed`` (P,) bool, ``ends`` (P, 2) int8,
        ``pts`` (N, 2) float32, ``w`` (N,) float32, ``fp`` (N,) float16, ``sig`` (N,) float16,
        ``seen`` the fused views' content hashes and ``names`` their names (str arrays), ``units`` (str),
        and the views' free-space maps: ``free_meta`` (V, 18) float64 (origin, axes, gnomonic origin and
        bin size, r0, scale), ``free_shape`` (V, 2) int64, ``free_q`` (sum of bins,) uint16.
        """
        t = self.table()
        return {
            "offsets": t.offsets, "plane": t.plane, "closed": t.closed, "ends": t.ends,
            "pts": t.points2d, "w": t.columns["weight"], "fp": t.columns["footprint"], "sig": t.columns["sigma"],
            "seen": np.array(self._seen, dtype=str),
            "names": np.array(self.views, dtype=str),
            "units": np.array(self.units or ""),
            **maps_state(self._free),
        }

    @classmethod
    def from_state(cls, planes, state) -> "CrossSectionModel":
        """Rebuild a model from :meth:`state` (arrays as stored)."""
        model = cls(planes, units=str(state["units"]) or None)
        t = CurveTable(state["offsets"], state["plane"], state["closed"], state["ends"], state["pts"], None,
                       {"weight": state["w"], "footprint": state["fp"], "sigma": state["sig"]})
        off = t.offsets
        for i in range(len(t)):
            a, b = int(off[i]), int(off[i + 1])
            k = int(t.plane[i])
            if not 0 <= k < len(model.planes):
                raise InputError(f"model state: piece {i} names plane {k}, the family has {len(model.planes)}")
            head, tail = (_label(c, i) for c in t.ends[i])
            model._pieces[k].append(Piece(np.array(t.points2d[a:b]), np.array(t.columns["weight"][a:b]),
                                          np.array(t.columns["footprint"][a:b]), np.array(t.columns["sigma"][a:b]),
                                          bool(t.closed[i]), head, tail))
        model._seen = [str(x) for x in state["seen"]]
        model.views = [str(x) for x in state["names"]]
        model._free = maps_from_state(state)
        model._gaps.clear()
        return model

    def _changed(self, k: int):
        """Whether a piece of plane k is not as the last update left it (a new piece, or one
        whose points a merge or a cut replaced)."""
        before = self._tidied[k]

        def changed(p) -> bool:
            was = before.get(id(p))
            return was is None or was[0] is not p or was[1] is not p.pts

        return changed

    def _carve(self, grew=None) -> int:
        """Cut out of the open pieces what some view saw through (carving.carve); what is left
        beside a loop is absorbed like any fragment running alongside it, or, outside the loop
        and seen through by no view, spliced into it. Returns the points cut. ``grew``: the
        planes this view grew (default all); the others, uncut, were judged before."""
        changed = [self._changed(k) for k in range(len(self._pieces))]
        cut, removed = carve(self._pieces, self.planes, self._free, lambda k, p: changed[k](p))
        tidied = []
        for k, ps in enumerate(self._pieces):
            if k not in cut and (all(p.closed for p in ps) or not any(p.closed for p in ps)):
                continue
            if k not in cut and grew is not None and k not in grew:
                continue
            fresh = self._changed(k)
            # an uncut plane's ends are as the fusion's joins just left them
            out = close_small_gaps(cut[k], fresh=fresh) if k in cut else ps
            out = absorb_alongside_loops(out, outside="splice", fresh=fresh)
            self._pieces[k] = out
            tidied.append(k)
            self._gaps.pop(k, None)
        compact_pieces([q for k in tidied for q in self._pieces[k]])
        return removed

    # -- access ---------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.planes)

    def __getitem__(self, k) -> list[Curve]:
        plane = self.planes[k]
        out = []
        for p in self._pieces[k]:
            q = np.asarray(p.pts, float)
            # an open piece made from pieces of a loop may carry no reason: its data simply ended
            ends = () if p.closed else (p.head or "missing", p.tail or "missing")
            nan = np.full((len(q), 2), np.nan)
            out.append(Curve(plane.to_3d(q), q, p.closed, ends, k, nan, np.full(len(q), np.nan), "model"))
        return out

    @property
    def view_hashes(self) -> tuple:
        """The fused views' content hashes (:meth:`view_hash`), in order, beside ``views``."""
        return tuple(self._seen)

    @property
    def free_space(self) -> tuple:
        """The fused views' free-space maps (:class:`~crossview.model.carving.FreeSpaceMap`), in order."""
        return tuple(self._free)

    @property
    def num_points(self) -> int:
        return sum(len(p) for ps in self._pieces for p in ps)

    @property
    def nbytes(self) -> int:
        """Bytes held: contour points (float32), weights (float32), footprints and sigmas (float16),
        and each view's free-space map (16 bits per bin)."""
        return sum(p.nbytes for ps in self._pieces for p in ps) + sum(m.nbytes for m in self._free)

    # -- gaps and completeness --------------------------------------------------
    def gaps(self, plane: int | None = None) -> list[Gap]:
        """Every open end pair: each piece's tail to the head that follows it on its plane."""
        ks = range(len(self.planes)) if plane is None else [plane]
        missing = [k for k in ks if k not in self._gaps]
        if missing:
            self._gaps.update(self._planes_gaps(missing))
        return [g for k in ks for g in self._gaps[k]]

    def _open_count(self) -> int:
        """How many gaps the model has: one per open piece (each plane's gaps pair its open
        pieces' tails with their heads one to one, :func:`_pairs`), counted without making them."""
        return sum(1 for ps in self._pieces for p in ps if not p.closed)

    def _planes_gaps(self, ks) -> dict:
        """{plane: its gaps} for planes ``ks``, all ends taken to 3-D in one call."""
        pairs = [(k, t, h, length) for k in ks for t, h, length in self._plane_pairs(k, self._pieces[k])]
        out = {k: [] for k in ks}
        if not pairs:
            return out
        plane_of = np.array([k for k, *_ in pairs] * 2)
        ends = np.array([t.pts[-1] for _, t, _, _ in pairs] + [h.pts[0] for _, _, h, _ in pairs], float)
        xyz = self.planes.to_3d(plane_of, ends)
        n = len(pairs)
        for i, (k, t, h, length) in enumerate(pairs):
            out[k].append(Gap(k, xyz[i], xyz[n + i], length, (t.tail or "missing", h.head or "missing")))
        return out

    def hidden_lengths(self, plane: int | None = None) -> np.ndarray:
        """Length of contour each gap may hide, in the order of :meth:`gaps` (model units).

        ``chord + 2 depth``: a contour running straight out from the chord and back, as deep
        as the space no view saw empty goes (:meth:`gap_depths`; docs/model.md). At least
        the chord; far more where an unseen concavity opens at the gap.
        """
        return self._hidden_parts(plane)[2]

    def gap_depths(self, plane: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """For each gap (the order of :meth:`gaps`): whether it opens a concavity, and how
        deep the unseen space behind it goes.

        Returns
        -------
        mouth : (G,) bool
            The gap's outer side was seen empty by some view: its missing contour runs
            inward, into the material's side (a bore, a pocket, a slot).
        depth : (G,) float64, model units
            From the chord's midpoint along its normal (inward for a mouth; for a far side
            the deeper of inward and outward) to where the unseen space ends; 0 for a gap
            whose unseen space another gap counts already (crossview.model.hidden).
        """
        return self._hidden_parts(plane)[:2]

    def _hidden_parts(self, plane):
        """(mouth, depth, hidden length) of every gap, or plane ``plane``'s."""
        ks = range(len(self.planes)) if plane is None else [plane]
        extent = self._extent(self._pieces)
        parts = list(self._planes_hidden({k: self._pieces[k] for k in ks}, len(self._free), extent).values())
        if not parts:
            return np.zeros(0, bool), np.zeros(0), np.zeros(0)
        return tuple(np.concatenate([p[i] for p in parts]) for i in range(3))

    def _extent(self, pieces_by_plane) -> float:
        """The largest side of any plane's box of pieces (its own coordinates), over a list or
        dict by plane: how far an unseen far side may run (crossview.model.hidden). Each
        plane's side is kept while its list of pieces is the same (a per-plane loop such as
        an export's would otherwise stack every plane's points once per plane)."""
        items = pieces_by_plane.items() if isinstance(pieces_by_plane, dict) else enumerate(pieces_by_plane)
        sides = []
        for k, ps in items:
            c = self._sides.get(k)
            # (kept while the plane holds the same points arrays, whatever list holds them: a
            # completeness' snapshot lists the pieces anew after every view)
            if c is None or not (len(c[0]) == len(ps) and all(a is p.pts for a, p in zip(c[0], ps))):
                c = self._sides[k] = ([p.pts for p in ps],
                                      float(np.ptp(np.vstack([p.pts for p in ps]).astype(float), axis=0).max())
                                      if ps else 0.0)
            sides.append(c[1])
        return max(sides, default=0.0)

    def _planes_hidden(self, pieces_by_plane: dict, maps: int, extent: float) -> dict:
        """{plane: (mouth, depth, hidden length) per gap} for {plane: its pieces}, the first
        ``maps`` free-space maps and the model's ``extent``; each plane's kept while its
        pieces and the extent stay, the planes worked out anew in one pass
        (gap_depths_with_evidence).

        A plane kept from fewer maps keeps its values when none of the later maps sees any of
        the points the earlier ones judged (a point's verdict is an OR over the maps, and the
        values follow from the verdicts): a view that changes a few planes leaves the others'
        values to a test of its map on their points."""
        out, todo, extend = dict.fromkeys(pieces_by_plane), [], []  # (in the planes' order)
        for k, pieces in pieces_by_plane.items():
            if all(p.closed for p in pieces):
                out[k] = (np.zeros(0, bool), np.zeros(0), np.zeros(0))
                continue
            key = ([p.pts for p in pieces], [p.closed for p in pieces], maps, extent)
            c = self._hidden.get(k)
            if c is not None and _holds(c[0][:2], pieces) and c[0][3] == extent and c[0][2] <= maps:
                if c[0][2] == maps:
                    out[k] = c[1]
                else:
                    extend.append((k, pieces, key, c[0][2], c[1], c[2]))  # (.., maps counted, values, judged)
            else:
                todo.append((k, pieces, key))
        # the kept planes' points the later maps see, each run of maps over its planes at once
        for since in sorted({e[3] for e in extend}):
            group = [e for e in extend if e[3] == since]
            xyz, tol, seen = (np.concatenate([judged[n] for *_, judged in group]) for n in range(3))
            unseen = np.flatnonzero(~seen)
            now = np.zeros(len(seen), bool)
            now[unseen] = seen_by(xyz[unseen], tol[unseen], self._free[since:maps])
            at = np.cumsum([0] + [len(judged[2]) for *_, judged in group])
            for (k, pieces, key, _, values, judged), a, b in zip(group, at[:-1], at[1:]):
                if now[a:b].any():
                    todo.append((k, pieces, key))
                else:
                    out[k] = values
                    self._hidden[k] = (key, values, judged)
        todo = [(k, pieces, key, self._plane_pairs(k, pieces)) for k, pieces, key in sorted(todo, key=lambda t: t[0])]
        depths, evidence = gap_depths_with_evidence([(self.planes[k], pieces, pairs) for k, pieces, _, pairs in todo],
                                                    self._free[:maps], extent)
        for (k, _, key, pairs), (mouth, depth), judged in zip(todo, depths, evidence):
            out[k] = (mouth, depth, np.array([c for _, _, c in pairs], float) + 2 * depth)
            self._hidden[k] = (key, out[k], judged)
        return out

    def _plane_pairs(self, k: int, pieces: list) -> list:
        """:func:`_pairs` of plane k's ``pieces``, paired once while their points and closed
        flags stay the same."""
        c = self._paired.get(k)
        if c is None or not _holds(c[:2], pieces):
            # (whether an open piece may close on itself is its points' own property: kept for
            # the pieces this plane still holds, most of them when a view changed a few)
            known = c[3] if c is not None else {}
            closable = {id(p.pts): known[id(p.pts)] for p in pieces
                        if id(p.pts) in known and known[id(p.pts)][0] is p.pts}
            c = self._paired[k] = ([p.pts for p in pieces], [p.closed for p in pieces],
                                   _pair_index(pieces, closable), closable)
        return _pairs(pieces, c[2])

    def _completeness_of(self, pieces_by_plane: dict, maps: int) -> float:
        """Measured over measured plus hidden for {plane: its pieces} and the first ``maps`` maps."""
        measured = sum(p.length for ps in pieces_by_plane.values() for p in ps)
        if measured == 0:
            return 0.0
        extent = self._extent(self._pieces if len(pieces_by_plane) < len(self._pieces) else pieces_by_plane)
        hidden = sum(float(h[-1].sum()) for h in self._planes_hidden(pieces_by_plane, maps, extent).values())
        return measured / (measured + hidden)

    def _completeness_now(self):
        """The completeness of the model as it is now, worked out when called (see UpdateSummary)."""
        # (an update gives a piece new arrays and end reasons, never writes into its arrays)
        # (each piece's length as its cache holds it: most pieces are as the views before left them)
        snapshot = {k: [_Still(p.pts, p.closed, p._length) for p in ps] for k, ps in enumerate(self._pieces)}
        maps = len(self._free)
        return lambda: self._completeness_of(snapshot, maps)

    def plane_completeness(self, k: int) -> float:
        """Plane k's measured contour over measured plus hidden (:meth:`hidden_lengths`), 0..1."""
        return self._completeness_of({k: self._pieces[k]}, len(self._free))

    def plane_closed(self, k: int) -> bool:
        ps = self._pieces[k]
        return bool(ps) and all(p.closed for p in ps)

    @property
    def closed_planes(self) -> int:
        return sum(self.plane_closed(k) for k in range(len(self.planes)))

    @property
    def completeness(self) -> float:
        """Measured contour length over measured plus what the gaps may hide
        (:meth:`hidden_lengths`), all planes (0..1); 1 only when the model is complete."""
        return self._completeness_of(dict(enumerate(self._pieces)), len(self._free))

    @property
    def complete(self) -> bool:
        """Every plane holds at least one loop and no open piece."""
        return self.closed_planes == len(self.planes)

    # -- geometry -----------------------------------------------------------
    def area(self, k: int) -> float | None:
        """Material area on plane k (outer loops minus holes), or None while it is open."""
        if not self.plane_closed(k):
            return None
        return sum(signed_area(p.pts) for p in self._pieces[k])

    def _positions(self) -> np.ndarray:
        """Each plane's position along the family's direction (parallel families)."""
        from ..sections.planes import ParallelPlanes

        if not isinstance(self.planes, ParallelPlanes):
            raise InputError("volume: only defined for a parallel plane family")
        return np.asarray(self.planes.heights, float)

    @property
    def volume(self) -> float | None:
        """Volume between the first and last planes (trapezoidal rule), or None while incomplete."""
        if not self.complete:
            return None
        areas = np.array([self.area(k) for k in range(len(self.planes))])
        return _integrate(self._positions(), areas)

    @property
    def volume_bounds(self) -> tuple[float, float]:
        """(low, high): closed planes count their area; open planes count 0 (low) and the area of
        their pieces' bounding box grown by the gaps (high) -- see docs/model.md."""
        z = self._positions()
        lo = np.zeros(len(z))
        hi = np.zeros(len(z))
        for k in range(len(z)):
            a = self.area(k)
            if a is not None:
                lo[k] = hi[k] = a
            elif self._pieces[k]:
                pts = np.vstack([p.pts for p in self._pieces[k]])
                gap = sum(g.length for g in self.gaps(k))
                ext = np.ptp(pts, axis=0) + 2 * gap
                hi[k] = float(ext[0] * ext[1])
            else:
                hi[k] = np.inf
        return _integrate(z, lo), _integrate(z, hi)

    @property
    def surface_area(self) -> float:
        """Area of the surface between the first and last planes, end caps included.

        Complete: the area of :meth:`to_mesh`. Incomplete: an estimate from the measured
        contour lengths integrated along the planes (it counts no horizontal faces and no
        slope, so it is low).
        """
        if self.complete:
            return float(self.to_mesh().area)
        z = self._positions()
        per = np.array([sum(p.length for p in ps) for ps in self._pieces])
        return _integrate(z, per)

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) float64 bounding box of every contour point; NaN when empty."""
        pts = [self.planes[k].to_3d(p.pts) for k, ps in enumerate(self._pieces) for p in ps]
        if not pts:
            return np.full((2, 3), np.nan)
        allp = np.vstack(pts)
        return np.array([allp.min(axis=0), allp.max(axis=0)])

    def to_mesh(self, open: bool = False):
        """The triangle mesh through the contours (:func:`~crossview.model.mesh.contours_to_mesh`):
        watertight for a complete model; ``open=True`` meshes what an incomplete one has seen,
        its gaps the mesh's boundaries.

        Raises InputError while the model is incomplete and ``open`` is False. Cached until
        the next update (a copy is returned).
        """
        from .mesh import contours_to_mesh

        if self._mesh is None:
            self._mesh = {}
        if bool(open) not in self._mesh:
            self._mesh[bool(open)] = contours_to_mesh(self, open=bool(open))
        return self._mesh[bool(open)].copy()

    def __repr__(self):
        return (f"<CrossSectionModel {len(self.planes)} planes, {len(self.views)} views, "
                f"{self.closed_planes} closed, completeness {self.completeness:.3f}>")


class _Still:
    """A piece's geometry as it was when an update ended (what completeness reads), with the
    piece's cached length when it had one (``Piece._length``: read, never worked out, here)."""

    __slots__ = ("pts", "closed", "_cached")

    def __init__(self, pts, closed, cached=None):
        self.pts, self.closed, self._cached = pts, closed, cached

    def __len__(self):
        return len(self.pts)

    @property
    def length(self) -> float:
        c = self._cached
        if c is not None and c[0]() is self.pts and c[1] == self.closed:
            return c[2]
        return float(polyline_length(as_f64(self.pts), self.closed))


def _holds(held, pieces) -> bool:
    """Whether ``held``, (points arrays, closed flags) as a cache keeps a plane's pieces, is
    ``pieces`` now: the same arrays (an update gives a piece it changes new ones) and flags."""
    pts, closed = held
    return len(pts) == len(pieces) and all(a is p.pts for a, p in zip(pts, pieces)) \
        and list(closed) == [p.closed for p in pieces]


def _pairs(pieces, index=None) -> list:
    """A plane's gaps as (piece whose tail starts it, piece whose head ends it, chord): the
    open pieces' tails matched to their heads (the assignment of least total distance).
    ``index``: the same as :func:`_pair_index` gives, when known."""
    return [(pieces[a], pieces[b], c) for a, b, c in (_pair_index(pieces) if index is None else index)]


def _pair_index(pieces, closable: dict | None = None) -> list:
    """:func:`_pairs` as (index of the tail's piece, index of the head's, chord): what the
    pieces' points and closed flags alone decide. ``closable``: {id(points): (points, whether
    the open piece may close on itself)}, read where it holds a piece's points and filled in
    for the others."""
    opened = [i for i, p in enumerate(pieces) if not p.closed]
    if len(opened) == 1:
        p = pieces[opened[0]]
        return [(opened[0], opened[0], float(np.hypot(*(p.pts[-1].astype(float) - p.pts[0]))))]
    if not opened:
        return []
    tails = np.array([pieces[i].pts[-1] for i in opened], float)
    heads = np.array([pieces[i].pts[0] for i in opened], float)
    cost = np.linalg.norm(tails[:, None, :] - heads[None, :, :], axis=-1)
    # a piece's tail may follow on to its own head only when the piece and that gap enclose a
    # region (a fragment of a few points along a silhouette does not: its "gap" to itself
    # would be its own length, and the contour past it unaccounted)
    for i, k in enumerate(opened):
        p = pieces[k]
        known = None if closable is None else closable.get(id(p.pts))
        if known is None or known[0] is not p.pts:
            known = (p.pts, _could_close(p, float(cost[i, i])))
            if closable is not None:
                closable[id(p.pts)] = known
        if not known[1]:
            cost[i, i] = _NEVER
    rows, cols = linear_sum_assignment(cost)
    return [(opened[a], opened[b], float(cost[a, b])) for a, b in zip(rows, cols)]


def _integrate(z, values):
    z = np.asarray(z, float)
    v = np.asarray(values, float)
    if len(z) < 2:
        return 0.0
    order = np.argsort(z)
    z, v = z[order], v[order]
    return float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(z)))
