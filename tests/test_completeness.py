"""Completeness stays honest on concave parts: it never claims more than the model covers.

Truth is the share of the exact slices' contours within 0.5 mm of the model's curves. The
scenes are not the planning benchmark's: a step with a pocket in its riser, a block with
two angled blind bores, a cylinder with a channel cut into its side.
"""

import numpy as np
import pytest
import shapely

import crossview as cv

DEVICE = cv.SphericalDevice(256, 256, (-14.0, 14.0), (-14.0, 14.0))
TEMPLATE = cv.Sensor("t", DEVICE, cv.Pose.identity())


def coverage(model, solid, footprint=0.5):
    covered = total = 0.0
    for k, plane in enumerate(model.planes):
        exact = solid.section(plane).boundary
        if exact.length == 0:
            continue
        samples = shapely.line_interpolate_point(exact, np.arange(0, exact.length, 0.25))
        curves = [np.vstack([c.points2d, c.points2d[:1]]) if c.closed else c.points2d for c in model[k]]
        d = shapely.distance(samples, shapely.MultiLineString(curves)) if curves else np.full(len(samples), np.inf)
        covered += float(np.sum(d <= footprint))
        total += len(samples)
    return covered / total


SCENES = {
    "stepped": lambda: cv.difference([cv.union([cv.box([0, 0, 10], [60, 60, 20]), cv.box([15, 0, 30], [30, 60, 20])]),
                                      cv.box([0, 20, 15], [30, 22, 14])]),
    "bored": lambda: cv.difference([cv.box([0, 0, 20], [60, 40, 40]),
                                    cv.cylinder([31, 0, 20], [-1, 0, -0.2], 16, 5),
                                    cv.cylinder([0, -21, 22], [0, 1, 0.3], 10, 7)]),
    "channel": lambda: cv.difference([cv.cylinder([0, 0, 0], [0, 0, 1], 40, 30),
                                      cv.box([-22, 0, 20], [20, 12, 30])]),
}


@pytest.mark.parametrize("name", sorted(SCENES))
@pytest.mark.parametrize("ring", [(3, 10.0), (4, 35.0), (5, 60.0)], ids=["3@10", "4@35", "5@60"])
def test_completeness_never_claims_more_than_is_covered(name, ring):
    solid = SCENES[name]()
    scene = cv.Scene([(name, solid)], [])
    planes = cv.ParallelPlanes.from_range([0, 0, 1], 1.5, 37.5, 3.0)
    lo, hi = solid.bounds
    centre = 0.5 * (np.asarray(lo) + np.asarray(hi))
    model = cv.CrossSectionModel(planes)
    claims = []
    for n, sensor in enumerate(cv.ring_candidates(centre, 300.0, ring[0], TEMPLATE, elevation=ring[1], phase=-90)):
        model.update(scene.scan_sensor(sensor))
        truth = coverage(model, solid)
        assert model.completeness <= truth + 0.02, (n + 1, model.completeness, truth)
        claims.append(model.completeness)
    assert np.all(np.diff(claims) > -0.05)  # (more views: the bound does not collapse)
    assert claims[-1] > 0.6


def test_a_concavity_is_taken_to_run_as_deep_as_the_unseen_space_behind_its_mouth():
    # a slot 12 mm wide and 20 mm deep in a box's -y side, looked into from 35 degrees either
    # side of its axis (its walls half hidden behind its lips), the box's back seen too
    solid = cv.difference([cv.box([0, 0, 10], [60, 40, 20]), cv.box([0, -10.5, 10], [12, 20, 30])])
    scene = cv.Scene([("slotted", solid)], [])
    planes = cv.ParallelPlanes.from_range([0, 0, 1], 10.0, 10.0, 1.0)
    model = cv.CrossSectionModel(planes)
    for az in (-55.0, -125.0, 35.0, 145.0):
        sensor = cv.ring_candidates([0, 0, 10], 300.0, 1, TEMPLATE, elevation=20.0, phase=az)[0]
        model.update(scene.scan_sensor(sensor))
    (gap,) = model.gaps(0)
    (hidden,) = model.hidden_lengths(0)
    assert gap.reasons == ("jump", "jump") and gap.length == pytest.approx(12.0, abs=0.5)  # across the slot
    missing = (1 - coverage(model, solid)) * solid.section(planes[0]).boundary.length
    # more than the half circle over the chord, at least what is missing, no deeper than the box
    assert hidden > 2 * gap.length and hidden >= missing - 0.5
    assert hidden <= gap.length + 2 * 40.0 + 1.0


