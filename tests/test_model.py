"""Multi-view fusion against the solids' exact slices and volumes."""

import numpy as np
import pytest
import shapely
from scipy.spatial import cKDTree

import crossview as cv
from conftest import spherical_sensor

PLANES = cv.ParallelPlanes.from_range([0, 0, 1], 0.25, 59.75, 0.5)


def slab_volume(solid, planes):
    """Exact volume of the solid between the family's first and last planes."""
    return solid.slab(planes.normal, float(planes.heights.min()), float(planes.heights.max())).volume


def contour_errors(model, solid):
    d = []
    for k, plane in enumerate(model.planes):
        b = solid.section(plane).boundary
        for c in model[k]:
            d.append(shapely.distance(shapely.points(c.points2d), b))
    return np.concatenate(d)


def true_coverage(model, solid, k, footprint):
    """Fraction of the exact contour's length within ``footprint`` of the model's curves on plane k."""
    exact = solid.section(model.planes[k]).boundary
    if exact.length == 0:
        return 1.0
    samples = shapely.line_interpolate_point(exact, np.arange(0, exact.length, 0.1))
    curves = [np.vstack([c.points2d, c.points2d[:1]]) if c.closed else c.points2d for c in model[k]]
    if not curves:
        return 0.0
    d = shapely.distance(samples, shapely.MultiLineString(curves))
    return float(np.mean(d <= footprint))


def build(views, planes=PLANES):
    model = cv.CrossSectionModel(planes)
    states = []
    for v in views:
        model.update(v)
        states.append((model.complete, model.completeness, len(model.gaps()), model.closed_planes))
    return model, states


_SEED_VIEWS = {}


def seed_model_views(scene):
    if "views" not in _SEED_VIEWS:
        _SEED_VIEWS["views"] = scene.scan()
    return _SEED_VIEWS["views"]


@pytest.fixture(scope="module")
def seed_views(seed_scene):
    return seed_model_views(seed_scene)


@pytest.fixture(scope="module")
def seed_model(seed_views):
    return build(seed_views)


@pytest.fixture(scope="module")
def noisy(seed_scene):
    views = [seed_scene.scan_sensor(cv.Sensor(s.name, s.device, s.pose, noise=cv.NoiseModel(sigma=0.1, seed=k)))
             for k, s in enumerate(seed_scene.sensors)]
    return views, build(views)[0]


def test_after_view_one_the_model_is_incomplete_and_lists_its_gaps(seed_scene, seed_views):
    model = cv.CrossSectionModel(PLANES)
    summary = model.update(seed_views[0])
    assert not summary.skipped and summary.points_added > 10000
    assert not model.complete and model.volume is None
    footprint = 300 * seed_views[0].device.angular_step()
    truth = np.mean([true_coverage(model, seed_scene.solid, k, footprint) for k in range(0, len(model), 4)])
    assert 0.1 < model.completeness <= truth + 0.02  # a lower bound of what is covered (docs/model.md)
    gaps = model.gaps()
    assert len(gaps) >= len(PLANES)  # at least one gap on every plane the view crosses
    for g in gaps:
        assert all(r in ("jump", "missing", "border", "bound") for r in g.reasons)
        assert np.isclose(g.start[2], PLANES.heights[g.plane]) and np.isclose(g.end[2], PLANES.heights[g.plane])
        # the gap joins a piece's tail to the head that follows it along the exact contour: both
        # ends lie on it, and no measured point lies on the contour between them
        ring = shapely.geometry.polygon.orient(seed_scene.solid.section(PLANES[g.plane]).geoms[0]
                                               if hasattr(seed_scene.solid.section(PLANES[g.plane]), "geoms")
                                               else seed_scene.solid.section(PLANES[g.plane]), 1.0).exterior
        plane = PLANES[g.plane]
        a, b = (shapely.points(plane.to_2d(np.array([g.start, g.end]))))
        assert shapely.distance(a, ring) < 0.1 and shapely.distance(b, ring) < 0.1
        s0, s1, L = ring.project(a), ring.project(b), ring.length
        unseen = (s1 - s0) % L
        assert unseen >= np.linalg.norm(g.end - g.start) - 0.2  # the straight estimate never exceeds it
        measured = np.concatenate([c.points2d for c in model[g.plane]])
        along = (shapely.line_locate_point(ring, shapely.points(measured)) - s0) % L
        inside = (along > 0.3) & (along < unseen - 0.3)
        assert not inside.any(), f"plane {g.plane}: {inside.sum()} measured points inside the gap"
    # the bounds of an incomplete model hold the true volume between the end planes
    lo, hi = model.volume_bounds
    exact = slab_volume(seed_scene.solid, PLANES)
    assert lo < exact < hi


