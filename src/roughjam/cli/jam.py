"""``roughjam jam``: one packing by the paper's protocol."""
from __future__ import annotations

import json
import sys
from contextlib import contextmanager
from dataclasses import MISSING, fields
from pathlib import Path

from ..md import MdParams, md_stiffness
from ..models import DEFAULT, LEGACY, MODELS
from ..surfaces import PROFILES
from .usage import UsageError, add_verbosity, emit, examples
from .export import add_trajectory_arguments, trajectory_observer
from .paths import check_distinct, check_output
from .progress import JamProgress

def model_fields() -> dict:
    """{parameter: (type, [models that have it])} over every registered model."""
    out = {}
    for cls in MODELS.values():
        for name, kind in cls.FIELDS.items():
            out.setdefault(name, (kind, []))[1].append(cls)
    return out


def _default(cls, name: str):
    f = next(f for f in fields(cls) if f.name == name)
    return "required" if f.default is MISSING else f"{f.default:g}"


MINIMISERS = ("fire", "lbfgs", "md")   # for the help; protocol.JamParams checks the value
PARALLEL_FROM = 2048    # --threads: the parallel engine from this N on (two threads: 1.26x)
ALIASES = {"n": ("--asperities", "--n")}    # model parameters with a longer flag, kept short too

DESCRIPTION = """\
Jam one packing by the paper's protocol: N bidisperse disks from a random start at
phi = 0.1, compressed in steps of dphi with a minimisation after each, the step halved and
reversed at each flip between jammed and unjammed, until phi_J is bracketed.  Prints a
summary (or --json); -o saves the packing as HDF5 for draw, export and pressure."""


def add_parser(sub):
    p = sub.add_parser("jam", help="jam one packing with the paper's protocol",
                       description=DESCRIPTION, epilog=examples(
                           "roughjam jam --particles 128 --n 10000 --mu 1 --eps 0.1 -o p.h5",
                           "roughjam jam --mu 0 --json                    # frictionless",
                           "roughjam jam --model sine --asperities 100 --seed 3 -v",
                           "roughjam jam --particles 4096 --mu 0 --threads 2 -o big.h5"))
    p.add_argument("--particles", "--N", dest="N", type=int, default=128, metavar="N",
                   help="number of disks, half small and half large (default 128)")
    p.add_argument("--model", default=None, metavar="{" + ",".join(MODELS) + "}",
                   help="the interaction model (default triangle, the paper's rough surface)")
    p.add_argument("--profile", default=None, choices=list(PROFILES),
                   help="the same choice as --model for the rough surfaces (older commands)")
    for name, (kind, classes) in model_fields().items():
        what = classes[0].HELP.get(name, "parameter")
        defaults = ", ".join(f"{c.key} {_default(c, name)}" for c in classes)
        flags = ALIASES.get(name, (f"--{name.replace('_', '-')}",))
        p.add_argument(*flags, dest=name, type=kind, default=None,
                       metavar=name if name in ALIASES else None,
                       help=f"{'/'.join(c.key for c in classes)}: {what} (default: {defaults})")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the random start (an integer >= 0; default 0)")
    p.add_argument("--radius-small", type=float, default=0.5, metavar="R",
                   help="radius of the small disks (default 0.5)")
    p.add_argument("--radius-large", type=float, default=0.7, metavar="R",
                   help="radius of the large disks (default 0.7)")
    p.add_argument("--dphi", type=float, default=1e-4,
                   help="first compression step of phi (default 1e-4)")
    p.add_argument("--rattler-threshold", type=int, default=2, metavar="K",
                   help="a disk with fewer contacts than K is a rattler (default 2)")
    p.add_argument("--minimise-fully", action="store_true",
                   help="run every minimisation to the tolerance, as the paper words it "
                        "(default: an unjammed one stops once V/N < v_low)")
    p.add_argument("--minimiser", default="fire", metavar="{" + ",".join(MINIMISERS) + "}",
                   help="fire (the paper's, default), lbfgs (L-BFGS, finished by FIRE) or md "
                        "(damped molecular dynamics, the Coulomb baseline's; rough models)")
    for f in fields(MdParams):
        p.add_argument(f"--md-{f.name.replace('_', '-')}", dest=f"md_{f.name}",
                       type=type(f.default), default=None,
                       help=f"with --minimiser md: {MdParams.HELP[f.name]} (default {f.default:g})")
    p.add_argument("--threads", type=int, default=None, metavar="T",
                   help="numba threads; T >= 2 runs FIRE's parallel engine from N = 2048 on "
                        "(it pays for large N on idle cores: docs/performance.md; default: "
                        "the serial engine)")
    p.add_argument("-o", "--output", type=Path, metavar="FILE.h5",
                   help="HDF5 file to write the packing to (default: none, nothing is saved)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --output file")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    add_trajectory_arguments(p)
    add_verbosity(p, quiet="print only the result (or the JSON): no progress, no work, "
                           "trajectory or output lines",
                  verbose="a progress line for every protocol report (a step, or a batch of "
                          "compiled steps), even when standard error is not a terminal")
    return p


