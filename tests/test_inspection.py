"""Inspection against the design (docs/inspection.md): parts made from their design by a known
similarity transform plus known defects, scanned with noise, registered without user input."""

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import crossview as cv
from crossview.inspection import Similarity, register
from crossview.inspection.moments import Moments, model_moments, solid_moments
from crossview.inspection.surface import SurfaceIndex

ROOT = Path(__file__).resolve().parent.parent
SEED = cv.load_scene(ROOT / "examples" / "seed.toml").solid
NOISE = cv.NoiseModel(sigma=0.05)


def _scan(part, directions=None, seed=0):
    """The part scanned by 512 x 512 spherical scanners 320 mm from its centre (noise sigma 0.05
    mm), fused on z planes every 0.5 mm across it."""
    c = part.bounds.mean(axis=0)
    if directions is None:
        directions = [(a, e) for e in (35, -35) for a in (0, 90, 180, 270)] + [(45, 85), (225, -85)]
    sensors = []
    for k, (az, el) in enumerate(directions):
        a, e = math.radians(az), math.radians(el)
        pos = c + 320 * np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
        up = [0, 0, 1] if abs(el) < 80 else [1, 0, 0]
        sensors.append(cv.Sensor(f"v{k}", cv.SphericalDevice(512, 512, (-14, 14), (-14, 14)),
                                 cv.Pose(cv.look_at_rotation(pos, c, up), pos),
                                 noise=dataclasses.replace(NOISE, seed=seed + k)))
    scene = cv.Scene([("part", part)], sensors)
    lo, hi = part.bounds[:, 2]
    model = cv.CrossSectionModel(cv.parse_planes(f"z:{lo + 0.25:.4f}:{hi - 0.25:.4f}:0.5"))
    for v in scene.scan():
        model.update(v)
    return model


def _angle(Ra, Rb):
    return math.degrees(math.acos(np.clip((np.trace(Ra @ Rb.T) - 1) / 2, -1, 1)))


def _modulo(found: Similarity, truth: Similarity, symmetries):
    """(rotation error deg, translation error, relative scale error) of ``found`` against
    ``truth`` up to the design's own symmetries (rotations about the origin that map the design
    onto itself: a symmetric design's pose is only defined up to them)."""
    best = None
    for S in symmetries:
        t = Similarity(truth.rotation @ S, truth.translation, truth.scale)
        e = (_angle(found.rotation, t.rotation), float(np.linalg.norm(found.translation - t.translation)),
             found.scale / t.scale - 1)
        if best is None or e[0] < best[0]:
            best = e
    return best


SEED_SYMMETRIES = [np.eye(3), Rotation.from_euler("z", 180, degrees=True).as_matrix()]


def _seed_defects():
    """The seed design with a boss 0.5 mm high and 10 mm across on the cone (at z = 40, on +x)
    and a dent 1 mm deep on the block's +y face; and masks telling their points (design frame)."""
    slope = math.atan(20 / 60)
    nrm = np.array([math.cos(slope), 0, math.sin(slope)])
    foot = np.array([40 - 20 * 40 / 60, 0, 40.0])
    boss = cv.cylinder(foot - 2 * nrm, nrm, 2.5, 5.0, relative_tolerance=1e-3)
    dent = cv.box([20, 30, 10], [10, 2, 8])
    part = cv.difference([cv.union([SEED, boss]), dent])

    def on_boss(p):
        along = (p - foot) @ nrm
        radial = np.linalg.norm((p - foot) - along[:, None] * nrm, axis=1)
        return (np.abs(along - 0.25) < 0.75) & (radial < 5.0)

    def on_dent(p):
        return (np.abs(p[:, 1] - 29.5) < 1.0) & (np.abs(p[:, 0] - 20) < 5) & (np.abs(p[:, 2] - 10) < 4)

    def near_defects(p):
        return (np.linalg.norm(p - foot, axis=1) < 8) | ((np.abs(p[:, 0] - 20) < 8) & (np.abs(p[:, 2] - 10) < 7)
                                                       & (p[:, 1] > 25))

    return part, on_boss, on_dent, near_defects


@pytest.fixture(scope="module")
def defect_case():
    part, on_boss, on_dent, near = _seed_defects()
    truth = Similarity(Rotation.from_euler("xyz", [180, 25, 70], degrees=True).as_matrix(),
                       np.array([15.0, -20.0, 80.0]), 1.03)  # upside down, turned, moved, 3% larger
    model = _scan(part.transformed(truth.matrix()))
    return model, truth, on_boss, on_dent, near


