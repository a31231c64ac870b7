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
