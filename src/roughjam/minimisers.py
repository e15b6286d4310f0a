"""The minimisers by name, and ``minimise``, the one-call interface."""
from __future__ import annotations

from . import checks
from .fire import Fire, FireParams
from .lbfgs import Lbfgs, LbfgsParams
from .model import Configuration
from .result import MinimiseResult
from .surfaces import Surface
from .system import System

MINIMISERS = (Fire.name, Lbfgs.name)


def make_minimiser(minimiser: str = "fire", fire: FireParams = FireParams(),
                   lbfgs: LbfgsParams = LbfgsParams()) -> Fire | Lbfgs:
    """``Fire(fire)`` for "fire"; ``Lbfgs(lbfgs, Fire(fire))`` for "lbfgs"."""
    if minimiser == Fire.name:
        return Fire(fire)
    if minimiser == Lbfgs.name:
        return Lbfgs(lbfgs, Fire(fire))
    raise ValueError(f"minimiser must be {' or '.join(map(repr, MINIMISERS))} (got {minimiser!r})")


def minimise(config: Configuration, surface: Surface, minimiser: str = "fire",
             fire: FireParams = FireParams(),
             lbfgs: LbfgsParams = LbfgsParams()) -> tuple[MinimiseResult, Configuration]:
    """Minimise V_N of ``config`` on ``surface``; returns (result, final configuration).

    Args:
        minimiser: "fire" (FIRE 2.0) or "lbfgs" (L-BFGS, finished by FIRE).
    """
    checks.kind("config", config, Configuration, "a Configuration")
    checks.kind("surface", surface, Surface, "a rough surface (roughjam.surfaces.Surface, e.g. "
                "rj.smooth_disks()); the other models relax in rj.jam")
    checks.kind("fire", fire, FireParams, "a FireParams")
    checks.kind("lbfgs", lbfgs, LbfgsParams, "an LbfgsParams")
    m = make_minimiser(minimiser, fire, lbfgs)
    system = System(config, surface, fire.skin)
    result = m.minimise(system, surface)
    return result, system.config
