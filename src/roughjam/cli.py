"""Command line: ``roughjam jam`` (one packing); ``sweep`` and ``figures`` live in their modules.

Bad input gives one line on standard error naming the parameter, exit status 2,
and no file.  A jam that fails prints its reason and exits with status 1.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from . import __version__


class UsageError(Exception):
    """A bad command-line value: reported in one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def _jam_parser(sub):
    p = sub.add_parser("jam", help="jam one packing with the paper's protocol")
    p.add_argument("--N", type=int, default=128, help="number of disks (default 128)")
    p.add_argument("--n", type=int, default=10000, help="even number of asperities (default 10000)")
    p.add_argument("--mu", type=float, default=1.0, help="friction coefficient (0: smooth disks)")
    p.add_argument("--eps", type=float, default=0.1, help="corner smoothing in (0, 1/4]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--radius-small", type=float, default=0.5)
    p.add_argument("--radius-large", type=float, default=0.7)
    p.add_argument("--dphi", type=float, default=1e-4)
    p.add_argument("--rattler-threshold", type=int, default=2)
    p.add_argument("--minimise-fully", action="store_true",
                   help="run every minimisation to FIRE's tolerance, as the paper words it "
                        "(default: an unjammed one stops once V/N < v_low)")
    p.add_argument("--minimiser", default="fire",
                   help="fire (the paper's, default) or lbfgs (L-BFGS, finished by FIRE)")
    p.add_argument("-o", "--output", type=Path, help="HDF5 file to write the packing to")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    return p


def build_parser() -> Parser:
    parser = Parser(prog="roughjam", description="Jamming of rough disks (Ikeda et al. 2020).")
    parser.add_argument("--version", action="version", version=f"roughjam {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    _jam_parser(sub).set_defaults(run=run_jam)
    from . import plots, sweep
    sweep.add_parser(sub)
    plots.add_parser(sub)
    return parser


def check_output(path: Path | None, flag: str = "--output") -> None:
    """Reject an output path whose folder is missing or not writable."""
    if path is None:
        return
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise UsageError(f"{flag} must be a file path, not a folder ({path})")
    if not folder.is_dir() or not os.access(folder, os.W_OK):
        raise UsageError(f"{flag} must be in an existing writable folder ({folder})")


class Progress:
    """One status line on standard error, only when it is a terminal."""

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


def text_summary(s: dict) -> str:
    head = (f"roughjam jam: N={s['N']} n={s['n']} mu={s['mu']:g} eps={s['eps']:g} "
            f"seed={s['seed']}: {s['status']}")
    lines = [head]
    if s["status"] == "jammed":
        lines += [f"  phi_J = {s['phi_J']:.6f}   z_J = {s['z_J']:.4f}   n_m = {s['n_m']:.4f}",
                  f"  rattlers = {s['n_rattlers']}   contacts = {s['n_contacts']}   "
                  f"mobilised = {s['n_mobilised']}",
                  f"  V/N = {s['energy_per_particle']:.3e}   pressure = {s['pressure']:.3e}   "
                  f"max residual = {s['max_residual']:.2e}"]
    else:
        lines.append(f"  reason: {s['reason']}")
    what = "FIRE iterations" if s["minimiser"] == "fire" else "L-BFGS and FIRE force evaluations"
    lines.append(f"  {s['steps']} steps, {s['flips']} flips, {s['fire_iterations']} {what}, "
                 f"{s['wall_time']:.2f} s")
    lines += [f"  warning: {w}" for w in s["warnings"]]
    if s.get("file"):
        lines.append(f"  written to {s['file']}")
    return "\n".join(lines)


def run_jam(args) -> int:
    from .minimiser import FireParams
    from .model import Surface
    from .protocol import JamParams, jam
    from .storage import save_packing

    check_output(args.output)
    try:
        surface = Surface(n=args.n, mu=args.mu, eps=args.eps)
        params = JamParams(N=args.N, radius_small=args.radius_small,
                           radius_large=args.radius_large, dphi=args.dphi,
                           rattler_threshold=args.rattler_threshold,
                           stop_below_window=not args.minimise_fully,
                           minimiser=args.minimiser)
        if args.seed < 0:
            raise ValueError(f"seed must be an integer >= 0 (got {args.seed})")
    except ValueError as e:
        raise UsageError(str(e)) from None
    progress = Progress()
    try:
        packing = jam(surface, params, args.seed, FireParams(), progress)
    finally:
        progress.close()
    summary = packing.summary()
    if args.output is not None:
        summary["file"] = str(save_packing(args.output, packing))
    print(json.dumps(summary) if args.json else text_summary(summary))
    return 0 if packing.jammed else 1


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return args.run(args)
    except UsageError as e:
        print(f"roughjam: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("roughjam: interrupted", file=sys.stderr)
        return 130
