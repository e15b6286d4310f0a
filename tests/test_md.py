"""Damped MD as a relaxation of the rough models (``minimiser = "md"``, ``roughjam.md``)."""
import math

import numpy as np
import pytest

import roughjam as rj
from roughjam.analysis import analyse
from roughjam.coulomb import CoulombModel
from roughjam.md import DampedMd, MdParams
from roughjam.protocol import JamParams, check_jam, jam
from roughjam.storage import load_packing, save_packing, stored_md
from roughjam.system import System

from helpers import random_configuration, run_cli

ROUGH = rj.TriangleSurface(n=10, mu=1.0, eps=0.1)


def energy(system, surface):
    """V + K of the system now (V from the pair kernels, K with m = pi R^2, I = m R^2 / 2)."""
    m = math.pi * system.radii ** 2
    v = system.vel
    K = 0.5 * np.sum(m * (v[:, 0] ** 2 + v[:, 1] ** 2 + 0.5 * v[:, 2] ** 2))
    return rj.evaluate(system.config, surface).energy + K


def compressed(phi=0.86, squeeze=0.99):
    """A System on ROUGH: a frictionless minimum of N = 16 disks at phi, its box side
    shrunk by ``squeeze``."""
    _, c = rj.minimise(random_configuration(N=16, phi=phi, seed=3), rj.smooth_disks())
    system = System(c, ROUGH, 0.05)
    system.set_box(system.L * squeeze)
    return system


def energy_error(dt, T=40.0, chunks=20):
    """max |E(t) - E(0)| / E(0) of undamped MD over a time T (rough n = 10, mu = 1, N = 16:
    a frictionless minimum compressed by 2 % in area, switched to the rough surface and
    started at rest), sampled every T / chunks."""
    system = compressed()
    md = DampedMd(MdParams(damping=0.0, damping_rot=0.0, dt=dt))
    e0 = energy(system, ROUGH)
    steps = int(round(T / dt / chunks))
    worst = 0.0
    for _ in range(chunks):
        r = md.run(system, ROUGH, steps)
        assert r.md_steps == steps and r.status == rj.Status.MAX_ITER
        worst = max(worst, abs(energy(system, ROUGH) - e0) / e0)
    assert np.abs(system.vel[:, 2]).max() > 0.01     # the rotations take part
    return worst, e0


def test_undamped_md_conserves_energy_to_second_order_in_dt():
    """Velocity Verlet: the energy error is O(dt^2) (measured: 2.1e-3 at dt = 0.05, 5.9e-4 at
    0.025, 1.5e-4 at 0.0125 of E = 0.198)."""
    err, e0 = energy_error(0.05)
    half, _ = energy_error(0.025)
    assert e0 > 0.1
    assert err < 4e-3 and half < 1e-3
    assert half < err / 3            # O(dt^2): 4 x smaller at half the step


def test_damped_md_ends_at_rest_and_force_balanced():
    """The stopping rule: max_i K_i < ke_tol after min_md_steps; at that kinetic energy a
    residual force F would have moved a disk to K ~ (F t)^2 / 2m within the last steps, so
    the state is force-balanced far below the mean contact force."""
    p = MdParams()
    system = compressed(squeeze=0.92)          # phi = 1.02: V > 0 on the rough surface
    r = DampedMd(p).minimise(system, ROUGH)
    assert r.converged and r.md_steps >= p.min_md_steps and r.fire_steps == 0
    m = math.pi * system.radii ** 2
    v = system.vel
    k_i = 0.5 * m * (v[:, 0] ** 2 + v[:, 1] ** 2 + 0.5 * v[:, 2] ** 2)
    assert k_i.max() < p.ke_tol
    e = rj.evaluate(system.config, ROUGH)
    residual = np.sum(e.forces ** 2, axis=1) + (e.torques / system.config.radii) ** 2
    assert residual.max() == pytest.approx(r.max_residual, rel=1e-6, abs=1e-30)
    assert r.energy == pytest.approx(e.energy, rel=1e-12)
    assert e.energy > 1e-3                # a compressed state: the forces are not trivially 0
    # measured 1.4e-19, against a mean squared contact force ~ 2 V / N = 9e-4
    assert residual.max() < 1e-18 and residual.max() < 1e-14 * 2 * e.energy / system.N


