"""Issue 18's figures: a tunnel campaign modeled serially and on Dask distributed.

A campaign of 40 stations of 4 Mpx (1024 x 4096 scans, 12.5 m apart on a 500 m tunnel;
profiles every metre) is written once (kept in --folder), then modeled
serially (read and fuse, one process; and the same pinned to one core, the textbook
baseline) and on a LocalCluster of 2 worker processes
(crossview.distributed), each in a fresh child process; the models compared; wall times,
the scaling efficiency (serial / (2 x distributed), target >= 0.8) and the peak resident
memory of the client and of each worker; and this host's own ceiling for two processes
(a loop that needs no coordination, run by two processes at once against one alone).

    python3 bench/bench_campaign.py [--stations 40] [--rows 1024] [--cols 4096] [--folder DIR]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _peak_mb() -> float:
    """This process's peak resident memory (VmHWM: since its exec, unlike ru_maxrss)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _warm():
    """numba's cached kernels loaded and the fusion run once, on a scene of its own and on
    guide planes as the campaign's (their extraction's kernels are the general family's)."""
    import crossview as cv

    scene = cv.load_scene(Path(__file__).resolve().parent.parent / "examples" / "seed.toml")
    for planes in (cv.parse_planes("z:5:55:10"), cv.GuidePlanes([[0, 0, 1], [0, 0, 59]], 10.0, 100.0)):
        cv.CrossSectionModel(planes).update(scene.scan()[0])
    return True


def _serial(folder: str, one_core: bool = False) -> dict:
    import os

    import crossview as cv
    from crossview.scene import load_views

    if one_core:  # (the textbook baseline: the same work on one processor)
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    _warm()

    files = sorted(Path(folder).glob("scan-*.npz"))
    planes = cv.parse_planes(Path(folder) / "planes.toml")
    t = time.perf_counter()
    model = cv.CrossSectionModel(planes)
    per = []
    for f in files:
        t1 = time.perf_counter()
        for v in load_views([f])[0]:
            model.update(v)
        per.append(time.perf_counter() - t1)
    dt = time.perf_counter() - t
    return {"seconds": dt, "per_scan": per, "rss_mb": _peak_mb(),
            "closed": model.closed_planes, "planes": len(model), "points": model.num_points,
            "digest": _digest(model)}


def _distributed(folder: str, workers: int) -> dict:
    import crossview as cv
    from crossview.distributed import fuse_distributed
    from crossview.distributed.cluster import client_for

    files = [str(f) for f in sorted(Path(folder).glob("scan-*.npz"))]
    planes = cv.parse_planes(Path(folder) / "planes.toml")
    with client_for(workers) as client:  # (the cluster crossview model --workers starts)
        client.run(_warm)  # (the workers' imports and kernels, not the run's)
        # (and the client's: it builds the model from the blocks' pieces, and loading the
        # model's kernels took 0.7 s of its CPU inside the timed run, on the workers' cores;
        # the serial run's warm-up loads them before its clock starts too)
        import crossview.model  # noqa: F401
        t = time.perf_counter()
        model = fuse_distributed(files, planes, client)
        dt = time.perf_counter() - t
        rss = client.run(_peak_mb)
    return {"seconds": dt, "rss_mb": _peak_mb(),
            "worker_rss_mb": sorted(rss.values()), "closed": model.closed_planes, "planes": len(model),
            "points": model.num_points, "digest": _digest(model)}


def _digest(model) -> str:
    import hashlib

    h = hashlib.sha256()
    for k, v in sorted(model.state().items()):
        h.update(k.encode())
        h.update(v.tobytes())
    return h.hexdigest()


def _spin(_=None) -> float:
    """Seconds of a pure compute loop (no memory traffic to speak of)."""
    t = time.perf_counter()
    s = 0
    for i in range(6_000_000):
        s += i % 7
    return time.perf_counter() - t


def _stream(_=None) -> float:
    """Seconds of a memory-streaming loop (scan-sized float32 arrays, as an extraction's)."""
    a = np.linspace(0.0, 1.0, 8_000_000, dtype=np.float32)
    t = time.perf_counter()
    for _ in range(20):
        a = np.sqrt(a * 1.5 + 2.0)
    return time.perf_counter() - t


