"""The parser tree, the usage error and the entry point."""
from __future__ import annotations

import signal
import sys

from .. import __version__
from . import draw, example, export, figures, jam, pressure, sweep
from .usage import Parser, UsageError


def build_parser() -> Parser:
    parser = Parser(prog="roughjam", description="Jamming of rough disks (Ikeda et al. 2020).")
    parser.add_argument("--version", action="version", version=f"roughjam {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for module in (jam, sweep, figures, draw, export, pressure, example):
        module.add_parser(sub).set_defaults(run=module.run)
    return parser


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that a run cleans up as on Ctrl-C."""


def _terminate(signum, frame):
    raise Terminated


def main(argv=None) -> int:
    parser = build_parser()
    signal.signal(signal.SIGTERM, _terminate)
    try:
        args = parser.parse_args(argv)
        return args.run(args)
    except UsageError as e:
        print(f"roughjam: error: {e}", file=sys.stderr)
        return 2
    except Terminated:
        print("roughjam: terminated", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("roughjam: interrupted", file=sys.stderr)
        return 130
