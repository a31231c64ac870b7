"""Frame conventions (docs/conventions.md) and pose round trips."""

import numpy as np
import pytest

import crossview as cv
from conftest import spherical_sensor


def test_spherical_equations_and_pixel_centres():
    dev = cv.SphericalDevice(4, 6, (-12.0, 12.0), (-15.0, 15.0))
    # Pixel centres: the field is split into equal cells; samples at their centres.
    assert np.allclose(np.degrees(dev.alphas), [-9, -3, 3, 9])
    assert np.allclose(np.degrees(dev.betas), [-12.5, -7.5, -2.5, 2.5, 7.5, 12.5])
    d = dev.directions()
    a, b = dev.alphas[:, None], dev.betas[None, :]
    # The seed's equations 11.9-11.11 for r = 1.
    assert np.allclose(d[..., 0], np.sin(b) * np.cos(a))
    assert np.allclose(d[..., 1], np.sin(a))
    assert np.allclose(d[..., 2], np.cos(b) * np.cos(a))
    assert np.allclose(np.linalg.norm(d, axis=-1), 1)
    # Rows run towards device +y (image down), columns towards +x (image right).
    assert np.all(np.diff(d[:, 0, 1]) > 0) and np.all(np.diff(d[0, :, 0]) > 0)


def test_a_spherical_scanners_beams_in_closed_form_are_its_grids_own():
    """What the extraction and the carving take of a spherical scanner's beams (some rows and
    columns, float32 components, tile cones, whether they spread past a cosine) is made without
    its (H, W, 3) grid: the same values as from the grid, bit for bit, and never a spread the
    grid does not have."""
    from crossview.sensors.devices import DeviceModel

    rng = np.random.default_rng(5)
    devices = [cv.SphericalDevice(64, 512, (-45.0, 45.0), (-180.0, 180.0)),
               cv.SphericalDevice(40, 30, (10.0, -30.0), (50.0, -60.0)), cv.SphericalDevice(5, 1, (-5.0, 5.0), (0.0, 1.0))]
    devices += [cv.SphericalDevice(int(rng.integers(2, 40)), int(rng.integers(2, 40)), tuple(rng.uniform(-89, 89, 2)),
                                   tuple(rng.uniform(-180, 180, 2))) for _ in range(150)]
    spread = 0
    for dev in devices:
        grid = DeviceModel  # (the base class's way: from the whole grid)
        d = np.asarray(dev.directions())
        rows, cols = rng.integers(0, dev.rows, 7), rng.integers(0, dev.cols, 5)
        assert np.array_equal(dev.directions_at(rows, cols), d[np.ix_(rows, cols)])
        assert all(np.array_equal(a, b) and a.dtype == np.float32
                   for a, b in zip(dev.components_f32(), grid.components_f32(dev)))
        for tile, overlap in ((16, 1), (8, 0)):
            assert all(np.array_equal(a, b, equal_nan=True)
                       for a, b in zip(dev._tile_cones(tile, overlap), grid._tile_cones(dev, tile, overlap)))
        m = d.reshape(-1, 3).mean(axis=0)
        least = (d.reshape(-1, 3) @ (m / np.linalg.norm(m))).min()
        for cos_min in (0.2, 0.9):
            if dev.spread_beyond(cos_min):
                spread += 1
                assert least < cos_min
    assert devices[0].spread_beyond(0.2) and spread > 20  # (a full turn, and many more)


def test_pinhole_pixel_centres_and_depth():
    dev = cv.PinholeDevice.from_fov(3, 5, fov_x=90.0)
    assert dev.cx == 2.0 and dev.cy == 1.0
    # The field of view spans the outer edges of the edge pixels.
    assert np.isclose(dev.fx, 2.5)
    d = dev.directions()
    assert np.allclose(d[1, 2], [0, 0, 1])  # the centre pixel looks along the boresight
    assert d[1, 4, 0] > 0 and d[2, 2, 1] > 0  # +x right, +y down
    ranges = np.full((3, 5), 10.0, np.float32)
    view = cv.RangeImage(ranges, dev, cv.Pose.identity())
    assert np.allclose(view.depth(), 10.0 * d[..., 2])
    assert np.allclose(view.points()[..., 2], view.depth())


