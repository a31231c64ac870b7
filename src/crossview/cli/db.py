"""Model-database commands: new, add, info, gaps, history, export, show, model."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

from . import EXIT_INCOMPLETE, EXIT_USER, add_planes_options, command_parser, planes_of, quiet_bar, say

def _parser(sub, name, help, description, example):
    return command_parser(sub, name, help, description, "example:\n  " + example)


def register(sub) -> None:
    p = _parser(sub, "new", "create an empty model database", "Create a model database (SQLite) for a plane family.",
                "crossview new seed.db --planes z:0.25:59.75:0.5")
    p.add_argument("model", metavar="MODEL", help="new database file")
    add_planes_options(p)
    p.add_argument("--reference", action="store_true",
                   help="keep views by path and hash instead of storing their ranges in the database")
    p.set_defaults(run=run_new)

    p = _parser(sub, "add", "add views to a model, in order", "Fuse range-image files into a model, one transaction "
                "per view; a view already in the model is skipped.", "crossview add seed.db out/view1.npz out/view2.npz")
    p.add_argument("model", metavar="MODEL")
    p.add_argument("views", nargs="+", metavar="VIEW", help="range-image files (.npz), PLY range grids, .conf files")
    p.set_defaults(run=run_add)

    p = _parser(sub, "info", "summary of a model", "Print a model's views, planes, curves, gaps, completeness, "
                "volume and size.", "crossview info seed.db --json")
    p.add_argument("model", metavar="MODEL")
    p.set_defaults(run=run_info)

    p = _parser(sub, "gaps", "list a model's gaps", "List every gap: plane, end points, length (the chord), "
                "end reasons, and the contour it may hide (what completeness counts).",
                "crossview gaps seed.db --json")
    p.add_argument("model", metavar="MODEL")
    p.set_defaults(run=run_gaps)

    p = _parser(sub, "history", "list (or restore) the model after each view",
                "List the model after each view; with --restore N -o FILE, write a new database holding the "
                "first N views and the model after them.", "crossview history seed.db --restore 2 -o seed-2.db")
    p.add_argument("model", metavar="MODEL")
    p.add_argument("--restore", type=int, metavar="N")
    p.add_argument("-o", "--output", metavar="FILE")
    p.set_defaults(run=run_history)

    p = _parser(sub, "export", "export contours, mesh and points",
                "Write the contours, the mesh and the contour points, each in the format its extension "
                "names (an unknown extension is refused with the list). Each output is written whole or "
                "not at all and independently of the others: a mesh refused because the model is "
                "incomplete does not stop the points (exit status 3 then; --open writes the seen surface).",
                "crossview export seed.db --contours seed.dxf --mesh seed.glb --points seed.laz")
    p.add_argument("model", metavar="MODEL")
    p.add_argument("--contours", metavar="FILE", help="contours: .json, .dxf, .svg, .csv")
    p.add_argument("--mesh", metavar="FILE", help="mesh: .stl, .obj, .ply, .glb, .gltf, .off")
    p.add_argument("--points", metavar="FILE", help="contour points: .ply, .xyz, .csv, .las, .laz")
    p.add_argument("--html", metavar="FILE.html",
                   help="the viewer's page with the model inside, one file that opens offline (crossview view)")
    p.add_argument("--open", action="store_true",
                   help="mesh an incomplete model's seen surface (gaps as its boundaries; not watertight)")
    p.set_defaults(run=run_export)

    p = _parser(sub, "show", "picture of a model",
                "Draw the model's curves in 3-D (orthographic), gaps dashed in red, with the modeling axes, "
                "a scale bar in the model's units, a legend and the file's name; the plane family's normal "
                "points up. With --plane K, plane K alone in its own (u, v) frame, each gap labelled.",
                "crossview show seed.db -o seed.png --azimuth 30 --elevation 10")
    p.add_argument("model", metavar="MODEL")
    p.add_argument("-o", "--output", metavar="FILE.png", required=True)
    p.add_argument("--azimuth", type=float, default=-60.0, metavar="DEG",
                   help="viewing direction turned about the planes' normal (default -60)")
    p.add_argument("--elevation", type=float, default=25.0, metavar="DEG",
                   help="viewing direction raised above the planes (default 25; 90 looks along the normal)")
    p.add_argument("--size", default="800x600", metavar="WxH", help="picture size in pixels (default 800x600)")
    p.add_argument("--plane", type=int, metavar="K",
                   help="draw plane K alone in its (u, v) frame, gaps marked with their lengths and end reasons")
    p.set_defaults(run=run_show)

    p = _parser(sub, "model", "new + add in one go", "Create a model database and add views to it; a scene file "
                "is simulated first.", "crossview model examples/seed.toml --planes z:0.25:59.75:0.5 -o seed.db")
    p.add_argument("inputs", nargs="+", metavar="SCENE_OR_VIEWS")
    add_planes_options(p)
    p.add_argument("-o", "--output", metavar="MODEL", required=True)
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N",
                       help="run on Dask distributed: a local cluster of N worker processes (docs/distributed.md)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on an existing Dask scheduler (tcp://host:8786)")
    p.set_defaults(run=run_model)


def _open(path, readonly=False):
    from ..database import ModelDatabase

    return ModelDatabase.open(path, readonly=readonly)


def run_new(args) -> int:
    from ..database import ModelDatabase

    db = ModelDatabase.create(args.model, planes_of(args), store_ranges=not args.reference)
    n = len(db.planes)
    db.close()
    say(args, {"format": "crossview-new", "version": 1, "model": str(args.model), "planes": n,
               "store_ranges": not args.reference}, f"{args.model}: new model on {n} planes")
    return 0


def _add_all(db, items, args) -> list[dict]:
    """items: (view, source path or None) pairs; a record per view."""
    from tqdm import tqdm

    records = []
    bar = tqdm(items, desc="add", unit="view", disable=quiet_bar(args), file=sys.stderr)
    for view, source in bar:
        t = time.perf_counter()
        s = db.add(view, source=source)
        dt = time.perf_counter() - t
        records.append({"view": view.name, "skipped": s.skipped, "seconds": round(dt, 4),
                        "points": s.points_added, "gaps_closed": s.gaps_closed, "completeness": s.completeness})
        if not (args.quiet or args.json):
            msg = (f"{view.name}: skipped (already in the model)" if s.skipped else
                   f"{view.name}: {dt * 1e3:.0f} ms, {s.points_added} curve points, {s.gaps_closed} gaps closed, "
                   f"completeness {100 * s.completeness:.1f}%")
            bar.write(msg, file=sys.stderr)
    return records


def run_add(args) -> int:
    from ..errors import InputError
    from ..rangeimage.readers import read_views

    # every file is read and checked before anything is added; a .conf stands for the scans it lists
    items = [(v, Path(p) if str(p).endswith(".npz") else None) for p in args.views for v in read_views(p)]
    with _open(args.model) as db:
        units = db.units or items[0][0].units
        for view, path in items:
            if view.units != units:
                raise InputError(f"{path or view.name}: units {view.units!r} differ from the model's {units!r}")
        records = _add_all(db, items, args)
        info = db.info() if args.json else None
    say(args, {"format": "crossview-add", "version": 1, "views": records, "model": info}, None)
    return 0


def run_info(args) -> int:
    with _open(args.model, readonly=True) as db, db.snapshot():
        info = db.info()
    vol = "incomplete" if info["volume"] is None else f"{info['volume']:.3f} {info['units']}^3"
    say(args, info, f"{args.model}: {info['views']} views, {info['planes']} planes, {info['curves']} curves "
                    f"({info['closed_curves']} closed), {info['gaps']} gaps, completeness "
                    f"{100 * info['completeness']:.2f}%, volume {vol}, {info['bytes']} bytes")
    return 0


def run_gaps(args) -> int:
    with _open(args.model, readonly=True) as db:
        model = db.model()
        gaps, hidden = model.gaps(), model.hidden_lengths()
        units = db.units or ""
    if args.json:
        say(args, {"format": "crossview-gaps", "version": 1, "units": units,
                   "gaps": [{**g.to_dict(), "hidden": float(h)} for g, h in zip(gaps, hidden)]}, None)
    elif not args.quiet:
        for g, h in zip(gaps, hidden):
            print(f"plane {g.plane}: {g.length:.3f} {units} from {g.start.round(3).tolist()} to "
                  f"{g.end.round(3).tolist()} ({g.reasons[0]} .. {g.reasons[1]}), may hide {h:.3f} {units}")
        print(f"{len(gaps)} gaps")
    return 0


def run_history(args) -> int:
    from ..errors import InputError

    with _open(args.model, readonly=args.restore is None) as db:
        if args.restore is not None:
            if not args.output:
                raise InputError("history --restore: give -o FILE for the restored model")
            from .._files import check_output

            check_output(args.output, [args.model])
            db.truncated_copy(args.restore, args.output).close()
            say(args, {"format": "crossview-restore", "version": 1, "model": str(args.output), "views": args.restore,
                       "from": str(args.model)}, f"{args.output}: the model after view {args.restore} of {args.model}")
            return 0
        rows = db.history()
    if args.json:
        say(args, {"format": "crossview-history", "version": 1, "views": rows}, None)
    elif not args.quiet:
        for r in rows:
            vol = "-" if r["volume"] is None else f"{r['volume']:.1f}"
            print(f"{r['seq']:4d} {r['view']:20s} completeness {100 * r['completeness']:6.2f}%  "
                  f"closed {r['closed_planes']:5d}  gaps {r['gaps']:5d}  volume {vol}  {r['added_at']}")
    return 0


def run_export(args) -> int:
    from .._files import check_outputs
    from ..errors import CrossviewError, InputError, ModelIncompleteError
    from ..export import CONTOUR_TYPES, MESH_TYPES, POINT_TYPES, write_contours, write_mesh, write_points
    from ..export._kinds import file_type

    jobs = [(kind, path, writer, types) for kind, path, writer, types in (
        ("contours", args.contours, write_contours, CONTOUR_TYPES),
        ("mesh", args.mesh, lambda m, p: write_mesh(m, p, open=args.open), MESH_TYPES),
        ("points", args.points, write_points, POINT_TYPES),
        ("html", args.html, lambda m, p: _write_html(args.model, p), {".html": "the viewer's page"})) if path]
    if not jobs:
        raise InputError("export: give at least one of --contours, --mesh, --points, --html")
    # every output checked before anything is written: none over the model, none twice, known types
    check_outputs([path for _, path, _, _ in jobs], [args.model])
    for kind, path, _, types in jobs:
        file_type(path, types, kind)
    with _open(args.model, readonly=True) as db:
        model = db.model()
    done, refused, status = [], [], 0
    for kind, path, writer, _ in jobs:
        t0 = time.perf_counter()
        try:
            writer(model, path)
        except CrossviewError as exc:  # this output only: each is whole or absent, the others go on
            refused.append({"kind": kind, "file": str(path), "reason": str(exc)})
            print(f"crossview export: error: {path} not written: {exc}", file=sys.stderr)
            status = max(status, EXIT_INCOMPLETE if isinstance(exc, ModelIncompleteError) else EXIT_USER)
            continue
        done.append({"kind": kind, "file": str(path), "bytes": Path(path).stat().st_size,
                     "seconds": round(time.perf_counter() - t0, 3)})
        if not (args.quiet or args.json):
            print(f"{path}: {kind}, {done[-1]['bytes']:,} bytes")
    say(args, {"format": "crossview-export", "version": 1, "written": done, "not_written": refused}, None)
    return status


def _write_html(model_path, path) -> None:
    from ..viewer import write_html

    with _open(model_path, readonly=True) as db, db.snapshot():
        write_html(db, path)


def run_show(args) -> int:
    from ..display import model_picture, plane_picture, save_png

    from .._files import check_output
    from ..errors import InputError

    check_output(args.output, [args.model])
    size = _size(args.size)
    for name in ("azimuth", "elevation"):
        v = getattr(args, name)
        if not math.isfinite(v):
            raise InputError(f"--{name}: expected a finite angle in degrees, got {v!r}")
    name = Path(args.model).name
    with _open(args.model, readonly=True) as db:
        model = db.model()
    if args.plane is not None:
        if not -len(model) <= args.plane < len(model):
            raise InputError(f"--plane: expected a plane index in 0..{len(model) - 1}, got {args.plane}")
        picture = plane_picture(model, args.plane, size=size, title=name)
    else:
        picture = model_picture(model, size=size, azimuth=args.azimuth, elevation=args.elevation, title=name)
    save_png(picture, args.output)
    say(args, {"format": "crossview-show", "version": 1, "file": str(args.output), "size": list(size)},
        f"{args.output}: {size[0]} x {size[1]} picture of {args.model}")
    return 0


def _size(text: str) -> tuple[int, int]:
    from ..errors import InputError

    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--size: expected WIDTHxHEIGHT in pixels such as 800x600, got {text!r}") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise InputError(f"--size: each side must lie in 16..8192 pixels, got {text!r}")
    return w, h


def run_model(args) -> int:
    from ..database import ModelDatabase
    from ..scene import load_views

    planes = planes_of(args)
    if args.workers is not None or args.scheduler is not None:
        return _run_model_distributed(args, planes)
    items = []
    for path in args.inputs:
        views, _ = load_views([path])
        items.extend((v, Path(path) if str(path).endswith(".npz") else None) for v in views)
    db = ModelDatabase.create(args.output, planes)
    with db:
        records = _add_all(db, items, args)
        info = db.info()
    return _say_model(args, records, info)


def _say_model(args, records, info) -> int:
    say(args, {"format": "crossview-add", "version": 1, "views": records, "model": info},
        f"{args.output}: {info['views']} views, {info['closed_planes']}/{info['planes']} planes closed, "
        f"completeness {100 * info['completeness']:.2f}%")
    return 0


def _run_model_distributed(args, planes) -> int:
    """The files read and extracted on Dask workers, the plane blocks fused there; this
    process writes the database (each view as ``add`` writes it)."""
    from ..database import ModelDatabase
    from ..distributed.cluster import client_for
    from ..errors import InputError

    for path in args.inputs:
        if not Path(path).is_file():
            raise InputError(f"{path}: no such file")
    records = []
    with client_for(args.workers, args.scheduler) as client:
        db = ModelDatabase.create(args.output, planes)
        try:
            _fuse_into(db, args, planes, client, records)
            info = db.info()
        except Exception:
            # (the serial command reads every file before it creates the model, so a damaged
            # scan leaves no file; here a file is first read on a worker, mid-run: the model
            # begun is removed, not left looking like a result. An interrupt keeps the views
            # written so far, each whole, as the serial command's does.)
            db.close()
            ModelDatabase.remove(args.output)
            raise
        except BaseException:
            db.close()
            raise
        db.close()
    return _say_model(args, records, info)


def _fuse_into(db, args, planes, client, records) -> None:
    """Each view fused on the cluster written to ``db`` as ``add`` writes it; ``records`` gets
    each view's line of the report."""
    from ..distributed.fusion import fused_views

    t = time.perf_counter()
    for record, free_map, model in fused_views([str(Path(p).resolve()) for p in args.inputs], planes, client):
        if not record["skipped"]:
            db.add_fused(record, free_map, model)
        dt, t = time.perf_counter() - t, time.perf_counter()
        records.append({"view": record["name"], "skipped": record["skipped"], "seconds": round(dt, 4),
                        "completeness": model.completeness})
        if not (args.quiet or args.json):
            print(f"{record['name']}: " + ("skipped (already in the model)" if record["skipped"] else
                  f"{dt * 1e3:.0f} ms, completeness {100 * model.completeness:.1f}%"), file=sys.stderr)
