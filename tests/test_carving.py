"""Free-space evidence: maps against analytic ranges, and stray fragments dropped by other views."""

import numpy as np
import pytest
import shapely

import crossview as cv
from conftest import ray_sphere, spherical_sensor
from crossview.model.carving import FreeSpaceMap, maps_from_state, maps_state

PLANES = cv.ParallelPlanes.from_range([0, 0, 1], 0.25, 59.75, 0.5)


@pytest.fixture(scope="module")
def sphere_view():
    sensor = spherical_sensor([0, -150, 0], [0, 0, 0], rows=128, cols=128, alpha=(-12, 12), beta=(-12, 12))
    return cv.Scene([("ball", cv.sphere([0, 0, 0], 20))], [sensor]).scan()[0]


def test_map_against_analytic_sphere(sphere_view):
    fmap = FreeSpaceMap.from_view(sphere_view)
    rng = np.random.default_rng(1)
    origin = sphere_view.pose.translation
    # beams towards points on the sphere's front half, well inside its silhouette
    target = rng.normal(size=(4000, 3)) * [12, 0, 12] / 3
    dirs = target - origin
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    r = ray_sphere(origin, dirs, [0, 0, 0], 20)
    hit = np.isfinite(r)
    dirs, r = dirs[hit], r[hit]
    assert len(r) > 3000
    in_front = origin + dirs * (r - 2.0)[:, None]
    behind = origin + dirs * (r + 2.0)[:, None]
    assert fmap.seen_through(in_front, 0.5).mean() > 0.97
    assert not fmap.seen_through(behind, 0.5).any()
    assert not fmap.seen_through(in_front, 3.0).any()  # 2 mm in front is within a 3 mm tolerance
    # no evidence: beside the ball (no return), behind the sensor, outside the field of view
    beside = origin + np.array([[30.0, 150.0, 0.0], [0.0, -50.0, 0.0], [200.0, 10.0, 0.0]])
    assert not fmap.seen_through(beside, 0.1).any()


def test_map_is_the_same_under_a_rigid_motion(sphere_view):
    M = cv.Pose(cv.rotation_matrix({"axis": [1, 2, 3], "angle": 40.0}), [5.0, -3.0, 8.0])
    moved = cv.RangeImage(sphere_view.ranges, sphere_view.device, M.compose(sphere_view.pose), name="moved")
    a, b = FreeSpaceMap.from_view(sphere_view), FreeSpaceMap.from_view(moved)
    pts = np.random.default_rng(2).uniform(-25, 25, (3000, 3)) + [0, -20, 0]
    R, t = M.rotation, M.translation
    here, there = a.seen_through(pts, 0.5), b.seen_through(pts @ R.T + t, 0.5)
    assert here.mean() > 0.1  # plenty of points in front of the ball
    assert np.mean(here == there) > 0.999  # (a point on a bin edge may fall either way)


def test_marking_seen_points_is_an_or_over_the_maps(sphere_view):
    from crossview.errors import InputError

    a = FreeSpaceMap.from_view(sphere_view)
    M = cv.Pose(cv.rotation_matrix({"axis": [0, 0, 1], "angle": 90.0}), [0.0, 0.0, 0.0])
    b = FreeSpaceMap.from_view(cv.RangeImage(sphere_view.ranges, sphere_view.device, M.compose(sphere_view.pose)))
    pts = np.random.default_rng(4).uniform(-60, 60, (4000, 3))
    tol = np.random.default_rng(5).uniform(0.1, 2.0, len(pts))
    one, two = a.seen_through(pts, tol), b.seen_through(pts, tol)
    assert one.any() and two.any() and (one != two).any()
    seen = np.zeros(len(pts), bool)
    assert a.mark_seen(pts, tol, seen) is seen and np.array_equal(seen, one)
    b.mark_seen(pts, tol, seen)
    assert np.array_equal(seen, one | two)
    marked = np.zeros(len(pts), bool)
    marked[::7] = True  # (marked before: stays marked, whatever the map holds)
    assert np.array_equal(a.mark_seen(pts, tol, marked), one | (np.arange(len(pts)) % 7 == 0))
    with pytest.raises(InputError, match="mark_seen: seen must"):
        a.mark_seen(pts, tol, np.zeros(len(pts), np.int8))
    with pytest.raises(InputError, match="mark_seen: seen must"):
        a.mark_seen(pts, tol, np.zeros(len(pts) - 1, bool))


def test_map_state_round_trip(sphere_view):
    maps = [FreeSpaceMap.from_view(sphere_view)] * 2
    back = maps_from_state(maps_state(maps))
    pts = np.random.default_rng(3).uniform(-25, 25, (500, 3))
    assert len(back) == 2
    assert np.array_equal(back[1].seen_through(pts, 0.5), maps[1].seen_through(pts, 0.5))
    assert maps_from_state({}) == []


