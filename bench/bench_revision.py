"""This tree's code against an earlier revision's, side by side in one process.

A refactoring must leave every step as fast as it was. Timings of two processes run one
after the other differ by more than the change being measured on a shared host, so the
revision's ``src/crossview`` is exported (``git archive``) into a temporary folder under
another package name (the package imports itself relatively) and both run in this process,
in interleaved rounds, on the same inputs. Reported: each step's best and median of the
rounds and the ratio this tree / revision (below 1: faster now). The results of both are
compared too (they must agree unless the revision range changed them on purpose).

Steps: the extraction of one 1024 x 1024 seed view on 120 and 300 planes; the three seed
views' updates (1024 x 1024, 120 planes); the fusion alone (sections given) of the seed's three
640 x 480 pinhole views (issue 21's); the fifteen Buddha scans' updates, and the model's
completeness after each of them (what every ``crossview add`` works out for its snapshot;
the updates outside the clock), and their adds to a model file (update, completeness and
write, what ``crossview add`` does), where ``../shared/data`` is present.

    python3 bench/bench_revision.py e915c58 [--rounds 30]
"""

from __future__ import annotations

import argparse
import importlib
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path

import numpy as np

import crossview as cv

ROOT = Path(__file__).resolve().parent.parent
BUDDHA = ROOT.parent / "shared" / "data" / "stanford-happy-side" / "happySideRight.conf"


def load_revision(rev: str, where: Path):
    """The package as it was at ``rev``, imported as ``crossview_at_rev``."""
    try:
        blob = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src/crossview"], check=True,
                              capture_output=True).stdout
    except subprocess.CalledProcessError as exc:
        sys.exit(f"bench_revision: git archive {rev}: {exc.stderr.decode().strip()}")
    with tarfile.open(fileobj=BytesIO(blob)) as tar:
        tar.extractall(where, filter="data")
    (where / "src" / "crossview").rename(where / "crossview_at_rev")
    sys.path.insert(0, str(where))
    return importlib.import_module("crossview_at_rev")


def seed_views(mod, size=1024):
    scene = mod.load_scene(ROOT / "examples" / "seed.toml")
    sph = importlib.import_module(mod.__name__ + ".sensors").SphericalDevice
    return [scene.scan_sensor(mod.Sensor(s.name, sph(size, size, s.device.alpha, s.device.beta), s.pose))
            for s in scene.sensors]


def pinhole_views(mod):
    """The seed's three views from 640 x 480 pinhole cameras of 32 degrees (bench_update_speed's)."""
    scene = mod.load_scene(ROOT / "examples" / "seed.toml")
    return [scene.scan_sensor(mod.Sensor(s.name, mod.PinholeDevice.from_fov(480, 640, 32.0), s.pose))
            for s in scene.sensors]


def interleaved(steps: dict, rounds: int) -> dict:
    """{name: [seconds per round]}; the two sides alternate which goes first."""
    times = {k: [] for k in steps}
    names = list(steps)
    for r in range(rounds):
        for k in names if r % 2 else names[::-1]:
            t0 = time.perf_counter()
            steps[k]()
            times[k].append(time.perf_counter() - t0)
    return times


