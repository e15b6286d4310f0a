"""Bumpy disks: the geometry's match to (n, mu), exact forces and torques, the frictionless
limit, a jam at force balance with its counting, packing files and the command line."""
import math

import numpy as np
import pytest

import roughjam as rj
from roughjam import models
from roughjam.bumpy import BumpyModel, analyse, contacts, evaluate, geometry
from roughjam.fire import FireParams

from helpers import random_configuration, run_cli


# ---------------------------------------------------------------- geometry

def sampled_slope(n, b, c, samples=2_000_001):
    """max |dr/dtheta| / r of the outline sampled on one period (finite differences)."""
    theta = np.linspace(-math.pi / n, math.pi / n, samples)
    r = geometry.outline(theta, n, b, c)[0]
    dr = np.diff(r) / np.diff(theta)
    return float(np.max(np.abs(dr) / r[1:])), r


@pytest.mark.parametrize("n, mu", [(2, 0.5), (6, 1.0), (10, 0.1), (10, 1.0), (20, 0.5),
                                   (50, 2.0), (1000, 1.0)])
def test_the_matched_outline_has_period_2pi_over_n_valleys_on_the_core_and_slope_mu(n, mu):
    b, c = geometry.matched(n, mu)
    slope, r = sampled_slope(n, b, c)
    assert slope == pytest.approx(mu, rel=2e-3)
    assert geometry.slope_of(n, b, c) == pytest.approx(mu, rel=1e-12)
    assert r[0] == pytest.approx(1.0, abs=1e-12) and r[-1] == pytest.approx(1.0, abs=1e-12)
    assert r.max() == pytest.approx(b + c, rel=1e-12) and r.min() >= 1.0 - 1e-12
    theta = np.linspace(0, 2 * np.pi, 1001)
    np.testing.assert_allclose(geometry.outline(theta + 2 * np.pi / n, n, b, c)[0],
                               geometry.outline(theta, n, b, c)[0], atol=1e-12)
    # depth c + b - 1 = alpha psi / 2 to leading order: pi mu / (2 n) for small slopes
    if mu <= 1.0 and n >= 10:
        assert b + c - 1 == pytest.approx(math.pi * math.atan(mu) / (2 * n), rel=0.2)


def test_the_outline_derivatives_are_those_of_r():
    b, c = geometry.matched(10, 1.0)
    theta = np.linspace(-0.25, 0.25, 1001)
    h = 1e-6
    r, r1, r2 = geometry.outline(theta, 10, b, c)
    rp, rm = (geometry.outline(theta + s, 10, b, c)[0] for s in (h, -h))
    np.testing.assert_allclose(r1, (rp - rm) / (2 * h), atol=1e-6)
    r1p, r1m = (geometry.outline(theta + s, 10, b, c)[1] for s in (h, -h))
    np.testing.assert_allclose(r2, (r1p - r1m) / (2 * h), atol=1e-4)


@pytest.mark.parametrize("n, b, c", [(10, 0.2, 0.9), (10, 0.1, 0.95), (10, 0.4, 0.8), (6, 0.4, 0.7),
                                     (4, 0.3, 0.9), (20, 0.1, 0.97), (3, 0.6, 0.6)])
def test_the_plain_geometry_slope_is_that_of_its_sampled_outline(n, b, c):
    slope, _ = sampled_slope(n, b, c)
    assert geometry.slope_of(n, b, c) == pytest.approx(slope, rel=2e-3)
    m = BumpyModel(n=n, mu=0.0, r_b=b, d_b=c)
    assert m.max_slope == geometry.slope_of(n, b, c) and m.max_f == pytest.approx(b + c - 1)


@pytest.mark.parametrize("model", [BumpyModel(n=10, mu=1.0), BumpyModel(n=3, mu=0.5),
                                   BumpyModel(n=6, mu=0.0, r_b=0.4, d_b=0.7)])
def test_the_body_area_is_that_of_the_union_of_its_disks(model):
    b, c = model.asperity
    x = np.linspace(-1.5, 1.5, 3001)
    X, Y = np.meshgrid(x, x)
    inside = X**2 + Y**2 < 1.0
    for a in geometry.asperity_angles(model.n):
        inside |= (X - c * np.cos(a)) ** 2 + (Y - c * np.sin(a)) ** 2 < b * b
    assert model.area == pytest.approx(inside.sum() * (x[1] - x[0]) ** 2, rel=2e-3)
    assert BumpyModel(n=10, mu=0.0).area == math.pi


