"""Next-view planning: candidates, reachability, and a first choice that pays."""

from pathlib import Path

import numpy as np
import pytest
import shapely

import crossview as cv

PLANES = cv.ParallelPlanes.from_range([0, 0, 1], 4.0, 56.0, 8.0)


def uncovered_length(model, solid, footprint=0.5):
    """Length of the exact contours farther than ``footprint`` from every model curve."""
    total = 0.0
    for k, plane in enumerate(model.planes):
        exact = solid.section(plane).boundary
        if exact.length == 0:
            continue
        step = 0.25
        samples = shapely.line_interpolate_point(exact, np.arange(0, exact.length, step))
        curves = [np.vstack([c.points2d, c.points2d[:1]]) if c.closed else c.points2d for c in model[k]]
        if not curves:
            total += exact.length
            continue
        d = shapely.distance(samples, shapely.MultiLineString(curves))
        total += step * float(np.sum(d > footprint))
    return total


@pytest.fixture(scope="module")
def template(seed_scene):
    s = seed_scene.sensors[0]
    return cv.Sensor("t", cv.SphericalDevice(160, 160, s.device.alpha, s.device.beta), s.pose)


def test_candidates_lie_where_they_are_asked_and_look_at_the_centre(template):
    c = np.array([1.0, 2.0, 30.0])
    band = cv.sphere_candidates(c, 250.0, 200, template, elevation=(10, 60))
    assert 40 < len(band) < 90 and len({s.name for s in band}) == len(band)
    for s in band:
        p = s.pose.translation
        assert np.isclose(np.linalg.norm(p - c), 250.0)
        el = np.degrees(np.arcsin((p - c)[2] / 250.0))
        assert 10 - 1e-6 <= el <= 60 + 1e-6
        boresight = s.pose.rotation[:, 2]
        assert np.allclose(boresight, (c - p) / 250.0, atol=1e-9)
    ring = cv.ring_candidates(c, 100.0, 6, template, elevation=30, phase=15)
    az = [np.degrees(np.arctan2(*(s.pose.translation - c)[[1, 0]])) % 360 for s in ring]
    assert np.allclose(az, 15 + 60 * np.arange(6))
    top = cv.sphere_candidates(c, 100.0, 50, template, elevation=(89.9, 90))
    for s in top:  # a view straight down keeps a valid up
        assert np.allclose(s.pose.rotation.T @ s.pose.rotation, np.eye(3))
    for bad, words in (({"radius": -1.0}, "radius: must be positive"), ({"count": 0}, "count: expected"),
                       ({"elevation": (50, 10)}, "elevation: expected")):
        kw = dict(center=c, radius=100.0, count=10, template=template) | bad
        with pytest.raises(cv.InputError, match=words):
            cv.sphere_candidates(**kw)


def test_the_first_choice_closes_more_than_the_median_candidate(seed_scene, template):
    """After one view, each of a ring's candidates is scanned for real (the planner never is):
    the planner's pick uncovers more of the exact contours than the median candidate."""
    first = seed_scene.scan_sensor(cv.planning.aimed_sensor(template, seed_scene.sensors[0].pose.translation,
                                                           [0, 0, 30], "first"))
    model = cv.CrossSectionModel(PLANES)
    model.update(first)
    before = uncovered_length(model, seed_scene.solid)
    ring = cv.ring_candidates([0, 0, 30], 300.0, 12, template, elevation=20)
    plan = cv.plan_views(model, ring, n=len(ring))
    assert [p.rank for p in plan] == list(range(len(ring)))
    assert all(a.gain >= b.gain for a, b in zip(plan[:1], plan[1:]))  # the first is the best
    closed = {}
    for s in ring:
        m = cv.CrossSectionModel.from_state(PLANES, model.state())
        m.update(seed_scene.scan_sensor(s))
        closed[s.name] = before - uncovered_length(m, seed_scene.solid)
    best = closed[plan[0].sensor.name]
    assert best > np.median(list(closed.values()))
    # each candidate's own expected gain (not the greedy plan's, which counts only what the
    # earlier picks leave) orders the candidates as their real closing does, roughly
    gains = {s.name: cv.plan_views(model, [s])[0].gain for s in ring}
    names = list(closed)
    rho = np.corrcoef([gains[n] for n in names], [closed[n] for n in names])[0, 1]
    assert rho > 0.5


