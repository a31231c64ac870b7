"""Device-frame cross-sections against the solids' exact slices, invariants and bad input."""

import numpy as np
import pytest
import shapely
import trimesh

import crossview as cv
from conftest import spherical_sensor

SEED_PLANES = cv.ParallelPlanes.from_range([0, 0, 1], 0.25, 59.75, 0.5)


def footprint(view, ranges):
    return ranges * view.device.angular_step()


def sharp_edges(solid, min_angle_deg=20.0):
    """(E, 2, 3) segments where the solid's faces meet at more than min_angle."""
    v, f = solid.triangles()
    m = trimesh.Trimesh(v, f, process=False)
    keep = m.face_adjacency_angles > np.radians(min_angle_deg)
    return v[m.face_adjacency_edges[keep]]


def distance_to_segments(p, seg):
    if len(seg) == 0:
        return np.full(len(p), np.inf)
    a, b = seg[:, 0], seg[:, 1]
    ab = b - a
    out = np.full(len(p), np.inf)
    for s in range(0, len(p), 2000):
        q = p[s:s + 2000, None, :]
        t = np.clip(np.einsum("pek,ek->pe", q - a, ab) / np.einsum("ek,ek->e", ab, ab), 0, 1)
        d = np.linalg.norm(q - (a + t[..., None] * ab), axis=-1).min(axis=1)
        out[s:s + 2000] = d
    return out


def errors(solid, sections, planes):
    """Per point: distance (plane coords) to the exact section's boundary, 3-D point, range."""
    d, pts, rng = [], [], []
    for k, plane in enumerate(planes):
        if not sections[k]:
            continue
        boundary = solid.section(plane).boundary
        for c in sections[k]:
            d.append(shapely.distance(shapely.points(c.points2d), boundary))
            pts.append(c.points)
            rng.append(c.ranges)
    return np.concatenate(d), np.vstack(pts), np.concatenate(rng)


def check_accuracy(solid, view, planes, min_points=1000, tol=0.02):
    sections = cv.extract_sections(view, planes)
    d, pts, rng = errors(solid, sections, planes)
    assert len(d) >= min_points
    assert np.mean(d <= tol) >= 0.99, np.percentile(d, [50, 99, 100])
    far = d > footprint(view, rng)
    if far.any():
        near_edge = distance_to_segments(pts[far], sharp_edges(solid)) <= footprint(view, rng[far])
        assert near_edge.all(), d[far][~near_edge].max()
    return sections


def test_seed_example_every_view_against_exact_slices(seed_scene):
    for view in seed_scene.scan():
        check_accuracy(seed_scene.solid, view, SEED_PLANES, min_points=20000)


@pytest.mark.parametrize("name", ["sphere", "cylinder", "torus"])
def test_primitives_against_exact_slices(name):
    solid = {"sphere": cv.sphere([0, 0, 20], 40),
             "cylinder": cv.cylinder([0, 0, -10], [0, 0, 1], 60, 30),
             "torus": cv.torus([0, 0, 20], [0.3, 0.2, 1.0], 35, 12)}[name]
    sensor = spherical_sensor([60.0, -270.0, 130.0], [0, 0, 20], rows=512, cols=512, alpha=(-12, 12), beta=(-14, 14))
    view = cv.Scene([(name, solid)], [sensor]).scan()[0]
    lo, hi = solid.bounds
    planes = cv.ParallelPlanes.from_range([0, 0, 1], lo[2] + 0.3, hi[2] - 0.3, 1.0)
    check_accuracy(solid, view, planes)
    # Oblique planes too: the family's normal need not be an axis.
    oblique = cv.ParallelPlanes(np.array([1.0, 0.5, 2.0]), np.linspace(-20, 60, 17))
    check_accuracy(solid, view, oblique, min_points=300)


def test_points_lie_on_their_planes_and_sections_index_by_plane(seed_scene):
    view = seed_scene.scan_sensor(seed_scene.sensors[0])
    sections = cv.extract_sections(view, SEED_PLANES)
    assert len(sections) == len(SEED_PLANES)
    for k, plane in enumerate(SEED_PLANES):
        for c in sections[k]:
            assert c.plane == k and c.view == "view1"
            assert np.abs(plane.signed_distance(c.points)).max() < 1e-9
            assert np.allclose(plane.to_2d(c.points), c.points2d)
            assert c.points.shape == (len(c), 3) and c.points2d.shape == (len(c), 2)
            assert not c.closed and len(c.end_reasons) == 2


def test_rigid_motion_of_sensor_and_planes_moves_curves_rigidly(seed_scene):
    from scipy.spatial.transform import Rotation

    view = seed_scene.scan_sensor(seed_scene.sensors[1])
    base = cv.extract_sections(view, SEED_PLANES)
    for seed in range(3):
        M = cv.Pose(Rotation.random(random_state=seed).as_matrix(), np.random.default_rng(seed).normal(size=3) * 100)
        moved_view = cv.RangeImage(view.ranges, view.device, M.compose(view.pose), view.units, view.name)
        moved_planes = cv.ParallelPlanes(M.rotation @ SEED_PLANES.normal, SEED_PLANES.heights, M.translation)
        moved = cv.extract_sections(moved_view, moved_planes)
        for k in range(len(SEED_PLANES)):
            assert len(moved[k]) == len(base[k])
            for a, b in zip(base[k], moved[k]):
                assert np.allclose(M.apply(a.points), b.points, atol=1e-6)
                assert a.end_reasons == b.end_reasons


