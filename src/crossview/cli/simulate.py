"""``crossview simulate``: range images (and pictures) of a scene file."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import FileFormatError
from . import command_parser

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
                   help="also write intensity (plain and equalized) and floating-horizon pictures")
    p.add_argument("--ply", action="store_true", help="also write each view as a PLY range grid")
    p.add_argument("--png16", action="store_true", help="also write each view's ranges as a 16-bit PNG")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    p.set_defaults(run=run)


def prepare_output_dir(path) -> Path:
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise FileFormatError(f"{out}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FileFormatError(f"{out}: cannot create folder ({exc.strerror})") from None
    return out


def run(args) -> int:
    from tqdm import tqdm

    from ..display import floating_horizon, intensity_image, save_png
    from ..scene import load_scene

    t0 = time.perf_counter()
    scene = load_scene(args.scene)
    if not scene.sensors:
        raise FileFormatError(f"{args.scene}: the scene has no [[sensor]] to simulate")
    out = prepare_output_dir(args.output)
    bar = tqdm(scene.sensors, desc="simulate", unit="view", disable=args.quiet, file=sys.stderr)
    for sensor in bar:
        bar.set_postfix_str(sensor.name)
        view = scene.scan_sensor(sensor)
        view.save(out / f"{sensor.name}.npz")
        if args.ply:
            view.to_ply(out / f"{sensor.name}.ply")
        if args.png16:
            view.to_png(out / f"{sensor.name}-range16.png")
        if args.figures:
            save_png(intensity_image(view.ranges), out / f"{sensor.name}-intensity.png")
            save_png(intensity_image(view.ranges, equalize=True), out / f"{sensor.name}-intensity-eq.png")
            save_png(floating_horizon(view.ranges), out / f"{sensor.name}-horizon.png")
    if not args.quiet:
        print(f"{len(scene.sensors)} views of {args.scene} written to {out}/ in {time.perf_counter() - t0:.2f} s")
    return 0
