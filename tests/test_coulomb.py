"""The Coulomb-friction baseline: damped MD of disks with Cundall-Strack tangential springs."""
import json
import math

import h5py
import numpy as np
import pytest

from roughjam import Configuration, evaluate, smooth_disks
from roughjam.cli import main
from roughjam.coulomb import (CoulombConfiguration, CoulombModel, CoulombWorkspace, analyse,
                              contact_forces, equilibrium_matrix)
from roughjam.coulomb import evaluate as coulomb_evaluate
from roughjam.neighbours import M_X, M_Y, R_SUM, pair_table
from roughjam.protocol import JamParams, jam
from roughjam.storage import load_packing, save_packing

from helpers import random_configuration


def energy(result):
    return result.energy + result.tangential_energy + result.kinetic_energy


def sheared(mu=0.5, N=32, steps=3000, seed=0):
    """A workspace at phi = 0.9 after ``steps`` damped MD steps: contacts with xi != 0."""
    ws = CoulombWorkspace(random_configuration(N=N, phi=0.9, seed=seed, spread_angles=0.0),
                          CoulombModel(mu=mu))
    ws.run(steps)
    assert steps == 0 or len(ws.state) > N
    return ws


# ---------------------------------------------------------------- the contact law

def test_mu_0_is_harmonic_disks():
    c = random_configuration(N=32, phi=0.9, seed=2)
    e, ref = coulomb_evaluate(c, CoulombModel(mu=0.0)), evaluate(c, smooth_disks())
    assert ref.energy > 1.0
    assert e.energy == pytest.approx(ref.energy, rel=1e-13) and e.tangential_energy == 0.0
    assert np.allclose(e.forces, ref.forces, rtol=0, atol=1e-13)
    assert np.all(e.torques == 0.0)


def two_disks(delta=1e-3, R=(0.5, 0.7)):
    """Disk 0 at the origin, disk 1 along a unit vector n at r = R_0 + R_1 - delta."""
    n = np.array([math.cos(0.3), math.sin(0.3)])
    pos = np.array([[0.0, 0.0], (R[0] + R[1] - delta) * n])
    pairs = np.array([[0, 1]], dtype=np.int32)
    table = pair_table(1)
    table[M_X, 0] = table[M_Y, 0] = 0.0
    table[R_SUM, 0] = R[0] + R[1]
    return pos, np.array(R), pairs, table, n, np.array([-n[1], n[0]])


@pytest.mark.parametrize("k_t", [1.0, 0.4])
def test_tangential_spring_below_and_at_the_coulomb_limit(k_t):
    """A slip s of disk 1 on disk 0 in one step (a translation of 1 along t, or rotations:
    v_t = (v_1 - v_0).t - R_0 omega_0 - R_1 omega_1) gives f_t = -k_t s below mu f_n / k_t and
    slides at |f_t| = mu f_n beyond; the torques are -R_i f_t."""
    mu, delta = 0.5, 1e-3
    pos, rad, pairs, table, n, t = two_disks(delta)
    limit = mu * delta / k_t
    for s in (0.3 * limit, -0.7 * limit, 2.0 * limit, -5.0 * limit):
        # a translation s t of disk 1 (its slip: s along t at the middle of the step, to
        # first order in s / r) or rotations; a radial velocity adds no slip
        for vel, slip in ((np.array([[0.0, 0.0, 0.0], [s * t[0], s * t[1], 0.0]]), s),
                          (np.array([[0.0, 0.0, -0.4 * s / rad[0]],
                                     [0.0, 0.0, -0.6 * s / rad[1]]]), s),
                          (np.array([[0.0, 0.0, 0.0], [s * n[0], s * n[1], 0.0]]), 0.0)):
            xi, force = np.zeros(1), np.zeros((2, 3))
            V_n, V_t = contact_forces(pos, vel, rad, 10.0, pairs, table, 1, xi, k_t, mu, 1.0,
                                      force)
            f_t = force[1, :2] @ t
            assert abs(f_t) <= 1e-15 or slip != 0.0
            assert force[1, :2] @ n == pytest.approx(delta, rel=1e-12)
            assert np.array_equal(force[0, :2], -force[1, :2])
            assert force[0, 2] == pytest.approx(-rad[0] * f_t, rel=1e-14)
            assert force[1, 2] == pytest.approx(-rad[1] * f_t, rel=1e-14)
            if abs(slip) < limit:
                assert xi[0] == pytest.approx(slip, rel=1e-12)
                assert f_t == pytest.approx(-k_t * xi[0], rel=1e-12)
            else:
                assert abs(f_t) == pytest.approx(mu * delta, rel=1e-12)
                assert np.sign(f_t) == -np.sign(slip)
            assert V_n == pytest.approx(delta**2 / 2, rel=1e-12)
            assert V_t == pytest.approx(k_t * xi[0] ** 2 / 2, rel=1e-14)


