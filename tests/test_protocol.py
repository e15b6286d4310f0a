"""Physics of the jamming protocol: known limits and the paper's counting bounds."""
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from roughjam import FireParams, SineSurface, TriangleSurface, evaluate, smooth_disks
from roughjam.analysis import analyse, equilibrium_matrix, find_rattlers
from roughjam.protocol import JamParams, jam

from helpers import random_configuration


@pytest.fixture(scope="module", params=["fire", "lbfgs"])
def frictionless(request):
    return [jam(smooth_disks(), JamParams(N=128, minimiser=request.param), seed=s)
            for s in range(5)]


def test_frictionless_jams_are_isostatic(frictionless):
    for p in frictionless:
        assert p.jammed, p.reason
        a = analyse(p.config, p.surface, rattler_threshold=3)
        n_prime = p.params.N - a.measurements.n_rattlers
        assert a.measurements.n_contacts == 2 * (n_prime - 1) + 1


def test_frictionless_packing_is_in_the_window_when_reevaluated(frictionless):
    for p in frictionless:
        e = evaluate(p.config, p.surface)
        assert p.params.v_low < e.energy / p.params.N < p.params.v_high
        assert np.max(np.sum(e.forces**2, axis=1)) < p.fire.tol


def test_frictionless_phi_J_in_known_range(frictionless):
    phi = np.array([p.analysis.measurements.phi_J for p in frictionless])
    assert np.all((phi > 0.82) & (phi < 0.86))      # 50:50, 1:1.4, N = 128
    assert 0.83 < phi.mean() < 0.85


def test_jam_is_deterministic():
    a, b = (jam(smooth_disks(), JamParams(N=32), seed=7) for _ in range(2))
    assert np.array_equal(a.config.positions, b.config.positions)
    assert a.fire_steps == b.fire_steps


def test_different_seeds_give_different_packings():
    a, b = (jam(smooth_disks(), JamParams(N=32), seed=s) for s in (1, 2))
    assert not np.array_equal(a.config.positions, b.config.positions)


ROUGH = [(10, 0.5, 0.1), (10, 1.0, 0.01), (10000, 0.5, 0.1), (10000, 2.0, 0.1),
         (10000, 1.0, 0.01), (10000, 1.0, 0.25)]


@pytest.fixture(scope="module", params=[(*r, m) for m in ("fire", "lbfgs") for r in ROUGH],
                ids=lambda p: "n=%s mu=%s eps=%s %s" % p)
def rough(request):
    n, mu, eps, minimiser = request.param
    return jam(TriangleSurface(n=n, mu=mu, eps=eps), JamParams(N=32, minimiser=minimiser), seed=1)


def test_rough_packing_is_in_the_window_and_at_force_balance(rough):
    assert rough.jammed, rough.reason
    e = evaluate(rough.config, rough.surface)
    residual = np.sum(e.forces**2, axis=1) + (e.torques / rough.config.radii) ** 2
    assert residual.max() < rough.fire.tol
    assert rough.params.v_low < e.energy / rough.params.N < rough.params.v_high


def floppy_modes(packing) -> int:
    """3 N' - 2 - rank A: the linear floppy modes of a rough packing's contact network."""
    A, _ = equilibrium_matrix(packing.config, packing.surface, packing.analysis)
    s = np.linalg.svd(A, compute_uv=False)
    return A.shape[0] - 2 - int(np.sum(s > 1e-9 * s[0]))


def test_rough_packing_obeys_counting_bounds(rough):
    """Force balance needs a state of self-stress: 2 N_c - N_m > rank A, which is the paper's
    2 N_c - N_m >= 3 N' - 1 when the network has no linear floppy mode (rank A = 3 N' - 2);
    each floppy mode, held at second order by the profile's curvature, lowers the bound by one."""
    m = rough.analysis.measurements
    n_prime = rough.params.N - m.n_rattlers
    floppy = floppy_modes(rough)
    assert floppy >= 0
    assert 2 * m.n_contacts - m.n_mobilised + floppy >= 3 * n_prime - 1
    assert m.z_J <= 6.0
    if rough.surface.to_attrs().get("eps") == 0.25:
        assert m.n_m == 0.0


