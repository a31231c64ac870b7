"""Machining: crossview's z-level paths beside a drop-cutter raster (OpenCAMlib) of the same
part with the same tool, in one process.

crossview: seconds to generate roughing and finishing paths (``cv.toolpaths``) for the seed
model (120 planes) at 0.5 mm step-down and for the bunny model (Stanford's scans, 141 planes,
machined standing up at 100 mm across, its four open planes kept as stock), their path
lengths and machining minutes at the feeds (600 mm/min cutting, 150 plunging, 3000 rapid).

OpenCAMlib: a zigzag raster of drop-cutter points (BatchDropCutter on the same mesh crossview
machines, the part's own triangles), lines along x one finishing step apart (the model's
plane spacing at the machined scale), points 0.2 mm apart along them: seconds, path length
and minutes at the same cutting feed. A raster finishes only; crossview's finishing share
(waterlines, facing, leads) is listed beside it.

    bash bench/setup.sh            # once: Open3D and OpenCAMlib (the bench extra)
    python3 bench/bench_machining.py [--no-bunny]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("NUMBA_THREADING_LAYER_PRIORITY", "omp tbb workqueue")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
BUNNY = ROOT.parent / "shared" / "data" / "stanford-bunny" / "bun.conf"

import crossview as cv  # noqa: E402
from crossview.machining import Tool, part_of, toolpaths  # noqa: E402

FEED = 600.0


def seed_model():
    scene = cv.load_scene(ROOT / "examples" / "seed.toml")
    model = cv.CrossSectionModel(cv.parse_planes("z:0.25:59.75:0.5"))
    for v in scene.scan():
        model.update(v)
    return model, {}, 0.5


def bunny_model():
    from crossview.rangeimage.readers import read_conf

    model = cv.CrossSectionModel(cv.parse_planes("y:0.040:0.180:0.001"))
    for v in read_conf(BUNNY):
        model.update(v)
    scale = 100.0 / (1000.0 * float(np.ptp(model.bounds, axis=0).max()))
    return model, {"up": "+y", "scale": scale, "allow_gaps": True}, 1.0 * scale


def lengths(tp):
    p = tp.moves[:, 1:4]
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    kinds = np.array(tp.kinds[1:])
    finish = float(seg[np.isin(kinds, ["finish", "lead"])].sum())
    return float(tp.summary["cut_length"]), finish


def ocl_raster(solid, tool: Tool, stock, line_step, point_step=0.2):
    """(seconds, path length mm, points): a zigzag drop-cutter raster over the stock."""
    import opencamlib as ocl

    V, F = solid.triangles()
    t0 = time.perf_counter()
    surf = ocl.STLSurf()
    for a, b, c in V[F]:
        surf.addTriangle(ocl.Triangle(ocl.Point(*a), ocl.Point(*b), ocl.Point(*c)))
    length = 3.0 * tool.diameter
    cutter = {"flat": lambda: ocl.CylCutter(tool.diameter, length),
              "ball": lambda: ocl.BallCutter(tool.diameter, length),
              "bull": lambda: ocl.BullCutter(tool.diameter, tool.corner, length)}[tool.kind]()
    bdc = ocl.BatchDropCutter()
    bdc.setSTL(surf)
    bdc.setCutter(cutter)
    xs = np.arange(stock.lo[0], stock.hi[0] + 1e-9, point_step)
    ys = np.arange(stock.lo[1], stock.hi[1] + 1e-9, line_step)
    zmin = float(stock.lo[2])
    for i, y in enumerate(ys):
        for x in (xs if i % 2 == 0 else xs[::-1]):
            bdc.appendPoint(ocl.CLPoint(float(x), float(y), zmin))
    bdc.run()
    P = np.array([[p.x, p.y, p.z] for p in bdc.getCLPoints()])
    seconds = time.perf_counter() - t0
    return seconds, float(np.linalg.norm(np.diff(P, axis=0), axis=1).sum()), len(P)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--no-bunny", action="store_true")
    args = ap.parse_args(argv)
    cases = [("seed", seed_model)]
    if not args.no_bunny and BUNNY.is_file():
        cases.append(("bunny 100 mm", bunny_model))
    print(f"{'part':<14}{'tool':<9}{'crossview s':>12}{'cut m':>8}{'finish m':>9}{'min':>7}"
          f"{'ocl raster s':>13}{'raster m':>9}{'min':>7}")
    for name, make in cases:
        model, opts, spacing = make()
        for tool in (Tool("flat", 6), Tool("ball", 6)):
            t0 = time.perf_counter()
            tp = toolpaths(model, tool, step_down=0.5, stepover=0.4, allowance=0.3, **opts)
            seconds = time.perf_counter() - t0
            cut, finish = lengths(tp)
            solid = part_of(model, **opts)
            rs, rl, _ = ocl_raster(solid, tool, tp.stock, spacing)
            print(f"{name:<14}{tool.label():<9}{seconds:>12.1f}{cut / 1000:>8.2f}{finish / 1000:>9.2f}"
                  f"{tp.summary['minutes']:>7.0f}{rs:>13.1f}{rl / 1000:>9.2f}{rl / FEED:>7.0f}", flush=True)


if __name__ == "__main__":
    main()