def test_a_summary_keeps_the_completeness_of_its_own_view(seed_scene):
    seed_views = seed_scene.scan()
    planes = cv.parse_planes("z:5:55:5")
    model = cv.CrossSectionModel(planes)
    first = model.update(seed_views[0])  # (not read yet)
    model.update(seed_views[1])
    alone = cv.CrossSectionModel(planes)
    alone.update(seed_views[0])
    assert first.completeness == pytest.approx(alone.completeness, abs=1e-12)
    assert first.completeness < model.completeness


def _walls(lines, closed):
    """Pieces as _to_wall takes them (points, offsets, closed), and as GEOS lines."""
    pts = np.concatenate(lines).astype(float)
    starts = np.concatenate([[0], np.cumsum([len(q) for q in lines])]).astype(np.int64)
    geos = shapely.MultiLineString([np.vstack([q, q[:1]]) if c else q for q, c in zip(lines, closed) if len(q) > 1])
    return (pts, starts, np.array(closed, bool)), geos


def _rays_by_geos(mid, direction, reach, skip, walls, box):
    """The rule written per ray with GEOS: from mid + skip along the direction, to the first
    measured contour, at most the reach; within the box, 0 for a ray that lies outside it."""
    want = np.empty(len(mid))
    for g in range(len(mid)):
        if reach[g] <= skip[g]:
            want[g] = max(reach[g], 0.0)
            continue
        ray = shapely.LineString([mid[g] + skip[g] * direction[g], mid[g] + reach[g] * direction[g]])
        far = reach[g]
        if box is not None:
            ends = shapely.get_coordinates(shapely.intersection(ray, shapely.box(*box[0], *box[1])))
            if not len(ends):
                want[g] = 0.0
                continue
            far = np.max(np.hypot(*(ends - mid[g]).T))
        hits = shapely.get_coordinates(shapely.intersection(ray, walls))
        want[g] = min(far, np.min(np.hypot(*(hits - mid[g]).T))) if len(hits) else far
    return want


def test_the_depth_rays_stop_at_the_first_contour_within_the_box():
    # the gaps' rays (crossview.model.hidden._to_wall, a kernel over all of a plane's) against
    # GEOS, ray by ray
    from crossview.model.hidden import _to_wall

    rng = np.random.default_rng(5)
    lines = [np.cumsum(rng.normal(0, 1.0, (30, 2)), axis=0) + rng.uniform(-8, 8, 2) for _ in range(6)]
    lines += [rng.uniform(-8, 8, (1, 2)), rng.uniform(-3, 3, (5, 2))]  # (a lone point holds no segment)
    walls, geos = _walls(lines, [False, True, False, False, True, False, False, True])
    box = (np.array([-6.0, -5.0]), np.array([7.0, 6.0]))
    n = 400
    mid = rng.uniform(-10, 10, (n, 2))
    ang = rng.uniform(0, 2 * np.pi, n)
    direction = np.column_stack([np.cos(ang), np.sin(ang)])
    reach = rng.uniform(-1, 15, n)
    skip = rng.uniform(0, 2, n)
    for b in (box, None):
        got = _to_wall(mid, direction, reach, skip, walls, b)
        want = _rays_by_geos(mid, direction, reach, skip, geos, b)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
        stopped = (got < np.maximum(reach, 0)) & (got > 0)
        assert stopped.sum() > 50 and (got == 0).sum() > 20  # (rays meeting walls, and rays outside the box)
    # a ray that meets nothing, unclipped, runs its reach exactly (as GEOS's caller took it):
    # gaps whose rays meet nothing then tie exactly, and the first keeps the depth they share
    free = want == np.maximum(reach, 0)
    assert free.sum() > 50 and np.array_equal(got[free], want[free])


def test_the_depth_rays_on_exact_geometry_stop_where_geos_says():
    # axis-aligned walls and rays: rays through vertices, along a wall (the overlap's near
    # end), touching the box's side, a wall of zero-length segments, a loop's closing side
    from crossview.model.hidden import _to_wall

    square = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]])
    lines = [square, np.array([[6.0, -2.0], [6.0, 1.0], [6.0, 1.0], [6.0, 3.0]]), np.array([[8.0, 0.0], [8.0, 0.0]])]
    walls, geos = _walls(lines, [True, False, False])
    box = (np.array([0.0, -2.0]), np.array([8.0, 4.0]))
    mid = np.array([[2.0, 2.0], [2.0, 2.0], [-1.0, 0.0], [5.0, 1.0], [5.0, 1.0], [2.0, 4.0], [2.0, -1.0],
                    [7.0, 0.0], [-3.0, 2.0], [2.0, 2.0]])
    direction = np.array([[1.0, 0.0], [0.0, -1.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0],
                          [1.0, 0.0], [-1.0, 0.0], [-1.0, 0.0]])
    direction /= np.hypot(*direction.T)[:, None]
    reach = np.full(len(mid), 10.0)
    skip = np.full(len(mid), 0.5)
    for b in (box, None):
        got = _to_wall(mid, direction, reach, skip, walls, b)
        want = _rays_by_geos(mid, direction, reach, skip, geos, b)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    # (from the square's middle: its right side 2 away, its bottom 2; along its bottom from
    # outside: its corner; on to the post at x = 6 through its doubled point; up past it;
    # along its top side, on it from the start; past the lone doubled point at x = 8)
    assert got[:8].tolist() == [2.0, 2.0, 1.0, 1.0, 10.0, 0.5, pytest.approx(np.sqrt(2)), 10.0]


