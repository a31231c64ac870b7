"""Planned views against fixed schedules: views needed to cover the exact contours.

Six concave scenes of crossview's own solids, every concavity opening to the upper
half-space, seen by one spherical sensor (256 x 256, +-14 degrees) at 300 mm: an L-bracket
with a blind pocket and a bore, a block with angled blind bores in its sides and a slot in
its top, a cylinder with a deep slot (rings of up to 16 views reach the target on the
third only), and three whose concavities open sideways, where a turntable's ring does
reach it: a turret with five radial blind bores, a block with a deep slot in each side, a
drum with three slots at 120 degrees.
Coverage is the truth: the share of the exact slices' contours within 0.5 mm of the model's
curves. Counted: views until 99.5% coverage (at most 16),
- fixed: an evenly spaced ring of k views at elevation 0, 15, 30, 50 or 70 degrees (the best
  elevation and smallest k), all k taken, and a ring (at any of those elevations) plus a
  view from straight above;
- planned: the first view on the ring's start, then each next view the one
  ``cv.plan_views`` ranks first among 200 positions on the upper half of the sphere and 24
  on a level ring.
Also reported: the planning time per view.

    python3 bench/bench_planning.py [SCENE ...]     (default: all six; e.g. turret)
    python3 bench/bench_planning.py --oracle SCENE  (the plan's picks against the best views
        of 60 scanned for real after each view: 30 the plan ranks highest, 30 at random)
    python3 bench/bench_planning.py --true-greedy SCENE  (a plan one view at a time with exact
        gains: each next view the candidate adding most true coverage, all scanned for real;
        about 10 minutes for the turret)
    python3 bench/bench_planning.py --true-probes SCENE [--flat]  (a diagnosis of the estimate:
        the plan with its probes put on the exact hidden contour, five a gap, facing the exact
        surface, or with those normals flat in the plane: how many views the plan would need
        were its guess of each gap's hidden contour right)
    python3 bench/bench_planning.py --means [SCENE ...]  (mean true coverage after 6, 8 and
        12 planned views over eight first views per scene, and each run's views to the target
        (up to 16): a steadier measure of a change to the plan than the single run's
        views-to-target count, which one pick taken otherwise can move by several; 48 runs,
        about two minutes on two cores)
"""

from __future__ import annotations

import sys
import time

import numpy as np
import shapely

import crossview as cv
from crossview.planning import aimed_sensor

DEVICE = cv.SphericalDevice(256, 256, (-14.0, 14.0), (-14.0, 14.0))
RADIUS, TARGET, MAX_VIEWS = 300.0, 0.995, 16
ELEVATIONS = (0, 15, 30, 50, 70)  # degrees: 0 is a turntable's level ring
LEVEL_RING = 24  # level positions among the planner's candidates


def scenes():
    """Concavities every one of which opens to the upper half-space (a sensor above the floor can
    see into each from some direction), so that full coverage is possible."""
    bracket = cv.difference([
        cv.union([cv.box([0, 0, 5], [80, 60, 10]), cv.box([-30, 0, 35], [20, 60, 60])]),
        cv.box([-22, 0, 40], [8, 24, 20]),  # a blind pocket in the upright's inner face
        cv.cylinder([10, 0, 5.5], [0, 0, 1], 8, 6)])  # a blind bore into the base's top
    block = cv.difference([
        cv.box([0, 0, 25], [70, 50, 50]),
        cv.cylinder([37, 10, 30], [-1, 0, -0.4], 14, 6), cv.cylinder([-37, -10, 20], [1, 0, -0.3], 14, 6),
        cv.cylinder([0, 27, 35], [0.3, -1, 0], 12, 6), cv.cylinder([10, -27, 25], [-0.2, 1, -0.2], 12, 6),
        cv.box([0, 0, 45], [40, 10, 12])])  # a slot in the top
    slotted = cv.difference([cv.cylinder([0, 0, 0], [0, 0, 1], 50, 25), cv.box([17, 0, 25], [20, 10, 40])])
    turret = cv.difference([cv.cylinder([0, 0, 0], [0, 0, 1], 50, 40)] + [
        cv.cylinder((45 * _radial(az) + [0, 0, z]).tolist(), (-_radial(az)).tolist(), 21, 6)  # 16 mm deep
        for az, z in zip([20, 95, 170, 235, 310], [12, 30, 20, 38, 26])])
    side_slots = cv.difference([
        cv.box([0, 0, 20], [80, 60, 40]),
        cv.box([40, 8, 20], [28, 6, 24]), cv.box([-40, -12, 22], [28, 6, 24]),  # 14 deep, 6 wide
        cv.box([15, 30, 18], [6, 28, 24]), cv.box([-20, -30, 22], [6, 28, 24])])
    drum = cv.difference([cv.cylinder([0, 0, 0], [0, 0, 1], 45, 40)] + [
        cv.box([40, 0, 22], [30, 7, 30]).rotated(_about_z(az)) for az in (10, 130, 250)])  # 25 deep, 7 wide
    # (planes between the faces: a plane on a horizontal face has no well-defined section)
    return [("L-bracket", bracket, (1.5, 64.5)), ("bored block", block, (1.5, 49.5)),
            ("slotted cylinder", slotted, (1.5, 49.5)), ("turret", turret, (1.5, 48.5)),
            ("side-slotted block", side_slots, (1.5, 38.5)), ("three-slot drum", drum, (1.5, 43.5))]


