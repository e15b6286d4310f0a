"""Ctrl-C and SIGTERM during compiled loops, honoured when the loop returns.

A compiled (numba) loop cannot be interrupted, and a ``KeyboardInterrupt`` raised while
numba boxes a loop's results (its namedtuples are built by calls into Python) leaves a
NULL object in the wrapper and crashes the process.  So while a loop runs (``deferred``)
SIGINT and SIGTERM are only recorded; when it returns, at its batch boundary, each
recorded signal goes to the handler that was there before: Python's default for SIGINT
raises ``KeyboardInterrupt``, the default action of SIGTERM ends the process.
"""
from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

SIGNALS = (signal.SIGINT, signal.SIGTERM)
_state = {"active": False, "pending": []}


def _record(signum, frame):
    _state["pending"].append(signum)


def _deliver(signum: int, handler) -> None:
    """Hand ``signum`` to ``handler``, the one that was installed before ``deferred``."""
    if callable(handler):
        handler(signum, None)
    elif handler != signal.SIG_IGN:          # SIG_DFL, or a handler set outside Python
        signal.raise_signal(signum)


@contextmanager
def deferred():
    """Record SIGINT and SIGTERM in the block and deliver them after it.

    A no-op outside the main thread (only it runs Python's signal handlers; a jam in a
    Dask worker thread is stopped by its worker) and inside another ``deferred`` block.
    """
    if _state["active"] or threading.current_thread() is not threading.main_thread():
        yield
        return
    before = {s: signal.getsignal(s) for s in SIGNALS}
    for s in SIGNALS:
        signal.signal(s, _record)
    _state["active"] = True
    try:
        yield
    finally:
        _state["active"] = False
        for s, handler in before.items():
            signal.signal(s, handler)
        pending, _state["pending"] = _state["pending"], []
        for s in dict.fromkeys(pending):
            _deliver(s, before[s])
