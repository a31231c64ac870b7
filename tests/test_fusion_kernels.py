"""The fusion's compiled screens against their definitions written with arrays: the kernels
must decide exactly as the rules say (docs/model.md), to the bit, on every kind of plane
(closed and open pieces, fragments of one point, pieces without ends)."""

import math

import numpy as np
import pytest

from crossview.model import _close_walk, tidy
from crossview.model.pieces import Piece


def _reference_candidates(pieces, fresh):
    """The redundancy screen's definition over whole arrays."""
    n = len(pieces)
    sizes = np.array([len(q) for q in pieces])
    ok = sizes >= 1
    off = np.concatenate([[0], np.cumsum(sizes)])
    P = np.concatenate([np.asarray(q.pts, np.float64) for q in pieces])
    lo = off[:-1][ok]
    box = np.full((n, 4), np.nan)
    box[ok, :2] = np.minimum.reduceat(P, lo, axis=0)
    box[ok, 2:] = np.maximum.reduceat(P, lo, axis=0)
    reach = np.zeros(n)
    reach[ok] = 3.0 * np.maximum.reduceat(np.concatenate([np.asarray(q.sig, np.float64) for q in pieces]), lo) \
        + 2.0 * np.maximum.reduceat(np.concatenate([np.asarray(q.fp, np.float64) for q in pieces]), lo)
    other = (sizes >= 2)[None, :] & ~np.eye(n, dtype=bool)
    r = np.where(sizes >= 2, reach, -np.inf)
    best = np.array([max([r[b] for b in range(n) if b != a], default=-np.inf) for a in range(n)])
    thresh = reach + best
    probe = P[np.stack([off[:-1], off[:-1] + sizes // 2, off[1:] - 1], axis=1).clip(0, len(P) - 1)]
    d = thresh[:, None, None]
    x, y, bx = probe[:, :, None, 0], probe[:, :, None, 1], box[None, None]
    inside = ((x >= bx[..., 0] - d) & (x <= bx[..., 2] + d) & (y >= bx[..., 1] - d) & (y <= bx[..., 3] + d)
              & other[:, None, :])
    near_cover = inside.any(axis=2).all(axis=1)
    new = np.array(fresh, bool)
    t = thresh[:, None]
    meets = ((box[None, :, 0] <= box[:, None, 2] + t) & (box[None, :, 2] >= box[:, None, 0] - t)
             & (box[None, :, 1] <= box[:, None, 3] + t) & (box[None, :, 3] >= box[:, None, 1] - t)
             & other & new[None, :])
    closed = np.array([q.closed for q in pieces])
    return np.flatnonzero(~closed & ok & near_cover & (new | meets.any(axis=1)) & np.isfinite(thresh))


def _random_plane(rng):
    pieces = []
    for _ in range(int(rng.integers(2, 7))):
        m = int(rng.choice([1, 2, 3, 5, 12]))
        pts = rng.uniform(-5, 5, 2) + np.cumsum(rng.normal(0, 0.5, (m, 2)), axis=0)
        dt = np.float32 if rng.random() < 0.5 else np.float64
        pieces.append(Piece(pts.astype(dt), np.ones(m, dt), rng.uniform(0.01, 0.5, m).astype(np.float16),
                            rng.uniform(0.01, 0.3, m).astype(np.float16), m >= 3 and rng.random() < 0.3))
    return pieces, list(rng.random(len(pieces)) < 0.5)


def test_the_redundancy_screen_picks_what_its_definition_picks():
    rng = np.random.default_rng(7)
    picked = 0
    for _ in range(3000):
        pieces, fresh = _random_plane(rng)
        want = _reference_candidates(pieces, fresh)
        assert np.array_equal(tidy._redundancy_candidates(pieces, fresh), want)
        picked += len(want) > 0
    assert 300 < picked < 2900  # (the planes drawn both pass and fail the screen)


def test_the_redundancy_screen_of_fewer_than_two_pieces_is_empty():
    p = Piece(np.zeros((3, 2)), np.ones(3), np.full(3, 0.1), np.full(3, 0.1))
    assert len(tidy._redundancy_candidates([], [])) == 0
    assert len(tidy._redundancy_candidates([p], [True])) == 0


@pytest.mark.parametrize("scale", [2.0, 1.5])
def test_the_tail_to_head_gaps_are_np_hypot_of_the_ends(scale):
    rng = np.random.default_rng(11)
    for _ in range(500):
        ends = []
        for _ in range(int(rng.integers(1, 7))):
            v = rng.normal(0, 3, 8) * 10.0 ** rng.uniform(-3, 1, 8)
            v[[2, 3, 6, 7]] = np.abs(v[[2, 3, 6, 7]])
            ends.append(None if rng.random() < 0.2 else tidy._Ends(*v.tolist()))
        gaps, tols = _close_walk.pair_gaps(tidy._ends_rows(ends), scale)
        for a, e in enumerate(ends):
            for b, f in enumerate(ends):
                if e is None or f is None:
                    assert gaps[a, b] == np.inf and tols[a, b] == -np.inf
                    continue
                assert gaps[a, b] == (np.inf if a == b else np.hypot(e.tx - f.hx, e.ty - f.hy))
                assert tols[a, b] == scale * (e.tfp + f.hfp) + 3 * np.hypot(min(e.tsig, e.tfp), min(f.hsig, f.hfp))
                # (the join rule's own tolerance, in scalar Python, to the last bit or so)
                assert math.isclose(tols[a, b], tidy._join_tol(e, f, scale), rel_tol=1e-12)


def test_the_join_screen_is_its_array_definition():
    rng = np.random.default_rng(5)
    tried = 0
    for _ in range(2000):
        n = int(rng.integers(1, 7))
        ends = []
        for _ in range(n):
            v = rng.normal(0, 1.0, 8)
            v[[2, 3, 6, 7]] = rng.uniform(0.05, 0.6, 4)
            ends.append(None if rng.random() < 0.15 else tidy._Ends(*v.tolist()))
        new = rng.random(n) < 0.6
        sizes = rng.choice([2, 3, 9], n)
        self_tol = np.array([tidy._join_tol(e, e) if e is not None else -np.inf for e in ends])
        self_gap = np.array([math.hypot(e.tx - e.hx, e.ty - e.hy) if e is not None else np.inf for e in ends])
        gaps, tols, own, todo = _close_walk.join_screen(tidy._ends_rows(ends), 2.0, new, sizes, self_tol, self_gap,
                                                  tidy.SPUR)
        want_gaps, want_tols = _close_walk.pair_gaps(tidy._ends_rows(ends), 2.0)
        want_gaps[~new[:, None] & ~new[None, :]] = np.inf
        assert np.array_equal(gaps, want_gaps) and np.array_equal(tols, want_tols)
        for trim in (0, 1):
            reach = (tidy.SPUR + 1) * self_tol if trim else self_tol
            want_own = new & (sizes >= 3) & (self_gap <= reach)
            want_todo = (sizes >= 3) & (want_own | (want_gaps <= (3 * want_tols if trim else want_tols)).any(axis=1))
            assert np.array_equal(own[trim], want_own) and np.array_equal(todo[trim], want_todo)
            tried += int(want_todo.any())
    assert tried > 200  # (the screens drawn let some pieces through)


def test_a_stored_piece_keeps_the_vertices_douglas_peucker_keeps_at_a_quarter_of_its_median_sigma():
    from crossview.model.pieces import _dp, _dp_kept_many, as_f64

    def kept(pts, sig, closed, tol=0.0, auto=True):
        return np.flatnonzero(_dp_kept_many(pts, sig, np.array([0, len(pts)], np.int64), np.array([closed]),
                                            np.ones(1, np.bool_), 12, tol, auto))

    rng = np.random.default_rng(3)
    dropped = 0
    for closed in (False, True):
        for _ in range(50):
            pts = as_f64(np.cumsum(rng.normal(0, 0.3, (int(rng.integers(30, 300)), 2)), axis=0))
            sig = as_f64(rng.uniform(0.01, 0.2, len(pts)))
            want = np.flatnonzero(_dp(pts, 0.25 * float(np.median(sig)), closed, 12))
            got = kept(pts, sig, closed)
            assert np.array_equal(got, want)
            dropped += len(got) < len(pts)
    assert dropped > 50  # (most of the walks drawn lose vertices)
    # a tolerance that is not positive keeps every vertex
    assert len(kept(pts, as_f64(np.zeros(len(pts))), False)) == len(pts)
    assert len(kept(pts, sig, False, -1.0, False)) == len(pts)
    # a given tolerance is used as it is
    assert np.array_equal(kept(pts, sig, True, 0.05, False), np.flatnonzero(_dp(pts, 0.05, True, 12)))
    # a piece not to simplify keeps every vertex, beside one that is simplified
    two = as_f64(np.vstack([pts, pts]))
    both = _dp_kept_many(two, as_f64(np.concatenate([sig, sig])), np.array([0, len(pts), 2 * len(pts)], np.int64),
                         np.array([False, False]), np.array([False, True]), 12, 0.0, True)
    assert both[:len(pts)].all() and np.array_equal(np.flatnonzero(both[len(pts):]), kept(pts, sig, False))


def _compacted_by_the_rule(p):
    """(pts, w, fp, sig, simplified) of piece ``p`` stored as the rule says, one piece at a
    time: untouched when already stored (float32 points and weights); else, unless simplified
    before or too short (8 points for a loop, 36 for an open piece), Douglas-Peucker at a
    quarter of its median sigma (every vertex where that is not positive); then float32
    points and weights, float16 footprints and sigmas."""
    from crossview.model.pieces import _dp, as_f64

    if p.pts.dtype == np.float32 and p.w.dtype == np.float32:
        return p.pts, p.w, p.fp, p.sig, p.simplified
    pts, w, fp, sig = p.pts, p.w, p.fp, p.sig
    if not p.simplified and len(pts) > (8 if p.closed else 36):
        tol = 0.25 * float(np.median(np.asarray(sig, np.float64)))
        if tol > 0:
            keep = np.flatnonzero(_dp(as_f64(pts), tol, p.closed, 12))
            pts, w, fp, sig = pts[keep], w[keep], fp[keep], sig[keep]
    return (np.ascontiguousarray(pts, np.float32), np.ascontiguousarray(w, np.float32),
            np.ascontiguousarray(fp, np.float16), np.ascontiguousarray(sig, np.float16), True)


def test_pieces_compacted_together_are_each_compacted_by_the_rule():
    from crossview.model.pieces import compact_pieces

    rng = np.random.default_rng(7)
    f16 = (np.float16, np.float64)
    dropped = 0
    for trial in range(40):
        pieces = []
        for _ in range(int(rng.integers(0, 12))):
            n = int(rng.choice([0, 1, 2, 5, 8, 9, 13, 36, 37, 150, 400]))  # (8 and 36: the sizes at the limits)
            pts = np.cumsum(rng.normal(0, 0.3, (n, 2)), axis=0)
            sig = rng.uniform(0.01, 0.2, n) if rng.random() > 0.1 else np.zeros(n)  # (a tolerance of 0 keeps all)
            # the dtypes a fusion hands over: fresh float64, float32 / float16 left from a stored piece
            p = Piece(pts.astype(rng.choice([np.float32, np.float64])), rng.uniform(1, 100, n).astype(rng.choice(
                [np.float32, np.float64])), rng.uniform(0.1, 1, n).astype(rng.choice(f16)), sig.astype(rng.choice(f16)),
                bool(rng.random() < 0.4))
            p.simplified = bool(rng.random() < 0.2)
            pieces.append(p)
        want = [_compacted_by_the_rule(q) for q in pieces]
        together = [q.copy() for q in pieces]
        for q, p in zip(together, pieces):
            q.simplified = p.simplified
        compact_pieces(together)
        for a, b in zip(want, together):
            for x, y, col in zip(a, (b.pts, b.w, b.fp, b.sig), ("pts", "w", "fp", "sig")):
                assert x.dtype == y.dtype and y.flags.c_contiguous
                assert x.tobytes() == y.tobytes(), (trial, col)
            assert b.simplified == a[4]
        dropped += sum(len(b) < len(p) for b, p in zip(together, pieces))
    assert dropped > 20  # (most long pieces lose vertices)
    # one piece with a tolerance of its own (Piece.compact): Douglas-Peucker at that tolerance
    from crossview.model.pieces import _dp, as_f64

    pts = np.cumsum(rng.normal(0, 0.3, (200, 2)), axis=0)
    piece = Piece(pts, np.ones(200), np.full(200, 0.5), np.full(200, 0.1), False).compact(0.2)
    keep = np.flatnonzero(_dp(as_f64(pts), 0.2, False, 12))
    assert 12 < len(keep) < 200 and piece.pts.tobytes() == pts[keep].astype(np.float32).tobytes()
    assert piece.fp.dtype == np.float16 and piece.simplified
    # stored pieces (float32) are left as they are
    stored = Piece(np.zeros((20, 2), np.float32), np.ones(20, np.float32), np.ones(20, np.float16), np.ones(20, np.float16))
    before = stored.pts
    compact_pieces([stored, stored.copy()])
    assert stored.pts is before


def _same_pieces(a, b):
    assert len(a) == len(b)
    for p, q in zip(a, b):
        assert (p.closed, p.head, p.tail) == (q.closed, q.head, q.tail)
        for col in ("pts", "w", "fp", "sig"):
            assert np.array_equal(np.asarray(getattr(p, col), np.float64), np.asarray(getattr(q, col), np.float64)), col


def _seed_second_view(spec):
    """The model of the seed's first native view on the planes ``spec``, and the second
    view's observations (what a merge of that view is given)."""
    from pathlib import Path

    import crossview as cv
    from crossview.model.observe import observations, range_sigma

    scene = cv.load_scene(Path(__file__).resolve().parent.parent / "examples" / "seed.toml")
    planes = cv.parse_planes(spec)
    views = scene.scan()
    model = cv.CrossSectionModel(planes)
    model.update(views[0])
    v = views[1]
    return model, observations(cv.extract_sections(v, planes), planes, v, v.device.angular_step(), range_sigma(v))


def test_a_views_planes_merged_in_one_call_are_those_merged_one_curve_at_a_time():
    """merge_view keeps each plane's pieces apart and re-stacks them between a plane's curves:
    its result on every plane of a real view (several curves on some planes, a plane whose one
    piece has one point, a plane with no pieces and two curves) is that of merge_curve called
    curve after curve, and the same when its arrays start at one row and grow."""
    from crossview.model.pieces import merge_curve, merge_view

    model, new = _seed_second_view("z:1:59:2")
    several = [k for k, ns in new.items() if len(ns) >= 2]
    assert several, "the test needs a plane with several new curves"
    have = {k: list(model._pieces[k]) for k in new}
    lone, empty = sorted(new)[:2]
    have[lone] = [Piece(np.array([[1.0, 2.0]]), np.ones(1), np.ones(1), np.ones(1))] + have[lone]
    have[empty] = []
    extra = Piece(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]), np.ones(3), np.ones(3) * 0.1)
    new[empty] = list(new[empty]) + [extra]
    together = merge_view({k: [p.copy() for p in ps] for k, ps in have.items()}, new)
    # (the kernel's arena and piece table started at one row: every one of them grows)
    grown = merge_view({k: [p.copy() for p in ps] for k, ps in have.items()}, new, _rows=1)
    for k in new:
        _same_pieces(grown[k][0], together[k][0])
        assert grown[k][1] == together[k][1]
    for k in new:
        pieces, length = [p.copy() for p in have[k]], 0.0
        for q in new[k]:
            pieces, grown = merge_curve(pieces, q)
            length += grown
        _same_pieces(together[k][0], pieces)
        assert together[k][1] == length
    assert list(together) == list(new)


def test_a_views_planes_merged_in_two_halves_on_two_threads_are_those_merged_in_one_call(monkeypatch):
    """The merge splits a large view's planes in two halves run on two threads: cut anywhere,
    with and without the close step, every plane's pieces, lengths and states are those of one
    call, and the point-balanced cut leaves halves within one plane's points of each other."""
    from crossview.model import pieces as pieces_module
    from crossview.model.pieces import merge_view

    model, new = _seed_second_view("z:1:59:4")
    have = {k: list(model._pieces[k]) for k in new}
    fresh = {k: [bool(i % 2) for i in range(len(ps))] for k, ps in have.items()}

    def run(cut, close):
        monkeypatch.setattr(pieces_module, "_halves", lambda *a: cut)
        return merge_view({k: [p.copy() for p in ps] for k, ps in have.items()}, new, fresh if close else None)

    merged = [k for k in new if new[k] and any(len(p) >= 2 for p in have[k])]
    assert len(merged) >= 4, "the test needs several planes the kernel merges"
    submitted = []
    real = pieces_module.worker
    monkeypatch.setattr(pieces_module, "worker", lambda purpose: submitted.append(purpose) or real(purpose))
    for close in (False, True):
        whole = run(None, close)
        for cut in range(1, len(merged)):
            halves = run(cut, close)
            assert list(halves) == list(whole)
            for k in whole:
                _same_pieces(halves[k][0], whole[k][0])
                assert halves[k][1:] == whole[k][1:]
    assert submitted.count("merge") == 2 * (len(merged) - 1)
    monkeypatch.undo()
    sizes = [sum(len(p) for p in have[k]) + sum(len(q) for q in new[k]) for k in merged]
    monkeypatch.setattr(pieces_module, "_SPLIT_MIN", 0)
    cut = pieces_module._halves(merged, have, new)
    assert 1 <= cut < len(merged)
    assert abs(sum(sizes[:cut]) - sum(sizes[cut:])) <= max(sizes)
    monkeypatch.setattr(pieces_module, "_SPLIT_MIN", sum(sizes) + 1)
    assert pieces_module._halves(merged, have, new) is None


def test_the_merge_kernels_redundancy_screen_finds_where_absorb_redundants_loop_starts_work(monkeypatch):
    """For every plane the merge kernel closes, its screen names the piece at which
    absorb_redundant's loop first folds or drops work (its first call of merge_curve), or -1
    where the loop calls it never; started there, absorb_redundant gives the same pieces. On
    the seed's three views fused in turn (pinhole and native), some pieces marked unchanged."""
    from pathlib import Path

    import crossview as cv
    from crossview.model import tidy
    from crossview.model._close_walk import CLOSED_HERE, NOT_SCREENED
    from crossview.model.observe import observations, range_sigma
    from crossview.model.pieces import merge_view

    scene = cv.load_scene(Path(__file__).resolve().parent.parent / "examples" / "seed.toml")
    planes = cv.parse_planes("z:0.5:59.5:1")
    rng = np.random.default_rng(7)
    calls = []
    real_merge = tidy.merge_curve
    monkeypatch.setattr(tidy, "merge_curve", lambda others, p: calls.append(p) or real_merge(others, p))
    seen = {"none": 0, "first": 0, "later": 0}
    pinhole = [scene.scan_sensor(cv.Sensor(s.name, cv.PinholeDevice.from_fov(240, 320, 32.0), s.pose))
               for s in scene.sensors]
    for views in (pinhole, scene.scan()):
        model = cv.CrossSectionModel(planes)
        for v in views:
            new = observations(cv.extract_sections(v, planes), planes, v, v.device.angular_step(), range_sigma(v))
            have = {k: [p.copy() for p in model._pieces[k]] for k in new}  # (the merge folds in place)
            for k in new:
                # (a stretch of a piece seen again running the other way: the merge keeps it
                # apart, as a thin wall's other face, and absorb_redundant must judge it; as a
                # new curve, or as a piece the plane already holds, which may be marked unchanged)
                for p in list(have[k]):
                    if len(p) >= 12 and rng.random() < 0.4:
                        a = int(rng.integers(0, len(p) - 10))
                        b = a + int(rng.choice([4, 10]))
                        q = np.asarray(p.pts[a:b], np.float64)[::-1] + rng.normal(0.0, 0.002, (b - a, 2))
                        again = Piece(q, *(np.asarray(c[a:b], np.float64)[::-1] for c in (p.w, p.fp, p.sig)))
                        if rng.random() < 0.75:
                            new[k] = list(new[k]) + [again]
                        else:
                            have[k].append(again)
            flags = {k: [bool(rng.random() < 0.7) for _ in ps] for k, ps in have.items()}
            was = {id(p): (p, p.pts, f) for k, ps in have.items() for p, f in zip(ps, flags[k])}

            def fresh(p):
                w = was.get(id(p))
                return w is None or w[0] is not p or w[1] is not p.pts or w[2]

            merged = merge_view(have, new, fresh=flags)
            for k, (pieces, _, state, first) in merged.items():
                if state != CLOSED_HERE:
                    assert first == NOT_SCREENED
                    continue
                calls.clear()
                whole = tidy.absorb_redundant(pieces, fresh=fresh)
                if first < 0:
                    assert not calls, (k, first)
                    assert len(whole) == len(pieces) and all(p is q for p, q in zip(whole, pieces))
                    seen["none"] += 1
                    continue
                assert calls and calls[0] is pieces[first], (k, first)
                seen["first" if first == min(tidy._redundancy_candidates(pieces, [fresh(p) for p in pieces]))
                     else "later"] += 1
                calls.clear()
                _same_pieces(tidy.absorb_redundant(pieces, fresh=fresh, start=first), whole)
            model.update(v)
    assert seen["none"] > 50 and seen["first"] + seen["later"] > 20 and seen["later"] >= 3, seen
    # a stretch seen again the other way, on a plane the view grows elsewhere: judged only when
    # it or the piece it lies on changed since the last tidy
    x = np.linspace(0.0, 20.0, 81)
    line = Piece(np.column_stack([x, np.zeros_like(x)]), np.full(81, 400.0), np.full(81, 0.05), np.full(81, 0.05))
    again = Piece(line.pts[30:40][::-1] + 0.001, np.full(10, 400.0), np.full(10, 0.05), np.full(10, 0.05))
    far = Piece(np.array([[500.0, 500.0], [501.0, 500.0]]), np.ones(2), np.full(2, 0.1))
    for flags, want in (([False, False], -1), ([False, True], 1), ([True, False], 1)):
        (_, _, state, first), = merge_view({0: [line, again]}, {0: [far]}, fresh={0: flags}).values()
        assert (state, first) == (CLOSED_HERE, want), flags


def test_the_merge_keeps_untouched_pieces_and_folds_into_the_touched_ones_in_place():
    """What the fusion tells changed pieces by: a piece no overlap reaches is returned as it was
    (the same object and arrays), one an overlap folds into is the same object with new points,
    and a curve touching nothing is a new piece beside them."""
    from crossview.model.pieces import merge_view

    def line(y, x0, x1, n=40):
        x = np.linspace(x0, x1, n)
        return Piece(np.column_stack([x, np.full(n, y)]).astype(np.float32), np.full(n, 400.0, np.float32),
                     np.full(n, 0.05, np.float16), np.full(n, 0.05, np.float16), head="jump", tail="jump")

    far, near = line(0.0, 0.0, 10.0), line(5.0, 0.0, 10.0)
    far_pts, near_pts = far.pts, near.pts
    seen_again = Piece(np.column_stack([np.linspace(2.0, 8.0, 30), np.full(30, 5.01)]), np.full(30, 400.0),
                       np.full(30, 0.05), np.full(30, 0.05))
    elsewhere = Piece(np.column_stack([np.linspace(0.0, 10.0, 30), np.full(30, 20.0)]), np.full(30, 400.0),
                      np.full(30, 0.05), np.full(30, 0.05))
    (pieces, length), = merge_view({3: [far, near]}, {3: [seen_again, elsewhere]}).values()
    assert pieces[0] is far and pieces[0].pts is far_pts
    assert pieces[1] is near and pieces[1].pts is not near_pts
    assert np.all(np.abs(pieces[1].pts[10:30, 1] - 5.0) > 0)  # (folded towards y = 5.01)
    assert len(pieces) == 3 and pieces[2] is not elsewhere
    assert np.array_equal(pieces[2].pts, elsewhere.pts)
    assert length == pytest.approx(10.0)
    # a plane given no new curve (a view's curves there all too short) is left as it was
    dot = Piece(np.array([[1.0, 2.0]]), np.ones(1), np.ones(1))
    (kept, none), = merge_view({5: [dot, far]}, {5: []}).values()
    assert kept[0] is dot and kept[1] is far and none == 0.0


def _arc_plane(rng):
    """1-8 open arcs on a plane, some stored as a model stores them (float32 points, float16
    footprints and sigmas), some ends within a join tolerance of others or of their own head,
    some overshooting them."""
    pieces = []
    for _ in range(int(rng.integers(1, 9))):
        c, r = rng.uniform(-40, 40, 2), rng.uniform(2, 10)
        a0 = rng.uniform(0, 2 * np.pi)
        span = rng.uniform(5.6, 6.6) if rng.random() < 0.3 else rng.uniform(0.5, 3.5)
        t = a0 + np.linspace(0, span, int(rng.integers(3, 60)))
        pts = c + r * np.column_stack([np.cos(t), np.sin(t)])
        m = len(pts)
        fp, sig = np.full(m, rng.uniform(0.05, 0.6)), np.full(m, rng.uniform(0.001, 0.3))
        stored = rng.random() < 0.5
        dt, small = (np.float32, np.float16) if stored else (np.float64, np.float64)
        pieces.append(Piece(pts.astype(dt), np.ones(m, dt), fp.astype(small), sig.astype(small), False,
                            "jump", "missing"))
    return pieces


def test_a_views_gaps_closed_in_the_merge_kernel_are_those_close_small_gaps_closes():
    """The merge kernel's close step (finish_view) against close_small_gaps on the merge's
    result, on random planes of arcs (closing on themselves, joining, overshooting, some
    pieces unchanged since the last tidy): the same pieces, point for point, dtype for dtype,
    with the same ends; a piece closed from an untouched input made of that input's own
    arrays, as close_small_gaps makes it; planes a spur's polygon test decides left to it."""
    from crossview.model._close_walk import CLOSED_HERE, KEPT, TO_PYTHON
    from crossview.model.pieces import merge_view
    from crossview.model.tidy import close_small_gaps

    rng = np.random.default_rng(11)
    states = {KEPT: 0, CLOSED_HERE: 0, TO_PYTHON: 0}
    changed = subs = 0
    for trial in range(400):
        planes = {k: _arc_plane(rng) for k in range(int(rng.integers(1, 4)))}
        stale = {k: [bool(rng.random() < 0.4) for _ in ps] for k, ps in planes.items()}
        # a new curve far from everything on most planes (the plane grows, nothing merges);
        # none on the others (the plane is left as it was)
        new = {k: ([Piece(np.array([[500.0 + k, 500.0], [501.0 + k, 500.0]]), np.ones(2), np.full(2, 0.1))]
                   if rng.random() < 0.8 else []) for k in planes}
        copies = {k: [Piece(p.pts, p.w, p.fp, p.sig, p.closed, p.head, p.tail) for p in ps] for k, ps in planes.items()}
        got = merge_view(copies, new, fresh={k: [not s for s in stale[k]] for k in planes})
        plain = merge_view({k: list(ps) for k, ps in planes.items()}, new)
        for k in planes:
            pieces, length, state, _ = got[k]
            states[state] += 1
            want, want_length = plain[k]
            assert length == want_length
            if not new[k]:
                assert state == KEPT and all(p is q for p, q in zip(pieces, copies[k]))
                continue
            kept = {id(p) for p, s in zip(planes[k], stale[k]) if s}
            want = close_small_gaps(want, fresh=lambda p: id(p) not in kept)
            if state == TO_PYTHON:
                stale_copies = {id(p) for p, s in zip(copies[k], stale[k]) if s}
                pieces = close_small_gaps(pieces, fresh=lambda p: id(p) not in stale_copies)
            changed += len(pieces) != len(planes[k]) + 1 or any(p.closed for p in pieces)
            assert len(pieces) == len(want), trial
            for p, q in zip(pieces, want):
                assert (p.closed, p.head, p.tail) == (q.closed, q.head, q.tail), trial
                for c in ("pts", "w", "fp", "sig"):
                    a, b = getattr(p, c), getattr(q, c)
                    assert a.dtype == b.dtype and np.array_equal(a, b), (trial, c)
                made_from = [i for i, r in enumerate(planes[k]) if np.shares_memory(q.pts, r.pts)]
                if made_from:  # (close_small_gaps' piece is a view of an input's arrays: so is the kernel's)
                    assert np.shares_memory(p.pts, copies[k][made_from[0]].pts)
                    subs += q is not planes[k][made_from[0]]
    assert states[CLOSED_HERE] > 100 and states[KEPT] > 50 and changed > 100 and subs > 10, (states, changed, subs)
    # a spur (tests/test_model.py's): the polygon test decides, so the plane is close_small_gaps'
    t = np.arange(126) * (2 * np.pi / 126)
    ring = np.column_stack([np.cos(t), np.sin(t)])
    body = 10.0 * np.vstack([ring[3:], ring[:3]])
    strands = {0: np.arange(16.0, 10.2, -0.5)[:, None] * ring[3], 1: np.arange(4.0, 9.8, 0.5)[:, None] * ring[3]}
    planes = {k: [Piece(np.vstack([s, body]), np.ones(len(s) + len(body)), np.full(len(s) + len(body), 0.6),
                        np.full(len(s) + len(body), 0.01))] for k, s in strands.items()}
    new = {k: [Piece(np.array([[500.0, 500.0], [501.0, 500.0]]), np.ones(2), np.full(2, 0.1))] for k in planes}
    got = merge_view(planes, new, fresh={k: [True] for k in planes})
    assert [got[k][2] for k in planes] == [TO_PYTHON, TO_PYTHON]
    (cut, _), (kept, _) = close_small_gaps(got[0][0]), close_small_gaps(got[1][0])
    assert cut.closed and len(cut) == len(body) and not kept.closed
