"""The model database: transactions, kills, concurrent readers, history, bad input, JSON shapes."""

import hashlib
import json
from importlib import resources
import random
import shutil
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import jsonschema
import numpy as np
import pytest

import crossview as cv
from crossview.cli.main import main
from crossview.database import ModelDatabase
from conftest import spherical_sensor

SCHEMAS = Path(str(resources.files("crossview") / "schemas"))  # (as installed: the wheel ships them)
PLANES = cv.ParallelPlanes.from_range([0, 0, 1], -12.0, 12.0, 3.0)


def small_views():
    objects = [("ball", cv.sphere([0, 0, 0], 25)), ("block", cv.box([0, 0, -15], [30, 30, 10]))]
    sensors = []
    for k, a in enumerate((0.0, 120.0, 240.0)):
        p = 200.0 * np.array([np.cos(np.radians(a)), np.sin(np.radians(a)), 0.15])
        sensors.append(spherical_sensor(p, [0, 0, 0], rows=160, cols=160, alpha=(-10, 10), beta=(-10, 10),
                                        name=f"v{k}"))
    return cv.Scene(objects, sensors).scan()


@pytest.fixture(scope="module")
def views():
    return small_views()


@pytest.fixture(scope="module")
def view_files(views, tmp_path_factory):
    d = tmp_path_factory.mktemp("views")
    paths = []
    for v in views:
        p = d / f"{v.name}.npz"
        v.save(p)
        paths.append(p)
    return paths