def test_seed_complete_after_three_views(seed_scene, seed_model):
    model, states = seed_model
    assert [s[0] for s in states] == [False, False, True]
    assert states[0][1] < states[1][1] < states[2][1]  # completeness grows view by view
    assert len(model) == len(PLANES)
    for k in range(len(model)):
        curves = model[k]
        assert len(curves) == 1 and curves[0].closed and curves[0].signed_area > 0
    assert model.completeness == 1.0 and model.complete and model.gaps() == []
    exact = slab_volume(seed_scene.solid, PLANES)
    assert abs(model.volume / exact - 1) < 0.002
    # after view 2 (still open) the bounds hold the truth and are narrower than after view 1
    partial = cv.CrossSectionModel(PLANES)
    widths = []
    for v in seed_model_views(seed_scene)[:2]:
        partial.update(v)
        lo, hi = partial.volume_bounds
        assert lo < exact < hi
        widths.append(hi - lo)
    assert widths[1] < widths[0]
    d = contour_errors(model, seed_scene.solid)
    assert np.mean(d <= 0.05) >= 0.99
    mesh = model.to_mesh()
    assert mesh.is_watertight
    assert abs(mesh.volume / exact - 1) < 0.005
    lo, hi = model.bounds
    assert np.allclose(lo[:2], [-50, -40], atol=0.2) and np.allclose(hi[:2], [50, 40], atol=0.2)


def test_areas_match_exact_slices(seed_scene, seed_model):
    model, _ = seed_model
    for k in range(0, len(model), 7):
        exact = seed_scene.solid.section(model.planes[k]).area
        assert abs(model.area(k) / exact - 1) < 2e-3


def test_completeness_is_honest(seed_scene, seed_views):
    footprint = 300 * seed_views[0].device.angular_step()
    model = cv.CrossSectionModel(PLANES)
    for n, view in enumerate(seed_views):
        summary = model.update(view)
        for k in range(0, len(model), 5):
            cov = true_coverage(model, seed_scene.solid, k, footprint)
            if model.plane_closed(k):
                assert cov >= 0.995, (n, k, cov)
            else:
                # each gap is taken to hide what the unseen space beside it can hold: at least its
                # chord, and the plane claims no more than it covers
                chords = np.array([g.length for g in model.gaps(k)])
                assert np.all(model.hidden_lengths(k) >= chords - 1e-9)
                assert model.plane_completeness(k) <= cov + 0.02, (n, k, cov)
        assert summary.completeness == model.completeness
    total = np.mean([true_coverage(model, seed_scene.solid, k, footprint) for k in range(len(model))])
    assert model.complete and abs(model.completeness - total) < 0.005


def test_noise_averages_down(seed_scene, noisy):
    views, model = noisy
    assert model.complete
    exact = slab_volume(seed_scene.solid, PLANES)
    assert abs(model.volume / exact - 1) < 0.005
    d = contour_errors(model, seed_scene.solid)
    assert np.sqrt(np.mean(d ** 2)) <= 0.1
    # honest with noise too: every closed plane covers its exact contour within a footprint
    footprint = 300 * views[0].device.angular_step()
    assert min(true_coverage(model, seed_scene.solid, k, footprint) for k in range(len(model))) >= 0.995
    # Where two or more views saw the same stretch, the fused contour is better than where one did.
    per_view = [cv.extract_sections(v, PLANES) for v in views]
    overlap, single = [], []
    for k in range(0, len(PLANES), 3):
        b = seed_scene.solid.section(PLANES[k]).boundary
        trees = [cKDTree(np.vstack([c.points2d for c in s[k]])) for s in per_view if s[k]]
        for c in model[k]:
            seen = sum((t.query(c.points2d)[0] < 0.5).astype(int) for t in trees)
            err = shapely.distance(shapely.points(c.points2d), b)
            overlap.append(err[seen >= 2])
            single.append(err[seen == 1])
    rms_overlap = np.sqrt(np.mean(np.concatenate(overlap) ** 2))
    rms_single = np.sqrt(np.mean(np.concatenate(single) ** 2))
    assert len(np.concatenate(overlap)) > 1000 and rms_overlap < 0.9 * rms_single


