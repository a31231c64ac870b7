"""The Stanford bunny: import and model the ten scans, crossview against Open3D's TSDF fusion.

Side by side in one run, each method in a fresh child process (so each one's peak memory is
its own): time and peak resident memory (above the process's size after its imports) to read
the ten range scans of ../shared/data/stanford-bunny (Stanford Computer Graphics Laboratory)
posed by bun.conf and build

- crossview: the cross-section model on planes y = 0.040 .. 0.180 m every 1 mm (the README's
  ``crossview model`` command does the same);
- Open3D: a TSDF (tensor VoxelBlockGrid) of the same points, each scan made a depth image of a
  pinhole camera at the scan's viewpoint looking along its mean beam, at a few voxel sizes.

Both are then cut by the same planes and compared with the reference mesh's exact slices
(reconstruction/bun_zipper.ply): median and 90th-percentile distance of the contour points,
and the fraction of the reference contour length covered within 0.5 mm.

    bash bench/setup.sh            # once: Open3D's CPU wheel
    python3 bench/bench_bunny.py [--voxels 0.5 1.0]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import time
from pathlib import Path

os.environ.setdefault("NUMBA_THREADING_LAYER_PRIORITY", "omp tbb workqueue")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT.parent / "shared" / "data" / "stanford-bunny"
SPEC = "y:0.040:0.180:0.001"


def _status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key):
            return int(line.split()[1]) * 1024
    return 0


def _reset_peak():
    # writing 5 to clear_refs resets VmHWM to the current RSS (Linux)
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        pass


def run_crossview(queue):
    import crossview as cv
    from crossview.rangeimage.readers import read_conf

    cv.ParallelPlanes([0, 1, 0], [0.1])  # imports done; numba kernels load from the cache below
    _reset_peak()
    base = _status("VmRSS")
    t = time.perf_counter()
    views = read_conf(DATA / "bun.conf")
    t_read = time.perf_counter() - t
    model = cv.CrossSectionModel(cv.parse_planes(SPEC))
    for v in views:
        model.update(v)
    total = time.perf_counter() - t
    # closed loops repeat their first point, as the mesh slices do
    curves = [[np.vstack([c.points2d, c.points2d[:1]]) if c.closed else c.points2d for c in model[k]]
              for k in range(len(model))]
    queue.put({"time": total, "read": t_read, "peak": _status("VmHWM") - base, "bytes": model.nbytes,
               "curves": curves, "closed": model.closed_planes})


def _depth_image(view):
    """A pinhole depth image (z-depth, metres) of a scan's points, seen from its viewpoint."""
    pts = view.points("model")[view.valid]
    o = view.pose.translation
    d = pts - o
    a = d.mean(axis=0)
    a /= np.linalg.norm(a)
    x = np.cross([0.0, 1.0, 0.0] if abs(a[1]) < 0.9 else [1.0, 0.0, 0.0], a)
    x /= np.linalg.norm(x)
    y = np.cross(a, x)
    Rc = np.vstack([x, y, a])  # world -> camera rows (Open3D: x right, y down, z forward)
    c = d @ Rc.T
    g = c[:, :2] / c[:, 2:3]
    f = 1.0 / max(view.device.angular_step(), 1e-6)  # about one pixel per beam
    lo = g.min(axis=0)
    W, H = (np.ceil((g.max(axis=0) - lo) * f).astype(int) + 3)
    cx, cy = -lo * f + 1
    u = np.round(g[:, 0] * f + cx).astype(int)
    v = np.round(g[:, 1] * f + cy).astype(int)
    depth = np.full(H * W, np.inf)
    np.minimum.at(depth, v * W + u, c[:, 2])
    depth[~np.isfinite(depth)] = 0.0
    K = np.array([[f, 0, cx], [0, f, cy], [0, 0, 1.0]])
    E = np.eye(4)
    E[:3, :3] = Rc
    E[:3, 3] = -Rc @ o
    return depth.reshape(H, W).astype(np.float32), K, E