def test_moving_scene_and_sensor_together_gives_the_same_curves():
    from scipy.spatial.transform import Rotation

    solid = cv.cone([0, 0, 0], [0, 0, 1], 60, 40, 20) | cv.box([0, 0, 10], [100, 60, 20])
    sensor = spherical_sensor([0.0, 281.91, 122.61], [0, 0, 20], rows=256, cols=256, alpha=(-12, 12), beta=(-14, 14))
    M = cv.Pose(Rotation.from_euler("zyx", [33, -20, 61], degrees=True).as_matrix(), [40.0, -15.0, 9.0])
    a = cv.extract_sections(cv.Scene([("o", solid)], [sensor]).scan()[0], SEED_PLANES)
    moved_sensor = cv.Sensor("s", sensor.device, M.compose(sensor.pose))
    b_view = cv.Scene([("o", solid.transformed(M.matrix))], [moved_sensor]).scan()[0]
    b = cv.extract_sections(b_view, cv.ParallelPlanes(M.rotation @ [0, 0, 1], SEED_PLANES.heights, M.translation))
    pa = M.apply(np.vstack([c.points for c in a.curves]))
    pb = np.vstack([c.points for c in b.curves])
    from scipy.spatial import cKDTree

    d_ab = cKDTree(pb).query(pa)[0]
    assert np.mean(d_ab < 1e-3) > 0.995 and abs(len(pa) - len(pb)) < 0.005 * len(pa)


def test_never_bridges_missing_data(seed_scene):
    view = seed_scene.scan_sensor(seed_scene.sensors[0])
    r = view.ranges.copy()
    r[:, 250:253] = np.nan  # a gap straight through the object
    holed = view.with_ranges(r)
    sections = cv.extract_sections(holed, SEED_PLANES)
    crossing = 0
    for c in sections.curves:
        cols = c.pixels[:, 1]
        assert not np.any((cols[:-1] < 250) & (cols[1:] > 252) | (cols[:-1] > 252) & (cols[1:] < 250))
        assert np.all((cols <= 249) | (cols >= 253))
        crossing += sum(1 for e, x in zip(c.end_reasons, (cols[0], cols[-1])) if e == "missing" and 248 < x < 254)
    assert crossing >= 2 * 100  # nearly every plane's curve ends on both sides of the gap


def test_never_bridges_a_jump_edge():
    front = cv.box([0, -60, 20], [40, 10, 60])  # a plate in front of a wider block
    back = cv.box([0, 40, 20], [150, 20, 60])
    sensor = spherical_sensor([0.0, -300.0, 20.0], [0, 0, 20], rows=300, cols=300, alpha=(-8, 8), beta=(-16, 16))
    view = cv.Scene([("front", front), ("back", back)], [sensor]).scan()[0]
    planes = cv.ParallelPlanes([0, 0, 1], [5.0, 20.5, 33.0])
    sections = cv.extract_sections(view, planes)
    for k in range(3):
        curves = sections[k]
        assert len(curves) == 3  # the plate's face, and the block's face on either side of it
        for c in curves:
            y = c.points[:, 1]
            assert np.ptp(y) < 1.0  # each curve stays on one face
            steps = np.linalg.norm(np.diff(c.points, axis=0), axis=1)
            assert steps.max() < 2.0
        jumps = [e for c in curves for e in c.end_reasons if e == "jump"]
        assert len(jumps) >= 2
        assert all(e in ("jump", "missing") for c in curves for e in c.end_reasons)


def test_planes_that_miss_the_object_give_nothing(seed_scene):
    view = seed_scene.scan_sensor(seed_scene.sensors[0])
    sections = cv.extract_sections(view, cv.ParallelPlanes([0, 0, 1], [-5.0, 61.0, 500.0]))
    assert [len(s) for s in sections] == [0, 0, 0]


def test_plane_through_the_sensor_and_beams_in_the_plane():
    ball = cv.sphere([0, 0, 0], 40)
    sensor = spherical_sensor([0.0, -250.0, 0.0], [0, 0, 0], rows=256, cols=256)
    view = cv.Scene([("ball", ball)], [sensor]).scan()[0]
    # z = 0 holds the sensor: every beam of the middle rows lies (nearly) in it.
    planes = cv.ParallelPlanes([0, 0, 1], [0.0])
    with np.errstate(all="raise"):
        sections = cv.extract_sections(view, planes)
    d, _, _ = errors(ball, sections, planes)
    assert len(d) > 50 and np.percentile(d, 99) < 0.02
    # A plane through the sensor in the radial family too.
    radial = cv.RadialPlanes([0, -250, 0], [0, 0, 1], [90.0])
    sections = cv.extract_sections(view, radial)
    assert sum(len(c) for c in sections[0]) > 50


