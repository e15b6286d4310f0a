"""A Configuration with the tangential state of its contacts (the Coulomb model's packings)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Configuration


def _frozen(a, dtype) -> np.ndarray:
    a = np.array(a, dtype=dtype)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class CoulombConfiguration(Configuration):
    """A Configuration with the tangential state of its contacts.

    pairs -- (M, 2) int64 particle indices i < j of the contacts with xi != 0, sorted
    xi    -- (M,) their tangential spring displacements (absent pairs: xi = 0)
    """

    pairs: np.ndarray = None
    xi: np.ndarray = None

    def __post_init__(self):
        super().__post_init__()
        pairs = _frozen(np.zeros((0, 2)) if self.pairs is None else self.pairs, np.int64)
        xi = _frozen(np.zeros(0) if self.xi is None else self.xi, np.float64)
        if pairs.ndim != 2 or pairs.shape[1] != 2 or xi.shape != (pairs.shape[0],):
            raise ValueError(f"pairs must have shape (M, 2) and xi (M,) (got {pairs.shape}, "
                             f"{xi.shape})")
        if len(xi) and (pairs.min() < 0 or pairs.max() >= self.N
                        or np.any(pairs[:, 0] >= pairs[:, 1]) or not np.all(np.isfinite(xi))):
            raise ValueError("pairs must be index pairs i < j < N with finite xi")
        object.__setattr__(self, "pairs", pairs)
        object.__setattr__(self, "xi", xi)

    @property
    def state(self) -> dict:
        """{(i, j): xi} (for comparisons)."""
        return {(int(i), int(j)): float(x) for (i, j), x in zip(self.pairs, self.xi)}
