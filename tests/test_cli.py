"""The crossview command: outputs, help, and one-line errors with exit status 2."""

import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import crossview as cv
from crossview.cli.main import main

SMALL = """
units = "mm"
[[object]]
name = "ball"
shape = "sphere"
center = [0, 0, 0]
radius = 30
[[sensor]]
name = "front"
type = "spherical"
position = [0, -200, 0]
look_at = [0, 0, 0]
rows = 40
cols = 50
alpha = [-10, 10]
beta = [-12, 12]
[[sensor]]
name = "cam"
type = "pinhole"
position = [0, 0, 200]
look_at = [0, 0, 0]
up = [0, 1, 0]
rows = 30
cols = 40
fov_x = 30
"""


@pytest.fixture
def scene_file(tmp_path):
    p = tmp_path / "small.toml"
    p.write_text(SMALL)
    return p


def test_simulate_writes_views_and_figures(scene_file, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["simulate", str(scene_file), "-o", str(out), "--figures", "--ply", "--png16", "-q"]) == 0
    names = sorted(p.name for p in out.iterdir())
    for view in ("front", "cam"):
        for suffix in (".npz", ".ply", "-range16.png", "-intensity.png", "-intensity-eq.png", "-horizon.png"):
            assert f"{view}{suffix}" in names
    v = cv.load_view(out / "front.npz")
    again = cv.load_scene(scene_file).scan()[0]
    assert v == again
    # the intensity picture with a colour bar: the image enlarged by a whole factor, a bar beside it
    img = np.asarray(Image.open(out / "front-intensity.png"))
    zoom = int(np.ceil(320 / 50))
    plain = np.repeat(np.repeat(cv.intensity_image(v.ranges), zoom, 0), zoom, 1)
    assert img.shape[1] > plain.shape[1] + 60
    assert np.array_equal(img[22:22 + 40 * zoom, 8:8 + 50 * zoom], plain)


@pytest.mark.parametrize("args,message", [
    (["simulate", "{dir}/missing.toml", "-o", "{dir}/o"], "missing.toml: scene file not found"),
    (["simulate", "{bad}", "-o", "{dir}/o"], "radius: must be positive"),
    (["simulate", "{scene}", "-o", "{scene}"], "exists and is not a folder"),
])
def test_user_mistakes_exit_2_with_one_line(scene_file, tmp_path, args, message, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL.replace("radius = 30", "radius = -30"))
    argv = [a.format(dir=tmp_path, bad=bad, scene=scene_file) for a in args]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and "Traceback" not in err[0]


def test_console_command_and_help():
    r = subprocess.run([sys.executable, "-m", "crossview", "simulate", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "example:" in r.stdout and "crossview simulate examples/seed.toml" in r.stdout
    r = subprocess.run([sys.executable, "-m", "crossview", "simulate"], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_fuse_writes_pictures_mesh_and_report(tmp_path, capsys):
    import json

    import trimesh

    scene = tmp_path / "ball.toml"
    lines = ['units = "mm"', "[[object]]", 'name = "ball"', 'shape = "sphere"', "center = [0, 0, 0]", "radius = 30"]
    for k, (x, y) in enumerate(((200, 0), (-100, 173), (-100, -173))):
        lines += ["[[sensor]]", f'name = "s{k}"', 'type = "spherical"', f"position = [{x}, {y}, 0]",
                  "look_at = [0, 0, 0]", "rows = 160", "cols = 160", "alpha = [-12, 12]", "beta = [-12, 12]"]
    scene.write_text("\n".join(lines) + "\n")
    out = tmp_path / "out"
    assert main(["fuse", str(scene), "--planes", "z:-15:15:5", "-o", str(out), "--mesh", ".ply"]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["format"] == "crossview-fuse-report" and len(report["views"]) == 3
    assert report["complete"] and abs(report["volume_error"]) < 0.01
    assert (out / "model-after-s0.png").is_file() and (out / "s2-intensity.png").is_file()
    mesh = trimesh.load(out / "model.ply")
    assert mesh.is_watertight and abs(mesh.volume / report["exact_volume"] - 1) < 0.02
    assert "planes closed" in capsys.readouterr().out
    with pytest.raises(SystemExit) as err:  # argparse rejects an unknown choice with status 2
        main(["fuse", str(scene), "--planes", "z:-15:15:5", "-o", str(out), "--mesh", ".xyz"])
    assert err.value.code == 2


def test_every_command_takes_json_and_quiet(scene_file, tmp_path, capsys):
    """--json: one JSON object on standard output naming its format; -q: nothing on it."""
    t = tmp_path
    views = t / "v"
    runs = [
        ["simulate", str(scene_file), "-o", str(views)],
        ["sections", str(views / "front.npz"), "--planes", "z:-20:20:10", "-o", str(t / "s.json")],
        ["fuse", str(scene_file), "--planes", "z:-20:20:10", "-o", str(t / "f"), "--no-figures", "--open"],
        ["new", str(t / "n.db"), "--planes", "z:-20:20:10"],
        ["add", str(t / "n.db"), str(views / "front.npz"), str(views / "cam.npz")],
        ["info", str(t / "n.db")],
        ["gaps", str(t / "n.db")],
        ["history", str(t / "n.db")],
        ["history", str(t / "n.db"), "--restore", "1", "-o", str(t / "r.db")],
        ["export", str(t / "n.db"), "--contours", str(t / "c.csv"), "--points", str(t / "p.xyz")],
        ["show", str(t / "n.db"), "-o", str(t / "s.png"), "--size", "64x48"],
        ["show", str(t / "n.db"), "-o", str(t / "p.png"), "--plane", "2", "--size", "300x200"],
        ["model", str(views / "front.npz"), "--planes", "z:-20:20:10", "-o", str(t / "m.db")],
        ["import", str(views / "front.npz"), "-o", str(t / "i")],
    ]
    formats = set()
    for args in runs:
        capsys.readouterr()
        assert main(args + ["--json"]) == 0, args
        out = capsys.readouterr().out
        data = json.loads(out)
        assert out.count("\n") == 1 and data["format"].startswith("crossview-") and data["version"] >= 1, args
        formats.add(data["format"])
    assert len(formats) >= 11
    fresh = {str(t / "r.db"): str(t / "r2.db"), str(t / "m.db"): str(t / "m2.db")}  # (databases are never replaced)
    for args in runs:  # again, quiet
        args = [str(t / "n2.db") if a == str(t / "n.db") and args[0] == "new" else fresh.get(a, a) for a in args]
        assert main(args + ["-q"]) == 0, args
        assert capsys.readouterr().out == "", args
