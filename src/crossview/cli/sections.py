"""``crossview sections``: curve sections of one range image, written as JSON."""

from __future__ import annotations

import json
import time
from pathlib import Path

from . import add_planes_options, command_parser, planes_of, say

EXAMPLE = """example:
  crossview simulate examples/seed.toml -o out
  crossview sections out/view1.npz --planes z:0.25:59.75:0.5 -o view1-sections.json"""


def register(sub) -> None:
    p = command_parser(
        sub, "sections",
        "extract the curve sections of a range image on a plane family",
        "Find where the object's surface in one range image meets each plane of a family, in the "
        "device frame, and write the curves (modeling frame) as JSON.",
        EXAMPLE,
    )
    p.add_argument("view", metavar="VIEW", help="crossview range-image file (.npz)")
    add_planes_options(p)
    p.add_argument("-o", "--output", metavar="FILE", required=True, help="output JSON file")
    p.add_argument("--max-incidence", type=float, default=None, metavar="DEG",
                   help="steepest surface joined between neighbouring pixels (default: the device's, "
                        "85 for sensor models, 75 for measured grids)")
    p.add_argument("--median", type=int, default=1, metavar="N", help="median-filter ranges over N x N first")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..rangeimage import load_view
    from .._files import atomic_write as _atomic_write
    from ..sections import extract_sections, median_ranges

    from .._files import check_output

    from ..errors import InputError
    from ..limits import MAX_MEDIAN

    check_output(args.output, [args.view])
    if not (1 <= args.median <= MAX_MEDIAN and args.median % 2 == 1):
        raise InputError(f"--median: the window must be an odd number of pixels from 1 to {MAX_MEDIAN}, got {args.median}")
    planes = planes_of(args)
    view = load_view(args.view)
    if args.median > 1:
        view = median_ranges(view, args.median)
    t0 = time.perf_counter()
    sections = extract_sections(view, planes, max_incidence=args.max_incidence)
    dt = time.perf_counter() - t0
    text = json.dumps(sections.to_dict())
    _atomic_write(Path(args.output), lambda fh: fh.write(text.encode()))
    curves = sections.curves
    closed = sum(c.closed for c in curves)
    say(args, {"format": "crossview-sections-run", "version": 1, "view": str(args.view), "output": str(args.output),
               "planes": len(planes), "curves": len(curves), "closed_curves": closed, "points": sections.num_points,
               "seconds": round(dt, 4)},
        f"{args.view}: {len(planes)} planes, {len(curves)} curves ({closed} closed), "
        f"{sections.num_points} points in {dt * 1e3:.1f} ms -> {args.output}")
    return 0
