"""``crossview fuse``: the on-line modeling job, view by view, with pictures, mesh and report."""

from __future__ import annotations

import json
import sys
import time

EXAMPLE = """example:
  crossview fuse examples/seed.toml --planes z:0.25:59.75:0.5 -o out
      simulates the seed example's three views and fuses them view by view; writes
      out/view1-intensity.png, out/model-after-view1.png, ..., out/model.stl and out/report.json"""

from ..export.meshes import MESH_TYPES
from . import add_planes_options, command_parser, planes_of, quiet_bar, say


def register(sub) -> None:
    p = command_parser(
        sub, "fuse",
        "build a cross-section model view by view (pictures, mesh, report)",
        "Fuse range images into a cross-section model on-line: after each view, write its "
        "intensity picture and a picture of the partial model (curves, gaps in red); at the end, "
        "the mesh and a report. A scene file (.toml) is simulated first.",
        EXAMPLE,
    )
    p.add_argument("inputs", nargs="+", metavar="SCENE_OR_VIEW",
                   help="a scene file (.toml, simulated), range-image files (.npz), PLY range grids or .conf files")
    add_planes_options(p)
    p.add_argument("-o", "--output", metavar="DIR", required=True, help="output folder (created if missing)")
    p.add_argument("--mesh", metavar="EXT", default=".stl", choices=list(MESH_TYPES),
                   help=f"mesh file type: {', '.join(MESH_TYPES)} (default .stl)")
    p.add_argument("--open", action="store_true",
                   help="when the model stays incomplete, write its seen surface as the mesh (not watertight)")
    p.add_argument("--no-figures", action="store_true", help="skip the pictures")
    p.set_defaults(run=run)


def run(args) -> int:
    from .._files import Outputs

    with Outputs() as written:  # a failure half way leaves none of the new files
        return _run(args, written)


def _run(args, written) -> int:
    from ..display import intensity_figure, model_picture, save_png
    from ..model import CrossSectionModel
    from ..model.report import fuse_report, view_record
    from ..scene import load_views, volume_between
    from .._files import atomic_write as _atomic_write
    from ..export import write_mesh

    planes = planes_of(args)
    out = written.folder(args.output)
    t0 = time.perf_counter()
    views, scene = load_views(args.inputs)
    t_load = time.perf_counter() - t0
    model = CrossSectionModel(planes)
    frame = None
    if scene is not None:
        lo, hi = scene.solid.bounds
        frame = [lo, hi]
    from .._files import check_output, unique_names

    stems = unique_names([v.name for v in views])
    inputs = list(args.inputs)
    for path in ([out / "report.json", out / f"model{args.mesh}"]
                 + [out / f"{n}" for stem in stems for n in (f"{stem}-intensity.png", f"model-after-{stem}.png")]):
        check_output(path, inputs)  # no output over an input, before anything is written
    from tqdm import tqdm

    per_view = []
    bar = tqdm(list(zip(views, stems)), desc="fuse", unit="view", disable=quiet_bar(args), file=sys.stderr)
    for view, stem in bar:
        bar.set_postfix_str(view.name)
        s = model.update(view)
        line = (f"{view.name}: {s.seconds_extract * 1e3:.0f} ms extract + {s.seconds_fuse * 1e3:.0f} ms fuse, "
                f"{s.points_added} curve points, {s.gaps_closed} gaps closed, "
                f"completeness {100 * s.completeness:.1f}%, {model.closed_planes}/{len(model)} planes closed"
                + (" (already in the model: skipped)" if s.skipped else ""))
        if not (args.quiet or args.json):
            bar.write(line, file=sys.stderr)
        per_view.append(view_record(view.name, s, model))
        if not args.no_figures:
            pictures = ((f"{stem}-intensity.png", intensity_figure(view)),
                        (f"model-after-{stem}.png", model_picture(model, bounds=frame, title=f"after {view.name}")))
            for name, pic in pictures:
                written.write(out / name, lambda path, pic=pic: save_png(pic, path))
    mesh = mesh_s = path = None
    if model.complete or args.open:
        from ..errors import GeometryError

        t1 = time.perf_counter()
        try:
            mesh = model.to_mesh(open=not model.complete)
        except GeometryError as exc:  # (the model and the pictures are still worth writing)
            print(f"crossview fuse: warning: no mesh written: {exc}", file=sys.stderr)
        else:
            path = out / f"model{args.mesh}"
            written.write(path, lambda p: write_mesh(model, p, open=not model.complete))
            mesh_s = time.perf_counter() - t1
    # the model knows nothing beyond its first and last planes: compare with the solid between them
    exact = volume_between(scene, planes) if scene is not None else None
    report = fuse_report(model, per_view, t_load, mesh, path, mesh_s, exact)
    text = json.dumps(report, indent=2)
    written.write(out / "report.json", lambda p: _atomic_write(p, lambda fh: fh.write(text.encode())))
    summary = (f"{len(views)} views, {model.closed_planes}/{len(model)} planes closed, completeness "
               f"{100 * model.completeness:.2f}%")
    if model.volume is not None:
        summary += f", volume {model.volume:.1f} {model.units}^3"
        if "exact_volume" in report:
            summary += f" (exact {report['exact_volume']:.1f}, {100 * report['volume_error']:+.3f}%)"
    say(args, report, summary + f" -> {out}/")
    return 0

