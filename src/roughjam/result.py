"""The outcome of a minimisation, shared by every minimiser."""
from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum


class Status(IntEnum):
    """Why a minimisation stopped (the compiled loops return these values)."""

    CONVERGED = 0       #: max residual below the tolerance
    MAX_ITER = 1        #: iteration (or evaluation) cap reached
    LIST_FULL = 2       #: the pair list overflowed (handled inside; never returned to users)
    NOT_FINITE = 3      #: non-finite energy or force
    BELOW_FLOOR = 4     #: stopped early once the energy fell below the floor: not a minimum
    STALLED = 5         #: L-BFGS found no descent (handed over to FIRE; never returned)

    @property
    def message(self) -> str:
        return MESSAGES[self]


MESSAGES = {Status.CONVERGED: "converged", Status.MAX_ITER: "iteration cap reached",
            Status.LIST_FULL: "pair list full", Status.NOT_FINITE: "non-finite energy or force",
            Status.BELOW_FLOOR: "energy below the floor", Status.STALLED: "no descent direction"}

# plain ints for the compiled loops
CONVERGED, MAX_ITER, LIST_FULL, NOT_FINITE, BELOW_FLOOR, STALLED = (int(s) for s in Status)


@dataclass(frozen=True)
class MinimiseResult:
    """Outcome of one minimisation (compare scipy's OptimizeResult).

    Attributes:
        status: why it stopped; ``converged`` iff CONVERGED.
        fire_steps: FIRE steps taken.
        lbfgs_evaluations: force evaluations of L-BFGS (0 with FIRE alone).
        energy: final V_N.
        max_residual: final max_i |F_i|^2 + (tau_i / R_i)^2.
        md_steps: damped-MD steps (the Coulomb model's relaxation; 0 otherwise).
    """

    status: Status
    fire_steps: int
    lbfgs_evaluations: int
    energy: float
    max_residual: float
    md_steps: int = 0

    @property
    def converged(self) -> bool:
        return self.status == Status.CONVERGED

    @property
    def message(self) -> str:
        return self.status.message

    @property
    def iterations(self) -> int:
        """FIRE steps, L-BFGS evaluations and MD steps: the force evaluations of the run."""
        return self.fire_steps + self.lbfgs_evaluations + self.md_steps
