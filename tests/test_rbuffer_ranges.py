"""Simulated ranges against analytic ranges of ideal shapes, and the OR property."""

import numpy as np
import pytest

import crossview as cv
from conftest import ray_sphere, spherical_sensor

REL = 1e-4


def scan(objects, sensor):
    return cv.Scene(objects, [sensor]).scan()[0]


def test_sphere_ranges_match_analytic():
    c, R = np.array([5.0, -3.0, 20.0]), 40.0
    sensor = spherical_sensor([0.0, -300.0, 60.0], c, rows=128, cols=128)
    view = scan([("ball", cv.sphere(c, R))], sensor)
    d = view.directions("model")
    exact = ray_sphere(sensor.pose.translation, d, c, R)
    hit = np.isfinite(exact)
    # Grazing beams see the facets' chords; keep beams that meet the sphere at < 60 degrees.
    p = sensor.pose.translation + exact[..., None] * d
    nrm = (p - c) / R
    cos_inc = np.abs(np.einsum("ijk,ijk->ij", nrm, d))
    core = hit & (cos_inc > 0.5)
    assert core.sum() > 4000
    rel = np.abs(view.ranges[core] - exact[core]) / exact[core]
    assert rel.max() < REL
    # Every beam that misses the ideal sphere misses the tessellation too.
    assert np.all(np.isnan(view.ranges[~hit]))


def test_box_ranges_are_exact_planes():
    box = cv.box([0, 0, 0], [80, 60, 40])
    sensor = spherical_sensor([0.0, 0.0, 300.0], [0, 0, 0], rows=64, cols=64, up=(0, 1, 0))
    view = scan([("b", box)], sensor)
    d = view.directions("model")
    # Looking straight down at the top face z = 20 from z = 300.
    exact = (300.0 - 20.0) / -d[..., 2]
    p = sensor.pose.translation + exact[..., None] * d
    inside = (np.abs(p[..., 0]) < 39.5) & (np.abs(p[..., 1]) < 29.5)
    assert inside.sum() > 1000
    rel = np.abs(view.ranges[inside] - exact[inside]) / exact[inside]
    assert rel.max() < REL
    assert np.all(view.object_ids[inside] == 0)
    # The incidence angle on the flat top equals the beam's angle to -z.
    inc = np.arccos(-d[..., 2])
    assert np.allclose(view.incidence[inside], inc[inside], atol=1e-3)


def test_cylinder_side_ranges_match_analytic():
    R, h = 30.0, 100.0
    cyl = cv.cylinder([0, 0, -50], [0, 0, 1], h, R)
    sensor = spherical_sensor([250.0, 0.0, 0.0], [0, 0, 0], rows=96, cols=96)
    view = scan([("c", cyl)], sensor)
    d = view.directions("model")
    o = sensor.pose.translation
    # Ray-infinite-cylinder about z: |(o + r d)_xy| = R.
    a = d[..., 0] ** 2 + d[..., 1] ** 2
    b = 2 * (o[0] * d[..., 0] + o[1] * d[..., 1])
    c = o[0] ** 2 + o[1] ** 2 - R * R
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore"):
        exact = (-b - np.sqrt(disc)) / (2 * a)
    z = o[2] + exact * d[..., 2]
    p = o + exact[..., None] * d
    cos_inc = np.abs(p[..., 0] * d[..., 0] + p[..., 1] * d[..., 1]) / R
    core = (disc > 0) & (np.abs(z) < 45) & (cos_inc > 0.5)
    assert core.sum() > 2000
    rel = np.abs(view.ranges[core] - exact[core]) / exact[core]
    assert rel.max() < REL


def test_scene_is_the_or_of_its_objects():
    a = cv.sphere([0, 0, 0], 30)
    b = cv.box([25, 0, 0], [40, 40, 40])
    sensor = spherical_sensor([60.0, -250.0, 80.0], [10, 0, 0], rows=80, cols=80)
    both = scan([("a", a), ("b", b)], sensor)
    ra = scan([("a", a)], sensor).ranges
    rb = scan([("b", b)], sensor).ranges
    expected = np.fmin(ra, rb)
    assert np.array_equal(np.isnan(both.ranges), np.isnan(expected))
    ok = np.isfinite(expected)
    assert np.array_equal(both.ranges[ok], expected[ok])
    # The object recorded is the one whose range won.
    pick_a = ok & (ra < rb) | ok & np.isnan(rb)
    pick_b = ok & (rb < ra) | ok & np.isnan(ra)
    assert np.all(both.object_ids[pick_a] == 0) and np.all(both.object_ids[pick_b] == 1)
    assert np.all(both.object_ids[~ok] == -1)
    assert pick_a.sum() > 100 and pick_b.sum() > 100


def test_max_range_cuts_returns():
    ball = cv.sphere([0, 0, 0], 40)
    far = spherical_sensor([0.0, -300.0, 0.0], [0, 0, 0], max_range=np.inf)
    near = spherical_sensor([0.0, -300.0, 0.0], [0, 0, 0], max_range=270.0)
    r_far = scan([("b", ball)], far).ranges
    r_near = scan([("b", ball)], near).ranges
    assert np.nanmax(r_near) < 270.0
    keep = r_far < 270.0
    assert np.array_equal(r_near[keep], r_far[keep])
    assert np.all(np.isnan(r_near[r_far >= 270.0]))


def test_threads_do_not_change_the_result():
    ball = cv.sphere([0, 0, 0], 40)
    sensor = spherical_sensor([0.0, -300.0, 0.0], [0, 0, 0], rows=300, cols=300)
    one = cv.RBuffer([("b", ball)], threads=1).cast(sensor.device, sensor.pose)
    two = cv.RBuffer([("b", ball)], threads=2).cast(sensor.device, sensor.pose)
    assert one.ranges.tobytes() == two.ranges.tobytes()


@pytest.mark.parametrize("position", [
    [0.0, -300.0, 40.0],    # outside, object in the middle of the field
    [0.0, -60.0, 10.0],     # close: the silhouette fills and overflows the field
    [0.0, 0.0, 10.0],       # inside the union's convex hull: nothing can be culled
    [500.0, 500.0, 500.0],  # far off to one side: the object is near the field's corner
])
def test_culling_changes_nothing(position):
    objects = [("cone", cv.cone([0, 0, 0], [0, 0, 1], 60, 40, 20)),
               ("torus", cv.torus([90, 0, 20], [1, 0, 0], 30, 8)),
               ("block", cv.box([0, 0, 10], [100, 60, 20]))]
    sensor = spherical_sensor(position, [20, 0, 20], rows=160, cols=200, alpha=(-40, 40), beta=(-60, 60))
    fast = cv.RBuffer(objects).cast(sensor.device, sensor.pose)
    slow = cv.RBuffer(objects, cull=False).cast(sensor.device, sensor.pose)
    assert np.isfinite(slow.ranges).sum() > 100
    assert fast.ranges.tobytes() == slow.ranges.tobytes()
    assert fast.object_ids.tobytes() == slow.object_ids.tobytes()