def digest(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def states_equal(a, b):
    sa, sb = a.state(), b.state()
    return all(np.array_equal(sa[k], sb[k]) for k in sa)


def test_add_info_and_history_restore(views, tmp_path):
    db = ModelDatabase.create(tmp_path / "m.db", PLANES)
    for v in views:
        db.add(v)
    assert db.view_count == 3 and db.add(views[1]).skipped and db.view_count == 3
    assert [r["view"] for r in db.history()] == ["v0", "v1", "v2"]
    for n in range(1, 4):
        direct = cv.CrossSectionModel(PLANES)
        for v in views[:n]:
            direct.update(v)
        assert states_equal(db.model(n), direct)
        restored = db.truncated_copy(n, tmp_path / f"r{n}.db")
        assert restored.view_count == n and states_equal(restored.model(), direct)
        restored.close()
    # the stored ranges come back bit for bit
    assert db.stored_view(2).ranges.tobytes() == views[1].ranges.tobytes()
    db.close()


def test_views_by_reference(views, view_files, tmp_path):
    assert main(["new", str(tmp_path / "r.db"), "--planes", "z:-12:12:3", "--reference"]) == 0
    assert main(["add", str(tmp_path / "r.db"), str(view_files[0]), "-q"]) == 0
    with ModelDatabase.open(tmp_path / "r.db") as db:
        assert db._conn.execute("SELECT ranges FROM views").fetchone()[0] is None
        assert db.stored_view(1).ranges.tobytes() == views[0].ranges.tobytes()


ADD_SCRIPT = r"""
import sys, time
from crossview.database import ModelDatabase
from crossview.rangeimage import load_view
view = load_view(sys.argv[2])
# warm the compiled kernels and time a whole add on a throwaway copy, so that the
# parent can spread its kills over the real add (copied before this process opens the model:
# closing a copy's descriptor of the file would drop this process's SQLite locks on it)
import shutil, tempfile, os
for k in range(2):  # the first add warms up, the second is timed
    scratch = os.path.join(tempfile.mkdtemp(), "warm.db")
    shutil.copy(sys.argv[1], scratch)
    t = time.perf_counter()
    ModelDatabase.open(scratch).add(view)
print("READY", time.perf_counter() - t, flush=True)
db = ModelDatabase.open(sys.argv[1])
db.add(view)
print("DONE", flush=True)
"""


def test_kill_during_add_leaves_before_or_after(views, view_files, tmp_path):
    template = tmp_path / "template.db"
    with ModelDatabase.create(template, PLANES) as db:
        db.add(views[0])
    before = ModelDatabase.open(template, readonly=True)
    before_state = before.model()
    before.close()
    after = cv.CrossSectionModel(PLANES)
    after.update(views[0])
    after.update(views[1])
    script = tmp_path / "add.py"
    script.write_text(ADD_SCRIPT)
    rng = random.Random(7)
    outcomes = {"before": 0, "after": 0}
    for trial in range(20):
        path = tmp_path / f"t{trial}.db"
        shutil.copy(template, path)
        proc = subprocess.Popen([sys.executable, str(script), str(path), str(view_files[1])],
                                stdout=subprocess.PIPE, text=True)
        ready, duration = proc.stdout.readline().split()
        assert ready == "READY"
        time.sleep(rng.uniform(0.0, 1.6 * float(duration)))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        conn = sqlite3.connect(path)
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        conn.close()
        with ModelDatabase.open(path) as db:
            n = db.view_count
            model = db.model()
            if n == 1:
                assert states_equal(model, before_state)
                outcomes["before"] += 1
            else:
                assert n == 2 and states_equal(model, after)
                outcomes["after"] += 1
            db.add(views[2])  # the next add works
            assert db.view_count == n + 1
    assert sum(outcomes.values()) == 20 and outcomes["before"] >= 1 and outcomes["after"] >= 1, outcomes


def test_concurrent_reader_during_adds(views, view_files, tmp_path):
    path = tmp_path / "c.db"
    ModelDatabase.create(path, PLANES).close()
    script = tmp_path / "add.py"
    script.write_text(ADD_SCRIPT.replace("db.add(view)", "db.add(view)\nimport time; time.sleep(0.05)"))
    errors, seen = [], set()
    stop = threading.Event()

    def reader():
        while not stop.is_set():
            try:
                with ModelDatabase.open(path, readonly=True) as db, db.snapshot():
                    n = db.view_count
                    h = len(db.history())
                    db.model()
                    if n != h:
                        errors.append(f"views {n} != snapshots {h}")
                    seen.add(n)
            except Exception as exc:  # any error at all is a failure here
                errors.append(repr(exc))

    t = threading.Thread(target=reader)
    t.start()
    try:
        for f in view_files:
            out = subprocess.run([sys.executable, str(script), str(path), str(f)], capture_output=True, text=True)
            assert out.returncode == 0, out.stderr
    finally:
        stop.set()
        t.join()
    assert not errors, errors[:3]
    assert max(seen) >= 2


def run_cli(args, capsys):
    code = main(args)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_bad_input_never_damages_the_database(views, view_files, tmp_path, capsys):
    path = tmp_path / "m.db"
    assert main(["new", str(path), "--planes", "z:-12:12:3"]) == 0
    assert main(["add", str(path), str(view_files[0]), "-q"]) == 0
    capsys.readouterr()
    good = digest(path)
    bad = tmp_path / "bad"
    bad.mkdir()
    # truncated view file
    raw = view_files[1].read_bytes()
    (bad / "trunc.npz").write_bytes(raw[: len(raw) // 3])
    # units differ
    m = views[1]
    cv.RangeImage(m.ranges, m.device, m.pose, units="m", name="metres").save(bad / "metres.npz")
    # NaN pose and non-rigid pose
    for name, rot, tr in (("nanpose", np.eye(3), [0, np.nan, 0]), ("shear", [[1, 0.2, 0], [0, 1, 0], [0, 0, 1]], [0, 0, 0])):
        with np.load(view_files[1]) as f:
            arrays = {k: f[k] for k in f.files}
        meta = json.loads(str(arrays["meta"]))
        meta["pose"] = {"rotation": np.asarray(rot, float).tolist(), "translation": [float(x) for x in tr]}
        arrays["meta"] = np.array(json.dumps(meta).replace("NaN", "NaN"))
        np.savez(bad / f"{name}.npz", **arrays)
    cases = [
        (["add", str(path), str(bad / "trunc.npz")], "trunc.npz"),
        (["add", str(path), str(bad / "metres.npz")], "units 'm' differ"),
        (["add", str(path), str(bad / "nanpose.npz")], "nanpose.npz"),
        (["add", str(path), str(bad / "shear.npz")], "not a proper rotation"),
        (["add", str(path), str(view_files[1]), str(bad / "trunc.npz")], "trunc.npz"),  # nothing added at all
    ]
    for args, message in cases:
        code, out, err = run_cli(args, capsys)
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1 and message in lines[0] and "Traceback" not in err, (args, err)
        assert digest(path) == good
    # not a database, not a crossview database, a newer schema
    (tmp_path / "text.db").write_text("hello")
    code, _, err = run_cli(["info", str(tmp_path / "text.db")], capsys)
    assert code == 2 and "not a crossview model database" in err
    other = tmp_path / "other.db"
    sqlite3.connect(other).execute("CREATE TABLE t (x)").connection.close()
    code, _, err = run_cli(["add", str(other), str(view_files[0])], capsys)
    assert code == 2 and "not a crossview model database" in err
    newer = tmp_path / "newer.db"
    shutil.copy(path, newer)
    conn = sqlite3.connect(newer)
    with conn:
        conn.execute("UPDATE meta SET value = '99' WHERE key = 'schema_version'")
    conn.close()
    newer_digest = digest(newer)
    code, _, err = run_cli(["add", str(newer), str(view_files[1])], capsys)
    assert code == 2 and "newer than this crossview reads" in err and digest(newer) == newer_digest
    code, _, err = run_cli(["new", str(path), "--planes", "z:0:1:1"], capsys)
    assert code == 2 and "already exists" in err and digest(path) == good


def test_full_disk_rolls_back(views, tmp_path):
    path = tmp_path / "full.db"
    with ModelDatabase.create(path, PLANES) as db:
        db.add(views[0])
    good = digest(path)
    with ModelDatabase.open(path) as db:
        pages = db._conn.execute("PRAGMA page_count").fetchone()[0]
        db._conn.execute(f"PRAGMA max_page_count = {pages + 2}")  # no room for another view
        with pytest.raises(cv.FileFormatError, match="full"):
            db.add(views[1])
        assert db.view_count == 1
    conn = sqlite3.connect(path)
    assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    conn.close()
    with ModelDatabase.open(path) as db:
        assert db.view_count == 1 and states_equal(db.model(), ModelDatabase.open(path).model())
    del good


def test_json_shapes_and_exports(views, view_files, tmp_path, capsys):
    path = tmp_path / "m.db"
    code, out, _ = run_cli(["model", *map(str, view_files), "--planes", "z:-12:12:3", "-o", str(path), "-q"], capsys)
    assert code == 0
    code, out, _ = run_cli(["info", str(path), "--json"], capsys)
    info = json.loads(out)
    jsonschema.validate(info, json.loads((SCHEMAS / "info.schema.json").read_text()))
    with ModelDatabase.open(path) as db:
        model = db.model()
    assert info["views"] == 3 and info["planes"] == len(PLANES) and info["complete"] == model.complete
    assert info["volume"] == model.volume and info["units"] == "mm" and info["bytes"] == model.nbytes
    code, out, _ = run_cli(["gaps", str(path), "--json"], capsys)
    jsonschema.validate(json.loads(out), json.loads((SCHEMAS / "gaps.schema.json").read_text()))
    contours = tmp_path / "c.json"
    mesh = tmp_path / "m.obj"
    points = tmp_path / "p.ply"
    assert main(["export", str(path), "--contours", str(contours), "--mesh", str(mesh), "--points", str(points)]) == 0
    data = json.loads(contours.read_text())
    jsonschema.validate(data, json.loads((SCHEMAS / "contours.schema.json").read_text()))
    assert data["complete"] and len(data["planes"]) == len(PLANES)
    for p in data["planes"]:
        for c in p["curves"]:
            pts = np.array(c["points"])
            assert not np.allclose(pts[0], pts[-1])  # closed curves do not repeat their first point
            assert np.allclose(pts[:, 2], p["origin"][2])
    import trimesh

    assert trimesh.load(mesh).is_watertight
    assert main(["show", str(path), "-o", str(tmp_path / "s.png")]) == 0
    assert main(["show", str(path), "-o", str(tmp_path / "t.png"), "--azimuth", "30", "--elevation", "0",
                 "--size", "320x240"]) == 0
    from PIL import Image

    assert Image.open(tmp_path / "t.png").size == (320, 240)
    assert Image.open(tmp_path / "s.png").size == (800, 600)
    for bad in (["--size", "12x9000"], ["--size", "wide"], ["--elevation", "nan"]):
        code, _, err = run_cli(["show", str(path), "-o", str(tmp_path / "u.png"), *bad], capsys)
        assert code == 2 and len(err.strip().splitlines()) == 1 and not (tmp_path / "u.png").exists()
    code, out, _ = run_cli(["history", str(path)], capsys)
    assert code == 0 and len(out.strip().splitlines()) == 3
    assert main(["history", str(path), "--restore", "1", "-o", str(tmp_path / "h1.db")]) == 0
    with ModelDatabase.open(tmp_path / "h1.db") as db:
        assert db.view_count == 1


def test_empty_model_info_is_valid_json(tmp_path, capsys):
    path = tmp_path / "e.db"
    assert main(["new", str(path), "--planes", "z:0:10:5"]) == 0
    capsys.readouterr()
    code, out, _ = run_cli(["info", str(path), "--json"], capsys)
    info = json.loads(out)
    jsonschema.validate(info, json.loads((SCHEMAS / "info.schema.json").read_text()))
    assert info["views"] == 0 and info["volume"] is None and info["volume_bounds"][1] is None


def test_help_has_examples(capsys):
    for cmd in ("new", "add", "info", "gaps", "history", "export", "show", "model", "fuse", "sections", "simulate"):
        with pytest.raises(SystemExit):
            main([cmd, "--help"])
        assert "example" in capsys.readouterr().out


def test_older_schema_is_migrated(views, tmp_path, monkeypatch):
    import crossview.database.store as store

    path = tmp_path / "old.db"
    with ModelDatabase.create(path, PLANES) as db:
        db.add(views[0])
    monkeypatch.setattr(store, "SCHEMA_VERSION", 3)
    monkeypatch.setitem(store._MIGRATIONS, 2, "ALTER TABLE views ADD COLUMN operator TEXT;")
    with store.ModelDatabase.open(path) as db:
        assert db._conn.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()[0] == "3"
        cols = [r[1] for r in db._conn.execute("PRAGMA table_info(views)")]
        assert "operator" in cols and db.view_count == 1


def test_version_1_file_gains_the_free_space_table(views, tmp_path):
    """A version-1 file (no free-space maps) opens, keeps its model, and takes more views."""
    import sqlite3

    path = tmp_path / "v1.db"
    with ModelDatabase.create(path, PLANES) as db:
        db.add(views[0])
        before = db.model().state()
    conn = sqlite3.connect(path)
    with conn:
        conn.execute("DROP TABLE freespace")
        conn.execute("UPDATE meta SET value = '1' WHERE key = 'schema_version'")
    conn.close()
    with ModelDatabase.open(path) as db:
        old = db.model()
        assert old.free_space == () and np.array_equal(old.state()["pts"], before["pts"])
        db.add(views[1])
        assert len(db.model().free_space) == 1  # the new view's map; the old view left none


def test_free_space_maps_stored_once_per_view(views, tmp_path):
    path = tmp_path / "maps.db"
    with ModelDatabase.create(path, PLANES) as db:
        for v in views:
            db.add(v)
        rows = db._conn.execute("SELECT COUNT(*) FROM freespace").fetchone()[0]
        model = db.model()
        first = db.model(1)
    assert rows == len(views) == len(model.free_space)
    assert len(first.free_space) == 1
    direct = cv.CrossSectionModel(PLANES)
    for v in views:
        direct.update(v)
    assert all(np.array_equal(a.q, b.q) for a, b in zip(model.free_space, direct.free_space))


def _four_views():
    objects = [("ball", cv.sphere([0, 0, 0], 25)), ("block", cv.box([0, 0, -15], [30, 30, 10]))]
    sensors = []
    for k, a in enumerate((0.0, 90.0, 180.0, 270.0)):
        p = 200.0 * np.array([np.cos(np.radians(a)), np.sin(np.radians(a)), 0.15])
        sensors.append(spherical_sensor(p, [0, 0, 0], rows=120, cols=120, alpha=(-10, 10), beta=(-10, 10),
                                        name=f"w{k}"))
    return cv.Scene(objects, sensors).scan()


def test_concurrent_adds_serialise_and_lose_nothing(tmp_path):
    """Four `crossview add` processes on one database at once: every view is in the model,
    which equals the model of the same views added one after the other in the order they
    committed; the same view added twice at once is added once, the other add skips it."""
    views = _four_views()
    files = []
    for v in views:
        v.save(tmp_path / f"{v.name}.npz")
        files.append(tmp_path / f"{v.name}.npz")
    path = tmp_path / "m.db"
    ModelDatabase.create(path, PLANES).close()
    cmd = [sys.executable, "-m", "crossview", "add", str(path)]
    procs = [subprocess.Popen(cmd + [str(f)], stdout=subprocess.PIPE, stderr=subprocess.PIPE) for f in files]
    procs.append(subprocess.Popen(cmd + [str(files[0])], stdout=subprocess.PIPE, stderr=subprocess.PIPE))
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0] * 5, [o[1].decode() for o in outs]
    assert sum("skipped" in o[1].decode() for o in outs) == 1
    with ModelDatabase.open(path) as db:
        order = [r["view"] for r in db.history()]
        got = db.model()
    assert sorted(order) == sorted(v.name for v in views)
    # the same views, one add after the other, each from the file as a new process would read it
    seq_path = tmp_path / "seq.db"
    ModelDatabase.create(seq_path, PLANES).close()
    by_name = {v.name: v for v in views}
    for name in order:
        with ModelDatabase.open(seq_path) as db:
            db.add(by_name[name])
    with ModelDatabase.open(seq_path) as db:
        assert states_equal(got, db.model())
    assert got.num_points > 0 and len(got.views) == 4


def test_a_model_file_is_compact_and_stands_alone(tmp_path, capsys):
    """The seed's three 512 x 512 views in under 3 MB (compressed blobs, sections in plane
    coordinates), and no write-ahead-log file beside it after any command."""
    seed = Path(__file__).parent.parent / "examples" / "seed.toml"
    path = tmp_path / "seed.db"
    assert main(["model", str(seed), "--planes", "z:0.25:59.75:0.5", "-o", str(path), "-q"]) == 0
    assert path.stat().st_size < 3_000_000
    for args in (["info", str(path)], ["gaps", str(path), "--json"], ["history", str(path)],
                 ["export", str(path), "--points", str(tmp_path / "p.ply")]):
        assert main(args + ["-q"]) == 0
        assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("seed.db")) == ["seed.db"], args
    with ModelDatabase.open(path, readonly=True) as db:
        d = db.sections_of(1)
        view = db.stored_view(1)
    sections = cv.extract_sections(view, db.planes)
    assert np.array_equal(d["offsets"], sections.table.offsets)
    assert np.abs(d["points"] - sections.table.points).max() < 1e-5  # (float32 plane coordinates, mm)


def _rows(path):
    """Every stored byte of a model file but the times of addition."""
    with sqlite3.connect(path) as conn:
        return [conn.execute(f"SELECT * FROM {t} ORDER BY seq").fetchall() for t in ("sections", "freespace", "snapshots")] \
            + [conn.execute("SELECT seq, name, hash, device, pose, ranges FROM views ORDER BY seq").fetchall()]


def test_the_helper_thread_writes_what_the_calling_thread_would(views, tmp_path, monkeypatch):
    """An add compresses its arrays on a helper thread while it fuses; run inline
    (CROSSVIEW_THREADS=1) the file holds the same bytes."""
    from crossview import _workers

    with ModelDatabase.create(tmp_path / "threads.db", PLANES) as db:
        for v in views:
            db.add(v)
    monkeypatch.setenv("CROSSVIEW_THREADS", "1")
    _workers.worker.cache_clear()
    try:
        assert isinstance(_workers.worker("store"), _workers._Inline)
        with ModelDatabase.create(tmp_path / "inline.db", PLANES) as db:
            for v in views:
                db.add(v)
    finally:
        monkeypatch.delenv("CROSSVIEW_THREADS")
        _workers.worker.cache_clear()
    assert _rows(tmp_path / "threads.db") == _rows(tmp_path / "inline.db")


def test_a_view_already_in_the_file_is_skipped_without_its_record(views, tmp_path, monkeypatch):
    import crossview.database.store as store

    made = []
    real = store.view_record
    monkeypatch.setattr(store, "view_record", lambda *a, **k: made.append(a[0].name) or real(*a, **k))
    with ModelDatabase.create(tmp_path / "again.db", PLANES) as db:
        db.add(views[0])
        again = db.add(views[0])
        assert again.skipped and db.view_count == 1
    assert made == [views[0].name]  # (its ranges compressed once, for the add that wrote them)
