"""The state the minimisers work on: cell order, rescaling, the pair list."""
import numpy as np
import pytest

from roughjam import FireParams, System, TriangleSurface, smooth_disks

from helpers import random_configuration


def test_the_configuration_comes_back_in_input_order():
    c = random_configuration(N=64, phi=0.5, seed=2)
    s = System(c, smooth_disks(), FireParams().skin)
    assert not np.array_equal(s.order, np.arange(64))          # stored in cell order
    back = s.config
    assert np.array_equal(back.positions, c.positions) and np.array_equal(back.angles, c.angles)
    assert np.array_equal(back.radii, c.radii) and back.box_length == c.box_length


def test_set_box_rescales_the_centres_affinely_and_keeps_the_list():
    c = random_configuration(N=32, phi=0.5, seed=3)
    s = System(c, smooth_disks(), FireParams().skin)
    count = s.plist.count
    s.set_box(0.99 * s.L)
    assert s.plist.scale == pytest.approx(0.99) and s.plist.count == count
    np.testing.assert_allclose(s.config.positions, 0.99 * np.mod(c.positions, c.box_length),
                               rtol=1e-14)
    assert s.phi == pytest.approx(c.phi / 0.99**2)
    assert not s.fresh()
    s.rebuild()
    assert s.fresh()


def test_prepare_gives_a_smooth_list_its_angles_for_a_rough_surface():
    c = random_configuration(N=32, phi=0.5, seed=4)
    rough = TriangleSurface(n=100, mu=1.0, eps=0.1)
    s = System(c, rough, FireParams().skin)
    s.plist.angles = False
    s.prepare(rough)
    assert s.plist.angles and s.fresh()
