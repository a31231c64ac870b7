"""Planned views against fixed schedules: views needed to cover the exact contours.

Three concave scenes of crossview's own solids (an L-bracket with a blind pocket and a bore, a
block with angled blind bores in its sides and a slot in its top, a cylinder with a deep
slot), every concavity opening to the upper half-space, on a floor, seen by one spherical sensor (256 x 256, +-14 degrees) at 300 mm.
Coverage is the truth: the share of the exact slices' contours within 0.5 mm of the model's
curves. Counted: views until 99.5% coverage (at most 16),
- fixed: an evenly spaced ring of k views at elevation 10, 30, 50 or 70 degrees (the best
  elevation and smallest k), and that ring plus a view from straight above;
- planned: the first view on the ring's start, then each next view the one
  ``cv.plan_views`` ranks first among 200 positions on the upper half of the sphere.
Also reported: the planning time per view.

    python3 bench/bench_planning.py
"""

from __future__ import annotations

import time

import numpy as np
import shapely

import crossview as cv
from crossview.planning import aimed_sensor

DEVICE = cv.SphericalDevice(256, 256, (-14.0, 14.0), (-14.0, 14.0))
RADIUS, TARGET, MAX_VIEWS = 300.0, 0.995, 16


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
    # (planes between the faces: a plane on a horizontal face has no well-defined section)
    return [("L-bracket", bracket, (1.5, 64.5)), ("bored block", block, (1.5, 49.5)),
            ("slotted cylinder", slotted, (1.5, 49.5))]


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


def views_to_cover(scene, planes, sensors):
    model = cv.CrossSectionModel(planes)
    for n, s in enumerate(sensors, 1):
        model.update(scene.scan_sensor(s))
        if coverage(model, scene.solid) >= TARGET:
            return n
    return None


def _ring_coverage(scene, planes, centre, template, k, elevation):
    model = cv.CrossSectionModel(planes)
    for s in cv.ring_candidates(centre, RADIUS, k, template, elevation=elevation, phase=-90):
        model.update(scene.scan_sensor(s))
    return coverage(model, scene.solid)


def main():
    print(f"views to cover {100 * TARGET:.1f}% of the exact contours (0.5 mm), 256 x 256 spherical sensor at "
          f"{RADIUS:.0f} mm")
    template = cv.Sensor("t", DEVICE, cv.Pose.identity())
    for name, solid, (z0, z1) in scenes():
        scene = cv.Scene([(name, solid)], [])
        planes = cv.ParallelPlanes.from_range([0, 0, 1], z0, z1, 3.0)
        lo, hi = solid.bounds
        centre = 0.5 * (np.asarray(lo) + np.asarray(hi))
        best = None
        for elev in (10, 30, 50, 70):
            for k in range(3, MAX_VIEWS + 1):
                ring = cv.ring_candidates(centre, RADIUS, k, template, elevation=elev, phase=-90)
                n = views_to_cover(scene, planes, ring)
                if n == k:
                    if best is None or k < best[0]:
                        best = (k, elev)
                    break
        top = None
        if best is not None:
            k, elev = best
            for kk in range(2, k + 1):
                ring = cv.ring_candidates(centre, RADIUS, kk, template, elevation=elev, phase=-90)
                above = aimed_sensor(template, centre + [0, 0, RADIUS], centre, "above")
                if views_to_cover(scene, planes, ring + [above]) == kk + 1:
                    top = kk + 1
                    break
        # planned
        cands = cv.sphere_candidates(centre, RADIUS, 400, template, elevation=(0, 90))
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
        ring16 = max(_ring_coverage(scene, planes, centre, template, MAX_VIEWS, e) for e in (10, 30, 50, 70))
        print(f"  {name:17s} fixed ring {fixed:20s} ring + above {top or '-'}   planned {planned or f'>{n}'}")
        print(f"  {'':17s} true coverage: planned after {n} views {100 * coverage(model, solid):.2f}% (the model "
              f"claims {100 * model.completeness:.1f}%), best {MAX_VIEWS}-view ring {100 * ring16:.2f}%; planning "
              f"{np.median(t_plan) if t_plan else 0:.2f} s a view")


if __name__ == "__main__":
    main()
