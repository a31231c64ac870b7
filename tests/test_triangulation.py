"""The triangulation laser-stripe sensor (docs/triangulation.md): its points against the exact
surface, its missing data against shadows cast independently of Embree, its views fused with
a time-of-flight scanner's, and its bad parameters."""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import crossview as cv
from crossview.sensors.triangulation import REASONS

ROOT = Path(__file__).resolve().parent.parent


def _device(**kw):
    args = dict(steps=96, theta=(0.0, 40.0), baseline=120.0, offset=40.0, focal_length=12.0, image_rows=120,
                image_cols=160, aspect_ratio_x=0.08, aspect_ratio_y=0.08, stripe_width=8.0)
    args.update(kw)
    return cv.TriangulationDevice(**args)


POSE = cv.Pose(cv.look_at_rotation([0, -250, 200], [0, 0, 20], [0, 0, 1]), [0, -250, 200])


def _post_scene():
    """A floor, a post and a ball: the post shadows the floor from the laser and hides it from
    the camera."""
    return cv.Scene([("floor", cv.box([0, 0, -5], [300, 300, 10])), ("post", cv.box([0, 0, 30], [16, 16, 60])),
                     ("ball", cv.sphere([-40, 30, 15], 15, relative_tolerance=2e-3))], [])


def _shadow_scene():
    """The floor, the post and a wall beside it: both kinds of missing data, on few triangles
    (the independent ray caster tries every ray on every triangle)."""
    floor, post, _ = _post_scene().objects
    return cv.Scene([floor, post, ("wall", cv.box([40, 40, 20], [8, 60, 40]))], [])


# -- the equations -------------------------------------------------------------------------
def test_triangulated_point_lies_on_the_light_plane_and_the_camera_ray():
    dev = _device()
    rng = np.random.default_rng(3)
    step = rng.uniform(0, dev.steps - 1, 200)
    col = rng.uniform(0, dev.image_cols - 1, 200)
    row = rng.uniform(0, dev.image_rows - 1, 200)
    p = cv.triangulate(dev, step, col, row)
    ok = np.isfinite(p).all(axis=1)
    assert ok.sum() > 100
    th = np.radians(dev.theta[0] + (step + 0.5) * (dev.theta[1] - dev.theta[0]) / dev.steps)
    n = np.stack([np.cos(th), 0 * th, np.sin(th)], axis=1)
    assert np.allclose(np.einsum("ij,ij->i", p - dev.laser, n)[ok], 0, atol=1e-9)  # on the light plane
    ray = np.stack([(col - dev.cx) * dev.aspect_ratio_x, (row - dev.cy) * dev.aspect_ratio_y,
                    np.full_like(col, dev.focal_length)], axis=1)
    assert np.allclose(np.cross(p, ray)[ok], 0, atol=1e-9)  # on the camera ray
    assert (p[ok, 2] > 0).all()
    # the law of sines in the x-z plane, with b = 0: S = B sin(90 - theta) / sin(theta + phi)
    dev0 = dataclasses.replace(dev, offset=0.0)
    q = cv.triangulate(dev0, step, col, row)
    phi = np.arctan2(ray[:, 0], dev.focal_length)
    S = dev.baseline * np.sin(np.pi / 2 - th) / np.sin(th + phi)
    good = np.isfinite(q).all(axis=1)
    assert np.allclose(np.hypot(q[good, 0], q[good, 2]), S[good], rtol=1e-12)


# -- points against the exact surface -------------------------------------------------------
def _surface_distance(p):
    """Distance of model points to the post scene's exact surface (boxes exact; the ball to its
    tessellation within 2e-3 of its radius, below the tolerance used here)."""
    def box(p, c, s):
        q = np.abs(p - c) - np.asarray(s) / 2
        return np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)
    ball = np.linalg.norm(p - [-40, 30, 15], axis=1) - 15
    return np.abs(np.minimum(np.minimum(box(p, [0, 0, -5], [300, 300, 10]), box(p, [0, 0, 30], [16, 16, 60])), ball))


