import numpy as np
import pytest

from roughjam import (Fire, FireParams, Status, System, TriangleSurface, evaluate, minimise,
                      smooth_disks)
from roughjam.minimisers import make_minimiser

from helpers import random_configuration


@pytest.mark.parametrize("surface", [smooth_disks(), TriangleSurface(n=10, mu=1.0, eps=0.1),
                                     TriangleSurface(n=10000, mu=1.0, eps=0.1)])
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
    res, _ = minimise(c, smooth_disks(), fire=FireParams(max_iter=10))
    assert not res.converged
    assert res.status == Status.MAX_ITER and res.fire_steps == 10 and res.lbfgs_evaluations == 0
    assert res.max_residual >= 1e-25 and "cap" in res.message


def test_fire_is_deterministic():
    c = random_configuration(N=32, phi=0.9, seed=6)
    s = TriangleSurface(n=100, mu=0.5, eps=0.1)
    (r1, c1), (r2, c2) = minimise(c, s), minimise(c, s)
    assert r1 == r2 and np.array_equal(c1.positions, c2.positions)


def test_already_relaxed_configuration_takes_no_step():
    c = random_configuration(N=16, phi=0.1, seed=0)
    res, _ = minimise(c, smooth_disks())
    res2, _ = minimise(_, smooth_disks())
    assert res2.converged and res2.iterations == 0


@pytest.mark.parametrize("kw, name", [(dict(tol=0.0), "tol"), (dict(max_iter=0), "max_iter"),
                                      (dict(dt_max=-1.0), "dt_max"), (dict(f_dec=1.5), "f_dec"),
                                      (dict(dt_start=5.0), "dt_start"),
                                      (dict(n_delay=2.5), "n_delay")])
def test_invalid_fire_params_rejected(kw, name):
    with pytest.raises(ValueError, match=f"^{name} must be"):
        FireParams(**kw)


@pytest.mark.parametrize("minimiser", ["fire", "lbfgs"])
@pytest.mark.parametrize("surface", [smooth_disks(), TriangleSurface(n=10000, mu=1.0, eps=0.01)])
def test_minimisation_stops_below_the_floor_and_the_minimum_lies_lower(surface, minimiser):
    c = random_configuration(N=32, phi=0.6, seed=2)
    if not surface.smooth:
        c = minimise(c, smooth_disks(), fire=FireParams(max_iter=20))[1]
    system, m = System(c, surface, FireParams().skin), make_minimiser(minimiser)
    V0 = evaluate(c, surface).energy
    floor = 1e-6 * V0
    stopped = m.minimise(system, surface, floor=floor)
    assert stopped.status == Status.BELOW_FLOOR and not stopped.converged
    assert 0 < stopped.iterations and stopped.energy < floor
    assert evaluate(system.config, surface).energy == pytest.approx(stopped.energy, rel=1e-9)
    full = m.minimise(system, surface)
    assert full.converged and full.energy <= stopped.energy
    fresh = System(c, surface, FireParams().skin)
    assert m.minimise(fresh, surface, floor=2 * V0).iterations == 0


def test_system_rejects_a_surface_beyond_its_pair_range():
    system = System(random_configuration(N=16, phi=0.3, seed=1), smooth_disks(), FireParams().skin)
    with pytest.raises(ValueError, match="pair range"):
        Fire().minimise(system, TriangleSurface(n=10, mu=1.0, eps=0.1))


def test_a_system_minimised_twice_is_restarted_from_rest_and_counts_anew():
    """Each minimisation reports its own steps; the second, from a minimum, takes none."""
    c = random_configuration(N=32, phi=0.9, seed=5)
    system, fire = System(c, smooth_disks(), FireParams().skin), Fire()
    first, second = fire.minimise(system, smooth_disks()), fire.minimise(system, smooth_disks())
    assert first.converged and first.fire_steps > 0 and second.converged
    assert second.fire_steps == 0 and second.energy == first.energy