def _radial(az):
    a = np.radians(az)
    return np.array([np.cos(a), np.sin(a), 0.0])


def _about_z(az):
    a = np.radians(az)
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])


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


def _ring(centre, template, k, elevation):
    return cv.ring_candidates(centre, RADIUS, k, template, elevation=elevation, phase=-90)


def _schedule_coverage(scene, planes, sensors):
    """True coverage after every view of a fixed schedule."""
    model = cv.CrossSectionModel(planes)
    for s in sensors:
        model.update(scene.scan_sensor(s))
    return coverage(model, scene.solid)


def _candidates(centre, template):
    # the upper half of the sphere, and a turntable's level ring (the fixed rings' best
    # elevation is often 0, where the sphere's lattice has few positions)
    return (cv.sphere_candidates(centre, RADIUS, 400, template, elevation=(0, 90))
            + cv.ring_candidates(centre, RADIUS, LEVEL_RING, template, elevation=0, phase=7.5))


def _setup(name):
    """(solid, scene, planes, lowest corner, centre, template) of a named scene."""
    solid, (z0, z1) = {n: (s, z) for n, s, z in scenes()}[name]
    lo, hi = solid.bounds
    return (solid, cv.Scene([(name, solid)], []), cv.ParallelPlanes.from_range([0, 0, 1], z0, z1, 3.0),
            np.asarray(lo), 0.5 * (np.asarray(lo) + np.asarray(hi)), cv.Sensor("t", DEVICE, cv.Pose.identity()))


def oracle(name, views=12, pool=30):
    """Each planned view's true gain against the best of ``2 pool`` candidates scanned for real."""
    solid, scene, planes, lo, centre, template = _setup(name)
    cands = _candidates(centre, template)
    sensor = _ring(centre, template, 1, 0)[0]
    model = cv.CrossSectionModel(planes)
    rng = np.random.default_rng(0)
    print(f"{name}: true coverage gained by the plan's pick and by the best of {2 * pool} scanned for real")
    for n in range(views):
        model.update(scene.scan_sensor(sensor))
        cov = coverage(model, solid)
        pick = cv.plan_views(model, cands, n=1, floor=float(lo[2]))[0].sensor
        solo = {s.name: cv.plan_views(model, [s])[0].gain for s in cands}
        tried = {s.name: s for s in sorted(cands, key=lambda s: -solo[s.name])[:pool]}
        tried.update({s.name: s for s in rng.choice(cands, pool, replace=False)})
        tried[pick.name] = pick
        state = model.state()
        gained = {}
        for key, s in tried.items():
            m = cv.CrossSectionModel.from_state(planes, state)
            m.update(scene.scan_sensor(s))
            gained[key] = coverage(m, solid) - cov
        keys = list(gained)
        rho = np.corrcoef([solo[k] for k in keys], [gained[k] for k in keys])[0, 1]
        print(f"  after view {n + 1} ({100 * cov:.2f}%): pick +{100 * gained[pick.name]:.2f}, best "
              f"+{100 * max(gained.values()):.2f}, median +{100 * np.median(list(gained.values())):.2f} points; "
              f"expected against true gains: correlation {rho:.2f}")
        cands = [c for c in cands if c is not pick]
        sensor = pick


def _first_view(scene, planes, centre, template):
    """The planned runs' first view: on the best fixed ring's start (30 degrees up without one)."""
    ring = _best_ring(scene, planes, centre, template)
    return cv.ring_candidates(centre, RADIUS, 1, template, elevation=ring[1] if ring else 30, phase=-90)[0]


