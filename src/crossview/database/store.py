"""The geometric database: one SQLite file per model (plane family, views, sections, model history).

Adding a view is one transaction: the view's row (metadata, pose, content hash, and its
ranges or a path plus hash), its curve sections, and the fused model after it are written
together or not at all. SQLite's write-ahead log lets readers query while a writer adds;
a process killed at any moment leaves the file as it was before the add.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import math
import os
import sqlite3
import time
from pathlib import Path
from urllib.parse import quote

import numpy as np

from .._files import os_error
from .._workers import worker
from ..errors import FileFormatError, InputError
from ..model import CrossSectionModel
from ..model.carving import maps_from_state, maps_state
from ..rangeimage import RangeImage
from ..sections import ParallelPlanes, extract_sections
from ..sections.spec import family_from_dict

__all__ = ["ModelDatabase", "SCHEMA_VERSION", "FORMAT"]

FORMAT = "crossview-model"
SCHEMA_VERSION = 2
#: Version of the JSON shape of :meth:`ModelDatabase.info` ("crossview-info").
INFO_VERSION = 1

# Each view's free-space map is stored once, with the view (not in every later snapshot, which
# would grow with the square of the number of views).
_FREESPACE = """
CREATE TABLE freespace (
    seq INTEGER PRIMARY KEY REFERENCES views(seq),
    data BLOB NOT NULL                  -- .npz: free_meta, free_shape, free_q of this view's map
);
"""

_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE views (
    seq INTEGER PRIMARY KEY,            -- order of addition, 1, 2, ...
    name TEXT NOT NULL,
    hash TEXT NOT NULL UNIQUE,          -- content hash of ranges, pose and device
    units TEXT NOT NULL,
    device TEXT NOT NULL,               -- JSON, as in the range-image file's meta
    pose TEXT NOT NULL,                 -- JSON {"rotation", "translation"}
    noise TEXT,                         -- JSON or NULL
    max_range REAL,
    ranges BLOB,                        -- the range-image file's bytes (.npz), or NULL when referenced
    source_path TEXT,                   -- where the view came from
    source_hash TEXT,                   -- SHA-256 of that file's bytes
    added_at TEXT NOT NULL
);
CREATE TABLE sections (
    seq INTEGER NOT NULL REFERENCES views(seq),
    data BLOB NOT NULL                  -- .npz: offsets, plane, closed, ends, points (model frame)
);
CREATE TABLE snapshots (
    seq INTEGER PRIMARY KEY REFERENCES views(seq),
    data BLOB NOT NULL,                 -- .npz: CrossSectionModel.state() after this view, without free_*
    completeness REAL NOT NULL,
    closed_planes INTEGER NOT NULL,
    gaps INTEGER NOT NULL,
    volume REAL
);
""" + _FREESPACE

# Migrations from version v to v + 1.
_MIGRATIONS: dict[int, str] = {1: _FREESPACE}


def _npz(arrays: dict) -> bytes:
    """Arrays as a compressed .npz blob (the seed's database: 11.9 MB stored plain, 2.x MB so)."""
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def _unnpz(blob: bytes, what: str = "record") -> dict:
    """The arrays of a stored .npz blob; a damaged one is a one-line error naming ``what``."""
    try:
        with np.load(io.BytesIO(blob), allow_pickle=False) as f:
            return {k: f[k] for k in f.files}
    except Exception as exc:  # numpy and zipfile raise many types for damaged bytes
        raise FileFormatError(f"{what} is damaged ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})") from None


