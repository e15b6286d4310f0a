"""Progress displays on standard error: shown when it is a terminal, always with -v
(``verbosity`` 1: a line per report), never with -q (``verbosity`` -1)."""
from __future__ import annotations

import sys
import time


PHI_RANGE = (0.70, 0.86)     # where jamming is expected: rough disks near 0.75, smooth 0.84
BAR = 20


def phi_gauge(phi: float, start: float, top: float = PHI_RANGE[1]) -> str:
    """A bar of phi from ``start`` to ``top``, the expected range of phi_J marked with ':'."""
    frac = (phi - start) / (top - start)
    filled = max(0, min(BAR, round(frac * BAR)))
    lo = round((PHI_RANGE[0] - start) / (top - start) * BAR)
    cells = ["#" if k < filled else (":" if k >= lo else ".") for k in range(BAR)]
    return "[" + "".join(cells) + ("]" if frac <= 1 else ">")


class JamProgress:
    """One status line for a jam: elapsed time, phi on a gauge from phi_start to the
    expected jamming range, V/N, the resolution |dphi| and the flips.

    ``verbosity`` 0: the line, rewritten in place, on a terminal only; 1 (-v): a line for
    every report of the protocol (a step, or a batch of compiled steps), with the steps so
    far, wherever standard error goes; -1 (-q): nothing."""

    def __init__(self, phi_start: float = 0.1, verbosity: int = 0):
        self.lines = verbosity > 0
        self.on = self.lines or (verbosity == 0 and sys.stderr.isatty())
        self.last = 0.0
        self.t0 = time.monotonic()
        self.start = phi_start

    def __call__(self, s: dict) -> None:
        now = time.monotonic()
        if self.lines:
            sys.stderr.write(f"{now - self.t0:7.1f} s  step {s.get('steps', 0):6d}  "
                             f"phi {s['phi']:.6f}  V/N {s['energy_per_particle']:.1e}  "
                             f"|dphi| {abs(s['dphi']):.1e}  flips {s['flips']}\n")
            sys.stderr.flush()
        elif self.on and now - self.last > 0.1:
            self.last = now
            sys.stderr.write(f"\r{now - self.t0:7.1f} s  phi {s['phi']:.6f} "
                             f"{phi_gauge(s['phi'], self.start)}  V/N {s['energy_per_particle']:.1e}"
                             f"  |dphi| {abs(s['dphi']):.1e}  flips {s['flips']}\x1b[K")
            sys.stderr.flush()

    def close(self):
        if self.on and not self.lines:
            sys.stderr.write("\r\x1b[K")


class SweepBar:
    """A tqdm bar of jams done, failed and remaining (``sweep.Reporter``): on a terminal,
    always with ``verbosity`` 1 (-v), never with -1 (-q)."""

    def __init__(self, verbosity: int = 0):
        self.disable = {-1: True, 0: None, 1: False}[max(-1, min(1, verbosity))]

    def start(self, total: int) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=total, unit="jam", file=sys.stderr, disable=self.disable,
                        dynamic_ncols=True)

    def update(self, counts: dict) -> None:
        self.bar.set_postfix(done=counts["done"], failed=counts["failed"] + counts["errors"],
                             refresh=False)
        self.bar.update()

    def error(self, message: str) -> None:
        if hasattr(self, "bar"):
            self.bar.write(f"roughjam sweep: {message}", file=sys.stderr)
        else:                   # before start: what the store check found
            print(f"roughjam sweep: {message}", file=sys.stderr)

    def close(self) -> None:
        if hasattr(self, "bar"):
            self.bar.close()