def test_plane_containing_a_face_gives_the_section_just_above_it(seed_scene):
    # z = 20 holds the block's top face: the section is the cone's circle there, never the block outline.
    planes = cv.ParallelPlanes([0, 0, 1], [20.0])
    exact = seed_scene.solid.section(planes[0])
    assert np.isclose(exact.area, seed_scene.solid.section(cv.Plane([0, 0, 20.001], [0, 0, 1])).area, rtol=1e-3)
    for view in seed_scene.scan():
        sections = cv.extract_sections(view, planes)
        pts = np.vstack([c.points2d for c in sections[0]])
        radius = np.hypot(pts[:, 0], pts[:, 1])
        assert len(pts) > 100
        # On the cone's circle (to within a footprint on the face, seen obliquely), never on the
        # block's outline, which lies 3.3 mm or more inside it at |y| = 30 and 16.7 mm at |x| = 50.
        assert np.all(np.abs(radius - (40 - 20 / 3)) < 1.0)


def test_orientation_material_on_the_left():
    # From straight above, planes well above a sphere's equator and a torus's mid-plane give closed loops.
    ball = cv.sphere([-60, 0, -5], 30)
    ring = cv.torus([50, 0, 0], [0, 0, 1], 30, 10)
    sensor = spherical_sensor([0.0, 0.0, 400.0], [0, 0, 0], rows=512, cols=512, alpha=(-16, 16), beta=(-20, 20),
                              up=(0, 1, 0))
    view = cv.Scene([("ball", ball), ("ring", ring)], [sensor]).scan()[0]
    sections = cv.extract_sections(view, cv.ParallelPlanes([0, 0, 1], [7.0]))
    loops = [c for c in sections[0] if c.closed]
    assert len(loops) == 3
    centres = [c.points2d.mean(axis=0) for c in loops]
    areas = {round(float(c[0])): loop.signed_area for c, loop in zip(centres, loops)}
    outer_ring = max((l for l in loops if l.points2d[:, 0].mean() > 0), key=lambda l: abs(l.signed_area))
    inner_ring = min((l for l in loops if l.points2d[:, 0].mean() > 0), key=lambda l: abs(l.signed_area))
    ball_loop = next(l for l in loops if l.points2d[:, 0].mean() < 0)
    assert ball_loop.signed_area > 0 and outer_ring.signed_area > 0 and inner_ring.signed_area < 0
    assert np.isclose(ball_loop.signed_area, np.pi * (900 - 144), rtol=5e-3)
    assert np.isclose(outer_ring.signed_area, np.pi * (30 + np.sqrt(51)) ** 2, rtol=5e-3)
    assert np.isclose(-inner_ring.signed_area, np.pi * (30 - np.sqrt(51)) ** 2, rtol=1e-2)
    assert all(c.end_reasons == () for c in loops) and areas


def test_open_curves_keep_material_on_the_left(seed_scene):
    # The exact section's interior lies to the left of every extracted curve's direction.
    view = seed_scene.scan_sensor(seed_scene.sensors[2])
    sections = cv.extract_sections(view, SEED_PLANES)
    for k, plane in enumerate(SEED_PLANES):
        region = seed_scene.solid.section(plane)
        for c in sections[k]:
            if len(c) < 5:
                continue
            p = c.points2d
            t = np.diff(p, axis=0)
            keep = np.linalg.norm(t, axis=1) > 1e-9
            t = t[keep]
            mid = (0.5 * (p[1:] + p[:-1]))[keep]
            left = mid + 0.05 * np.column_stack([-t[:, 1], t[:, 0]]) / np.linalg.norm(t, axis=1)[:, None]
            inside = shapely.contains_xy(region, left[:, 0], left[:, 1])
            assert inside.mean() > 0.95


def test_guide_planes_on_a_tube_give_circles_of_its_radius():
    R, r = 60.0, 10.0
    tube = cv.torus([0, 0, 0], [0, 0, 1], R, r)
    sensor = spherical_sensor([0.0, 0.0, 250.0], [0, 0, 0], rows=400, cols=400, alpha=(-18, 18), beta=(-18, 18),
                              up=(0, 1, 0))
    view = cv.Scene([("tube", tube)], [sensor]).scan()[0]
    angles = np.radians(np.linspace(10, 80, 15))
    arc = np.column_stack([R * np.cos(angles), R * np.sin(angles), np.zeros_like(angles)])
    guide = cv.GuidePlanes(arc, step=5.0, radius=2 * r, spline=True)
    assert len(guide) >= 12
    for plane in guide:  # the planes are perpendicular to the arc
        assert abs(plane.normal @ plane.origin) < 1e-2 * R and abs(np.hypot(*plane.origin[:2]) - R) < 1e-3
    sections = check_accuracy(tube, view, guide, min_points=20 * len(guide))
    for k in range(len(guide)):
        pts = np.vstack([c.points2d for c in sections[k]])
        assert len(pts) > 20
        err = np.abs(np.hypot(pts[:, 0], pts[:, 1]) - r)
        assert err.max() < 0.05
        # Bounded planes: the tube's far side (2R away on the same plane) is cut off.
        assert all(np.linalg.norm(c.points - guide[k].origin, axis=1).max() <= 2 * r + 1e-9 for c in sections[k])


