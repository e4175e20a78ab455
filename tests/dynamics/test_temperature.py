"""Temperature stability at the 300 K working frequency (eq. 35) and claims 23–25.

Claim 24 (Fig. 22): A_s rises 10 % at 360 K and falls 21.5 % at 240 K (Table-1 case). The issue's
tolerance is 3 percentage points. docs/theory/readings.rst, 'Damping: ξ = 1/Q' decides ξ with the literal N:
−20.0 % / +9.2 % for ξ = 1/Q, −27.2 % / +26.7 % for ξ = 1/(2Q) (outside). With the project's forcing
reading (factor 2, docs/theory/readings.rst, 'Forcing scale') the model gives −17.5 % / +10.9 %: 360 K
agrees, 240 K is 4 pp short; the
tests below pin both and show that the 240 K change follows the forcing scale.
"""

from __future__ import annotations

import functools
import json

import numpy as np
import pytest

from dynamics.core.model import GyroscopeModel, GyroscopeParameters
from dynamics.cli import main
from dynamics.analysis.temperature import temperature_stability

#: The literal finger count N (force factor 1), under which docs/theory/readings.rst, 'Damping: ξ = 1/Q' decides ξ.
LITERAL_N = GyroscopeParameters(force_factor=1.0)
T3 = (240.0, 300.0, 360.0)


@pytest.fixture(scope="module")
def table1():
    return temperature_stability(GyroscopeModel(theta_deg=0.0, vd_V=30.0, va_V=10.0))


@functools.lru_cache(maxsize=None)   # factor 1 at 10 V is used by two tests
def _changes(factor: float, va_V: float = 10.0) -> tuple[float, float]:
    r = temperature_stability(GyroscopeModel(GyroscopeParameters(force_factor=factor), vd_V=30.0, va_V=va_V), T3)
    return r.change_at_240K, r.change_at_360K


def test_claim24_literal_N_is_within_3pp():
    """docs/theory/readings.rst, 'Damping: ξ = 1/Q' (literal N, ξ = 1/Q): −20.0 % / +9.2 %, both within 3 pp of the paper."""
    c240, c360 = _changes(1.0)
    assert c240 == pytest.approx(-0.200, abs=0.001) and c360 == pytest.approx(0.092, abs=0.001)
    assert c360 == pytest.approx(0.10, abs=0.03) and c240 == pytest.approx(-0.215, abs=0.03)


def test_claim24_default_forcing_misses_240K_and_the_change_follows_the_forcing(table1):
    """Default factor 2: −17.5 % / +10.9 % (docs/theory/readings.rst, 'Forcing scale' quotes the same for 2N). The 360 K change
    agrees within 3 pp, the 240 K one does not — reported as a disagreement in claims.md, not tuned.
    The cause is the forcing scale: the 240 K drop shrinks monotonically as the factor grows through
    the whole band 1.7–2.9 that reproduces Figs. 11b/14 (so no factor there meets both), and it
    depends on V_A much as on the factor (forcing ∝ N·V_D·V_A): factor 2 at V_A = 10 V is within 1 pp
    of factor 1 at V_A = 20 V (measured 0.4 pp; not exact because the electrostatic spring ∝ N·V_D²)."""
    assert table1.change_at_240K == pytest.approx(-0.175, abs=0.001)
    assert table1.change_at_360K == pytest.approx(0.109, abs=0.001)
    assert table1.change_at_360K == pytest.approx(0.10, abs=0.03)
    assert abs(table1.change_at_240K + 0.215) > 0.03                     # the disagreement is real
    c240 = [_changes(f)[0] for f in (1.0, 1.7, 2.0, 2.9)]
    assert np.all(np.diff(c240) > 0)
    assert all(abs(c + 0.215) > 0.03 for c in c240[1:])
    assert table1.change_at_240K == pytest.approx(_changes(1.0, va_V=20.0)[0], abs=0.01)