@pytest.mark.parametrize("seed", [10, 30])
def test_noisy_views_close_for_other_noise_draws(seed_scene, seed):
    """Other draws of the same sigma = 0.1 mm noise close every plane too (these two left the
    lowest plane, a quarter millimetre above the block's bottom edge, open before points
    past a piece's end counted as new ground)."""
    views = [seed_scene.scan_sensor(cv.Sensor(s.name, s.device, s.pose, noise=cv.NoiseModel(sigma=0.1, seed=seed + k)))
             for k, s in enumerate(seed_scene.sensors)]
    model, _ = build(views)
    assert model.complete and model.closed_planes == len(PLANES)
    assert abs(model.volume / slab_volume(seed_scene.solid, PLANES) - 1) < 0.005


def test_view_order_and_repeats_do_not_matter(seed_scene, seed_views, seed_model):
    model, _ = seed_model
    shuffled, _ = build([seed_views[2], seed_views[0], seed_views[1]])
    again = cv.CrossSectionModel(PLANES)
    for v in (seed_views[1], seed_views[1], seed_views[0], seed_views[2], seed_views[0]):
        again.update(v)
    assert again.views == ["view2", "view1", "view3"]
    for other in (shuffled, again):
        assert other.complete
        assert abs(other.volume / model.volume - 1) < 5e-4
        for k in range(0, len(PLANES), 4):
            a, b = model[k][0], other[k][0]
            ring_a = shapely.LinearRing(a.points2d)
            ring_b = shapely.LinearRing(b.points2d)
            for this, ring in ((ring_a, ring_b), (ring_b, ring_a)):
                samples = shapely.line_interpolate_point(this, np.arange(0, this.length, 0.1))
                d = shapely.distance(samples, ring)
                assert np.mean(d < 0.02) > 0.99 and d.max() < 0.3  # within a footprint everywhere
    before = model.num_points
    assert model.update(seed_views[0]).skipped and model.num_points == before
    # the views as fused: a repeat leaves no second hash, name or map
    assert model.view_hashes == tuple(cv.CrossSectionModel.view_hash(v) for v in seed_views)
    assert model.views == [v.name for v in seed_views] and len(model.free_space) == len(seed_views)


def ring_of_sensors(target, count, distance, elevation, rows=400, cols=400, fov=14.0, phase=0.0):
    out = []
    for k in range(count):
        a = np.radians(phase + 360.0 * k / count)
        e = np.radians(elevation)
        p = np.asarray(target) + distance * np.array([np.cos(a) * np.cos(e), np.sin(a) * np.cos(e), np.sin(e)])
        out.append(spherical_sensor(p, target, rows=rows, cols=cols, alpha=(-fov, fov), beta=(-fov, fov),
                                    name=f"s{k}"))
    return out


def test_torus_gives_outer_and_inner_loops():
    R, r = 30.0, 10.0
    torus = cv.torus([0, 0, 0], [0, 0, 1], R, r)
    sensors = ring_of_sensors([0, 0, 0], 4, 260.0, 40.0)
    views = cv.Scene([("torus", torus)], sensors).scan()
    planes = cv.ParallelPlanes.from_range([0, 0, 1], 1.0, 8.0, 1.0)
    model, _ = build(views, planes)
    assert model.complete
    for k, z in enumerate(planes.heights):
        loops = sorted(model[k], key=lambda c: c.signed_area)
        assert len(loops) == 2 and all(c.closed for c in loops)
        inner, outer = loops
        half = np.sqrt(r * r - z * z)
        assert inner.signed_area < 0 < outer.signed_area
        assert np.isclose(outer.signed_area, np.pi * (R + half) ** 2, rtol=3e-3)
        assert np.isclose(-inner.signed_area, np.pi * (R - half) ** 2, rtol=5e-3)
        assert np.isclose(model.area(k), torus.section(planes[k]).area, rtol=3e-3)
    mesh = model.to_mesh()
    assert mesh.is_watertight and mesh.euler_number == 0  # a ring: genus one
    assert abs(mesh.volume / slab_volume(torus, planes) - 1) < 0.01


