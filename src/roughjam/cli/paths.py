"""Checks of output paths given on the command line."""
from __future__ import annotations

import os
from pathlib import Path

from .usage import UsageError


def check_input(path: Path, what: str, folder: bool = False) -> None:
    """Reject an input that is missing, or of the wrong kind, saying which: ``what`` names
    what ``path`` should be ("packing file", "results folder")."""
    if not path.exists():
        raise UsageError(f"{what} {path} does not exist")
    if folder and not path.is_dir():
        raise UsageError(f"{path} is a file, not a {what}")
    if not folder and path.is_dir():
        raise UsageError(f"{path} is a folder, not a {what}")
    if not folder and not path.is_file():
        raise UsageError(f"{path} is not a regular file, not a {what}")


def check_output(path: Path | None, flag: str = "--output") -> None:
    """Reject an output path whose folder is missing or not writable."""
    if path is None:
        return
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise UsageError(f"{flag} must be a file path, not a folder ({path})")
    if not folder.is_dir() or not os.access(folder, os.W_OK):
        raise UsageError(f"{flag} must be in an existing writable folder ({folder})")


def same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` name one file: the same path once resolved (symlinks, dangling
    ones included, and ``..``), or the same existing file (hard links)."""
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:                 # one of them does not exist yet
        return False


def check_distinct(**paths: Path | None) -> None:
    """Reject two output flags naming one file (``flag=path``, underscores for dashes):
    the second write would replace the first."""
    given = [(f"--{k.replace('_', '-')}", p) for k, p in paths.items() if p is not None]
    for i, (flag, path) in enumerate(given):
        for other, second in given[i + 1:]:
            if same_file(path, second):
                raise UsageError(f"{flag} {path} and {other} {second} are the same file; "
                                 "give them two names")
