"""Command-line interface."""

import argparse

#: exit statuses (docs/cli.md)
EXIT_OK, EXIT_USER, EXIT_INCOMPLETE, EXIT_INTERRUPTED = 0, 2, 3, 130


def command_parser(sub, name: str, help: str, description: str, epilog: str):
    """A subcommand's parser: one-line help, a description, and an epilog with its example
    kept as written (every command's --help ends with one)."""
    return sub.add_parser(name, help=help, description=description, epilog=epilog,
                          formatter_class=argparse.RawDescriptionHelpFormatter)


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