@pytest.mark.parametrize("mode", ["geometric", "image"])
def test_points_against_the_exact_surface(mode):
    """Noise-free: RMS distance to the surface under 0.2 of the lateral pixel footprint (pitch x
    depth / f at each point)."""
    dev = _device(mode=mode, camera_noise=0.0)
    scene = _post_scene()
    view = scene.scan_sensor(cv.Sensor("t", dev, POSE))
    assert view.shape == (dev.steps, dev.image_rows)
    assert view.device.type == "grid" and view.reason_names == REASONS
    pts = view.points("device").reshape(-1, 3)
    ok = np.isfinite(pts).all(axis=1)
    assert ok.sum() > 0.5 * view.ranges.size
    footprint = pts[ok, 2] * dev.aspect_ratio_x / dev.focal_length
    d = _surface_distance(POSE.apply(pts[ok]))
    ratio = np.sqrt(np.mean((d / footprint) ** 2))
    assert ratio < 0.2, ratio
    if mode == "geometric":
        assert ratio < 0.02  # the rays themselves: only the ball's tessellation
    # the missing elements are NaN, the measured ones finite, and the codes say which
    assert ((view.reasons == 0) == view.valid).all()


def test_image_mode_agrees_with_the_geometric_mode():
    """The same sweep both ways: the same elements measured but for the undetected ones (a
    stripe cut by an edge, a shadow or the image's border, or too thin in the image where the
    floor is seen at grazing angles: 1.5% here), a few more measured by the image mode (the
    sheet's tails past a shadow's edge: 0.5%), and the points within the image mode's
    precision of each other."""
    scene = _post_scene()
    geo = scene.scan_sensor(cv.Sensor("t", _device(), POSE))
    img = scene.scan_sensor(cv.Sensor("t", _device(mode="image"), POSE))
    both = geo.valid & img.valid
    assert both.sum() >= 0.95 * geo.valid.sum()
    assert (img.valid & ~geo.valid).sum() <= 0.01 * geo.valid.sum()
    gap = np.linalg.norm(geo.points()[both] - img.points()[both], axis=-1)
    footprint = geo.points()[both][:, 2] * 0.08 / 12.0
    assert np.median(gap / footprint) < 0.1
    undetected = img.reasons == REASONS.index("undetected")
    assert (undetected == (geo.valid & ~img.valid)).all()


def test_noise_and_seed():
    """Camera noise moves the points by a fraction of a pixel; the same seed gives the same view."""
    scene = _post_scene()
    s = cv.Sensor("t", _device(mode="image", camera_noise=3.0, seed=7), POSE)
    a, b = scene.scan_sensor(s), scene.scan_sensor(s)
    assert np.array_equal(a.ranges, b.ranges, equal_nan=True) and (a.reasons == b.reasons).all()
    c = scene.scan_sensor(dataclasses.replace(s, device=dataclasses.replace(s.device, seed=8)))
    assert not np.array_equal(a.ranges, c.ranges, equal_nan=True)


# -- missing data against independently cast shadows -------------------------------------------
def _moller_trumbore(o, d, tri):
    """(N, T) ray parameters of every ray's hit on every triangle (inf = none): plain numpy,
    independent of Embree."""
    v0, v1, v2 = tri[:, 0], tri[:, 1], tri[:, 2]
    e1, e2 = v1 - v0, v2 - v0
    p = np.cross(d[:, None, :], e2[None])
    det = np.einsum("ntk,tk->nt", p, e1)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        s = o[:, None, :] - v0[None]
        u = np.einsum("ntk,ntk->nt", s, p) * inv
        q = np.cross(s, e1[None])
        v = np.einsum("ntk,nk->nt", q, d) * inv
        t = np.einsum("ntk,tk->nt", q, e2) * inv
    hit = (np.abs(det) > 1e-12) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    return np.where(hit, t, np.inf)