def test_papers_counting_bound_holds_on_average():
    """z_J >= 3 + n_m (paper) over an ensemble, where a packing with floppy modes is rare."""
    slack = []
    for seed in range(6):
        p = jam(TriangleSurface(n=10000, mu=0.5, eps=0.1), JamParams(N=32), seed=seed)
        m = p.analysis.measurements
        slack.append(2 * m.n_contacts - m.n_mobilised - 3 * (32 - m.n_rattlers) + 1)
    assert np.mean(slack) >= 0.0


def test_equilibrium_matrix_gives_the_forces_of_the_contacts():
    for surface in (TriangleSurface(n=10000, mu=0.5, eps=0.1), smooth_disks()):
        c = random_configuration(N=24, phi=0.9, seed=3)
        a = analyse(c, surface, rattler_threshold=0)
        A, f = equilibrium_matrix(c, surface, a)
        e = evaluate(c, surface)
        generalised = np.column_stack([e.forces, e.torques / c.radii]).ravel()
        assert a.kept.all() and np.abs(e.forces).max() > 1e-3
        assert np.allclose(A @ f, generalised, rtol=0, atol=1e-10)
        assert A.shape[1] == (a.measurements.n_contacts if surface.smooth else
                              2 * a.measurements.n_contacts - a.measurements.n_mobilised)


def test_failed_jam_is_reported_not_a_packing():
    p = jam(smooth_disks(), JamParams(N=32), seed=0, fire=FireParams(max_iter=3))
    assert p.status == "failed" and "fire iteration cap" in p.reason and p.analysis is None
    p = jam(smooth_disks(), JamParams(N=32, max_steps=10), seed=0)
    assert p.status == "failed" and "max_steps" in p.reason


def same_packing(a, b):
    return (np.array_equal(a.config.positions, b.config.positions)
            and np.array_equal(a.config.angles, b.config.angles)
            and a.config.box_length == b.config.box_length
            and (a.status, a.reason, a.steps, a.flips, a.fire_steps, a.lbfgs_evaluations)
            == (b.status, b.reason, b.steps, b.flips, b.fire_steps, b.lbfgs_evaluations))


def python_loop(**kw):
    """``jam``'s keywords that make it take its steps in Python: an observer."""
    return dict(kw, observer=lambda event, config, info: None)


@pytest.mark.parametrize("surface, params, fire", [
    (smooth_disks(), JamParams(N=32), FireParams()),
    (smooth_disks(), JamParams(N=32, stop_below_window=False), FireParams()),
    (smooth_disks(), JamParams(N=32, dphi_min=1e-6), FireParams()),     # |dphi| too small
    (smooth_disks(), JamParams(N=32), FireParams(max_iter=300)),        # a minimisation fails
    (TriangleSurface(n=100, mu=0.5, eps=0.1), JamParams(N=32), FireParams()),
    (TriangleSurface(n=10000, mu=1.0, eps=0.01), JamParams(N=24), FireParams(parallel_from=16)),
    (smooth_disks(), JamParams(N=32, minimiser="lbfgs"), FireParams()),
    (smooth_disks(), JamParams(N=32, minimiser="lbfgs", stop_below_window=False), FireParams()),
    (smooth_disks(), JamParams(N=32, minimiser="lbfgs"), FireParams(max_iter=30)),  # FIRE fails
    (smooth_disks(), JamParams(N=32, minimiser="lbfgs", dphi_min=1e-6), FireParams()),
    (TriangleSurface(n=100, mu=0.5, eps=0.1), JamParams(N=32, minimiser="lbfgs"), FireParams()),
])
def test_compiled_steps_give_the_python_loops_packing_bit_for_bit(surface, params, fire):
    compiled = jam(surface, params, 3, fire)
    assert same_packing(compiled, jam(surface, params, 3, **python_loop(fire=fire)))
    short = replace(params, max_steps=50)
    assert same_packing(jam(surface, short, 3, fire), jam(surface, short, 3, **python_loop(fire=fire)))