def _scan_and_report(model, scene, solid, sensor, centre, n) -> float:
    """Fuse ``sensor``'s scan, print the view's line (its position, the true coverage) and return
    the coverage."""
    model.update(scene.scan_sensor(sensor))
    cov = coverage(model, solid)
    d = sensor.pose.translation - centre
    print(f"  view {n:2d} (elevation {np.degrees(np.arcsin(d[2] / np.linalg.norm(d))):5.1f}, azimuth "
          f"{np.degrees(np.arctan2(d[1], d[0])):6.1f} deg): {100 * cov:.2f}%", flush=True)
    return cov


def true_greedy(name):
    """A plan one view at a time with exact gains, what the estimated gains aim at: from the
    planned runs' first view, each next view the candidate that adds most true coverage
    (every candidate scanned for real)."""
    solid, scene, planes, lo, centre, template = _setup(name)
    cands = [c for c in _candidates(centre, template) if c.pose.translation[2] >= lo[2]]
    sensor = _first_view(scene, planes, centre, template)
    model, scans = cv.CrossSectionModel(planes), {}
    print(f"{name}: each next view the candidate adding most true coverage ({len(cands)} scanned for real)")
    for n in range(1, MAX_VIEWS + 1):
        cov = _scan_and_report(model, scene, solid, sensor, centre, n)
        if cov >= TARGET:
            break
        state, best = model.state(), (-1.0, None)
        for s in cands:
            if s.name not in scans:
                scans[s.name] = scene.scan_sensor(s)
            m = cv.CrossSectionModel.from_state(planes, state)
            m.update(scans[s.name])
            gain = coverage(m, solid) - cov
            if gain > best[0]:
                best = (gain, s)
        cands = [c for c in cands if c is not best[1]]
        sensor = best[1]


def _true_probes(solid, model, flat=False, step=0.25, delta=0.1):
    """What ``gap_probes`` returns, from the exact solid instead of the model's guess (a
    diagnosis of the estimate, never a plan): each gap's probes five points of the exact contour
    the model does not cover (within 0.5 mm) nearest that gap, spread along it, each facing the
    exact surface's outward normal there (its tilt out of the plane from the sections ``delta``
    either side; ``flat``: without that tilt); each gap worth the exact contour it hides."""
    gaps = model.gaps()
    P, owner, N = [], [], []
    for k, plane in enumerate(model.planes):
        mine = [i for i, g in enumerate(gaps) if g.plane == k]
        section = solid.section(plane)
        exact = section.boundary
        if not mine or exact.length == 0:
            continue
        s = np.arange(0, exact.length, step)
        samples = shapely.line_interpolate_point(exact, s)
        curves = [np.vstack([c.points2d, c.points2d[:1]]) if c.closed else c.points2d for c in model[k]]
        d = shapely.distance(samples, shapely.MultiLineString(curves)) if curves else np.full(len(samples), np.inf)
        miss = np.flatnonzero(d > 0.5)
        if not len(miss):
            continue
        xy = shapely.get_coordinates(samples[miss])
        ahead = shapely.get_coordinates(shapely.line_interpolate_point(exact, s[miss] + 0.05))
        behind = shapely.get_coordinates(shapely.line_interpolate_point(exact, np.maximum(s[miss] - 0.05, 0)))
        t2 = ahead - behind
        n2 = np.column_stack([t2[:, 1], -t2[:, 0]]) / np.maximum(np.hypot(*t2.T), 1e-12)[:, None]
        out = ~shapely.contains_xy(section, *(xy + 0.02 * n2).T)
        n2 = np.where(out[:, None], n2, -n2)  # (outward: away from the material)
        u, v, m = plane.u, plane.v, np.asarray(plane.normal, float)
        n3 = n2[:, :1] * u + n2[:, 1:] * v
        if not flat:  # the slope along the normal: the signed distance to the sections either side
            f = []
            for h in (-delta, delta):
                near = solid.section(cv.Plane(np.asarray(plane.origin) + h * m, m, u))
                dist = shapely.distance(near.boundary, shapely.points(xy))
                f.append(np.where(shapely.contains_xy(near, *xy.T), -dist, dist))
            n3 = n3 + ((f[1] - f[0]) / (2 * delta))[:, None] * m
            n3 /= np.linalg.norm(n3, axis=1)[:, None]
        xyz = plane.to_3d(xy)
        A = np.array([gaps[i].start for i in mine])
        AB = np.array([gaps[i].end for i in mine]) - A
        t = np.clip(((xyz[:, None] - A[None]) * AB[None]).sum(-1) / np.maximum((AB ** 2).sum(1), 1e-12)[None], 0, 1)
        nearest = np.argmin(np.linalg.norm(xyz[:, None] - (A[None] + t[..., None] * AB[None]), axis=-1), axis=1)
        P.append(xyz)
        owner.append(np.array(mine)[nearest])
        N.append(n3)
    lengths = np.zeros(len(gaps))
    if not P:
        return np.zeros((0, 3)), np.zeros(0, int), np.zeros((0, 3)), lengths, np.zeros(0), np.zeros(0)
    P, owner, N = np.vstack(P), np.concatenate(owner), np.vstack(N)
    lengths = step * np.bincount(owner, minlength=len(gaps)).astype(float)
    keep = np.concatenate([idx[np.unique(np.linspace(0, len(idx) - 1, min(5, len(idx))).round().astype(int))]
                           for idx in (np.flatnonzero(owner == g) for g in np.unique(owner))])
    P, owner, N = P[keep], owner[keep], N[keep]
    weights = 1.0 / np.bincount(owner, minlength=len(gaps))[owner]
    skip = 0.25 * np.array([gaps[i].length for i in owner])
    return P, owner, N, lengths, skip, weights


