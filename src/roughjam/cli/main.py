"""The parser tree, the usage error and the entry point."""
from __future__ import annotations

import signal
import sys

from .. import __version__
from . import compile, draw, example, export, figures, jam, pressure, sweep
from .usage import Parser, UsageError


def build_parser() -> Parser:
    parser = Parser(prog="roughjam", description="Jamming of rough disks (Ikeda et al. 2020).")
    parser.add_argument("--version", action="version", version=f"roughjam {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=Parser, metavar="COMMAND",
                                title="commands")
    for module in (jam, sweep, figures, draw, export, pressure, example, compile):
        module.add_parser(sub).set_defaults(run=module.run)
    return parser


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that a run cleans up as on Ctrl-C."""


def _terminate(signum, frame):
    raise Terminated


def main(argv=None) -> int:
    """The ``roughjam`` command: its exit status (0, 1 for a failed jam or a fault, 2 for
    bad input, 130 on Ctrl-C, 143 on SIGTERM).  With no command, the usage and the list of
    commands."""
    parser = build_parser()
    before = signal.signal(signal.SIGTERM, _terminate)
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 0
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
    finally:
        signal.signal(signal.SIGTERM, before)
