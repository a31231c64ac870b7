"""Registration against the design: crossview's (moments, then robust similarity ICP) beside
Open3D's pipeline (FPFH features, RANSAC, then ICP with scaling), on the same inputs.

The seed part is scanned once (ten 512 x 512 spherical views, noise sigma 0.05 mm) and fused;
its contour points are then put in 50 random poses and scales (0.55x - 1.8x) and registered
to the design (examples/seed.toml's solid) by each method in one process. A registration
succeeds when it is within 0.05 degree, 0.05 mm (times the scale) and 0.05% of the truth,
up to the design's own symmetry (a half turn about its axis); "coarse" counts those within
2 degrees and 1% (what a refinement could finish). Time per registration, median.

    bash bench/setup.sh            # once: Open3D's CPU wheel
    python3 bench/bench_inspection.py [--poses 50]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_THREADING_LAYER_PRIORITY", "omp tbb workqueue")

import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

import crossview as cv  # noqa: E402
from crossview.inspection import Similarity, register  # noqa: E402
from crossview.inspection.moments import Moments, model_moments, solid_moments  # noqa: E402
from crossview.inspection.surface import SurfaceIndex  # noqa: E402
from test_inspection import SEED, SEED_SYMMETRIES, _modulo, _scan  # noqa: E402


def open3d_register(src, design_pts, design_nrm, voxel, scale):
    """Open3D's global registration and ICP, measured -> design; given the true scale for its
    voxel and feature sizes (FPFH is not scale invariant: an advantage crossview does not get)."""
    import open3d as o3d

    def cloud(p, n=None):
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(p))
        if n is not None:
            pc.normals = o3d.utility.Vector3dVector(n)
        return pc

    s = cloud(src).voxel_down_sample(voxel * scale)
    t = cloud(design_pts, design_nrm).voxel_down_sample(voxel)
    s.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * voxel * scale, max_nn=30))
    feat = lambda pc, v: o3d.pipelines.registration.compute_fpfh_feature(  # noqa: E731
        pc, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * v, max_nn=100))
    reg = o3d.pipelines.registration
    est = reg.TransformationEstimationPointToPoint(with_scaling=True)
    # source = the measured points (whose scale is unknown: the design's, times 0.55-1.8)
    res = reg.registration_ransac_based_on_feature_matching(
        s, t, feat(s, voxel * scale), feat(t, voxel), True, 3 * voxel, est, 3,
        [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9)], reg.RANSACConvergenceCriteria(100000, 0.999))
    fine = reg.registration_icp(cloud(src), t, voxel, res.transformation, est,
                                reg.ICPConvergenceCriteria(max_iteration=100))
    M = np.asarray(fine.transformation)  # measured -> design
    A = M[:3, :3]
    sc = float(np.cbrt(np.linalg.det(A)))
    G = Similarity(A / sc, M[:3, 3], sc)
    return G.inverse()  # design -> measured


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--poses", type=int, default=50)
    ap.add_argument("--voxel", type=float, default=1.5, help="Open3D's voxel size, mm of the design")
    args = ap.parse_args()
    model = _scan(SEED, seed=80)
    P = np.vstack([c.points for k in range(len(model.planes)) for c in model[k]])
    mm, dm = model_moments(model), solid_moments(SEED)
    index = SurfaceIndex(SEED)
    dpts = index.samples[:: max(1, len(index.samples) // 200000)]
    dnrm = index.normals[index.owner[:: max(1, len(index.samples) // 200000)]]
    rng = np.random.default_rng(5)
    rows = {"crossview": [], "open3d": []}
    for i in range(args.poses):
        G = Similarity(Rotation.random(random_state=100 + i).as_matrix(), rng.uniform(-300, 300, 3),
                       float(np.exp(rng.uniform(math.log(0.55), math.log(1.8)))))
        Q = G.apply(P)
        moved = Moments(mm.volume * G.scale ** 3, G.apply(mm.centroid),
                        G.scale ** 2 * G.rotation @ mm.covariance @ G.rotation.T)
        t = time.perf_counter()
        T = register(Q, index, moved, dm).transform
        rows["crossview"].append((time.perf_counter() - t, _modulo(T, G, SEED_SYMMETRIES), G.scale))
        t = time.perf_counter()
        try:
            T = open3d_register(Q, dpts, dnrm, args.voxel, G.scale)
            err = _modulo(T, G, SEED_SYMMETRIES)
        except Exception as exc:  # (a failed RANSAC: counted, not fatal)
            err = (180.0, math.inf, math.inf)
            print(f"  open3d pose {i}: {exc}", file=sys.stderr)
        rows["open3d"].append((time.perf_counter() - t, err, G.scale))
    print(f"seed part: {len(P)} contour points (ten views, noise sigma 0.05 mm), {args.poses} random poses, "
          f"scale 0.55-1.8")
    for name, r in rows.items():
        ok = sum(e[0] < 0.05 and e[1] < 0.05 * s + 0.02 and abs(e[2]) < 5e-4 for _, e, s in r)
        coarse = sum(e[0] < 2 and abs(e[2]) < 0.01 for _, e, s in r)
        times = [x[0] for x in r]
        worst = max(r, key=lambda x: x[1][0])[1]
        print(f"  {name:10s} {ok:3d}/{len(r)} registered, {coarse:3d}/{len(r)} coarse; "
              f"{np.median(times):6.2f} s median, {max(times):6.2f} s max per registration; "
              f"worst rotation error {worst[0]:.3g} deg")
    ratio = np.median([x[0] for x in rows["open3d"]]) / np.median([x[0] for x in rows["crossview"]])
    print(f"  Open3D's time / crossview's: {ratio:.2f}")


if __name__ == "__main__":
    main()
