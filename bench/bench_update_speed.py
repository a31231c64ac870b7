"""Issue 21's figures: the per-view update against Open3D's TSDF integration, and where it goes.

1. Pinhole 640 x 480 views of the seed (its three sensor positions, 32 degrees), 120 planes:
   crossview's update (extraction and fusion, a fresh model each round) and Open3D's tensor
   VoxelBlockGrid at 0.5 mm (block allocation and integration, a fresh grid each round),
   interleaved in one process; medians of the rounds per view, and their ratio (target <= 1).
2. 1024 x 1024 spherical views of the seed, 120 planes: each view's update and its extraction
   alone, medians (targets: under 30 ms and 15 ms).
3. The profile of crossview's pinhole updates: the top entries by own time.

    python3 bench/bench_update_speed.py [--rounds 15]
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import time
from pathlib import Path

import numpy as np

import crossview as cv

ROOT = Path(__file__).resolve().parent.parent
PLANES = cv.ParallelPlanes.from_range([0, 0, 1], 0.25, 59.75, 0.5)


def crossview_round(views):
    model = cv.CrossSectionModel(PLANES)
    out = []
    for v in views:
        t = time.perf_counter()
        s = model.update(v)
        out.append((time.perf_counter() - t, s.seconds_extract))
    return out


def open3d_round(o3d, views, sensors, voxel=0.5):
    dev = o3d.core.Device("CPU:0")
    vbg = o3d.t.geometry.VoxelBlockGrid(attr_names=("tsdf", "weight"), attr_dtypes=(o3d.core.float32, o3d.core.float32),
                                        attr_channels=((1,), (1,)), voxel_size=voxel, block_resolution=8,
                                        block_count=200000, device=dev)
    out = []
    for v, s in zip(views, sensors):
        d = s.device
        K = o3d.core.Tensor(np.array([[d.fx, 0, d.cx], [0, d.fy, d.cy], [0, 0, 1]]), o3d.core.float64)
        E = o3d.core.Tensor(np.linalg.inv(v.pose.matrix), o3d.core.float64)
        depth = o3d.t.geometry.Image(o3d.core.Tensor(np.nan_to_num(v.depth(), nan=0.0).astype(np.float32)))
        t = time.perf_counter()
        blocks = vbg.compute_unique_block_coordinates(depth, K, E, depth_scale=1.0, depth_max=1000.0,
                                                      trunc_voxel_multiplier=4.0)
        vbg.integrate(blocks, depth, K, E, depth_scale=1.0, depth_max=1000.0, trunc_voxel_multiplier=4.0)
        out.append(time.perf_counter() - t)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=15)
    args = ap.parse_args()
    scene = cv.load_scene(ROOT / "examples" / "seed.toml")
    sensors = [cv.Sensor(s.name, cv.PinholeDevice.from_fov(480, 640, 32.0), s.pose) for s in scene.sensors]
    views = [scene.scan_sensor(s) for s in sensors]
    try:
        import open3d as o3d
    except ImportError:
        o3d = None
    crossview_round(views)  # (warm)
    if o3d is not None:
        open3d_round(o3d, views, sensors)
    ours, theirs = [], []
    for r in range(args.rounds):
        order = (0, 1) if r % 2 else (1, 0)
        for side in order:
            if side == 0:
                ours.append(crossview_round(views))
            elif o3d is not None:
                theirs.append(open3d_round(o3d, views, sensors))
    ours = np.array(ours)  # rounds x views x (update, extraction)
    print(f"1. pinhole 640 x 480 views of the seed, 120 planes, {args.rounds} interleaved rounds, medians:")
    for i, s in enumerate(sensors):
        line = f"  {s.name}: crossview {1e3 * np.median(ours[:, i, 0]):6.1f} ms (extraction {1e3 * np.median(ours[:, i, 1]):5.1f})"
        if theirs:
            o = np.median(np.array(theirs)[:, i])
            line += f", Open3D TSDF 0.5 mm {1e3 * o:6.1f} ms, ratio {np.median(ours[:, i, 0]) / o:4.2f}"
        print(line)
    if theirs:
        print(f"  all views: ratio {np.median(ours[:, :, 0].sum(axis=1)) / np.median(np.array(theirs).sum(axis=1)):.2f} "
              "(target <= 1)")
    sph = [scene.scan_sensor(cv.Sensor(s.name, cv.SphericalDevice(1024, 1024, s.device.alpha, s.device.beta), s.pose))
           for s in scene.sensors]
    crossview_round(sph)
    rounds = np.array([crossview_round(sph) for _ in range(max(5, args.rounds // 2))])
    print("2. 1024 x 1024 spherical views of the seed, 120 planes, medians (targets: update < 30 ms, extraction < 15 ms):")
    for i, s in enumerate(scene.sensors):
        print(f"  {s.name}: update {1e3 * np.median(rounds[:, i, 0]):6.1f} ms, extraction "
              f"{1e3 * np.median(rounds[:, i, 1]):5.1f} ms")
    pr = cProfile.Profile()
    pr.enable()
    for _ in range(5):
        crossview_round(views)
    pr.disable()
    buf = io.StringIO()
    pstats.Stats(pr, stream=buf).sort_stats("tottime").print_stats(12)
    print("3. profile of 5 x 3 pinhole updates, top entries by own time:")
    lines = buf.getvalue().splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.strip().startswith("ncalls"))
    for ln in lines[start:start + 13]:
        print("  " + ln.replace(str(ROOT) + "/src/", ""))


if __name__ == "__main__":
    main()
