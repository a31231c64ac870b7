"""The ``crossview`` command: one sub-command per module of this package."""

from __future__ import annotations

import argparse
import sys

from ..errors import CrossviewError, ModelIncompleteError
from . import (EXIT_INCOMPLETE, EXIT_INTERRUPTED, EXIT_USER, campaign, db, fuse, importer, inspect, machine, plan,
               sections, simulate, view)

__all__ = ["main", "build_parser"]

COMMANDS = (simulate, sections, fuse, db, importer, plan, inspect, machine, campaign, view)
#: commands that run the numba kernels (compiled before they start on a first run: _warmup.py)
_KERNEL_COMMANDS = {"simulate", "sections", "fuse", "add", "model", "import", "auto"}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="crossview",
        description="Cross-section models from range images, computed in the device frame.",
        epilog="Run 'crossview COMMAND --help' for a command's options and an example.",
    )
    from .._version import __version__

    parser.add_argument("--version", action="version", version=f"crossview {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for module in COMMANDS:
        module.register(sub)
    return parser


def _inputs_exist(args) -> bool:
    """Whether every input file the command names exists (the warm-up is for commands that will run)."""
    from pathlib import Path

    names = []
    for key in ("inputs", "views", "files"):
        names += list(getattr(args, key, None) or [])
    for key in ("scene", "view", "model"):  # (`model`'s MODEL is its output, -o)
        if isinstance(getattr(args, key, None), str):
            names.append(getattr(args, key))
    return all(Path(n).exists() for n in names)


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command in _KERNEL_COMMANDS and _inputs_exist(args):
            # (a mistyped input fails at once, not after a first run's compiling)
            from ._warmup import ensure

            ensure(quiet=getattr(args, "quiet", False))
        return int(args.run(args) or 0)
    except CrossviewError as exc:
        # User mistakes: one line naming the file, key or value; never a traceback.
        print(f"crossview {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_INCOMPLETE if isinstance(exc, ModelIncompleteError) else EXIT_USER
    except KeyboardInterrupt:
        print(f"crossview {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
