import numpy as np
import pytest

from roughjam import Configuration, SineSurface, TriangleSurface, contacts, evaluate, smooth_disks
from roughjam import kernels
from roughjam.kernels import overlap
from roughjam.neighbours import R_SUM, PairList

from helpers import random_configuration

SURFACES = [(2, 0.5, 0.25), (10, 1.0, 0.1), (100, 2.0, 0.01), (10000, 1.0, 0.01),
            (10000, 10.0, 0.01), (10000, 0.1, 0.1)]
SINES = [SineSurface(n=10, mu=1.0), SineSurface(n=100, mu=2.0), SineSurface(n=10000, mu=1.0)]


def numerical_gradient(config, surface, step):
    pos, ang = np.array(config.positions), np.array(config.angles)
    gx = np.zeros_like(pos)
    gu = np.zeros_like(ang)

    def V(p, a):
        return evaluate(Configuration(p, a, config.radii, config.box_length), surface).energy

    for i in range(config.N):
        for a in range(2):
            p1, p2 = pos.copy(), pos.copy()
            p1[i, a] += step
            p2[i, a] -= step
            gx[i, a] = (V(p1, ang) - V(p2, ang)) / (2 * step)
        a1, a2 = ang.copy(), ang.copy()
        a1[i] += step
        a2[i] -= step
        gu[i] = (V(pos, a1) - V(pos, a2)) / (2 * step)
    return gx, gu


@pytest.mark.parametrize("n, mu, eps", SURFACES)
def test_forces_and_torques_are_minus_the_gradient(n, mu, eps):
    s = TriangleSurface(n=n, mu=mu, eps=eps)
    c = random_configuration(N=24, phi=0.85, seed=n)
    e = evaluate(c, s)
    assert e.energy > 0
    step = min(1e-6, 0.01 * 2 * np.pi * eps / n)
    gx, gu = numerical_gradient(c, s, step)
    assert np.linalg.norm(e.forces + gx) <= 1e-6 * np.linalg.norm(e.forces)
    assert np.linalg.norm(e.torques + gu) <= 1e-6 * np.linalg.norm(e.torques)


@pytest.mark.parametrize("s", SINES, ids=str)
def test_sine_forces_and_torques_are_minus_the_gradient(s):
    c = random_configuration(N=24, phi=0.85, seed=s.n)
    e = evaluate(c, s)
    gx, gu = numerical_gradient(c, s, min(1e-6, 1e-4 / s.n))
    assert np.linalg.norm(e.forces + gx) <= 1e-6 * np.linalg.norm(e.forces)
    assert np.linalg.norm(e.torques + gu) <= 1e-6 * np.linalg.norm(e.torques)


@pytest.mark.parametrize("s", SINES, ids=str)
@pytest.mark.parametrize("seed", range(3))
def test_sine_pairs_are_invariant_under_rolling_and_global_rotation(s, seed):
    pos, u, rad = two_disks(seed)
    h0 = pair_h(pos, u, rad, 100.0, s)
    rolled = u + np.array([0.37 / rad[0], -0.37 / rad[1]])
    a = 0.81
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    assert pair_h(pos, rolled, rad, 100.0, s) == pytest.approx(h0, abs=1e-13)
    assert pair_h((pos - 50.0) @ rot.T + 50.0, u + a, rad, 100.0, s) == pytest.approx(h0, abs=1e-11)
    assert pair_h(pos, u, rad, 100.0, s, 1, 0) == pytest.approx(h0, abs=1e-11)


def test_total_force_vanishes(config):
    e = evaluate(config, TriangleSurface(n=10, mu=1.0, eps=0.1))
    assert np.allclose(e.forces.sum(axis=0), 0, atol=1e-12)


def pair_h(pos, u, rad, L, s, i=0, j=1):
    _, _, _, h, _, _ = overlap(i, j, pos, u, rad, L, s.params, True, 1e9)
    return h


def two_disks(seed):
    rng = np.random.default_rng(seed)
    rad = np.array([0.5, 0.7])
    angle = rng.uniform(-np.pi, np.pi)
    r = 1.2 * (1 + 0.05 * rng.normal())
    pos = np.array([[50.0, 50.0], [50.0 + r * np.cos(angle), 50.0 + r * np.sin(angle)]])
    return pos, rng.normal(scale=5, size=2), rad


@pytest.mark.parametrize("n, mu, eps", SURFACES)
@pytest.mark.parametrize("seed", range(5))
def test_rolling_without_slip_leaves_h_unchanged(n, mu, eps, seed):
    s = TriangleSurface(n=n, mu=mu, eps=eps)
    pos, u, rad = two_disks(seed)
    d = 0.37
    rolled = u + np.array([d / rad[0], -d / rad[1]])
    assert pair_h(pos, rolled, rad, 100.0, s) == pytest.approx(pair_h(pos, u, rad, 100.0, s),
                                                               abs=1e-13)


