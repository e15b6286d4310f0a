"""A model is a plug-in: a throwaway model and a throwaway surface, defined here and added
with ``models.register`` (what the one registry line does in the source), run through the
protocol, packing files, sweeps and the command line with no other change
(``docs/adding-a-model.md``)."""
import math
from collections import namedtuple
from dataclasses import dataclass
from typing import ClassVar

import numba as nb
import numpy as np
import pytest

import roughjam as rj
from roughjam import checks, models
from roughjam.fire import Fire, FireParams
from roughjam.surfaces import PROFILES, RoughModel
from roughjam.system import System

from helpers import run_cli


class FrictionlessFire:
    """A relaxation of the throwaway model: FIRE on the harmonic disks it stands for."""

    name = "fire"

    def __init__(self):
        self.fire = Fire(FireParams())

    def minimise(self, system, surface, floor=0.0, confirm=None):
        return self.fire.minimise(system, rj.smooth_disks(), floor)


@dataclass(frozen=True)
class Tagged:
    """Harmonic disks that carry a tag: a model with an engine and a field of its own."""

    tag: int = 0

    key: ClassVar[str] = "tagged"
    FIELDS: ClassVar[dict] = {"tag": int}
    REQUIRED: ClassVar[tuple] = ("tag",)
    TITLE: ClassVar[str] = "tagged"
    HELP: ClassVar[dict] = {"tag": "a label"}
    RELAXATIONS: ClassVar[tuple] = ("fire",)
    CAPABILITIES: ClassVar[frozenset] = frozenset({"export"})
    BASELINE: ClassVar[bool] = True
    CHECKS: ClassVar[dict] = {"tag": checks.integer(lo=0, hi=1000)}
    max_f, max_slope, smooth = 0.0, 0.0, True

    def __post_init__(self):
        checks.validate(self)

    @property
    def label(self):
        return f"tagged {self.tag}"

    @property
    def name(self):
        return f"tagged{self.tag}"

    def check_size(self, radius_small):
        pass

    def to_attrs(self):
        return dict(model=self.key, tag=self.tag)

    @classmethod
    def from_attrs(cls, attrs):
        return cls(tag=int(attrs["tag"]))


def _as_disks(model, config, *rest):
    return models.ROUGH.analyse(rj.smooth_disks(), config, *rest)


TAGGED = models.Plug(
    engine=lambda model, config, params, fire, lbfgs: (System(config, rj.smooth_disks(),
                                                              fire.skin), FrictionlessFire()),
    contacts=lambda model, config: models.ROUGH.contacts(rj.smooth_disks(), config),
    analyse=_as_disks, write_state=models.ROUGH.write_state, read_state=models.ROUGH.read_state)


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


@pytest.fixture
def registered():
    """The two models in the registry for one test (and out of it afterwards)."""
    saved = (dict(models.PLUGS), dict(models.MODELS), dict(PROFILES))
    models.register(Tagged, TAGGED)
    models.register(Squared)
    yield
    for table, old in zip((models.PLUGS, models.MODELS, PROFILES), saved):
        table.clear()
        table.update(old)


def test_a_registered_model_jams_saves_and_loads(registered, tmp_path):
    p = rj.jam(Tagged(tag=7), rj.JamParams(N=16), seed=0)
    assert p.jammed and p.summary()["model"] == "tagged" and p.summary()["tag"] == 7
    rj.save_packing(tmp_path / "t.h5", p)
    q = rj.load_packing(tmp_path / "t.h5")
    assert q.surface == Tagged(tag=7)
    np.testing.assert_array_equal(q.config.positions, p.config.positions)
    assert q.analysis.measurements == p.analysis.measurements
    with pytest.raises(models.ModelError, match="tagged model does not support mechanics"):
        models.require(q.surface, "mechanics")


def test_a_registered_model_is_on_the_command_line(registered, tmp_path):
    r = run_cli("jam", "--model", "tagged", "--tag", "3", "--N", "16", "-o", tmp_path / "t.h5")
    assert r.returncode == 0 and "model=tagged tag=3" in r.stdout, r.stderr
    r = run_cli("jam", "--model", "tagged", "--eps", "0.1", "--N", "16")
    assert r.returncode == 2 and "--eps is not a parameter of model 'tagged'" in r.stderr
    r = run_cli("jam", "--model", "tagged", "--tag", "3", "--N", "16", "--trajectory",
                tmp_path / "t.gsd")
    assert r.returncode == 2 and "tagged model does not support trajectory" in r.stderr


def test_a_registered_model_and_surface_sweep_into_their_own_columns(registered, tmp_path):
    from roughjam.sweep import collect, load_sweep

    f = tmp_path / "s.toml"
    f.write_text(f'output = "{tmp_path / "out"}"\nsamples = 2\n'
                 '[[grid]]\nmodel = "tagged"\ntag = [1, 2]\nN = 16\n'
                 '[[grid]]\nmodel = "squared"\nn = 10\nmu = 0.5\nN = 16\n')
    sweep = load_sweep(f)
    from roughjam.sweep import run_one
    for p, s in sweep.pending():
        run_one(p, s, sweep.path(p, s), sweep.params(p))
    table = collect(sweep)
    assert list(table.columns[:4]) == ["model", "tag", "n", "mu"] and "eps" not in table
    assert table["tag"].dtype.name == "Int64"
    assert sorted(table.model) == ["squared", "squared", "tagged", "tagged", "tagged", "tagged"]
    squared = table[table.model == "squared"]
    assert squared.tag.isna().all() and (squared.status == "jammed").all()


def test_a_registered_surface_runs_its_own_compiled_profile(registered):
    s = Squared(n=10, mu=0.5)
    p = rj.jam(s, rj.JamParams(N=16), seed=1, observer=lambda *a: None)
    assert p.jammed
    e = rj.evaluate(p.config, s)
    residual = np.sum(e.forces**2, axis=1) + (e.torques / p.config.radii) ** 2
    assert residual.max() < FireParams().tol
    ct = rj.contacts(p.config, s)
    omega = ((p.config.radii[ct.i] * p.config.angles[ct.i] + p.config.radii[ct.j] *
              p.config.angles[ct.j]) / (p.config.radii[ct.i] + p.config.radii[ct.j]))
    assert len(ct) and np.all(np.isfinite(omega))


def test_a_model_that_is_not_registered_is_one_line():
    with pytest.raises(TypeError, match="surface must be a model of roughjam.models, one of "
                                        "the models triangle, sine, coulomb"):
        rj.jam(Tagged(tag=1), rj.JamParams(N=16), seed=0)
    with pytest.raises(ValueError, match="registered already"):
        models.register(rj.TriangleSurface)
