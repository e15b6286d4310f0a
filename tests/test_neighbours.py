import numpy as np
import pytest

from roughjam import TriangleSurface, contacts
from roughjam.neighbours import PairList, brute_force_pairs

from helpers import random_configuration


def listed_within_reach(c, reach, skin):
    pos = np.array(c.positions)
    pl = PairList(c.N, reach, skin)
    pl.build(pos, c.radii, c.box_length)
    pairs = pl.pairs[:pl.count]
    d = pos[pairs[:, 1]] - pos[pairs[:, 0]]
    d -= c.box_length * np.round(d / c.box_length)
    r = np.linalg.norm(d, axis=1)
    R = c.radii[pairs[:, 0]] + c.radii[pairs[:, 1]]
    assert len({tuple(p) for p in pairs}) == len(pairs), "duplicate pairs"
    assert np.all(r < R * reach + skin)
    return {tuple(p) for p in pairs[r < R * reach]}


@pytest.mark.parametrize("N, phi", [(8, 0.3), (16, 0.8), (64, 0.84), (512, 0.84), (600, 0.2)])
@pytest.mark.parametrize("max_f", [0.0, 0.05, 0.3])
@pytest.mark.parametrize("skin", [0.0, 0.1])
def test_pair_list_equals_brute_force(N, phi, max_f, skin):
    reach = 1.0 + max_f
    c = random_configuration(N=N, phi=phi, seed=N)
    if 2 * 0.7 * reach + skin >= c.box_length / 2:
        pytest.skip("box too small for minimum image")
    found = listed_within_reach(c, reach, skin)
    expected = {tuple(p) for p in brute_force_pairs(np.array(c.positions), c.radii,
                                                    c.box_length, reach)}
    assert found == expected


def test_rough_pairs_beyond_reference_contact_are_found():
    s = TriangleSurface(n=2, mu=1.0, eps=0.1)   # max f ~ 0.63: asperities reach far
    c = random_configuration(N=64, phi=0.5, seed=3)
    ct = contacts(c, s)
    d = c.positions[ct.j] - c.positions[ct.i]
    d -= c.box_length * np.round(d / c.box_length)
    beyond = np.linalg.norm(d, axis=1) > c.radii[ct.i] + c.radii[ct.j]
    assert beyond.sum() > 0
    reach = 1 + s.max_f
    expected = {tuple(p) for p in brute_force_pairs(np.array(c.positions), c.radii,
                                                    c.box_length, reach)}
    assert {(int(i), int(j)) for i, j in zip(ct.i, ct.j)} <= expected


def test_pair_list_kept_through_rescalings_stays_complete():
    """set_box keeps the list; FIRE rebuilds it once rescaling and moves use up the skin."""
    from roughjam import Fire, FireParams, System, smooth_disks

    ws = System(random_configuration(N=64, phi=0.7, seed=3), smooth_disks(), FireParams().skin)
    fire = Fire()
    fire.minimise(ws, smooth_disks())
    kept = 0
    for factor in [1 - 2e-4] * 20 + [1 + 3e-4] * 5 + [0.95]:
        ws.set_box(ws.L * factor)
        fire.minimise(ws, smooth_disks())
        kept += ws.plist.scale != 1.0
        have = {tuple(sorted(p)) for p in ws.plist.pairs[:ws.plist.count]}
        want = {tuple(sorted(p)) for p in brute_force_pairs(ws.pos, ws.radii, ws.L, ws.reach)}
        assert want <= have
    assert kept > 0 and ws.plist.scale == 1.0


def test_pair_table_holds_up_to_the_displacement_limit_after_a_compression():
    """Moves just inside displacement_limit after a 1% compression: the kept table still
    gives evaluate()'s energy and forces."""
    from roughjam import Configuration, Fire, FireParams, System, evaluate, kernels, smooth_disks
    from roughjam.neighbours import displacement_limit

    ws = System(random_configuration(N=64, phi=0.8, seed=4), smooth_disks(), FireParams().skin)
    Fire().minimise(ws, smooth_disks())
    ws.set_box(0.99 * ws.L)
    limit = displacement_limit(ws.radii, ws.reach, ws.skin, ws.plist.scale)
    assert 0 < limit < 0.5 * ws.skin
    step = np.random.default_rng(0).normal(size=ws.pos.shape)
    ws.pos += 0.999 * limit * step / np.linalg.norm(step, axis=1, keepdims=True)
    force = np.zeros((len(ws.pos), 3))
    V = kernels.energy_forces(ws.pos, None, ws.L, ws.plist.pairs, ws.plist.table,
                              ws.plist.count, np.zeros(6), force)
    c = ws.config
    fresh = evaluate(Configuration(c.positions % ws.L, c.angles, c.radii, ws.L), smooth_disks())
    back = np.argsort(ws.order)
    assert V == pytest.approx(fresh.energy, rel=1e-9)
    assert np.allclose(force[back, :2], fresh.forces, rtol=0, atol=1e-12 * np.abs(force).max())