def _independent_reasons(scene, dev, pose):
    """Per element: (measured, laser shadow, camera occlusion) from first principles. The
    element's line is where the light plane meets the camera row's plane; the surface points on
    it seen by the camera (inside the image, nothing on the segment to the optical centre) and
    lit (nothing on the segment to the laser, ahead of the mirror) are classified as
    docs/triangulation.md says."""
    tri = np.concatenate([pose.apply_inverse(s.triangles()[0])[s.triangles()[1]] for _, s in scene.objects])
    K, H = dev.steps, dev.image_rows
    shadow = np.zeros((K, H), bool)
    occlusion = np.zeros((K, H), bool)
    measured = np.zeros((K, H), bool)
    M = np.array([dev.baseline, 0.0, dev.offset])
    lo = (-0.5 - dev.cx) * dev.aspect_ratio_x / dev.focal_length
    hi = (dev.image_cols - 0.5 - dev.cx) * dev.aspect_ratio_x / dev.focal_length

    def clear(a, q):  # no triangle crosses the segment a -> q short of its ends
        v = q - a
        L = np.linalg.norm(v, axis=1)
        tt = _moller_trumbore(a, v / L[:, None], tri)
        return ~((tt > 1e-4) & (tt < L[:, None] - 1e-4)).any(axis=1)

    yp = (np.arange(H) - dev.cy) * dev.aspect_ratio_y
    m = np.stack([np.zeros(H), np.full(H, dev.focal_length), -yp], axis=1)
    for k in range(K):
        th = np.radians(dev.theta[0] + (k + 0.5) * (dev.theta[1] - dev.theta[0]) / K)
        n = np.array([np.cos(th), 0.0, np.sin(th)])
        u = np.cross(n, m)
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        X0 = np.array([np.linalg.lstsq(np.stack([n, mi]), [n @ M, 0.0], rcond=None)[0] for mi in m])
        o = X0 - 2000.0 * u
        t = _moller_trumbore(o, u, tri)
        row, face = np.nonzero(np.isfinite(t))
        Q = o[row] + t[row, face, None] * u[row]
        keep = (Q[:, 2] > 0) & (Q[:, 0] / Q[:, 2] >= lo) & (Q[:, 0] / Q[:, 2] <= hi)
        row, Q = row[keep], Q[keep]
        if not len(Q):
            continue
        fwd = np.array([-np.sin(th), 0.0, np.cos(th)])
        lit = ((Q - M) @ fwd > 0) & clear(np.broadcast_to(M, Q.shape).copy(), Q)
        seen = clear(np.zeros_like(Q), Q)
        measured[k, row[lit & seen]] = True
        shadow[k, row[seen & ~lit]] = True
        occlusion[k, row[lit & ~seen]] = True
    return measured, shadow & ~measured, occlusion & ~measured


@pytest.mark.parametrize("mode", ["geometric", "image"])
def test_missing_data_against_shadows_cast_independently(mode):
    """Laser shadow and camera occlusion, each as the sensor reports it, against the same cast
    by plain numpy rays from the laser and from the camera: IoU >= 0.98 for each kind.

    The image mode's shadows have soft edges: the sheet's tails light the surface up to half
    its width past the central plane's shadow, and a stripe found there is measured. With the
    sheet 2.6 pixels wide, as here, its IoU reads 0.99; with sheets 4-8 pixels wide on coarser
    grids, 0.93-0.97 (docs/triangulation.md)."""
    scene = _shadow_scene()
    dev = _device(mode=mode, offset=80.0, steps=160, image_rows=180, image_cols=240, aspect_ratio_x=0.054,
                  aspect_ratio_y=0.054, stripe_width=3.2)
    view = scene.scan_sensor(cv.Sensor("t", dev, POSE))
    measured, shadow, occlusion = _independent_reasons(scene, dev, POSE)
    code = view.reasons
    name = {n: k for k, n in enumerate(view.reason_names)}
    theirs_shadow = np.isin(code, [name["laser_shadow"], name["shadow_and_occlusion"]])
    theirs_occl = np.isin(code, [name["camera_occlusion"], name["shadow_and_occlusion"]])
    for ours, theirs, kind in ((shadow, theirs_shadow, "laser shadow"), (occlusion, theirs_occl, "camera occlusion")):
        assert ours.sum() >= 300, kind  # the scene does show this kind
        iou = (ours & theirs).sum() / (ours | theirs).sum()
        assert iou >= 0.98, (kind, iou, ours.sum(), theirs.sum())
    if mode == "geometric":
        assert (view.valid == measured).mean() >= 0.999


# -- the pipeline ------------------------------------------------------------------------------
def test_seed_by_triangulation_and_a_spherical_scanner_fuse_into_one_model():
    """examples/triangulation.toml's six sensors (geometric mode) with the seed's first spherical
    scanner, in either order: every plane closed, the volume within 0.5% of the exact slab's,
    the two orders within 0.05% of each other."""
    from crossview.scene import volume_between

    tri = cv.load_scene(ROOT / "examples" / "triangulation.toml")
    seed = cv.load_scene(ROOT / "examples" / "seed.toml")
    planes = cv.parse_planes("z:0.25:59.75:0.5")
    tof = seed.scan_sensor(seed.sensors[0])
    stripes = [tri.scan_sensor(s) for s in tri.sensors]
    exact = volume_between(tri, planes)
    volumes = []
    for views in ([tof] + stripes, stripes[::-1] + [tof]):
        model = cv.CrossSectionModel(planes)
        for v in views:
            model.update(v)
        assert model.closed_planes == len(planes)
        assert abs(model.volume / exact - 1) < 0.005
        volumes.append(model.volume)
    assert abs(volumes[0] / volumes[1] - 1) < 5e-4