def model_name(args) -> str:
    """The registry key that --model (or --profile) names; UsageError for two choices."""
    model, profile = args.model, args.profile
    if model is not None and model != LEGACY and model not in MODELS:
        raise UsageError(f"--model must be one of {', '.join(MODELS)} (got {model!r})")
    if model in (None, LEGACY):
        return profile or DEFAULT
    if profile is not None and profile != model:
        raise UsageError(f"--profile {profile} and --model {model} name two models; give one")
    return model


def surface_from_args(args):
    """The model that --model names, with the parameters given (its defaults otherwise);
    a parameter of another model is a UsageError naming this model's parameters."""
    cls = MODELS[model_name(args)]
    for name, (_, classes) in model_fields().items():
        if getattr(args, name) is not None and cls not in classes:
            own = ", ".join(f"--{k.replace('_', '-')}" for k in cls.FIELDS)
            raise UsageError(f"--{name.replace('_', '-')} is not a parameter of model "
                             f"{cls.key!r} (its parameters: {own})")
    return cls(**{k: getattr(args, k) for k in cls.FIELDS if getattr(args, k) is not None})


def shown_parameters(surface) -> dict:
    """The model's parameters for the summary line: its name, the required ones and those
    that differ from their defaults (a triangle or a sine shows them all)."""
    attrs = surface.to_attrs()
    keep = {"model"} | {f.name for f in fields(surface)
                        if f.name in surface.REQUIRED or f.default is MISSING
                        or attrs[f.name] != f.default}
    return {k: v for k, v in attrs.items() if k in keep}


def text_summary(s: dict, quiet: bool = False) -> str:
    """The summary as text; ``quiet`` (-q): the result and its warnings only."""
    surface = " ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                       for k, v in s["surface"].items())
    lines = [f"roughjam jam: N={s['N']} {surface} seed={s['seed']}: {s['status']}"]
    if s["status"] == "jammed":
        lines += [f"  phi_J = {s['phi_J']:.6f}   z_J = {s['z_J']:.4f}   n_m = {s['n_m']:.4f}",
                  f"  rattlers = {s['n_rattlers']}   contacts = {s['n_contacts']}   "
                  f"mobilised = {s['n_mobilised']}",
                  f"  V/N = {s['energy_per_particle']:.3e}   pressure = {s['pressure']:.3e}   "
                  f"max residual = {s['max_residual']:.2e}"]
    else:
        lines.append(f"  reason: {s['reason']}")
    work = f"{s['fire_steps']} FIRE steps"
    if s["minimiser"] == "lbfgs":
        work = f"{s['lbfgs_evaluations']} L-BFGS evaluations, " + work
    if s.get("md_steps"):
        work = f"{s['md_steps']} damped-MD steps"
    if not quiet:
        lines.append(f"  {s['steps']} steps, {s['flips']} flips, {work}, {s['wall_time']:.2f} s")
        if s.get("threads"):
            lines.append(f"  threads: {s['threads']} ({s['engine']})")
    lines += [f"  warning: {w}" for w in s["warnings"]]
    if quiet:
        return "\n".join(lines)
    if s.get("trajectory"):
        lines.append(f"  trajectory: {s['trajectory']} ({s['frames']} frames)")
    lines.append(f"  output: {s['file']}" if s.get("file")
                 else "  output: none (pass -o FILE.h5 to save the packing)")
    return "\n".join(lines)


