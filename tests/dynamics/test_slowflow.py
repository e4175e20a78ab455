"""Slow flow: the paper's closed form (27)–(28) against independent quadrature of the forces."""

from __future__ import annotations

import numpy as np
import pytest

from dynamics import GyroscopeModel, GyroscopeParameters
from dynamics.averaging.slowflow import (SlowFlow, _fractional_x, amplitude_phase, cartesian_from_polar,
                                         cartesian_rates_closed_form, polar_rates_closed_form)
from dynamics.core import electrostatics
from dynamics.core.electrostatics import comb_force

pytestmark = pytest.mark.unit   # pure functions: the `pytest -m unit` tier

def fractional_terms_as_printed(params, A1, theta1, A2, sigma):
    """F_X11, F_X12, F_Y12 in the paper's own arrangement of eq. (28) (cancels badly as A → 0): the
    oracle for the cancellation-free form the slow flow evaluates."""
    A, th, A2 = (np.asarray(v, dtype=float) for v in (A1, theta1, A2))
    Om = np.sqrt(1.0 + np.asarray(sigma, dtype=float))
    E, b, c7 = params.E, params.beta, params.c7
    s1, s2, ct, st = np.sqrt(1 - A**2), np.sqrt(1 - A2**2), np.cos(th), np.sin(th)
    fx11 = (4 * E * b * c7 * ((A - b * A**2 * ct + 2 * b * ct) * s1 + 2 * b * A**2 * ct + A**3
                              - 2 * b * ct - A) * st / (Om * A**3 * (A**2 - 1)))
    fx12 = -2 * c7 * E * (b**2 * ((6 * A**2 - A**4 - 4) * s1 + 4 * A**4 - 8 * A**2 + 4) * ct**2
                          + b * (2 * A**5 - 4 * A**3 + 2 * A + (4 * A**3 - 2 * A) * s1) * ct
                          + b**2 * ((A**4 - 3 * A**2 + 2) * s1 - 2 * A**4 + 4 * A**2 - 2)
                          + A**4 * s1) / (Om * A**3 * (1 - A**2) ** 2)
    fy12 = -2 * c7 * E * A2 * s2 / ((1 - A2**2) ** 2 * Om)
    return fx11, fx12, fy12


OPERATING_POINTS = [(0.0, 30.0, 10.0), (-2.0, 20.0, 5.0), (2.0, 40.0, 40.0), (1.0, 10.0, 30.0)]


def _random_states(rng, n, a_max=0.97):
    A1, A2 = rng.uniform(0.02, a_max, n), rng.uniform(0.02, a_max, n)
    t1, t2 = rng.uniform(-np.pi, np.pi, n), rng.uniform(-np.pi, np.pi, n)
    z = np.stack([*cartesian_from_polar(A1, t1), *cartesian_from_polar(A2, t2)], axis=-1)
    return z, rng.uniform(-0.2, 0.2, n)


@pytest.mark.parametrize(("theta", "vd", "va"), OPERATING_POINTS)
def test_closed_form_equals_quadrature_on_taylor_model(theta, vd, va):
    """(27)–(28) and trapezoid quadrature of the Taylor forces (24) are the same function.

    Tolerance 1e-10 relative to the largest rate of the state: both are exact up to round-off
    (the quadrature is spectrally accurate for these periodic analytic integrands).
    """
    p = GyroscopeModel(theta_deg=theta, vd_V=vd, va_V=va).nondim
    z, sigma = _random_states(np.random.default_rng(1), 200)
    closed = cartesian_rates_closed_form(p, z, sigma)
    quad = SlowFlow(p, "taylor").rates(z, sigma)
    scale = np.abs(closed).max(axis=-1, keepdims=True)
    assert np.max(np.abs(closed - quad) / scale) < 1e-10


def test_cancellation_free_fractional_terms_equal_the_printed_arrangement():
    """Eq. (28) as printed and the simplified forms used internally agree (printed form loses digits
    to cancellation as A → 0, hence 1e-8 for A ≥ 0.05)."""
    p = GyroscopeModel(vd_V=30.0, va_V=30.0).nondim
    rng = np.random.default_rng(2)
    A1, A2, t1 = rng.uniform(0.05, 0.97, 100), rng.uniform(0.05, 0.97, 100), rng.uniform(-3, 3, 100)
    fx11, fx12, fy12 = fractional_terms_as_printed(p, A1, t1, A2, 0.0)
    _, AdT1_0, _, AdT2_0 = polar_rates_closed_form(p.replace(c7=0.0), A1, t1, A2, 0 * t1, 0.0)
    dA1, AdT1, _, AdT2 = polar_rates_closed_form(p, A1, t1, A2, 0 * t1, 0.0)
    dA1_0 = polar_rates_closed_form(p.replace(c7=0.0), A1, t1, A2, 0 * t1, 0.0)[0]
    np.testing.assert_allclose(dA1 - dA1_0, fx11, rtol=1e-8, atol=0)
    np.testing.assert_allclose(AdT1 - AdT1_0, fx12, rtol=1e-8, atol=0)
    np.testing.assert_allclose(AdT2 - AdT2_0, fy12, rtol=1e-8, atol=0)


def test_fractional_terms_small_amplitude_limits():
    """Eq. (28): F_X11 → −2c7Eβ sinθ/Ω and F_X12 → −2c7E(A1 + β cosθ)/Ω as A → 0
    (corrections are O(A), so rel 1e-6 at A = 1e-8)."""
    p = GyroscopeModel(vd_V=30.0, va_V=20.0).nondim
    A, th, sig = 1e-8, 0.7, 0.05
    Om = np.sqrt(1 + sig)
    fx11, fx12 = _fractional_x(p, np.float64(A), np.float64(th), np.float64(Om))
    assert fx11 == pytest.approx(-2 * p.c7 * p.E * p.beta * np.sin(th) / Om, rel=1e-6)
    assert fx12 == pytest.approx(-2 * p.c7 * p.E * (A + p.beta * np.cos(th)) / Om, rel=1e-6)


@pytest.mark.parametrize("force_law", ["taylor", "exact"])
def test_pointwise_forces_match_the_core_electrostatics(force_law):
    """The force used in the quadrature is the dynamics core's F_EX / F_EY (independent code)."""
    p = GyroscopeModel(theta_deg=1.0, vd_V=25.0, va_V=15.0).nondim
    X = np.linspace(-0.97, 0.97, 41)
    c = np.cos(np.linspace(0.0, 7.0, 41))
    drive = electrostatics.drive_force if force_law == "exact" else electrostatics.drive_force_taylor
    sense = electrostatics.sense_force if force_law == "exact" else electrostatics.sense_force_taylor
    F = comb_force(X, c, p.beta, p, force_law=force_law, order=1)
    scale = np.abs(F[0]).max()
    assert np.max(np.abs(F[0] - drive(X, c, p))) < 1e-12 * scale
    assert np.max(np.abs(comb_force(X, c, 0.0, p, force_law=force_law)[0]
                         - sense(X, p))) < 1e-12 * scale
    if force_law == "exact":
        np.testing.assert_allclose(F[1], electrostatics.drive_force_derivative(X, c, p), rtol=1e-12)


@pytest.mark.parametrize("force_law", ["taylor", "exact"])
def test_quadrature_derivatives_match_finite_differences(force_law):
    """Jacobian, Hessian and third derivatives of the drive slow flow vs central differences
    (h = 1e-5: truncation ~1e-10, round-off ~1e-11, so 1e-9 absolute on O(1) entries)."""
    p = GyroscopeModel(vd_V=30.0, va_V=30.0).nondim
    sf = SlowFlow(p, force_law)
    y = np.array([0.3, -0.5, 0.02])
    d = sf.drive_derivatives(y[:2], y[2], order=3)
    h = 1e-5
    for k in (1, 2, 3):
        num = np.zeros_like(d[k])
        for j in range(3):
            yp, ym = y.copy(), y.copy()
            yp[j] += h
            ym[j] -= h
            num[..., j] = (sf.drive_derivatives(yp[:2], yp[2], order=k - 1)[k - 1]
                           - sf.drive_derivatives(ym[:2], ym[2], order=k - 1)[k - 1]) / (2 * h)
        assert np.max(np.abs(num - d[k])) < 1e-9
    z, s = np.array([0.3, -0.5, 0.1, 0.2]), 0.02
    J = sf.derivatives(z, s)[1]
    num = np.zeros((4, 5))
    for j in range(5):
        zz = np.append(z, s)
        zp, zm = zz.copy(), zz.copy()
        zp[j] += h
        zm[j] -= h
        num[:, j] = (sf.residual(zp[:4], zp[4]) - sf.residual(zm[:4], zm[4])) / (2 * h)
    assert np.max(np.abs(num - J)) < 1e-9


