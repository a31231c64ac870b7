"""The model from many scans on Dask distributed: each scan read and its sections extracted
on a worker (a map: scans never pass through the client), each block of planes fused on a
worker view by view in the scans' order (a reduce by plane block; a worker is sent only its
blocks' share of a scan's curves), the client given only the fused contours and the views'
free-space maps.

The result is the serial model's: a plane is fused from its own observations and the views'
free-space maps only (CrossSectionModel.fuse_observed), so a model given one block's
observations holds on that block exactly what the model given them all holds.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..errors import InputError

__all__ = ["fuse_distributed", "fused_views", "plane_blocks"]


class _Prepared(NamedTuple):
    """One view as the fusion takes it (made on a worker)."""

    name: str
    units: str
    key: str
    quick: str
    table: object  # its curves: a CurveTable of plane coordinates and ranges (no 3-D points)
    sensor: object  # (3,) the sensor's position, model frame
    step: float  # the device's angular step (radians)
    sigma_r: float  # the range sigma (model units)
    free: object  # FreeSpaceMap or None
    record: dict  # what the database keeps of the view (ModelDatabase.add_fused)


def plane_blocks(n_planes: int, n_blocks: int) -> list:
    """Contiguous plane ranges ``(start, stop)``, ``n_blocks`` of them (fewer when there are
    fewer planes), sizes differing by one at most."""
    if not (isinstance(n_blocks, (int, np.integer)) and n_blocks >= 1):
        raise InputError(f"blocks: must be a positive whole number, got {n_blocks!r}")
    n = min(int(n_blocks), max(int(n_planes), 1))
    edges = np.linspace(0, n_planes, n + 1).round().astype(int)
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def _prepare(source, planes, records: bool = True) -> list:
    """The views of one file (or one view object), each extracted, with what its
    observations need, its free-space map, content hash and (``records``) database record
    (runs on a worker; the observations are made on the blocks' workers, from their share of
    the curves)."""
    from pathlib import Path

    from ..database.store import view_record
    from ..model import CrossSectionModel
    from ..model.carving import FreeSpaceMap
    from ..model.observe import range_sigma
    from ..rangeimage import RangeImage
    from ..sections import CurveTable, extract_sections

    if isinstance(source, RangeImage):
        views, path = [source], None
    else:
        from ..scene import load_views

        views, _ = load_views([source])
        path = Path(source) if str(source).endswith(".npz") else None
    out = []
    for view in views:
        sections = extract_sections(view, planes)
        t = sections.table
        # (what the observations need, and no more: a block's share of it crosses the network)
        slim = CurveTable(t.offsets, t.plane, t.closed, t.ends, t.points2d, None, {"ranges": t.columns["ranges"]})
        key = CrossSectionModel.view_hash(view)
        out.append(_Prepared(view.name, view.units, key, CrossSectionModel.view_fingerprint(view), slim,
                             np.asarray(view.pose.translation, float), float(view.device.angular_step()),
                             range_sigma(view), FreeSpaceMap.from_view(view),
                             view_record(view, key, sections, path) if records else None))
    return out


def _same(value):
    return value


def _count(prepared: list) -> int:
    return len(prepared)


def _new_model(planes):
    from ..model import CrossSectionModel

    return CrossSectionModel(planes)


def _on_spans(table, spans):
    """The curves of ``table`` on the planes of the ``(start, stop)`` ranges ``spans``."""
    keep = np.zeros(len(table.plane), bool)
    for a, b in spans:
        keep |= (table.plane >= a) & (table.plane < b)
    return table.take(keep)


def _share(prepared: list, spans) -> list:
    """A file's prepared views with only the curves on the planes of ``spans`` (the blocks
    one worker holds): what crosses the network to that worker, instead of every plane's
    curves (a tunnel scan's curves lie mostly in one block)."""
    return [p._replace(table=_on_spans(p.table, spans)) for p in prepared]


def _fuse_part(fused, prepared: list, i: int, block, snapshot: bool = True):
    """View ``i`` of a file's prepared views (its share for the block's worker) into one
    block's model, cut to the block's planes where the model lives (one task a block and
    view); returns the model and (``snapshot``) that block's
    pieces after it, else None (in place: a rerun of this task, after a lost worker, meets
    the view's hash in the model and changes nothing)."""
    from ..model.observe import table_observations

    model = fused[0] if isinstance(fused, tuple) else fused
    p = prepared[i]
    table = _on_spans(p.table, [block])
    observed = table_observations(table, model.planes, p.sensor, p.step, p.sigma_r)
    model.fuse_observed(p.name, p.units, observed, p.free, p.key, p.quick)
    return model, (_block_state(model, block) if snapshot else None)


def _block_state(model, block) -> dict:
    """The pieces of a block's planes as arrays (the model's state, those planes only)."""
    t = _on_spans(model.table(), [block])
    return {"offsets": t.offsets, "plane": t.plane, "closed": t.closed, "ends": t.ends, "pts": t.points2d,
            "w": t.columns["weight"], "fp": t.columns["footprint"], "sig": t.columns["sigma"]}


def _merged(parts, free, seen, names, units) -> dict:
    """The blocks' pieces (in plane order) and the views so far as one model state."""
    from ..model.carving import maps_state

    sizes = np.concatenate([np.diff(p["offsets"]) for p in parts])
    return {"offsets": np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
            **{k: np.concatenate([p[k] for p in parts]) for k in ("plane", "closed", "ends", "pts", "w", "fp", "sig")},
            "seen": np.array(seen, dtype=str), "names": np.array(names, dtype=str), "units": np.array(units or ""),
            **maps_state(free)}


class _Graph:
    """The tasks of a distributed fusion: the files read on workers, a model per plane block
    kept on its home worker, and each view fused into every block.

    At most ``ahead`` files are read beyond the last one fused (default: eight per worker
    thread), and a file's result is let go once its views are fused into every block: a
    worker holds the scans it is reading (one per thread) and the curves of the views in
    flight, however long the campaign. The slack is for the blocks' fusions, which come in
    lumps (a tunnel scan's curves fall mostly in one block): with two files per thread a
    worker sat idle waiting for reads while the other caught up with its blocks (the
    40-station campaign on 2 workers, medians of 8 interleaved runs: 10.1 s, against 9.4 s
    with eight; no bound at all, in 6 more: 9.6 s against 9.7 s with eight).
    """

    def __init__(self, sources, planes, client, blocks, ahead: int | None = None, snapshots: bool = True,
                 records: bool = True):
        from ..sections.planes import as_family

        self.client = client
        self.planes = as_family(planes)
        threads = max(1, sum(client.nthreads().values()))
        if blocks is None:
            blocks = 2 * threads
        self.spans = plane_blocks(len(self.planes), blocks)
        self.sources = list(sources)
        self.ahead = 8 * threads if ahead is None else max(1, int(ahead))
        self.snapshots = snapshots  # (each block's pieces after every view, or only when asked)
        self.records = records
        homes = _homes(client, len(self.spans))
        self._pin = [{"workers": [h], "allow_other_workers": True} if h else {} for h in homes]
        self._groups = {}  # home worker -> its blocks
        for b, h in enumerate(homes):
            self._groups.setdefault(h, []).append(b)
        self._shares = (None, {})  # (file future's key, home -> that file's share for it)
        # The planes enter the graph once, as a task's result (a lost worker's copy is made
        # again): passed to every read, a guide family of 500 planes (170 kB) was pickled by the
        # client, unpickled and pickled again by the scheduler and unpickled by a worker per
        # file, seconds of the client process's CPU on the workers' cores.
        self._planes = client.submit(_same, self.planes, pure=False)
        self.states = [client.submit(_new_model, self._planes, pure=False, **self._pin[b])
                       for b in range(len(self.spans))]

    def _read(self, k: int):
        return self.client.submit(_prepare, self.sources[k], self._planes, self.records, pure=False)

    def views(self):
        """(file future, view index) of every view, in order (a file of several views, such as
        a .conf, waited for to count them)."""
        from distributed import wait

        files = {k: self._read(k) for k in range(min(self.ahead, len(self.sources)))}
        fused = []  # per file, the blocks' states once its views are in
        for k, src in enumerate(self.sources):
            f = files.pop(k)
            n = _views_in(src)
            if n is None:
                n = self.client.submit(_count, f, pure=False, priority=10).result()
            for i in range(n):
                yield f, i
            fused.append(list(self.states))
            del f  # (the file's result goes once its views' parts are made)
            nxt = k + self.ahead
            if nxt < len(self.sources):
                if len(fused) > self.ahead:
                    wait(fused[-1 - self.ahead])  # (no more than ``ahead`` files beyond the fusion)
                files[nxt] = self._read(nxt)
            if len(fused) > self.ahead + 1:
                fused[-2 - self.ahead] = None

    def fuse(self, f, i) -> None:
        """View i of file f into every block (ahead of the files still to read: each view's
        fusion runs as soon as it can)."""
        if self._shares[0] != f.key:
            # (unpinned: the scheduler runs a share where its file is, so only the share moves)
            self._shares = (f.key, {h: self.client.submit(_share, f, [self.spans[b] for b in blocks], pure=False,
                                                          priority=10)
                                    for h, blocks in self._groups.items()})
        shares = self._shares[1]
        for h, blocks in self._groups.items():
            for b in blocks:
                self.states[b] = self.client.submit(_fuse_part, self.states[b], shares[h], i, self.spans[b],
                                                    self.snapshots, pure=False, priority=10, **self._pin[b])

    def block_states(self) -> list:
        """Each block's pieces as the last fusion left them (read where its model lives: a
        model pickles, but moving one copies its contours and every view's map)."""
        return self.client.gather([self.client.submit(_pieces_of, s, span, pure=False, priority=10, **pin)
                                   for s, span, pin in zip(self.states, self.spans, self._pin)])


def _pieces_of(fused, span) -> dict:
    return fused[1] if fused[1] is not None else _block_state(fused[0], span)


def fused_views(sources, planes, client, blocks: int | None = None):
    """Fuse range-image files (or views) on a Dask cluster, yielding after each view
    ``(record, free-space map, model)``: the view's database record (as
    ``ModelDatabase.add_fused`` takes it) and the model after it.

    Parameters
    ----------
    sources : sequence of str, Path or RangeImage
        Files as ``crossview model`` reads them (each read on a worker), in fusion order.
    planes : PlaneFamily
    client : distributed.Client
    blocks : int, optional
        Blocks of planes fused apart (default: twice the cluster's worker threads).

    Notes
    -----
    A view already fused (the same content hash) is skipped, as ``update`` skips it: its
    record comes with ``skipped`` true.
    """
    from ..model import CrossSectionModel

    g = _Graph(sources, planes, client, blocks)
    free, seen, names, units = [], [], [], None
    for f, i in g.views():
        g.fuse(f, i)
        record, fmap, units_i = client.submit(lambda prep, i=i: (prep[i].record, prep[i].free, prep[i].units), f,
                                              pure=False, priority=10).result()
        skipped = record["hash"] in seen
        if not skipped:
            seen.append(record["hash"])
            names.append(record["name"])
            units = units or units_i
            if fmap is not None:
                free.append(fmap)
        model = CrossSectionModel.from_state(g.planes, _merged(g.block_states(), free, seen, names, units))
        yield {**record, "skipped": skipped}, (None if skipped else fmap), model


def _homes(client, n_blocks: int) -> list:
    """A worker for each plane block, round the cluster: a block's model stays where its
    fusion runs (moving it would copy its contours and every view's map at each view); the
    scheduler may still move it when its worker is lost."""
    workers = sorted(client.scheduler_info()["workers"])
    return [workers[b % len(workers)] if workers else None for b in range(n_blocks)]


def _views_in(source) -> int | None:
    """How many views a source holds, when that is known without reading it (a range-image
    file or a view: one)."""
    from ..rangeimage import RangeImage

    return 1 if isinstance(source, RangeImage) or str(source).endswith(".npz") else None


def fuse_distributed(sources, planes, client, blocks: int | None = None):
    """Fuse range-image files (or views) into one model on a Dask cluster.

    Parameters
    ----------
    sources : sequence of str, Path or RangeImage
        Files as ``crossview model`` reads them (each read on a worker), in fusion order.
    planes : PlaneFamily
    client : distributed.Client
    blocks : int, optional
        Blocks of planes fused apart (default: twice the cluster's worker threads).

    Returns
    -------
    CrossSectionModel
        Equal to the model fused serially from the same views in the same order.

    Notes
    -----
    The whole graph is submitted at once (a file of several views, such as a .conf, is
    waited for to count them): every block's fusion runs as soon as its next view is read,
    and the client receives the blocks' contours once, at the end.
    """
    from ..model import CrossSectionModel

    # (the blocks' pieces once, at the end; no database records)
    g = _Graph(sources, planes, client, blocks, snapshots=False, records=False)
    n = 0
    for f, i in g.views():
        g.fuse(f, i)
        n += 1
    if not n:
        return CrossSectionModel(g.planes)
    parts = g.block_states()
    # Every block's model took every view's hash, name and map (a repeated view skipped, as
    # update skips it): the first block's are the model's.
    seen, names, units, free = client.submit(_views_of, g.states[0], pure=False, priority=10, **g._pin[0]).result()
    return CrossSectionModel.from_state(g.planes, _merged(parts, free, seen, names, units))


def _views_of(fused) -> tuple:
    """(content hashes, names, units, free-space maps) of the views a block's model holds."""
    model = fused[0]
    return list(model.view_hashes), list(model.views), model.units, list(model.free_space)
