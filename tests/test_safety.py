"""Nothing lost, nothing overwritten, nothing written outside the output folder: names as
paths, collisions, full disks, read-only folders, values frozen after they are checked."""

import errno
import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import crossview as cv
import crossview._files as files
from crossview.cli.main import main
from crossview.database import ModelDatabase

SCENE = """
[[object]]
name = "ball"
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 20.0

[[sensor]]
name = "{name}"
type = "spherical"
position = [0.0, -200.0, 0.0]
look_at = [0.0, 0.0, 0.0]
rows = 24
cols = 24
alpha = [-8.0, 8.0]
beta = [-8.0, 8.0]
"""


def _all_files(root):
    return sorted(str(p.relative_to(root)) for p in Path(root).rglob("*")
                  if p.is_file() and not p.name.endswith(("-wal", "-shm")))


@pytest.mark.parametrize("name", ["../victim/precious", "/tmp/abs/precious", "..", "a/b\\c:d"])
def test_a_sensor_name_never_leaves_the_output_folder(tmp_path, name, capsys):
    (tmp_path / "victim").mkdir()
    (tmp_path / "victim" / "precious.npz").write_bytes(b"keep me")
    (tmp_path / "scene.toml").write_text(SCENE.format(name=name.replace("\\", "\\\\")))
    assert main(["simulate", str(tmp_path / "scene.toml"), "-o", str(tmp_path / "out"), "-q"]) == 0
    written = _all_files(tmp_path / "out")
    assert len(written) == 1 and "/" not in written[0] and written[0].endswith(".npz")
    assert (tmp_path / "victim" / "precious.npz").read_bytes() == b"keep me"
    assert sorted(_all_files(tmp_path)) == sorted(["scene.toml", "victim/precious.npz", f"out/{written[0]}"])
    assert cv.load_view(tmp_path / "out" / written[0]).name == name  # the view keeps its name


def test_a_camera_files_name_never_leaves_the_output_folder(tmp_path):
    src = Path(__file__).parent / "adversarial" / "depth"
    for ext in (".png", ".json"):
        shutil.copy(src / f"name_path{ext}", tmp_path / f"frame{ext}")
    assert main(["import", str(tmp_path / "frame.png"), "-o", str(tmp_path / "out")]) == 0
    assert _all_files(tmp_path / "out") == ["victim_precious.npz"]
    assert not (tmp_path.parent / "victim").exists()