def test_diagonal_blocks_have_trace_minus_xi_omega_so_no_hopf():
    """Position-only forces average to a Hamiltonian-like part: tr J_block = −ξΩ for any state."""
    p = GyroscopeModel(theta_deg=-1.0, vd_V=40.0, va_V=40.0).nondim
    z, sigma = _random_states(np.random.default_rng(3), 50, a_max=0.95)
    J = SlowFlow(p, "exact").derivatives(z, sigma)[1]
    expected = -p.xi * np.sqrt(1 + sigma)
    np.testing.assert_allclose(np.trace(J[:, :2, :2], axis1=1, axis2=2), expected, rtol=1e-10)
    np.testing.assert_allclose(np.trace(J[:, 2:4, 2:4], axis1=1, axis2=2), expected, rtol=1e-10)


def test_linear_limit_rates():
    """Electrostatics off, small amplitude: A1' = −ξA1/2 and the sense is driven by −GX'."""
    p = GyroscopeModel().nondim.replace(E=0.0)
    A1, t1, A2, t2 = 1e-4, 0.3, 2e-4, -0.4
    dA1, AdT1, dA2, AdT2 = polar_rates_closed_form(p, A1, t1, A2, t2, 0.0)
    assert dA1 == pytest.approx(-p.xi * A1 / 2, rel=1e-12)
    assert dA2 == pytest.approx(-(p.G * A1 * np.cos(t1 - t2) + p.xi * A2) / 2, rel=1e-12)


def test_polar_cartesian_round_trip():
    A, th = np.array([0.2, 0.9]), np.array([-2.5, 1.0])
    A2, th2 = amplitude_phase(*cartesian_from_polar(A, th))
    np.testing.assert_allclose(A2, A)
    np.testing.assert_allclose(th2, th)


def test_unknown_force_law_is_an_error():
    with pytest.raises(ValueError, match="force_law must be one of"):
        SlowFlow(GyroscopeModel().nondim, "fourier")


@pytest.mark.parametrize("factor", [1.0, 2.0])
@pytest.mark.parametrize("theta", [-2.0, 0.0, 2.0])
def test_exact_force_slow_flow_is_close_to_the_taylor_one(theta, factor):
    """The sextic Taylor form changes the averaged rates by at most factor·3e-5 of their size for
    A ≤ 0.98: Taylor error of f is < 3 % (Fig. 10) but the f-terms are a small part of the force.
    Measured at A = 0.98: 1.9e-5 … 2.1e-5 with the literal N (force factor 1), 2.7e-5 … 4.1e-5 with
    the default factor 2 — the f-terms scale with E ∝ factor, so their share of the rates (and with
    it the Taylor-vs-exact difference) grows with the factor; 1e-11 … 3e-11 at A = 0.1 for both.
    It is not zero (the forms differ)."""
    p = GyroscopeModel(GyroscopeParameters(force_factor=factor), theta_deg=theta, vd_V=30.0, va_V=30.0).nondim
    taylor, exact = SlowFlow(p, "taylor"), SlowFlow(p, "exact")
    th = np.linspace(-3.0, 3.0, 13)
    for A, upper in ((0.1, 1e-9), (0.98, factor * 3e-5)):
        z = np.stack([*cartesian_from_polar(A, th), *cartesian_from_polar(0.5 * A, th)], axis=-1)
        a, b = taylor.residual(z, 0.01), exact.residual(z, 0.01)
        rel = np.abs(a - b).max() / np.abs(a).max()
        assert 1e-13 < rel < upper
