"""The usage error: a bad command-line value, reported in one line with exit status 2."""
import argparse
import os
import sys


class UsageError(Exception):
    """A bad command-line value: reported in one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises UsageError instead of printing usage and exiting; its
    description and epilog (the examples) are printed as written."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message):
        raise UsageError(message)


def emit(text: str) -> None:
    """Print ``text`` to standard output; a reader that went away (``| head``) is no error,
    and what follows (writing the packing) still happens."""
    try:
        print(text, flush=True)
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


def examples(*lines: str) -> str:
    """An epilog of example commands, one a line: ``command  # what it does``."""
    return "examples:\n" + "\n".join(f"  {line}" for line in lines)


def add_verbosity(p, quiet: str, verbose: str | None = None) -> None:
    """-q/--quiet and, with a ``verbose`` help text, -v/--verbose (dest ``verbosity``:
    -1, 0 or 1)."""
    group = p.add_mutually_exclusive_group()
    group.add_argument("-q", "--quiet", dest="verbosity", action="store_const", const=-1,
                       default=0, help=quiet)
    if verbose is not None:
        group.add_argument("-v", "--verbose", dest="verbosity", action="store_const", const=1,
                           help=verbose)
