"""The paper's rough surface: f(theta) = mu (2 pi/n) Tri_eps(n theta/2 pi)."""
from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass
from typing import ClassVar

import numba as nb
import numpy as np

from .. import checks
from .base import RoughModel, check_amplitude

TriangleParams = namedtuple("TriangleParams", "k mu eps inv_eps mu_over_k mu_k")
TriangleParams.__doc__ = "Kernel parameters of the triangle profile, k = n / 2 pi."


@nb.njit(cache=True, inline="always")
def tri(x, eps, inv_eps):
    """Smoothed triangle wave Tri_eps(x) of period 1 with its first two derivatives.

    Paper, Eq. for Tri_eps: on [0, 1)
      [0, eps):              -x^2/(2 eps) + 1/4 - eps/2
      [eps, 1/2 - eps):      -x + 1/4
      [1/2 - eps, 1/2 + eps): (x - 1/2)^2/(2 eps) - 1/4 + eps/2
      [1/2 + eps, 1 - eps):   x - 3/4
      [1 - eps, 1):          -(x - 1)^2/(2 eps) + 1/4 - eps/2
    Evaluated without branches through its symmetries Tri(x + 1/2) = -Tri(x)
    and Tri(1/4 + w) = -Tri(1/4 - w): with t = x mod 1/2, w = 1/4 - t, a = |w|
    and q = max(0, a - (1/4 - eps)),
      Tri = s sign(w) (a - q^2 / (2 eps)),  Tri' = -s (1 - q/eps),
      Tri'' = -s sign(w) [q > 0] / eps,      s = +1 on [0, 1/2), -1 on [1/2, 1).
    Returns (Tri, Tri', Tri''); q = 0 (|Tri'| = 1) exactly on the linear pieces.
    ``inv_eps`` = 1/eps.
    """
    t = x - np.floor(x)
    half = np.floor(2.0 * t)            # 0 on [0, 1/2), 1 on [1/2, 1)
    s = 1.0 - 2.0 * half
    t -= 0.5 * half
    w = 0.25 - t
    a = abs(w)
    q = max(0.0, a - (0.25 - eps))
    sw = s * math.copysign(1.0, w)
    curved = inv_eps if q > 0.0 else 0.0
    return sw * (a - 0.5 * q * q * inv_eps), -s * (1.0 - q * inv_eps), -sw * curved


@nb.njit(cache=True, inline="always")
def triangle_kernel(omega, params):
    """f(omega) = mu (2 pi / n) Tri_eps(n omega / 2 pi) with f' and f''.

    With k = n / 2 pi: f = (mu/k) Tri(k omega), f' = mu Tri'(k omega),
    f'' = mu k Tri''(k omega).
    """
    t, dt, ddt = tri(params[0] * omega, params[2], params[3])
    return params[4] * t, params[1] * dt, params[5] * ddt


@dataclass(frozen=True)
class TriangleSurface(RoughModel):
    """The paper's rough surface: f(theta) = mu (2 pi/n) Tri_eps(n theta/2 pi).

    Attributes:
        n: even, >= 2; f has period 2 pi/n, i.e. n asperities around the particle.
        mu: effective friction coefficient, max |f'|; finite, >= 0 (0 = smooth disks).
        eps: smoothing of the triangle's corners, in [1e-9, 1/4].
    """

    n: int = 10000
    mu: float = 1.0
    eps: float = 0.1

    key: ClassVar[str] = "triangle"
    PARAMS: ClassVar = TriangleParams             # the type of ``params``
    KERNEL: ClassVar = triangle_kernel            # (omega, TriangleParams) -> f, f', f''

    TITLE: ClassVar[str] = "triangle"
    FIELDS: ClassVar[dict] = {"n": int, "mu": float, "eps": float}
    REQUIRED: ClassVar[tuple] = ("n", "mu", "eps")
    HELP: ClassVar[dict] = {"n": "asperities: f has period 2 pi/n",
                            "mu": "effective friction coefficient max |f'|",
                            "eps": "smoothing of the triangle's corners"}
    CHECKS: ClassVar[dict] = {"n": checks.integer(lo=2, hi=2**53, even=True),
                              "mu": checks.number(lo=0.0),
                              "eps": checks.number(lo=1e-9, hi=0.25)}

    def __post_init__(self):
        checks.validate(self)
        check_amplitude(self)

    @property
    def params(self) -> TriangleParams:
        """(k, mu, eps, 1/eps, mu/k, mu k) with k = n / 2 pi."""
        k = self.n / (2.0 * math.pi)
        return TriangleParams(k, self.mu, self.eps, 1.0 / self.eps, self.mu / k, self.mu * k)

    @property
    def max_f(self) -> float:
        """Roughness amplitude max f = mu (2 pi/n)(1/4 - eps/2); min f = -max f."""
        return self.mu * (2.0 * math.pi / self.n) * (0.25 - 0.5 * self.eps)

    @property
    def max_slope(self) -> float:
        """max |f'| = mu, reached on the linear pieces."""
        return self.mu

    @property
    def smooth(self) -> bool:
        return self.mu == 0.0

    @property
    def label(self) -> str:
        return rf"triangle $n = {self.n:g}$, $\mu = {self.mu:g}$, $\varepsilon = {self.eps:g}$"

    @property
    def name(self) -> str:
        return f"n{self.n}_mu{checks.token(self.mu)}_eps{checks.token(self.eps)}"

    def f(self, theta):
        """Vectorised f(theta), f'(theta), f''(theta)."""
        theta = np.asarray(theta, dtype=np.float64)
        p = self.params
        out = np.array([triangle_kernel(t, p) for t in theta.ravel()]).reshape(-1, 3)
        return tuple(out[:, k].reshape(theta.shape) for k in range(3))

    def mobilised(self, fp):
        """|f'| = mu exactly on the linear pieces: there the contact is fully mobilised."""
        fp = np.asarray(fp)
        return np.abs(fp) >= self.mu if not self.smooth else np.zeros(fp.shape, bool)

    def stiffness(self, h_ref: float, r_min: float) -> float:
        """1 + mu^2 + h_ref mu n / (2 pi eps 2 r_min).

        A contact adds the stiffness 1 + (R f'/r)^2 <= 1 + mu^2 along x and, on a rounded
        corner, |h| |f''| / R = |h| mu n / (2 pi eps R) along the arc lengths, R >= 2 r_min.
        """
        corner = h_ref * self.mu * self.n / (2 * math.pi * self.eps * 2 * r_min)
        return 1.0 + self.mu**2 + corner

    def to_attrs(self) -> dict:
        return dict(model=self.key, n=self.n, mu=self.mu, eps=self.eps)
