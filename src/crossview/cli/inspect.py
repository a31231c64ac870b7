"""``crossview inspect``: a model against its design, registered without user input."""

from __future__ import annotations

from . import command_parser, say

EXAMPLE = """example:
  crossview inspect part.db --cad part.stl --tolerance 0.1 -o part-report
      writes part-report/report.json, report.html, deviation.png and points.csv; exit 0
      whether or not the part passes (the verdict is in the report and the last line)"""


def register(sub) -> None:
    p = command_parser(sub, "inspect", "compare a model with its design (CAD) model",
                       "Register the design to the model's contours (any rotation and position; a uniform scale "
                       "between 0.5x and 2x unless --scale fixed), then report each point's signed deviation "
                       "(positive: material outside the design), each plane's areas, perimeters and features "
                       "beside the design's, and pass or fail against the tolerance. Gaps are unseen, not "
                       "deviations.", EXAMPLE)
    p.add_argument("model", metavar="MODEL", help="a model database (crossview new / add / model)")
    p.add_argument("--cad", metavar="PART", required=True,
                   help="the design: a closed mesh (STL, OBJ, PLY, OFF, glTF, GLB) or a scene file (.toml)")
    p.add_argument("--scale", choices=("free", "fixed"), default="free",
                   help="free: estimate a uniform scale (default); fixed: the part is the design's size")
    p.add_argument("--tolerance", type=float, default=0.1, metavar="T",
                   help="out of tolerance beyond +-T model units (default 0.1)")
    p.add_argument("--planes-from", choices=("model", "cad"), default="model",
                   help="compare on the model's planes (default) or on planes of the design's z axis")
    p.add_argument("-o", "--output", metavar="REPORT_DIR", required=True)
    p.set_defaults(run=run)


def run(args) -> int:
    from ..database import ModelDatabase
    from ..inspection import inspect, write_report

    with ModelDatabase.open(args.model, readonly=True) as db:
        model = db.model()
    ins = inspect(model, args.cad, scale=args.scale, tolerance=args.tolerance, planes_from=args.planes_from)
    doc = write_report(ins, args.output)
    s, T = doc["summary"], doc["transform"]
    u = doc["units"]
    text = (f"{'PASS' if s['pass'] else 'FAIL'}: {s['points']} points, {s['out_of_tolerance']} out of tolerance "
            f"+-{args.tolerance:g} {u} (max {s['max_deviation']:.4g}, RMS {s['rms_deviation']:.4g}); "
            f"{len(s['planes_failing'])} of {s['planes']} planes failing, {len(s['planes_partly_unseen'])} partly "
            f"unseen; scale {T['scale']:.6f}, RMS residual {T['rms']:.4g} {u} -> {args.output}/")
    say(args, {"format": "crossview-inspect", "version": 1, "report": f"{args.output}/report.json",
               "pass": s["pass"], "summary": s, "transform": {k: T[k] for k in ("scale", "translation", "rotation")}},
        text)
    return 0
