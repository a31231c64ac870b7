"""``crossview campaign tunnel``: a synthetic survey campaign; ``crossview profiles``: a
tunnel model's profiles against the design."""

from __future__ import annotations

from . import command_parser, say

EXAMPLE = """example:
  crossview campaign tunnel --length 500 --radius 5 --curve-radius 800 --stations 100 --rows 1024 --cols 4096 -o tunnel/
  crossview model tunnel/scan-*.npz --planes tunnel/planes.toml -o tunnel.db --workers 2
  crossview profiles tunnel.db --campaign tunnel/ -o tunnel-profiles.json"""


def register(sub) -> None:
    p = command_parser(sub, "campaign", "a synthetic scan campaign (a curved tunnel)",
                       "Write a scanned tunnel: a curved alignment, a horseshoe or circular design profile, the "
                       "built lining (overbreak on the arch, a few deformed rings at known stations), and a "
                       "spherical scanner on a tripod every LENGTH / STATIONS metres turning a full circle; one "
                       "range-image file per scanner, the alignment, the design profile, a guide-planes TOML "
                       "(a profile every metre) and campaign.json (what was built). Seeded: the same options "
                       "write the same files. Units: metres.", EXAMPLE)
    p.add_argument("kind", choices=["tunnel"])
    p.add_argument("--length", type=float, default=500.0, metavar="M", help="along the alignment (default 500)")
    p.add_argument("--radius", type=float, default=5.0, metavar="M", help="the profile's arch radius (default 5)")
    p.add_argument("--curve-radius", type=float, default=800.0, metavar="M",
                   help="the alignment's radius of curvature (default 800)")
    p.add_argument("--profile", choices=["horseshoe", "circular"], default="horseshoe")
    p.add_argument("--stations", type=int, default=100, metavar="N", help="scanner stations (default 100)")
    p.add_argument("--rows", type=int, default=512, metavar="R", help="each scan's rows (elevation)")
    p.add_argument("--cols", type=int, default=2048, metavar="C", help="each scan's columns (a full turn)")
    p.add_argument("--deformed", type=int, default=3, metavar="K", help="deformed rings (default 3)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("-o", "--output", metavar="DIR", required=True)
    p.set_defaults(run=run_campaign)

    q = command_parser(sub, "profiles", "a tunnel model's profiles against its design",
                       "Per profile station: the measured profile's area, overbreak and underbreak areas and "
                       "largest deviations against the campaign's design profile, as JSON, and a picture along "
                       "the alignment (the largest overbreak up, underbreak down).", EXAMPLE)
    q.add_argument("model", metavar="MODEL", help="a model database on the campaign's planes")
    q.add_argument("--campaign", required=True, metavar="DIR", help="the campaign folder (its design profile)")
    q.add_argument("-o", "--output", metavar="REPORT.json", required=True,
                   help="the report; the picture beside it (.png)")
    q.set_defaults(run=run_profiles)


def run_campaign(args) -> int:
    from ..campaign import TunnelDesign, write_tunnel_campaign

    design = TunnelDesign(args.length, args.radius, args.curve_radius, args.profile)
    info = write_tunnel_campaign(args.output, design, args.stations, args.rows, args.cols, seed=args.seed,
                                 deformed=args.deformed)
    at = ", ".join(f"{r['station']:g}" for r in info["deformed_rings"])
    say(args, info, f"{args.output}: {len(info['scanners'])} scans of {args.rows} x {args.cols}, "
                    f"{len(info['deformed_rings'])} deformed rings at stations {at} m")
    return 0


def run_profiles(args) -> int:
    import json
    from pathlib import Path

    import numpy as np

    from .._files import Outputs, atomic_write, check_output
    from ..campaign.profiles import campaign_design, tunnel_profiles
    from ..database import ModelDatabase
    from ..display import deviation_picture, save_png

    out = Path(args.output)
    check_output(out, [args.model])
    check_output(out.with_suffix(".png"), [args.model])
    design, info = campaign_design(args.campaign)
    with ModelDatabase.open(args.model, readonly=True) as db:
        model = db.model()
    pr = info.get("profiles", {"start": 1.0, "step": 1.0})
    stations = pr["start"] + pr["step"] * np.arange(len(model))
    report = tunnel_profiles(model, design, stations)
    rows = report["stations"]
    text = json.dumps(report, indent=2)
    nan = float("nan")
    picture = deviation_picture([r["station"] for r in rows],
                                [nan if r["max_overbreak"] is None else r["max_overbreak"] for r in rows],
                                [nan if r["max_underbreak"] is None else r["max_underbreak"] for r in rows],
                                title=f"{Path(args.model).name}: largest overbreak (up) and underbreak (down)",
                                unit=model.units or "m")
    with Outputs() as written:  # (the report and its picture both, or neither)
        written.write(out, lambda p: atomic_write(p, lambda fh: fh.write(text.encode())))
        written.write(out.with_suffix(".png"), lambda p: save_png(picture, p))
    closed = [r for r in rows if r["closed"]]
    worst = max(closed, key=lambda r: r["max_underbreak"]) if closed else None
    say(args, report, f"{out}: {len(closed)}/{len(rows)} stations with a closed profile"
        + (f"; largest underbreak {1000 * worst['max_underbreak']:.0f} mm at station {worst['station']:g}"
           if worst else ""))
    return 0
