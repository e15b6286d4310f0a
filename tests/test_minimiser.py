import numpy as np
import pytest

from roughjam import FireParams, LbfgsParams, Surface, evaluate, minimise, smooth_disks
from roughjam.minimiser import BELOW_FLOOR, MAX_ITER, Workspace

from conftest import random_configuration


@pytest.mark.parametrize("surface", [smooth_disks(), Surface(n=10, mu=1.0, eps=0.1),
                                     Surface(n=10000, mu=1.0, eps=0.1)])
def test_fire_reaches_tolerance(surface):
    c = random_configuration(N=32, phi=0.86, seed=5)
    if not surface.smooth:   # rough contacts start from small overlaps, as in the protocol
        c = minimise(c, smooth_disks())[1]
    res, final = minimise(c, surface)
    assert res.converged and res.iterations > 0
    e = evaluate(final, surface)
    residual = np.max(np.sum(e.forces**2, axis=1) + (e.torques / final.radii) ** 2)
    assert residual < 1e-25
    assert res.max_residual == pytest.approx(residual, rel=1e-3, abs=1e-40)
    assert res.energy == pytest.approx(e.energy, rel=1e-9, abs=1e-30)
    assert e.energy < evaluate(c, surface).energy


def test_fire_reports_the_iteration_cap():
    c = random_configuration(N=32, phi=0.9, seed=5)
    res, _ = minimise(c, smooth_disks(), FireParams(max_iter=10))
    assert not res.converged
    assert res.status == MAX_ITER and res.iterations == 10
    assert res.max_residual >= 1e-25 and "cap" in res.message


def test_fire_is_deterministic():
    c = random_configuration(N=32, phi=0.9, seed=6)
    s = Surface(n=100, mu=0.5, eps=0.1)
    (r1, c1), (r2, c2) = minimise(c, s), minimise(c, s)
    assert r1 == r2 and np.array_equal(c1.positions, c2.positions)


def test_already_relaxed_configuration_takes_no_step():
    c = random_configuration(N=16, phi=0.1, seed=0)
    res, _ = minimise(c, smooth_disks())
    res2, _ = minimise(_, smooth_disks())
    assert res2.converged and res2.iterations == 0


@pytest.mark.parametrize("kw", [dict(tol=0.0), dict(max_iter=0), dict(dt_max=-1.0),
                                dict(f_dec=1.5), dict(dt_start=5.0)])
def test_invalid_fire_params_rejected(kw):
    with pytest.raises(ValueError):
        FireParams(**kw)


@pytest.mark.parametrize("method", ["fire", "lbfgs"])
@pytest.mark.parametrize("surface", [smooth_disks(), Surface(n=10000, mu=1.0, eps=0.01)])
def test_minimisation_stops_below_the_floor_and_the_minimum_lies_lower(surface, method):
    c = random_configuration(N=32, phi=0.6, seed=2)
    if not surface.smooth:
        c = minimise(c, smooth_disks(), FireParams(max_iter=20))[1]
    ws = Workspace(c, surface)
    V0 = evaluate(c, surface).energy
    floor = 1e-6 * V0
    stopped = ws.minimise(floor=floor, method=method)
    assert stopped.status == BELOW_FLOOR and not stopped.converged
    assert 0 < stopped.iterations and stopped.energy < floor
    assert evaluate(ws.config, surface).energy == pytest.approx(stopped.energy, rel=1e-9)
    full = ws.minimise(method=method)
    assert full.converged and full.energy <= stopped.energy
    assert Workspace(c, surface).minimise(floor=2 * V0, method=method).iterations == 0


def test_workspace_rejects_a_surface_beyond_its_pair_range():
    ws = Workspace(random_configuration(N=16, phi=0.3, seed=1), smooth_disks())
    with pytest.raises(ValueError, match="pair range"):
        ws.minimise(Surface(n=10, mu=1.0, eps=0.1))


def residual_of(config, surface):
    e = evaluate(config, surface)
    return np.max(np.sum(e.forces**2, axis=1) + (e.torques / config.radii) ** 2), e.energy


@pytest.mark.parametrize("surface", [smooth_disks(), Surface(n=10, mu=1.0, eps=0.1),
                                     Surface(n=10000, mu=1.0, eps=0.1)])
def test_lbfgs_reaches_tolerance(surface):
    c = random_configuration(N=32, phi=0.86, seed=5)
    if not surface.smooth:
        c = minimise(c, smooth_disks())[1]
    res, final = minimise(c, surface, method="lbfgs")
    assert res.converged and res.iterations > 0
    residual, energy = residual_of(final, surface)
    assert residual < 1e-25
    assert res.energy == pytest.approx(energy, rel=1e-9, abs=1e-30)
    assert energy < evaluate(c, surface).energy


def test_lbfgs_descends_every_step():
    """Each accepted step lowers V (Armijo): stopped after k force evaluations, a run
    stands at its last accepted point, and that energy never rises with k."""
    surface = Surface(n=10000, mu=1.0, eps=0.1)
    c = minimise(random_configuration(N=32, phi=0.7, seed=4), smooth_disks(), FireParams(max_iter=20))[1]
    energies = []
    for k in range(1, 60):
        ws = Workspace(c, surface, lbfgs=LbfgsParams(max_iter=k))
        status, evaluations, V, _ = ws._lbfgs(surface.params, True, 0.0)
        assert status == MAX_ITER and evaluations == k
        assert evaluate(ws.config, surface).energy == pytest.approx(V, rel=1e-9)
        energies.append(V)
    assert np.all(np.diff(energies) <= 0) and energies[-1] < 0.5 * energies[0]


def test_lbfgs_hands_over_to_fire_when_its_evaluations_are_spent():
    c = random_configuration(N=32, phi=0.9, seed=5)
    ws = Workspace(c, smooth_disks(), lbfgs=LbfgsParams(max_iter=5))
    res = ws.minimise(method="lbfgs")
    assert res.converged and res.iterations > 5
    assert residual_of(ws.config, smooth_disks())[0] < 1e-25


def test_lbfgs_is_deterministic():
    c = random_configuration(N=32, phi=0.9, seed=6)
    s = Surface(n=100, mu=0.5, eps=0.1)
    (r1, c1), (r2, c2) = minimise(c, s, method="lbfgs"), minimise(c, s, method="lbfgs")
    assert r1 == r2 and np.array_equal(c1.positions, c2.positions)


@pytest.mark.parametrize("kw", [dict(memory=0), dict(max_iter=2.5), dict(max_step=-1.0),
                                dict(gamma0=float("nan")), dict(c1=1.0), dict(memory=True)])
def test_invalid_lbfgs_params_rejected(kw):
    with pytest.raises(ValueError, match="must be"):
        LbfgsParams(**kw)


def test_unknown_method_rejected():
    ws = Workspace(random_configuration(N=16, phi=0.3, seed=1), smooth_disks())
    with pytest.raises(ValueError, match="method must be"):
        ws.minimise(method="cg")