def test_invalid_bumpy_models_are_refused_naming_the_parameter():
    with pytest.raises(ValueError, match="mu must be 0 with the plain geometry"):
        BumpyModel(n=10, mu=1.0, r_b=0.2, d_b=0.9)
    with pytest.raises(ValueError, match="d_b must be below sqrt"):
        BumpyModel(n=10, mu=0.0, r_b=0.2, d_b=1.1)
    with pytest.raises(ValueError, match="n must be >= 2 with mu > 0"):
        BumpyModel(n=1, mu=1.0)
    with pytest.raises(ValueError, match="d_b must be 0 unless r_b > 0"):
        BumpyModel(n=10, mu=1.0, d_b=0.5)
    with pytest.raises(ValueError, match="mu must be"):
        BumpyModel(n=10, mu=-1.0)


def test_bumpy_model_round_trips_through_file_attributes_and_names_apart():
    for m in (BumpyModel(n=10, mu=1.0), BumpyModel(n=6, mu=0.0, r_b=0.3, d_b=0.8)):
        assert models.from_attrs(m.to_attrs()) == m
        assert list(m.to_attrs()) == ["model", "n", "mu", "r_b", "d_b"]
    names = {BumpyModel(n=10, mu=1.0).name, BumpyModel(n=10, mu=0.5).name,
             BumpyModel(n=20, mu=1.0).name, BumpyModel(n=10, mu=0, r_b=0.2, d_b=0.9).name}
    assert len(names) == 4


# ---------------------------------------------------------------- energy, forces, torques

def perturbed(config, k, a, h):
    pos, ang = np.array(config.positions), np.array(config.angles)
    if a < 2:
        pos[k, a] += h
    else:
        ang[k] += h
    return rj.Configuration(pos, ang, config.radii, config.box_length)


@pytest.mark.parametrize("model", [BumpyModel(n=6, mu=0.8), BumpyModel(n=20, mu=2.0),
                                   BumpyModel(n=5, mu=0.0, r_b=0.4, d_b=0.8)])
def test_forces_and_torques_are_minus_the_gradient_of_the_energy(model):
    c = random_configuration(N=10, phi=0.8, seed=3)
    e = evaluate(c, model)
    assert e.energy > 0
    h = 1e-6
    for k in range(c.N):
        for a in range(3):
            fd = -(evaluate(perturbed(c, k, a, h), model).energy
                   - evaluate(perturbed(c, k, a, -h), model).energy) / (2 * h)
            exact = e.forces[k, a] if a < 2 else e.torques[k]
            assert exact == pytest.approx(fd, abs=1e-6 * (1 + abs(fd))), (k, a)


def test_energy_is_invariant_under_translations_and_a_quarter_turn_of_the_box():
    model = BumpyModel(n=10, mu=1.0)
    c = random_configuration(N=16, phi=0.8, seed=1)
    e = evaluate(c, model)
    shifted = rj.Configuration(c.positions + [0.37 * c.box_length, -1.3], c.angles, c.radii,
                               c.box_length)
    assert evaluate(shifted, model).energy == pytest.approx(e.energy, rel=1e-12)
    turn = np.array([[0.0, -1.0], [1.0, 0.0]])
    turned = rj.Configuration(c.positions @ turn.T, c.angles + np.pi / 2, c.radii, c.box_length)
    et = evaluate(turned, model)
    assert et.energy == pytest.approx(e.energy, rel=1e-12)
    np.testing.assert_allclose(et.forces, e.forces @ turn.T, atol=1e-10)
    np.testing.assert_allclose(et.torques, e.torques, atol=1e-10)
    # total force zero; one body turned by a whole asperity period: the same energy
    assert np.abs(e.forces.sum(axis=0)).max() < 1e-10
    period = rj.Configuration(c.positions, c.angles + 2 * np.pi / 10, c.radii, c.box_length)
    assert evaluate(period, model).energy == pytest.approx(e.energy, rel=1e-12)


