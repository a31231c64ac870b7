"""Device-frame cross-sections against the Cartesian baseline, side by side in one run.

The baseline does what the seed argues against: every pixel's point is
transformed to the modeling frame, the grid is triangulated (two triangles per
cell whose four samples are valid and joined by no jump edge, the same rule as
the device-frame method), and trimesh's ``section_multiplane`` slices the mesh.
Both are checked against the solid's exact slices with the same measure.

    python3 bench/bench_sections.py [--repeat 7] [--quick]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
import shapely
import trimesh

import crossview as cv
from crossview.sensors import SphericalDevice

ROOT = Path(__file__).resolve().parent.parent


def cartesian_baseline(view, planes, max_incidence=85.0):
    """Sections by transforming everything, triangulating the grid and slicing the mesh (trimesh)."""
    X = view.points("model").reshape(-1, 3)
    r = view.ranges.astype(np.float64)
    H, W = r.shape
    d = view.device.directions()
    ang_h = 2 * np.arcsin(np.clip(np.linalg.norm(d[:, 1:] - d[:, :-1], axis=-1) / 2, 0, 1))
    ang_v = 2 * np.arcsin(np.clip(np.linalg.norm(d[1:] - d[:-1], axis=-1) / 2, 0, 1))
    tan_max = math.tan(math.radians(max_incidence))
    with np.errstate(invalid="ignore"):
        ok_h = np.abs(r[:, 1:] - r[:, :-1]) <= np.fmin(r[:, 1:], r[:, :-1]) * ang_h * tan_max
        ok_v = np.abs(r[1:] - r[:-1]) <= np.fmin(r[1:], r[:-1]) * ang_v * tan_max
    good = ok_h[:-1] & ok_h[1:] & ok_v[:, :-1] & ok_v[:, 1:]
    i, j = np.nonzero(good)
    a = i * W + j
    b, c, dd = a + 1, a + W + 1, a + W
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, dd])])
    used, inverse = np.unique(faces, return_inverse=True)
    mesh = trimesh.Trimesh(X[used], inverse.reshape(-1, 3), process=False)
    paths = mesh.section_multiplane(plane_origin=planes.origin, plane_normal=planes.normal,
                                    heights=planes.heights)
    out = []
    for k, path in enumerate(paths):
        curves = []
        if path is not None:
            # The section's own 2-D frame is trimesh's; bring the points to the plane's (u, v).
            to3d = path.metadata["to_3D"]
            for ent in path.entities:
                p2 = path.vertices[ent.points]
                p3 = p2 @ to3d[:3, :2].T + to3d[:3, 3]
                curves.append(planes[k].to_2d(p3))
        out.append(curves)
    return out


def accuracy(solid, planes, curves_2d):
    """Fraction of points within 0.02 mm of the exact slice, and the 99th percentile, mm."""
    d = []
    for k, plane in enumerate(planes):
        if not curves_2d[k]:
            continue
        b = solid.section(plane).boundary
        for c in curves_2d[k]:
            d.append(shapely.distance(shapely.points(c), b))
    d = np.concatenate(d) if d else np.zeros(0)
    return float(np.mean(d <= 0.02)), float(np.percentile(d, 99)), len(d)


def best(fn, repeat):
    ts = []
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return min(ts), out


def view_of(scene, size):
    s0 = scene.sensors[0]
    return scene.scan_sensor(cv.Sensor(s0.name, SphericalDevice(size, size, s0.device.alpha, s0.device.beta),
                                       s0.pose))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="skip the 2048^2 and 1000-plane points")
    args = ap.parse_args()
    scene = cv.load_scene(ROOT / "examples" / "seed.toml")
    planes = cv.ParallelPlanes.from_range([0, 0, 1], 0.25, 59.75, 0.5)
    view = view_of(scene, 1024)
    cv.extract_sections(view, planes)  # warm-up: numba caches, device geometry

    t_dev, sections = best(lambda: cv.extract_sections(view, planes), args.repeat)
    t_base, base = best(lambda: cartesian_baseline(view, planes), max(1, args.repeat // 3))
    acc_dev = accuracy(scene.solid, planes, [[c.points2d for c in s] for s in sections])
    acc_base = accuracy(scene.solid, planes, base)
    print("seed example, view 1 at 1024 x 1024, 120 planes z = 0.25 .. 59.75, numba kernels (tracing on two threads)")
    print(f"  device frame : {t_dev * 1e3:8.1f} ms   {acc_dev[2]:6d} points, {acc_dev[0] * 100:.2f}% within "
          f"0.02 mm, p99 {acc_dev[1]:.4f} mm   (target < 30 ms)")
    print(f"  Cartesian    : {t_base * 1e3:8.1f} ms   {acc_base[2]:6d} points, {acc_base[0] * 100:.2f}% within "
          f"0.02 mm, p99 {acc_base[1]:.4f} mm")
    print(f"  speed-up     : {t_base / t_dev:8.1f}x   (target >= 100x)")

    print("time against image size (120 planes):")
    sizes = (256, 512, 1024) if args.quick else (256, 512, 1024, 2048)
    for size in sizes:
        v = view if size == 1024 else view_of(scene, size)
        cv.extract_sections(v, planes)
        t, s = best(lambda: cv.extract_sections(v, planes), args.repeat)
        print(f"  {size:5d}^2 : {t * 1e3:8.2f} ms   {s.num_points:7d} points   "
              f"{t / (size * size) * 1e9:6.1f} ns per pixel")
    print("time against plane count (1024 x 1024):")
    counts = (10, 30, 120, 300) if args.quick else (10, 30, 120, 300, 1000)
    for count in counts:
        fam = cv.ParallelPlanes([0, 0, 1], np.linspace(0.25, 59.75, count))
        t, s = best(lambda: cv.extract_sections(view, fam), args.repeat)
        print(f"  {count:5d} planes : {t * 1e3:8.2f} ms   {s.num_points:7d} points   "
              f"{t / max(s.num_points, 1) * 1e9:6.1f} ns per output point")


if __name__ == "__main__":
    main()
