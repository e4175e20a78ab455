"""One comb force law: every evaluator of f(X) and of the comb forces agrees with dynamics.core.electrostatics.

The RK4 kernels (numpy and pure-Python), the slow flow's force with its X-derivatives and the Taylor
form are each compared with the electrostatics module's F_EX, F_EY of eq. (19) and their Taylor form
eq. (24), which evaluate f through the one definition `f_of_overlap`. The evaluators associate the
same operations differently, so they agree to rounding: 1e-14 relative to the largest term (the RK
kernels return the force plus the O(1) restoring force, which the test subtracts back).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynamics.core import electrostatics as es
from dynamics.core.model import GyroscopeModel
from dynamics.timedomain.kernels import ForceLaw, _scalar_accelerations

pytestmark = pytest.mark.unit   # pure functions: the `pytest -m unit` tier

P = GyroscopeModel(theta_deg=1.0, vd_V=25.0, va_V=15.0).nondim
X = np.linspace(-0.95, 0.95, 23)
Y = np.linspace(0.9, -0.9, 23)
PHASE = np.linspace(0.0, 2 * np.pi, 23)
EXACT = {"exact": (es.drive_force, es.sense_force), "taylor": (es.drive_force_taylor, es.sense_force_taylor)}
REL = 1e-14


@pytest.mark.parametrize("law", ["exact", "taylor"])
def test_numpy_rk4_kernel_uses_the_core_force_law(law):
    """ForceLaw.accelerations with zero velocity minus the mechanical part is (F_EX, F_EY)."""
    fl = ForceLaw(P, law, pull_in_threshold=1.0)
    drive, sense = EXACT[law]
    for x, y, phi in zip(X, Y, PHASE):
        pos = np.array([[x], [y]])
        w, fx = fl.weights(math.cos(phi))
        acc = fl.accelerations(pos, np.zeros_like(pos), w, fx)[:, 0] + pos[:, 0] * (1 + P.gamma * pos[:, 0] ** 2)
        ref = np.array([drive(x, math.cos(phi), P), sense(y, P)])
        assert np.max(np.abs(acc - ref)) <= REL * max(np.max(np.abs(ref)), abs(x), abs(y))


@pytest.mark.parametrize("law", ["exact", "taylor"])
def test_scalar_rk4_kernel_uses_the_core_force_law(law):
    fl = ForceLaw(P, law, pull_in_threshold=1.0)
    accel = _scalar_accelerations(fl)
    drive, sense = EXACT[law]
    for x, y, phi in zip(X, Y, PHASE):
        c = math.cos(phi)
        w, fx = fl.weights(c)
        aX, aY = accel(float(x), float(y), 0.0, 0.0, float(w[0, 0]), float(-w[2, 0]), fx)
        got = np.array([aX + x * (1 + P.gamma * x * x), aY + y * (1 + P.gamma * y * y)])
        ref = np.array([drive(x, c, P), sense(y, P)])
        assert np.max(np.abs(got - ref)) <= REL * max(np.max(np.abs(ref)), abs(x), abs(y))


@pytest.mark.parametrize("law", ["exact", "taylor"])
def test_slow_flow_force_is_the_core_force_law(law):
    """comb_force (what the slow flow averages) at β = p.beta is F_EX, at β = 0 F_EY."""
    drive, sense = EXACT[law]
    c = np.cos(PHASE)
    F = es.comb_force(X, c, P.beta, P, force_law=law)[0]
    ref = drive(X, c, P)
    assert np.max(np.abs(F - ref)) <= REL * np.max(np.abs(ref))
    F0 = es.comb_force(Y, c, 0.0, P, force_law=law)[0]
    assert np.max(np.abs(F0 - sense(Y, P))) <= REL * np.max(np.abs(F0))


def test_f_and_its_taylor_form_have_one_definition():
    """f is f_of_overlap(c5 + c6 X) (float and array alike); the Taylor form is Σ b_k X^k with the
    model's coefficients (numpy's polyval as the independent evaluator); df/dX is the complex-step
    derivative of f_of_overlap (exact to rounding, no cancellation); the second and third derivatives
    are central differences of the lower ones (h = 1e-5: truncation O(h²) ~ 1e-10 relative, so 1e-7)."""
    s = P.c5 + P.c6 * X
    assert np.array_equal(es.f(X, P.c5, P.c6), es.f_of_overlap(s))
    assert es.f_of_overlap(float(s[3]), math.log) == pytest.approx(float(es.f(X[3], P.c5, P.c6)), rel=1e-15)
    np.testing.assert_allclose(es.f_taylor(X, P.b), np.polynomial.polynomial.polyval(X, P.b), rtol=1e-15)
    h = 1e-30
    complex_step = np.imag(es.f_of_overlap(P.c5 + P.c6 * (X + 1j * h))) / h
    np.testing.assert_allclose(es.f_derivative(X, P.c5, P.c6), complex_step, rtol=1e-13)
    d = es.f_derivatives(X, P.c5, P.c6, 3)
    step = 1e-5
    for k in (2, 3):
        fd = (es.f_derivatives(X + step, P.c5, P.c6, k - 1)[k - 1]
              - es.f_derivatives(X - step, P.c5, P.c6, k - 1)[k - 1]) / (2 * step)
        np.testing.assert_allclose(d[k], fd, rtol=1e-7)