def true_probes(name, flat=False):
    """The plan with the estimate replaced by the truth: the planner's own candidates, ranking
    and lines of sight, its probes on the exact hidden contour (:func:`_true_probes`). How many
    views the plan would need were its guess of each gap's hidden contour right."""
    import crossview.planning.plan as plan_module

    solid, scene, planes, lo, centre, template = _setup(name)
    cands = _candidates(centre, template)
    sensor = _first_view(scene, planes, centre, template)
    model = cv.CrossSectionModel(planes)
    guess = plan_module.gap_probes
    plan_module.gap_probes = lambda m: _true_probes(solid, m, flat)
    try:
        print(f"{name}: the plan with probes on the exact hidden contour{' (their normals flat)' if flat else ''}")
        for n in range(1, MAX_VIEWS + 1):
            cov = _scan_and_report(model, scene, solid, sensor, centre, n)
            if cov >= TARGET:
                break
            (pick,) = cv.plan_views(model, cands, n=1, floor=float(lo[2]))
            cands = [c for c in cands if c is not pick.sensor]
            sensor = pick.sensor
    finally:
        plan_module.gap_probes = guess


def _best_ring(scene, planes, centre, template):
    """(k, elevation) of the smallest evenly spaced ring that covers the target, or None."""
    best = None
    # a fixed schedule is taken whole: a ring of k views counts when all k together cover
    # the target (the smallest such k over the elevations)
    for elev in ELEVATIONS:
        for k in range(3, MAX_VIEWS + 1):
            if best is not None and k >= best[0]:
                break
            if _schedule_coverage(scene, planes, _ring(centre, template, k, elev)) >= TARGET:
                best = (k, elev)
                break
    return best


#: --means: the first view's (elevation, azimuth) in degrees, eight per scene.
STARTS = ((0, -90), (30, -90), (15, 0), (45, 135), (0, 90), (30, 45), (15, -135), (60, 180))
#: --means: the true coverage is read after these many planned views.
CHECKPOINTS = (6, 8, 12)


def _scene_means(name):
    """Each first view's true coverage after CHECKPOINTS planned views, for one scene."""
    import warnings

    warnings.simplefilter("ignore")  # (the mesh warnings of the bored block's caps)
    solid, scene, planes, lo, centre, template = _setup(name)
    rows = []
    for elev, az in STARTS:
        cands = _candidates(centre, template)
        sensor = cv.ring_candidates(centre, RADIUS, 1, template, elevation=elev, phase=az)[0]
        model = cv.CrossSectionModel(planes)
        row, reached = [], MAX_VIEWS + 1
        for n in range(1, MAX_VIEWS + 1):
            model.update(scene.scan_sensor(sensor))
            cov = coverage(model, solid)
            if n in CHECKPOINTS:
                row.append(cov)
            if cov >= TARGET and reached > MAX_VIEWS:
                reached = n
            if reached <= MAX_VIEWS and n >= max(CHECKPOINTS):
                break
            (pick,) = cv.plan_views(model, cands, n=1, floor=float(lo[2]))
            cands = [c for c in cands if c is not pick.sensor]
            sensor = pick.sensor
        rows.append(row + [reached])
    return name, rows


