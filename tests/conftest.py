import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from helpers import random_configuration  # noqa: E402


@pytest.fixture
def config():
    return random_configuration()


def pytest_sessionstart(session):
    """Compile every kernel variant once, two processes at a time, before the first test
    (``roughjam.warmup``; skipped when these sources were warmed up before), so that
    subprocess tests and xdist workers load compiled code instead of compiling it again."""
    if hasattr(session.config, "workerinput"):
        return
    from roughjam.warmup import warm_up

    seconds = warm_up()
    if seconds is not None:
        session.config._roughjam_warmup = seconds


def pytest_terminal_summary(terminalreporter, config):
    seconds = getattr(config, "_roughjam_warmup", None)
    if seconds is not None:
        terminalreporter.write_line(f"numba warm-up: {seconds:.1f} s before the first test")