def test_seed_part_with_defects_flipped_and_scaled(defect_case):
    """Scale within 0.05%, rotation within 0.05 degree, translation within 0.05 mm of the truth;
    at least 90% of each defect flagged above 0.3 mm; under 0.5% of the points away from the
    defects flagged."""
    model, truth, on_boss, on_dent, near = defect_case
    ins = cv.inspect(model, SEED, tolerance=0.3)
    rot, trans, scale = _modulo(ins.registration.transform, truth, SEED_SYMMETRIES)
    assert rot < 0.05 and trans < 0.05 and abs(scale) < 5e-4, (rot, trans, scale)
    p = truth.inverse().apply(ins.points)
    flagged = np.abs(ins.deviation) > 0.3
    for mask, what in ((on_boss(p), "boss"), (on_dent(p), "dent")):
        assert mask.sum() >= 50, what
        assert flagged[mask].mean() >= 0.9, (what, flagged[mask].mean())
    away = ~near(p)
    assert flagged[away].mean() < 0.005, flagged[away].mean()
    boss_dev = ins.deviation[on_boss(p)]
    assert 0.35 < np.median(boss_dev) < 0.65  # material outside: positive, about its height
    dent_dev = ins.deviation[on_dent(p)]
    assert -1.15 < np.median(dent_dev) < -0.85  # a dent: negative


def test_report_files_and_schema(defect_case, tmp_path):
    import jsonschema

    from crossview.inspection import write_report

    model, truth, *_ = defect_case
    ins = cv.inspect(model, SEED, tolerance=0.3)
    doc = write_report(ins, tmp_path)
    on_model_planes = doc
    schema = json.loads((ROOT / "src" / "crossview" / "schemas" / "inspection.schema.json").read_text())
    jsonschema.validate(json.loads((tmp_path / "report.json").read_text()), schema)
    assert doc["summary"]["pass"] is False and doc["summary"]["planes_failing"]
    page = (tmp_path / "report.html").read_text()
    assert "data:image/png;base64," in page and "<script" not in page and "http" not in page.split("<body>")[1]
    from PIL import Image

    assert Image.open(tmp_path / "deviation.png").size == (900, 680)
    rows = (tmp_path / "points.csv").read_text().splitlines()
    assert rows[0] == "x,y,z,plane,deviation" and len(rows) == len(ins.points) + 1
    # on planes of the design's own axis (the part lies tilted in the model's), the cone's
    # sections are circles: each measured beside the design's (scaled by the registration)
    doc = cv.inspection.report_document(cv.inspect(model, SEED, tolerance=0.3, planes_from="cad"))
    jsonschema.validate(doc, schema)
    planes = {p["index"]: p for p in doc["planes"]}
    circles = [f for p in planes.values() for f in p["features"] if f["kind"] == "circle" and f["full"]
               and "measured" in f]
    assert len(circles) >= 20
    diffs = np.array([f["difference"]["diameter"] for f in circles])
    assert np.median(np.abs(diffs)) < 0.03  # a 3% larger part, registered at its scale
    assert np.mean(np.abs(diffs) < 0.1) >= 0.9  # (the worst: the plane 0.05 mm under the cone's top)
    # on the model's own planes: closed contours, their areas beside the design's
    areas = [p for p in on_model_planes["planes"] if p["area_difference"] is not None]
    assert len(areas) >= 0.8 * len(on_model_planes["planes"])
    assert np.median([abs(p["area_difference"]) / p["cad_area"] for p in areas]) < 0.005


def test_a_keyway_decides_the_rotation_of_a_round_part():
    """A shaft with one keyway: its moments are those of a body of revolution, and only the
    keyway tells its turn about the axis."""
    shaft = cv.difference([cv.cylinder([0, 0, 0], [0, 0, 1], 50, 25, relative_tolerance=1e-3),
                           cv.box([0, 25, 42], [8, 8, 20])])  # a keyway from one end: no symmetry left
    truth = Similarity(Rotation.from_euler("zyx", [37, 65, -20], degrees=True).as_matrix(),
                       np.array([-5.0, 12.0, 40.0]), 1.0)
    model = _scan(shaft.transformed(truth.matrix()), seed=20)
    ins = cv.inspect(model, shaft, scale="fixed", tolerance=0.3)
    T = ins.registration.transform
    assert T.scale == 1.0
    assert _angle(T.rotation, truth.rotation) < 0.1
    assert np.linalg.norm(T.translation - truth.translation) < 0.1


def test_a_mirror_symmetric_bracket_is_not_taken_for_its_mirror_image():
    bracket = cv.difference([cv.union([cv.box([0, 0, 4], [80, 40, 8]), cv.box([-36, 0, 29], [8, 40, 50])]),
                             cv.cylinder([15, 0, -1], [0, 0, 1], 10, 6, relative_tolerance=1e-3)])
    truth = Similarity(Rotation.from_euler("xyz", [100, -30, 160], degrees=True).as_matrix(),
                       np.array([3.0, 4.0, 50.0]), 0.8)
    model = _scan(bracket.transformed(truth.matrix()), seed=40)
    ins = cv.inspect(model, bracket, tolerance=0.3)
    T = ins.registration.transform
    assert _angle(T.rotation, truth.rotation) < 0.1
    assert abs(T.scale / 0.8 - 1) < 1e-3
    assert np.mean(np.abs(ins.deviation) > 0.3) < 0.01


