"""Seconds per range image of the triangulation sensor, image mode and geometric mode, beside
the time-of-flight simulation of the same number of samples.

The seed's object seen by examples/triangulation.toml's first sensor, made a 512-step sweep
with a 1024 x 768 camera (the range image: 512 x 768 elements); the spherical scanner of the
seed's first view made 512 x 768 beams. Each in one process, interleaved rounds, best and
median; ratios against the time-of-flight simulation.

    python3 bench/bench_triangulation.py [--rounds 3] [--steps 512] [--camera 1024x768]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

import crossview as cv

ROOT = Path(__file__).resolve().parent.parent


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=512)
    ap.add_argument("--camera", default="1024x768", help="image columns x rows")
    args = ap.parse_args()
    cols, rows = (int(v) for v in args.camera.split("x"))
    tri = cv.load_scene(ROOT / "examples" / "triangulation.toml")
    seed = cv.load_scene(ROOT / "examples" / "seed.toml")
    s = tri.sensors[0]
    # the same field of view as the example's 640 x 480 camera at 0.02 mm pitch
    pitch = 0.02 * 640 / cols
    dev = dataclasses.replace(s.device, steps=args.steps, image_cols=cols, image_rows=rows, aspect_ratio_x=pitch,
                              aspect_ratio_y=pitch, cx=None, cy=None, stripe_width=1.0)
    sensors = {
        "image mode": dataclasses.replace(s, device=dataclasses.replace(dev, mode="image")),
        "geometric mode": dataclasses.replace(s, device=dataclasses.replace(dev, mode="geometric")),
    }
    sph = seed.sensors[0]
    tof = dataclasses.replace(sph, device=dataclasses.replace(sph.device, rows=args.steps, cols=rows))
    runs = {"time of flight": lambda: seed.scan_sensor(tof)}
    runs.update({k: (lambda v=v: tri.scan_sensor(v)) for k, v in sensors.items()})
    for fn in runs.values():  # warm: kernels compiled or loaded, scenes built
        fn()
    times = {k: [] for k in runs}
    returns = {}
    for _ in range(args.rounds):
        for k, fn in runs.items():
            t = time.perf_counter()
            view = fn()
            times[k].append(time.perf_counter() - t)
            returns[k] = int(view.valid.sum())
    print(f"{args.steps}-step sweep, {cols} x {rows} camera ({args.steps} x {rows} elements); "
          f"time of flight {args.steps} x {rows} beams; {args.rounds} rounds")
    base = np.median(times["time of flight"])
    for k, ts in times.items():
        m = float(np.median(ts))
        print(f"  {k:15s} {min(ts):7.3f} s best, {m:7.3f} s median, {m / base:6.1f}x time of flight, "
              f"{returns[k]} returns")


if __name__ == "__main__":
    main()
