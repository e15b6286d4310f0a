"""The usage error: a bad command-line value, reported in one line with exit status 2."""
import argparse
import os
import sys


class UsageError(Exception):
    """A bad command-line value: reported in one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises UsageError instead of printing usage and exiting."""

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