def test_ghost_patch_is_carved_by_the_other_views():
    """A patch of one view floats 4 mm in front of a cylinder (a ghost, like stray returns or a
    misregistered scan): alone it leaves contour points off the object; the two other views saw
    through them, so the fused model has none, in either order, and equals the clean model's size."""
    cyl = cv.cylinder([0, 0, -30], [0, 0, 1], 60, 20)

    def at(deg):
        a = np.radians(deg)
        return spherical_sensor([200 * np.sin(a), -200 * np.cos(a), 10], [0, 0, 0], rows=192, cols=192,
                                alpha=(-9, 9), beta=(-9, 9), name=f"s{deg}")

    views = cv.Scene([("cyl", cyl)], [at(0), at(30), at(-30)]).scan()
    planes = cv.ParallelPlanes.from_range([0, 0, 1], -20, 20, 2.0)
    ranges = views[0].ranges.copy()
    rows, cols = ranges.shape
    ranges[rows // 2 - 30:rows // 2 + 30, cols // 2 - 30:cols // 2 + 30] -= 4.0
    ghost = views[0].with_ranges(ranges)

    def off_object(seq):
        model = cv.CrossSectionModel(planes)
        for v in seq:
            model.update(v)
        n = 0
        for k in range(len(model)):
            b = cyl.section(planes[k]).boundary
            for c in model[k]:
                n += int((shapely.distance(shapely.points(c.points2d), b) > 0.5).sum())
        return n, model.num_points

    alone, _ = off_object([ghost])
    assert alone > 100  # the ghost's points are there (the test can fail)
    clean = off_object(views)
    assert clean[0] == 0
    for seq in ([ghost, views[1], views[2]], [views[1], views[2], ghost]):
        bad, size = off_object(seq)
        assert bad == 0
        assert abs(size / clean[1] - 1) < 0.05


def _circle(radius, t0, t1, n):
    t = np.linspace(t0, t1, n)
    return np.stack([radius * np.cos(t), radius * np.sin(t)], axis=1)


def test_fragment_outside_a_loop_is_spliced_in_inside_one_absorbed():
    """A loop whose stretch cut 1.5 mm inside the surface (a misregistered or short-cut copy)
    takes in the fragment a view measured outside it; a fragment inside it is a duplicate."""
    from crossview.errors import InputError
    from crossview.model.pieces import Piece
    from crossview.model.tidy import absorb_alongside_loops

    t = np.linspace(0.0, 2.0 * np.pi, 200, endpoint=False)
    r = np.where((t > 1.0) & (t < 1.6), 8.5, 10.0)  # the loop runs 1.5 mm inside over 0.6 rad
    loop_pts = np.stack([r * np.cos(t), r * np.sin(t)], axis=1)
    n = len(t)
    loop = Piece(loop_pts, np.ones(n), np.full(n, 0.3), np.full(n, 0.05), True, "", "")
    frag_pts = _circle(10.0, 0.9, 1.7, 40)  # the true surface, the loop's (CCW) way
    frag = Piece(frag_pts, np.ones(40), np.full(40, 0.3), np.full(40, 0.05), False, "missing", "missing")

    def radial_error(p):
        return np.abs(np.hypot(*p.pts.T) - 10.0)

    (spliced,) = absorb_alongside_loops([loop.copy(), frag.copy()], outside="splice")
    assert spliced.closed and radial_error(spliced).max() < 0.2  # the short cut is gone
    assert shapely.Polygon(spliced.pts).is_valid  # no spike at the junctions
    (absorbed,) = absorb_alongside_loops([loop.copy(), frag.copy()], outside="absorb")
    assert radial_error(absorbed).max() > 1.4  # the loop as it was
    kept = absorb_alongside_loops([loop.copy(), frag.copy()], outside="keep")
    assert len(kept) == 2  # waits for the free-space carving
    inner = Piece(_circle(9.2, 2.5, 3.3, 40), np.ones(40), np.full(40, 0.3), np.full(40, 0.05), False,
                  "missing", "missing")  # inside the material: a misregistered duplicate
    (only,) = absorb_alongside_loops([loop.copy(), inner], outside="splice")
    assert radial_error(only).max() > 1.4
    with pytest.raises(InputError, match="absorb, keep, splice"):
        absorb_alongside_loops([loop.copy(), frag.copy()], outside="merge")


def test_the_long_run_screen_of_all_pieces_at_once_is_each_pieces_own():
    # carve cuts a piece where a view saw through CARVE_RUN points in a row or more, or all of
    # it however short: the screen of every piece at once against the rule piece by piece,
    # with runs that would join across a piece's end
    from crossview.model.carving import _long_runs_all, _runs

    def one_piece(f, n):
        if f.all():
            return f.copy()
        out = np.zeros_like(f)
        for a, b in _runs(f):
            out[a:b] = b - a >= n
        return out

    rng = np.random.default_rng(3)
    sizes = np.concatenate([rng.integers(1, 30, 300), [1, 2, 3, 3, 5]])
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    flags = rng.random(offsets[-1]) < rng.choice([0.2, 0.6, 0.95, 1.0], len(sizes)).repeat(sizes)
    got = _long_runs_all(flags, offsets, 3)
    want = np.concatenate([one_piece(flags[a:b], 3) for a, b in zip(offsets[:-1], offsets[1:])])
    assert np.array_equal(got, want)
    whole = [j for j, (a, b) in enumerate(zip(offsets[:-1], offsets[1:])) if flags[a:b].all() and b - a < 3]
    assert whole and got.sum() > 0 and (got != flags).sum() > 0  # (short pieces seen whole, short runs left)