def means(wanted):
    from concurrent.futures import ProcessPoolExecutor

    names = [n for n, _, _ in scenes() if not wanted or n in wanted]
    print(f"mean true coverage after {' / '.join(map(str, CHECKPOINTS))} planned views, {len(STARTS)} first views "
          "per scene")
    every = []
    with ProcessPoolExecutor(2) as pool:
        for name, rows in pool.map(_scene_means, names):
            rows = np.array(rows)
            r, reached = 100 * rows[:, :-1], rows[:, -1].astype(int)
            every.append(r)
            print(f"  {name:18s} " + " / ".join(f"{x:6.2f}" for x in r.mean(axis=0)) + "   first views: "
                  + ", ".join(f"{c:.2f}" for c in r[:, -1]))
            print(f"  {'':18s} views to {100 * TARGET:.1f}%: "
                  + ", ".join(str(v) if v <= MAX_VIEWS else f">{MAX_VIEWS}" for v in reached)
                  + f" (median {'>' if np.median(reached) > MAX_VIEWS else ''}"
                  f"{min(np.median(reached), MAX_VIEWS):g})")
    r = np.vstack(every)
    print(f"  {'all ' + str(len(r)) + ' runs':18s} " + " / ".join(f"{x:6.2f}" for x in r.mean(axis=0)))


def main():
    print(f"views to cover {100 * TARGET:.1f}% of the exact contours (0.5 mm), 256 x 256 spherical sensor at "
          f"{RADIUS:.0f} mm")
    template = cv.Sensor("t", DEVICE, cv.Pose.identity())
    wanted = sys.argv[1:]
    for name, solid, (z0, z1) in scenes():
        if wanted and name not in wanted:
            continue
        scene = cv.Scene([(name, solid)], [])
        planes = cv.ParallelPlanes.from_range([0, 0, 1], z0, z1, 3.0)
        lo, hi = solid.bounds
        centre = 0.5 * (np.asarray(lo) + np.asarray(hi))
        best = _best_ring(scene, planes, centre, template)
        top = None
        above = aimed_sensor(template, centre + [0, 0, RADIUS], centre, "above")
        for elev in ELEVATIONS:  # the best ring plus one view from straight above
            for kk in range(2, MAX_VIEWS):
                if top is not None and kk + 1 >= top[0]:
                    break
                if _schedule_coverage(scene, planes, _ring(centre, template, kk, elev) + [above]) >= TARGET:
                    top = (kk + 1, elev)
                    break
        # planned
        cands = _candidates(centre, template)
        first = cv.ring_candidates(centre, RADIUS, 1, template, elevation=(best[1] if best else 30), phase=-90)[0]
        model = cv.CrossSectionModel(planes)
        sensor, n, t_plan, planned = first, 0, [], None
        while n < MAX_VIEWS:
            model.update(scene.scan_sensor(sensor))
            n += 1
            if coverage(model, solid) >= TARGET:
                planned = n
                break
            t0 = time.perf_counter()
            (pick,) = cv.plan_views(model, cands, n=1, floor=float(lo[2]))
            t_plan.append(time.perf_counter() - t0)
            if pick.gain <= 0:
                break
            cands = [c for c in cands if c is not pick.sensor]
            sensor = pick.sensor
        fixed = "-" if best is None else f"{best[0]} (ring at {best[1]} deg)"
        top = "-" if top is None else f"{top[0]} ({top[1]} deg)"
        ring16 = max(_schedule_coverage(scene, planes, _ring(centre, template, MAX_VIEWS, e)) for e in ELEVATIONS)
        print(f"  {name:17s} fixed ring {fixed:20s} ring + above {top:12s} planned {planned or f'>{n}'}")
        print(f"  {'':17s} true coverage: planned after {n} views {100 * coverage(model, solid):.2f}% (the model "
              f"claims {100 * model.completeness:.1f}%), best {MAX_VIEWS}-view ring {100 * ring16:.2f}%; planning "
              f"{np.median(t_plan) if t_plan else 0:.2f} s a view")


if __name__ == "__main__":
    if sys.argv[1:2] == ["--oracle"]:
        oracle(" ".join(sys.argv[2:]))
    elif sys.argv[1:2] == ["--true-greedy"]:
        true_greedy(" ".join(sys.argv[2:]))
    elif sys.argv[1:2] == ["--true-probes"]:
        flat = "--flat" in sys.argv
        true_probes(" ".join(a for a in sys.argv[2:] if a != "--flat"), flat)
    elif sys.argv[1:2] == ["--means"]:
        means(sys.argv[2:])
    else:
        main()
