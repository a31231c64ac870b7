"""Command-line interface."""

import argparse

#: exit statuses (docs/cli.md)
EXIT_OK, EXIT_USER, EXIT_INCOMPLETE, EXIT_INTERRUPTED = 0, 2, 3, 130


def command_parser(sub, name: str, help: str, description: str, epilog: str):
    """A subcommand's parser: one-line help, a description, and an epilog with its example
    kept as written (every command's --help ends with one); every command takes ``-q`` and
    ``--json`` (docs/cli.md)."""
    p = sub.add_parser(name, help=help, description=description, epilog=epilog,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("-q", "--quiet", action="store_true",
                   help="print nothing but warnings and errors (no progress bar, no summary)")
    p.add_argument("--json", action="store_true",
                   help="print what the command did as one JSON object on standard output (no progress bar)")
    return p


def say(args, data: dict, line: str | None) -> None:
    """The command's report: ``data`` as one JSON line with --json, else ``line`` unless -q."""
    import json
    import sys

    if args.json:
        sys.stdout.write(json.dumps(_finite(data), allow_nan=False) + "\n")
    elif not args.quiet and line is not None:
        print(line)


def quiet_bar(args) -> bool:
    """Whether progress bars are off: -q or --json (on a terminal only otherwise; tqdm's None)."""
    return True if (args.quiet or args.json) else None


def add_planes_options(p, help: str = "AXIS:START:STOP:STEP (AXIS x, y or z; STOP included on the step) "
                                      "or a family TOML file") -> None:
    """--planes SPEC and --max-planes N (a family of more planes than the limit is refused)."""
    from ..limits import MAX_PLANES

    p.add_argument("--planes", metavar="SPEC", required=True, help=help)
    p.add_argument("--max-planes", type=int, default=MAX_PLANES, metavar="N",
                   help=f"refuse families of more than N planes (default {MAX_PLANES:,}; raise it if you mean it)")


def planes_of(args):
    """The plane family the command's --planes and --max-planes give."""
    from ..errors import InputError
    from ..sections import parse_planes

    if args.max_planes < 1:
        raise InputError(f"--max-planes: must be a positive number of planes, got {args.max_planes}")
    return parse_planes(args.planes, max_planes=args.max_planes)


def _finite(obj):
    """JSON has no infinity or NaN: such numbers become null."""
    import math

    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj
