"""No raw numpy warning reaches the terminal from the steps that used to print them (issue 22): each source
is silenced where it arises, with the reason next to it; here a warning is an error."""

from __future__ import annotations

import warnings

import numpy as np

from dynamics import GyroscopeModel, GyroscopeParameters
from dynamics.averaging.regions import classify_region
from dynamics.averaging.transition import ExtendedSystem
from dynamics.core.model import PAPER_FORCE_FACTOR
from dynamics.report.cases import TABLE1_OPERATING_POINT


def test_region_with_an_exploding_jump_prints_no_overflow():
    """The report's feasible-thresholds step at (35, 35) V, θ = −2°: both jumps pull in, and an RK45 trial
    stage of the down-sweep's jump lands far beyond X_p, where the comb force overflowed ("overflow
    encountered in multiply", "invalid value encountered in add"). The region is still D: rejected steps
    never entered the result."""
    m = GyroscopeModel().with_operating_point(**{**TABLE1_OPERATING_POINT, "vd_V": 35.0, "va_V": 35.0,
                                                 "theta_deg": -2.0})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = classify_region(m)
    assert r.region == "D" and r.pulled_in_up and r.pulled_in_down


def test_extended_system_has_no_residual_below_zero_frequency():
    """A continuation trial with Ω² = 1 + σ <= 0 used to take √(1 + σ) ("invalid value encountered in sqrt"
    in transition-sets); it now gets a NaN residual (which the corrector rejects) without a warning."""
    p = GyroscopeModel(GyroscopeParameters(force_factor=PAPER_FORCE_FACTOR), vd_V=30.0, va_V=10.0).nondim
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for kind, x in (("H", [0.2, -0.1, -1.5]), ("B", [0.2, -0.1, -1.0]), ("DL", [0.2, -0.1, 0.5, 0.1, -2.0])):
            system = ExtendedSystem(kind, p, vd_ref_V=30.0)
            assert np.all(np.isnan(system.residual(np.array(x + [1.0, 3.0])))), kind
            ok = system.residual(np.array(x[:-1] + [0.01, 1.0, 3.0]))
            assert np.all(np.isfinite(ok)), kind


def test_jump_whose_error_norm_overflows_prints_nothing():
    """A point of the soi50 agreement run ((30.18, 45.04) V, θ = 1.17°, 259 K, with that device's fitted K and Γ
    there): an RK45 trial stage of a pulling-in jump is finite but so large that scipy's error norm overflows
    ("overflow encountered in dot", inside solve_ivp, not in the right-hand side). The step is rejected all the
    same, and the region is D."""
    from types import SimpleNamespace

    class FittedAtThePoint:
        ref = "soi50-point@1"
        domain = {"theta_deg": (-1.5, 1.5), "temperature_K": (250.0, 350.0)}
        device = GyroscopeParameters.from_device("soi50").device_record

        def evaluate(self, theta_deg, temperature_K, *, extrapolate=False):
            shape = np.broadcast(np.asarray(theta_deg), np.asarray(temperature_K)).shape
            return SimpleNamespace(K_N_per_m=np.full(shape, 82.43443626863163),
                                   Gamma_N_per_m3=np.full(shape, 73080712583.95615))

    m = GyroscopeModel(GyroscopeParameters.from_device("soi50"), FittedAtThePoint()).with_operating_point(
        vd_V=30.183523249287482, va_V=45.04291758994909, theta_deg=1.1657875367883825,
        temperature_K=258.9484497038034)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = classify_region(m)
    assert r.region == "D" and r.pulled_in_up and r.pulled_in_down