class ModelDatabase:
    """A crossview model database file.

    Use :meth:`create` for a new file and :meth:`open` for an existing one.
    """

    def __init__(self, path, conn: sqlite3.Connection):
        self.path = Path(path)
        self._conn = conn
        meta = dict(conn.execute("SELECT key, value FROM meta"))
        self.meta = meta
        try:
            self.planes = family_from_dict(json.loads(meta["planes"]), max_planes=None)  # (made with any --max-planes)
        except (KeyError, ValueError, InputError) as exc:
            raise FileFormatError(f"{self.path}: its plane family cannot be read ({exc})") from None
        self.units = meta.get("units") or None
        self._readonly = False
        # (seq, model) of this connection's last add: the next add continues from it when no
        # other process has added since (no reload of the state and of every view's map)
        self._fused: tuple[int, CrossSectionModel] | None = None

    # -- opening ---------------------------------------------------------------
    @classmethod
    def create(cls, path, planes, units: str | None = None, store_ranges: bool = True) -> "ModelDatabase":
        """A new, empty model file; refuses to overwrite an existing file."""
        p = Path(path)
        if p.is_dir():
            raise FileFormatError(f"{p}: is a folder, not a model file to create")
        if p.exists():
            raise FileFormatError(f"{p}: already exists (remove it, or add views to it)")
        if not p.parent.exists():
            raise FileFormatError(f"{p}: folder {p.parent} does not exist")
        family = planes.to_dict()
        tmp = p.with_name(f".{p.name}.creating")
        try:
            tmp.unlink(missing_ok=True)
            conn = sqlite3.connect(tmp)
            try:
                with conn:
                    conn.executescript(_SCHEMA)
                    conn.executemany("INSERT INTO meta VALUES (?, ?)", [
                        ("format", FORMAT), ("schema_version", str(SCHEMA_VERSION)),
                        ("planes", json.dumps(family)), ("units", units or ""),
                        ("store_ranges", "1" if store_ranges else "0"),
                        ("created_at", time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())),
                    ])
                conn.execute("PRAGMA journal_mode=WAL")
            finally:
                conn.close()
            tmp.replace(p)  # the file appears whole or not at all
        except (OSError, sqlite3.Error) as exc:
            cls.remove(tmp)
            if isinstance(exc, OSError):
                raise os_error(p, exc, "cannot create") from None
            raise FileFormatError(f"{p}: cannot create ({exc})") from None
        return cls.open(p)

    @staticmethod
    def remove(path) -> None:
        """Remove a model file (closed) and SQLite's working files beside it (-wal, -shm,
        -journal), as far as the file system lets: what cannot be removed stays, silently
        (used where a failed write takes back what it began)."""
        p = Path(path)
        for q in (p, p.with_name(p.name + "-wal"), p.with_name(p.name + "-shm"), p.with_name(p.name + "-journal")):
            try:
                q.unlink(missing_ok=True)
            except OSError:
                pass

    @classmethod
    def open(cls, path, readonly: bool = False) -> "ModelDatabase":
        p = Path(path)
        if not p.is_file():
            raise FileFormatError(f"{p}: model database not found")
        # (no header check by reading the file ourselves: closing any descriptor of it drops
        # every POSIX lock this process holds on it, those of its other SQLite connections too)
        conn, rows = cls._connect(p, readonly)
        if rows.get("format") != FORMAT:
            conn.close()
            raise FileFormatError(f"{p}: not a crossview model database (meta.format is {rows.get('format')!r})")
        version = int(rows.get("schema_version", "0"))
        if version > SCHEMA_VERSION:
            conn.close()
            raise FileFormatError(f"{p}: schema version {version} is newer than this crossview reads "
                                  f"({SCHEMA_VERSION}); upgrade crossview")
        if version < SCHEMA_VERSION and not readonly:
            with conn:
                for v in range(version, SCHEMA_VERSION):
                    conn.executescript(_MIGRATIONS[v])
                conn.execute("UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION),))
        db = cls(p, conn)
        db._readonly = readonly
        return db

    @staticmethod
    def _connect(p: Path, readonly: bool):
        """(connection, meta rows). Read-only use works in a read-only folder too: SQLite's
        write-ahead log wants to make its -shm file beside the database, and where it cannot,
        the file is opened as immutable (nothing can write it there)."""
        base = f"file:{quote(str(p.resolve()))}?mode={'ro' if readonly else 'rw'}"
        tries = [base, base + "&immutable=1"] if readonly else [base]
        for i, uri in enumerate(tries):
            conn = None
            try:
                conn = sqlite3.connect(uri, uri=True, timeout=30.0)
                return conn, dict(conn.execute("SELECT key, value FROM meta"))
            except sqlite3.DatabaseError as exc:
                if conn is not None:
                    conn.close()
                text = str(exc)
                if "file is not a database" in text:
                    raise FileFormatError(f"{p}: not a crossview model database (not an SQLite file)") from None
                if isinstance(exc, sqlite3.OperationalError) and "no such table" not in text:
                    if i + 1 < len(tries):
                        continue
                    raise FileFormatError(f"{p}: cannot open the model database ({text})") from None
                raise FileFormatError(f"{p}: not a crossview model database ({text})") from None
        raise AssertionError("unreachable")

    def close(self) -> None:
        """Close the file. The last connection to close checkpoints the write-ahead log into it
        and removes its -wal and -shm files, but SQLite does so only for a connection that may
        write: after a read-only connection, one that may is opened and closed at once where the
        files stay (still the last, it removes them; if another process has the file open, it
        does nothing). Nothing is forced: a forced checkpoint would wait for readers."""
        readonly = self._readonly
        self._conn.close()
        wal = self.path.with_name(self.path.name + "-wal")
        if readonly and wal.exists() and os.access(self.path, os.W_OK) and os.access(self.path.parent, os.W_OK):
            try:
                conn = sqlite3.connect(f"file:{quote(str(self.path.resolve()))}?mode=rw", uri=True, timeout=0.1)
                try:
                    conn.execute("PRAGMA query_only = 1")
                    conn.execute("SELECT 1 FROM meta").fetchone()
                finally:
                    conn.close()
            except sqlite3.Error:  # (busy or gone: the files stay for the next command)
                pass

    def snapshot(self):
        """A context in which every read sees one state of the file (one read transaction),
        however many adds other processes commit meanwhile."""
        db = self

        class _Read:
            def __enter__(self):
                db._conn.execute("BEGIN")
                return db

            def __exit__(self, *exc):
                db._conn.execute("COMMIT")

        return _Read()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- reading ---------------------------------------------------------------
    @property
    def view_count(self) -> int:
        return int(self._conn.execute("SELECT COUNT(*) FROM views").fetchone()[0])

    def model(self, seq: int | None = None) -> CrossSectionModel:
        """The fused model after view ``seq`` (default: the latest); empty before any view."""
        if seq is None:
            row = self._conn.execute("SELECT data, seq FROM snapshots ORDER BY seq DESC LIMIT 1").fetchone()
        else:
            row = self._conn.execute("SELECT data, seq FROM snapshots WHERE seq = ?", (int(seq),)).fetchone()
            if row is None:
                raise InputError(f"history: no view number {seq} in {self.path} (it has {self.view_count})")
        if row is None:
            return CrossSectionModel(self.planes, units=self.units)
        state = _unnpz(row[0], f"{self.path}: the model snapshot after view {row[1]}")
        if "free_meta" not in state:  # the maps of the views up to this one, from their own rows
            maps = [m for (s, blob) in self._conn.execute(
                "SELECT seq, data FROM freespace WHERE seq <= ? ORDER BY seq", (int(row[1]),))
                for m in maps_from_state(_unnpz(blob, f"{self.path}: the free-space map of view {s}"))]
            state.update(maps_state(maps))
        try:
            return CrossSectionModel.from_state(self.planes, state)
        except (KeyError, ValueError, IndexError, TypeError) as exc:
            raise FileFormatError(f"{self.path}: the model snapshot after view {row[1]} is damaged "
                                  f"({type(exc).__name__}: {exc})") from None

    def info(self) -> dict:
        """What ``crossview info --json`` prints (format "crossview-info", docs/database.md): views,
        planes, curves, gaps, completeness, volume and its bounds (null where unbounded: JSON has
        no infinity), surface area, units, bytes and points of the latest model."""
        model = self.model()
        parallel = isinstance(self.planes, ParallelPlanes)
        curves = sum(len(model[k]) for k in range(len(model)))
        closed = sum(c.closed for k in range(len(model)) for c in model[k])
        lo, hi = model.volume_bounds if len(model) and parallel else (None, None)
        lo, hi = (None if v is None or not math.isfinite(v) else v for v in (lo, hi))
        # the mesh's area once complete (computed here, not at every add), a low estimate before
        area = model.surface_area if parallel and self.view_count else None
        return {"format": "crossview-info", "version": INFO_VERSION, "model": str(self.path),
                "views": self.view_count, "planes": len(model), "curves": curves, "closed_curves": closed,
                "closed_planes": model.closed_planes, "gaps": len(model.gaps()), "completeness": model.completeness,
                "complete": model.complete, "volume": model.volume if parallel else None, "volume_bounds": [lo, hi],
                "surface_area": area, "units": model.units or self.units or "", "bytes": model.nbytes,
                "points": model.num_points}

    def history(self) -> list[dict]:
        rows = self._conn.execute(
            "SELECT v.seq, v.name, v.hash, v.added_at, s.completeness, s.closed_planes, s.gaps, s.volume "
            "FROM views v JOIN snapshots s ON s.seq = v.seq ORDER BY v.seq").fetchall()
        keys = ("seq", "view", "hash", "added_at", "completeness", "closed_planes", "gaps", "volume")
        return [dict(zip(keys, r)) for r in rows]

    def has_view(self, view_hash: str) -> bool:
        return self._conn.execute("SELECT 1 FROM views WHERE hash = ?", (view_hash,)).fetchone() is not None

    def sections_of(self, seq: int) -> dict:
        row = self._conn.execute("SELECT data FROM sections WHERE seq = ?", (int(seq),)).fetchone()
        if row is None:
            raise InputError(f"sections: no view number {seq} in {self.path}")
        d = _unnpz(row[0], f"{self.path}: the sections of view {seq}")
        if "points" not in d:  # (stored as plane coordinates; files before 2026-12-16 hold the 3-D points)
            plane = np.repeat(d["plane"], np.diff(d["offsets"]))
            q = d["points2d"].astype(np.float64)
            d["points"] = np.empty((len(q), 3))
            for k in np.unique(plane):
                d["points"][plane == k] = self.planes[int(k)].to_3d(q[plane == k])
        return d

    def stored_view(self, seq: int) -> RangeImage:
        """The range image of view ``seq``, from its stored bytes or its referenced file (hash checked)."""

        row = self._conn.execute("SELECT ranges, source_path, source_hash FROM views WHERE seq = ?",
                                 (int(seq),)).fetchone()
        if row is None:
            raise InputError(f"view: no view number {seq} in {self.path}")
        blob, src, src_hash = row
        if blob is None:
            data = Path(src).read_bytes() if src and Path(src).is_file() else None
            if data is None or hashlib.sha256(data).hexdigest() != src_hash:
                raise FileFormatError(f"{src}: the referenced view file is missing or changed since it was added")
            blob = data
        tmp = io.BytesIO(blob)
        from ..rangeimage import view_from_npz

        return view_from_npz(tmp, f"{self.path} view {seq}")

    # -- writing ---------------------------------------------------------------
    def add(self, view: RangeImage, source: Path | None = None, store_ranges: bool | None = None):
        """Fuse one view and record it, in one transaction. Returns the model's UpdateSummary.

        A view already in the file (same content hash) is recognised and skipped.
        """
        if not isinstance(view, RangeImage):
            raise InputError(f"view: expected a RangeImage, got {type(view).__name__}")
        if self.units and view.units != self.units:
            raise InputError(f"view {view.name!r}: units {view.units!r} differ from the model's {self.units!r}")
        store = (self.meta.get("store_ranges", "1") == "1") if store_ranges is None else store_ranges
        if not store and source is None:
            raise InputError("add: a view kept by reference needs its source file")
        key = CrossSectionModel.view_hash(view)
        # The view's own record (its ranges and beam grid compressed: a real scan's 60 ms,
        # whatever the model holds) is made on a helper thread while this one fuses (zlib
        # releases the GIL); not for a view the file holds already, which is skipped.
        record = None if self.has_view(key) else worker("store").submit(view_record, view, key, None, source, store)
        fused = self._fused
        self._fused = None  # until this add commits
        # The write lock first: another process's add waits here until this one commits, and
        # this one fuses onto the latest snapshot inside the same transaction (fusing first and
        # writing after let two concurrent adds each write a model holding one view).
        with self._adding(view.name) as conn:
            last = int(conn.execute("SELECT COALESCE(MAX(seq), 0) FROM views").fetchone()[0])
            model = fused[1] if fused is not None and fused[0] == last else self.model()
            if self.has_view(key):
                if record is not None:  # (another process added it meanwhile)
                    record.cancel()
                self._fused = fused
                from ..model import UpdateSummary

                return UpdateSummary(view.name, True, 0.0, 0.0, 0, 0.0, 0, model.completeness)
            sections = extract_sections(view, self.planes)
            maps_before = len(model.free_space)
            summary = model.update(view, sections)
            new_maps = list(model.free_space[maps_before:])
            seq = last + 1
            rec = record.result() if record is not None else view_record(view, key, None, source, store)
            _insert_view(conn, seq, rec, _sections_arrays(sections),
                         maps_state(new_maps) if new_maps else None, model)
            if not self.units:
                conn.execute("UPDATE meta SET value = ? WHERE key = 'units'", (view.units,))
        self._fused = (seq, model)
        self._note_units(view.units)
        return summary

    @contextlib.contextmanager
    def _adding(self, name: str):
        """One write transaction for adding view ``name``: committed when the block ends
        (returns included), rolled back on any error, the file then unchanged."""
        conn = self._conn
        try:
            conn.execute("BEGIN IMMEDIATE")
            yield conn
            conn.execute("COMMIT")
        except sqlite3.OperationalError as exc:
            _rollback(conn)
            raise FileFormatError(f"{self.path}: cannot add view {name!r} ({exc}); the file is unchanged") from None
        except BaseException:
            _rollback(conn)
            raise

    def _note_units(self, units: str) -> None:
        """The file's units, fixed by its first view (written in that view's transaction)."""
        if not self.units:
            self.units = units
            self.meta["units"] = units

    def add_fused(self, record: dict, free_map, model) -> None:
        """Record a view fused elsewhere (crossview.distributed): its ``record`` (from
        :func:`view_record`, made where the view was read), its free-space map and the model
        after it, in one transaction. The model must be this file's latest plus that view."""
        self._fused = None
        with self._adding(record["name"]) as conn:
            last = int(conn.execute("SELECT COALESCE(MAX(seq), 0) FROM views").fetchone()[0])
            if len(model.views) != last + 1:
                raise InputError(f"{self.path}: the fused model holds {len(model.views)} views, the file {last}: "
                                 f"it is not this file's model plus one view")
            _insert_view(conn, last + 1, record, record["sections"],
                         maps_state([free_map]) if free_map is not None else None, model)
            if not self.units:
                conn.execute("UPDATE meta SET value = ? WHERE key = 'units'", (record["units"],))
        self._fused = (last + 1, model)
        self._note_units(record["units"])

    def truncated_copy(self, seq: int, path) -> "ModelDatabase":
        """A new file holding views 1..seq and the model after them (history restore)."""
        if not 0 <= seq <= self.view_count:
            raise InputError(f"history: view number must lie in 0..{self.view_count}, got {seq}")
        p = Path(path)
        if p.exists():
            raise FileFormatError(f"{p}: already exists")
        tmp = p.with_name(f".{p.name}.restoring")
        tmp.unlink(missing_ok=True)
        dst = sqlite3.connect(tmp)
        with dst:
            self._conn.backup(dst)
        with dst:
            for table in ("sections", "snapshots", "freespace", "views"):
                dst.execute(f"DELETE FROM {table} WHERE seq > ?", (int(seq),))
        dst.execute("VACUUM")
        dst.close()
        tmp.replace(p)
        return ModelDatabase.open(p)


def _rollback(conn) -> None:
    # SQLite may already have rolled back itself (a full disk does that).
    if conn.in_transaction:
        try:
            conn.execute("ROLLBACK")
        except sqlite3.OperationalError:
            pass


def _view_bytes(view: RangeImage) -> bytes:
    from ..rangeimage import view_arrays

    return _npz(view_arrays(view))


def _sections_arrays(sections) -> dict:
    """A view's sections as stored: its curve table's offsets, plane, closed, ends (EndReason
    codes) and plane coordinates (float32, as the model keeps its own; the modeling-frame
    points follow from the planes)."""
    t = sections.table
    return {"offsets": t.offsets.astype(np.int64), "plane": t.plane.astype(np.int32), "closed": t.closed,
            "ends": t.ends.astype(np.int8), "points2d": np.asarray(t.points2d, np.float32)}


def view_record(view: RangeImage, key: str, sections, source: Path | None = None, store: bool | None = None) -> dict:
    """What the views table keeps of a view: its name, hash, units, device, pose, noise and
    range limit, and its ranges (``store``; default: when no ``source`` file keeps them) or
    the source file's path and hash; with ``sections``, their stored arrays too."""
    store = source is None if store is None else store
    rec = {"name": view.name, "hash": key, "units": view.units, "device": json.dumps(view.device.to_dict()),
           "pose": json.dumps(view.pose.to_dict()),
           "noise": None if view.noise is None else json.dumps(view.noise.to_dict()),
           "max_range": None if not np.isfinite(view.max_range) else view.max_range,
           "ranges": _view_bytes(view) if store else None,
           "source_path": None if source is None else str(Path(source).resolve()),
           "source_hash": None if source is None else hashlib.sha256(Path(source).read_bytes()).hexdigest()}
    if sections is not None:
        rec["sections"] = _sections_arrays(sections)
    return rec


def _snapshot_state(model) -> dict:
    """The model's state as a snapshot stores it: without the free-space maps (each view's
    own map is stored with its view)."""
    state = model.state()
    for key in ("free_meta", "free_shape", "free_q"):
        state.pop(key)
    return state


def _insert_view(conn, seq: int, rec: dict, sections: dict, free_map: dict | None, model) -> None:
    """Write view ``seq``: its record, its sections' and free-space map's arrays, and the
    snapshot of ``model`` after it, with the snapshot's figures."""
    # The arrays are compressed on a helper thread while this one works out the model's
    # completeness (the snapshot's 20-30 ms and the figures' as long, one beside the other).
    pool = worker("store")
    blobs = [pool.submit(_npz, a) if a is not None else None for a in (sections, free_map, _snapshot_state(model))]
    figures = (model.completeness, model.closed_planes, len(model.gaps()),
               model.volume if isinstance(model.planes, ParallelPlanes) else None)  # (a volume needs parallel planes)
    sec_blob, free_blob, state_blob = (None if b is None else b.result() for b in blobs)
    conn.execute(
        "INSERT INTO views (seq, name, hash, units, device, pose, noise, max_range, ranges, source_path, "
        "source_hash, added_at) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
        (seq, rec["name"], rec["hash"], rec["units"], rec["device"], rec["pose"], rec["noise"], rec["max_range"],
         rec["ranges"], rec["source_path"], rec["source_hash"], time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())))
    conn.execute("INSERT INTO sections VALUES (?, ?)", (seq, sec_blob))
    if free_blob is not None:
        conn.execute("INSERT INTO freespace VALUES (?, ?)", (seq, free_blob))
    conn.execute("INSERT INTO snapshots VALUES (?, ?, ?, ?, ?, ?)", (seq, state_blob, *figures))
