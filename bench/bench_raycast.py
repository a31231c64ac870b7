"""Rays per second: crossview's scene-to-RangeImage path against Open3D's RaycastingScene.

One 1024 x 1024 spherical view of the seed example (its first sensor, enlarged),
cast by crossview (Embree via embreex, all cores, with ray generation, hit
bookkeeping, incidence angles and the RangeImage) and by Open3D's
RaycastingScene (Embree too) on the same triangles and the same rays, in one
process. Prints both and their ratio; interleaved rounds, best and median.

    bash bench/setup.sh            # once: Open3D's CPU wheel and libusb
    python3 bench/bench_raycast.py [--size 1024] [--repeat 15]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

# Open3D's wheel brings an older TBB that numba would try (and warn about) first.
os.environ.setdefault("NUMBA_THREADING_LAYER_PRIORITY", "omp tbb workqueue")

import numpy as np  # noqa: E402

import crossview as cv  # noqa: E402
from crossview.sensors import SphericalDevice  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--repeat", type=int, default=15)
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

    try:
        import open3d as o3d
    except ImportError:
        crossview_path()
        t_cv = min(timed(crossview_path)[0] for _ in range(args.repeat))
        print(f"crossview: {n / t_cv / 1e6:.2f} Mrays/s ({t_cv * 1e3:.1f} ms per view); "
              "Open3D not installed (bash bench/setup.sh), no ratio")
        return
    d = (sensor.device.directions().reshape(-1, 3) @ sensor.pose.rotation.T).astype(np.float32)
    o = np.broadcast_to(sensor.pose.translation.astype(np.float32), d.shape)
    rays = o3d.core.Tensor(np.ascontiguousarray(np.hstack([o, d])))

    def o3d_build():
        rc = o3d.t.geometry.RaycastingScene()
        rc.add_triangles(o3d.core.Tensor(V), o3d.core.Tensor(F))
        return rc

    rc = o3d_build()
    for _ in range(2):  # warm-up: imports, thread pools, numba caches, beam directions
        view = crossview_path()
        hit = rc.cast_rays(rays)

    # Interleave the contenders so that the machine's slow spells hit both alike.
    t_cv, t_cast, t_full = [], [], []
    for _ in range(args.repeat):
        t_cv.append(timed(crossview_path)[0])
        t_cast.append(timed(lambda: rc.cast_rays(rays))[0])
        t_full.append(timed(lambda: o3d_build().cast_rays(rays))[0])
    t_cv, t_cast, t_full = map(np.array, (t_cv, t_cast, t_full))

    t_hit = hit["t_hit"].numpy().reshape(view.shape)
    both = np.isfinite(t_hit) & view.valid
    agree = np.abs(t_hit[both] - view.ranges[both]).max()
    print(f"seed example, {args.size} x {args.size} spherical view, {len(F)} triangles, {n} rays, "
          f"{args.repeat} interleaved rounds")
    for label, t in (("crossview scene -> RangeImage", t_cv), ("Open3D cast_rays only", t_cast),
                     ("Open3D build + cast_rays", t_full)):
        print(f"  {label:30s}: {n / t.min() / 1e6:6.2f} Mrays/s best ({t.min() * 1e3:6.1f} ms), "
              f"median {np.median(t) * 1e3:6.1f} ms")
    print(f"  ratio vs Open3D cast only    : best {t_cast.min() / t_cv.min():.2f}x, "
          f"median of rounds {np.median(t_cast / t_cv):.2f}x  (target >= 1.0x)")
    print(f"  ratio vs Open3D build + cast : best {t_full.min() / t_cv.min():.2f}x, "
          f"median of rounds {np.median(t_full / t_cv):.2f}x")
    print(f"  same hits: {int(both.sum())} of {int(view.valid.sum())}; "
          f"largest range difference {agree:.2e} {view.units}")


if __name__ == "__main__":
    main()