def md_from_args(args, surface) -> MdParams:
    """The damped MD's parameters of the --md-* options (its defaults otherwise), checked
    against the stability limits for ``surface`` and --radius-small with --minimiser md; a
    bad value, or an --md-* option without --minimiser md, is a UsageError naming it."""
    given = {f.name: getattr(args, f"md_{f.name}") for f in fields(MdParams)
             if getattr(args, f"md_{f.name}") is not None}
    if given and args.minimiser != "md":
        name = next(iter(given)).replace("_", "-")
        raise UsageError(f"--md-{name} applies to --minimiser md only (got --minimiser "
                         f"{args.minimiser})")
    try:
        md = MdParams(**given)
        if args.minimiser == "md" and "md" in surface.RELAXATIONS:    # else check_jam refuses
            md.check_size(args.radius_small, md_stiffness(surface, args.radius_small))
    except ValueError as e:
        name, rest = str(e).split(" ", 1)
        raise UsageError(f"--md-{name.replace('_', '-')} {rest}") from None
    return md


def thread_count(threads: int | None) -> int | None:
    """--threads, checked against the cores this process may use (and numba's limit)."""
    if threads is None:
        return None
    import os

    import numba

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    most = max(1, min(cores or 1, numba.config.NUMBA_NUM_THREADS))
    if not 1 <= threads <= most:
        raise UsageError(f"--threads must be an integer in [1, {most}], the cores this "
                         f"process may use (got {threads})")
    return threads


def run(args) -> int:
    from ..files import StorageError
    from ..fire import FireParams
    from ..protocol import JamParams, check_jam, jam
    from ..storage import save_packing

    check_output(args.output)
    check_distinct(output=args.output, trajectory=args.trajectory)
    if args.output is not None and args.output.exists() and not args.overwrite:
        raise UsageError(f"--output {args.output} exists; pass --overwrite to replace it")
    threads = thread_count(args.threads)
    try:
        surface = surface_from_args(args)
        params = JamParams(N=args.N, radius_small=args.radius_small,
                           radius_large=args.radius_large, dphi=args.dphi,
                           rattler_threshold=args.rattler_threshold,
                           stop_below_window=not args.minimise_fully,
                           minimiser=args.minimiser)
        md = md_from_args(args, surface)
        check_jam(surface, params, args.seed, md=md)
    except ValueError as e:
        raise UsageError(str(e)) from None
    observer = trajectory_observer(args, surface)
    progress = JamProgress(params.phi_start, args.verbosity)
    fire = FireParams(parallel_from=PARALLEL_FROM if threads and threads > 1 else 0)
    try:
        with numba_threads(threads):
            packing = jam(surface, params, args.seed, fire, progress, observer=observer,
                          md=md)
    finally:
        progress.close()
        if observer is not None:
            observer.abandon()      # a jam that raised: no partial trajectory is left
    summary = packing.summary()
    if args.output is not None:
        summary["file"] = str(args.output)
    failed = observer is not None and observer.error is not None
    if observer is not None and not failed:
        summary.update(trajectory=str(args.trajectory), frames=observer.frames)
    if threads:
        summary.update(threads=threads, engine="parallel engine" if 1 < threads and
                       fire.parallel_from <= params.N else
                       f"serial engine: the parallel one runs from N = {PARALLEL_FROM}"
                       if threads > 1 else "serial engine")
    shown = dict(summary, surface=shown_parameters(surface))
    emit(json.dumps(summary) if args.json else text_summary(shown, args.verbosity < 0))
    if failed:
        print(f"roughjam: error: {observer.error}", file=sys.stderr)
    if args.output is not None:         # after the summary: a failed write loses no result
        try:
            save_packing(args.output, packing, overwrite=args.overwrite)
        except (StorageError, FileExistsError) as e:
            print(f"roughjam: error: {e}", file=sys.stderr)
            return 1
    return 0 if packing.jammed and not failed else 1


@contextmanager
def numba_threads(threads: int | None):
    """numba's thread count set to ``threads`` (unchanged for None) for the block."""
    if threads is None:
        yield
        return
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        yield
    finally:
        numba.set_num_threads(before)
