"""Time-domain integration of eq. (17) and stepped sweeps, checked against independent references."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynamics.errors import ParameterError
from dynamics.core.model import GyroscopeModel, GyroscopeParameters
from dynamics.timedomain.kernels import ForceLaw, first_harmonic, propagate
from dynamics.timedomain.sweep import frequency_sweep, steady_state

TABLE1 = GyroscopeModel()
#: Literal N (force factor 1): the sweeps below check the literal-N RK4 numbers of docs/theory/readings.rst, 'Forcing scale'
#: (jump onset ≈ 294 V², 25.7 µm at (30, 30) V without pull-in, pull-in at Ω = 1.052 at (40, 40) V).
LITERAL_N = GyroscopeParameters(force_factor=1.0)


def duffing_amplitude(Omega, force, gamma, xi):
    """Closed-form (one-term harmonic balance) amplitudes of X'' + ξX' + X + γX³ = F cos Ωτ: all real
    roots A > 0 of A²[(1 − Ω² + ¾γA²)² + (ξΩ)²] = F², sorted, per Ω (shape (n, 3), NaN-padded)."""
    om = np.atleast_1d(np.asarray(Omega, dtype=float))
    out = np.full((om.size, 3), np.nan)
    for i, w in enumerate(om):
        # cubic in a = A²: (9/16)γ² a³ + (3/2)γ(1−Ω²) a² + [(1−Ω²)² + (ξΩ)²] a − F² = 0
        d = 1.0 - w * w
        roots = np.roots([9.0 / 16.0 * gamma**2, 1.5 * gamma * d, d * d + (xi * w) ** 2, -force**2])
        a = np.sort(roots[(np.abs(roots.imag) < 1e-9 * np.abs(roots).max()) & (roots.real > 0)].real)
        out[i, :a.size] = np.sqrt(a)
    return out


@pytest.mark.parametrize("force_law", ["exact", "taylor", "harmonic"])
def test_scalar_and_numpy_rk4_kernels_agree(force_law):
    law = ForceLaw(GyroscopeModel(vd_V=30, va_V=20).nondim, force_law, harmonic_force=0.01)
    z = np.random.default_rng(1).normal(scale=0.2, size=(4, 3))
    a = propagate(law, z, [0.97, 1.0, 1.05], n_periods=3, kernel="scalar")
    b = propagate(law, z, [0.97, 1.0, 1.05], n_periods=3, kernel="numpy")
    np.testing.assert_allclose(a.state, b.state, rtol=0, atol=1e-13)
    np.testing.assert_allclose(a.samples, b.samples, rtol=0, atol=1e-13)


def test_first_harmonic_of_a_cosine():
    phi = 2 * np.pi * np.arange(64) / 64
    x = 0.3 * np.cos(phi + 0.7) + 0.05 * np.cos(3 * phi) + 0.01
    assert first_harmonic(x) == pytest.approx(0.3 * np.exp(0.7j), abs=1e-14)


def test_linear_limit_sense_to_drive_ratio_is_G_over_xi():
    # Small forcing, Ω = 1, matched modes: Y/X = G Ω/|1 − Ω² + iξΩ| = G/ξ. Electrostatic detuning at
    # V_D = 1 V is ~1e-7 ≪ ξ, so the 1 % tolerance only absorbs RK4 error (~1e-5 here).
    m = GyroscopeModel(vd_V=1.0, va_V=0.01)
    st = steady_state(m, 1.0)
    assert st.settled and not st.pulled_in
    assert st.A_s / st.A_d == pytest.approx(m.nondim.G / m.nondim.xi, rel=0.01)


def test_duffing_closed_form_with_electrostatics_off():
    # X'' + ξX' + X + γX³ = F cos Ωτ, single-valued regime; one-term harmonic balance neglects the
    # 3rd harmonic (relative size γA²/32 ≈ 2e-4 at A = 0.17), hence the 0.2 % tolerance.
    p = TABLE1.nondim
    F = 0.0015
    sw = frequency_sweep(p, np.linspace(0.97, 1.04, 36), force_law="harmonic", harmonic_force=F)
    closed = duffing_amplitude(sw.Omega, F, p.gamma, p.xi)
    assert np.all(np.isnan(closed[:, 1]))  # unique solution everywhere
    np.testing.assert_allclose(sw.A_d, closed[:, 0], rtol=2e-3)


def test_duffing_jump_and_hysteresis_at_closed_form_folds():
    # Harmonic-balance folds for F = 0.004: 1.01202 (lower) and 1.01831 (upper). The up sweep must
    # leave the upper branch in the station interval containing the upper fold, the down sweep the
    # lower branch in the interval containing the lower fold. Stations 1e-3 apart over 1.000 … 1.030: both ends
    # outside the fold interval by more than 0.01 (the single branch there), so each sweep starts on the branch
    # it would carry from further out (0.99 … 1.06 gave the same jumps at 2.3x the stations).
    p = TABLE1.nondim
    F = 0.004
    omega = np.linspace(1.0, 1.03, 31)
    up = frequency_sweep(p, omega, direction="up", force_law="harmonic", harmonic_force=F)
    down = frequency_sweep(p, omega, direction="down", force_law="harmonic", harmonic_force=F)
    fine = np.linspace(1.0, 1.03, 30001)
    multi = fine[np.isfinite(duffing_amplitude(fine, F, p.gamma, p.xi)[:, 1])]
    i = int(np.argmin(np.diff(up.A_d)))
    j = int(np.argmax(np.diff(down.A_d)))
    assert up.Omega[i] <= multi[-1] < up.Omega[i + 1]
    assert down.Omega[j + 1] < multi[0] <= down.Omega[j]
    assert up.A_d[i] / up.A_d[i + 1] > 3 and down.A_d[j + 1] / down.A_d[j] > 2
    # Hysteresis: inside the fold interval the two sweeps sit on different branches.
    inside = (omega > multi[0] + 0.002) & (omega < multi[-1] - 0.002)
    assert np.all(up.A_d[inside] > 1.5 * down.A_d[::-1][inside])


@pytest.mark.parametrize("omega", [0.99, 1.0066, 1.03])
def test_rk4_matches_dop853_steady_amplitudes(omega):
    st = steady_state(TABLE1, omega)
    ref = steady_state(TABLE1, omega, method="dop853", initial_state=st.state)
    assert st.settled and ref.settled
    assert st.A_d == pytest.approx(ref.A_d, rel=1e-3)
    assert st.A_s == pytest.approx(ref.A_s, rel=1e-3)


def test_rk4_matches_dop853_on_large_amplitude_upper_branch():
    # Literal N: with the default factor 2, (30, 30) V is region C and the up sweep pulls in first.
    m = GyroscopeModel(LITERAL_N, vd_V=30.0, va_V=30.0)
    up = frequency_sweep(m, np.linspace(0.98, 1.05, 15), direction="up")
    assert up.A_d[-1] > 0.6  # well up the hardening branch (≈ 0.7 x0)
    ref = steady_state(m, float(up.Omega[-1]), method="dop853", initial_state=up.state[-1])
    assert ref.settled
    assert up.A_d[-1] == pytest.approx(ref.A_d, rel=1e-3)
    assert up.A_s[-1] == pytest.approx(ref.A_s, rel=1e-3)


def test_electrostatic_hardening_jump_and_hysteresis():
    # (V_D, V_A) = (30, 20) V: V_D·V_A = 600 V² is well beyond the ≈294 V² literal-N jump onset
    # (docs/theory/readings.rst, 'Forcing scale')
    # and, with the literal N, below pull-in on both sweeps.
    m = GyroscopeModel(LITERAL_N, vd_V=30.0, va_V=20.0)
    omega = np.linspace(0.99, 1.06, 36)
    up = frequency_sweep(m, omega, direction="up")
    down = frequency_sweep(m, omega, direction="down")
    a_up, a_down = up.A_d_m, down.A_d_m[::-1]
    assert not up.pulled_in and not down.pulled_in
    i = int(np.argmin(np.diff(a_up)))  # the up sweep falls off the upper branch after omega[i]
    # The down sweep jumps up between omega[j + 1] and omega[j]: a drop in increasing-Ω order.
    j = int(np.argmin(np.diff(a_down)))
    assert a_up[i] / a_up[i + 1] > 2.0 and a_down[j] / a_down[j + 1] > 1.5  # measured 6.5 and 1.96
    assert omega[j] < omega[i]  # hysteresis loop: the down sweep jumps at a lower Ω
    differs = np.abs(a_up - a_down) > 0.05 * a_up.max()
    assert differs.sum() >= 3
    np.testing.assert_allclose(a_up[~differs], a_down[~differs], rtol=1e-4)


def test_newton_acceleration_matches_plain_marching():
    m = GyroscopeModel(vd_V=30.0, va_V=20.0)
    omega = np.linspace(1.0, 1.02, 3)
    fast = frequency_sweep(m, omega, direction="up")
    slow = frequency_sweep(m, omega, direction="up", accelerate=False)
    assert fast.newton.any() and not slow.newton.any()
    np.testing.assert_allclose(fast.A_d_m, slow.A_d_m, rtol=1e-4)
    np.testing.assert_allclose(fast.A_s_m, slow.A_s_m, rtol=1e-4)


@pytest.fixture(scope="module")
def pull_in_case():
    m = GyroscopeModel(LITERAL_N, vd_V=40.0, va_V=40.0)     # the literal-N case ('Forcing scale')
    omega = np.linspace(0.98, 1.08, 51)
    return m, omega, frequency_sweep(m, omega, direction="up")


def test_pull_in_is_a_terminal_event_of_the_sweep(pull_in_case):
    # (40, 40) V: the upward sweep pulls in near Ω ≈ 1.05 (the forcing-scale reading found 1.052); the downward one stays
    # on the lower branch.
    m, omega, up = pull_in_case
    assert up.pulled_in and 1.04 < up.pull_in_Omega < 1.06
    k = int(np.flatnonzero(up.Omega == up.pull_in_Omega)[0])
    assert np.all(np.isnan(up.A_d_m[k:])) and np.all(np.isfinite(up.A_d_m[:k]))
    assert not frequency_sweep(m, omega, direction="down").pulled_in


def test_crossing_the_barrier_peak_leads_to_contact(pull_in_case):
    # The event threshold X_p is the static barrier peak. From the last settled state, DOP853 with
    # the threshold moved to near contact (|X| = 0.9999) must stop in the same period, a few
    # hundredths of a radian later: crossing X_p is terminal.
    m, _, up = pull_in_case
    k = int(np.flatnonzero(up.Omega == up.pull_in_Omega)[0])
    hits = []
    for thr in (up.meta["pull_in_threshold"], 0.9999):
        law = ForceLaw(m.nondim, pull_in_threshold=thr)
        state = up.state[k - 1]
        for period in range(200):
            run = propagate(law, state, up.Omega[k], method="dop853", rtol=1e-10, atol=1e-12)
            if run.pulled_in[0]:
                hits.append(2 * np.pi * period + run.pull_in_phase_rad[0])
                break
            state = run.state[:, 0]
    assert len(hits) == 2 and 0 < hits[1] - hits[0] < 0.2


@pytest.mark.parametrize("method", ["rk4", "dop853"])
def test_pull_in_event_from_outward_state(method):
    m = GyroscopeModel()
    st = steady_state(m, 1.0, initial_state=[0.98, 0.0, 0.3, 0.0], method=method, accelerate=False)
    assert st.pulled_in and not st.settled and st.periods == 1


@pytest.mark.parametrize("kwargs, match", [
    ({"direction": "sideways"}, "direction must be 'up' or 'down'"),
    ({"Omega": [1.0, -1.0]}, "finite values > 0"),
    ({"Omega": [1.0, 1.0]}, "distinct"),
    ({"method": "euler"}, "method must be one of"),
    ({"force_law": "magic"}, "force_law must be one of"),
    ({"settle_tol": 0.0}, "settle_tol"),
    ({"steps_per_period": 2}, "steps_per_period"),
    ({"settle_tolerance": 1e-3}, "Unknown option"),
    ({"initial_state": [0.0, 0.0, 1.0]}, "initial_state must be 4 finite numbers"),
    ({"initial_state": [1.2, 0.0, 0.0, 0.0]}, "initial_state"),
])
def test_sweep_bad_input(kwargs, match):
    args = {"Omega": [0.99, 1.0]} | kwargs
    omega = args.pop("Omega")
    with pytest.raises(ParameterError, match=match):
        frequency_sweep(TABLE1, omega, **args)


def test_propagate_bad_input():
    law = ForceLaw(TABLE1.nondim)
    with pytest.raises(ParameterError, match="shape"):
        propagate(law, np.zeros(3), 1.0)
    with pytest.raises(ParameterError, match="steps_per_period"):
        propagate(law, np.zeros(4), 1.0, steps_per_period=4)
    with pytest.raises(ParameterError, match="Omega must be finite and > 0"):
        propagate(law, np.zeros(4), 0.0)
    assert math.isinf(ForceLaw(TABLE1.nondim, "harmonic").pull_in_threshold)


@pytest.mark.slow
def test_dop853_sweep_reproduces_rk4_sweep_through_the_jump():
    # The whole sweep path (carried state, settling, jump) with the reference integrator; literal N,
    # the jump-without-pull-in case of test_electrostatic_hardening_jump_and_hysteresis.
    m = GyroscopeModel(LITERAL_N, vd_V=30.0, va_V=20.0)
    omega = np.linspace(1.0, 1.05, 16)
    rk = frequency_sweep(m, omega, direction="up")
    ref = frequency_sweep(m, omega, direction="up", method="dop853")
    assert int(np.argmin(np.diff(rk.A_d_m))) == int(np.argmin(np.diff(ref.A_d_m)))
    np.testing.assert_allclose(rk.A_d_m, ref.A_d_m, rtol=1e-3)
    np.testing.assert_allclose(rk.A_s_m, ref.A_s_m, rtol=1e-3)


def test_floquet_multipliers_of_the_weakly_forced_system():
    # Linear damped oscillators: every multiplier has modulus exp(−(ξ/2)·2π/Ω) = exp(−ξπ/Ω).
    m = GyroscopeModel(vd_V=1.0, va_V=0.01)
    sw = frequency_sweep(m, [0.98, 1.0, 1.02])
    assert sw.newton.all()
    np.testing.assert_allclose(sw.floquet_max, np.exp(-m.nondim.xi * np.pi / sw.Omega), rtol=1e-5)
