import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

from roughjam import Surface
from roughjam.profiles import tri

EPS = [0.01, 0.1, 0.2, 0.25]


def tri_vec(x, eps):
    return np.array([tri(float(t), eps, 1.0 / eps) for t in np.atleast_1d(x)])


@pytest.mark.parametrize("eps", EPS)
def test_tri_and_derivative_continuous_at_piece_boundaries(eps):
    d = 1e-12
    for b in (0.0, eps, 0.5 - eps, 0.5 + eps, 1.0 - eps, 1.0):
        left, right = tri_vec([b - d, b + d], eps)
        assert abs(left[0] - right[0]) < 1e-10
        assert abs(left[1] - right[1]) < 1e-9


@pytest.mark.parametrize("eps", EPS)
def test_tri_periodic_and_bounded(eps):
    x = np.linspace(-3, 3, 2001)
    a, b = tri_vec(x, eps), tri_vec(x + 1.0, eps)
    assert np.allclose(a, b, atol=1e-12)
    assert np.all(np.abs(a[:, 0]) <= 0.25 - eps / 2 + 1e-15)
    assert np.isclose(a[:, 0].max(), 0.25 - eps / 2, atol=1e-6)


@pytest.mark.parametrize("eps", EPS)
def test_slope_is_one_exactly_on_linear_pieces(eps):
    x = np.random.default_rng(1).random(5000)
    d = tri_vec(x, eps)[:, 1]
    linear = ((x >= eps) & (x < 0.5 - eps)) | ((x >= 0.5 + eps) & (x < 1 - eps))
    assert np.all(np.abs(d) <= 1.0)
    assert np.all(np.abs(d[linear]) == 1.0)
    assert np.all(np.abs(d[~linear]) < 1.0)
    if eps == 0.25:
        assert not linear.any()


@given(st.floats(-10, 10), st.sampled_from(EPS))
def test_derivatives_match_finite_differences(x, eps):
    step = 1e-7
    t0, d0, dd0 = tri(x, eps, 1 / eps)
    tp, dp, _ = tri(x + step, eps, 1 / eps)
    tm, dm, _ = tri(x - step, eps, 1 / eps)
    frac = (x - math.floor(x)) % 1.0
    near = min(abs(frac - b) for b in (0.0, eps, 0.5 - eps, 0.5 + eps, 1 - eps, 1.0))
    assert abs((tp - tm) / (2 * step) - d0) < 1e-6 + (step / eps if near <= step else 0.0)
    if near > 2 * step:
        assert abs((dp - dm) / (2 * step) - dd0) < 1e-5 / eps


@pytest.mark.parametrize("n", [2, 10, 1000])
def test_f_has_period_pi_and_slope_mu(n):
    s = Surface(n=n, mu=0.7, eps=0.1)
    th = np.linspace(-4, 4, 777)
    f, fp, _ = s.f(th)
    f2, fp2, _ = s.f(th + np.pi)
    assert np.allclose(f, f2, atol=1e-12) and np.allclose(fp, fp2, atol=1e-9)
    assert np.max(np.abs(fp)) == pytest.approx(0.7)
    assert np.max(f) <= s.max_f + 1e-15


@pytest.mark.parametrize("kw, name", [
    (dict(n=3), "n"), (dict(n=0), "n"), (dict(n=2.0), "n"), (dict(eps=0.0), "eps"),
    (dict(eps=0.3), "eps"), (dict(mu=-0.1), "mu"), (dict(mu=float("nan")), "mu"),
    (dict(mu=float("inf")), "mu")])
def test_invalid_surface_rejected(kw, name):
    with pytest.raises(ValueError, match=f"^{name} must be"):
        Surface(**kw)
