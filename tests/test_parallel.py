"""The parallel engine: the serial kernels' forces, and the same bits on any number of threads."""
import os
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

import roughjam as rj
from roughjam import kernels
from roughjam.analysis import analyse
from roughjam.neighbours import SERIES_OK, index_pairs
from roughjam.protocol import JamParams, jam

from helpers import random_configuration

SURFACES = [rj.smooth_disks(), rj.TriangleSurface(n=10000, mu=1.0, eps=0.1),
            rj.TriangleSurface(n=10, mu=0.5, eps=0.1), rj.SineSurface(n=10, mu=0.5)]


def serial_and_parallel(surface, skin, move):
    """(V, force) of the serial and of the parallel kernels on one pair list, the centres
    moved by about ``move`` since its build (so that some pairs need atan2)."""
    config = random_configuration(N=1500, phi=0.9, seed=2)
    s = rj.System(config, surface, skin)
    s.pos += np.random.default_rng(0).normal(scale=move, size=s.pos.shape)
    p, arc = s.plist, None if surface.smooth else s.arc
    forces = np.zeros_like(s.force), np.zeros_like(s.force)
    V = kernels.energy_forces(s.pos, arc, s.L, p.pairs, p.table, p.count, surface.params,
                              forces[0])
    index = p.index()
    index_pairs(p.pairs, p.count, *index)
    V_par = 0.0                          # the engine's tasks, in block order
    for b in range(kernels.n_blocks(p.count, kernels.PAIR_BLOCK)):
        V_par += kernels.pair_block(s.pos, arc, s.L, p.pairs, p.table, p.count,
                                    surface.params, b)
    for b in range(kernels.n_blocks(s.N, kernels.PARTICLE_BLOCK)):
        kernels.gather_forces(p.table, *index, forces[1], arc, *kernels.block(b, s.N,
                                                                               kernels.PARTICLE_BLOCK))
    assert p.count > 2 * kernels.PAIR_BLOCK and s.N > 2 * kernels.PARTICLE_BLOCK
    force_blocks = np.zeros_like(s.force)                # a team of one: serial, V by blocks
    V_blocks = kernels.energy_forces(s.pos, arc, s.L, p.pairs, p.table, p.count, surface.params,
                                     force_blocks, kernels.PAIR_BLOCK)
    return ((V, forces[0]), (V_par, forces[1]), (V_blocks, force_blocks),
            p.table[SERIES_OK, :p.count])


@pytest.mark.parametrize("surface", SURFACES, ids=lambda s: s.name)
def test_parallel_forces_are_the_serial_ones_bit_for_bit(surface):
    """Each particle's force is summed in the serial scatter's order; V in blocks, which
    the serial kernels sum alike when asked (``by_blocks``, a team of one)."""
    for skin, move in ((0.05, 0.0), (0.5, 0.1)):
        (V, force), (V_par, force_par), (V_blocks, force_blocks), series_ok = \
            serial_and_parallel(surface, skin, move)
        assert np.array_equal(force, force_par) and np.array_equal(force, force_blocks)
        assert V_par == pytest.approx(V, rel=1e-12) and V > 0
        assert V_blocks == V_par
        if move and not surface.smooth:
            assert (series_ok == 0).any(), "some pairs must take the atan2 path"


THREADS = """
import hashlib, sys
import numba
import roughjam as rj
import roughjam.fire
sys.path.insert(0, {tests!r})
from helpers import random_configuration

roughjam.fire.MEMBER_PARTICLES = 64          # a team of every thread at N = 600

print(numba.get_num_threads())
for surface in (rj.smooth_disks(), rj.TriangleSurface(n=10000, mu=1.0, eps=0.1),
                rj.SineSurface(n=10, mu=0.5)):
    c = rj.minimise(random_configuration(N=600, phi=0.86, seed=4), rj.smooth_disks(),
                    fire=rj.FireParams(max_iter=50))[1]
    r, c = rj.minimise(c, surface, fire=rj.FireParams(parallel_from=64, max_iter=400))
    h = hashlib.sha256(c.positions.tobytes() + c.angles.tobytes()).hexdigest()
    print(r.status, r.iterations, repr(r.energy), repr(r.max_residual), h)
"""


