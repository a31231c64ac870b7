"""The viewer's frame time: the seed on 120 and 1,000 planes, the bunny's 141 (where present).

Each model is put in a database, served by ``crossview view``'s server and drawn in headless
Chromium (Debian's package; software WebGL, SwiftShader, so a desktop GPU is faster still);
the page's own ``window.crossview.render()`` times one frame drawn to the end (an orbit step
redraws the same scene), 60 times after a warm-up, at full detail (the view at rest) and with
the lighter copy the page draws while the view moves (at most about 20,000 segments).
Reported: medians (and the 90th percentile at rest) in ms, the model's segments, and the
time from the request to the page ready.

    python3 bench/bench_viewer.py
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import crossview as cv
from crossview.database import ModelDatabase
from crossview.viewer import ViewerServer

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from test_viewer import browser, wait  # noqa: E402  (the tests' own Chromium set-up)

BUNNY = ROOT.parent / "shared" / "data" / "stanford-bunny" / "bun.conf"


def frame_times(path: Path) -> tuple:
    server = ViewerServer(path, port=0).start()
    d = browser()
    try:
        t0 = time.perf_counter()
        d.get(server.url)
        wait(d, "return document.body.dataset.ready", timeout=120)
        ready = time.perf_counter() - t0
        d.execute_script("for (let i = 0; i < 10; i++) window.crossview.render()")
        t = [d.execute_script("return window.crossview.render()") for _ in range(60)]
        d.execute_script("window.crossview.detail(false)")
        moving = [d.execute_script("return window.crossview.render()") for _ in range(60)]
        segs = d.execute_script("const g = window.crossview.data(); let n = 0;"
                                "for (const p of g.planes) for (const c of p.curves) n += c.uv.length / 2; return n")
    finally:
        d.quit()
        server.close()
    return float(np.median(t)), float(np.percentile(t, 90)), float(np.median(moving)), int(segs), ready


def main():
    scene = cv.load_scene(ROOT / "examples" / "seed.toml")
    views = scene.scan()
    cases = [("seed, 120 planes", "z:0.25:59.75:0.5", views), ("seed, 1000 planes", "z:0.03:59.97:0.06", views)]
    if BUNNY.is_file():
        from crossview.rangeimage.readers import read_conf

        cases.append(("bunny, 141 planes", "y:0.040:0.180:0.001", read_conf(BUNNY)))
    print("frame time of the viewer in headless Chromium (software WebGL), 60 frames")
    with tempfile.TemporaryDirectory() as tmp:
        for label, spec, vs in cases:
            path = Path(tmp) / (label.split(",")[0] + spec.replace(":", "_") + ".db")
            with ModelDatabase.create(path, cv.parse_planes(spec)) as db:
                for v in vs:
                    db.add(v)
            med, p90, moving, segs, ready = frame_times(path)
            print(f"  {label:18s} {segs:7d} segments: still {med:6.1f} ms median ({p90:6.1f} p90), "
                  f"moving {moving:6.1f} ms; page ready in {ready:4.1f} s")


if __name__ == "__main__":
    main()
