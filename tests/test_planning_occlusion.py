"""Lines of sight through measured skin: blocked where they cross a surface a view measured,
free in front of it and in the unknown space far behind it."""

import numpy as np
import pytest

import crossview as cv
from crossview.model.carving import FreeSpaceMap
from crossview.planning.occlusion import blocked_by_skin


@pytest.fixture(scope="module")
def wall_map():
    """One view, from z = +300 looking down, of a slab whose top face is the plane z = 10."""
    scene = cv.Scene([("slab", cv.box([0, 0, 0], [200, 200, 20]))], [])
    sensor = cv.planning.aimed_sensor(
        cv.Sensor("t", cv.SphericalDevice(128, 128, (-10, 10), (-10, 10)), cv.Pose.identity()),
        [0, 0, 300], [0, 0, 0], "down")
    fmap = FreeSpaceMap.from_view(scene.scan_sensor(sensor))
    assert fmap is not None
    return fmap


BOX = (np.array([-100.0, -100, -10]), np.array([100.0, 100, 40]))


def test_a_line_out_through_the_measured_face_is_blocked(wall_map):
    # from inside the slab (its top face at z = 10) up and sideways, out through that face
    p = np.array([[0.0, 0, 0], [10, -5, 2], [0, 0, 4]])
    t = np.array([[0.0, 0, 300], [200, 100, 150], [300, 0, 30]])
    assert blocked_by_skin(p, t, [wall_map], np.zeros(3), *BOX).tolist() == [True, True, True]


def test_a_line_that_runs_inside_the_skin_is_blocked(wall_map):
    # (just under the face and along it: inside the material all the way)
    assert blocked_by_skin(np.array([[0.0, 0, 9.5]]), np.array([[300.0, 0, 9.5]]), [wall_map], np.zeros(1), *BOX)[0]


def test_lines_in_front_of_or_far_behind_the_face_are_free(wall_map):
    p = np.array([[0.0, 0, 15],   # above the face, up to the sensor: all seen empty
                  [-50, 0, 12],   # above the face, sideways
                  [0, 0, -5],     # far below the face, going down and out (unknown, not skin)
                  [0, 0, 8.5]])   # 1.5 mm under the face: its skin is the probe's own (skipped)
    t = np.array([[0.0, 0, 300], [300, 0, 14], [0, 0, -300], [0, 100, 300]])
    out = blocked_by_skin(p, t, [wall_map], np.zeros(4), *BOX)
    assert out.tolist() == [False, False, False, False]


def test_the_skip_and_the_box_limit_what_is_tested(wall_map):
    p = np.array([[0.0, 0, 0], [0.0, 0, 0]])
    t = np.array([[0.0, 0, 300], [0.0, 0, 300]])
    # skipping past the face, or a box that ends below it, leaves nothing to block
    assert blocked_by_skin(p, t, [wall_map], np.array([11.0, 0.0]), *BOX).tolist() == [False, True]
    assert not blocked_by_skin(p[:1], t[:1], [wall_map], np.zeros(1), BOX[0], np.array([100.0, 100, 8]))[0]
    assert blocked_by_skin(p, t, [], np.zeros(2), *BOX).tolist() == [False, False]


def test_the_plan_survives_a_mesh_that_does_not_triangulate_and_a_skin_that_hides_all(seed_scene, monkeypatch):
    """Bad geometry in the model's mesh costs the plan its mesh, with a warning, not its
    answer; and a skin that hides every probe from every candidate falls back to the mesh
    alone (a gap left is worth a view) instead of a plan of nothing."""
    import crossview.planning.plan as plan

    template = seed_scene.sensors[0]
    model = cv.CrossSectionModel(cv.ParallelPlanes.from_range([0, 0, 1], 4.0, 56.0, 8.0))
    model.update(seed_scene.scan_sensor(template))
    ring = cv.ring_candidates([0, 0, 30], 300.0, 8, template, elevation=20)

    def no_mesh(self, open=False):
        raise cv.GeometryError("to_mesh: a cap of 5 contour points does not triangulate (test)")

    monkeypatch.setattr(cv.CrossSectionModel, "to_mesh", no_mesh)
    with pytest.warns(UserWarning, match="mesh is not used for occlusion.*does not triangulate"):
        got = cv.plan_views(model, ring, n=3)
    assert got[0].gain > 0 and len(got) == 3
    monkeypatch.undo()
    monkeypatch.setattr(plan, "blocked_by_skin", lambda p, *a: np.ones(len(p), bool))
    hidden = cv.plan_views(model, ring, n=3)
    monkeypatch.setattr(cv.CrossSectionModel, "free_space", property(lambda self: ()))
    mesh_only = cv.plan_views(model, ring, n=3)
    assert hidden[0].gain > 0
    assert [(p.sensor.name, p.gain) for p in hidden] == [(p.sensor.name, p.gain) for p in mesh_only]


def test_a_line_grazing_past_a_rim_is_free():
    # a ledge (top face z = 10, its edge at x = 0) over a floor, seen from above: the map holds
    # each bin's nearest with its neighbours', so the ledge's top reaches a bin (1.6 mm) past
    # its edge; lines at the ledge's height just past the edge run through seen-empty space
    scene = cv.Scene([("ledge", cv.box([-50, 0, 5], [100, 200, 10])), ("floor", cv.box([0, 0, -25], [300, 300, 10]))],
                     [])
    sensor = cv.planning.aimed_sensor(
        cv.Sensor("t", cv.SphericalDevice(128, 128, (-10, 10), (-10, 10)), cv.Pose.identity()),
        [0, 0, 300], [0, 0, 0], "down")
    fmap = FreeSpaceMap.from_view(scene.scan_sensor(sensor))
    box = (np.array([-100.0, -100, -30]), np.array([100.0, 100, 40]))
    x = np.array([-3.0, -1.0, 1.75, 2.0, 3.0])
    p = np.column_stack([x, np.zeros(5), np.full(5, 8.0)])  # 2 mm under the ledge's top, or beside it
    out = blocked_by_skin(p, p + [0, 300, 0], [fmap], np.zeros(5), *box)
    assert out.tolist() == [True, True, False, False, False]
