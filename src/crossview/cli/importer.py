"""``crossview import``: real scanners' files to crossview range-image files."""

from __future__ import annotations


from . import command_parser, say

EXAMPLE = """example:
  crossview import ../shared/data/stanford-bunny/bun.conf -o bunny
      writes bunny/bun000.npz ... one range-image file per scan, posed as the .conf says"""



def register(sub) -> None:
    p = command_parser(sub, "import", "convert scanner files to crossview range-image files",
                       "Read PLY range grids (Stanford / Cyberware layout or crossview's own), "
                       "Stanford .conf files (the scans they list, posed) and structured E57 scans, "
                       "and write one crossview range-image file (.npz) per scan.", EXAMPLE)
    p.add_argument("files", nargs="+", metavar="FILE", help="scanner files: .ply, .conf, .e57, depth .png/.tif (with a .json camera file)")
    p.add_argument("-o", "--output", metavar="DIR", required=True)
    p.add_argument("--units", metavar="UNIT", help="length unit of the files (default: metres for Stanford data)")
    p.set_defaults(run=run)


def run(args) -> int:
    import sys

    from .._files import Outputs, check_output, unique_names

    from ..rangeimage.readers import read_views

    views = [v for f in args.files for v in read_views(f, args.units)]  # all read before anything is written
    with Outputs() as written:
        out = written.folder(args.output)
        # one file per view: names from the views (a scan's, a camera file's), made safe and distinct
        stems = unique_names([v.name for v in views])
        inputs = list(args.files)
        targets = [check_output(out / f"{stem}.npz", inputs) for stem in stems]
        for v, path in zip(views, targets):
            written.write(path, v.save)
    for v, path in zip(views, targets):
        if path.stem != v.name:
            print(f"crossview import: {v.name!r} written as {path.name}", file=sys.stderr)
    say(args, {"format": "crossview-import", "version": 1, "folder": str(out),
               "views": [{"view": v.name, "file": str(p)} for v, p in zip(views, targets)]},
        f"{len(targets)} range images written to {out}/")
    return 0
