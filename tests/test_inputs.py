"""Range images from other tools' data in memory: depth arrays, organized points, Open3D."""

import numpy as np
import pytest

import crossview as cv


def test_from_depth_is_the_pinhole_geometry():
    H, W, fx, fy, cx, cy = 30, 40, 50.0, 55.0, 19.5, 14.5
    depth = np.full((H, W), 800, np.uint16)
    depth[0, :5] = 0  # no return
    pose = cv.Pose(cv.rotation_matrix({"axis": [0, 0, 1], "angle": 30.0}), [1.0, 2.0, 3.0])
    v = cv.RangeImage.from_depth(depth, fx, fy, cx, cy, pose, depth_scale=0.5, units="mm", name="d")
    assert v.device.type == "pinhole" and v.units == "mm" and v.name == "d" and v.ranges.dtype == np.float32
    p = v.points("device")
    i, j = np.mgrid[0:H, 0:W]
    assert np.isnan(p[0, :5]).all() and np.isfinite(p[1:]).all()
    ok = np.isfinite(p[..., 2])
    assert np.allclose(p[..., 2][ok], 400.0, rtol=1e-6)  # 800 counts x 0.5 mm
    assert np.allclose(p[..., 0][ok], ((j - cx) / fx * 400.0)[ok], rtol=1e-6, atol=1e-4)
    assert np.allclose(p[..., 1][ok], ((i - cy) / fy * 400.0)[ok], rtol=1e-6, atol=1e-4)
    assert np.allclose(v.points("model")[5, 7], pose.apply(p[5, 7]))
    for bad, words in (({"depth": np.zeros((2, 3, 4))}, "expected an .H, W. array"),
                       ({"depth_scale": 0.0}, "depth_scale: must be a positive"),
                       ({"fx": -1.0}, "focal lengths must be positive")):
        kw = dict(depth=depth, fx=fx, fy=fy, cx=cx, cy=cy) | bad
        with pytest.raises(cv.InputError, match=words):
            cv.RangeImage.from_depth(**kw)


def test_from_points_reads_zeros_as_no_point():
    pts = np.zeros((3, 4, 3))
    pts[1:, :, 2] = 100.0
    pts[1:, :, 0] = np.arange(4)
    v = cv.RangeImage.from_points(pts, cv.Pose.identity())
    assert np.isnan(v.ranges[0]).all() and np.allclose(v.points()[1:], pts[1:])


def test_from_open3d_matches_open3ds_own_points():
    o3d = pytest.importorskip("open3d")
    H, W = 48, 64
    K = o3d.camera.PinholeCameraIntrinsic(W, H, 60.0, 62.0, 31.5, 23.5)
    z = (1200 + 10 * np.arange(W)[None, :] + np.zeros((H, 1))).astype(np.uint16)
    z[:5] = 0
    E = np.eye(4)
    E[:3, :3] = cv.rotation_matrix({"axis": [1, 0, 0], "angle": 20.0})
    E[:3, 3] = [0.1, 0.2, 0.3]
    theirs = np.asarray(o3d.geometry.PointCloud.create_from_depth_image(
        o3d.geometry.Image(z), K, E, depth_scale=1000.0, depth_trunc=100.0).points)
    mine = cv.RangeImage.from_open3d(o3d.geometry.Image(z), K, E, depth_scale=1000.0)
    q = mine.points("model")[np.isfinite(mine.ranges)]  # row by row, as Open3D lists them
    assert mine.units == "m" and len(q) == len(theirs) and np.abs(q - theirs).max() < 1e-6
    # a vertex map (an organized point cloud's), in millimetres
    depth_m = o3d.t.geometry.Image(o3d.core.Tensor(z)).to(o3d.core.Dtype.Float32, scale=1e-3)
    vmap = depth_m.create_vertex_map(o3d.core.Tensor(K.intrinsic_matrix))
    grid = cv.RangeImage.from_open3d(vmap, extrinsic=E, units="mm")
    assert grid.device.type == "grid" and np.isnan(grid.ranges[:5]).all()
    assert np.abs(grid.points("model")[np.isfinite(grid.ranges)] / 1000.0 - theirs).max() < 1e-6
    with pytest.raises(cv.InputError, match="intrinsic: a depth image needs"):
        cv.RangeImage.from_open3d(o3d.geometry.Image(z))
    with pytest.raises(cv.InputError, match="units: 'cm'"):
        cv.RangeImage.from_open3d(o3d.geometry.Image(z), K, units="cm")
