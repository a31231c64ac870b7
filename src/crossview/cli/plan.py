"""``crossview plan``: the next views for a model, ranked by the gap length each should close."""

from __future__ import annotations

from . import command_parser, say

EXAMPLE = """example:
  crossview plan seed.db --candidates ring.toml -n 3
      ring.toml:  kind = "sphere"   centre = [0, 0, 30]   radius = 300   count = 200
                  elevation = [0, 90]   [sensor] type = "spherical" rows = 512 cols = 512
                  alpha = [-12, 12] beta = [-14, 14]"""


def register(sub) -> None:
    p = command_parser(sub, "plan", "rank candidate next views by what each would close",
                       "Score each candidate sensor position by the unseen contour it is expected to close, from "
                       "the model alone (its gaps, its measured surface), and print the best first; with -n N, a "
                       "plan of N views, each counting only what the ones before leave unseen.", EXAMPLE)
    p.add_argument("model", metavar="MODEL")
    p.add_argument("--candidates", metavar="FILE.toml", required=True,
                   help="kind (sphere, ring, list), centre, radius, count, elevation, and a [sensor] template")
    p.add_argument("-n", type=int, default=5, metavar="N", help="views to list (default 5)")
    p.set_defaults(run=run)
    register_auto(sub)


def run(args) -> int:
    from ..database import ModelDatabase
    from ..planning import candidates_from_file, plan_views

    cands, options = candidates_from_file(args.candidates)
    with ModelDatabase.open(args.model, readonly=True) as db:
        model = db.model()
    plan = plan_views(model, cands, n=args.n, **options)
    units = model.units or ""
    rows = [{"rank": p.rank, "name": p.sensor.name, "position": p.sensor.pose.translation.tolist(),
             "boresight": p.sensor.pose.rotation[:, 2].tolist(), "gain": p.gain, "gaps": p.gaps} for p in plan]
    lines = [f"{r['rank'] + 1:3d}. {r['name']:14s} at {[round(x, 2) for x in r['position']]}: expected to close "
             f"{r['gain']:.4g} {units} of gap ({r['gaps']} of {len(model.gaps())} gaps seen)" for r in rows]
    say(args, {"format": "crossview-plan", "version": 1, "model": str(args.model), "units": units,
               "candidates": len(cands), "gaps": len(model.gaps()), "views": rows}, "\n".join(lines))
    return 0


AUTO_EXAMPLE = """example:
  crossview auto examples/seed.toml --planes z:0.25:59.75:0.5 --max-views 6 -o seed-auto.db
      scans from the scene's first sensor, then from the best planned position each time,
      until the model is complete; writes seed-auto.db, seed-auto-completeness.json and .png"""


def register_auto(sub) -> None:
    from . import add_planes_options

    p = command_parser(sub, "auto", "model a simulated scene, each next view planned",
                       "The on-line loop in simulation: scan from the scene's first sensor, fuse, plan the next "
                       "view among positions on the sphere around its aim point (its own distance), and repeat "
                       "until the model is complete, --max-views are taken, or no position would close more.",
                       AUTO_EXAMPLE)
    p.add_argument("scene", metavar="SCENE.toml")
    add_planes_options(p)
    p.add_argument("--max-views", type=int, required=True, metavar="N")
    p.add_argument("--candidates", type=int, default=200, metavar="COUNT",
                   help="positions over the whole sphere (default 200)")
    p.add_argument("--elevation", default="-90:90", metavar="LOW:HIGH",
                   help="band of the sphere the candidates keep, degrees (default -90:90; 0:90 the upper half)")
    p.add_argument("--floor", type=float, metavar="Z", help="no candidate below this height")
    p.add_argument("-o", "--output", metavar="MODEL", required=True)
    p.set_defaults(run=run_auto)


def run_auto(args) -> int:
    import json

    import numpy as np
    import sys
    from pathlib import Path

    from .._files import check_output
    from ..database import ModelDatabase
    from ..display import save_png
    from ..display.curve import completeness_picture
    from ..errors import InputError
    from ..planning import auto_model
    from ..scene import load_scene
    from . import planes_of

    try:
        elevation = tuple(float(x) for x in args.elevation.split(":"))
        if len(elevation) != 2:
            raise ValueError
    except ValueError:
        raise InputError(f"--elevation: expected LOW:HIGH in degrees, got {args.elevation!r}") from None
    out = Path(args.output)
    side = [out.with_name(f"{out.stem}-completeness{ext}") for ext in (".json", ".png")]
    for p in side:
        check_output(p, [args.scene])
    planes = planes_of(args)
    scene = load_scene(args.scene)
    steps = []
    with ModelDatabase.create(out, planes) as db:
        def add(view):
            db.add(view)
            return db.model()

        def progress(step):
            if not (args.quiet or args.json):
                exp = "" if step.expected is None else f", expected to close {step.expected:.4g}"
                print(f"{step.sensor.name} at {np.round(step.sensor.pose.translation, 1).tolist()}{exp}: completeness "
                      f"{100 * step.completeness:.2f}%, {step.closed_planes}/{len(planes)} planes closed",
                      file=sys.stderr)

        steps = auto_model(scene, add, args.max_views, args.candidates, elevation, args.floor, progress)
    record = {"format": "crossview-auto", "version": 1, "scene": str(args.scene), "model": str(out),
              "views": [{"view": s.sensor.name, "position": s.sensor.pose.translation.tolist(),
                         "expected": s.expected, "completeness": s.completeness, "closed_planes": s.closed_planes}
                        for s in steps], "complete": bool(steps and steps[-1].closed_planes == len(planes))}
    from .._files import atomic_write

    text = json.dumps(record, indent=1).encode()
    atomic_write(side[0], lambda fh: fh.write(text))
    save_png(completeness_picture([s.completeness for s in steps], title=f"{out.name}: completeness per view"),
             side[1])
    last = steps[-1]
    say(args, record, f"{out}: {len(steps)} views, completeness {100 * last.completeness:.2f}%, "
                      f"{last.closed_planes}/{len(planes)} planes closed")
    return 0
