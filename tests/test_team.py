"""The team of threads of FIRE's parallel engine: its barrier, its gate, and the engine
called off when its members cannot all run at once."""
import numba
import numpy as np
import pytest

import roughjam as rj
from roughjam import team

from helpers import random_configuration

ROUNDS = 2000


@numba.njit(parallel=True)
def relay(sync, T, slots, seen):
    """Each round every member writes the round into its slot, and after a barrier reads
    its neighbour's; a second barrier keeps the next round's writes after the reads."""
    for t in numba.prange(T):
        if team.gate(sync, T):
            for r in range(1, ROUNDS + 1):
                slots[t] = r
                team.barrier(sync, T)
                seen[t, r - 1] = slots[(t + 1) % T]
                team.barrier(sync, T)


def test_the_barrier_shows_each_member_what_the_others_wrote_before_it():
    T = numba.get_num_threads()
    sync, slots = np.zeros(team.SYNC, np.int64), np.zeros(T, np.int64)
    seen = np.zeros((T, ROUNDS), np.int64)
    relay(sync, T, slots, seen)
    assert sync[team.VERDICT] == team.GO
    assert (seen == np.arange(1, ROUNDS + 1)).all()
    assert sync[team.COUNT] == 0 and sync[team.GENERATION] == 2 * ROUNDS * (T > 1)


def test_the_gate_calls_off_a_team_larger_than_the_threads():
    """Three members on at most two threads: one waits behind another, so none runs."""
    T = numba.get_num_threads() + 1
    sync, slots = np.zeros(team.SYNC, np.int64), np.zeros(T, np.int64)
    seen = np.zeros((T, ROUNDS), np.int64)
    relay(sync, T, slots, seen)
    assert sync[team.VERDICT] == team.CALLED_OFF
    assert sync[team.ARRIVED] == T and not seen.any() and not slots.any()


class OversizedTeam(rj.Fire):
    """FIRE whose parallel engine asks for one member more than numba has threads."""

    def blocks(self, system):
        par = super().blocks(system)
        return par._replace(threads=par.threads + 1)


@pytest.mark.parametrize("surface", [rj.smooth_disks(), rj.TriangleSurface(n=10000, mu=1.0,
                                                                           eps=0.1)],
                         ids=["frictionless", "rough"])
def test_a_called_off_team_minimises_on_one_thread_with_the_same_bits(surface):
    c = random_configuration(N=600, phi=0.86, seed=4)
    params = rj.FireParams(parallel_from=64, max_iter=300)
    results = []
    for fire in (rj.Fire(params), OversizedTeam(params)):
        system = rj.System(c, surface, params.skin)
        r = fire.minimise(system, surface)
        results.append((r.iterations, r.energy, system.pos.copy(), system.u.copy()))
    (it, V, pos, u), (it_off, V_off, pos_off, u_off) = results
    assert (it, V) == (it_off, V_off) and it == 300
    assert np.array_equal(pos, pos_off) and np.array_equal(u, u_off)
