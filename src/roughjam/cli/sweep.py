"""``roughjam sweep``: a TOML sweep file on Dask, resumable."""
from __future__ import annotations

import sys
from pathlib import Path

from .usage import UsageError, add_verbosity, examples
from .progress import SweepBar


def add_parser(sub):
    p = sub.add_parser("sweep", help="run a TOML sweep file on Dask (resumable)",
                       description="Run every (point, seed) of a TOML sweep file on Dask, one "
                                   "jam per worker, each on one thread;\nthe packings and "
                                   "results.csv go to the file's output folder.  Run the same "
                                   "command\nagain to continue a sweep that stopped: finished "
                                   "jams are skipped.",
                       epilog=examples("roughjam example quick > quick.toml && roughjam sweep "
                                       "quick.toml",
                                       "roughjam sweep paper.toml --workers 8",
                                       "roughjam sweep paper.toml --scheduler tcp://host:8786 -q"))
    p.add_argument("file", type=Path, metavar="FILE.toml", help="sweep file (TOML; "
                                                                "see roughjam example)")
    p.add_argument("--scheduler", help="address of a running Dask scheduler (default: a local "
                                       "cluster with one worker process per core)")
    p.add_argument("--workers", type=int, help="worker processes of the local cluster (at most "
                                               "4 per core, and what the memory holds at "
                                               "about 300 MiB each; default: one per core)")
    p.add_argument("--connect-timeout", type=float, default=10.0, metavar="SECONDS",
                   help="how long to wait for --scheduler (default 10)")
    add_verbosity(p, quiet="no progress bar: only the final count (and errors)",
                  verbose="the progress bar even when standard error is not a terminal")
    return p


def run(args) -> int:
    from ..files import StorageError
    from ..sweep import SweepError, SweepStopped, check_workers, execute, load_sweep

    if args.scheduler is None:
        try:                            # before the sweep file is read or a cluster starts
            check_workers(args.workers)
        except SweepError as e:
            raise UsageError(f"--{e}") from None
    if not 0 < args.connect_timeout <= 3600:
        raise UsageError(f"--connect-timeout must be in (0, 3600] seconds (got {args.connect_timeout})")
    try:
        sweep = load_sweep(args.file)
    except SweepError as e:
        raise UsageError(f"{args.file}: {e}") from None
    if sweep.duplicates and args.verbosity >= 0:
        print(f"roughjam sweep: {sweep.duplicates} repeated grid point(s) merged: each point "
              "is run and counted once", file=sys.stderr)
    try:
        counts = execute(sweep, args.scheduler, args.workers, SweepBar(args.verbosity),
                         args.connect_timeout)
    except SweepError as e:
        raise UsageError(f"{args.file}: {e}") from None
    except (SweepStopped, StorageError) as e:
        print(f"roughjam sweep: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"roughjam sweep: interrupted; finished jams are kept in {sweep.output}, "
              "run the same command to continue", file=sys.stderr)
        return 130
    print(f"roughjam sweep: {counts['done']} jammed, {counts['failed']} failed, "
          f"{counts['errors']} raised, {counts['skipped']} already done"
          + (f", {counts['damaged']} damaged and run again" if counts.get("damaged") else "")
          + "; "
          f"tables in {sweep.output}")
    return 0 if counts["errors"] == 0 else 1