def test_a_stopped_batch_resumes_exactly(monkeypatch):
    """Returning to Python every BATCH_STEPS steps (for Ctrl-C) changes nothing."""
    import roughjam.md as md

    def relax():
        system = System(random_configuration(N=16, phi=0.9, seed=4), ROUGH, 0.05)
        r = DampedMd().minimise(system, ROUGH)
        return r, system.pos.copy(), system.u.copy()

    a = relax()
    monkeypatch.setattr(md, "BATCH_STEPS", 777)
    b = relax()
    assert a[0] == b[0]
    np.testing.assert_array_equal(a[1], b[1])
    np.testing.assert_array_equal(a[2], b[2])


def test_a_rough_md_jam_is_jammed_in_the_window():
    p = jam(ROUGH, JamParams(N=16, minimiser="md"), seed=0)
    assert p.jammed, p.reason
    assert p.md_steps > 0 and p.fire_steps == 0 and p.lbfgs_evaluations == 0
    e = rj.evaluate(p.config, p.surface)
    assert p.params.v_low < e.energy / p.params.N < p.params.v_high
    assert p.analysis.measurements.max_residual < 1e-18
    assert p.summary()["minimiser"] == "md"


@pytest.mark.parametrize("seed", [0, 1])
def test_frictionless_md_jams_are_isostatic(seed):
    p = jam(rj.smooth_disks(), JamParams(N=32, minimiser="md"), seed=seed)
    assert p.jammed, p.reason
    a = analyse(p.config, p.surface, rattler_threshold=3)
    n_prime = p.params.N - a.measurements.n_rattlers
    assert a.measurements.n_contacts == 2 * (n_prime - 1) + 1
    assert 0.80 < p.analysis.measurements.phi_J < 0.88


@pytest.mark.parametrize("kw, name", [(dict(dt=0.0), "dt"), (dict(damping=-1.0), "damping"),
                                      (dict(local_damping=1.0), "local_damping"),
                                      (dict(ke_tol=0.0), "ke_tol"),
                                      (dict(min_md_steps=-1), "min_md_steps"),
                                      (dict(max_md_steps=0), "max_md_steps"),
                                      (dict(damping_rot=math.nan), "damping_rot")])
def test_bad_md_parameters_are_one_line_naming_them(kw, name):
    with pytest.raises(ValueError) as e:
        MdParams(**kw)
    assert str(e.value).startswith(f"{name} must") and "\n" not in str(e.value)


@pytest.mark.parametrize("kw, name", [(dict(dt=0.6), "dt"), (dict(damping=20.0), "damping"),
                                      (dict(damping_rot=10.0), "damping_rot")])
def test_unstable_md_parameters_are_refused_before_the_jam(kw, name):
    with pytest.raises(ValueError, match=f"^{name} must be below") as e:
        check_jam(rj.TriangleSurface(), JamParams(minimiser="md"), 0, md=MdParams(**kw))
    assert "\n" not in str(e.value)
    # the stiffer the surface, the smaller the stable step (mu = 10: k = 1 + mu^2 + ...)
    with pytest.raises(ValueError, match="^dt must be below"):
        check_jam(rj.TriangleSurface(mu=10.0), JamParams(minimiser="md"), 0)


def test_md_is_refused_for_a_model_without_it():
    with pytest.raises(ValueError, match="^minimiser must be 'fire' for this model"):
        check_jam(CoulombModel(), JamParams(minimiser="md"), 0)
    with pytest.raises(TypeError, match="^md must be an MdParams"):
        jam(ROUGH, JamParams(N=16, minimiser="md"), 0, md=dict(dt=0.1))


@pytest.mark.parametrize("args, word", [(["--md-dt", "0.05"], "--md-dt applies to --minimiser md"),
                                        (["--minimiser", "md", "--md-dt", "-1"], "--md-dt must be"),
                                        (["--minimiser", "md", "--md-dt", "0.9"],
                                         "--md-dt must be below"),
                                        (["--minimiser", "md", "--md-max-md-steps", "0"],
                                         "--md-max-md-steps must be"),
                                        (["--minimiser", "md", "--model", "coulomb"],
                                         "minimiser must be 'fire' for this model")])