def test_a_global_rotation_leaves_a_pair_unchanged():
    model = BumpyModel(n=7, mu=1.5)
    pos = np.array([[5.0, 5.0], [6.1, 5.3]])
    c = rj.Configuration(pos, [0.3, 1.1], [0.5, 0.7], 20.0)
    e = evaluate(c, model)
    assert e.energy > 0
    phi = 0.7
    rot = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    turned = rj.Configuration((pos - 5.0) @ rot.T + 5.0, c.angles + phi, c.radii, 20.0)
    et = evaluate(turned, model)
    assert et.energy == pytest.approx(e.energy, rel=1e-12)
    np.testing.assert_allclose(et.forces, e.forces @ rot.T, atol=1e-12)
    np.testing.assert_allclose(et.torques, e.torques, atol=1e-12)


def test_the_frictionless_limits_are_harmonic_disks():
    c = random_configuration(N=32, phi=0.9, seed=2)
    ref = rj.evaluate(c, rj.smooth_disks())
    for model in (BumpyModel(n=10, mu=0.0), BumpyModel(n=0, mu=0.0)):
        assert model.smooth and model.max_f == 0 and model.max_slope == 0
        e = evaluate(c, model)
        assert e.energy == pytest.approx(ref.energy, rel=1e-12)
        np.testing.assert_allclose(e.forces, ref.forces, atol=1e-12)
        assert not e.torques.any()
    # asperities inside the core: smooth, and disks wherever the overlaps stay shallow
    inside = BumpyModel(n=8, mu=0.0, r_b=0.3, d_b=0.6)
    assert inside.smooth
    jammed = rj.jam(rj.smooth_disks(), rj.JamParams(N=16), seed=0)
    p = jammed.config
    squeezed = rj.Configuration(p.positions * 0.995, p.angles, p.radii, p.box_length * 0.995)
    ref = rj.evaluate(squeezed, rj.smooth_disks())
    e = evaluate(squeezed, inside)
    assert ref.energy > 0 and e.energy == pytest.approx(ref.energy, rel=1e-12)


def test_contacts_resolve_the_body_forces():
    model = BumpyModel(n=10, mu=1.0)
    c = random_configuration(N=16, phi=0.85, seed=4)
    ct, e = contacts(c, model), evaluate(c, model)
    assert len(ct) and np.all(ct.i < ct.j) and np.all(ct.delta > 0)
    d = c.positions[ct.j] - c.positions[ct.i]
    d -= c.box_length * np.round(d / c.box_length)
    n = d / np.linalg.norm(d, axis=1)[:, None]
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    F = ct.f_n[:, None] * n + ct.f_t[:, None] * t
    total = np.zeros((c.N, 2))
    np.add.at(total, ct.j, F)
    np.add.at(total, ct.i, -F)
    np.testing.assert_allclose(total, e.forces, atol=1e-12)
    np.testing.assert_allclose(np.hypot(ct.f_n, ct.f_t), ct.delta, rtol=1e-12)
    assert len(ct.pairs()) < len(ct)          # some pairs of bodies touch more than once
    assert 0.5 * np.sum(ct.delta**2) == pytest.approx(e.energy, rel=1e-12)


# ---------------------------------------------------------------- jams

@pytest.fixture(scope="module")
def jammed():
    return rj.jam(BumpyModel(n=10, mu=1.0), rj.JamParams(N=32), seed=0)


def test_a_bumpy_jam_is_jammed_at_force_balance_and_counted(jammed):
    p = jammed
    assert p.jammed and p.summary()["model"] == "bumpy"
    assert p.surface.max_f > 0.1 and p.warnings == ()     # no expansion around disks to warn of
    e = evaluate(p.config, p.surface)
    residual = np.sum(e.forces**2, axis=1) + (e.torques / p.config.radii) ** 2
    assert residual.max() < FireParams().tol
    m = p.analysis.measurements
    assert 1e-16 < m.energy_per_particle < 2e-16 and m.pressure > 0
    ct, kept = p.analysis.contacts, p.analysis.kept
    n_prime = p.config.N - m.n_rattlers
    assert m.n_contacts == kept.sum() and m.z_J == pytest.approx(2 * m.n_contacts / n_prime)
    assert m.n_body_contacts == len(np.unique(np.c_[ct.i[kept], ct.j[kept]], axis=0))
    assert m.n_contacts >= m.n_body_contacts and m.max_contacts_per_pair >= 2
    assert m.excess == m.n_contacts - (3 * n_prime - 1)
    assert m.verdict == "isostatic" and m.excess == 0     # measured: 95 = 3 * 32 - 1
    assert m.phi_bodies == pytest.approx(m.phi_J * p.surface.area / np.pi)
    assert m.phi_bodies > m.phi_J
    # every non-rattler keeps at least 4 contacts of disks with the others
    z = np.bincount(ct.i[kept], minlength=p.config.N) + np.bincount(ct.j[kept],
                                                                     minlength=p.config.N)
    assert np.all(z[~p.analysis.rattler] >= 4)
    ratio = np.abs(ct.f_t / ct.f_n)
    assert ratio.max() > 0.3           # contacts well off the line of the centres