def test_two_separate_objects_give_two_loops_per_plane():
    objects = [("ball", cv.sphere([-45, 0, 0], 25)), ("post", cv.cylinder([40, 0, -30], [0, 0, 1], 60, 18))]
    sensors = ring_of_sensors([0, 0, 0], 4, 300.0, 25.0, fov=18.0, phase=45.0)
    views = cv.Scene(objects, sensors).scan()
    planes = cv.ParallelPlanes.from_range([0, 0, 1], -15.0, 15.0, 3.0)
    model, _ = build(views, planes)
    assert model.complete
    solid = cv.union([s for _, s in objects])
    for k in range(len(planes)):
        assert len(model[k]) == 2 and all(c.closed and c.signed_area > 0 for c in model[k])
        assert np.isclose(model.area(k), solid.section(planes[k]).area, rtol=3e-3)


def test_bad_input(seed_views):
    model = cv.CrossSectionModel(PLANES)
    with pytest.raises(cv.InputError, match="expected a RangeImage"):
        model.update("view1.npz")
    model.update(seed_views[0])
    other = cv.RangeImage(seed_views[1].ranges, seed_views[1].device, seed_views[1].pose, units="m", name="m")
    with pytest.raises(cv.InputError, match="units 'm' differ"):
        model.update(other)
    with pytest.raises(cv.InputError, match="incomplete"):
        model.to_mesh()


def test_observations_are_cut_at_leaps():
    """A segment longer than tan(85 deg) footprints is a depth edge: the observation is cut there."""
    from crossview.model.observe import _split_at_leaps
    from crossview.model.pieces import Piece

    x = np.r_[np.arange(10) * 0.1, 5.0 + np.arange(10) * 0.1]  # a 4 mm leap between 0.9 and 5.0
    pts = np.column_stack([x, np.zeros_like(x)])
    fp = np.full(len(x), 0.1)  # leap threshold 1.14 mm
    parts = _split_at_leaps(Piece(pts, np.ones(len(x)), fp, None, False, "border", "missing"))
    assert [len(p) for p in parts] == [10, 10]
    assert (parts[0].head, parts[0].tail, parts[1].head, parts[1].tail) == ("border", "jump", "jump", "missing")
    # a loop with one leap opens there, its ends at the leap
    t = np.linspace(0, 1.5 * np.pi, 60, endpoint=False)
    loop = np.column_stack([np.cos(t), np.sin(t)]) * 2.0  # 0.16 mm apart, a 2.8 mm closing chord
    (opened,) = _split_at_leaps(Piece(loop, np.ones(60), np.full(60, 0.1), None, True, "", ""))
    assert not opened.closed and len(opened) == 60 and (opened.head, opened.tail) == ("jump", "jump")
    assert np.allclose(opened.pts[0], loop[0]) and np.allclose(opened.pts[-1], loop[-1])
    # nothing to cut: the same piece back
    whole = Piece(loop[:30], np.ones(30), np.full(30, 0.1), None, False, "jump", "jump")
    assert _split_at_leaps(whole) == [whole]


def _piece(pts, fp=0.6, sig=0.01, closed=False, ends=("missing", "missing")):
    """A piece of unit weights and constant footprint and sigma through ``pts`` (N, 2), mm."""
    from crossview.model.pieces import Piece

    pts = np.asarray(pts, float)
    head, tail = ("", "") if closed else ends
    return Piece(pts, np.ones(len(pts)), np.full(len(pts), fp), np.full(len(pts), sig), closed, head, tail)


def _line_piece(x, fp=0.25, sig=0.05):
    """A piece along the x axis through ``x`` (mm)."""
    x = np.asarray(x, float)
    return _piece(np.column_stack([x, np.zeros_like(x)]), fp, sig)


def test_overshooting_ends_are_cut_and_joined():
    """Both ends run past the point where they meet (a silhouette's mixed pixels past a tip):
    the overshoots go and the piece closes; ends that never come within tolerance stay open."""
    from crossview.model.tidy import close_small_gaps

    t = np.arange(126) * (2 * np.pi / 126)  # vertices 0.5 mm apart on a 10 mm circle

    def at(r, a):
        return np.array([r * np.cos(a), r * np.sin(a)])

    body = [at(10.0, a) for a in t[3:]]
    tail = [at(10.8, t[0]), at(11.6, t[1])]  # runs on, outward, past the head
    head = [at(8.4, t[1]), at(9.2, t[2])]  # starts early, inward
    pts = np.array(head + body + tail)
    n = len(pts)

    assert np.hypot(*(pts[0] - pts[-1])) > 2 * (0.6 + 0.6) + 0.1  # the ends alone are too far apart
    (closed,) = close_small_gaps([_piece(pts, ends=("jump", "jump"))])
    assert closed.closed
    r = np.hypot(*closed.pts.T)
    assert np.abs(r - 10.0).max() <= 0.8 + 1e-9 and len(closed) >= n - 4  # only the overshoots went
    # an honest gap (ends 3 mm apart, nothing passing near) stays open
    (still_open,) = close_small_gaps([_piece([at(10.0, a) for a in t[3:-3]], ends=("jump", "jump"))])
    assert not still_open.closed