@pytest.mark.parametrize("factor", [1.0, 2.0])
def test_claim24_rejects_xi_half_over_Q(factor):
    """ξ = 1/(2Q) (Q doubled in the model) moves the 360 K change far outside the 3 pp band, with the
    literal N (−27.2 % / +26.7 %, docs/theory/readings.rst, 'Damping: ξ = 1/Q') and with the default factor 2 (measured +21.3 %)."""
    m = GyroscopeModel(GyroscopeParameters(quality_factor=2 * 116.95, force_factor=factor), None, 0.0, 300.0,
                       30.0, 10.0)
    r = temperature_stability(m, T3)
    assert abs(r.change_at_360K - 0.10) > 0.1
    if factor == 1.0:
        assert r.change_at_240K == pytest.approx(-0.272, abs=0.002)
        assert r.change_at_360K == pytest.approx(0.267, abs=0.002)


def test_working_frequency_is_held_at_300K(table1):
    """Ω(T) = √(K(300)/K(T)); K falls with T (fit slope −6.06e-5/K) so Ω rises with T."""
    i300 = int(np.nonzero(table1.temperature_K == 300.0)[0][0])
    assert table1.Omega[i300] == 1.0
    assert np.allclose(table1.Omega, np.sqrt(table1.K_N_per_m[i300] / table1.K_N_per_m), rtol=1e-14)
    assert np.all(np.diff(table1.Omega) > 0)
    m = GyroscopeModel(theta_deg=0.0, vd_V=30.0, va_V=10.0)
    assert np.allclose(table1.Gamma_N_per_m3, [m.with_operating_point(temperature_K=float(t)).Gamma_N_per_m3
                                               for t in table1.temperature_K], rtol=1e-14)


def test_claim23_peak_frequency_varies_less_than_1_percent():
    """Sense-peak frequency located to 5e-4 in Ω (0.05 %), far below the 1 % claim."""
    r = temperature_stability(GyroscopeModel(theta_deg=0.0, vd_V=30.0, va_V=10.0), (240.0, 360.0), peak=True)
    assert 0 < r.peak_frequency_variation < 0.01
    # it moves with the stiffness: lower at high T
    assert r.peak_frequency_Hz[0] > r.peak_frequency_Hz[-1]


def test_kappa_is_the_largest_relative_S_change(table1):
    S = table1.S_m_per_rad_s
    i300 = int(np.nonzero(table1.temperature_K == 300.0)[0][0])
    assert table1.kappa == pytest.approx(np.max(np.abs(S / S[i300] - 1)), rel=1e-15)
    assert 0.05 < table1.kappa < 0.5


@pytest.fixture(scope="module")
def kappa_grid():
    """κ at V_E ∈ {2.5, 10, 15, 25} V and θ ∈ {−2, 0, 2}°. Over 240…360 K the largest |S_T/S_300 − 1|
    is at 240 K at every one of these points (measured on the 10 K grid), so the 240/300/360 K grid
    gives the same κ as the five-temperature grid, at 3/5 of the cost."""
    out = {}
    for ve in (2.5, 10.0, 15.0, 25.0):
        for th in (-2.0, 0.0, 2.0):
            r = temperature_stability(GyroscopeModel(theta_deg=th, vd_V=ve, va_V=ve), T3)
            assert r.success, r.message
            assert np.argmax(np.abs(r.S_m_per_rad_s / r.S_m_per_rad_s[1] - 1)) == 0   # the maximum is at 240 K
            out[ve, th] = r.kappa
    return out


def test_claim25_kappa_rises_then_falls_with_VE_and_is_smaller_at_large_VE(kappa_grid):
    """κ depends on V_E through the forcing N·V_E², so with the default factor 2 the maximum sits near
    V_E ≈ 7.5–10 V (measured; literal N: ≈ 10–14 V, i.e. about √2 higher): the grid 2.5, 10, 25 V
    brackets it."""
    for th in (-2.0, 0.0, 2.0):
        k = [kappa_grid[ve, th] for ve in (2.5, 10.0, 25.0)]
        assert k[1] > k[0] and k[1] > k[2], (th, k)
        assert k[2] < k[1]


def test_claim25_kappa_vs_theta_at_15V_interior_maximum_and_smaller_for_negative_theta(kappa_grid):
    """At V_E = 15 V κ(θ) peaks inside [−2, 2] and κ(−2) < κ(2). (At V_E = 10 V this model gives the
    opposite curvature, see claims.md; the paper does not state the V_E of Fig. 24b.)"""
    k = [kappa_grid[15.0, th] for th in (-2.0, 0.0, 2.0)]
    assert k[1] > k[0] and k[1] > k[2]
    assert k[0] < k[2]