def _deepest_of_groups(depth, deep, rects, min_area):
    """The rule, worked out by overlays: the rectangles ``rects`` of gaps ``deep`` overlapping
    by more than ``min_area``, chained, form a group; its deepest gap (the first among equals)
    keeps its depth, the others count nothing."""
    group = list(range(len(deep)))

    def root(i):
        while group[i] != i:
            i = group[i]
        return i

    for i in range(len(deep)):
        for j in range(i + 1, len(deep)):
            if shapely.intersection(rects[i], rects[j]).area > min_area:
                group[root(i)] = root(j)
    want = depth.copy()
    roots = np.array([root(i) for i in range(len(deep))])
    for r in set(roots.tolist()):
        members = deep[roots == r]
        want[members[members != members[np.argmax(depth[members])]]] = 0.0
    return want


@pytest.mark.parametrize("n", [12, 60, 300])  # (300: beyond the array screen, the tree's branch)
def test_overlapping_unseen_space_is_counted_once_by_its_deepest_gap(n):
    from crossview.model import hidden

    rng = np.random.default_rng(n)
    t = rng.uniform(0, 40, (n, 2))
    h = t + rng.normal(0, 3, (n, 2))
    d = h - t
    normal = np.column_stack([d[:, 1], -d[:, 0]]) / np.hypot(d[:, 0], d[:, 1])[:, None]
    depth = np.where(rng.random(n) < 0.15, 0.0, rng.uniform(0, 6, n))
    depth[rng.integers(0, n, 3)] = 4.0  # (ties)
    got = hidden._once(t, h, normal, depth)
    deep = np.flatnonzero(depth > 0)
    rects = shapely.polygons(np.stack([t[deep], h[deep], h[deep] + depth[deep, None] * normal[deep],
                                       t[deep] + depth[deep, None] * normal[deep]], axis=1))
    assert np.array_equal(got, _deepest_of_groups(depth, deep, rects, 0.0))
    assert (got[deep] == 0).sum() > 0 and (got[deep] > 0).sum() > 1  # (groups of several, and several groups)


def _rectangles(rng, n, grid):
    """Gap rectangles as _once_all makes them (tail, head, head + depth normal, tail + depth
    normal); on a grid, many share an edge's line or a corner, or only touch."""
    t, h = rng.uniform(0, 10, (n, 2)), rng.uniform(0, 10, (n, 2))
    depth = rng.uniform(0.1, 3, n)
    if grid:
        t, h, depth = np.round(t), np.round(h), np.round(depth) + 1
        h[1::3] = t[0:-1:3][: len(h[1::3])]  # (a gap's head where another's tail is)
        h[t == h] += 1
    d = h - t
    normal = np.column_stack([d[:, 1], -d[:, 0]]) / np.hypot(d[:, 0], d[:, 1])[:, None]
    normal *= rng.choice([-1.0, 1.0], n)[:, None]
    return np.stack([t, h, h + depth[:, None] * normal, t + depth[:, None] * normal], axis=1)


def test_the_rectangles_overlap_kernel_decides_only_what_floating_point_can():
    from crossview.model._quad_overlap import APART, OVERLAP, UNDECIDED, quad_overlaps

    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    quads = np.array([square, square + [1, 0], square + [0.5, 0.25], square + [3, 3], square + [1, 1],
                      square[::-1] + [0.9, 0.9], [[0, 0], [1, 0], [1, 0], [0, 0]]])
    pairs = np.array([[0, 1], [0, 2], [0, 3], [0, 4], [0, 5], [0, 6], [2, 1]], np.int64)
    got = quad_overlaps(quads, pairs[:, 0].copy(), pairs[:, 1].copy())
    # a shared edge and a shared corner are left to GEOS, as is a quadrilateral of no area; a
    # clockwise one is tested as well as a counter-clockwise one
    assert got.tolist() == [UNDECIDED, OVERLAP, APART, UNDECIDED, OVERLAP, UNDECIDED, OVERLAP]
    rng = np.random.default_rng(5)
    decided = 0
    for grid in (False, True):
        corners = _rectangles(rng, 200, grid)
        a, b = np.triu_indices(len(corners), 1)
        got = quad_overlaps(corners, a, b)
        rects = shapely.polygons(corners)
        geos = shapely.intersects(rects[a], rects[b]) & ~shapely.touches(rects[a], rects[b])
        sure = got != UNDECIDED
        assert np.array_equal(got[sure] == OVERLAP, geos[sure])
        assert (got == UNDECIDED).any() == grid  # (only the grid's touching pairs are left to GEOS)
        decided += int(sure.sum())
    assert decided > 30000