def test_reachability_ties_and_bad_input(seed_scene, template):
    model = cv.CrossSectionModel(PLANES)
    model.update(seed_scene.scan_sensor(seed_scene.sensors[0]))
    far = cv.ring_candidates([0, 0, 30], 300.0, 4, template, elevation=20)
    near = cv.ring_candidates([0, 0, 30], 45.0, 4, template, elevation=0)  # inside the box grown by the stand-off
    low = cv.ring_candidates([0, 0, 30], 300.0, 4, template, elevation=-60)
    plan = cv.plan_views(model, near + far + low, n=12, floor=0.0)
    assert {p.sensor.name for p in plan} == {s.name for s in far}  # only the far ring above the floor
    twins = [far[2], far[2]]
    ranked = cv.plan_views(model, twins, n=2)
    assert ranked[1].gain < ranked[0].gain  # the second counts only what the first leaves unseen
    assert cv.plan_views(model, twins)[0].sensor is twins[0]  # a tie goes to the first listed
    complete = cv.CrossSectionModel(PLANES)
    for v in seed_scene.scan():
        complete.update(v)
    assert all(p.gain == 0 for p in cv.plan_views(complete, far, n=4))  # nothing left to close
    with pytest.raises(cv.InputError, match="candidates: none given"):
        cv.plan_views(model, [])
    with pytest.raises(cv.InputError, match="n: expected"):
        cv.plan_views(model, far, n=0)


def test_plan_command_reads_a_candidates_file(seed_scene, tmp_path, capsys):
    import json

    from crossview.cli.main import main
    from crossview.database import ModelDatabase

    db_path = tmp_path / "m.db"
    with ModelDatabase.create(db_path, PLANES) as db:
        db.add(seed_scene.scan()[0])
    spec = tmp_path / "c.toml"
    spec.write_text('kind = "ring"\ncentre = [0, 0, 30]\nradius = 300\ncount = 8\nelevation = 20\nfloor = 0\n'
                    '[sensor]\ntype = "spherical"\nrows = 96\ncols = 96\nalpha = [-12, 12]\nbeta = [-14, 14]\n')
    capsys.readouterr()
    assert main(["plan", str(db_path), "--candidates", str(spec), "-n", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["format"] == "crossview-plan" and out["candidates"] == 8 and len(out["views"]) == 3
    assert [v["rank"] for v in out["views"]] == [0, 1, 2] and out["views"][0]["gain"] > 0
    assert np.isclose(np.linalg.norm(np.array(out["views"][0]["position"]) - [0, 0, 30]), 300.0)
    spec.write_text('kind = "cube"\n[sensor]\ntype = "spherical"\nrows = 9\ncols = 9\nalpha = [-1, 1]\nbeta = [-1, 1]\n')
    assert main(["plan", str(db_path), "--candidates", str(spec)]) == 2
    assert "kind: expected one of sphere, ring, list, got 'cube'" in capsys.readouterr().err


def test_auto_models_a_scene_view_by_view(tmp_path, capsys):
    import json

    from PIL import Image

    from crossview.cli.main import main
    from crossview.database import ModelDatabase

    scene = tmp_path / "s.toml"
    scene.write_text((Path(__file__).parent.parent / "examples" / "seed.toml").read_text()
                     .replace("rows = 512", "rows = 128").replace("cols = 512", "cols = 128"))
    out = tmp_path / "a.db"
    capsys.readouterr()
    assert main(["auto", str(scene), "--planes", "z:4:56:8", "--max-views", "8", "--elevation", "0:90",
                 "-o", str(out), "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    views = record["views"]
    assert record["complete"] and 2 <= len(views) <= 8 and views[0]["expected"] is None
    assert all(v["expected"] > 0 for v in views[1:])
    c = [v["completeness"] for v in views]
    assert c == sorted(c) and c[-1] == 1.0  # each planned view added something
    with ModelDatabase.open(out, readonly=True) as db:
        assert db.view_count == len(views) and db.model().complete
    assert json.loads((tmp_path / "a-completeness.json").read_text()) == record
    assert Image.open(tmp_path / "a-completeness.png").size == (480, 300)
    # stopped by --max-views
    assert main(["auto", str(scene), "--planes", "z:4:56:8", "--max-views", "1", "-o", str(tmp_path / "b.db"),
                 "-q"]) == 0
    with ModelDatabase.open(tmp_path / "b.db", readonly=True) as db:
        assert db.view_count == 1


def test_ties_go_to_the_candidate_facing_what_it_sees_most_squarely():
    # a cylinder seen once from -y: from straight behind it (level) and from 45 degrees above
    # that, a view sees all of the far side's probes alike; the level one faces them squarely
    scene = cv.Scene([("c", cv.cylinder([0, 0, 0], [0, 0, 1], 20, 20))], [])
    template = cv.Sensor("t", cv.SphericalDevice(256, 256, (-14.0, 14.0), (-14.0, 14.0)), cv.Pose.identity())
    model = cv.CrossSectionModel(cv.ParallelPlanes.from_range([0, 0, 1], 10.0, 10.0, 1.0))
    model.update(scene.scan_sensor(cv.ring_candidates([0, 0, 10], 300.0, 1, template, phase=-90)[0]))
    above = cv.ring_candidates([0, 0, 10], 300.0, 1, template, elevation=45, phase=90)[0]
    level = cv.ring_candidates([0, 0, 10], 300.0, 1, template, elevation=0, phase=90)[0]
    alone = [cv.plan_views(model, [s])[0].gain for s in (above, level)]
    assert alone[0] > 0 and alone[0] == alone[1]  # (a tie)
    for order in ([above, level], [level, above]):
        assert cv.plan_views(model, order)[0].sensor is level