def test_two_inputs_of_one_name_are_two_files(tmp_path, capsys):
    (tmp_path / "scene.toml").write_text(SCENE.format(name="scan"))
    assert main(["simulate", str(tmp_path / "scene.toml"), "-o", str(tmp_path / "sim"), "-q", "--ply"]) == 0
    for d in ("d1", "d2"):
        (tmp_path / d).mkdir()
        shutil.copy(tmp_path / "sim" / "scan.ply", tmp_path / d / "scan.ply")
    capsys.readouterr()
    assert main(["import", str(tmp_path / "d1" / "scan.ply"), str(tmp_path / "d2" / "scan.ply"),
                 "-o", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert _all_files(tmp_path / "out") == ["scan-2.npz", "scan.npz"]
    assert out.startswith("2 range images written")
    # a .conf listing one scan twice: two files, and the count says two
    (tmp_path / "twice.conf").write_text("bmesh d1/scan.ply 0 0 0 0 0 0 1\nbmesh d1/scan.ply 1 0 0 0 0 0 1\n")
    assert main(["import", str(tmp_path / "twice.conf"), "-o", str(tmp_path / "conf")]) == 0
    assert _all_files(tmp_path / "conf") == ["scan-2.npz", "scan.npz"]
    assert capsys.readouterr().out.startswith("2 range images written")


def test_unique_names_are_safe_and_distinct():
    assert files.unique_names(["a", "a", "A", "../a", ".hidden", "", "x/y", "../../victim/precious", "a..b"]) == [
        "a", "a-2", "A-3", "a-4", "hidden", "view", "x_y", "victim_precious", "a_b"]


def _disk_full_after(monkeypatch, n_files):
    """Every atomic write fails with ENOSPC once n_files were written whole."""
    state = {"left": n_files}
    real = os.fdopen

    class Full:
        def __init__(self, fh):
            self.fh = fh

        def write(self, b):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        def __getattr__(self, k):
            return getattr(self.fh, k)

        def __enter__(self):
            return self

        def __exit__(self, *a):
            return self.fh.__exit__(*a)

    def fdopen(fd, mode="r"):
        state["left"] -= 1
        return real(fd, mode) if state["left"] >= 0 else Full(real(fd, mode))

    monkeypatch.setattr(files.os, "fdopen", fdopen)


TWO = SCENE.format(name="s") + """
[[sensor]]
name = "t"
type = "spherical"
position = [0.0, 200.0, 0.0]
look_at = [0.0, 0.0, 0.0]
rows = 24
cols = 24
alpha = [-8.0, 8.0]
beta = [-8.0, 8.0]
"""


@pytest.mark.parametrize("whole", [0, 1])
def test_full_disk_leaves_nothing_partial(tmp_path, monkeypatch, capsys, whole):
    """Full disk at the first file, and after one whole file: one line, and nothing left of the
    command's output (no half file, no partial set of files, no folder it made)."""
    (tmp_path / "scene.toml").write_text(TWO)
    assert main(["simulate", str(tmp_path / "scene.toml"), "-o", str(tmp_path / "views"), "-q"]) == 0
    assert _all_files(tmp_path / "views") == ["s.npz", "t.npz"]
    with ModelDatabase.create(tmp_path / "m.db", cv.ParallelPlanes.from_range([0, 0, 1], -10, 10, 5)) as db:
        db.add(cv.load_view(tmp_path / "views" / "s.npz"))
    before = _all_files(tmp_path)
    views = [str(tmp_path / "views" / "s.npz"), str(tmp_path / "views" / "t.npz")]
    commands = [["simulate", str(tmp_path / "scene.toml"), "-o", str(tmp_path / "new"), "-q", "--figures"],
                ["import", *views, "-o", str(tmp_path / "imported")],
                ["fuse", *views, "--planes", "z:-10:10:5", "-o", str(tmp_path / "fused"), "-q"]]
    if whole == 0:  # (commands that write a single file)
        commands += [["show", str(tmp_path / "m.db"), "-o", str(tmp_path / "s.png")],
                     ["sections", views[0], "--planes", "z:-10:10:5", "-o", str(tmp_path / "x.json")]]
    for args in commands:
        _disk_full_after(monkeypatch, whole)
        capsys.readouterr()
        assert main(args) == 2, args
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "no space left on the device" in err[0], err
        assert _all_files(tmp_path) == before, args
        for d in ("new", "imported", "fused"):
            assert not (tmp_path / d).exists()
        monkeypatch.undo()
    # export's outputs are independent: each is whole or absent, one line for each that is not
    _disk_full_after(monkeypatch, whole)
    capsys.readouterr()
    assert main(["export", str(tmp_path / "m.db"), "--contours", str(tmp_path / "c.json"),
                 "--points", str(tmp_path / "p.ply")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 - whole and all("no space left on the device" in e for e in err), err
    assert err[-1].startswith(f"crossview export: error: {tmp_path / 'p.ply'} not written")
    monkeypatch.undo()
    assert _all_files(tmp_path) == sorted(before + ["c.json"] * whole)
    if whole:
        assert cv.read_contours(tmp_path / "c.json")["version"] == 2


def test_new_on_a_full_disk_or_a_read_only_folder_leaves_no_file(tmp_path, monkeypatch, capsys):
    import sqlite3

    real = sqlite3.connect
    for message in ("database or disk is full", "attempt to write a readonly database"):
        def broken(path, *a, message=message, **k):
            conn = real(path, *a, **k)

            class C:
                def __getattr__(self, name):
                    return getattr(conn, name)

                def executescript(self, *_):
                    raise sqlite3.OperationalError(message)

                def __enter__(self):
                    return self

                def __exit__(self, *x):
                    return conn.__exit__(*x)

            return C()

        monkeypatch.setattr("crossview.database.store.sqlite3.connect", broken)
        assert main(["new", str(tmp_path / "m.db"), "--planes", "z:0:10:1"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0] and "m.db: cannot create" in err[0]
        assert _all_files(tmp_path) == []
    monkeypatch.undo()
    (tmp_path / "m.db").mkdir()
    assert main(["new", str(tmp_path / "m.db"), "--planes", "z:0:10:1"]) == 2
    assert "is a folder" in capsys.readouterr().err


def _read_only_mount(path):
    """A read-only tmpfs at ``path`` (root only; None where mounting is not allowed)."""
    path.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return None
    ok = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64m", "tmpfs", str(path)], capture_output=True)
    return ok.returncode == 0 or None


def test_a_database_in_a_read_only_folder_can_be_read(tmp_path, capsys):
    ro = tmp_path / "ro"
    if _read_only_mount(ro) is None:
        pytest.skip("needs root and mount to make a read-only folder (chmod does not stop root)")
    try:
        sensor = cv.Sensor("v", cv.SphericalDevice(30, 30, (-8, 8), (-8, 8)),
                           cv.Pose(cv.look_at_rotation([0, -200, 0], [0, 0, 0], [0, 0, 1]), [0, -200, 0]))
        view = cv.Scene([("ball", cv.sphere([0, 0, 0], 20))], [sensor]).scan()[0]
        with ModelDatabase.create(ro / "m.db", cv.ParallelPlanes.from_range([0, 0, 1], -10, 10, 5)) as db:
            db.add(view)
        subprocess.run(["mount", "-o", "remount,ro", str(ro)], check=True)
        capsys.readouterr()
        assert main(["info", str(ro / "m.db"), "--json"]) == 0
        assert json.loads(capsys.readouterr().out)["views"] == 1
        assert main(["add", str(ro / "m.db"), str(tmp_path / "none.npz")]) == 2  # (file missing: named)
        assert main(["new", str(ro / "n.db"), "--planes", "z:0:1:1"]) == 2
        assert "Read-only file system" in capsys.readouterr().err
    finally:
        subprocess.run(["umount", str(ro)])


def test_a_sensor_that_sees_nothing_is_reported(tmp_path, capsys):
    (tmp_path / "scene.toml").write_text(SCENE.format(name="away").replace("look_at = [0.0, 0.0, 0.0]",
                                                                           "look_at = [0.0, -400.0, 0.0]"))
    assert main(["simulate", str(tmp_path / "scene.toml"), "-o", str(tmp_path / "out")]) == 0
    cap = capsys.readouterr()
    assert "warning: sensor 'away' sees nothing" in cap.err
    assert "1 seeing nothing: away" in cap.out


def test_values_are_the_views_own_after_the_checks():
    R, t = np.eye(3), np.zeros(3)
    pose = cv.Pose(R, t)
    R[0, 0] = 5.0  # the caller's arrays stay the caller's, writable
    t[0] = 1.0
    assert pose.rotation[0, 0] == 1.0 and pose.translation[0] == 0.0
    r = np.full((6, 6), 100.0, np.float32)
    view = cv.RangeImage(r, cv.SphericalDevice(6, 6, (-5, 5), (-5, 5)), pose)
    r[:] = -1.0  # checked once, on the view's own copy: a later change to the input cannot reach it
    assert float(view.ranges.min()) == 100.0
    with pytest.raises(ValueError):
        view.ranges[0, 0] = -1.0
    with pytest.raises(ValueError):
        view.pose.rotation[0, 0] = 2.0
    with pytest.raises(cv.InputError, match="positive"):
        cv.RangeImage(r, view.device, pose)


def test_nested_booleans_of_one_kind_are_one_boolean(tmp_path, monkeypatch):
    """A chain of 60 nested unions is computed as one union of its 61 solids (no intermediate
    solid), with the volume of the flat union; nesting of different kinds keeps its meaning."""
    import crossview.solids.booleans as S

    spheres = "".join(f'[[object]]\nname = "s{i}"\nshape = "sphere"\ncenter = [{3.0 * i}, 0, 0]\nradius = 2.0\n'
                      for i in range(61))
    chain = '[[object]]\nname = "u1"\nshape = "union"\noperands = ["s0", "s1"]\n' + "".join(
        f'[[object]]\nname = "u{i}"\nshape = "union"\noperands = ["u{i - 1}", "s{i}"]\n' for i in range(2, 61))
    flat = '[[object]]\nname = "u"\nshape = "union"\noperands = [' + ", ".join(f'"s{i}"' for i in range(61)) + "]\n"
    calls = []
    real = S._boolean
    monkeypatch.setattr(S, "_boolean", lambda solids, op, what: calls.append(len(list(solids))) or real(solids, op, what))
    (tmp_path / "chain.toml").write_text(spheres + chain)
    (tmp_path / "flat.toml").write_text(spheres + flat)
    a = cv.load_scene(tmp_path / "chain.toml")
    assert calls == [61]
    b = cv.load_scene(tmp_path / "flat.toml")
    assert abs(a.solid.volume - b.solid.volume) < 1e-9 * b.solid.volume
    # a - (b - c) is not a - b - c: only a difference's first operand is flattened
    nest = ('[[object]]\nname = "big"\nshape = "box"\ncenter = [0, 0, 0]\nsize = [10, 10, 10]\n'
            '[[object]]\nname = "mid"\nshape = "box"\ncenter = [0, 0, 0]\nsize = [6, 6, 6]\n'
            '[[object]]\nname = "small"\nshape = "box"\ncenter = [0, 0, 0]\nsize = [2, 2, 2]\n'
            '[[object]]\nname = "shell"\nshape = "difference"\noperands = ["mid", "small"]\n'
            '[[object]]\nname = "d"\nshape = "difference"\noperands = ["big", "shell"]\n')
    (tmp_path / "nest.toml").write_text(nest)
    assert abs(cv.load_scene(tmp_path / "nest.toml").solid.volume - (1000 - 216 + 8)) < 1e-6
