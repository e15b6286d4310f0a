"""``roughjam sweep``: a TOML sweep file on Dask, resumable."""
from __future__ import annotations

import sys
from pathlib import Path

from ..sweep import SweepError, execute, load_sweep
from .usage import UsageError
from .progress import SweepBar


def add_parser(sub):
    p = sub.add_parser("sweep", help="run a TOML sweep file on Dask (resumable)")
    p.add_argument("file", type=Path, help="sweep file (TOML)")
    p.add_argument("--scheduler", help="address of a running Dask scheduler (default: a local "
                                       "cluster with one worker process per core)")
    p.add_argument("--workers", type=int, help="worker processes of the local cluster")
    return p


def run(args) -> int:
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be an integer >= 1 (got {args.workers})")
    try:
        sweep = load_sweep(args.file)
    except SweepError as e:
        raise UsageError(f"{args.file}: {e}") from None
    try:
        counts = execute(sweep, args.scheduler, args.workers, SweepBar())
    except SweepError as e:
        raise UsageError(f"{args.file}: {e}") from None
    except KeyboardInterrupt:
        print(f"roughjam sweep: interrupted; finished jams are kept in {sweep.output}, "
              "run the same command to continue", file=sys.stderr)
        return 130
    print(f"roughjam sweep: {counts['done']} jammed, {counts['failed']} failed, "
          f"{counts['errors']} raised, {counts['skipped']} already done; "
          f"tables in {sweep.output}")
    return 0 if counts["errors"] == 0 else 1
