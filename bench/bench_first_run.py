"""The first run after an install: seconds to the first view modeled, with a cold kernel cache.

The package's sources are copied without any ``__pycache__`` into a temporary folder (what a
fresh install has: numba's cache is empty), and ``crossview fuse examples/seed.toml --planes
z:0.25:59.75:0.5 --no-figures`` runs there: once with the warm-up (the kernels compiled on both
cores before the command starts, cli/_warmup.py), once without it (``CROSSVIEW_WARMUP=0``:
numba compiles each kernel at its first call) on another fresh copy, and once more warm.
Reported per run: seconds to the first line on standard error, to the first view's line, and
to the end.

    python3 bench/bench_first_run.py [--rounds 1]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def fresh_copy(where: Path) -> Path:
    src = where / "src"
    shutil.copytree(ROOT / "src" / "crossview", src / "crossview",
                    ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    return src


def run(src: Path, out: Path, warmup: bool) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src), PYTHONUNBUFFERED="1", CROSSVIEW_WARMUP="1" if warmup else "0")
    env.pop("NUMBA_CACHE_DIR", None)
    cmd = [sys.executable, "-m", "crossview", "fuse", str(ROOT / "examples" / "seed.toml"), "--planes",
           "z:0.25:59.75:0.5", "-o", str(out), "--no-figures"]
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, env=env, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    first = view1 = None
    for line in p.stderr:
        t = time.perf_counter() - t0
        first = first if first is not None else t
        if view1 is None and line.startswith("view1:"):
            view1 = t
    p.wait()
    if p.returncode:
        sys.exit(f"bench_first_run: fuse exited with {p.returncode}")
    return {"first_line": first, "view1": view1, "total": time.perf_counter() - t0}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=1)
    args = ap.parse_args()
    print("crossview fuse examples/seed.toml (3 views, 120 planes, no figures), cold numba cache")
    for r in range(args.rounds):
        for warmup in (True, False):
            with tempfile.TemporaryDirectory() as tmp:
                src = fresh_copy(Path(tmp))
                cold = run(src, Path(tmp) / "a", warmup)
                again = run(src, Path(tmp) / "b", warmup)
            label = "warm-up on both cores" if warmup else "numba's lazy compile "
            print(f"  {label}: first line {cold['first_line']:5.1f} s, view 1 modeled {cold['view1']:5.1f} s, "
                  f"done {cold['total']:5.1f} s;  second run: view 1 {again['view1']:4.1f} s, done {again['total']:4.1f} s")


if __name__ == "__main__":
    main()
