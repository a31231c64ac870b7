"""``crossview view``: the model in the browser, live while views arrive."""

from __future__ import annotations

import sys

from . import command_parser, say

EXAMPLE = """example:
  crossview view seed.db --open
      serves http://127.0.0.1:8765/ (the model in 3-D, its planes, gaps and completeness);
      the page follows every view that `crossview add` adds, without a reload"""


def register(sub) -> None:
    p = command_parser(sub, "view", "show a model in the browser, live",
                       "Serve a page for a model database: every plane's contours in 3-D (orbit, pan, zoom), gaps "
                       "in red with their lengths on hover, a plane slider with the plane in 2-D, completeness and "
                       "volume, the mesh, the sensors and the free space on toggles. The page updates within a "
                       "second of each view added to the database. Read-only; nothing is fetched from the internet.",
                       EXAMPLE)
    p.add_argument("model", metavar="MODEL")
    p.add_argument("--port", type=int, default=8765, help="port (default 8765; 0 picks a free one)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1: this computer only)")
    p.add_argument("--open", action="store_true", help="open the page in the default browser")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..errors import InputError
    from ..viewer import ViewerServer

    if not 0 <= args.port <= 65535:
        raise InputError(f"--port: expected 0..65535, got {args.port}")
    try:
        server = ViewerServer(args.model, host=args.host, port=args.port)
    except OSError as exc:
        raise InputError(f"--port {args.port}: cannot listen on {args.host} ({exc.strerror or exc})") from None
    say(args, {"format": "crossview-view", "version": 1, "url": server.url, "model": str(args.model)},
        f"{args.model}: {server.url} (Ctrl-C to stop)")
    sys.stdout.flush()
    if args.open:
        import webbrowser

        webbrowser.open(server.url)
    try:
        server.serve_forever()
    finally:
        server.close()
    return 0
