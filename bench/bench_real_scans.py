"""Real scans of a self-occluding object: does the update stay fast as fragments pile up?

The fifteen Cyberware scans of the Stanford happy Buddha (../shared/data/stanford-happy-side,
Stanford Computer Graphics Laboratory), planes y = 0.010 .. 0.240 m every 2 mm:

1. per-view update (extraction and fusion) of each scan in the .conf's order, in several
   rounds (a fresh model each round, numba warmed up before): each view's best over the
   rounds (the code's cost: this host's load moves single timings by up to 2x; the median of
   the rounds beside it), and the last scan's update over the median of the first three
   (target <= 1.5), from the bests and from the medians;
2. the same for each scan's add to a model file (``ModelDatabase.add``, what ``crossview
   add`` and ``crossview model`` do: the update, the model's completeness for the view's
   snapshot, and the write), a fresh file each round; and each scan's add to an empty file,
   so that the growth with the number of scans reads apart from what each scan holds (the
   same scan's add in the sequence over its add alone);
3. the whole model from the command line, ``crossview model ... -o buddha.db`` in a fresh
   process: reading the fifteen PLY files, fusing, writing the database (target < 10 s).

    python3 bench/bench_real_scans.py [--rounds 5] [--bunny]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("NUMBA_THREADING_LAYER_PRIORITY", "omp tbb workqueue")

import numpy as np  # noqa: E402

import crossview as cv  # noqa: E402
from crossview.database import ModelDatabase  # noqa: E402
from crossview.rangeimage.readers import read_conf  # noqa: E402

DATA = Path(__file__).resolve().parent.parent.parent / "shared" / "data"
SETS = {
    "buddha": (DATA / "stanford-happy-side" / "happySideRight.conf", "y:0.010:0.240:0.002"),
    "bunny": (DATA / "stanford-bunny" / "bun.conf", "y:0.040:0.180:0.001"),
}


def _as_new(view):
    """The same scan on a device object of its own: every real scan brings its own grid, whose
    beam geometry the extraction and the free-space map work out once (cached per device).
    Reusing one round's devices in the next would time those rounds without that work."""
    d = view.device
    device = type(d)(d.directions()) if isinstance(d, cv.GridDevice) else d
    return cv.RangeImage(view.ranges, device, view.pose, view.units, view.name, view.noise, view.max_range)


def per_view(views, planes, rounds):
    times = np.zeros((rounds, len(views)))
    fuse = np.zeros_like(times)
    warm = cv.CrossSectionModel(planes)
    warm.update(_as_new(views[0]))  # numba's cached kernels load on first use
    for r in range(rounds):
        model = cv.CrossSectionModel(planes)
        for i, v in enumerate([_as_new(v) for v in views]):
            t = time.perf_counter()
            s = model.update(v)
            times[r, i] = time.perf_counter() - t
            fuse[r, i] = s.seconds_fuse
    return times.min(axis=0), np.median(times, axis=0), fuse.min(axis=0), model


def per_add(views, planes, rounds):
    """Each view's ``ModelDatabase.add`` (update, completeness, snapshot, commit): best and
    median over the rounds, a fresh model file each round; and each view's add to an empty
    file of its own (best of the rounds), the same scan's cost with nothing fused before it."""
    times = np.zeros((rounds, len(views)))
    alone = np.zeros_like(times)
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(rounds):
            with ModelDatabase.create(Path(tmp) / f"r{r}.db", planes) as db:
                for i, v in enumerate([_as_new(v) for v in views]):
                    t = time.perf_counter()
                    db.add(v)
                    times[r, i] = time.perf_counter() - t
            for i, v in enumerate([_as_new(v) for v in views]):
                with ModelDatabase.create(Path(tmp) / f"r{r}-{i}.db", planes) as db:
                    t = time.perf_counter()
                    db.add(v)
                    alone[r, i] = time.perf_counter() - t
    return times.min(axis=0), np.median(times, axis=0), alone.min(axis=0)


def whole(conf, spec):
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "crossview", "model", str(conf), "--planes", spec, "-o",
                        str(Path(tmp) / "m.db"), "-q"], check=True)
        return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--set", choices=sorted(SETS), default="buddha")
    args = ap.parse_args()
    conf, spec = SETS[args.set]
    if not conf.is_file():
        sys.exit(f"{conf}: not found (the data live in ../shared/data)")
    t = time.perf_counter()
    views = read_conf(conf)
    t_read = time.perf_counter() - t
    planes = cv.parse_planes(spec)
    upd, med, fuse, model = per_view(views, planes, args.rounds)
    print(f"{args.set}: {len(views)} scans, {len(planes)} planes, {args.rounds} rounds (reading the scans: {t_read:.2f} s)")
    for v, u, m, f in zip(views, upd, med, fuse):
        print(f"  {v.name:22s} update {1e3 * u:7.1f} ms best, {1e3 * m:7.1f} median  (fusion {1e3 * f:6.1f} ms best)")
    print(f"  last / median of the first three: {upd[-1] / float(np.median(upd[:3])):.2f} from the bests, "
          f"{med[-1] / float(np.median(med[:3])):.2f} from the medians  (target <= 1.5)")
    print(f"  all updates: {upd.sum():.2f} s; model: {model.num_points} points, {model.closed_planes} planes closed")
    add, add_med, alone = per_add(views, planes, args.rounds)
    print("  adds to a model file (update, completeness, snapshot), best / median of the rounds (ms):")
    print("   ", " ".join(f"{1e3 * a:.0f}/{1e3 * m:.0f}" for a, m in zip(add, add_med)))
    print(f"  add: last / median of the first three: {add[-1] / float(np.median(add[:3])):.2f} from the bests, "
          f"{add_med[-1] / float(np.median(add_med[:3])):.2f} from the medians  (target <= 1.5); "
          f"all adds {add.sum():.2f} s")
    # The scans differ (the last two see more of the figure than the first three), so the
    # same scan's add onto the fourteen before it against onto an empty file is the growth
    # with the number of scans alone.
    grow = add / alone
    print("  the same scan's add onto the scans before it over its add to an empty file (bests):")
    print("   ", " ".join(f"{g:.2f}" for g in grow))
    print(f"  last scan {grow[-1]:.2f}, largest {grow.max():.2f} (scan {int(grow.argmax()) + 1}), "
          f"all {add.sum() / alone.sum():.2f}  (target <= 1.5)")
    print(f"  crossview model (fresh process: read, fuse, write the database): {whole(conf, spec):.2f} s  (target < 10 s)")


if __name__ == "__main__":
    main()
