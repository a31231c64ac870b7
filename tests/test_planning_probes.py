"""Where the planner looks for the contour a gap hides: behind a silhouette, along the curve
its ends point along; inside a concavity's mouth, on its walls and floor."""

import numpy as np

import crossview as cv
from crossview.planning.probes import _end_slopes, _end_tangents, gap_probes

TEMPLATE = cv.Sensor("t", cv.SphericalDevice(256, 256, (-14.0, 14.0), (-14.0, 14.0)), cv.Pose.identity())


def _view(scene, az, elevation=0.0, centre=(0, 0, 10)):
    return scene.scan_sensor(cv.ring_candidates(list(centre), 300.0, 1, TEMPLATE, elevation=elevation, phase=az)[0])


def test_a_far_side_is_probed_behind_the_silhouette_facing_away():
    # a cylinder (radius 20, axis z) seen once from -y: its back, y > 0, is the gap
    scene = cv.Scene([("c", cv.cylinder([0, 0, 0], [0, 0, 1], 20, 20))], [])
    model = cv.CrossSectionModel(cv.ParallelPlanes.from_range([0, 0, 1], 10.0, 10.0, 1.0))
    model.update(_view(scene, -90.0))
    (gap,) = model.gaps(0)
    pts, owner, normals, lengths, skip, weights = gap_probes(model)
    assert pts.shape == (5, 3) and (owner == 0).all() and lengths[0] == gap.length
    assert np.all(pts[:, 1] > 0)  # behind the silhouette, seen from -y
    assert np.all(np.hypot(pts[:, 0], pts[:, 1]) < 20.5)  # (a Hermite curve: no further out than the part)
    assert normals[2, 1] > 0.99  # the middle one faces straight away from the view
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0) and np.allclose(skip, 0.25 * gap.length)
    assert np.allclose(weights, 0.2)  # (a far side's five probes share its contour alike)


def _slotted_model():
    # a slot 12 wide and 20 deep in a box's -y side (floor at y = -0.5), looked into from 35
    # degrees either side of its axis: its walls seen down to about y = -4, its floor not
    solid = cv.difference([cv.box([0, 0, 10], [60, 40, 20]), cv.box([0, -10.5, 10], [12, 20, 30])])
    scene = cv.Scene([("slotted", solid)], [])
    model = cv.CrossSectionModel(cv.ParallelPlanes.from_range([0, 0, 1], 10.0, 10.0, 1.0))
    for az in (-55.0, -125.0, 35.0, 145.0):
        model.update(_view(scene, az, elevation=20.0))
    return model


def test_a_gap_deep_in_a_slot_turns_toward_its_floor():
    model = _slotted_model()
    (gap,) = model.gaps(0)
    assert abs(gap.start[0] + 6) < 0.1 and abs(gap.end[0] - 6) < 0.1 and -5 < gap.start[1] < -3  # wall to wall
    pts, owner, normals, lengths, skip, weights = gap_probes(model)
    # between the walls, deeper than the gap's ends, not through the floor
    assert np.all(np.abs(pts[:, 0]) < 6) and np.all(pts[:, 1] > gap.start[1]) and np.all(pts[:, 1] < -0.5)
    assert np.all(normals[:, 1] < -0.7) and normals[2, 1] < -0.99  # facing out of the slot, the middle straight out


def test_a_mouth_is_probed_on_its_walls_and_floor(monkeypatch):
    model = _slotted_model()
    (gap,) = model.gaps(0)
    a, b, L = gap.start[:2], gap.end[:2], gap.length
    for depth, want in ((3.4, 3.4), (50.0, 2 * L), (0.1, 0.25 * L)):  # (at most two chords, at least a quarter)
        monkeypatch.setattr(cv.CrossSectionModel, "gap_depths", lambda self, plane=None, d=depth: (
            np.array([True]), np.array([d])))
        pts, owner, normals, lengths, skip, weights = gap_probes(model)
        inward = np.array([0.0, 1.0])  # (the gap runs along +x, the material on its left: +y)
        assert np.allclose(pts[0, :2], a + 0.5 * want * inward, atol=1e-6)  # the tail's wall, facing the head
        assert np.allclose(pts[1, :2], b + 0.5 * want * inward, atol=1e-6)
        assert np.allclose(normals[0, :2], [1, 0], atol=1e-3) and np.allclose(normals[1, :2], [-1, 0], atol=1e-3)
        floor = 0.5 * (a + b) + want * inward
        assert np.allclose(pts[2:, :2], floor + np.outer([-0.25, 0, 0.25], b - a), atol=1e-6)
        assert np.allclose(normals[2:, :2], [0, -1], atol=1e-3)  # out of the mouth
        # each probe weighs the contour it stands for: a wall its depth, the floor its chord
        assert np.allclose(weights, np.array([want, want, L / 3, L / 3, L / 3]) / (2 * want + L))


def _deep_slot(azimuths):
    # a slot 12 wide and 29.5 deep in a box's -y side (walls x = -6 and 6, floor y = 9.5)
    solid = cv.difference([cv.box([0, 0, 10], [60, 40, 20]), cv.box([0, -5.5, 10], [12, 30, 30])])
    scene = cv.Scene([("slotted", solid)], [])
    model = cv.CrossSectionModel(cv.ParallelPlanes.from_range([0, 0, 1], 10.0, 10.0, 1.0))
    for az in azimuths:
        model.update(_view(scene, az, elevation=10.0))
    return model


