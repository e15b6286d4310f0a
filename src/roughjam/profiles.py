"""Roughness profiles f(theta): the periodic surface modulation of a particle.

A profile is a frozen dataclass holding its parameters (``params``, float64)
and a compiled kernel ``(omega, params) -> (f, f', f'')`` that the pair kernels
call.  Every
profile has period pi in theta (so that h_ij = h_ji) and is bounded by
``max_f``, which sets the interaction range of a pair (see ``neighbours``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np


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

    ``params = (k, mu, eps, 1/eps, mu/k, mu k)`` with k = n / 2 pi, so that
    f = (mu/k) Tri(k omega), f' = mu Tri'(k omega), f'' = mu k Tri''(k omega).
    """
    t, dt, ddt = tri(params[0] * omega, params[2], params[3])
    return params[4] * t, params[1] * dt, params[5] * ddt


def _fail(name: str, allowed: str, value) -> None:
    raise ValueError(f"{name} must be {allowed} (got {value!r})")


@dataclass(frozen=True)
class TriangleSurface:
    """The paper's rough surface: f(theta) = mu (2 pi/n) Tri_eps(n theta/2 pi).

    n    -- number of asperities per pi of arc; even, >= 2
    mu   -- effective friction coefficient, max |f'|; finite, >= 0 (0 = smooth disks)
    eps  -- smoothing of the triangle's corners, in (0, 1/4]
    """

    n: int = 10000
    mu: float = 1.0
    eps: float = 0.1

    def __post_init__(self):
        if isinstance(self.n, bool) or not isinstance(self.n, (int, np.integer)):
            _fail("n", "an even integer >= 2", self.n)
        if self.n < 2 or self.n % 2:
            _fail("n", "an even integer >= 2", self.n)
        if not (isinstance(self.mu, (int, float, np.floating)) and math.isfinite(self.mu)
                and self.mu >= 0):
            _fail("mu", "a finite number >= 0", self.mu)
        if not (isinstance(self.eps, (int, float, np.floating)) and 0 < self.eps <= 0.25):
            _fail("eps", "a number in (0, 0.25]", self.eps)
        object.__setattr__(self, "n", int(self.n))
        object.__setattr__(self, "mu", float(self.mu))
        object.__setattr__(self, "eps", float(self.eps))

    @property
    def params(self) -> np.ndarray:
        """Kernel parameters (k, mu, eps, 1/eps, mu/k, mu k), k = n/2 pi, as float64."""
        k = self.n / (2.0 * math.pi)
        return np.array([k, self.mu, self.eps, 1.0 / self.eps, self.mu / k, self.mu * k])

    @property
    def max_f(self) -> float:
        """Roughness amplitude max f = mu (2 pi/n)(1/4 - eps/2); min f = -max f."""
        return self.mu * (2.0 * math.pi / self.n) * (0.25 - 0.5 * self.eps)

    @property
    def smooth(self) -> bool:
        """True when mu = 0: the model is exactly harmonic disks."""
        return self.mu == 0.0

    def f(self, theta):
        """Vectorised f(theta), f'(theta), f''(theta) (for plots and tests)."""
        theta = np.asarray(theta, dtype=np.float64)
        out = np.array([triangle_kernel(t, self.params) for t in theta.ravel()])
        return tuple(out[:, k].reshape(theta.shape) for k in range(3))


def smooth_disks() -> TriangleSurface:
    """Frictionless harmonic disks (mu = 0; n and eps are irrelevant)."""
    return TriangleSurface(n=2, mu=0.0, eps=0.25)
