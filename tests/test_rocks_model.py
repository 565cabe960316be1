"""The Golombek-Rapp rock model (penrisk.terrain.rocks), pinned to numbers worked by hand."""

import math

import numpy as np
import pytest

from penrisk.terrain.rocks import (
    RockField,
    cumulative_fractional_area,
    expected_hits,
    golombek_rapp_q,
    hit_probability,
    number_density,
)


def test_q_of_k():
    # q = 1.79 + 0.152 / k  [1/m]
    assert golombek_rapp_q(0.1) == pytest.approx(3.31, rel=1e-12)
    assert golombek_rapp_q(0.05) == pytest.approx(4.83, rel=1e-12)
    assert golombek_rapp_q(0.2) == pytest.approx(2.55, rel=1e-12)
    assert golombek_rapp_q(0.4) == pytest.approx(2.17, rel=1e-12)
    assert golombek_rapp_q(0.01) == pytest.approx(16.99, rel=1e-12)


def test_cumulative_fractional_area_by_hand():
    # F_k(D) = k exp(-q D), with q from above and exp(-q D) to 7 digits:
    # e^-1.655 = 0.1910921, e^-3.31 = 0.03651617, e^-0.51 = 0.6004956, e^-2.415 = 0.08936734.
    assert cumulative_fractional_area(0.0, 0.1) == pytest.approx(0.1, rel=1e-12)
    assert cumulative_fractional_area(0.5, 0.1) == pytest.approx(0.1 * 0.1910921, rel=1e-6)
    assert cumulative_fractional_area(1.0, 0.1) == pytest.approx(0.1 * 0.03651617, rel=1e-6)
    assert cumulative_fractional_area(0.2, 0.2) == pytest.approx(0.2 * 0.6004956, rel=1e-6)
    assert cumulative_fractional_area(0.5, 0.05) == pytest.approx(0.05 * 0.08936734, rel=1e-6)
    d = np.array([0.0, 0.5, 1.0])
    np.testing.assert_allclose(cumulative_fractional_area(d, 0.1), 0.1 * np.exp(-3.31 * d))


def test_number_density_is_area_derivative_over_disc_area():
    # n(x) = -F'(x) / (pi x^2 / 4), checked with a central difference of F.
    k, x, h = 0.15, 0.3, 1e-6
    dF = (cumulative_fractional_area(x + h, k) - cumulative_fractional_area(x - h, k)) / (2 * h)
    assert number_density(x, k) == pytest.approx(-dF / (math.pi * x * x / 4), rel=1e-7)


def _lambda_trapezoid(d_min, footprint, k, x_max=60.0, n=400_001):
    """lambda = integral n(x) pi (d + x)^2 / 4 dx, by the trapezoid rule in t = log x."""
    q = 1.79 + 0.152 / k
    t = np.linspace(math.log(d_min), math.log(x_max), n)
    x = np.exp(t)
    f = 4 * k * q * np.exp(-q * x) / (math.pi * x * x) * math.pi * (footprint + x) ** 2 / 4 * x
    return float(np.sum((f[1:] + f[:-1]) * np.diff(t)) / 2)


@pytest.mark.parametrize("d_min,footprint,k", [(0.05, 0.2, 0.05), (0.05, 0.2, 0.2),
                                               (0.2, 0.2, 0.1), (0.1, 0.5, 0.4),
                                               (0.05, 0.1, 0.02)])
def test_expected_hits_against_numerical_integral(d_min, footprint, k):
    assert expected_hits(d_min, footprint, k) == pytest.approx(
        _lambda_trapezoid(d_min, footprint, k), rel=1e-6)


@pytest.mark.parametrize("k", [0.005, 0.05, 0.4])
def test_expected_hits_against_adaptive_quadrature(k):
    """The closed form in exponential integrals against scipy's quadrature of the defining
    integral, from the smallest rock counted to rocks 10 m across (where exp(-q D) / D and
    q E_1(q D) nearly cancel: E_2 is taken directly)."""
    from scipy import integrate
    q = 1.79 + 0.152 / k
    for d_min in np.geomspace(0.05, 10.0, 12):
        for footprint in (0.0, 0.2, 0.5):
            def f(x):
                return 4 * k * q * math.exp(-q * x) / (math.pi * x * x) * math.pi * (footprint + x) ** 2 / 4
            want, _ = integrate.quad(f, d_min, np.inf, limit=200, epsabs=0.0, epsrel=1e-11)
            assert expected_hits(d_min, footprint, k) == pytest.approx(want, rel=1e-10, abs=1e-300)


def test_expected_hits_closed_form_piece():
    # For a point footprint (d = 0) the integrand is k q exp(-q x): lambda = k exp(-q D).
    k, dmin = 0.1, 0.3
    assert expected_hits(dmin, 0.0, k) == pytest.approx(k * math.exp(-3.31 * dmin), rel=1e-9)


def test_no_rocks():
    assert expected_hits(0.05, 0.2, 0.0) == 0.0
    field = RockField(0.0, 0.2)
    assert field.p_hit == 0.0
    assert (field.sample_diameter(np.linspace(0, 1, 11)) == 0).all()


def test_hit_probability_monotone_in_k_and_footprint():
    ks = [0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4]
    p = [hit_probability(0.05, 0.2, k) for k in ks]
    assert all(b > a for a, b in zip(p, p[1:]))
    assert 0.0 < p[0] and p[-1] < 1.0
    ds = [0.05, 0.1, 0.2, 0.4, 1.0]
    p = [hit_probability(0.05, d, 0.1) for d in ds]
    assert all(b > a for a, b in zip(p, p[1:]))
    # and falls with the smallest rock counted
    p = [hit_probability(dm, 0.2, 0.1) for dm in (0.02, 0.05, 0.1, 0.2, 0.5)]
    assert all(b < a for a, b in zip(p, p[1:]))
    assert hit_probability(0.05, 0.2, 0.1) == pytest.approx(-math.expm1(-expected_hits(0.05, 0.2, 0.1)))


@pytest.mark.parametrize("k", [0.02, 0.05, 0.2, 0.4])
def test_sample_diameter_inverts_the_size_distribution(k):
    field = RockField(k, 0.2, 0.05)
    assert field.p_hit == pytest.approx(hit_probability(0.05, 0.2, k), rel=1e-12)
    x = np.geomspace(0.0501, 3.0, 40)
    u = np.array([-math.expm1(-expected_hits(xi, 0.2, k)) for xi in x])
    np.testing.assert_allclose(field.sample_diameter(u), x, rtol=1e-3)
    # u at or above p_hit: no rock; just below: the smallest rock counted
    assert (field.sample_diameter(np.array([field.p_hit, 0.99, 1 - 1e-12])) == 0).all()
    assert field.sample_diameter(np.array([field.p_hit * (1 - 1e-9)]))[0] == pytest.approx(0.05, rel=1e-3)
    d = field.sample_diameter(np.linspace(1e-9, field.p_hit, 200, endpoint=False))
    assert (np.diff(d) < 0).all()  # larger u, smaller rock