def _probes_of(model, wall_x, end_y):
    """The gap that starts on (or at the floor's end by) the wall x = wall_x and ends at
    y = end_y, whether gap_depths calls it a mouth, and its probes and their normals."""
    gaps = model.gaps(0)
    (g_i,) = [i for i, g in enumerate(gaps) if abs(abs(g.start[0]) - abs(wall_x)) < 0.5
              and abs(g.end[1] - end_y) < 0.1 and g.start[0] * wall_x > 0]
    pts, owner, normals, lengths, skip, weights = gap_probes(model)
    return gaps[g_i], bool(model.gap_depths()[0][g_i]), pts[owner == g_i], normals[owner == g_i]


def test_a_wall_shadowed_down_to_its_corner_is_probed_along_the_wall():
    # From 30 degrees off the slot's axis the wall x = -6 is seen down to about y = -0.6
    # (the opposite rim's shadow), and from straight in the floor from the corner on. The
    # gap between them opens on space seen empty (a mouth by its outer side), but its tail's
    # piece runs on to its head and the head's piece (the floor) turns out of the slot: the
    # hidden contour is the rest of the wall, not a concavity behind it (the mouth's probes
    # went 10 and 20 mm into the material).
    gap, mouth, mine, facing = _probes_of(_deep_slot((-60.0, -90.0, -120.0, 0.0, 180.0)), -6.0, 9.5)
    assert -3 < gap.start[1] < 3 and mouth
    assert len(mine) == 5
    assert np.all(np.abs(mine[:, 0] + 6) < 1.5)  # along the wall
    assert np.all((mine[:, 1] > gap.start[1]) & (mine[:, 1] < 9.5))  # between the wall's seen end and the floor
    assert np.all(facing[:4, 0] > 0.85)  # facing across the slot (the last turns toward the floor)


def test_a_wall_no_view_saw_is_probed_along_the_wall():
    # Without the view from the other side the wall x = 6 (facing -x) is never seen: a gap
    # from the floor's end to the rim, its pieces (the floor, the face) both leaving
    # sideways, into the material: the wall runs between them.
    gap, mouth, mine, facing = _probes_of(_deep_slot((-60.0, -90.0)), 6.0, -20.0)
    assert gap.start[1] > 9 and mouth and len(mine) == 5
    assert np.all(np.abs(mine[:, 0] - 6) < 0.15 * gap.length)  # about the wall, not 12-24 mm into the material
    assert np.all((mine[:, 1] > -20) & (mine[:, 1] < 9.5)) and np.all(facing[:, 0] < -0.9)  # facing across


def test_a_probe_counts_within_the_candidates_own_max_incidence():
    # The plan predicts what a candidate's sections keep: surfaces up to its device's
    # max_incidence (85 degrees for a sensor model), not a stricter limit of its own.
    import pytest

    model = _slotted_model()
    ring = cv.ring_candidates([0, 0, 10], 300.0, 36, TEMPLATE, elevation=20.0)

    def gains(**kw):  # each candidate's own expected gain
        return np.array([cv.plan_views(model, [s], **kw)[0].gain for s in ring])

    own, at85, at75 = gains(), gains(max_incidence=85.0), gains(max_incidence=75.0)
    assert TEMPLATE.device.max_incidence == 85.0 and np.array_equal(own, at85)
    assert np.all(at75 <= at85) and np.any(at75 < at85)  # (probes some candidates see at 75-85 degrees)
    with pytest.raises(cv.InputError, match="max_incidence: must lie strictly between 0 and 90"):
        cv.plan_views(model, ring, max_incidence=90)


def test_a_far_side_on_a_tapering_surface_is_probed_facing_up_the_taper():
    # a cone narrowing upward (radius 20 -> 10 over 20: dr/dz = -0.5) seen once from -y: the
    # neighbouring planes' curves show the surface facing up, the cylinder's show it upright
    def probed(top):
        scene = cv.Scene([("c", cv.cone([0, 0, 0], [0, 0, 1], 20, 20, top))], [])
        model = cv.CrossSectionModel(cv.ParallelPlanes.from_range([0, 0, 1], 8.0, 12.0, 2.0))
        model.update(_view(scene, -90.0))
        gaps = model.gaps()
        assert sorted(g.plane for g in gaps) == [0, 1, 2]
        return _end_slopes(model, gaps, _end_tangents(model, gaps)), gap_probes(model)

    slopes, (pts, owner, normals, *_) = probed(10.0)
    assert len(slopes) == 3
    for tail, head in slopes.values():
        assert -0.6 < tail < -0.35 and -0.6 < head < -0.35  # (an end lies short of the silhouette)
    assert normals[:, 2].min() >= 0.0 and normals[:, 2].max() > 0.02
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)
    slopes, (pts, owner, normals, *_) = probed(20.0)
    assert all(abs(s) < 0.01 for pair in slopes.values() for s in pair)
    assert np.abs(normals[:, 2]).max() < 0.01