@pytest.mark.parametrize("minimiser", ["fire", "lbfgs"])
def test_compiled_steps_resume_exactly_after_the_pair_list_fills(monkeypatch, minimiser):
    """A pair list with no room to spare (trimmed to its pairs after every build) fills
    whenever the compression adds a pair, also inside a minimisation: the steps stop, the
    list is enlarged and the minimisation goes on where it stopped.  FIRE reaches the
    packing of a roomy list bit for bit; L-BFGS starts its history afresh there
    (``lbfgs_loop``), so its packing depends on where the list filled (and here also on the
    path: this patch trims the lists built from Python, not those built in compiled code),
    and is jammed."""
    from roughjam import neighbours

    surface = TriangleSurface(n=100, mu=0.5, eps=0.1)
    params = JamParams(N=32, minimiser=minimiser)
    roomy = jam(surface, params, 1)
    overflows, build = [], neighbours.PairList.build

    def tight(self, *args):
        overflows.append(self.count > len(self.pairs))
        build(self, *args)
        self.pairs = self.pairs[:self.count].copy()           # full to the last pair

    monkeypatch.setattr(neighbours.PairList, "build", tight)
    packing = jam(surface, params, 1)
    assert sum(overflows) > 10                                 # the list filled, often
    if minimiser == "fire":
        assert same_packing(packing, roomy)
    else:
        assert packing.status == roomy.status == "jammed" and packing.lbfgs_evaluations > 0


def test_a_failed_lbfgs_step_is_reported_from_the_compiled_steps():
    """FIRE's cap, hit after L-BFGS handed over, ends the jam inside the steps, named."""
    p = jam(smooth_disks(), JamParams(N=32, minimiser="lbfgs"), 3, FireParams(max_iter=30))
    assert p.status == "failed" and p.steps > 0 and p.reason.startswith("fire ")
    assert p.lbfgs_evaluations > 0


def test_compiled_steps_report_progress_by_batches():
    seen = []
    p = jam(smooth_disks(), JamParams(N=32), 0, progress=seen.append)
    steps = [s["steps"] for s in seen]
    assert steps == sorted(steps) and steps[-1] == p.steps and len(seen) < p.steps
    assert sum(s["iterations"] for s in seen) < p.fire_steps     # the start's relaxation apart
    assert p.params.v_low < seen[-1]["energy_per_particle"] < p.params.v_high


def test_roughness_beyond_model_range_warns():
    p = jam(TriangleSurface(n=10, mu=2.0, eps=0.1), JamParams(N=16, max_steps=1), seed=0)
    assert any("roughness amplitude" in w for w in p.warnings)
    assert not jam(TriangleSurface(n=10000, mu=2.0, eps=0.1), JamParams(N=16, max_steps=1)).warnings


def test_lbfgs_beyond_mu_1_warns_that_phi_J_differs_from_fire():
    def warnings(mu, minimiser):
        p = jam(TriangleSurface(n=10000, mu=mu, eps=0.1), JamParams(N=16, max_steps=1, minimiser=minimiser))
        return p.warnings

    assert any("phi_J" in w and "lbfgs" in w for w in warnings(2.0, "lbfgs"))
    assert not warnings(1.0, "lbfgs")
    assert not warnings(2.0, "fire")


@pytest.mark.parametrize("minimiser", ["fire", "lbfgs"])
def test_a_sine_packing_is_at_force_balance_with_no_mobilised_contact(minimiser):
    """The sine profile has no linear piece: n_m = 0, so the counting bound is z_J >= 3."""
    p = jam(SineSurface(n=100, mu=1.0), JamParams(N=32, minimiser=minimiser), seed=2)
    assert p.jammed, p.reason
    m = p.analysis.measurements
    assert m.n_mobilised == 0 and m.max_residual < p.fire.tol
    assert 2 * m.n_contacts + floppy_modes(p) >= 3 * (32 - m.n_rattlers) - 1
    assert 3.0 - 1e-9 <= m.z_J + 2 * floppy_modes(p) / (32 - m.n_rattlers) and m.z_J < 4.0


def test_a_jam_reports_fire_steps_and_lbfgs_evaluations_apart():
    fire = jam(smooth_disks(), JamParams(N=16), seed=1)
    lbfgs = jam(smooth_disks(), JamParams(N=16, minimiser="lbfgs"), seed=1)
    assert fire.fire_steps > 0 and fire.lbfgs_evaluations == 0
    assert lbfgs.lbfgs_evaluations > 0 and lbfgs.fire_steps > 0


def test_too_small_box_fails_cleanly():
    p = jam(TriangleSurface(n=10, mu=2.0, eps=0.1), JamParams(N=8), seed=0)
    assert p.status == "failed" and "too small" in p.reason