def _bounded_and_whole(view, guide, r, spline):
    """The sections of a view on guide planes bounded to ``r`` and on the same planes unbounded,
    checked against each other: the bounded curves are the runs of the unbounded curves' points
    inside the discs, in order, and where a curve was cut its cut ends are "bound"."""
    whole = cv.extract_sections(view, cv.GuidePlanes(guide, step=5.0, radius=100 * r, spline=spline))
    cut = cv.extract_sections(view, cv.GuidePlanes(guide, step=5.0, radius=r, spline=spline))
    n_cut = 0
    for k in range(len(whole)):
        for c in cut[k]:
            assert np.hypot(*c.points2d.T).max() <= r
            # its source: the unbounded curve holding its first point; the run is a stretch of it
            src = next(w for w in whole[k] if (w.points2d == c.points2d[0]).all(axis=1).any())
            i = int(np.flatnonzero((src.points2d == c.points2d[0]).all(axis=1))[0])
            idx = (i + np.arange(len(c))) % len(src)
            assert np.array_equal(src.points2d[idx], c.points2d) and (src.closed or i + len(c) <= len(src))
            if len(c) < len(src):
                n_cut += 1
                assert not c.closed
                before = i > 0 or src.closed
                after = i + len(c) < len(src) or src.closed
                assert c.end_reasons == ("bound" if before else src.end_reasons[0],
                                         "bound" if after else src.end_reasons[1])
                # a run ends where the next point along its source leaves the disc
                if after:
                    assert np.hypot(*src.points2d[(i + len(c)) % len(src)]) > r
        # every point of the unbounded curves inside the disc is in a run (but runs of one point)
        n_in = sum(int((np.hypot(*w.points2d.T) <= r).sum()) for w in whole[k])
        n_got = sum(len(c) for c in cut[k])
        assert n_in - len(list(whole[k])) * 2 <= n_got <= n_in
    return whole, cut, n_cut


def test_bounded_planes_cut_curves_into_runs_inside_their_discs():
    # Open curves: guide planes 6 mm off a tube's centre line, seen from above (each plane's
    # arc is centred 6 mm from its origin, so a disc of the tube's radius takes part of it).
    R, r = 60.0, 10.0
    tube = cv.torus([0, 0, 0], [0, 0, 1], R, r)
    sensor = spherical_sensor([0.0, 0.0, 250.0], [0, 0, 0], rows=300, cols=300, alpha=(-18, 18), beta=(-18, 18),
                              up=(0, 1, 0))
    angles = np.radians(np.linspace(10, 80, 15))
    arc = np.column_stack([(R + 6) * np.cos(angles), (R + 6) * np.sin(angles), np.zeros_like(angles)])
    whole, cut, n_cut = _bounded_and_whole(cv.Scene([("tube", tube)], [sensor]).scan()[0], arc, r, True)
    assert n_cut >= len(whole) // 2
    # Closed curves: planes facing the sensor through a ball's front cap, their origins 6 mm
    # off its axis; a circle that leaves the disc comes out as open runs, "bound" at both ends.
    ball = cv.sphere([0, 0, 0], 20.0)
    sensor = spherical_sensor([0.0, 0.0, 250.0], [0, 0, 0], rows=300, cols=300, alpha=(-8, 8), beta=(-8, 8),
                              up=(0, 1, 0))
    whole, cut, n_cut = _bounded_and_whole(cv.Scene([("ball", ball)], [sensor]).scan()[0],
                                           np.array([[6.0, 0.0, 1.0], [6.0, 0.0, 19.0]]), 16.0, False)
    closed = [c for s in whole for c in s if c.closed]
    assert len(closed) >= 3 and n_cut >= len(closed)
    assert not any(c.closed for s in cut for c in s)
    assert all(c.end_reasons == ("bound", "bound") for s in cut for c in s)


def test_a_planes_tiles_are_found_through_their_blocks_as_tile_by_tile(seed_scene):
    """The tiles near a plane of a general family are read block by block (a block out of reach
    keeps its tiles out of it): the same tiles as testing each tile's own sphere, for planes
    of every direction through the scanned part and past it."""
    from crossview.sections import _pixels
    from crossview.sections.extract import _GROUP, _TILE, _device_geometry

    view = seed_scene.scan_sensor(seed_scene.sensors[0])
    geo = _device_geometry(view.device)
    TH, TW = geo.halfsin.shape
    centres, radii = np.zeros((TH, TW, 3)), np.empty((TH, TW))
    _pixels.tile_spheres(view.ranges, geo.axes, geo.halfsin, _TILE, centres, radii)
    gc, gr = _pixels.group_spheres(centres, radii, _GROUP)
    rng = np.random.default_rng(2)
    mask = np.empty((TH, TW), bool)
    hits = 0
    for _ in range(400):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        d = -float(n @ centres[radii >= 0][rng.integers(int((radii >= 0).sum()))]) + rng.normal(scale=2.0)
        slack = float(rng.choice([0.0, 1e-3]))
        want = (radii >= 0) & (np.abs(centres @ n + d) <= radii + slack)
        count = _pixels.tiles_near(centres, radii, gc, gr, _GROUP, n, d, slack, mask)
        assert np.array_equal(mask, want) and count == int(want.sum())
        hits += count > 0
    assert hits > 300