def test_look_at_frame_is_right_handed_and_looks_at_target():
    p, target = np.array([0.0, 281.91, 122.61]), np.array([0.0, 0.0, 20.0])
    R = cv.look_at_rotation(p, target, [0, 0, 1])
    assert np.allclose(R.T @ R, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
    assert np.allclose(R[:, 2], (target - p) / np.linalg.norm(target - p))
    # Device -y (image up) points upward in the world; device x is horizontal.
    assert R[2, 1] < 0 and np.isclose(R[2, 0], 0)


def test_seed_view1_sees_the_object_upright_in_the_middle(seed_scene):
    view = seed_scene.scan_sensor(seed_scene.sensors[0])
    rows = np.where(view.valid.any(axis=1))[0]
    cols = np.where(view.valid.any(axis=0))[0]
    # Symmetric about the middle column (the scene is symmetric about x = 0).
    assert abs((cols[0] + cols[-1]) / 2 - 255.5) < 1.5
    # The top of the cone (z = 60) is in the upper rows: its points have higher z.
    P = view.points("model")
    top_row, bottom_row = rows[0] + 2, rows[-1] - 2
    assert np.nanmean(P[top_row, :, 2]) > np.nanmean(P[bottom_row, :, 2])
    # The cone's tip plane is z = 60: all model points lie inside the solid's box.
    lo, hi = seed_scene.solid.bounds
    pts = P[view.valid]
    assert np.all(pts >= lo - 1e-3) and np.all(pts <= hi + 1e-3)


def test_points_device_and_model_agree_with_pose():
    sensor = spherical_sensor([100.0, -200.0, 50.0], [0, 0, 0])
    view = cv.Scene([("b", cv.sphere([0, 0, 0], 40))], [sensor]).scan()[0]
    x = view.points("device")
    X = view.points("model")
    ok = view.valid
    assert np.allclose(X[ok], x[ok] @ sensor.pose.rotation.T + sensor.pose.translation)
    assert np.allclose(sensor.pose.apply_inverse(X[ok]), x[ok])
    assert np.all(np.isnan(X[~ok]))


@pytest.mark.parametrize("seed", range(5))
def test_pose_round_trips(seed):
    rng = np.random.default_rng(seed)
    from scipy.spatial.transform import Rotation

    A = cv.Pose(Rotation.random(random_state=seed).as_matrix(), rng.normal(size=3) * 100)
    B = cv.Pose(Rotation.random(random_state=seed + 100).as_matrix(), rng.normal(size=3) * 100)
    pts = rng.normal(size=(50, 3)) * 50
    assert np.allclose(A.apply_inverse(A.apply(pts)), pts)
    assert np.allclose(A.inverse().apply(A.apply(pts)), pts)
    assert np.allclose(A.compose(B).apply(pts), A.apply(B.apply(pts)))
    assert np.allclose(cv.Pose.from_matrix(A.matrix).matrix, A.matrix)
    assert cv.Pose.from_dict(A.to_dict()) == A


def test_rigid_motion_of_scene_and_sensor_together_moves_points_rigidly():
    from scipy.spatial.transform import Rotation

    solid = cv.cone([0, 0, 0], [0, 0, 1], 60, 40, 20) | cv.box([0, 0, 10], [100, 60, 20])
    sensor = spherical_sensor([0.0, 281.91, 122.61], [0, 0, 20], rows=64, cols=64, alpha=(-12, 12), beta=(-14, 14))
    M = cv.Pose(Rotation.from_euler("xyz", [20, -35, 70], degrees=True).as_matrix(), [12.0, -40.0, 7.5])
    moved_sensor = cv.Sensor("s", sensor.device, M.compose(sensor.pose))
    a = cv.Scene([("o", solid)], [sensor]).scan()[0]
    b = cv.Scene([("o", solid.transformed(M.matrix))], [moved_sensor]).scan()[0]
    ok = a.valid & b.valid
    assert ok.sum() > 0.95 * a.valid.sum()
    assert np.allclose(a.ranges[ok], b.ranges[ok], rtol=1e-5)
    assert np.allclose(M.apply(a.points("model")[ok]), b.points("model")[ok], atol=1e-3)


def test_non_rigid_pose_is_rejected():
    with pytest.raises(cv.InputError, match="not a proper rotation"):
        cv.Pose(np.diag([1.0, 1.0, -1.0]), [0, 0, 0])
    with pytest.raises(cv.InputError, match="not a proper rotation"):
        cv.Pose(np.eye(3) * 1.01, [0, 0, 0])
    with pytest.raises(cv.InputError, match="finite"):
        cv.Pose(np.eye(3), [0, np.nan, 0])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_spherical_devices_neighbour_angles_in_closed_form_are_those_of_its_directions(seed):
    # (the extraction's jump rule reads them: the closed form must change nothing)
    from crossview.sensors.devices import DeviceModel

    rng = np.random.default_rng(seed)
    devices = [cv.SphericalDevice(64, 256, (-85.0, 75.0), (-180.0, 180.0))]
    for _ in range(10):
        a = sorted(rng.uniform(-89.0, 89.0, 2))
        b = sorted(rng.uniform(-180.0, 180.0, 2))
        devices.append(cv.SphericalDevice(int(rng.integers(2, 300)), int(rng.integers(2, 300)),
                                          tuple(a[::-1] if rng.random() < 0.3 else a), tuple(b)))
    for dev in devices:
        along, down = dev.neighbour_angles()
        ref_along, ref_down = DeviceModel.neighbour_angles(dev)
        assert along.shape == (dev.rows, dev.cols - 1) and down.shape == (dev.rows - 1, dev.cols)
        assert along.dtype == down.dtype == np.float32
        assert np.array_equal(along, ref_along) and np.array_equal(down, ref_down), dev


@pytest.mark.parametrize("seed", [0, 1])
def test_a_grids_beam_kernels_give_numpys_values_bit_for_bit(seed):
    # (the kernels replaced numpy's norms over an axis of three: the jump rule, the
    # footprints and the normalised directions must not move by one bit)
    from crossview.sensors._cones import neighbour_chords

    rng = np.random.default_rng(seed)
    for shape in [(1, 1), (1, 5), (6, 1), (37, 53)]:
        d = rng.normal(size=shape + (3,)) * rng.uniform(1e-4, 10.0, size=shape + (1,))
        d[rng.random(shape) < 0.1] = np.nan
        if min(shape) > 4:  # (unit already, to float32 or not; none at all; beyond float32; infinite)
            d[0, :4] /= np.linalg.norm(d[0, :4], axis=-1, keepdims=True)
            d[1, :2] = d[1, :2] / np.linalg.norm(d[1, :2], axis=-1, keepdims=True) * (1 + 2e-7)
            d[2, 0], d[2, 1], d[2, 2, 1], d[3, 0, 2] = 0.0, 1e300, 1e39, np.inf
        along, down = neighbour_chords(d)
        grid, fresh = cv.GridDevice(d), cv.GridDevice(d)  # (fresh: its step from its angles' chords)
        angles = fresh.neighbour_angles()
        u = grid.directions()
        with np.errstate(all="ignore"):  # (numpy's own values, overflow and all)
            assert np.array_equal(along, np.linalg.norm(d[:, 1:] - d[:, :-1], axis=-1), equal_nan=True)
            assert np.array_equal(down, np.linalg.norm(d[1:] - d[:-1], axis=-1), equal_nan=True)
            n = np.linalg.norm(d, axis=-1, keepdims=True)
            unit = np.where(np.abs(n - 1.0) <= 3e-7, d, d / n).astype(np.float32).astype(np.float64)
            unit[~np.isfinite(unit).all(axis=-1)] = np.nan
            steps = [np.linalg.norm(u[:, 1:] - u[:, :-1], axis=-1), np.linalg.norm(u[1:] - u[:-1], axis=-1)]
            ref = [(2 * np.arcsin(np.clip(s / 2, 0, 1))).astype(np.float32) for s in steps]
        assert np.array_equal(u, unit, equal_nan=True)
        vals = np.concatenate([s[np.isfinite(s)] for s in steps])
        assert grid.angular_step() == fresh.angular_step() == (float(np.median(vals)) if vals.size else 0.0)
        assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(angles, ref))


