"""The jump rule's lone leaps: a long step alone on its line of pixels is an occlusion, a run of
long steps is a grazing surface (docs/sections.md)."""

import numpy as np
import shapely

import crossview as cv
from conftest import spherical_sensor

PLANES = cv.ParallelPlanes([0, 0, 1], [5.0, 20.5, 33.0])


def _plate_on_block(sensor_x):
    """A plate 4 mm proud of a block's face (y = 0), x from -20 to 20, seen from 300 mm off."""
    solid = cv.union([cv.box([0, 10, 20], [150, 20, 60]), cv.box([0, -2, 20], [40, 4, 40])])
    sensor = spherical_sensor([sensor_x, -300.0, 20.0], [0, 0, 20], rows=300, cols=300, alpha=(-8, 8),
                              beta=(-16, 16))
    return solid, cv.Scene([("s", solid)], [sensor]).scan()[0]


def test_a_step_past_an_occluding_edge_is_a_jump_even_within_max_incidence():
    # From x = -60 the plate's right side (x = 20) faces away: past its edge the next beam
    # lands 4.1 mm deeper on the block, 7.4 lateral spacings (85 degrees allows 11.5).
    for sensor_x, hidden_x in ((-60.0, 20.0), (60.0, -20.0)):  # and its mirror image
        solid, view = _plate_on_block(sensor_x)
        step = view.device.angular_step() * 300.0
        sections = cv.extract_sections(view, PLANES)
        for k, plane in enumerate(PLANES):
            curves = sections[k]
            exact = solid.section(plane).boundary
            assert len(curves) == 2, [c.end_reasons for c in curves]
            for c in curves:
                steps = np.linalg.norm(np.diff(c.points, axis=0), axis=1)
                assert steps.max() < 5 * step  # nothing bridges the hidden side
                assert shapely.distance(shapely.points(c.points2d), exact).max() < 0.1  # (corners: Catmull-Rom)
            # each curve ends at the hidden side, on the jump
            ends = [(c.points2d[i], e) for c in curves for i, e in ((0, c.end_reasons[0]), (-1, c.end_reasons[1]))]
            at_edge = [e for p, e in ends if abs(p[0] - hidden_x) < 2.0]
            assert at_edge == ["jump", "jump"], ends


def test_a_narrow_face_seen_at_grazing_keeps_its_samples():
    # The plate's other side (82 degrees from its beams) is the surface between its samples.
    solid, view = _plate_on_block(-60.0)
    sections = cv.extract_sections(view, PLANES)
    for k in range(len(PLANES)):
        (left,) = [c for c in sections[k] if c.points2d[:, 0].min() < -70]
        x, y = left.points2d[:, 0], left.points2d[:, 1]
        assert np.any((x > 10) & (np.abs(y + 4.0) < 1e-3))  # on to the plate's front


def test_a_long_face_at_grazing_incidence_stays_one_curve():
    # 80 degrees: every step is 5.8 spacings, beyond the lone-leap limit, and alike
    face = cv.box([0, 10, 20], [400, 20, 60])
    th = np.radians(80.0)
    sensor = spherical_sensor([-300 * np.sin(th), -300 * np.cos(th), 20.0], [0, 0, 20], rows=300, cols=300,
                              alpha=(-8, 8), beta=(-10, 10))
    view = cv.Scene([("f", face)], [sensor]).scan()[0]
    spacing = view.device.angular_step() * 300.0
    sections = cv.extract_sections(view, PLANES)
    for k in range(len(PLANES)):
        (curve,) = sections[k]
        steps = np.linalg.norm(np.diff(curve.points, axis=0), axis=1)
        assert steps.max() > 1.0 / np.cos(np.radians(75.0)) * spacing
        assert "jump" not in curve.end_reasons


def test_no_chord_cuts_a_blind_pockets_hidden_corner():
    # An upright with a blind pocket opening to +x (back wall x = -26, side walls y = +-12),
    # seen from off its open side: the side wall y = 12 faces away, and one beam past the
    # face's edge lands on the back wall 6.3 mm deeper (10.8 spacings; 85 degrees allow 11.5).
    solid = cv.difference([cv.box([-30, 0, 35], [20, 60, 60]), cv.box([-22, 0, 40], [8, 24, 20])])
    sensor = cv.Sensor("s", cv.SphericalDevice(256, 256, (-14, 14), (-14, 14)),
                       cv.Pose(cv.look_at_rotation([281.37, 103.95, 37.75], [0, 0, 32.5], [0, 0, 1]),
                               [281.37, 103.95, 37.75]))
    view = cv.Scene([("upright", solid)], [sensor]).scan()[0]
    planes = cv.ParallelPlanes.from_range([0, 0, 1], 31.5, 49.5, 3.0)  # through the pocket
    sections = cv.extract_sections(view, planes)
    for k, plane in enumerate(planes):
        exact = solid.section(plane).boundary
        assert sections[k], k
        for c in sections[k]:
            p = np.vstack([c.points2d, c.points2d[:1]]) if c.closed else c.points2d
            t = np.linspace(0, 1, 9)[:, None, None]
            along = (p[:-1] + t * (p[1:] - p[:-1])).reshape(-1, 2)  # every segment, densely
            worst = shapely.distance(shapely.points(along), exact).max()
            # within a footprint (0.6 mm here: corners between samples); the chord past the
            # hidden side wall ran 1.5-2.1 mm inside the corner
            assert worst < 330 * view.device.angular_step(), (k, worst)