def report(label: str, now: list, then: list) -> None:
    print(f"  {label:34s} now {1e3 * min(now):8.2f} ms best, {1e3 * np.median(now):8.2f} median;  "
          f"then {1e3 * min(then):8.2f} / {1e3 * np.median(then):8.2f};  "
          f"ratio {min(now) / min(then):.3f} best, {np.median(now) / np.median(then):.3f} median")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("revision", help="a git revision of this repository (e.g. a commit before a refactoring)")
    ap.add_argument("--rounds", type=int, default=30)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        old = load_revision(args.revision, Path(tmp))
        sides = {"now": cv, "then": old}
        views = {k: seed_views(m) for k, m in sides.items()}
        print(f"this tree against {args.revision}, {args.rounds} interleaved rounds (ratio < 1: faster now)")
        for n, step in ((120, 0.5), (300, 0.2)):
            fam = {k: m.ParallelPlanes.from_range([0, 0, 1], 0.25, 0.25 + step * (n - 1), step) for k, m in sides.items()}
            got = {k: m.extract_sections(views[k][0], fam[k]) for k, m in sides.items()}  # (and warm-up)
            same = got["now"].num_points == got["then"].num_points
            t = interleaved({k: (lambda k=k, m=m: m.extract_sections(views[k][0], fam[k])) for k, m in sides.items()},
                            args.rounds)
            report(f"extraction, {n} planes{'' if same else ' (POINTS DIFFER)'}", t["now"], t["then"])
        planes = {k: m.ParallelPlanes.from_range([0, 0, 1], 0.25, 59.75, 0.5) for k, m in sides.items()}

        def per_view_updates(label: str, shown: dict, sections: dict | None = None) -> None:
            """Each view's update (given its sections when ``sections`` holds them), interleaved."""
            per_view = {k: [[] for _ in shown[k]] for k in sides}
            volume = {}

            def updates(k):
                model = sides[k].CrossSectionModel(planes[k])
                for i, v in enumerate(shown[k]):
                    t0 = time.perf_counter()
                    model.update(v, None if sections is None else sections[k][i])
                    per_view[k][i].append(time.perf_counter() - t0)
                volume[k] = model.volume

            interleaved({k: (lambda k=k: updates(k)) for k in sides}, args.rounds)
            for i in range(len(shown["now"])):
                report(f"{label}, view {i + 1}", per_view["now"][i][1:], per_view["then"][i][1:])
            print(f"  {label.split()[0]} volumes: now {volume['now']!r}, then {volume['then']!r}")

        per_view_updates("seed update", views)
        # the fusion alone (each side's sections made once): issue 21's pinhole views
        pin = {k: pinhole_views(m) for k, m in sides.items()}
        per_view_updates("pinhole fusion alone", pin,
                         {k: [m.extract_sections(v, planes[k]) for v in pin[k]] for k, m in sides.items()})
        if BUDDHA.is_file():
            scans = {k: importlib.import_module(m.__name__ + ".rangeimage.readers").read_conf(BUDDHA)
                     for k, m in sides.items()}
            fam = {k: m.parse_planes("y:0.010:0.240:0.002") for k, m in sides.items()}
            points = {}

            def buddha(k):
                model = sides[k].CrossSectionModel(fam[k])
                for v in scans[k]:
                    model.update(v)
                points[k] = sum(len(c.points) for j in range(len(fam[k])) for c in model[j])

            t = interleaved({k: (lambda k=k: buddha(k)) for k in sides}, max(5, args.rounds // 2))
            report("Buddha, 15 updates", t["now"][1:], t["then"][1:])
            print(f"  Buddha contour points: now {points['now']}, then {points['then']}")
            # each side's models after every view, made once; the completeness of a fresh copy
            # timed (a model keeps its gaps' depths until its pieces or maps change)
            states = {k: [] for k in sides}
            for k in sides:
                model = sides[k].CrossSectionModel(fam[k])
                for v in scans[k]:
                    model.update(v)
                    states[k].append(model.state())
            found = {}

            def completeness(k):
                spent = 0.0
                found[k] = []
                for st in states[k]:
                    model = sides[k].CrossSectionModel.from_state(fam[k], st)
                    t0 = time.perf_counter()
                    found[k].append(model.completeness)
                    spent += time.perf_counter() - t0
                return spent

            spent = {k: [] for k in sides}
            for r in range(max(5, args.rounds // 2)):
                for k in list(sides) if r % 2 else list(sides)[::-1]:
                    spent[k].append(completeness(k))
            report("Buddha, completeness after each", spent["now"][1:], spent["then"][1:])
            worst = max(abs(a - b) for a, b in zip(found["now"], found["then"]))
            print(f"  Buddha completeness: now {found['now'][-1]!r}, then {found['then'][-1]!r}; "
                  f"largest difference over the views {worst:.1e}")
            # what `crossview add` does per scan: the update, the completeness and the write
            # (each scan on a device of its own, as a file read afresh gives it)
            stores = {k: importlib.import_module(m.__name__ + ".database").ModelDatabase for k, m in sides.items()}
            grid = {k: m.GridDevice for k, m in sides.items()}
            adds = {k: [] for k in sides}

            def add_all(k, where):
                path = Path(where) / f"{k}.db"
                path.unlink(missing_ok=True)
                fresh = [type(v)(v.ranges, grid[k](v.device.directions()), v.pose, v.units, v.name, v.noise,
                                 v.max_range) for v in scans[k]]
                with stores[k].create(path, fam[k]) as db:
                    t0 = time.perf_counter()
                    for v in fresh:
                        db.add(v)
                    adds[k].append(time.perf_counter() - t0)
                    return db.info()

            infos = {}
            for r in range(max(5, args.rounds // 2)):
                for k in list(sides) if r % 2 else list(sides)[::-1]:
                    infos[k] = add_all(k, tmp)
            report("Buddha, 15 adds to a model file", adds["now"][1:], adds["then"][1:])
            print(f"  Buddha database: now {infos['now']['completeness']!r}, then {infos['then']['completeness']!r}")


if __name__ == "__main__":
    main()
