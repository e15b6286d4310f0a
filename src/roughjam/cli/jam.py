"""``roughjam jam``: one packing by the paper's protocol."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ..surfaces import PROFILES, surface_class
from . import coulomb
from .usage import UsageError, emit
from .export import add_trajectory_arguments, trajectory_observer
from .paths import check_output
from .progress import JamProgress


def add_parser(sub):
    p = sub.add_parser("jam", help="jam one packing with the paper's protocol")
    p.add_argument("--N", type=int, default=128, help="number of disks (default 128)")
    p.add_argument("--profile", default="triangle",
                   help=f"surface model: {', '.join(PROFILES)} (default triangle)")
    fields = {}
    for cls in PROFILES.values():
        for name, kind in cls.FIELDS.items():
            fields.setdefault(name, (kind, []))[1].append(cls)
    for name, (kind, classes) in fields.items():
        defaults = ", ".join(f"{c.profile} {getattr(c(), name)}" for c in classes)
        p.add_argument(f"--{name}", type=kind, default=None,
                       help=f"surface parameter (default: {defaults})")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--radius-small", type=float, default=0.5)
    p.add_argument("--radius-large", type=float, default=0.7)
    p.add_argument("--dphi", type=float, default=1e-4)
    p.add_argument("--rattler-threshold", type=int, default=2)
    p.add_argument("--minimise-fully", action="store_true",
                   help="run every minimisation to the tolerance, as the paper words it "
                        "(default: an unjammed one stops once V/N < v_low)")
    p.add_argument("--minimiser", default="fire",
                   help="fire (the paper's, default) or lbfgs (L-BFGS, finished by FIRE)")
    p.add_argument("-o", "--output", type=Path, help="HDF5 file to write the packing to")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --output file")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    add_trajectory_arguments(p)
    coulomb.add_arguments(p)
    return p


def surface_from_args(args):
    """The surface named by --profile with the parameters given (its defaults otherwise),
    or with --model coulomb the Coulomb model."""
    options = {k for c in PROFILES.values() for k in c.FIELDS}
    if args.model == "coulomb":
        return coulomb.model_from_args(args, options)
    coulomb.rough_only(args)
    cls = surface_class(args.profile)
    others = sorted({k for c in PROFILES.values() for k in c.FIELDS} - set(cls.FIELDS))
    for name in others:
        if getattr(args, name) is not None:
            raise UsageError(f"--{name} is not a parameter of profile {cls.profile!r} "
                             f"(its parameters: {', '.join(cls.FIELDS)})")
    given = {k: getattr(args, k) for k in cls.FIELDS if getattr(args, k) is not None}
    return cls(**given)


def shown_parameters(surface) -> dict:
    """The model's parameters for the summary line: its profile, the required ones and those
    that differ from their defaults (a triangle or a sine shows them all)."""
    from dataclasses import MISSING, fields

    required = getattr(surface, "REQUIRED", None)
    attrs = surface.to_attrs()
    keep = {"profile"} | {f.name for f in fields(surface)
                          if required is None or f.name in required or f.default is MISSING
                          or attrs[f.name] != f.default}
    return {k: v for k, v in attrs.items() if k in keep}


def text_summary(s: dict) -> str:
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
    lines.append(f"  {s['steps']} steps, {s['flips']} flips, {work}, {s['wall_time']:.2f} s")
    lines += [f"  warning: {w}" for w in s["warnings"]]
    if s.get("file"):
        lines.append(f"  output: {s['file']}")
    return "\n".join(lines)


def run(args) -> int:
    from ..files import StorageError
    from ..fire import FireParams
    from ..protocol import JamParams, check_jam, jam
    from ..storage import save_packing

    check_output(args.output)
    if args.output is not None and args.output.exists() and not args.overwrite:
        raise UsageError(f"--output {args.output} exists; pass --overwrite to replace it")
    try:
        surface = surface_from_args(args)
        params = JamParams(N=args.N, radius_small=args.radius_small,
                           radius_large=args.radius_large, dphi=args.dphi,
                           rattler_threshold=args.rattler_threshold,
                           stop_below_window=not args.minimise_fully,
                           minimiser=args.minimiser)
        check_jam(surface, params, args.seed)
    except ValueError as e:
        raise UsageError(str(e)) from None
    observer = trajectory_observer(args, surface)
    progress = JamProgress(params.phi_start)
    try:
        packing = jam(surface, params, args.seed, FireParams(), progress, observer=observer)
    finally:
        progress.close()
        if observer is not None:
            observer.abandon()      # a jam that raised: no partial trajectory is left
    summary = packing.summary()
    if args.output is not None:
        summary["file"] = str(args.output)
    shown = dict(summary, surface=shown_parameters(surface))
    emit(json.dumps(summary) if args.json else text_summary(shown))
    failed = observer is not None and observer.error is not None
    if failed:
        print(f"roughjam: error: {observer.error}", file=sys.stderr)
    if args.output is not None:         # after the summary: a failed write loses no result
        try:
            save_packing(args.output, packing, overwrite=args.overwrite)
        except (StorageError, FileExistsError) as e:
            print(f"roughjam: error: {e}", file=sys.stderr)
            return 1
    return 0 if packing.jammed and not failed else 1