def _ceiling(workers: int, rounds: int = 8) -> dict:
    """What this host gives to work that needs no coordination at all: a loop's time alone
    over its time when ``workers`` processes run it at once (the slowest), medians of
    interleaved rounds. No distributed run can scale better than this on the same cores."""
    from multiprocessing import get_context

    out = {}
    with get_context("fork").Pool(workers) as pool:
        for name, fn in (("compute", _spin), ("memory", _stream)):
            pool.map(fn, range(workers))  # (the processes started and warm)
            alone, together = [], []
            for _ in range(rounds):
                alone.append(fn())
                together.append(max(pool.map(fn, range(workers))))
            out[name] = float(np.median(alone) / np.median(together))
    return out


def _child(kind: str, folder: str, workers: int) -> dict:
    arg = {"distributed": f", {workers}", "serial1": ", True"}.get(kind, "")
    fn = "serial" if kind == "serial1" else kind
    code = (f"import json, sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); import bench_campaign as b; "
            f"print(json.dumps(b._{fn}({folder!r}{arg})))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(r.stderr)
    return json.loads(r.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--stations", type=int, default=40)
    ap.add_argument("--rows", type=int, default=1024)
    ap.add_argument("--cols", type=int, default=4096)
    ap.add_argument("--spacing", type=float, default=12.5, help="metres between scanners")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--folder", default=None, help="where the campaign is written (kept; reused when present)")
    args = ap.parse_args()
    folder = Path(args.folder or Path(tempfile.gettempdir()) / f"crossview-campaign-{args.stations}-{args.rows}x{args.cols}")
    if not (folder / "campaign.json").is_file():
        from crossview.campaign import TunnelDesign, write_tunnel_campaign

        t = time.perf_counter()
        write_tunnel_campaign(folder, TunnelDesign(length=args.stations * args.spacing), args.stations, args.rows,
                              args.cols, seed=1)
        print(f"campaign written in {time.perf_counter() - t:.1f} s: {folder}")
    runs = {"serial": [], "serial1": [], "distributed": []}
    for r in range(args.rounds):
        kinds = ["serial", "serial1", "distributed"]
        for kind in (kinds if r % 2 == 0 else kinds[::-1]):
            runs[kind].append(_child(kind, str(folder), args.workers))
    s = min(runs["serial"], key=lambda x: x["seconds"])
    s1 = min(runs["serial1"], key=lambda x: x["seconds"])
    d = min(runs["distributed"], key=lambda x: x["seconds"])
    same = all(r["digest"] == s["digest"] for rs in runs.values() for r in rs)
    print(f"{args.stations} scans of {args.rows} x {args.cols} ({args.rows * args.cols / 1e6:.1f} Mpx), "
          f"{s['planes']} profile planes ({s['closed']} closed), best of {args.rounds} rounds:")
    print(f"  serial            {s['seconds']:7.1f} s  ({1e3 * sum(s['per_scan']) / len(s['per_scan']):.0f} ms a scan), "
          f"peak RSS {s['rss_mb']:.0f} MB")
    print(f"  serial, one core  {s1['seconds']:7.1f} s  ({1e3 * sum(s1['per_scan']) / len(s1['per_scan']):.0f} ms a scan)")
    print(f"  {args.workers} worker processes {d['seconds']:7.1f} s, client peak RSS {d['rss_mb']:.0f} MB, "
          f"workers {', '.join(f'{m:.0f}' for m in d['worker_rss_mb'])} MB")
    print("  every round (s): " + "; ".join(f"{k} " + ", ".join(f"{r['seconds']:.1f}" for r in rs)
                                           for k, rs in runs.items()))
    med = {k: float(np.median([r["seconds"] for r in rs])) for k, rs in runs.items()}
    print(f"  medians of the rounds: efficiency {med['serial'] / (args.workers * med['distributed']):.2f} "
          f"against the serial run, {med['serial1'] / (args.workers * med['distributed']):.2f} against one core")
    print(f"  scaling efficiency {s['seconds'] / (args.workers * d['seconds']):.2f} against the serial run, "
          f"{s1['seconds'] / (args.workers * d['seconds']):.2f} against one core (target >= 0.8); "
          f"models identical: {same}")
    c = _ceiling(args.workers)
    print(f"  this host's own ceiling, {args.workers} processes at once against one alone (medians of 8 "
          f"interleaved rounds): a compute loop {c['compute']:.2f}, a memory-streaming loop {c['memory']:.2f}")


if __name__ == "__main__":
    main()
