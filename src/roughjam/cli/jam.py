"""``roughjam jam``: one packing by the paper's protocol."""
from __future__ import annotations

import json
import sys
from dataclasses import MISSING, fields
from pathlib import Path

from ..md import MdParams, md_stiffness
from ..models import DEFAULT, LEGACY, MODELS
from ..surfaces import PROFILES
from .usage import UsageError, emit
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


def add_parser(sub):
    p = sub.add_parser("jam", help="jam one packing with the paper's protocol")
    p.add_argument("--N", type=int, default=128, help="number of disks (default 128)")
    p.add_argument("--model", default=None, metavar="MODEL",
                   help=f"the interaction model: {', '.join(MODELS)} (default triangle, the "
                        "paper's rough surface)")
    p.add_argument("--profile", default=None, choices=list(PROFILES),
                   help="the same choice as --model for the rough surfaces (older commands)")
    for name, (kind, classes) in model_fields().items():
        what = classes[0].HELP.get(name, "parameter")
        defaults = ", ".join(f"{c.key} {_default(c, name)}" for c in classes)
        p.add_argument(f"--{name.replace('_', '-')}", dest=name, type=kind, default=None,
                       help=f"{'/'.join(c.key for c in classes)}: {what} (default: {defaults})")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--radius-small", type=float, default=0.5)
    p.add_argument("--radius-large", type=float, default=0.7)
    p.add_argument("--dphi", type=float, default=1e-4)
    p.add_argument("--rattler-threshold", type=int, default=2)
    p.add_argument("--minimise-fully", action="store_true",
                   help="run every minimisation to the tolerance, as the paper words it "
                        "(default: an unjammed one stops once V/N < v_low)")
    p.add_argument("--minimiser", default="fire",
                   help="fire (the paper's, default), lbfgs (L-BFGS, finished by FIRE) or md "
                        "(damped molecular dynamics, the Coulomb baseline's; rough models)")
    for f in fields(MdParams):
        p.add_argument(f"--md-{f.name.replace('_', '-')}", dest=f"md_{f.name}",
                       type=type(f.default), default=None,
                       help=f"with --minimiser md: {MdParams.HELP[f.name]} (default {f.default:g})")
    p.add_argument("-o", "--output", type=Path, help="HDF5 file to write the packing to")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --output file")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    add_trajectory_arguments(p)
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


def run(args) -> int:
    from ..files import StorageError
    from ..fire import FireParams
    from ..protocol import JamParams, check_jam, jam
    from ..storage import save_packing

    check_output(args.output)
    check_distinct(output=args.output, trajectory=args.trajectory)
    if args.output is not None and args.output.exists() and not args.overwrite:
        raise UsageError(f"--output {args.output} exists; pass --overwrite to replace it")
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
    progress = JamProgress(params.phi_start)
    try:
        packing = jam(surface, params, args.seed, FireParams(), progress, observer=observer,
                      md=md)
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