def test_spurs_are_cut_and_the_loop_closed():
    """An end that leaves the contour and ends in nothing (a near-tangent plane's crossings
    wandering off) is a spur: where the other end meets the contour at its root, the spur is
    cut and the loop closes. A strand of the same shape running into the material, or
    alongside the contour, is no spur and the piece stays open."""
    from crossview.model.tidy import close_small_gaps

    t = np.arange(126) * (2 * np.pi / 126)  # vertices 0.5 mm apart on a 10 mm circle (CCW)
    ring = np.column_stack([np.cos(t), np.sin(t)])
    body = 10.0 * np.vstack([ring[3:], ring[:3]])  # from the spur's root round to just before it

    def spur(radii):  # a radial strand at the root's angle, tip first
        return np.asarray(radii)[:, None] * ring[3]

    out = spur(np.arange(16.0, 10.2, -0.5))  # 12 points, 6 mm out of the material
    (cut,) = close_small_gaps([_piece(np.vstack([out, body]))])
    assert cut.closed and len(cut) == len(body)
    assert np.abs(np.hypot(*cut.pts.T) - 10.0).max() < 1e-9  # only the spur went
    inward = spur(np.arange(4.0, 9.8, 0.5))  # the same strand in the material: an inner wall
    (kept,) = close_small_gaps([_piece(np.vstack([inward, body]))])
    assert not kept.closed and len(kept) == len(inward) + len(body)
    # a strand 3 mm outside, running alongside the contour, is a second copy of that stretch
    along = 13.0 * ring[[9, 8, 7, 6, 5, 4]]
    (kept,) = close_small_gaps([_piece(np.vstack([along, body]))])
    assert not kept.closed


def test_spur_fragments_beside_a_loop_go_after_carving():
    """A short fragment with one end on a closed loop, the rest sticking out of its material
    and its other end touching nothing, is a spur: absorbed once the free space has judged
    (outside="splice"), kept before; a fragment whose free end meets another piece's is kept."""
    from crossview.model.tidy import absorb_alongside_loops

    t = np.arange(126) * (2 * np.pi / 126)
    ring = np.column_stack([np.cos(t), np.sin(t)])
    loop = _piece(10.0 * ring, closed=True)
    frag = _piece(np.arange(10.2, 16.0, 0.5)[:, None] * ring[30])  # root on the loop, tip 6 mm out
    assert absorb_alongside_loops([loop, frag], outside="splice") == [loop]
    assert absorb_alongside_loops([loop, frag], outside="keep") == [loop, frag]
    tip = frag.pts[-1]
    other = _piece(tip + np.column_stack([np.arange(1, 9) * 0.5, np.zeros(8)]))  # continues it
    assert absorb_alongside_loops([loop, frag, other], outside="splice") == [loop, frag, other]


def test_points_beyond_an_end_extend_it():
    """A short fragment starting just past an open piece's end (within the overlap
    tolerance, 0.71 mm here, but more than a footprint beyond) is new ground: kept and then
    joined, not folded into the end and lost; a fragment on the piece itself is redundant."""
    from crossview.model.pieces import merge_curve
    from crossview.model.tidy import close_small_gaps

    base = _line_piece(np.arange(0.0, 10.01, 0.25))  # 0 .. 10 mm, running +x
    pieces, grown = merge_curve([base.copy()], _line_piece([10.3, 10.45, 10.6]))
    assert grown == pytest.approx(0.3) and len(pieces) == 2
    (joined,) = close_small_gaps(pieces)
    assert joined.pts[-1, 0] == pytest.approx(10.6) and joined.pts[0, 0] == 0.0
    # the same fragment on the piece's own stretch adds nothing
    pieces, grown = merge_curve([base.copy()], _line_piece([7.3, 7.45, 7.6]))
    assert grown == 0.0 and len(pieces) == 1 and len(pieces[0]) == len(base)
    # and before its head (running the same way) too: new ground
    pieces, grown = merge_curve([base.copy()], _line_piece([-0.6, -0.45, -0.3]))
    assert grown == pytest.approx(0.3) and len(pieces) == 2


