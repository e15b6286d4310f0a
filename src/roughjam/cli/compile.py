"""``roughjam compile``: every kernel variant compiled into numba's cache ahead of use."""
from __future__ import annotations

from .usage import UsageError, emit, examples


def add_parser(sub):
    p = sub.add_parser("compile", help="compile every kernel variant ahead of use (once per "
                                       "installation)",
                       description="Compile every kernel variant into numba's on-disk cache, "
                                   "so that the first jams,\na test suite or many sweep workers "
                                   "do not compile it themselves.",
                       epilog=examples("roughjam compile              # once after installing",
                                       "roughjam compile --jobs 1     # on a busy machine",
                                       "roughjam compile --force      # again, whatever was done"))
    p.add_argument("--jobs", type=int, default=None,
                   help="processes at once (default: the cores, at most 2)")
    p.add_argument("--force", action="store_true",
                   help="compile (or load) every variant even if done before for these sources")
    return p


def run(args) -> int:
    from ..warmup import warm_up

    if args.jobs is not None and args.jobs < 1:
        raise UsageError(f"--jobs must be an integer >= 1 (got {args.jobs})")
    seconds = warm_up(args.jobs, args.force)
    emit("roughjam compile: already done for these sources" if seconds is None
         else f"roughjam compile: every variant compiled in {seconds:.1f} s")
    return 0
