import numpy as np
import pytest

from roughjam import (FireParams, Lbfgs, LbfgsParams, Status, System, TriangleSurface, evaluate,
                      minimise, smooth_disks)
from roughjam.minimisers import make_minimiser

from helpers import random_configuration


def residual_of(config, surface):
    e = evaluate(config, surface)
    return np.max(np.sum(e.forces**2, axis=1) + (e.torques / config.radii) ** 2), e.energy


@pytest.mark.parametrize("surface", [smooth_disks(), TriangleSurface(n=10, mu=1.0, eps=0.1),
                                     TriangleSurface(n=10000, mu=1.0, eps=0.1)])
def test_lbfgs_reaches_tolerance(surface):
    c = random_configuration(N=32, phi=0.86, seed=5)
    if not surface.smooth:
        c = minimise(c, smooth_disks())[1]
    res, final = minimise(c, surface, minimiser="lbfgs")
    assert res.converged and res.lbfgs_evaluations > 0
    residual, energy = residual_of(final, surface)
    assert residual < 1e-25
    assert res.energy == pytest.approx(energy, rel=1e-9, abs=1e-30)
    assert energy < evaluate(c, surface).energy


def run_lbfgs_only(m, system, surface):
    """The L-BFGS loop alone, without the hand-over to FIRE."""
    from roughjam.lbfgs import LbfgsConstants, LbfgsState, lbfgs_loop

    p = m.params
    c = LbfgsConstants(m.fire.params.tol, float(p.max_iter), 0.0, p.gamma0,
                       p.max_step * float(system.radii.min()), p.c1)
    state = LbfgsState(0.0, float(system.plist.count), 0.0, 0.0, system.plist.scale)
    status, state = lbfgs_loop(system.pos, system.u, system.arc, system.radii, system.inv_rad,
                               system.L, surface.params, system.neighbours(), system.force,
                               m.work(system.N, 3), state, c)
    return Status(status), state


def test_lbfgs_descends_every_step():
    """Each accepted step lowers V (Armijo): stopped after k force evaluations, a run
    stands at its last accepted point, and that energy never rises with k."""
    surface = TriangleSurface(n=10000, mu=1.0, eps=0.1)
    c = minimise(random_configuration(N=32, phi=0.7, seed=4), smooth_disks(),
                 fire=FireParams(max_iter=20))[1]
    energies = []
    for k in range(1, 60):
        system = System(c, surface, FireParams().skin)
        # a FIRE allowed a single step stops at once after L-BFGS's k evaluations
        m = Lbfgs(LbfgsParams(max_iter=k), make_minimiser("fire", FireParams(max_iter=1)))
        status, state = run_lbfgs_only(m, system, surface)
        assert status == Status.MAX_ITER and state.evaluations == k
        assert evaluate(system.config, surface).energy == pytest.approx(state.energy, rel=1e-9)
        energies.append(state.energy)
    assert np.all(np.diff(energies) <= 0) and energies[-1] < 0.5 * energies[0]


def test_lbfgs_hands_over_to_fire_when_its_evaluations_are_spent():
    c = random_configuration(N=32, phi=0.9, seed=5)
    system = System(c, smooth_disks(), FireParams().skin)
    res = Lbfgs(LbfgsParams(max_iter=5)).minimise(system, smooth_disks())
    assert res.converged and res.lbfgs_evaluations == 5 and res.fire_steps > 0
    assert residual_of(system.config, smooth_disks())[0] < 1e-25


def test_lbfgs_is_deterministic():
    c = random_configuration(N=32, phi=0.9, seed=6)
    s = TriangleSurface(n=100, mu=0.5, eps=0.1)
    (r1, c1), (r2, c2) = minimise(c, s, minimiser="lbfgs"), minimise(c, s, minimiser="lbfgs")
    assert r1 == r2 and np.array_equal(c1.positions, c2.positions)


@pytest.mark.parametrize("kw", [dict(memory=0), dict(max_iter=2.5), dict(max_step=-1.0),
                                dict(gamma0=float("nan")), dict(c1=1.0), dict(memory=True)])
def test_invalid_lbfgs_params_rejected(kw):
    with pytest.raises(ValueError, match="must be"):
        LbfgsParams(**kw)


def test_unknown_minimiser_rejected():
    with pytest.raises(ValueError, match="^minimiser must be 'fire' or 'lbfgs'"):
        minimise(random_configuration(N=16, phi=0.3, seed=1), smooth_disks(), minimiser="cg")


def test_lbfgs_refuses_work_arrays_narrower_than_the_coordinates():
    """Rough disks have 3 coordinates a particle: N x 2 work arrays would be overrun."""
    surface = TriangleSurface(n=100, mu=0.5, eps=0.1)
    system = System(random_configuration(N=16, phi=0.7, seed=1), surface, FireParams().skin)
    system.prepare(surface)
    m = Lbfgs()
    m.work = lambda N, nc: Lbfgs.work(m, N, 2)
    with pytest.raises(ValueError, match="nc = 2"):
        run_lbfgs_only(m, system, surface)