def test_joins_do_not_fold_the_contour_back():
    """A tail is not joined to a head that lies behind it (a redundant fragment the tail
    already passed): the join would fold the contour onto itself. One ahead is joined."""
    from crossview.model.tidy import close_small_gaps

    p = _line_piece(np.arange(10.0, 4.99, -0.25), fp=0.6, sig=0.01)  # runs -x, tail at x = 5
    behind = _line_piece([6.5, 6.3], fp=0.6, sig=0.01)  # 1.5 mm back: within the 2.4 mm tolerance
    out = close_small_gaps([p.copy(), behind])
    assert len(out) == 2 and len(out[0]) == len(p)
    ahead = _line_piece([3.5, 3.3], fp=0.6, sig=0.01)
    (joined,) = close_small_gaps([p.copy(), ahead])
    assert joined.pts[-1, 0] == pytest.approx(3.3)


def test_work_beside_the_fusion_changes_nothing(seed_views, monkeypatch):
    """The free-space map made on the second thread, beside the fusion, gives the very model
    made on one thread."""
    import crossview.model.model as mm

    assert seed_views[0].ranges.size >= mm._ASIDE_MIN  # the seed's views take the threaded path
    aside = build(seed_views)[0].state()
    monkeypatch.setattr(mm, "_ASIDE_MIN", 1 << 62)
    inline = build(seed_views)[0].state()
    assert aside.keys() == inline.keys()
    for key in aside:
        assert np.array_equal(np.asarray(aside[key]), np.asarray(inline[key])), key


def test_repeats_are_found_by_their_full_hash_behind_the_fingerprint(seed_views):
    """A view whose fingerprint (a sample of its ranges) matches a fused one is judged by its
    full content hash: a true repeat is skipped, a view differing only outside the sample is
    fused, and a model rebuilt from its state (no fingerprints) still skips repeats."""
    model = cv.CrossSectionModel(PLANES)
    model.update(seed_views[0])
    assert len(model._seen[0]) == 64  # the full SHA-256, taken beside the fusion
    assert model._seen[0] == cv.CrossSectionModel.view_hash(seed_views[0])
    ranges = np.array(seed_views[0].ranges)
    row = next(i for i in range(1, ranges.shape[0]) if i % 5 and np.isfinite(ranges[i]).any())
    col = int(np.flatnonzero(np.isfinite(ranges[row]))[0])
    ranges[row, col] += 1e-3  # outside the fingerprint's sample (every 5th row)
    twin = seed_views[0].with_ranges(ranges)
    assert model.view_fingerprint(twin) == model.view_fingerprint(seed_views[0])
    assert model.update(seed_views[0]).skipped
    assert not model.update(twin).skipped
    restored = cv.CrossSectionModel.from_state(PLANES, model.state())
    assert restored.update(seed_views[0]).skipped and restored.update(twin).skipped
    assert not restored.update(seed_views[1]).skipped


