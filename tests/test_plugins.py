"""A model is a plug-in: a throwaway model (here) and a throwaway surface with its own
compiled profile (``plugin_surface.py``), added with ``models.register`` (what the one
registry line does in the source), run through the protocol, packing files, sweeps and the
command line with no other change (``docs/adding-a-model.md``)."""
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

import roughjam as rj
from roughjam import checks, models
from roughjam.fire import Fire, FireParams
from roughjam.surfaces import PROFILES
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
    PERTURBATIVE: ClassVar[bool] = False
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


@pytest.fixture
def registered():
    """The throwaway model in the registry for one test (and out of it afterwards)."""
    saved = (dict(models.PLUGS), dict(models.MODELS), dict(PROFILES))
    models.register(Tagged, TAGGED)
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


def test_a_registered_model_sweeps_into_its_own_columns(registered, tmp_path):
    from roughjam.sweep import collect, load_sweep, run_one

    f = tmp_path / "s.toml"
    f.write_text(f'output = "{tmp_path / "out"}"\nsamples = 2\n'
                 '[[grid]]\nmodel = "tagged"\ntag = [1, 2]\nN = 16\n'
                 '[[grid]]\nmodel = "sine"\nn = 10\nmu = 0.5\nN = 16\n')
    sweep = load_sweep(f)
    for p, s in sweep.pending():
        run_one(p, s, sweep.path(p, s), sweep.params(p))
    table = collect(sweep)
    assert list(table.columns[:4]) == ["model", "n", "mu", "tag"] and "eps" not in table
    assert table["tag"].dtype.name == "Int64"
    assert sorted(table.model) == ["sine", "sine", "tagged", "tagged", "tagged", "tagged"]
    sine = table[table.model == "sine"]
    assert sine.tag.isna().all() and (table.status == "jammed").all()


@pytest.mark.slow
def test_a_registered_surface_runs_its_own_compiled_profile(tmp_path):
    """In a process of its own with a cache of its own: numba's cache index of a loop
    lists every type it was compiled for, and a type defined in a test module would make
    that index unreadable to every other process."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=os.pathsep.join([str(Path(__file__).parent),
                                           os.environ.get("PYTHONPATH", "")]))
    r = subprocess.run([sys.executable, str(Path(__file__).parent / "plugin_surface.py"),
                        str(tmp_path)], env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stdout + r.stderr


def test_a_model_that_is_not_registered_is_one_line():
    with pytest.raises(TypeError, match="surface must be a model of roughjam.models, one of "
                                        "the models triangle, sine, coulomb"):
        rj.jam(Tagged(tag=1), rj.JamParams(N=16), seed=0)
    with pytest.raises(ValueError, match="registered already"):
        models.register(rj.TriangleSurface)
