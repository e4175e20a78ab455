"""Calibration targets at θ = 0, 300 K and predictions against the paper's polynomial (eq. 16).

Only k_s and k_a were fitted, at θ = 0, T = 300 K (gyrobase/devices/zhang2022/, the shipped device's calibration files). Everything else here is a
prediction of the FE model. Published values are computed from the polynomial in the test.
"""

import numpy as np
import pytest

import fem

PAPER = fem.load_device("zhang2022")


def published_K(theta, T):
    return (239.256777 - 0.014240 * T) * (-0.002240 * theta**3 + 0.045442 * theta**2 - 0.403463 * theta + 1.449929)


def published_Gamma(theta, T):
    return (3470048.686995 - 58.727757 * T) * (-2072.612565 * theta + 25236.871261)


@pytest.mark.slow  # the coarse-mesh calibration is checked in the fast suite (tests/fem/test_calibration_match.py)
def test_calibration_targets_default_mesh(paper_flexure):
    r = paper_flexure(0.0, 300.0)
    assert r.K_N_per_m == pytest.approx(340.71, rel=0.01)
    assert r.Gamma_N_per_m3 == pytest.approx(8.7128e10, rel=0.02)
    i20 = int(np.argmin(np.abs(r.displacement_m - 20e-6)))
    assert r.force_N[i20] == pytest.approx(7.5151e-3, rel=0.01)


def test_calibration_record_has_inputs_method_and_residuals():
    doc = fem.support_springs(PAPER, "default").to_dict()
    assert doc["inputs"]["theta_deg"] == 0.0 and doc["inputs"]["temperature_K"] == 300.0
    assert doc["targets"]["K_N_per_m"] == pytest.approx(published_K(0.0, 300.0), rel=1e-12)
    assert abs(doc["residuals"]["K_relative"]) < 1e-5 and abs(doc["residuals"]["Gamma_relative"]) < 1e-5
    assert "method" in doc


@pytest.mark.parametrize("theta", [pytest.param(-2.0, marks=pytest.mark.slow), pytest.param(-1.0, marks=pytest.mark.slow),
                                   pytest.param(1.0, marks=pytest.mark.slow), 2.0])
def test_predictions_against_published_polynomial(theta, paper_flexure):
    """Explicit solve at 240 K; 360 K follows by the E(T) identity (tested in test_temperature.py,
    explicit 360 K solves are in the slow test below). Tolerances: K 3 %, Γ 5 %. The fast suite checks the
    extreme angle +2° (where the prediction error is largest); −2° and ±1° run with the slow tests."""
    r = paper_flexure(theta, 240.0)
    assert r.K_N_per_m == pytest.approx(published_K(theta, 240.0), rel=0.03)
    assert r.Gamma_N_per_m3 == pytest.approx(published_Gamma(theta, 240.0), rel=0.05)
    s = fem.youngs_modulus_Pa(PAPER, 360.0) / fem.youngs_modulus_Pa(PAPER, 240.0)
    assert s * r.K_N_per_m == pytest.approx(published_K(theta, 360.0), rel=0.03)
    assert s * r.Gamma_N_per_m3 == pytest.approx(published_Gamma(theta, 360.0), rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("theta", [-2.0, -1.0, 1.0, 2.0])
@pytest.mark.parametrize("T", [240.0, 360.0])
def test_predictions_explicit_grid(theta, T, paper_flexure):
    r = paper_flexure(theta, T)
    assert r.K_N_per_m == pytest.approx(published_K(theta, T), rel=0.03)
    assert r.Gamma_N_per_m3 == pytest.approx(published_Gamma(theta, T), rel=0.05)