def test_tangential_state_is_forgotten_when_the_contact_opens():
    pos, rad, pairs, table, n, t = two_disks(delta=-1e-6)
    xi, force = np.array([1e-4]), np.zeros((2, 3))
    contact_forces(pos, np.zeros((2, 3)), rad, 10.0, pairs, table, 1, xi, 1.0, 1.0, 0.0, force)
    assert xi[0] == 0.0 and not force.any()


def test_sheared_contact_slides_at_the_coulomb_limit():
    """Two pressed disks sheared far beyond mu f_n / k_t by MD slide with |f_t| = mu f_n."""
    mu = 0.2
    c = Configuration([[2.0, 2.0], [2.0 + 1.2 - 1e-3, 2.0]], [0.0, 0.0], [0.5, 0.7], 6.0)
    ws = CoulombWorkspace(c, CoulombModel(mu=mu, damping=0.0, damping_rot=0.0, dt=0.01))
    ws.vel[np.flatnonzero(ws.order == 1)[0], 1] = 1e-2     # disk 1 moves along t = (0, 1)
    ws.run(20)
    ct = analyse(ws.config, ws.model, rattler_threshold=0).contacts
    assert len(ct) == 1 and ct.mobilised[0] and ct.delta[0] > 5e-4
    assert abs(ct.f_t[0]) == pytest.approx(mu * ct.f_n[0], rel=1e-12)
    assert ct.f_t[0] < 0                                    # opposes the slip


# ---------------------------------------------------------------- the integrator

def relaxed(mu, N=32, phi=0.95, seed=4, **kw):
    """A workspace relaxed at phi (all disks touching), then undamped (``kw``) with small
    random velocities, so that no contact opens or slides."""
    c = random_configuration(N=N, phi=phi, seed=seed, spread_angles=0.0)
    ws = CoulombWorkspace(c, CoulombModel(mu=mu, **kw))
    assert ws.minimise().converged
    free = CoulombWorkspace(ws.config, CoulombModel(mu=mu, damping=0.0, damping_rot=0.0, **kw))
    rng = np.random.default_rng(seed)
    free.vel[:] = rng.normal(scale=1e-5, size=free.vel.shape)
    return free


@pytest.mark.parametrize("mu, dt, bound", [(0.0, 0.1, 1e-2), (0.0, 0.05, 2.5e-3),
                                           (1e6, 0.1, 2e-2), (1e6, 0.05, 1e-2)],
                         ids=["frictionless dt=0.1", "frictionless dt=0.05",
                              "stuck springs dt=0.1", "stuck springs dt=0.05"])
def test_undamped_md_conserves_energy(mu, dt, bound):
    """Velocity Verlet without damping, over t = 2000 (20000 steps at dt = 0.1):
    |E(t) - E(0)| stays below ``bound`` times the largest K(t) (measured over seeds 4-7:
    frictionless 3.5-4.4e-3 at dt = 0.1 and 8.3e-4 at 0.05, the O(dt^2) error of Verlet;
    with mu huge, so that every tangential spring is elastic and holds ~1e7 K(0),
    6.3-8.4e-3 and 0.2-2.9e-3).  K(t) is the scale because some frictional states are
    dynamically unstable (their oscillations grow, K by up to 80 here: docs/coulomb.md).
    Taking t at the end of the step for the slip instead of the middle made the second
    case drift steadily, by 0.13 K(0) at dt = 0.1 and half that at 0.05."""
    ws = relaxed(mu, dt=dt)
    contacts_before = ws.count
    first = ws.run(0)
    E0, k_max = energy(first), first.kinetic_energy
    worst = 0.0
    for _ in range(int(40.0 / dt)):
        r = ws.run(50)
        worst = max(worst, abs(energy(r) - E0))
        k_max = max(k_max, r.kinetic_energy)
    assert ws.count >= contacts_before * 0.9
    if mu > 0:
        assert r.tangential_energy > 1e6 * first.kinetic_energy     # the springs take part
    assert worst / k_max < bound


