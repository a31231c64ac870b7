"""Fusion benchmarks: per-view update time, and crossview against Open3D's TSDF fusion.

1. Per-view update time (extraction plus fusion) for 1024 x 1024 spherical views of the
   seed example with 120 planes.
2. The same three sensor positions as pinhole depth cameras (640 x 480): crossview's
   cross-section model against Open3D's TSDF fusion (tensor VoxelBlockGrid) of the same
   depth images, side by side: bytes of model, time per view, distance from each surface
   to the exact surface, volume error.

    bash bench/setup.sh            # once: Open3D's CPU wheel
    python3 bench/bench_fusion.py [--voxel 0.5]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("NUMBA_THREADING_LAYER_PRIORITY", "omp tbb workqueue")

import numpy as np  # noqa: E402
import trimesh  # noqa: E402

import crossview as cv  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PLANES = cv.ParallelPlanes.from_range([0, 0, 1], 0.25, 59.75, 0.5)
#: Rounds of the per-view update; each view's best is reported (as bench_sections does: the
#: host's load moves single timings by up to 2x, the best of several is the code's cost), and
#: the median of the rounds beside it.
ROUNDS = 7


def surface_distance(mesh: trimesh.Trimesh, reference: trimesh.Trimesh, z_range, n=50000, seed=0):
    """Distances from points sampled on ``mesh`` (within z_range) to the ``reference`` surface, mm.

    Exact point-to-triangle distances, by Open3D's RaycastingScene when it is there, else
    by a KD-tree over a dense sampling of the reference (about 0.02 mm apart).
    """
    pts, _ = trimesh.sample.sample_surface(mesh, n, seed=seed)
    pts = pts[(pts[:, 2] > z_range[0]) & (pts[:, 2] < z_range[1])]
    try:
        import open3d as o3d

        rc = o3d.t.geometry.RaycastingScene()
        rc.add_triangles(o3d.core.Tensor(reference.vertices.astype(np.float32)),
                         o3d.core.Tensor(reference.faces.astype(np.uint32)))
        return rc.compute_distance(o3d.core.Tensor(pts.astype(np.float32))).numpy()
    except ImportError:
        from scipy.spatial import cKDTree

        dense, _ = trimesh.sample.sample_surface(reference, int(reference.area / 0.0004), seed=1)
        return cKDTree(dense).query(pts)[0]


def update_times(scene):
    out = []
    s0 = scene.sensors
    views = [scene.scan_sensor(cv.Sensor(s.name, cv.SphericalDevice(1024, 1024, s.device.alpha, s.device.beta),
                                         s.pose)) for s in s0]
    cv.extract_sections(views[0], PLANES)  # warm-up
    for rep in range(ROUNDS):
        model = cv.CrossSectionModel(PLANES)
        times = []
        for v in views:
            t = time.perf_counter()
            s = model.update(v)
            times.append((time.perf_counter() - t, s.seconds_extract, s.seconds_fuse))
        out.append(times)
    best = [min(o[k] for o in out) for k in range(len(views))]
    median = [float(np.median([o[k][0] for o in out])) for k in range(len(views))]
    return best, median, model


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--voxel", type=float, default=0.5, help="TSDF voxel size, mm")
    args = ap.parse_args()
    scene = cv.load_scene(ROOT / "examples" / "seed.toml")

    best, median, model = update_times(scene)
    print(f"per-view update, 1024 x 1024 spherical views of the seed example, 120 planes, best of {ROUNDS} rounds"
          " (target < 50 ms):")
    for (total, ext, fuse), mid, s in zip(best, median, scene.sensors):
        print(f"  {s.name}: {total * 1e3:7.1f} ms  (extraction {ext * 1e3:6.1f} ms, fusion {fuse * 1e3:6.1f} ms;"
              f" median of the rounds {mid * 1e3:6.1f} ms)")

    # Pinhole depth cameras at the seed's three sensor positions.
    sensors = [cv.Sensor(s.name, cv.PinholeDevice.from_fov(480, 640, 32.0), s.pose) for s in scene.sensors]
    views = [scene.scan_sensor(s) for s in sensors]
    exact = scene.solid.to_trimesh()
    slab = (scene.solid & cv.box([0, 0, 30], [1e4, 1e4, 59.5])).to_trimesh()

    model = cv.CrossSectionModel(PLANES)
    t_cv = []
    for v in views:
        t = time.perf_counter()
        model.update(v)
        t_cv.append(time.perf_counter() - t)
    ours = model.to_mesh() if model.complete else None
    row_cv = {"bytes": model.nbytes, "time": float(np.mean(t_cv)),
              "complete": model.complete, "closed": model.closed_planes}
    if ours is not None:
        d = surface_distance(ours, slab, (0.5, 59.5))
        row_cv.update(mean=float(d.mean()), p90=float(np.percentile(d, 90)),
                      vol=model.volume / slab.volume - 1)

    try:
        import open3d as o3d
    except ImportError:
        print("Open3D not installed (bash bench/setup.sh): no TSDF comparison")
        print(row_cv)
        return
    dev = o3d.core.Device("CPU:0")
    # Open3D's mesh extraction wants a colour attribute; it is integrated from a constant image
    # and left out of the memory count below (only tsdf and weight are the model).
    vbg = o3d.t.geometry.VoxelBlockGrid(attr_names=("tsdf", "weight", "color"),
                                        attr_dtypes=(o3d.core.float32, o3d.core.float32, o3d.core.float32),
                                        attr_channels=((1,), (1,), (3,)), voxel_size=args.voxel,
                                        block_resolution=8, block_count=200000, device=dev)
    t_o3d = []
    trunc = 4 * args.voxel
    for v, s in zip(views, sensors):
        dv = s.device
        K = o3d.core.Tensor(np.array([[dv.fx, 0, dv.cx], [0, dv.fy, dv.cy], [0, 0, 1]]), o3d.core.float64)
        extrinsic = o3d.core.Tensor(np.linalg.inv(v.pose.matrix), o3d.core.float64)  # world to camera
        depth = np.nan_to_num(v.depth(), nan=0.0).astype(np.float32)
        t = time.perf_counter()
        img = o3d.t.geometry.Image(o3d.core.Tensor(depth))
        colour = o3d.t.geometry.Image(o3d.core.Tensor(np.full(depth.shape + (3,), 0.5, np.float32)))
        blocks = vbg.compute_unique_block_coordinates(img, K, extrinsic, depth_scale=1.0, depth_max=1000.0,
                                                      trunc_voxel_multiplier=trunc / args.voxel)
        vbg.integrate(blocks, img, colour, K, K, extrinsic, depth_scale=1.0, depth_max=1000.0,
                      trunc_voxel_multiplier=trunc / args.voxel)
        t_o3d.append(time.perf_counter() - t)
    n_blocks = int(vbg.hashmap().size())
    bytes_tsdf = n_blocks * 8 ** 3 * 8 + n_blocks * (3 * 4 + 8)  # voxels (tsdf + weight) + block keys/indices
    tm = vbg.extract_triangle_mesh(weight_threshold=0.5).to_legacy()  # one view gives weight 1
    tsdf_mesh = trimesh.Trimesh(np.asarray(tm.vertices), np.asarray(tm.triangles), process=False)
    d = surface_distance(tsdf_mesh, exact, (0.5, 59.5))
    vol_tsdf = tsdf_mesh.volume / slab.volume - 1 if tsdf_mesh.is_watertight else None

    print(f"\nthe seed example from 3 pinhole views (640 x 480, 32 deg), crossview 120 planes vs TSDF voxel "
          f"{args.voxel} mm:")
    print(f"  {'':12s} {'bytes':>12s} {'ms/view':>9s} {'mean dist':>10s} {'p90 dist':>9s} {'volume err':>11s}")
    vol_cv = f"{100 * row_cv['vol']:+.3f}%" if "vol" in row_cv else "incomplete"
    print(f"  {'crossview':12s} {row_cv['bytes']:12d} {row_cv['time'] * 1e3:9.1f} "
          f"{row_cv.get('mean', float('nan')):10.4f} {row_cv.get('p90', float('nan')):9.4f} {vol_cv:>11s}"
          f"   ({row_cv['closed']}/120 planes closed)")
    vol_t = f"{100 * vol_tsdf:+.3f}%" if vol_tsdf is not None else "open mesh"
    print(f"  {'Open3D TSDF':12s} {bytes_tsdf:12d} {np.mean(t_o3d) * 1e3:9.1f} {d.mean():10.4f} "
          f"{np.percentile(d, 90):9.4f} {vol_t:>11s}   ({n_blocks} blocks of 8^3 voxels)")
    print(f"  memory ratio TSDF / crossview: {bytes_tsdf / row_cv['bytes']:.1f}x  (target >= 10x at equal or "
          f"better accuracy)")


if __name__ == "__main__":
    main()