def test_a_bumpy_packing_file_round_trips(jammed, tmp_path):
    rj.save_packing(tmp_path / "b.h5", jammed)
    q = rj.load_packing(tmp_path / "b.h5")
    assert q.surface == jammed.surface and q.jammed
    np.testing.assert_array_equal(q.config.positions, jammed.config.positions)
    np.testing.assert_array_equal(q.config.angles, jammed.config.angles)
    assert q.analysis.measurements == jammed.analysis.measurements
    np.testing.assert_array_equal(q.analysis.contacts.k_j, jammed.analysis.contacts.k_j)


def test_a_smooth_bumpy_jam_is_a_frictionless_jam():
    a = rj.jam(BumpyModel(n=10, mu=0.0), rj.JamParams(N=16), seed=1)
    b = rj.jam(rj.smooth_disks(), rj.JamParams(N=16), seed=1)
    assert a.jammed and b.jammed
    assert a.analysis.measurements.phi_J == pytest.approx(b.analysis.measurements.phi_J,
                                                          abs=1e-3)


def test_bumpy_jams_on_the_command_line(tmp_path):
    r = run_cli("jam", "--model", "bumpy", "--n", "10", "--mu", "0.5", "--N", "16",
                "-o", tmp_path / "b.h5")
    assert r.returncode == 0 and "model=bumpy" in r.stdout, r.stderr
    assert rj.load_packing(tmp_path / "b.h5").surface == BumpyModel(n=10, mu=0.5)
    r = run_cli("jam", "--model", "bumpy", "--n", "10", "--eps", "0.1", "--N", "16")
    assert r.returncode == 2 and "--eps is not a parameter of model 'bumpy'" in r.stderr
    r = run_cli("jam", "--model", "bumpy", "--n", "10", "--mu", "1", "--N", "16",
                "--minimiser", "lbfgs")
    assert r.returncode == 2


def test_a_bumpy_packing_exports_and_writes_its_trajectory(jammed, tmp_path):
    import gsd.hoomd

    from roughjam.export import write_gsd, write_xyz

    assert write_xyz(jammed, tmp_path / "b.xyz").is_file()
    write_gsd(jammed, tmp_path / "b.gsd")
    with gsd.hoomd.open(tmp_path / "b.gsd") as f:
        frame = f[0]
    ct = jammed.analysis.contacts
    assert frame.bonds.N == len(ct) > 0                 # one bond per contact of disks
    np.testing.assert_array_equal(frame.bonds.group, np.c_[ct.i, ct.j])
    assert frame.log["roughjam/model_id"][0] == list(models.MODELS).index("bumpy")
    traj = tmp_path / "t.gsd"
    r = run_cli("jam", "--model", "bumpy", "--n", "10", "--mu", "0.5", "--N", "16",
                "--trajectory", traj, "--every", "1000")
    assert r.returncode == 0, r.stderr
    with gsd.hoomd.open(traj) as f:
        assert len(f) >= 3


def test_a_bumpy_packing_draws_its_outline_and_contacts(jammed, tmp_path):
    from roughjam.draw import body_outline, draw_packing

    body = body_outline(jammed.surface)
    r = np.hypot(body[:, 0], body[:, 1])
    b, c = jammed.surface.asperity
    assert r.min() == pytest.approx(1.0, abs=1e-3) and r.max() == pytest.approx(b + c, rel=1e-4)
    ax = draw_packing(jammed)
    ax.figure.savefig(tmp_path / "b.png")