def test_damping_never_raises_the_energy():
    ws = sheared(mu=0.5, steps=0)
    last = energy(ws.run(0))
    for _ in range(30):
        e = energy(ws.run(100))
        assert e <= last * (1 + 1e-9)
        last = e


def test_local_damping_alone_relaxes_and_never_raises_the_energy():
    c = random_configuration(N=32, phi=0.9, seed=0, spread_angles=0.0)
    ws = CoulombWorkspace(c, CoulombModel(mu=0.5, damping=0.0, damping_rot=0.0,
                                          local_damping=0.7))
    last = energy(ws.run(0))
    for _ in range(30):
        e = energy(ws.run(100))
        assert e <= last * (1 + 1e-9)
        last = e
    assert ws.minimise().converged


def test_tangential_state_survives_rebuilds_and_rescaling_bit_for_bit():
    ws = sheared()
    before = ws.state
    ws.pos += 1e-9                                  # a rebuild from other positions...
    ws.rebuild()
    assert ws.state == before
    ws.set_box(ws.L * 0.999)                        # ...a rescaling, and both
    assert ws.state == before
    ws.rebuild()
    assert ws.state == before
    assert all(isinstance(x, float) for x in before.values()) and len(before) > 32


def test_a_full_pair_list_grows_without_changing_the_trajectory():
    a, b = sheared(steps=0), sheared(steps=0)
    n = b.count
    s = b.springs
    b.springs = s._replace(pairs=s.pairs[:n].copy(), table=s.table[:, :n].copy(),
                           xi=s.xi[:n].copy(), keys=s.keys[:n].copy(), saved=s.saved[:n].copy())
    b.set_box(b.L * 0.97)
    a.set_box(a.L * 0.97)
    a.run(3000)
    b.run(3000)
    assert len(b.pairs) > n
    assert np.array_equal(a.pos, b.pos) and a.state == b.state


def test_configuration_round_trips_through_a_workspace():
    ws = sheared()
    c = ws.config
    again = CoulombWorkspace(c, ws.model)
    assert again.state == c.state
    assert np.array_equal(again.config.positions, c.positions)


# ---------------------------------------------------------------- jams

@pytest.fixture(scope="module")
def frictional():
    return jam(CoulombModel(mu=0.5), JamParams(N=32), seed=1)


@pytest.fixture(scope="module")
def small():
    return jam(CoulombModel(mu=1.0), JamParams(N=16), seed=3)


def test_jam_is_in_the_window_at_force_and_torque_balance(frictional):
    """Xiong's rule, max_i K_i < 1e-20, leaves a force and torque residual below 1e-18
    (|F_i| < 1e-9, a tenth of the mean contact force at V/N ~ 1e-16)."""
    p = frictional
    assert p.jammed, p.reason
    m = p.analysis.measurements
    assert p.params.v_low < m.energy_per_particle < p.params.v_high
    e = coulomb_evaluate(p.config, p.surface)
    residual = np.sum(e.forces**2, axis=1) + (e.torques / p.config.radii) ** 2
    assert residual.max() == pytest.approx(m.max_residual) and m.max_residual < 1e-18
    f_n = p.analysis.contacts.f_n
    assert np.sqrt(residual.max()) < 0.1 * f_n.mean()
    ratio = p.analysis.force_ratio()
    assert np.all(ratio <= p.surface.mu * (1 + 1e-12))
    assert 0.70 < m.phi_J < 0.85 and 2.9 < m.z_J < 4.0


def test_jam_obeys_the_counting_bound(frictional):
    """2 N_c - N_m >= 3 N' - 1 with the floppy-mode correction (as for rough packings), and
    the contact forces are a state of self-stress to Xiong's tolerance: |A f| < 1e-2 |f|."""
    p = frictional
    A, f = equilibrium_matrix(p.config, p.surface, p.analysis)
    m = p.analysis.measurements
    n_prime = p.params.N - m.n_rattlers
    s = np.linalg.svd(A, compute_uv=False)
    floppy = A.shape[0] - 2 - int(np.sum(s > 1e-9 * s[0]))
    assert floppy >= 0
    assert 2 * m.n_contacts - m.n_mobilised + floppy >= 3 * n_prime - 1
    assert np.linalg.norm(A @ f) < 1e-2 * np.linalg.norm(f)     # measured 2.8e-3 (Xiong's rule)