def test_the_join_screen_lets_go_only_planes_with_nothing_to_join(monkeypatch):
    """close_small_gaps screens a plane of a few pieces in scalar Python first: on random
    planes of 1-8 open arcs (some ends within a join tolerance, some pieces unchanged), the
    same pieces come back as from the rule's array work alone."""
    import crossview.model.tidy as tidy

    rng = np.random.default_rng(7)
    let_go = joined = 0
    for _ in range(500):
        pieces = []
        for _ in range(int(rng.integers(1, 9))):
            c, r = rng.uniform(-60, 60, 2), rng.uniform(2, 10)
            a0 = rng.uniform(0, 2 * np.pi)
            span = rng.uniform(0.5, 6.0) if rng.random() < 0.3 else rng.uniform(0.5, 3.5)
            t = a0 + np.linspace(0, span, int(rng.integers(3, 40)))
            pieces.append(_piece(c + r * np.column_stack([np.cos(t), np.sin(t)]), fp=rng.uniform(0.05, 0.6),
                                 sig=rng.uniform(0.001, 0.3)))
        stale = {id(p) for p in pieces if rng.random() < 0.3}
        fresh = (lambda p: id(p) not in stale) if stale else None
        screened = tidy.close_small_gaps(list(pieces), fresh=fresh)
        let_go += not tidy._may_join(list(pieces), {}, 2.0, fresh)
        monkeypatch.setattr(tidy, "_SCREEN_MAX", 0)
        exact = tidy.close_small_gaps(list(pieces), fresh=fresh)
        monkeypatch.setattr(tidy, "_SCREEN_MAX", 8)
        joined += len(exact) < len(pieces) or any(p.closed for p in exact)
        assert len(screened) == len(exact)
        for p, q in zip(screened, exact):
            assert p.closed == q.closed and np.array_equal(p.pts, q.pts)
    assert let_go > 30 and joined > 15, (let_go, joined)  # (both ways taken)
    # ends that overshoot each other: 1 mm apart, beyond the join tolerance (0.84 mm) but within
    # three of it, where the rule cuts the overshoots and joins
    p = _line_piece(np.arange(0.0, 10.01, 0.25), fp=0.2, sig=0.01)
    q = _piece(np.column_stack([np.arange(9.0, 20.01, 0.25), np.full(45, 0.05)]), fp=0.2, sig=0.01)
    assert tidy._may_join([p, q], {}, 2.0, None)
    (one,) = tidy.close_small_gaps([p, q])
    assert one.pts[0, 0] == 0.0 and one.pts[-1, 0] == pytest.approx(20.0)


def test_an_updates_gaps_closed_is_the_drop_in_the_models_gaps(seed_scene):
    """``gaps_closed`` (counted from the open pieces, without making the gaps) is what
    ``len(model.gaps())`` says before and after, view by view, also with noise (fragments,
    pieces whose tail pairs with another's head) and views in another order."""
    noisy = [seed_scene.scan_sensor(cv.Sensor(s.name, s.device, s.pose, noise=cv.NoiseModel(sigma=0.1, seed=40 + k)))
             for k, s in enumerate(seed_scene.sensors)]
    drops = []
    for views in (noisy, noisy[::-1]):
        model = cv.CrossSectionModel(PLANES)
        before = 0
        for v in views:
            s = model.update(v)
            after = len(model.gaps())
            assert s.gaps_closed == max(before - after, 0)
            drops.append(before - after)
            before = after
    assert max(drops) > 100 and min(drops) < 0  # (gaps both opened and closed)


def test_a_pickled_model_fuses_on_as_the_model_it_was_copied_from(seed_scene):
    """A model travels between processes as its arrays (Dask moves a block's model to another
    worker when it rebalances; a piece's cached length once held a weak reference, and the
    move failed and hung the run): the copy holds the same state and fuses the next view to
    the same model."""
    import pickle

    views = seed_scene.scan()
    model = cv.CrossSectionModel(cv.parse_planes("z:0.25:59.75:0.5"))
    for v in views[:2]:
        model.update(v)
    assert model.completeness > 0  # (every piece's length measured and cached)
    copy = pickle.loads(pickle.dumps(model))
    a, b = model.state(), copy.state()
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    model.update(views[2])
    copy.update(views[2])
    a, b = model.state(), copy.state()
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert (copy.volume, copy.completeness, copy.closed_planes) == (model.volume, model.completeness,
                                                                    model.closed_planes)


def test_a_trial_merge_never_writes_into_the_pieces_it_is_given(seed_scene, monkeypatch):
    """absorb_redundant tries its merges on twins of the plane's pieces (new objects on the same
    arrays, kept only when the merge is): that needs the merge to give pieces new arrays, never
    to write into theirs. Every trial here gets read-only arrays, and the model is the same."""
    import crossview.model.tidy as tidy

    real, calls = tidy.merge_curve, []

    def frozen(pieces, new):
        for q in [*pieces, new]:
            for a in (q.pts, q.w, q.fp, q.sig):
                a.flags.writeable = False  # (a write raises: "assignment destination is read-only")
        calls.append(len(pieces))
        return real(pieces, new)

    views = seed_scene.scan()
    planes = cv.parse_planes("z:0.25:59.75:0.5")
    plain = cv.CrossSectionModel(planes)
    for v in views:
        plain.update(v)
    monkeypatch.setattr(tidy, "merge_curve", frozen)
    tried = cv.CrossSectionModel(planes)
    for v in views:
        tried.update(v)
    assert calls  # (the seed's views give the rule candidates to try)
    a, b = plain.state(), tried.state()
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