def test_radial_planes_through_a_cylinder_axis():
    cyl = cv.cylinder([0, 0, 0], [0, 0, 1], 40, 25)
    sensor = spherical_sensor([0.0, -200.0, 90.0], [0, 0, 20], rows=300, cols=300, alpha=(-15, 15), beta=(-15, 15))
    view = cv.Scene([("cyl", cyl)], [sensor]).scan()[0]
    radial = cv.RadialPlanes.evenly([0, 0, 0], [0, 0, 1], 12)
    # Vertical planes meet the top face at grazing angles near its rim: 0.05 mm, not 0.02.
    sections = check_accuracy(cyl, view, radial, min_points=500, tol=0.05)
    assert all(len(s) >= 1 for s in sections)


def test_organized_point_grid_gives_the_same_sections(seed_scene):
    view = seed_scene.scan_sensor(seed_scene.sensors[1])
    grid = cv.RangeImage.from_points(view.points("device"), view.pose, units=view.units, name="grid")
    assert grid.device.type == "grid"
    # one jump rule for both: a measured grid's default (75 degrees) is stricter than a sensor model's (85)
    assert grid.device.max_incidence < view.device.max_incidence
    a = cv.extract_sections(view, SEED_PLANES, max_incidence=82)
    b = cv.extract_sections(grid, SEED_PLANES, max_incidence=82)
    assert [len(x) for x in a] == [len(x) for x in b]
    for ca, cb in zip(a.curves, b.curves):
        assert np.allclose(ca.points, cb.points, atol=1e-4)


def test_grid_view_file_round_trip(seed_scene, tmp_path):
    view = seed_scene.scan_sensor(seed_scene.sensors[0])
    grid = cv.RangeImage.from_points(view.points("device"), view.pose, name="grid")
    grid.save(tmp_path / "g.npz")
    back = cv.load_view(tmp_path / "g.npz")
    assert np.array_equal(back.device.directions(), grid.device.directions(), equal_nan=True)
    assert back.ranges.tobytes() == grid.ranges.tobytes()


def test_median_filter_and_jump_edge_map():
    wall = cv.box([0, 0, 0], [400, 400, 10])
    sensor = spherical_sensor([0.0, 0.0, 305.0], [0, 0, 0], rows=128, cols=128, up=(0, 1, 0),
                              noise=cv.NoiseModel(sigma=0.2, seed=1))
    noisy = cv.Scene([("w", wall)], [sensor]).scan()[0]
    clean = cv.Scene([("w", wall)], [spherical_sensor([0.0, 0.0, 305.0], [0, 0, 0], rows=128, cols=128,
                                                      up=(0, 1, 0))]).scan()[0]
    smooth = cv.median_ranges(noisy, 3)
    inner = (slice(2, -2), slice(2, -2))
    assert np.std((smooth.ranges - clean.ranges)[inner]) < 0.6 * np.std((noisy.ranges - clean.ranges)[inner])
    # A step: the map flags the step and the silhouette, not the flat faces.
    step = cv.box([0, 0, 0], [400, 400, 10]) | cv.box([0, -100, 20], [400, 200, 30])
    view = cv.Scene([("s", step)], [spherical_sensor([0.0, 0.0, 305.0], [0, 0, 0], rows=128, cols=128,
                                                      up=(0, 1, 0))]).scan()[0]
    edges = cv.jump_edge_map(view)
    P = view.points("model")
    at_step = np.abs(P[..., 1]) < 1.0
    assert edges[at_step].mean() > 0.3
    assert edges[np.abs(P[..., 1]) > 20].mean() < 0.01
    # Passed to the extraction, the flagged pixels end curves as jump edges.
    sections = cv.extract_sections(view, cv.ParallelPlanes([1, 0, 0], [0.0]), jump_edges=edges)
    assert any("jump" in c.end_reasons for c in sections[0])


@pytest.mark.parametrize("call,message", [
    (lambda v: cv.extract_sections(v.ranges, SEED_PLANES), "expected a RangeImage"),
    (lambda v: cv.extract_sections(v, "z:0:1:1"), "expected a plane family"),
    (lambda v: cv.extract_sections(v, []), "non-empty sequence"),
    (lambda v: cv.extract_sections(v, SEED_PLANES, max_incidence=90), "max_incidence"),
    (lambda v: cv.extract_sections(v, SEED_PLANES, jump_slack=-1), "jump_slack"),
    (lambda v: cv.extract_sections(v, SEED_PLANES, jump_edges=np.zeros((3, 3), bool)), "jump_edges"),
    (lambda v: cv.ParallelPlanes([0, 0, 0], [1.0]), "normal: must not be zero"),
    (lambda v: cv.ParallelPlanes([0, 0, 1], []), "heights"),
    (lambda v: cv.ParallelPlanes([0, 0, 1], [1.0, 2.0, 1.0]), "given twice"),
    (lambda v: cv.GuidePlanes([[0, 0, 0]], 1.0, 1.0), "at least two"),
    (lambda v: cv.GuidePlanes([[0, 0, 0], [1, 0, 0]], -1.0, 1.0), "step"),
    (lambda v: cv.RadialPlanes([0, 0, 0], [0, 0, 1], [0.0], reference=[0, 0, 2]), "reference"),
])
def test_bad_input(seed_scene, call, message):
    view = seed_scene.scan_sensor(seed_scene.sensors[0])
    with pytest.raises(cv.InputError, match=message):
        call(view)


