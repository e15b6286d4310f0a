"""A smooth profile without linear pieces: f(theta) = (mu/n) cos(n theta)."""
from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass
from typing import ClassVar

import numba as nb
import numpy as np

from .. import checks
from .base import RoughModel, check_amplitude

SineParams = namedtuple("SineParams", "n mu_over_n mu mu_n")
SineParams.__doc__ = "Kernel parameters of the sine profile."


@nb.njit(cache=True, inline="always")
def sine_kernel(omega, params):
    """f = (mu/n) cos(n omega), f' = -mu sin(n omega), f'' = -mu n cos(n omega)."""
    c = math.cos(params[0] * omega)
    s = math.sin(params[0] * omega)
    return params[1] * c, -params[2] * s, -params[3] * c


@dataclass(frozen=True)
class SineSurface(RoughModel):
    """f(theta) = (mu/n) cos(n theta): period 2 pi/n, maximal slope mu, no linear piece.

    |f'| reaches mu only at isolated angles, so no contact is fully mobilised (n_m = 0).

    Attributes:
        n: even, >= 2 (so that f has period pi); n asperities around the particle.
        mu: maximal slope max |f'|; finite, >= 0 (0 = smooth disks).
    """

    n: int = 10000
    mu: float = 1.0

    key: ClassVar[str] = "sine"
    PARAMS: ClassVar = SineParams                 # the type of ``params``
    KERNEL: ClassVar = sine_kernel                # (omega, SineParams) -> f, f', f''

    TITLE: ClassVar[str] = "sine"
    FIELDS: ClassVar[dict] = {"n": int, "mu": float}
    REQUIRED: ClassVar[tuple] = ("n", "mu")
    HELP: ClassVar[dict] = {"n": "f has period 2 pi/n", "mu": "max |f'|"}
    CHECKS: ClassVar[dict] = {"n": checks.integer(lo=2, hi=2**53, even=True),
                              "mu": checks.number(lo=0.0)}

    def __post_init__(self):
        checks.validate(self)
        check_amplitude(self)

    @property
    def params(self) -> SineParams:
        return SineParams(float(self.n), self.mu / self.n, self.mu, self.mu * self.n)

    @property
    def max_f(self) -> float:
        """max |f| = mu / n."""
        return self.mu / self.n

    @property
    def max_slope(self) -> float:
        return self.mu

    @property
    def smooth(self) -> bool:
        return self.mu == 0.0

    @property
    def label(self) -> str:
        return rf"sine $n = {self.n:g}$, $\mu = {self.mu:g}$"

    @property
    def name(self) -> str:
        return f"sine_n{self.n}_mu{checks.token(self.mu)}"

    def f(self, theta):
        """Vectorised f(theta), f'(theta), f''(theta)."""
        theta = np.asarray(theta, dtype=np.float64)
        x = self.n * theta
        return (self.mu / self.n) * np.cos(x), -self.mu * np.sin(x), -self.mu * self.n * np.cos(x)

    def mobilised(self, fp):
        """Never: |f'| = mu only at isolated angles, where the contact still rolls."""
        return np.zeros(np.shape(fp), bool)

    def stiffness(self, h_ref: float, r_min: float) -> float:
        """1 + mu^2 + h_ref mu n / (2 r_min): |f''| <= mu n."""
        return 1.0 + self.mu**2 + h_ref * self.mu * self.n / (2 * r_min)

    def to_attrs(self) -> dict:
        return dict(model=self.key, n=self.n, mu=self.mu)
