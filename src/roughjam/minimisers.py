"""The minimisers by name, and ``minimise``, the one-call interface."""
from __future__ import annotations

from . import checks
from .fire import Fire, FireParams
from .lbfgs import Lbfgs, LbfgsParams
from .md import DampedMd, MdParams
from .model import Configuration
from .result import MinimiseResult
from .surfaces import Surface
from .system import System

MINIMISERS = (Fire.name, Lbfgs.name, DampedMd.name)


def make_minimiser(minimiser: str = "fire", fire: FireParams = FireParams(),
                   lbfgs: LbfgsParams = LbfgsParams(),
                   md: MdParams = MdParams()) -> Fire | Lbfgs | DampedMd:
    """``Fire(fire)`` for "fire"; ``Lbfgs(lbfgs, Fire(fire))`` for "lbfgs"; ``DampedMd(md)``
    for "md"."""
    if minimiser == Fire.name:
        return Fire(fire)
    if minimiser == Lbfgs.name:
        return Lbfgs(lbfgs, Fire(fire))
    if minimiser == DampedMd.name:
        return DampedMd(md)
    raise ValueError(f"minimiser must be {' or '.join(map(repr, MINIMISERS))} (got {minimiser!r})")


def minimise(config: Configuration, surface: Surface, minimiser: str = "fire",
             fire: FireParams = FireParams(),
             lbfgs: LbfgsParams = LbfgsParams(),
             md: MdParams = MdParams()) -> tuple[MinimiseResult, Configuration]:
    """Minimise V_N of ``config`` on ``surface``; returns (result, final configuration).

    Args:
        minimiser: "fire" (FIRE 2.0), "lbfgs" (L-BFGS, finished by FIRE) or "md" (damped
            molecular dynamics, ``md.DampedMd``: stops on the kinetic energy, not on FIRE's
            residual tolerance).
    """
    checks.kind("config", config, Configuration, "a Configuration")
    checks.kind("surface", surface, Surface, "a rough surface (roughjam.surfaces.Surface, e.g. "
                "rj.smooth_disks()); the other models relax in rj.jam")
    checks.kind("fire", fire, FireParams, "a FireParams")
    checks.kind("lbfgs", lbfgs, LbfgsParams, "an LbfgsParams")
    checks.kind("md", md, MdParams, "an MdParams")
    m = make_minimiser(minimiser, fire, lbfgs, md)
    system = System(config, surface, fire.skin)
    result = m.minimise(system, surface)
    return result, system.config
