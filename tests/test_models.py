"""The model registry: every model is reached through one table and declares what it can do;
a path that a model does not support refuses it in one line."""
import gsd.hoomd
import numpy as np
import pytest

import roughjam as rj
from roughjam import models
from roughjam.cli import main
from roughjam.bumpy import BumpyModel
from roughjam.coulomb import CoulombModel
from roughjam.export import write_gsd, write_xyz
from roughjam.storage import load_packing, save_packing

from helpers import random_configuration

EVERY = [rj.TriangleSurface(n=10, mu=1.0, eps=0.1), rj.SineSurface(n=10, mu=0.5),
         CoulombModel(mu=0.5), BumpyModel(n=10, mu=1.0)]


@pytest.fixture(scope="module")
def coulomb_file(tmp_path_factory):
    p = rj.jam(CoulombModel(mu=0.5), rj.JamParams(N=16), seed=0)
    assert p.jammed
    path = tmp_path_factory.mktemp("coulomb") / "c.h5"
    save_packing(path, p)
    return p, path


def test_the_registry_holds_every_model_under_its_file_name():
    assert [type(m) for m in EVERY] == list(models.MODELS.values())
    for m in EVERY:
        assert models.model_class(m.key) is type(m)
        assert models.from_attrs(m.to_attrs()) == m
        assert set(m.CAPABILITIES) <= set(models.CAPABILITY)
        assert m.RELAXATIONS
    with pytest.raises(ValueError, match="model must be one of 'triangle', 'sine', 'coulomb', "
                                         "'bumpy'"):
        models.model_class("lumpy")


def test_a_missing_capability_is_one_line_naming_the_models_that_have_it():
    with pytest.raises(models.ModelError) as e:
        models.require(CoulombModel(mu=1.0), "mechanics")
    assert str(e.value) == ("the coulomb model does not support mechanics (the Hessian, "
                            "modes and moduli); models that do: triangle, sine")
    models.require(EVERY[0], "mechanics")


@pytest.mark.parametrize("model", EVERY, ids=lambda m: m.key)
def test_every_model_gives_its_contacts_and_analysis(model):
    p = rj.jam(model, rj.JamParams(N=16), seed=1)
    assert p.jammed
    ct = models.contacts(model, p.config)
    a = models.analyse(model, p.config)
    np.testing.assert_array_equal(ct.i, a.contacts.i)
    np.testing.assert_array_equal(ct.f_n, a.contacts.f_n)
    assert a.measurements.n_contacts == p.analysis.measurements.n_contacts


def test_a_coulomb_packing_exports_with_its_contacts_and_forces(coulomb_file, tmp_path, capsys):
    p, path = coulomb_file
    assert main(["export", str(path), "-o", str(tmp_path / "c.gsd")]) == 0
    assert main(["export", str(path), "-o", str(tmp_path / "c.xyz")]) == 0
    with gsd.hoomd.open(tmp_path / "c.gsd") as f:
        frame = f[0]
    ct = p.analysis.contacts
    assert frame.bonds.N == len(ct) > 0
    np.testing.assert_array_equal(frame.bonds.group, np.c_[ct.i, ct.j])
    np.testing.assert_array_equal(frame.log["bonds/f_n"], ct.f_n)
    assert frame.log["roughjam/model_id"][0] == list(models.MODELS).index("coulomb")
    np.testing.assert_allclose(frame.particles.diameter, 2 * p.config.radii, rtol=1e-7)
    assert write_xyz(load_packing(path), tmp_path / "d.xyz").is_file()
    assert write_gsd(load_packing(path), tmp_path / "d.gsd").is_file()


def test_a_coulomb_jam_writes_its_trajectory(tmp_path, capsys):
    traj = tmp_path / "ct.gsd"
    assert main(["jam", "--model", "coulomb", "--mu", "0.5", "--N", "16",
                 "--trajectory", str(traj), "--every", "1000"]) == 0
    with gsd.hoomd.open(traj) as f:
        assert len(f) >= 3 and f[len(f) - 1].bonds.N > 0


def test_pressure_of_a_coulomb_packing_is_one_line(coulomb_file, tmp_path, capsys):
    _, path = coulomb_file
    assert main(["pressure", str(path), "--p", "1e-4:1e-3:2", "-o", str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "coulomb model does not support pressure" in err
    assert not (tmp_path / "p").exists()


def test_mechanics_of_a_coulomb_packing_is_one_line(coulomb_file):
    from roughjam.mechanics import hessian, moduli

    p, _ = coulomb_file
    for call in (lambda: hessian(p.config, p.surface), lambda: moduli(p)):
        with pytest.raises(models.ModelError, match="coulomb model does not support mechanics"):
            call()


def test_the_hessian_of_coincident_centres_names_them():
    from roughjam.mechanics import hessian

    c = rj.minimise(random_configuration(N=16, phi=0.5), rj.smooth_disks())[1]
    pos = np.array(c.positions)
    pos[3] = pos[7]
    with pytest.raises(ValueError, match="3 and 7"):
        hessian(rj.Configuration(pos, c.angles, c.radii, c.box_length), rj.smooth_disks())