def test_a_partial_model_registers_and_reports_what_it_did_not_see():
    """Two views only: the transform within twice the tolerances; the planes' unseen contour is
    reported as unseen, and the points seen deviate no more than a complete model's do."""
    part, on_boss, on_dent, near = _seed_defects()
    truth = Similarity(Rotation.from_euler("xyz", [15, -10, 200], degrees=True).as_matrix(),
                       np.array([0.0, 10.0, 30.0]), 1.03)
    model = _scan(part.transformed(truth.matrix()), directions=[(20, 30), (140, 30)], seed=60)
    assert not model.complete
    ins = cv.inspect(model, SEED, tolerance=0.3)
    rot, trans, scale = _modulo(ins.registration.transform, truth, SEED_SYMMETRIES)
    assert rot < 0.1 and trans < 0.1 and abs(scale) < 1e-3, (rot, trans, scale)
    unseen = sum(p["unseen_length"] for p in ins.planes)
    design_length = sum(p["cad_perimeter"] for p in ins.planes)
    assert 0.03 * design_length < unseen < 0.9 * design_length
    assert any(p["status"] == "pass, partly unseen" for p in ins.planes)
    # the unseen contour is where the model has its gaps: planes it closed have next to none
    closed = [p for p in ins.planes if model.plane_closed(p["index"])]
    open_ = [p for p in ins.planes if not model.plane_closed(p["index"])]
    assert open_ and sum(p["unseen_length"] for p in closed) < 0.1 * unseen
    p = truth.inverse().apply(ins.points)
    assert np.mean(np.abs(ins.deviation[~near(p)]) > 0.3) < 0.01  # gaps are not deviations


@pytest.fixture(scope="module")
def seed_model_and_index():
    model = _scan(SEED, seed=80)
    return model, SurfaceIndex(SEED), model_moments(model), solid_moments(SEED)


def test_fifty_random_poses_of_the_seed_part(seed_model_and_index):
    """The measured part in 50 random poses and scales (0.5x-2x): every one registered. (The
    model's points and moments are moved instead of rescanning: the same problem.)"""
    model, index, mm, dm = seed_model_and_index
    P = np.vstack([c.points for k in range(len(model.planes)) for c in model[k]])
    rng = np.random.default_rng(5)
    failures = []
    for i in range(50):
        G = Similarity(Rotation.random(random_state=100 + i).as_matrix(), rng.uniform(-300, 300, 3),
                       float(np.exp(rng.uniform(np.log(0.55), np.log(1.8)))))
        moved = Moments(mm.volume * G.scale ** 3, G.apply(mm.centroid),
                        G.scale ** 2 * G.rotation @ mm.covariance @ G.rotation.T)
        reg = register(G.apply(P), index, moved, dm)
        rot, trans, scale = _modulo(reg.transform, G, SEED_SYMMETRIES)  # (the seed model sits at the design)
        if not (rot < 0.05 and trans < 0.05 * G.scale + 0.02 and abs(scale) < 5e-4):
            failures.append((i, rot, trans, scale))
    assert not failures, failures


def test_bad_input_is_one_line_naming_the_value(tmp_path, seed_model_and_index):
    model, *_ = seed_model_and_index
    with pytest.raises(cv.InputError, match="scale"):
        cv.inspect(model, SEED, scale="loose")
    with pytest.raises(cv.InputError, match="tolerance"):
        cv.inspect(model, SEED, tolerance=-1)
    with pytest.raises(cv.InputError, match="planes_from"):
        cv.inspect(model, SEED, planes_from="both")
    db = tmp_path / "m.db"
    r = subprocess.run([sys.executable, "-m", "crossview", "new", str(db), "--planes", "z:1:5:1"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, "-m", "crossview", "inspect", str(db), "--cad", str(tmp_path / "no.stl"),
                        "-o", str(tmp_path / "rep")], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "no.stl" in r.stderr
    assert not (tmp_path / "rep").exists()


def test_cli_inspects_a_database_against_a_mesh_file(tmp_path):
    """The seed modeled by `crossview model`, its design as STL: a report that passes at a
    tolerance the noise-free model meets."""
    db = tmp_path / "seed.db"
    r = subprocess.run([sys.executable, "-m", "crossview", "model", str(ROOT / "examples" / "seed.toml"),
                        "--planes", "z:0.25:59.75:0.5", "-o", str(db), "-q"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    stl = tmp_path / "seed.stl"
    SEED.to_trimesh().export(stl)
    r = subprocess.run([sys.executable, "-m", "crossview", "inspect", str(db), "--cad", str(stl), "--tolerance",
                        "0.35", "-o", str(tmp_path / "rep"), "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["pass"] is True and abs(out["transform"]["scale"] - 1) < 1e-4
    assert (tmp_path / "rep" / "report.html").is_file()