@pytest.mark.parametrize("seed", [0, 1])
def test_beam_cones_hold_every_beam_of_their_tile(seed):
    # (the r-buffer culls beams and the extraction finds the pixels near a plane with them:
    # a beam outside its tile's cone would be lost)
    rng = np.random.default_rng(seed)
    d = np.array(cv.SphericalDevice(53, 70, (-30.0, 40.0), (-60.0, 50.0)).directions())
    d[rng.random(d.shape[:2]) < 0.2] = np.nan  # a grid's empty cells
    d[:9, :9] = np.nan  # a tile with no beam at all
    grid = cv.GridDevice(d)
    d = np.asarray(grid.directions(), np.float64)
    for tile, overlap in ((8, 0), (8, 1), (16, 0), (5, 3)):
        axes, angles = grid.beam_cones(tile, overlap)
        H, W = d.shape[:2]
        assert axes.shape == (-(-H // tile), -(-W // tile), 3) and angles.shape == axes.shape[:2]
        for a in range(axes.shape[0]):
            for b in range(axes.shape[1]):
                blk = d[a * tile:a * tile + tile + overlap, b * tile:b * tile + tile + overlap].reshape(-1, 3)
                blk = blk[np.isfinite(blk).all(axis=1)]
                if not len(blk):
                    assert np.isnan(angles[a, b]) and np.isnan(axes[a, b]).all()
                    continue
                mean = blk.mean(axis=0)
                np.testing.assert_allclose(axes[a, b], mean / np.linalg.norm(mean), atol=1e-12)
                worst = np.arccos(np.clip(blk @ axes[a, b], -1, 1)).max()
                assert abs(angles[a, b] - worst) < 1e-9
        assert not axes.flags.writeable and not angles.flags.writeable
