"""A throwaway rough surface with its own compiled profile, registered at run time and
jammed, evaluated, saved, read into a results row and named in a sweep file: ``python plugin_surface.py FOLDER`` prints "ok".

Run by ``test_plugins.py`` in a process with a numba cache of its own."""
import math
import sys
from collections import namedtuple
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numba as nb
import numpy as np

import roughjam as rj
from roughjam import checks, models
from roughjam.surfaces import RoughModel

SquareParams = namedtuple("SquareParams", "n mu_over_n mu mu_n")


@nb.njit(inline="always")
def square_kernel(omega, params):
    """f = (mu / 2n) cos^2(n omega), f' = -mu cos sin, f'' = -mu n (cos^2 - sin^2)."""
    c, s = math.cos(params[0] * omega), math.sin(params[0] * omega)
    return 0.5 * params[1] * c * c, -params[2] * c * s, -params[3] * (c * c - s * s)


@dataclass(frozen=True)
class Squared(RoughModel):
    """f = (mu / 2n) cos^2(n theta): slope at most mu / 2."""

    n: int = 10
    mu: float = 1.0

    key: ClassVar[str] = "squared"
    TITLE: ClassVar[str] = "squared"
    PARAMS: ClassVar = SquareParams
    KERNEL: ClassVar = square_kernel
    FIELDS: ClassVar[dict] = {"n": int, "mu": float}
    REQUIRED: ClassVar[tuple] = ("n", "mu")
    HELP: ClassVar[dict] = {}
    CHECKS: ClassVar[dict] = {"n": checks.integer(lo=2, hi=2**53, even=True),
                              "mu": checks.number(lo=0.0)}

    def __post_init__(self):
        checks.validate(self)

    @property
    def params(self):
        return SquareParams(float(self.n), self.mu / self.n, self.mu, self.mu * self.n)

    @property
    def max_f(self):
        return 0.5 * self.mu / self.n

    @property
    def max_slope(self):
        return 0.5 * self.mu

    @property
    def smooth(self):
        return self.mu == 0.0

    @property
    def label(self):
        return f"squared n = {self.n}"

    @property
    def name(self):
        return f"sq_n{self.n}_mu{checks.token(self.mu)}"

    def f(self, theta):
        theta = np.asarray(theta, float)
        c, s = np.cos(self.n * theta), np.sin(self.n * theta)
        return 0.5 * self.mu / self.n * c * c, -self.mu * c * s, -self.mu * self.n * (c * c - s * s)

    def mobilised(self, fp):
        return np.zeros(np.shape(fp), bool)

    def stiffness(self, h_ref, r_min):
        return 1.0 + self.mu**2 + h_ref * self.mu * self.n / r_min

    def to_attrs(self):
        return dict(model=self.key, n=self.n, mu=self.mu)




def main(folder: Path) -> None:
    from roughjam.sweep import load_sweep, read_row

    models.register(Squared)
    s = Squared(n=10, mu=0.5)
    p = rj.jam(s, rj.JamParams(N=16), seed=1, observer=lambda *a: None)
    assert p.jammed, p.reason
    e = rj.evaluate(p.config, s)
    residual = np.sum(e.forces**2, axis=1) + (e.torques / p.config.radii) ** 2
    assert residual.max() < rj.FireParams().tol
    theta = np.linspace(0, np.pi, 7)
    from roughjam.kernels import profile

    @nb.njit
    def compiled(t, params):
        return profile(t, params)

    for t in theta:
        assert np.allclose(compiled(t, s.params), [x for x in s.f(np.array(t))], rtol=0,
                           atol=1e-15)
    rj.save_packing(folder / "s.h5", p)
    assert rj.load_packing(folder / "s.h5").surface == s
    f = folder / "s.toml"
    f.write_text(f'output = "{folder / "out"}"\nsamples = 1\n'
                 '[[grid]]\nmodel = "squared"\nn = 10\nmu = [0.5, 1.0]\nN = 16\n')
    sweep = load_sweep(f)
    assert [q.surface for q in sweep.points] == [s, Squared(n=10, mu=1.0)]
    row = read_row(folder / "s.h5", folder)
    assert row["model"] == "squared" and row["n"] == 10 and "eps" not in row
    print("ok")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
