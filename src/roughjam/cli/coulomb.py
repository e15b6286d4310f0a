"""``roughjam jam --model coulomb``: the Coulomb-friction baseline on the command line.

The options of ``roughjam jam`` that apply (--N, --mu, --seed, --radius-small,
--radius-large, --dphi, --rattler-threshold, --minimise-fully, -o, --json) keep their
meaning; the surface's other parameters (--n, --eps, --profile) do not apply.
"""
from __future__ import annotations

from ..coulomb import CoulombModel
from .usage import UsageError

MODELS = ("rough", "coulomb")
OPTIONS = {"k_t": "k_t / k_n", "damping": "viscous damping b of the translations",
           "damping_rot": "damping b_r of the rotations (torque -b_r R_i^2 omega_i)",
           "local_damping": "Cundall's local damping alpha in [0, 1)", "dt": "MD time step"}


def add_arguments(p) -> None:
    """--model and the Coulomb model's own options on the ``jam`` parser ``p``."""
    d = CoulombModel(mu=0.0)
    p.add_argument("--model", default="rough", choices=MODELS,
                   help="rough (rough disks, the default) or coulomb (frictional disks with "
                        "Cundall-Strack springs, relaxed by damped MD)")
    for name, what in OPTIONS.items():
        p.add_argument(f"--{name.replace('_', '-')}", type=float, default=None,
                       help=f"coulomb: {what} (default {getattr(d, name):g})")


def model_from_args(args, surface_options) -> CoulombModel:
    """The CoulombModel the arguments ask for (UsageError for a rough surface's options)."""
    given = [k for k in surface_options if k != "mu" and getattr(args, k) is not None]
    if given or args.profile != "triangle":
        raise UsageError(f"--{given[0] if given else 'profile'} does not apply to --model "
                         "coulomb (its parameters: --mu, " +
                         ", ".join(f"--{k.replace('_', '-')}" for k in OPTIONS) + ")")
    values = {k: getattr(args, k) for k in OPTIONS if getattr(args, k) is not None}
    return CoulombModel(mu=1.0 if args.mu is None else args.mu, **values)


def rough_only(args) -> None:
    """Refuse the Coulomb model's options without --model coulomb."""
    for k in OPTIONS:
        if getattr(args, k) is not None:
            raise UsageError(f"--{k.replace('_', '-')} needs --model coulomb")