def test_a_view_keeps_its_reasons_through_files_and_the_database(tmp_path):
    scene = _post_scene()
    view = scene.scan_sensor(cv.Sensor("t", _device(steps=32, image_rows=40, image_cols=60), POSE))
    path = tmp_path / "t.npz"
    view.save(path)
    back = cv.load_view(path)
    assert back.reason_names == REASONS and (back.reasons == view.reasons).all()
    assert np.array_equal(back.ranges, view.ranges, equal_nan=True)
    assert np.array_equal(back.device.directions(), view.device.directions(), equal_nan=True)
    from crossview.database import ModelDatabase

    db = ModelDatabase.create(tmp_path / "m.db", cv.parse_planes("z:1:50:1"))
    db.add(view)
    stored = db.stored_view(1)
    db.close()
    assert stored.reason_names == REASONS and (stored.reasons == view.reasons).all()


def test_cli_simulates_and_fuses_a_triangulation_scene(tmp_path):
    scene = tmp_path / "t.toml"
    text = (ROOT / "examples" / "triangulation.toml").read_text().replace("steps = 256", "steps = 96")
    text = text.replace("image_rows = 480", "image_rows = 160").replace("image_cols = 640", "image_cols = 214")
    text = text.replace("aspect_ratio_x = 0.02", "aspect_ratio_x = 0.06").replace("aspect_ratio_y = 0.02",
                                                                                 "aspect_ratio_y = 0.06")
    scene.write_text(text)
    out = tmp_path / "views"
    r = subprocess.run([sys.executable, "-m", "crossview", "simulate", str(scene), "-o", str(out), "--json"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    view = cv.load_view(out / "tri1.npz")
    assert view.shape == (96, 160) and view.reasons is not None
    r = subprocess.run([sys.executable, "-m", "crossview", "fuse", str(scene), "--planes", "z:0.5:59.5:1", "-o",
                        str(tmp_path / "m"), "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    assert report["closed_planes"] >= 55, report["closed_planes"]


BAD = [
    ("baseline = 100.0", "baseline = 0.0", "baseline"),  # zero baseline (and offset 0)
    ("theta = [2.0, 34.0]", "theta = [-60.0, -50.0]", "theta"),  # the stripe never enters the image
    ("theta = [2.0, 34.0]", "theta = [-10.0, 10.0]\noffset_unused = 1", "offset_unused"),  # unknown key
    ("offset = 0.0", "offset = 0.0\nmode = \"fast\"", "mode"),
    ("focal_length = 16.0", "focal_length = -16.0", "focal_length"),
]


@pytest.mark.parametrize("old, new, key", BAD, ids=[b[2] for b in BAD])
def test_bad_sensor_parameters_are_one_line_errors_naming_the_key(tmp_path, old, new, key):
    text = (ROOT / "examples" / "triangulation.toml").read_text()
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new, 1))
    r = subprocess.run([sys.executable, "-m", "crossview", "simulate", str(path), "-o", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and "tri1" in lines[0], r.stderr


def test_a_camera_that_sees_the_light_plane_edge_on_is_refused_by_the_cli(tmp_path):
    """The light plane passes (almost) through the optical centre: the camera cannot see it as
    a stripe that moves with depth."""
    text = (ROOT / "examples" / "triangulation.toml").read_text()
    for old, new in (("baseline = 100.0", "baseline = -36.4"), ("offset = 0.0", "offset = 100.0"),
                     ("theta = [2.0, 34.0]", "theta = [20.0, 20.0001]"), ("steps = 256", "steps = 1")):
        text = text.replace(old, new, 1)
    path = tmp_path / "edge-on.toml"
    path.write_text(text)
    r = subprocess.run([sys.executable, "-m", "crossview", "simulate", str(path), "-o", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "tri1" in r.stderr and "theta" in r.stderr and "edge-on" in r.stderr


def test_a_light_plane_through_the_optical_centre_is_refused():
    """The camera would see that plane edge-on: no depth from the stripe's position."""
    with pytest.raises(cv.InputError, match="theta"):  # one step, at 20 degrees: B cos 20 + b sin 20 = 0
        _device(baseline=-100.0 * np.tan(np.radians(20.0)), offset=100.0, theta=(10.0, 30.0), steps=1)