def test_unevenly_spaced_heights_match_evenly_spaced_ones(seed_scene):
    # The look-up-table path (uneven levels) must find the same curves as the arithmetic one.
    view = seed_scene.scan_sensor(seed_scene.sensors[0])
    even = cv.ParallelPlanes([0, 0, 1], [5.0, 10.0, 15.0, 30.0])
    uneven = cv.ParallelPlanes([0, 0, 1], [5.0, 10.0, 15.0, 30.0, 30.7])
    a = cv.extract_sections(view, even)
    b = cv.extract_sections(view, uneven)
    for k in range(4):
        assert len(a[k]) == len(b[k])
        for ca, cb in zip(a[k], b[k]):
            assert np.allclose(ca.points, cb.points)


@pytest.mark.parametrize("spec,count,first,last", [
    ("z:0.25:59.75:0.5", 120, 0.25, 59.75),
    ("x:-10:10:2.5", 9, -10.0, 10.0),
    ("y:0.040:0.180:0.001", 141, 0.040, 0.180),
    ("z:0:1:0.3", 4, 0.0, 0.9),
])
def test_axis_specs(spec, count, first, last):
    fam = cv.parse_planes(spec)
    assert len(fam) == count
    axis = {"x": 0, "y": 1, "z": 2}[spec[0]]
    assert np.isclose(fam[0].origin[axis], first) and np.isclose(fam[-1].origin[axis], last)
    assert fam[0].normal[axis] == 1.0


def test_family_files(tmp_path):
    p = tmp_path / "radial.toml"
    p.write_text('family = "radial"\naxis_point = [0, 0, 0]\naxis = [0, 0, 1]\ncount = 6\n')
    assert len(cv.parse_planes(str(p))) == 6
    (tmp_path / "guide.csv").write_text("0,0,0\n10,0,0\n20,5,0\n")
    p = tmp_path / "guide.toml"
    p.write_text('family = "guide"\nfile = "guide.csv"\nstep = 2.0\nradius = 5.0\n')
    assert len(cv.parse_planes(str(p))) >= 10
    p = tmp_path / "par.toml"
    p.write_text('family = "parallel"\nnormal = [0, 1, 0]\nheights = [1, 2, 5]\n')
    assert [pl.origin[1] for pl in cv.parse_planes(str(p))] == [1, 2, 5]
    p.write_text('family = "parallel"\nnormal = [0, 1, 0]\nheights = [1]\nstep = 2\n')
    with pytest.raises(cv.InputError, match="either heights or start/stop/step"):
        cv.parse_planes(str(p))
    p.write_text('family = "conic"\n')
    with pytest.raises(cv.InputError, match="not one of parallel, radial, guide"):
        cv.parse_planes(str(p))
    with pytest.raises(cv.CrossviewError, match="not found"):
        cv.parse_planes(str(tmp_path / "none.toml"))
    with pytest.raises(cv.InputError, match="AXIS:START:STOP:STEP"):
        cv.parse_planes("w:1:2:3")


def test_pinhole_view_against_exact_slices():
    ball = cv.sphere([0, 0, 0], 40)
    R = cv.look_at_rotation([0.0, -300.0, 60.0], [0, 0, 0], [0, 0, 1])
    sensor = cv.Sensor("cam", cv.PinholeDevice.from_fov(480, 640, 30.0), cv.Pose(R, [0.0, -300.0, 60.0]))
    view = cv.Scene([("ball", ball)], [sensor]).scan()[0]
    planes = cv.ParallelPlanes.from_range([0, 0, 1], -38.0, 38.0, 2.0)
    check_accuracy(ball, view, planes)


