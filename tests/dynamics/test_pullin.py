"""Static pull-in (eq. 22): closed-form potential, barrier, and the paper's claims 6-8 (docs/theory/claims.rst)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from dynamics.errors import NoBarrierError
from dynamics.core.model import GyroscopeModel, GyroscopeParameters
from dynamics.core.pullin import potential, potential_gradient, pull_in_map, pull_in_point, static_pull_in

THETAS = (-2.0, -1.0, 0.0, 1.0, 2.0)
VDS = (10.0, 20.0, 30.0, 40.0)


@pytest.mark.parametrize("theta", [-2.0, 0.0, 2.0])
def test_closed_form_potential_is_integral_of_force(theta):
    # V_C of eq. 22 (c7 signs restored) against quadrature of X + γX³ − F_EY(X): independent of eq. 22.
    p = GyroscopeModel(theta_deg=theta).nondim
    assert float(potential(0.0, p)) == pytest.approx(0.0, abs=1e-15)
    for X in (-0.9, 0.3, 0.95, 0.99):
        ref = quad(lambda x: float(potential_gradient(x, p)), 0.0, X, epsabs=1e-14, epsrel=1e-12)[0]
        assert float(potential(X, p)) == pytest.approx(ref, rel=1e-10, abs=1e-13)


def test_barrier_peak_is_a_maximum_and_literal_plus_sign_has_none():
    m = GyroscopeModel()
    p = m.nondim
    r = static_pull_in(m)
    assert 0.9 < r.X_p < 1.0
    assert abs(float(potential_gradient(r.X_p, p))) < 1e-10
    for dx in (1e-5, 1e-4):
        assert potential(r.X_p - dx, p) < r.barrier and potential(r.X_p + dx, p) < r.barrier
    assert r.A_p_m == pytest.approx(r.X_p * 30e-6)
    assert r.barrier_J == pytest.approx(r.barrier * m.K_N_per_m * (30e-6) ** 2)
    # Reading "+c7E/(1∓X)" literally (readings.rst, 'Sign of the tip terms in V_C'): V rises monotonically on [0, 1), no barrier.
    X = np.linspace(0.0, 0.9999, 20001)
    literal = potential(X, p) + 2 * p.c7 * p.E * (1 / (1 - X) + 1 / (1 + X) - 2)
    assert np.all(np.diff(literal) > 0)


def test_pull_in_amplitude_matches_reference_values():
    # docs/theory/readings.rst, 'Pull-in amplitude versus θ: the paper contradicts itself' (independent derivation): 0.99274 → 0.99071 at 30 V for θ −2 → 2, computed
    # with the literal N, hence force_factor=1 here.
    m = GyroscopeModel(GyroscopeParameters(force_factor=1.0), vd_V=30.0)
    assert static_pull_in(m.with_operating_point(theta_deg=-2.0)).X_p == pytest.approx(0.99274, abs=1e-5)
    assert static_pull_in(m.with_operating_point(theta_deg=2.0)).X_p == pytest.approx(0.99071, abs=1e-5)


def test_claim6_barrier_rises_with_theta_and_falls_with_vd():
    grid = pull_in_map(GyroscopeModel(), THETAS, VDS)
    assert np.all(np.diff(grid.barrier, axis=0) > 0)   # along θ at every V_D
    assert np.all(np.diff(grid.barrier, axis=1) < 0)   # along V_D at every θ


def test_claim7_pull_in_amplitude_falls_with_vd():
    grid = pull_in_map(GyroscopeModel(), THETAS, VDS)
    assert np.all(np.diff(grid.X_p, axis=1) < 0)


def test_claim8_pull_in_amplitude_falls_with_theta_and_reverses_with_frozen_stiffness():
    live = pull_in_map(GyroscopeModel(), THETAS, VDS)
    frozen = pull_in_map(GyroscopeModel(), THETAS, VDS, freeze_stiffness_at_deg=0.0)
    assert np.all(np.diff(live.X_p, axis=0) < 0)
    assert np.all(np.diff(frozen.X_p, axis=0) > 0)
    np.testing.assert_allclose(live.X_p[2], frozen.X_p[2], rtol=1e-14)  # θ = 0 column identical


def test_statically_unstable_comb_raises():
    with pytest.raises(NoBarrierError, match="unstable"):
        pull_in_point(GyroscopeModel(vd_V=3000.0).nondim)
