"""``crossview simulate``: range images (and pictures) of a scene file."""

from __future__ import annotations

import sys
import time

from ..errors import FileFormatError
from . import command_parser, quiet_bar, say

EXAMPLE = """example:
  crossview simulate examples/seed.toml -o out --figures
      writes out/view1.npz ... and, per view, out/view1-intensity.png,
      out/view1-intensity-eq.png and out/view1-horizon.png"""


def register(sub) -> None:
    p = command_parser(
        sub, "simulate",
        "simulate the range images of a scene file",
        "Cast every sensor of a scene file against its solids (the r-buffer) and write one "
        "crossview range-image file (.npz) per sensor.",
        EXAMPLE,
    )
    p.add_argument("scene", metavar="SCENE.toml", help="scene file (see docs/scene-files.md)")
    p.add_argument("-o", "--output", metavar="DIR", required=True, help="output folder (created if missing)")
    p.add_argument("--figures", action="store_true",
                   help="also write intensity (plain and equalized) and floating-horizon pictures, and for a "
                        "triangulation sensor its camera's frames at the middle mirror step (NAME-stripe.png)")
    p.add_argument("--ply", action="store_true", help="also write each view as a PLY range grid")
    p.add_argument("--png16", action="store_true", help="also write each view's ranges as a 16-bit PNG")
    p.set_defaults(run=run)


def run(args) -> int:
    import numpy as np
    from tqdm import tqdm

    from .._files import Outputs, check_output, unique_names
    from ..display import floating_horizon, intensity_figure, save_png
    from ..scene import load_scene
    from ..sensors import TriangulationDevice

    t0 = time.perf_counter()
    scene = load_scene(args.scene)
    if not scene.sensors:
        raise FileFormatError(f"{args.scene}: the scene has no [[sensor]] to simulate")
    with Outputs() as written:
        out = written.folder(args.output)
        # file names from the sensors' names, made safe (no folder of their own, nothing outside
        # the output folder) and distinct; every output checked against the scene file first
        stems = unique_names([s.name for s in scene.sensors])
        for stem in stems:
            names = [f"{stem}.npz"] + ([f"{stem}.ply"] if args.ply else []) + ([f"{stem}-range16.png"] if args.png16 else [])
            if args.figures:
                names += [f"{stem}-intensity.png", f"{stem}-intensity-eq.png", f"{stem}-horizon.png"]
                names += [f"{stem}-stripe.png"] if _is_triangulation(scene, stem, stems) else []
            for n in names:
                check_output(out / n, [args.scene])
        blind = []
        bar = tqdm(list(zip(scene.sensors, stems)), desc="simulate", unit="view",
                   disable=quiet_bar(args), file=sys.stderr)
        for sensor, stem in bar:
            bar.set_postfix_str(sensor.name)
            view = scene.scan_sensor(sensor)
            if not np.isfinite(view.ranges).any():
                blind.append(sensor.name)
                print(f"crossview simulate: warning: sensor {sensor.name!r} sees nothing (every beam misses the "
                      f"scene or starts inside a solid)", file=sys.stderr)
            written.write(out / f"{stem}.npz", view.save)
            if args.ply:
                written.write(out / f"{stem}.ply", view.to_ply)
            if args.png16:
                written.write(out / f"{stem}-range16.png", view.to_png)
            if args.figures:
                for name, picture in ((f"{stem}-intensity.png", intensity_figure(view)),
                                      (f"{stem}-intensity-eq.png", intensity_figure(
                                          view, equalize=True, title=f"{view.name}: histogram-equalized")),
                                      (f"{stem}-horizon.png", floating_horizon(view.ranges))):
                    written.write(out / name, lambda path, picture=picture: save_png(picture, path))
                if isinstance(sensor.device, TriangulationDevice):
                    frames = np.hstack(scene.stripe_frames(sensor, sensor.device.steps // 2))
                    written.write(out / f"{stem}-stripe.png", lambda path, picture=frames: save_png(picture, path))
    renamed = [(s.name, stem) for s, stem in zip(scene.sensors, stems) if s.name != stem]
    for name, stem in renamed:
        print(f"crossview simulate: sensor {name!r} written as {stem}.npz", file=sys.stderr)
    note = f" ({len(blind)} seeing nothing: {', '.join(blind)})" if blind else ""
    seconds = time.perf_counter() - t0
    say(args, {"format": "crossview-simulate", "version": 1, "scene": str(args.scene), "folder": str(out),
               "views": [{"sensor": s.name, "file": str(out / f"{stem}.npz"), "sees_nothing": s.name in blind}
                         for s, stem in zip(scene.sensors, stems)], "seconds": round(seconds, 3)},
        f"{len(scene.sensors)} views of {args.scene} written to {out}/ in {seconds:.2f} s{note}")
    return 0


def _is_triangulation(scene, stem, stems) -> bool:
    return scene.sensors[stems.index(stem)].device.type == "triangulation"