@pytest.mark.parametrize("n, mu, eps", SURFACES)
@pytest.mark.parametrize("seed", range(5))
def test_global_rotation_leaves_h_unchanged(n, mu, eps, seed):
    s = TriangleSurface(n=n, mu=mu, eps=eps)
    pos, u, rad = two_disks(seed)
    a = 0.81
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    pos2 = (pos - 50.0) @ rot.T + 50.0
    h0, h1 = pair_h(pos, u, rad, 100.0, s), pair_h(pos2, u + a, rad, 100.0, s)
    assert h1 == pytest.approx(h0, abs=1e-11)


@pytest.mark.parametrize("n", [2, 10, 10000])
def test_h_is_symmetric_for_even_n(n):
    s = TriangleSurface(n=n, mu=1.0, eps=0.1)
    for seed in range(5):
        pos, u, rad = two_disks(seed)
        assert pair_h(pos, u, rad, 100.0, s, 0, 1) == pytest.approx(
            pair_h(pos, u, rad, 100.0, s, 1, 0), abs=1e-11)


def harmonic_disks(c):
    """Independent numpy reference: V = sum (r - R_i - R_j)^2 / 2 over overlaps."""
    d = c.positions[None, :, :] - c.positions[:, None, :]
    d -= c.box_length * np.round(d / c.box_length)
    r = np.linalg.norm(d, axis=2)
    np.fill_diagonal(r, np.inf)
    h = np.minimum(r - (c.radii[:, None] + c.radii[None, :]), 0.0)
    V = 0.25 * np.sum(h**2)
    F = np.sum((h / r)[:, :, None] * d, axis=1)
    return V, F


def test_mu_zero_is_exactly_harmonic_disks(config):
    V, F = harmonic_disks(config)
    for s in (smooth_disks(), TriangleSurface(n=10000, mu=0.0, eps=0.01)):
        e = evaluate(config, s)
        assert e.energy == pytest.approx(V, rel=1e-13)
        assert np.allclose(e.forces, F, atol=1e-13)
        assert np.all(e.torques == 0.0)


def test_contact_force_ratio_is_the_papers(config):
    s = TriangleSurface(n=100, mu=1.5, eps=0.1)
    ct = contacts(config, s)
    assert len(ct) > 10 and np.all(ct.f_n > 0) and np.all(ct.h < 0)
    d = config.positions[ct.j] - config.positions[ct.i]
    d -= config.box_length * np.round(d / config.box_length)
    r = np.linalg.norm(d, axis=1)
    R = config.radii[ct.i] + config.radii[ct.j]
    fp = s.f(ct.omega)[1]
    assert np.allclose(np.abs(ct.f_t / ct.f_n), R / r * np.abs(fp), rtol=1e-12)
    assert np.array_equal(ct.mobilised, np.abs(fp) == s.mu)


def test_contact_forces_balance_the_total_force(config):
    """The forces on each particle are the sums of its contact forces."""
    s = TriangleSurface(n=10, mu=1.0, eps=0.1)
    ct, e = contacts(config, s), evaluate(config, s)
    d = config.positions[ct.j] - config.positions[ct.i]
    d -= config.box_length * np.round(d / config.box_length)
    n = d / np.linalg.norm(d, axis=1)[:, None]
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    fj = ct.f_n[:, None] * n + ct.f_t[:, None] * t
    F = np.zeros_like(e.forces)
    np.add.at(F, ct.j, fj)
    np.add.at(F, ct.i, -fj)
    assert np.allclose(F, e.forces, atol=1e-12)


@pytest.mark.parametrize("change, name", [
    (dict(positions=np.zeros((1, 2)), angles=[0.0], radii=[1.0]), "positions"),
    (dict(positions=np.zeros((3, 3))), "positions"),
    (dict(angles=np.zeros(4)), "angles"),
    (dict(radii=np.ones(2)), "radii"),
    (dict(radii=[0.5, -0.5, 0.5]), "radii"),
    (dict(radii=[0.5, 0.0, 0.5]), "radii"),
    (dict(box_length=0.0), "box_length"),
    (dict(box_length=-3.0), "box_length"),
    (dict(box_length=float("nan")), "box_length"),
    (dict(positions=[[0, 0], [1, np.nan], [2, 2]]), "positions"),
    (dict(angles=[0, np.inf, 0]), "angles")])
def test_invalid_configuration_rejected(change, name):
    args = dict(positions=np.zeros((3, 2)), angles=np.zeros(3), radii=np.ones(3) * 0.5,
                box_length=10.0)
    args.update(change)
    with pytest.raises(ValueError, match=f"^{name} must"):
        Configuration(**args)


def test_box_too_small_for_minimum_image_rejected():
    c = Configuration(np.zeros((2, 2)) + [[0, 0], [1, 1]], np.zeros(2), [0.5, 0.7], 2.5)
    with pytest.raises(ValueError, match="^box_length must exceed"):
        evaluate(c, smooth_disks())