@pytest.mark.slow
def test_the_parallel_engine_gives_the_same_bits_on_one_and_on_two_threads():
    """Minimisations above the threshold (lowered to N = 64) in processes with
    NUMBA_NUM_THREADS = 1 and 2: the same states, iteration counts and energies."""
    script = THREADS.format(tests=str(Path(__file__).parent))

    def run(threads):
        env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
        return subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                              text=True, check=True, timeout=600).stdout.splitlines()
    one, two = run(1), run(2)
    assert one[0] == "1" and two[0] == "2"
    assert one[1:] == two[1:] and len(one) == 4


@pytest.fixture
def one_thread():
    """The engine's results do not depend on the thread count (above): run on one, as
    a loaded machine would run two threads slowly."""
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(threads)


@pytest.mark.parametrize("surface, N", [(rj.smooth_disks(), 32),
                                        (rj.TriangleSurface(n=10000, mu=1.0, eps=0.1), 32)],
                         ids=["frictionless", "rough"])
def test_a_jam_on_the_parallel_engine_is_a_packing(surface, N, one_thread):
    """Jammed, at force balance and in the window (isostatic if frictionless); with a
    single block of each kind the engine is the serial one, bit for bit."""
    fire = rj.FireParams(parallel_from=N)
    p = jam(surface, JamParams(N=N), seed=1, fire=fire)
    assert p.jammed, p.reason
    e = rj.evaluate(p.config, surface)
    residual = np.sum(e.forces**2, axis=1) + (e.torques / p.config.radii) ** 2
    assert residual.max() < fire.tol
    assert p.params.v_low < e.energy / N < p.params.v_high
    if surface.smooth:
        m = analyse(p.config, surface, rattler_threshold=3).measurements
        assert m.n_contacts == 2 * (N - m.n_rattlers - 1) + 1
    # one block of particles and one of pairs: the block sums are the serial sums
    assert N <= kernels.PARTICLE_BLOCK and p.config.N * 4 < kernels.PAIR_BLOCK
    serial = jam(surface, JamParams(N=N), seed=1)
    assert np.array_equal(serial.config.positions, p.config.positions)
    assert np.array_equal(serial.config.angles, p.config.angles)
    assert (serial.fire_steps, serial.steps) == (p.fire_steps, p.steps)


def test_the_engine_follows_the_threshold():
    c = random_configuration(N=64, phi=0.5)
    system = rj.System(c, rj.smooth_disks(), rj.FireParams().skin)
    blocks = rj.Fire(rj.FireParams(parallel_from=64)).blocks(system)
    assert blocks is not None and blocks.threads == 1      # one member per 1024 disks at most
    assert rj.Fire(rj.FireParams(parallel_from=65)).blocks(system) is None
    assert rj.Fire(rj.FireParams(parallel_from=0)).blocks(system) is None
    assert rj.FireParams().parallel_from == 0     # opt-in: a busy core stalls short minimisations


@pytest.mark.parametrize("member_particles", [1024, 1], ids=["team of one", "team"])
def test_coincident_particles_are_named_on_the_parallel_engine(member_particles, monkeypatch):
    """The team of one raises as the serial kernels do, a larger team gets a non-finite
    force; either way the two particles are named."""
    monkeypatch.setattr(rj.fire, "MEMBER_PARTICLES", member_particles)
    pos = np.random.default_rng(0).random((16, 2)) * 10
    pos[4], pos[9] = (2.5, 3.0), (12.5, 3.0)
    c = rj.Configuration(pos, np.zeros(16), np.full(16, 0.5), 10.0)
    for surface in (rj.smooth_disks(), rj.TriangleSurface(100, 1.0, 0.1)):
        with pytest.raises(ValueError, match="particles 4 and 9 are at the same centre"):
            rj.minimise(c, surface, fire=rj.FireParams(parallel_from=2))


def test_a_sweep_runs_each_jam_on_one_thread(tmp_path, monkeypatch):
    """Sweep workers stay single-threaded (one per core), whatever NUMBA_NUM_THREADS is."""
    from roughjam import protocol
    from roughjam.sweep import Point, run_one

    seen, threads = [], numba.get_num_threads()

    def spy(surface, params, seed, **kw):
        seen.append(numba.get_num_threads())
        return jam(surface, params, seed, **kw)
    monkeypatch.setattr(protocol, "jam", spy)
    point = Point(rj.smooth_disks(), 16, 0.5, 0.7)
    assert run_one(point, 0, tmp_path / "p.h5", JamParams(N=16)) == "jammed"
    assert seen == [1] and numba.get_num_threads() == threads