def run_tsdf(voxel, queue):
    import open3d as o3d

    from crossview.rangeimage.readers import read_conf

    _reset_peak()
    base = _status("VmRSS")
    t = time.perf_counter()
    views = read_conf(DATA / "bun.conf")
    t_read = time.perf_counter() - t
    dev = o3d.core.Device("CPU:0")
    vbg = o3d.t.geometry.VoxelBlockGrid(attr_names=("tsdf", "weight", "color"),
                                        attr_dtypes=(o3d.core.float32,) * 3,
                                        attr_channels=((1,), (1,), (3,)), voxel_size=voxel, block_resolution=8,
                                        block_count=100000, device=dev)
    for view in views:
        depth, K, E = _depth_image(view)
        Kt = o3d.core.Tensor(K, o3d.core.float64)
        Et = o3d.core.Tensor(E, o3d.core.float64)
        img = o3d.t.geometry.Image(o3d.core.Tensor(depth))
        col = o3d.t.geometry.Image(o3d.core.Tensor(np.full(depth.shape + (3,), 0.5, np.float32)))
        blocks = vbg.compute_unique_block_coordinates(img, Kt, Et, depth_scale=1.0, depth_max=3.0,
                                                      trunc_voxel_multiplier=4.0)
        vbg.integrate(blocks, img, col, Kt, Kt, Et, depth_scale=1.0, depth_max=3.0, trunc_voxel_multiplier=4.0)
    mesh = vbg.extract_triangle_mesh(weight_threshold=0.5).to_legacy()
    total = time.perf_counter() - t
    n_blocks = int(vbg.hashmap().size())
    queue.put({"time": total, "read": t_read, "peak": _status("VmHWM") - base,
               "bytes": n_blocks * 8 ** 3 * 8 + n_blocks * (3 * 4 + 8),
               "vertices": np.asarray(mesh.vertices), "faces": np.asarray(mesh.triangles)})


def in_child(target, *args):
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=target, args=args + (q,))
    p.start()
    out = q.get()
    p.join()
    return out


def errors(curves_per_plane, planes, ref):
    """(median mm, p90 mm, coverage) of curves (lists of (N, 2) arrays) against the reference slices."""
    import shapely

    d_all, cover = [], []
    for k, pl in enumerate(planes):
        sec = ref.section(plane_origin=pl.origin, plane_normal=pl.normal)
        if sec is None:
            continue
        ml = shapely.MultiLineString([pl.to_2d(sec.vertices[e.points]) for e in sec.entities])
        curves = [c for c in curves_per_plane[k] if len(c) >= 2]
        for c in curves:
            d_all.append(shapely.distance(shapely.points(c), ml))
        samples = shapely.line_interpolate_point(ml, np.arange(0, ml.length, 1e-4))
        if curves:
            near = shapely.distance(samples, shapely.MultiLineString(curves)) < 5e-4
        else:
            near = np.zeros(len(samples), bool)
        cover.append((near.mean(), ml.length))
    d = np.concatenate(d_all) * 1000
    cw = np.array(cover)
    return float(np.median(d)), float(np.percentile(d, 90)), float((cw[:, 0] * cw[:, 1]).sum() / cw[:, 1].sum())


def mesh_curves(vertices, faces, planes):
    import trimesh

    mesh = trimesh.Trimesh(vertices, faces, process=False)
    out = []
    for pl in planes:
        sec = mesh.section(plane_origin=pl.origin, plane_normal=pl.normal)
        out.append([] if sec is None else [pl.to_2d(sec.vertices[e.points]) for e in sec.entities])
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--voxels", type=float, nargs="+", default=[0.5, 1.0], help="TSDF voxel sizes, mm")
    args = ap.parse_args()
    if not (DATA / "bun.conf").exists():
        raise SystemExit(f"{DATA}: the Stanford bunny scans are not there")
    import trimesh

    import crossview as cv

    planes = cv.parse_planes(SPEC)
    ref = trimesh.load(DATA / "reconstruction" / "bun_zipper.ply", process=False)
    rows = []
    ours = in_child(run_crossview)
    rows.append(("crossview", ours, errors(ours["curves"], planes, ref), f"{ours['closed']}/{len(planes)} closed"))
    try:
        import open3d  # noqa: F401
    except ImportError:
        print("Open3D not installed (bash bench/setup.sh): no TSDF comparison")
        open3d = None
    if open3d is not None:
        for vox in args.voxels:
            t = in_child(run_tsdf, vox / 1000.0)
            rows.append((f"TSDF {vox:g} mm", t, errors(mesh_curves(t["vertices"], t["faces"], planes), planes, ref),
                         f"{len(t['faces'])} triangles"))
    print("Stanford bunny, 10 scans (Stanford Computer Graphics Laboratory), planes y = 0.040..0.180 m every 1 mm;")
    print("time and peak memory to read and model, contour error against the reference mesh's slices:")
    print(f"  {'':14s} {'seconds':>8s} {'peak MB':>8s} {'model kB':>9s} {'median mm':>10s} {'p90 mm':>7s} "
          f"{'coverage':>9s}")
    for name, r, (med, p90, cov), note in rows:
        print(f"  {name:14s} {r['time']:8.2f} {r['peak'] / 1e6:8.1f} {r['bytes'] / 1e3:9.1f} {med:10.3f} {p90:7.3f} "
              f"{100 * cov:8.1f}%   ({note}; reading {r['read']:.2f} s)")
    for name, r, _, _ in rows[1:]:
        print(f"  {name}: {r['time'] / ours['time']:.1f}x crossview's time, {r['peak'] / max(ours['peak'], 1):.1f}x "
              f"its peak memory")


if __name__ == "__main__":
    main()
