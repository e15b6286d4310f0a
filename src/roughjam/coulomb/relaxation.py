"""The Coulomb model's relaxation as the protocol takes it: ``engine`` and ``DampedMD``."""
from __future__ import annotations

from typing import ClassVar

from ..model import Configuration
from ..result import MinimiseResult, Status
from .params import CoulombModel
from .workspace import CoulombWorkspace


class DampedMD:
    """The minimiser of a Coulomb jam: ``CoulombWorkspace.minimise`` as a MinimiseResult."""

    name: ClassVar[str] = "md"

    def minimise(self, system: "CoulombWorkspace", surface, floor: float = 0.0,
                 confirm: bool | None = None) -> MinimiseResult:
        r = system.minimise(surface, floor)
        return MinimiseResult(Status(r.status), 0, 0, r.energy, r.max_residual, r.iterations)


def engine(model: CoulombModel, config: Configuration, params, fire=None, lbfgs=None):
    """(state, minimiser) for ``protocol.jam``: a CoulombWorkspace and DampedMD (FIRE's
    and L-BFGS's parameters do not apply)."""
    if params.minimiser not in model.RELAXATIONS:
        raise ValueError(f"minimiser must be 'fire' for the coulomb model, which relaxes "
                         f"by damped MD (got {params.minimiser!r})")
    return CoulombWorkspace(config, model), DampedMD()