def test_cli_temperature_stability_json(capsys):
    code = main(["temperature-stability", "--vd", "30", "--va", "10", "--theta", "0", "--t-step", "60",
                    "--json"])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert data["temperature_K"] == [240.0, 300.0, 360.0]
    # default factor 2: docs/theory/readings.rst, 'Forcing scale' quotes −17.5 % / +10.9 % for 2N
    assert data["change_at_240K"] == pytest.approx(-0.175, abs=0.01)
    assert data["change_at_360K"] == pytest.approx(0.109, abs=0.01)
    assert data["kappa"] > 0


def test_no_ac_drive_is_refused(capsys):
    """V_A = 0 gave kappa NaN (invalid JSON); now a one-line error naming va_V and the reason."""
    from dynamics.errors import ParameterError

    with pytest.raises(ParameterError, match="va_V > 0"):
        temperature_stability(GyroscopeModel(vd_V=20.0, va_V=0.0), T3)
    code = main(["temperature-stability", "--vd", "20", "--va", "0", "--t-step", "60", "--json"])
    assert code == 1
    out, err = capsys.readouterr()
    assert out == "" and "va_V=0.0" in err and "Coriolis" in err and "Traceback" not in err


def test_extrapolating_model_is_analysed_out_of_domain():
    """temperature_stability rebuilds the model per T; the extrapolate flag must survive that."""
    with pytest.warns(UserWarning):
        r = temperature_stability(GyroscopeModel(theta_deg=2.5, extrapolate=True), (240.0, 300.0),
                                  omega_z_rad_per_s=[0.0, 25.0, 50.0])
    assert r.success and r.kappa is not None and r.kappa > 0


def test_cli_extrapolate_reaches_every_temperature(capsys):
    """--extrapolate (from the shared dynamics._cli builder) holds for every rebuilt temperature model."""
    with pytest.warns(UserWarning):
        code = main(["temperature-stability", "--vd", "30", "--va", "10", "--theta", "2.5", "--extrapolate",
                     "--t-step", "120", "--json"])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert data["theta_deg"] == 2.5 and data["temperature_K"] == [240.0, 300.0, 360.0] and data["kappa"] > 0


def test_out_of_domain_temperature_is_a_clear_error(capsys):
    code = main(["temperature-stability", "--vd", "30", "--va", "10", "--t-min", "200"])
    assert code == 1
    assert "temperature" in capsys.readouterr().err


def test_fem_surrogate_temperature_change_is_explained_by_its_stiffness_slope():
    """With the project's FEM surrogate the 240 K change is ≈ −14 %, outside 3 pp of −21.5 %. Reason: the
    output change is set by the fractional stiffness change K(240)/K(300) − 1 (the detuning of the drive
    from ω_x(T)); the FEM's K follows E(T) (υ = −5e-5/K: −0.300 % at 240 K) while the published fit has
    −6.06e-5/K (−0.364 %). Asserted: the FEM change at 240 K equals the zhang2022 change at the
    temperature with the same fractional stiffness drop, within 0.3 pp."""
    import surrogate

    fem = surrogate.load("fem-paper@1")  # shipped with the package
    zh = surrogate.load("zhang2022")
    r_fem = temperature_stability(GyroscopeModel(stiffness=fem), (240.0, 300.0))
    assert abs(r_fem.change_at_240K + 0.215) > 0.03                     # the disagreement is real
    drop = {}
    for name, s in (("fem", fem), ("zh", zh)):
        m = GyroscopeModel(stiffness=s)
        drop[name] = m.with_operating_point(temperature_K=240.0).K_N_per_m / m.K_N_per_m - 1
    assert drop["fem"] == pytest.approx(5e-5 * 60, rel=0.02)          # E(T) scaling: −υ·60 K
    T_eq = 300.0 - 60.0 * drop["fem"] / drop["zh"]
    r_zh = temperature_stability(GyroscopeModel(stiffness=zh), (T_eq, 300.0))
    assert r_fem.change_at_240K == pytest.approx(float(r_zh.output_change[0]), abs=0.003)
