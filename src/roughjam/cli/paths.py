"""Checks of output paths given on the command line."""
from __future__ import annotations

import os
from pathlib import Path

from .usage import UsageError


def check_output(path: Path | None, flag: str = "--output") -> None:
    """Reject an output path whose folder is missing or not writable."""
    if path is None:
        return
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise UsageError(f"{flag} must be a file path, not a folder ({path})")
    if not folder.is_dir() or not os.access(folder, os.W_OK):
        raise UsageError(f"{flag} must be in an existing writable folder ({folder})")