def test_touching_rectangles_keep_their_depths():
    from crossview.model import hidden

    rng = np.random.default_rng(6)
    corners = _rectangles(rng, 120, grid=True)
    t, h = corners[:, 0], corners[:, 1]
    depth = np.hypot(*(corners[:, 3] - t).T)
    normal = (corners[:, 3] - t) / depth[:, None]
    got = hidden._once(t, h, normal, depth)
    # (the overlay of two rectangles that only touch at a rotated edge may leave a sliver of
    # rounding: an area above 1e-12 is taken as shared)
    assert np.array_equal(got, _deepest_of_groups(depth, np.arange(len(t)), shapely.polygons(corners), 1e-12))
    # a row of gaps side by side, each rectangle sharing an edge with the next: all keep their
    # depths (they only touch); one more across two of them shares area with both
    n = 8
    t = np.column_stack([np.arange(n + 1.0), np.zeros(n + 1)])
    t[n] = [2.5, 0.0]
    h = t + [1.0, 0.0]
    normal = np.tile([0.0, 1.0], (n + 1, 1))
    depth = 1.0 + np.arange(n + 1) % 3
    got = hidden._once(t[:n], h[:n], normal[:n], depth[:n])
    assert np.array_equal(got, depth[:n])
    got = hidden._once(t, h, normal, depth)
    assert got.tolist() == [1, 2, 3, 0, 2, 3, 1, 2, 0]  # (2, 3 and the last: 2 the first of the deepest)


def test_values_kept_from_fewer_maps_are_those_worked_out_afresh(monkeypatch):
    """A plane whose pieces a view left alone keeps its gaps' depths only when the view's map
    sees none of the points the earlier maps judged: a column seen from two sides, then its top
    from a third (the lower planes kept: nothing of theirs seen), then straight down past its
    unseen side onto the floor (no plane changed, but every far side's space seen empty)."""
    import crossview.model.model as model_module
    from conftest import spherical_sensor

    column, floor = cv.box([0, 0, 50], [40, 40, 100]), cv.box([0, 0, -10], [400, 400, 20])
    planes = cv.ParallelPlanes.from_range([0, 0, 1], 10, 90, 10)
    sensors = [spherical_sensor([200, -200, 50], [0, 0, 50], alpha=(-12, 12), beta=(-12, 12), name="front"),
               spherical_sensor([200, 200, 50], [0, 0, 50], alpha=(-12, 12), beta=(-12, 12), name="side"),
               spherical_sensor([-200, -200, 90], [0, 0, 85], alpha=(-3, 3), beta=(-6, 6), name="top"),
               spherical_sensor([-36, 0, 200], [-36, 0, 0], alpha=(-3, 3), beta=(-3, 3), up=(1, 0, 0), name="past")]
    views = cv.Scene([("column", column), ("floor", floor)], sensors).scan()
    verdicts = []  # what the later maps said of the kept planes' points, a call per run of maps
    real = model_module.seen_by
    monkeypatch.setattr(model_module, "seen_by", lambda *a: verdicts.append(real(*a)) or verdicts[-1])
    model = cv.CrossSectionModel(planes)
    before = None
    for v in views:
        verdicts.clear()
        model.update(v)
        depths, hidden, c = model.gap_depths()[1], model.hidden_lengths(), model.completeness
        fresh = cv.CrossSectionModel.from_state(planes, model.state())
        assert c == fresh.completeness and np.array_equal(hidden, fresh.hidden_lengths()), v.name
        assert np.array_equal(depths, fresh.gap_depths()[1]), v.name
        if v.name == "top":  # the lower planes kept, their points unseen by the new map
            assert verdicts and not any(x.any() for x in verdicts)
        if v.name == "past":  # kept pieces, but their far sides seen empty: worked out again
            assert verdicts and any(x.any() for x in verdicts)
            assert not np.array_equal(hidden, before)
        before = hidden
