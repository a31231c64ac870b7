"""``crossview machine``: z-level toolpaths and G-code for a 3-axis mill from a model."""

from __future__ import annotations

from . import command_parser, say

EXAMPLE = """example:
  crossview machine seed.db --tool ball:6 --step-down 0.5 --stepover 0.4 --allowance 0.3 -o seed.ngc
      writes seed.ngc (RS-274: LinuxCNC, grbl) and seed.png (the paths from above and aside)"""


def register(sub) -> None:
    p = command_parser(sub, "machine", "toolpaths and G-code for a 3-axis mill from a model",
                       "Rough the stock around the part level by level (contour-parallel clearing, ramped entries, "
                       "at most one stepover of engagement), then finish with waterlines at the model's planes, "
                       "the tool's shape offset so that it touches the surface; write RS-274 G-code, a picture "
                       "of the paths and a summary. A model with gaps is refused (exit 3) unless --allow-gaps.", EXAMPLE)
    p.add_argument("model", metavar="MODEL", help="a complete model database")
    p.add_argument("--tool", required=True, metavar="KIND:D[:R]", help="flat:6, ball:6 or bull:6:1 (mm)")
    p.add_argument("--stock", default="auto", metavar="auto|box:X,Y,Z",
                   help="the raw block: auto (the part's box, 2 mm around, 1 mm on top) or its size, centred")
    p.add_argument("--step-down", type=float, default=0.5, metavar="DZ", help="roughing depth per level")
    p.add_argument("--stepover", type=float, default=0.4, metavar="F", help="roughing stepover, of the diameter")
    p.add_argument("--allowance", type=float, default=0.3, metavar="A", help="left by roughing for the finish")
    p.add_argument("--no-finish", action="store_true", help="roughing only")
    p.add_argument("--cavity", action="store_true", help="cut the part's shape as a pocket into the block")
    p.add_argument("--flip", action="store_true", help="the second setup: the part upside down")
    p.add_argument("--up", default="+z", choices=["+x", "-x", "+y", "-y", "+z", "-z"],
                   help="the model's axis that faces the spindle (default +z)")
    p.add_argument("--scale", type=float, default=1.0, metavar="F",
                   help="machine the part F times the model's size (the model's units converted to mm first)")
    p.add_argument("--conventional", action="store_true",
                   help="conventional milling (every ring reversed; climb milling with M3 by default)")
    p.add_argument("--allow-gaps", action="store_true",
                   help="machine a model with gaps, keeping what no view saw empty on its open planes as stock")
    p.add_argument("-o", "--output", metavar="PART.ngc", required=True)
    p.set_defaults(run=run)


def run(args) -> int:
    from pathlib import Path

    from .._files import check_output
    from ..database import ModelDatabase
    from ..display import save_png
    from ..machining import parse_tool, toolpaths, write_gcode
    from ..machining.picture import path_picture

    out = Path(args.output)
    check_output(out, [args.model])
    check_output(out.with_suffix(".png"), [args.model])
    tool = parse_tool(args.tool)
    with ModelDatabase.open(args.model, readonly=True) as db:
        model = db.model()
    tp = toolpaths(model, tool, stock=args.stock, step_down=args.step_down, stepover=args.stepover,
                   allowance=args.allowance, finish=not args.no_finish, cavity=args.cavity, flip=args.flip,
                   up=args.up, scale=args.scale, allow_gaps=args.allow_gaps,
                   climb=not args.conventional)
    write_gcode(tp, out, name=Path(args.model).name)
    save_png(path_picture(tp), out.with_suffix(".png"))
    s = tp.summary
    under = (f"; material under overhangs on {len(tp.undercuts)} levels (from {tp.undercuts[0][0]:.3g} to "
             f"{tp.undercuts[-1][0]:.3g}): --flip for the second setup" if tp.undercuts else "")
    left = (f"; unseen material kept as stock on {len(tp.unseen)} open planes "
            f"({', '.join(str(u['plane']) for u in tp.unseen[:10])}{' ...' if len(tp.unseen) > 10 else ''})"
            if tp.unseen else "")
    say(args, {"format": "crossview-machine", "version": 1, "program": str(out), **{k: v for k, v in s.items()},
               "undercuts": [{"z": z, "area": a} for z, a in tp.undercuts], "unseen": tp.unseen},
        f"{out}: {s['moves']} moves, cut {s['cut_length'] / 1000:.2f} m, rapid {s['rapid_length'] / 1000:.2f} m, "
        f"about {s['minutes']:.0f} min at {s['feeds']['cut']:g} mm/min; removes {s['material_removed']:.4g} "
        f"mm^3 of {s['stock_volume']:.4g}{under}{left}")
    return 0
