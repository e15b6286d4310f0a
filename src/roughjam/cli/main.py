"""The parser tree, the usage error and the entry point."""
from __future__ import annotations

import argparse
import sys

from .. import __version__


class UsageError(Exception):
    """A bad command-line value: reported in one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def build_parser() -> Parser:
    from . import figures, jam, sweep

    parser = Parser(prog="roughjam", description="Jamming of rough disks (Ikeda et al. 2020).")
    parser.add_argument("--version", action="version", version=f"roughjam {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for module in (jam, sweep, figures):
        module.add_parser(sub).set_defaults(run=module.run)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return args.run(args)
    except UsageError as e:
        print(f"roughjam: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("roughjam: interrupted", file=sys.stderr)
        return 130