def test_mirrored_image_layout_keeps_material_on_the_left(seed_scene):
    # A scanner whose rows run the other way (alpha from +12 to -12) mirrors the image:
    # the curves must come out with the same orientation in the modeling frame.
    s0 = seed_scene.sensors[0]
    flipped = cv.Sensor("flip", cv.SphericalDevice(512, 512, (12.0, -12.0), (-14.0, 14.0)), s0.pose)
    a = cv.extract_sections(seed_scene.scan_sensor(s0), SEED_PLANES)
    b = cv.extract_sections(seed_scene.scan_sensor(flipped), SEED_PLANES)
    for k in (10, 50, 100):
        for ca in a[k]:
            # the curve of b that shares ca's middle point runs the same way
            mid = ca.points[len(ca) // 2]
            cb = min(b[k], key=lambda c: np.linalg.norm(c.points - mid, axis=1).min())
            i = int(np.argmin(np.linalg.norm(cb.points - mid, axis=1)))
            ta = ca.points[min(len(ca) // 2 + 1, len(ca) - 1)] - ca.points[max(len(ca) // 2 - 1, 0)]
            tb = cb.points[min(i + 1, len(cb) - 1)] - cb.points[max(i - 1, 0)]
            assert ta @ tb > 0


def test_sections_cli(seed_scene, tmp_path, capsys):
    import json

    from crossview.cli.main import main

    view = seed_scene.scan_sensor(seed_scene.sensors[0])
    view.save(tmp_path / "v.npz")
    out = tmp_path / "s.json"
    assert main(["sections", str(tmp_path / "v.npz"), "--planes", "z:0.25:59.75:0.5", "-o", str(out), "-q"]) == 0
    data = json.loads(out.read_text())
    assert data["format"] == "crossview-sections" and len(data["planes"]) == 120
    direct = cv.extract_sections(view, SEED_PLANES)
    assert sum(len(p["curves"]) for p in data["planes"]) == len(direct.curves)
    first = next(p for p in data["planes"] if p["curves"])
    assert set(first["curves"][0]) == {"closed", "points", "end_reasons"}
    assert main(["sections", str(tmp_path / "v.npz"), "--planes", "z:1:0:1", "-o", str(out)]) == 2
    assert "stop: must not be below start" in capsys.readouterr().err
    assert main(["sections", str(tmp_path / "none.npz"), "--planes", "z:0:1:1", "-o", str(out)]) == 2


def test_family_maps_many_points_like_each_plane():
    """PlaneFamily.to_3d / to_2d_all agree with each plane's own to_3d / to_2d (shared and own axes)."""
    rng = np.random.default_rng(5)
    for family in (cv.ParallelPlanes.from_range([1, 2, 3], -5.0, 5.0, 1.0),
                   cv.RadialPlanes.evenly([0, 0, 0], [0, 0, 1], 7)):
        k = rng.integers(0, len(family), 500)
        q = rng.uniform(-20, 20, (500, 2))
        expect3 = np.array([family[i].to_3d(p[None])[0] for i, p in zip(k, q)])
        assert np.allclose(family.to_3d(k, q), expect3, atol=1e-12)
        point = rng.normal(size=3) * 10
        each = np.array([plane.to_2d(point[None])[0] for plane in family])
        assert np.allclose(family.to_2d_all(point), each, atol=1e-12)


def test_two_threads_trace_the_same_curves_as_one_pass(seed_scene, monkeypatch):
    """A parallel family's image prepared in two halves and its levels traced on two threads
    (lower and upper halves) give every plane exactly the curves, in the order, one thread gives."""
    import crossview.sections.extract as ex

    view = seed_scene.scan_sensor(seed_scene.sensors[1])
    planes = cv.ParallelPlanes.from_range([0, 0, 1], 0.25, 59.75, 0.5)
    split_calls = []
    real_split = ex._level_split

    def spy(*args):
        split_calls.append(real_split(*args))
        return split_calls[-1]

    monkeypatch.setattr(ex, "_level_split", spy)
    threaded = cv.extract_sections(view, planes)
    assert split_calls and split_calls[0] is not None  # this view is large enough to be split
    assert view.ranges.size >= ex._HALVES_MIN  # the first passes run on two halves too
    monkeypatch.setattr(ex, "_level_split", lambda *args: None)
    monkeypatch.setattr(ex, "_HALVES_MIN", 1 << 62)
    single = cv.extract_sections(view, planes)
    for k in range(len(planes)):
        assert len(threaded[k]) == len(single[k])
        for a, b in zip(threaded[k], single[k]):
            assert a.closed == b.closed and a.end_reasons == b.end_reasons
            assert np.array_equal(a.points, b.points) and np.array_equal(a.pixels, b.pixels)


def test_level_split_halves_the_entries():
    import crossview.sections.extract as ex

    rng = np.random.default_rng(3)
    k0 = rng.integers(0, 90, 50000)
    counts = rng.integers(1, 4, 50000)
    split = ex._level_split(k0, counts, 100)
    per_level = np.zeros(100, np.int64)
    for a, c in zip(k0, counts):
        per_level[a:a + c] += 1
    lower = per_level[:split].sum() / per_level.sum()
    assert 0.45 < lower < 0.55
    assert ex._level_split(k0[:100], counts[:100], 100) is None  # too few to be worth a thread
    assert ex._level_split(k0, counts, 1) is None  # one level cannot be split


def test_candidate_cells_are_those_of_the_array_rule():
    """The kernel's candidates (its shortcut past cells of one band included) are exactly the
    cells the rule names: at most one corner without a return, and the valid corners' bands
    differing; in marked tiles and the cell rows asked for, ascending."""
    from crossview.sections import _pixels

    rng = np.random.default_rng(5)
    for trial in range(6):
        H, W, tile = 37 + trial, 45 - trial, 8
        band = rng.choice([-1, 0, 1, 2, 3], size=(H, W), p=[0.1, 0.6, 0.1, 0.1, 0.1]).astype(np.int32)
        band[: H // 3] = 1  # a stretch of one band, the shortcut's case
        band[H // 3: H // 3 + 3, : W // 2] = -1  # and one with no returns
        TH, TW = -(-(H - 1) // tile), -(-(W - 1) // tile)
        mask = rng.random((TH, TW)) < 0.7
        r0, r1 = 2, H - 4
        got = _pixels.candidate_indices(band, mask, tile, r0, r1)
        a, b, c, d = band[:-1, :-1], band[:-1, 1:], band[1:, 1:], band[1:, :-1]
        corners = np.stack([a, b, c, d])
        valid = corners >= 0
        hi = corners.max(axis=0)
        lo = np.where(valid, corners, np.iinfo(np.int32).max).min(axis=0)
        rule = ((~valid).sum(axis=0) <= 1) & (lo < hi)
        ii, jj = np.meshgrid(np.arange(H - 1), np.arange(W - 1), indexing="ij")
        rule &= mask[ii // tile, jj // tile] & (ii >= r0) & (ii < r1)
        assert got.tolist() == np.flatnonzero(rule).tolist()


def _count_points(view, planes, queue):
    s = cv.extract_sections(view, planes)
    queue.put(sum(len(c) for k in range(len(planes)) for c in s[k]))


def test_a_forked_child_extracts_with_its_own_thread(seed_scene):
    """The tracing thread does not survive a fork; the child must not wait for it."""
    import multiprocessing as mp

    view = seed_scene.scan_sensor(seed_scene.sensors[1])
    planes = cv.ParallelPlanes.from_range([0, 0, 1], 0.25, 59.75, 0.5)
    s = cv.extract_sections(view, planes)  # the parent's pool exists now
    expected = sum(len(c) for k in range(len(planes)) for c in s[k])
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_count_points, args=(view, planes, queue))
    child.start()
    child.join(30)
    if child.is_alive():
        child.kill()
        pytest.fail("the forked child hung waiting for the parent's tracing thread")
    assert child.exitcode == 0 and queue.get(timeout=5) == expected


def test_a_large_grids_handedness_is_read_on_a_subsample_with_the_full_grids_answer():
    """Above sixteen thousand cells the sign is read on every k-th row and column: the same answer as every
    cell, for a grid laid out either way round, and for the measured grids of real scans."""
    import numpy as np

    from crossview.sections.extract import _HANDED_MAX, _handedness

    for beta in ((-30.0, 30.0), (30.0, -30.0)):  # (columns towards +x, then mirrored)
        dev = cv.SphericalDevice(1600, 1400, (-20.0, 20.0), beta)
        d = dev.directions()
        assert d.shape[0] * d.shape[1] > _HANDED_MAX
        full = np.einsum("ijk,ijk->ij", np.cross(d[:-1, 1:] - d[:-1, :-1], d[1:, :-1] - d[:-1, :-1]), d[:-1, :-1])
        assert _handedness(dev) == (1 if np.median(full) > 0 else -1) == (1 if beta[0] < beta[1] else -1)
        # the same from the beams as a grid holds them (directions_at by indexing the grid)
        assert _handedness(cv.GridDevice(np.array(d))) == _handedness(dev)
    from pathlib import Path

    buddha = Path(__file__).resolve().parents[2] / "shared" / "data" / "stanford-happy-side" / "happySideRight.conf"
    if buddha.is_file():  # (measured grids: a scanner's points, their directions estimated)
        from crossview.rangeimage.readers import read_conf

        for view in read_conf(buddha)[::3]:
            d = view.device.directions()
            assert d.shape[0] * d.shape[1] > _HANDED_MAX
            full = np.einsum("ijk,ijk->ij", np.cross(d[:-1, 1:] - d[:-1, :-1], d[1:, :-1] - d[:-1, :-1]), d[:-1, :-1])
            assert _handedness(view.device) == (1 if np.median(full[np.isfinite(full)]) > 0 else -1)


def test_one_thread_extracts_what_two_do(seed_scene, monkeypatch):
    """CROSSVIEW_THREADS=1 (local Dask workers that take every core) runs the helper halves
    on the calling thread: the same curves, bit for bit."""
    from crossview._workers import worker
    from crossview.sections import extract as ex

    view = seed_scene.scan_sensor(seed_scene.sensors[1])
    assert view.ranges.size >= ex._HALVES_MIN  # (large enough to be split between threads)
    planes = cv.ParallelPlanes.from_range([0, 0, 1], 0.25, 59.75, 0.5)
    two = cv.extract_sections(view, planes).table
    monkeypatch.setenv("CROSSVIEW_THREADS", "1")
    worker.cache_clear()
    try:
        assert not hasattr(worker("trace"), "shutdown")  # no pool: the calling thread
        one = cv.extract_sections(view, planes).table
    finally:
        monkeypatch.delenv("CROSSVIEW_THREADS")
        worker.cache_clear()
    assert len(two) > 100
    for a, b in ((one.offsets, two.offsets), (one.plane, two.plane), (one.points2d, two.points2d),
                 (one.ends, two.ends), (one.closed, two.closed)):
        assert np.array_equal(a, b)


def test_the_measured_grids_step_median_is_each_windows_median():
    """median_along gives, at every pixel, the median of the finite values within half
    pixels along the axis, as np.nanmedian of that window:
    random grids with ties and missing values, every window size and axis."""
    import warnings

    import numpy as np

    from crossview.sections._pixels import median_along

    rng = np.random.default_rng(7)
    for trial in range(24):
        H, W = (int(x) for x in rng.integers(1, 30, 2))
        a = rng.random((H, W)).astype(np.float32)
        if trial % 2:
            a = np.round(a * 3).astype(np.float32)  # ties
        a[rng.random((H, W)) < 0.6 * rng.random()] = np.nan
        for half in (0, 1, 3):
            for axis in (0, 1):
                want = np.empty_like(a)
                for i in range(H):
                    for j in range(W):
                        lo, hi = (max(i - half, 0), min(i + half + 1, H)) if axis == 0 else (max(j - half, 0), min(j + half + 1, W))
                        win = a[lo:hi, j] if axis == 0 else a[i, lo:hi]
                        with warnings.catch_warnings():
                            warnings.simplefilter("ignore", RuntimeWarning)  # (an all-NaN window: NaN)
                            want[i, j] = np.nanmedian(win)
                assert np.array_equal(median_along(a, half, axis), want, equal_nan=True), (trial, half, axis)