def test_rattlers_are_removed_iteratively():
    # chain 0-1-2-3 plus a triangle 4-5-6 with 3 attached to 4
    i = np.array([0, 1, 2, 4, 5, 4, 3])
    j = np.array([1, 2, 3, 5, 6, 6, 4])
    assert find_rattlers(7, i, j, 2).tolist() == [True] * 4 + [False] * 3
    assert find_rattlers(7, i, j, 3).all()


@pytest.mark.parametrize("kw", [dict(N=1), dict(phi_start=1.2), dict(dphi=-1e-4),
                                dict(v_high=1e-17), dict(radius_small=0.0), dict(N=12.5),
                                dict(stop_below_window=1), dict(minimiser="bfgs")])
def test_invalid_protocol_parameters_rejected(kw):
    with pytest.raises(ValueError, match="must be"):
        JamParams(**kw)


PLAIN_FIRE = FireParams(dt_start=0.1, h_ref=1e-300)   # no warm dt, no corner bound on dt


@pytest.mark.parametrize("surface, N", [(smooth_disks(), 32), (TriangleSurface(n=10000, mu=1.0, eps=0.01), 16)],
                         ids=["frictionless", "n=1e4 mu=1 eps=0.01"])
def test_speed_ups_keep_the_physics(surface, N):
    """The defaults (full first step, corner-curvature dt bound, unjammed minimisations
    stopped below the window), and L-BFGS, against plain FIRE run to tolerance at every
    step: over 10 seeds the means of phi_J, z_J and n_m agree within 3 standard errors."""
    runs, iterations = {}, {}
    for name, params, fire in (("fast", JamParams(N=N), FireParams()),
                               ("lbfgs", JamParams(N=N, minimiser="lbfgs"), FireParams()),
                               ("plain", JamParams(N=N, stop_below_window=False), PLAIN_FIRE)):
        ps = [jam(surface, params, seed=k, fire=fire) for k in range(10)]
        assert all(p.jammed for p in ps)
        ms = [p.analysis.measurements for p in ps]
        runs[name] = {q: np.array([getattr(m, q) for m in ms]) for q in ("phi_J", "z_J", "n_m")}
        iterations[name] = sum(p.fire_steps + p.lbfgs_evaluations for p in ps)
    assert iterations["fast"] < iterations["plain"]
    for variant in ("fast", "lbfgs"):
        for q in ("phi_J", "z_J", "n_m"):
            a, b = runs[variant][q], runs["plain"][q]
            se = np.sqrt(a.var(ddof=1) / len(a) + b.var(ddof=1) / len(b))
            assert abs(a.mean() - b.mean()) <= 3 * se + 1e-12, (variant, q)


DETERMINISM = """
import hashlib
import roughjam as rj
from roughjam.protocol import JamParams, jam
for minimiser in ("fire", "lbfgs"):
    for surface in (rj.smooth_disks(), rj.TriangleSurface(n=10000, mu=1.0, eps=0.1)):
        p = jam(surface, JamParams(N=32, minimiser=minimiser), 3)
        print(p.fire_steps, p.lbfgs_evaluations, hashlib.sha256(p.config.positions.tobytes()).hexdigest())
"""


@pytest.mark.slow
def test_a_jam_is_the_same_compiled_afresh_or_loaded_from_the_cache(tmp_path):
    """Bit for bit: compiled code must not depend on what was compiled beside it (a
    reassociating reduction did, so a seed's packing changed once the cache was warm;
    a fastmath L-BFGS loop compiled first changed FIRE's packings).  Three ways to the
    same code: compiled afresh with L-BFGS first (into a cache of its own), loaded from
    that cache with FIRE first, and this process's, compiled FIRE first by the suite's
    warm-up into the package's cache."""
    import contextlib
    import io

    def run(script):
        env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
        return subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                              text=True, check=True, timeout=600).stdout.splitlines()
    lbfgs_first = DETERMINISM.replace('("fire", "lbfgs")', '("lbfgs", "fire")')
    afresh = run(lbfgs_first)
    assert list((tmp_path / "cache").rglob("*.nbi")), "the first run must fill the cache"
    cached = run(DETERMINISM)
    assert cached == afresh[2:] + afresh[:2] and len(cached) == 4
    here = io.StringIO()
    with contextlib.redirect_stdout(here):
        exec(DETERMINISM, {})
    assert here.getvalue().splitlines() == cached
