"""The synthetic tunnel campaign and its profile report (docs/distributed.md): reproducible
files, the deformed rings found at their stations within 5 mm, bad options refused."""

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import crossview as cv
from crossview.campaign import TunnelDesign, alignment, design_profile, write_tunnel_campaign
from crossview.campaign.profiles import campaign_design, tunnel_profiles

ROOT = Path(__file__).resolve().parent.parent


def _digest(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(Path(folder).iterdir())}


def test_the_alignment_is_a_circular_arc_and_the_design_a_horseshoe():
    d = TunnelDesign(length=100.0, radius=5.0, curve_radius=800.0)
    p, t, n = alignment(d, [0.0, 50.0, 100.0])
    assert np.allclose(np.linalg.norm(p - [0, 800, 0], axis=1), 800.0)  # on the circle about its centre
    assert np.allclose(np.einsum("ij,ij->i", t, n), 0) and np.allclose(n[0], [0, 1, 0])
    prof = design_profile(d, 3600)
    assert prof[:, 1].min() == pytest.approx(-3.0) and prof[:, 1].max() == pytest.approx(5.0)
    import shapely

    # the arch's circle above the floor: its area analytically
    h = 3.0
    half = np.arccos(h / 5.0)
    exact = 25 * (np.pi - half) + h * np.sqrt(25 - h * h)
    assert shapely.Polygon(prof).area == pytest.approx(exact, rel=1e-4)
    with pytest.raises(cv.InputError, match="--profile"):
        TunnelDesign(profile="square")
    with pytest.raises(cv.InputError, match="--length"):
        TunnelDesign(length=-1)


def test_the_same_options_write_the_same_files(tmp_path):
    for k in (0, 1):
        write_tunnel_campaign(tmp_path / f"c{k}", TunnelDesign(length=12.0), stations=2, rows=32, cols=128, seed=5)
    assert _digest(tmp_path / "c0") == _digest(tmp_path / "c1")
    write_tunnel_campaign(tmp_path / "c2", TunnelDesign(length=12.0), stations=2, rows=32, cols=128, seed=6)
    assert _digest(tmp_path / "c0")["scan-000.npz"] != _digest(tmp_path / "c2")["scan-000.npz"]


def test_the_deformed_rings_are_found_at_their_stations(tmp_path):
    """Ten stations along 40 m, 128 x 512 scans, fused on the campaign's own planes TOML: every
    profile closed; at each deformed ring's station the largest underbreak is the ring's
    depth within 5 mm, and no other station comes near the shallowest ring."""
    info = write_tunnel_campaign(tmp_path / "c", TunnelDesign(length=40.0), stations=10, rows=128, cols=512, seed=3)
    planes = cv.parse_planes(tmp_path / "c" / "planes.toml")
    model = cv.CrossSectionModel(planes)
    for p in sorted((tmp_path / "c").glob("scan-*.npz")):
        for v in cv.scene.load_views([p])[0]:
            model.update(v)
    assert model.closed_planes == len(model) == 39
    design, meta = campaign_design(tmp_path / "c")
    report = tunnel_profiles(model, design, 1.0 + np.arange(len(model)))
    rows = {r["station"]: r for r in report["stations"]}
    rings = {r["station"]: r["depth"] for r in info["deformed_rings"]}
    assert len(rings) == 3 and min(rings.values()) >= 0.04
    for st, depth in rings.items():
        assert abs(rows[st]["max_underbreak"] - depth) <= 0.005, (st, rows[st]["max_underbreak"], depth)
    others = [r["max_underbreak"] for st, r in rows.items() if st not in rings]
    assert max(others) < min(rings.values()) - 0.005
    # the overbreak is on the arch: every undeformed station's profile lies mostly outside the design
    assert np.median([rows[st]["overbreak_area"] for st in rows if st not in rings]) > 0.05


def test_cli_campaign_and_profiles_refuse_bad_input(tmp_path):
    run = (lambda *a: subprocess.run([sys.executable, "-m", "crossview", *a], capture_output=True, text=True,
                                     env={"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"}, timeout=300))
    r = run("campaign", "tunnel", "--stations", "0", "-o", str(tmp_path / "x"))
    assert r.returncode == 2 and "--stations" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = run("campaign", "tunnel", "--length", "12", "--stations", "2", "--rows", "32", "--cols", "128",
            "-o", str(tmp_path / "c"), "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["format"] == "crossview-campaign"
    db = tmp_path / "c.db"
    r = run("model", *map(str, sorted((tmp_path / "c").glob("scan-*.npz"))), "--planes",
            str(tmp_path / "c" / "planes.toml"), "-o", str(db), "--quiet")
    assert r.returncode == 0, r.stderr
    r = run("profiles", str(db), "--campaign", str(tmp_path), "-o", str(tmp_path / "p.json"))
    assert r.returncode == 2 and "not a campaign folder" in r.stderr
    r = run("profiles", str(db), "--campaign", str(tmp_path / "c"), "-o", str(tmp_path / "p.json"), "--json")
    assert r.returncode == 0, r.stderr
    rep = json.loads(r.stdout)
    assert rep["format"] == "crossview-profiles" and len(rep["stations"]) == 11
    assert (tmp_path / "p.png").is_file()
    # a model on other planes (horizontal ones) is refused, and nothing is written
    flat = tmp_path / "flat.db"
    r = run("model", str(sorted((tmp_path / "c").glob("scan-*.npz"))[0]), "--planes", "z:-2:2:1", "-o", str(flat),
            "--quiet")
    assert r.returncode == 0, r.stderr
    r = run("profiles", str(flat), "--campaign", str(tmp_path / "c"), "-o", str(tmp_path / "q.json"))
    assert r.returncode == 2 and "not profile planes" in r.stderr and not (tmp_path / "q.json").exists()


def test_a_campaign_that_fails_half_way_leaves_no_files(tmp_path, monkeypatch):
    """A scan failing at the second station (a full disk, say): the first scan's file and the
    folder made for the campaign are removed again."""
    from crossview.scene import Scene

    real = Scene.scan_sensor
    calls = []

    def failing(self, sensor):
        calls.append(sensor.name)
        if len(calls) == 2:
            raise OSError("No space left on device")
        return real(self, sensor)

    monkeypatch.setattr(Scene, "scan_sensor", failing)
    with pytest.raises(OSError):
        write_tunnel_campaign(tmp_path / "new" / "c", TunnelDesign(length=12.0), stations=2, rows=32, cols=128)
    assert calls == ["scan-000", "scan-001"] and not (tmp_path / "new").exists()