def test_cli_bad_md_parameters_exit_2_in_one_line(args, word, tmp_path):
    r = run_cli("jam", *args, "--N", "16", "-o", tmp_path / "p.h5")
    assert r.returncode == 2 and word in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert not (tmp_path / "p.h5").exists()


def test_packing_file_round_trip_with_md_parameters(tmp_path):
    md = MdParams(damping=0.1, damping_rot=0.07, dt=0.08, min_md_steps=300)
    p = jam(ROUGH, JamParams(N=16, minimiser="md"), seed=2, md=md)
    assert p.jammed, p.reason
    save_packing(tmp_path / "p.h5", p)
    q = load_packing(tmp_path / "p.h5")
    assert q.md == md == stored_md(tmp_path / "p.h5")
    assert q.md_steps == p.md_steps and q.params.minimiser == "md"
    assert q.analysis.measurements == p.analysis.measurements
    import h5py
    with h5py.File(tmp_path / "p.h5") as f:
        assert f.attrs["md_damping"] == 0.1 and f.attrs["md_min_md_steps"] == 300


def test_files_without_md_attributes_read_the_defaults(tmp_path):
    import h5py

    from roughjam.storage import DIGEST, file_digest

    p = jam(rj.smooth_disks(), JamParams(N=16), seed=0)
    save_packing(tmp_path / "p.h5", p)
    with h5py.File(tmp_path / "p.h5", "a") as f:
        for k in [k for k in f.attrs if k.startswith("md_") and k != "md_steps"]:
            del f.attrs[k]
        del f.attrs[DIGEST]
        f.attrs[DIGEST] = file_digest(f)
    assert load_packing(tmp_path / "p.h5").md == MdParams()


def test_cli_jams_with_md_and_records_it(tmp_path, capsys):
    r = run_cli("jam", "--minimiser", "md", "--md-damping", "0.1", "--N", "16", "--mu", "1",
                "--n", "10", "--json", "-o", tmp_path / "p.h5")
    assert r.returncode == 0, r.stderr
    import json
    s = json.loads(r.stdout)
    assert s["minimiser"] == "md" and s["md_steps"] > 0 and s["status"] == "jammed"
    assert load_packing(tmp_path / "p.h5").md == MdParams(damping=0.1)


def test_a_sweep_takes_an_md_table(tmp_path):
    from roughjam.sweep import SweepError, load_sweep, run_one

    def sweep(text):
        f = tmp_path / "s.toml"
        f.write_text('samples = 1\noutput = "out"\n[[grid]]\nN = [16]\nmu = [1.0]\nn = [10]\n'
                     'eps = [0.1]\n' + text)
        return load_sweep(f)

    s = sweep('[protocol]\nminimiser = "md"\n[md]\ndamping = 0.1\n')
    assert s.md == MdParams(damping=0.1) and s.protocol["minimiser"] == "md"
    p = s.points[0]
    assert run_one(p, 0, s.path(p, 0), s.params(p), md=s.md) == "jammed"
    assert stored_md(s.path(p, 0)) == s.md and s.check_store() == []
    other = sweep('[protocol]\nminimiser = "md"\n[md]\ndamping = 0.2\n')
    with pytest.raises(SweepError, match=r"made with md\.damping = 0\.1, this sweep has 0\.2"):
        other.check_store()
    with pytest.raises(SweepError, match=r"^md\.damping applies to protocol\.minimiser"):
        sweep('[md]\ndamping = 0.1\n')
    with pytest.raises(SweepError, match=r"^md\.dt must be a finite number > 0"):
        sweep('[protocol]\nminimiser = "md"\n[md]\ndt = -1.0\n')
    with pytest.raises(SweepError, match=r"^md\.dt must be below"):
        sweep('[protocol]\nminimiser = "md"\n[md]\ndt = 0.9\n')
    with pytest.raises(SweepError, match=r"^unknown key md\.b "):
        sweep('[protocol]\nminimiser = "md"\n[md]\nb = 0.1\n')
