"""Rays per second: crossview's scene-to-RangeImage path against Open3D's RaycastingScene.

One 1024 x 1024 spherical view of the seed example (its first sensor, enlarged),
cast by crossview (Embree via embreex, all cores, with ray generation, hit
bookkeeping, incidence angles and the RangeImage) and by Open3D's
RaycastingScene (Embree too) on the same triangles and the same rays, in one
process. Prints both and their ratio; best of several repeats.

    python bench/setup.sh          # once: Open3D's CPU wheel and libusb
    python bench/bench_raycast.py [--size 1024] [--repeat 7]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import crossview as cv
from crossview.rbuffer import RBuffer
from crossview.sensors import SphericalDevice

ROOT = Path(__file__).resolve().parent.parent


def best(fn, repeat):
    times = []
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), float(np.median(times)), out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()

    scene = cv.load_scene(ROOT / "examples" / "seed.toml")
    s0 = scene.sensors[0]
    sensor = cv.Sensor(s0.name, SphericalDevice(args.size, args.size, s0.device.alpha, s0.device.beta), s0.pose)
    n = args.size * args.size
    v, f = [], []
    off = 0
    for _, solid in scene.objects:
        vv, ff = solid.triangles()
        v.append(vv)
        f.append(ff + off)
        off += len(vv)
    V, F = np.vstack(v).astype(np.float32), np.vstack(f).astype(np.uint32)

    def crossview_path():
        # Fresh r-buffer each time: the BVH build is part of the path, as it is for Open3D below.
        scene.__dict__.pop("rbuffer", None)
        return scene.scan_sensor(sensor)

    crossview_path()  # warm-up (imports, thread pool, caches of the device's beam directions)
    t_cv, med_cv, view = best(crossview_path, args.repeat)

    try:
        import open3d as o3d
    except ImportError:
        print(f"crossview: {n / t_cv / 1e6:.2f} Mrays/s ({t_cv * 1e3:.1f} ms per view); "
              "Open3D not installed (bash bench/setup.sh), no ratio")
        return
    d = (sensor.device.directions().reshape(-1, 3) @ sensor.pose.rotation.T).astype(np.float32)
    o = np.broadcast_to(sensor.pose.translation.astype(np.float32), d.shape)
    rays = o3d.core.Tensor(np.ascontiguousarray(np.hstack([o, d])))

    def o3d_build_and_cast():
        rc = o3d.t.geometry.RaycastingScene()
        rc.add_triangles(o3d.core.Tensor(V), o3d.core.Tensor(F))
        return rc.cast_rays(rays)

    rc = o3d.t.geometry.RaycastingScene()
    rc.add_triangles(o3d.core.Tensor(V), o3d.core.Tensor(F))
    rc.cast_rays(rays)

    t_o3d_cast, med_cast, hit = best(lambda: rc.cast_rays(rays), args.repeat)
    t_o3d_full, med_full, _ = best(o3d_build_and_cast, args.repeat)

    t_hit = hit["t_hit"].numpy().reshape(view.shape)
    both = np.isfinite(t_hit) & view.valid
    agree = np.abs(t_hit[both] - view.ranges[both]).max()
    print(f"seed example, {args.size} x {args.size} spherical view, {len(F)} triangles, {n} rays, "
          f"best of {args.repeat}")
    print(f"  crossview scene -> RangeImage : {n / t_cv / 1e6:7.2f} Mrays/s  ({t_cv * 1e3:6.1f} ms, median {med_cv * 1e3:.1f})")
    print(f"  Open3D cast_rays only         : {n / t_o3d_cast / 1e6:7.2f} Mrays/s  ({t_o3d_cast * 1e3:6.1f} ms, median {med_cast * 1e3:.1f})")
    print(f"  Open3D build + cast_rays      : {n / t_o3d_full / 1e6:7.2f} Mrays/s  ({t_o3d_full * 1e3:6.1f} ms, median {med_full * 1e3:.1f})")
    print(f"  ratio crossview / Open3D cast only   : {t_o3d_cast / t_cv:.2f}x  (target >= 1.0x)")
    print(f"  ratio crossview / Open3D build + cast: {t_o3d_full / t_cv:.2f}x")
    print(f"  same hits: {int(both.sum())} of {int(view.valid.sum())}; largest range difference {agree:.2e} {view.units}")


if __name__ == "__main__":
    main()