@pytest.mark.parametrize("turn", [0.01, 0.3, 1.9], ids=["series", "atan2", "reversed"])
def test_stale_pair_table_gives_the_fresh_forces(turn):
    """Between list builds the kernel turns theta by the series or, beyond T_MAX, atan2."""
    s = TriangleSurface(n=100, mu=0.5, eps=0.1)
    rad, L, u = np.array([0.5, 0.7]), 10.0, np.array([0.3, -0.2])
    pos = np.array([[5.0, 5.0], [6.19, 5.0]])
    plist = PairList(2, 1 + s.max_f, 0.1)
    plist.build(pos.copy(), rad, L)
    moved = pos.copy()
    moved[1] = pos[0] + 1.19 * np.array([np.cos(turn), np.sin(turn)])
    force = np.zeros((2, 3))
    V = kernels.energy_forces(moved, rad * u, L, plist.pairs, plist.table, plist.count, s.params,
                              force)
    fresh = evaluate(Configuration(moved, u, rad, L), s)
    assert fresh.energy > 0
    assert V == pytest.approx(fresh.energy, rel=1e-12)
    assert np.allclose(force[:, :2], fresh.forces, rtol=1e-10, atol=0)
    assert np.allclose(force[:, 2] * rad, fresh.torques, rtol=1e-10, atol=0)


def test_stale_pair_table_after_small_moves_matches_a_fresh_one(config):
    s = TriangleSurface(n=10000, mu=1.0, eps=0.01)
    skin = 0.1
    plist = PairList(config.N, 1 + s.max_f, skin)
    pos = config.positions.copy()
    plist.build(pos, config.radii, config.box_length)
    step = np.random.default_rng(1).normal(size=pos.shape)
    moved = pos + 0.49 * skin * step / np.linalg.norm(step, axis=1).max()
    force = np.zeros((config.N, 3))
    V = kernels.energy_forces(moved, config.radii * config.angles, config.box_length,
                              plist.pairs, plist.table, plist.count, s.params, force)
    fresh = evaluate(Configuration(moved, config.angles, config.radii, config.box_length), s)
    assert V == pytest.approx(fresh.energy, rel=1e-10)
    assert np.abs(force[:, :2] - fresh.forces).max() <= 1e-9 * np.abs(fresh.forces).max()


def test_asin_series_is_exact_to_rounding_within_its_range():
    from fractions import Fraction
    from math import factorial

    coefficients = [kernels.C0, kernels.C1, kernels.C2, kernels.C3, kernels.C4]
    for k, c in enumerate(coefficients):
        assert c == float(Fraction(factorial(2 * k), 4**k * factorial(k) ** 2 * (2 * k + 1)))
    x = np.linspace(-kernels.T_MAX, kernels.T_MAX, 2001)
    series = np.array([kernels.asin_series(v) for v in x])
    exact = np.arcsin(x)
    assert np.all(np.abs(series - exact) <= 4 * np.spacing(np.abs(exact)))


def test_harmonic_disk_kernel_clears_the_torque_column(config):
    plist = PairList(config.N, 1.0, 0.1)
    pos = config.positions.copy()
    plist.build(pos, config.radii, config.box_length)
    force = np.full((config.N, 3), 7.0)
    kernels.energy_forces(pos, None, config.box_length, plist.pairs, plist.table, plist.count,
                          np.zeros(6), force)
    assert np.all(force[:, 2] == 0.0)
    assert np.allclose(force[:, :2], evaluate(config, smooth_disks()).forces, rtol=0, atol=1e-15)


def test_harmonic_disk_loops_with_and_without_the_contact_branch_agree_bit_for_bit():
    c = random_configuration(N=200, phi=0.8)
    plist = PairList(c.N, 1.0, 0.3)
    pos = c.positions.copy()
    plist.build(pos, c.radii, c.box_length)
    d = pos[plist.pairs[:plist.count, 1]] - pos[plist.pairs[:plist.count, 0]]
    d -= c.box_length * np.round(d / c.box_length)
    apart = np.hypot(d[:, 0], d[:, 1]) >= plist.table[R_SUM, :plist.count]
    assert 0.2 < apart.mean() < 0.8          # both kinds of pairs are in the list
    out = []
    for size in (None, kernels.PAIR_BLOCK):           # V summed in pair order, by blocks
        for skip_apart in (True, False):
            force = np.full((c.N, 3), 7.0)
            V = kernels.smooth_pairs(pos, c.box_length, plist.pairs, plist.table, plist.count,
                                     force, skip_apart, size)
            out.append((V, force))
    (V0, F0), (V1, F1), (V2, F2), (V3, F3) = out
    assert V0 == V1 and V2 == V3 and V0 == pytest.approx(V2, rel=1e-14)
    assert all(np.array_equal(F0, F) for F in (F1, F2, F3))
    V, F = harmonic_disks(c)
    assert V1 == pytest.approx(V, rel=1e-13) and np.allclose(F1[:, :2], F, atol=1e-13)
