"""Progress displays on standard error, shown only when it is a terminal."""
from __future__ import annotations

import sys
import time


class JamProgress:
    """One status line for a jam: phi, V/N, dphi and flips."""

    def __init__(self):
        self.on = sys.stderr.isatty()
        self.last = 0.0

    def __call__(self, s: dict) -> None:
        now = time.monotonic()
        if self.on and now - self.last > 0.1:
            self.last = now
            sys.stderr.write(f"\rphi={s['phi']:.8f}  V/N={s['energy_per_particle']:.3e}  "
                             f"dphi={s['dphi']:+.3e}  flips={s['flips']}  \x1b[K")
            sys.stderr.flush()

    def close(self):
        if self.on:
            sys.stderr.write("\r\x1b[K")


class SweepBar:
    """A tqdm bar of jams done, failed and remaining (``sweep.Reporter``)."""

    def start(self, total: int) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=total, unit="jam", file=sys.stderr, disable=None, dynamic_ncols=True)

    def update(self, counts: dict) -> None:
        self.bar.set_postfix(done=counts["done"], failed=counts["failed"] + counts["errors"],
                             refresh=False)
        self.bar.update()

    def error(self, message: str) -> None:
        self.bar.write(f"roughjam sweep: {message}", file=sys.stderr)

    def close(self) -> None:
        if hasattr(self, "bar"):
            self.bar.close()
