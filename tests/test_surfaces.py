import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

import numba as nb

from roughjam import SineSurface, Surface, TriangleSurface, kernels
from roughjam.surfaces import PROFILES, from_attrs, surface_class
from roughjam.surfaces.triangle import tri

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
    s = TriangleSurface(n=n, mu=0.7, eps=0.1)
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
        TriangleSurface(**kw)


@pytest.mark.parametrize("kw, name", [(dict(n=3), "n"), (dict(n=2.0), "n"), (dict(mu=-1.0), "mu"),
                                      (dict(mu=float("inf")), "mu"), (dict(n=True), "n")])
def test_invalid_sine_surface_rejected(kw, name):
    with pytest.raises(ValueError, match=f"^{name} must be"):
        SineSurface(**kw)


def test_numpy_scalars_are_accepted_as_parameters():
    s = TriangleSurface(n=np.int64(10), mu=np.float32(0.5), eps=np.float64(0.1))
    assert type(s.n) is int and type(s.mu) is float and s == TriangleSurface(10, 0.5, 0.1)


SURFACES = [TriangleSurface(n=10, mu=0.7, eps=0.1), TriangleSurface(n=10000, mu=1.0, eps=0.01),
            SineSurface(n=10, mu=0.7), SineSurface(n=1000, mu=2.0)]


@pytest.mark.parametrize("s", SURFACES, ids=str)
def test_every_surface_keeps_the_contract(s):
    """Period pi, |f| <= max_f, max |f'| = max_slope, f' and f'' the derivatives of f."""
    assert isinstance(s, Surface)
    th = np.linspace(-4, 4, 20001)
    f, fp, fpp = s.f(th)
    f2, fp2, _ = s.f(th + np.pi)
    assert np.allclose(f, f2, atol=1e-12) and np.allclose(fp, fp2, atol=1e-9)
    assert np.max(np.abs(f)) <= s.max_f * (1 + 1e-12)
    assert np.max(np.abs(fp)) == pytest.approx(s.max_slope, rel=1e-3)
    h = 1e-6 / s.n
    fa, fpa, _ = s.f(th + h)
    fb, fpb, _ = s.f(th - h)
    assert np.allclose((fa - fb) / (2 * h), fp, atol=1e-6 * s.max_slope + 1e-9)
    smooth = np.abs(fpp) > 0         # away from the kinks of f'' (the triangle's corner ends)
    d2 = (fpa - fpb) / (2 * h)
    agree = np.isclose(d2, fpp, rtol=1e-4, atol=1e-6 * s.max_slope * s.n)
    assert agree[smooth].mean() > 0.999


@pytest.mark.parametrize("s", SURFACES, ids=str)
def test_the_compiled_dispatch_gives_the_surface_profile(s):
    @nb.njit
    def at(omega, params):
        return kernels.profile(omega, params)

    th = np.linspace(-2, 2, 101)
    got = np.array([at(t, s.params) for t in th])
    assert np.array_equal(got, np.stack(s.f(th), axis=1))


@pytest.mark.parametrize("s", SURFACES, ids=str)
def test_surface_round_trips_through_file_attributes(s):
    attrs = s.to_attrs()
    assert attrs["model"] == s.key and from_attrs(attrs) == s
    assert set(attrs) == {"model", *type(s).FIELDS}
    legacy = dict(attrs, profile=attrs.pop("model"))      # a file of 0.2.0
    assert from_attrs(legacy) == s


def test_file_attributes_without_a_profile_are_a_triangle():
    assert from_attrs(dict(n=10, mu=0.5, eps=0.1)) == TriangleSurface(10, 0.5, 0.1)


def test_names_and_labels_tell_surfaces_apart():
    names = {s.name for s in SURFACES}
    assert len(names) == len(SURFACES)
    assert SineSurface(10, 0.7).name != TriangleSurface(10, 0.7, 0.1).name
    assert "sine" in SineSurface(10, 0.7).label


def test_sine_is_never_mobilised_and_the_triangle_only_on_linear_pieces():
    fp = np.array([-1.0, -0.5, 0.0, 0.999999, 1.0])
    assert not SineSurface(10, 1.0).mobilised(fp).any()
    assert TriangleSurface(10, 1.0, 0.1).mobilised(fp).tolist() == [True, False, False, False, True]
    assert not TriangleSurface(10, 0.0, 0.1).mobilised(np.zeros(3)).any()


def test_unknown_profile_named_with_the_allowed_ones():
    with pytest.raises(ValueError, match="^profile must be one of 'triangle', 'sine'"):
        surface_class("square")
    assert set(PROFILES) == {"triangle", "sine"}
