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