def test_equilibrium_matrix_gives_the_forces_of_the_contacts():
    ws = sheared(steps=40)                          # mid-relaxation: sliding contacts
    c = ws.config
    a = analyse(c, ws.model, rattler_threshold=0)
    A, f = equilibrium_matrix(c, ws.model, a)
    e = coulomb_evaluate(c, ws.model)
    generalised = np.column_stack([e.forces, e.torques / c.radii]).ravel()
    assert a.measurements.n_mobilised > 0 and np.abs(generalised).max() > 1e-4
    assert np.allclose(A @ f, generalised, rtol=0, atol=1e-12)


def test_frictionless_coulomb_jam_is_isostatic():
    p = jam(CoulombModel(mu=0.0), JamParams(N=32, rattler_threshold=3), seed=2)
    assert p.jammed, p.reason
    m = p.analysis.measurements
    assert m.n_contacts == 2 * (32 - m.n_rattlers - 1) + 1 and m.n_mobilised == 0
    assert len(p.config.xi) == 0


def test_jam_is_deterministic_per_seed(small):
    again = jam(CoulombModel(mu=1.0), JamParams(N=16), seed=3)
    assert np.array_equal(again.config.positions, small.config.positions)
    assert again.config.state == small.config.state
    assert again.md_steps == small.md_steps and small.md_steps > 0 and small.fire_steps == 0
    other = jam(CoulombModel(mu=1.0), JamParams(N=16, max_steps=50), seed=4)
    assert not np.array_equal(other.config.positions, small.config.positions)


def test_step_cap_is_an_honest_failure():
    p = jam(CoulombModel(mu=1.0, max_md_steps=50), JamParams(N=16), seed=0)
    assert p.status == "failed" and "damped MD iteration cap" in p.reason and p.analysis is None


# ---------------------------------------------------------------- files and command line

def test_packing_file_round_trips(small, tmp_path):
    path = save_packing(tmp_path / "c.h5", small)
    loaded = load_packing(path)
    assert loaded.surface == small.surface and loaded.params == small.params
    assert loaded.config.state == small.config.state and len(small.config.xi) > 0
    assert np.array_equal(loaded.config.positions, small.config.positions)
    assert loaded.analysis.measurements == small.analysis.measurements
    assert np.array_equal(loaded.analysis.contacts.f_t, small.analysis.contacts.f_t)
    with h5py.File(path) as f:
        assert f.attrs["model"] == "coulomb" and f["tangential/xi"].dtype == np.float64
        assert "contacts/xi" in f and "contacts/mobilised" in f


