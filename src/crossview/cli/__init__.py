"""Command-line interface."""

import argparse


def command_parser(sub, name: str, help: str, description: str, epilog: str):
    """A subcommand's parser: one-line help, a description, and an epilog with its example
    kept as written (every command's --help ends with one)."""
    return sub.add_parser(name, help=help, description=description, epilog=epilog,
                          formatter_class=argparse.RawDescriptionHelpFormatter)