def test_command_line_jams_a_coulomb_packing(tmp_path, capsys):
    out = tmp_path / "c.h5"
    assert main(["jam", "--model", "coulomb", "--mu", "1", "--N", "16", "--seed", "3",
                 "-o", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["model"] == "coulomb" and s["status"] == "jammed" and s["mu"] == 1.0
    assert s["md_steps"] > 0
    assert load_packing(out).config.state


@pytest.mark.parametrize("flag, value, name", [("--damping", "-1", "damping"),
                                               ("--damping-rot", "-0.1", "damping_rot"),
                                               ("--k-t", "-1", "k_t"), ("--k-t", "0", "k_t"),
                                               ("--dt", "0", "dt"), ("--mu", "-1", "mu"),
                                               ("--dt", "nan", "dt"),
                                               ("--local-damping", "1", "local_damping")])
def test_bad_parameters_give_one_line(flag, value, name, tmp_path, capsys):
    out = tmp_path / "c.h5"
    assert main(["jam", "--model", "coulomb", "--N", "16", flag, value, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("roughjam: error:") and name in err and "\n" not in err
    assert not out.exists()
    kwargs = {"mu": 1.0, name: float(value)}
    with pytest.raises(ValueError, match=f"^{name} must be"):
        CoulombModel(**kwargs)


def test_damping_beyond_the_step_stability_is_rejected():
    c = random_configuration(N=16, phi=0.5)
    with pytest.raises(ValueError, match="damping"):
        CoulombWorkspace(c, CoulombModel(mu=1.0, damping=100.0))


def test_state_must_belong_to_pairs_in_range():
    c = random_configuration(N=16, phi=0.5, seed=1)
    with pytest.raises(ValueError, match="pairs"):
        CoulombConfiguration(c.positions, c.angles, c.radii, c.box_length, [[3, 2]], [1.0])


def test_text_summary_names_the_model_and_its_measurements(small):
    from roughjam.cli.jam import text_summary
    text = text_summary(dict(small.summary(), surface=small.surface.to_attrs()))
    assert text.startswith("roughjam jam: N=16 model=coulomb mu=1") and "phi_J = " in text
    assert "damped-MD steps" in text and "jammed" in text.splitlines()[0]


@pytest.mark.parametrize("args, word", [(["--n", "10"], "--n is not a parameter of model 'coulomb'"),
                                        (["--eps", "0.1"], "--eps is not a parameter"),
                                        (["--minimiser", "lbfgs"], "minimiser must be 'fire' for this model")])
def test_rough_options_do_not_apply_to_the_coulomb_model(args, word, capsys):
    assert main(["jam", "--model", "coulomb", "--N", "16", *args]) == 2
    assert word in capsys.readouterr().err


def test_coulomb_options_need_the_coulomb_model(capsys):
    assert main(["jam", "--N", "16", "--k-t", "0.5"]) == 2
    assert "--k-t is not a parameter of model 'triangle'" in capsys.readouterr().err


@pytest.mark.parametrize("option, value, word", [
    ("--damping", "1e6", "damping must be below 2 m / dt"),
    ("--damping-rot", "100", "damping_rot must be below m / dt"),
    ("--dt", "5", "dt must be below sqrt(m / max(1, k_t))")])
def test_coulomb_options_beyond_the_stable_range_are_one_line_before_any_jam(
        option, value, word, tmp_path, capsys):
    from roughjam.cli import main

    out = tmp_path / "p.h5"
    rc = main(["jam", "--model", "coulomb", "--N", "16", "-o", str(out), option, value])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and word in err and len(err.splitlines()) == 1
    assert "Traceback" not in err and not out.exists()
    f = tmp_path / "s.toml"
    key = option.lstrip("-").replace("-", "_")
    f.write_text(f'output = "out"\nsamples = 1\n[[grid]]\nmodel = "coulomb"\nmu = 0.5\n'
                 f'{key} = {value}\nN = 16\n')
    from roughjam.sweep import SweepError, load_sweep
    with pytest.raises(SweepError, match=word.replace("(", r"\(").replace(")", r"\)")):
        load_sweep(f)


# Coulomb jams of N = 16 disks at seed 0 whose packings must not change: their MD steps and
# the sha256 (golden.digest) of positions, angles, radii and the tangential state (pairs, xi),
# recorded with the model in one module (coulomb.py, before the coulomb/ package).
PINNED = {
    "mu0": (dict(mu=0.0), 8743685,
            "6e2be161b7b169dc770f1bc66ac4cf8caaee76743a0ff17b4f8f0e15c210dd4e"),
    "mu0.5": (dict(mu=0.5), 7304218,
              "21b067691754bfdf610dbb34524792898aee47a436d4c088939c912e7e529370"),
    "mu1": (dict(mu=1.0), 7254764,
            "4b66f6f7e562094442bb6ae270f7362203a61e4036a321a6557dd582eb46fe55"),
    "mu0.5-local0.3": (dict(mu=0.5, local_damping=0.3), 9615287,
                       "c9aead2fd5771f40729dff8cbd2f7594250f5c092a507ecd874234230746053a"),
}


@pytest.mark.parametrize("options, md_steps, sha", PINNED.values(), ids=PINNED.keys())
def test_coulomb_jams_are_bit_for_bit_those_recorded(options, md_steps, sha):
    from golden import digest

    p = jam(CoulombModel(**options), JamParams(N=16), seed=0)
    c = p.config
    assert p.jammed and p.md_steps == md_steps
    assert digest([c.positions, c.angles, c.radii, c.pairs, c.xi]) == sha
