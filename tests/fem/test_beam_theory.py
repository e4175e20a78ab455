"""A single fixed-guided trapezoidal beam against Euler–Bernoulli beam theory.

K = 12 E I / L³ with I = ∫ w(z)³ dz / 12 (axially free guided end), and the stretching cubic of an
axially restrained guided end, Γ = 0.72 E A / L³ (small x). With ν = 0 the 3-D solid has no
anticlastic/plate constraint, so it must reproduce beam theory closely (0.5 %); with ν = 0.28 the
clamped, deep (h/w = 5.3) section is stiffer by the Poisson constraint, and the issue's 2 % holds.
"""

import numpy as np
import pytest

from fem import MESH_PRESETS, BeamModel, BeamSupport, Material, TrapezoidSection, fit_cubic_stiffness
from fem.reference import guided_beam_K_N_per_m, restrained_guided_beam_Gamma_N_per_m3

L = 800e-6
E = 170e9


def linear_K(theta_deg, mesh, nu):
    section = TrapezoidSection(theta_deg)
    model = BeamModel(L, section, MESH_PRESETS[mesh], BeamSupport("free"))
    x = np.array([0.0, 0.05e-6])  # 0.05 µm: geometric nonlinearity below 1e-7 relative
    r = model.solve_path(x, Material(E, nu))
    return r.force_N[1] / x[1], guided_beam_K_N_per_m(E, L, section)


def small_x_Gamma(theta_deg, mesh, nu):
    section = TrapezoidSection(theta_deg)
    model = BeamModel(L, section, MESH_PRESETS[mesh], BeamSupport("fixed"))
    x = np.linspace(0.0, 3e-6, 4)  # x / w <= 0.2: higher-order stretching terms < 1 %
    r = model.solve_path(x, Material(E, nu))
    _, G, _ = fit_cubic_stiffness(x, r.force_N)
    return G, restrained_guided_beam_Gamma_N_per_m3(E, L, section)


@pytest.mark.parametrize("theta_deg", [-2.0, 0.0, 2.0])
def test_K_matches_12EI_over_L3_default_mesh(theta_deg):
    K, K_beam = linear_K(theta_deg, "default", 0.28)
    assert K == pytest.approx(K_beam, rel=0.02)


@pytest.mark.parametrize("theta_deg", [-2.0, 0.0, 2.0])
def test_K_matches_beam_theory_closely_without_poisson_constraint(theta_deg):
    K, K_beam = linear_K(theta_deg, "coarse", 0.0)
    assert K == pytest.approx(K_beam, rel=0.005)


@pytest.mark.parametrize("theta_deg", [-2.0, 0.0, 2.0])
def test_restrained_small_x_Gamma_matches_0p72_EA_over_L3(theta_deg):
    G, G_beam = small_x_Gamma(theta_deg, "coarse", 0.28)
    assert G == pytest.approx(G_beam, rel=0.05)
    G0, G0_beam = small_x_Gamma(theta_deg, "coarse", 0.0)
    assert G0 == pytest.approx(G0_beam, rel=0.005)


def test_section_integrals_are_exact():
    s = TrapezoidSection(2.0)
    z = np.linspace(0.0, s.height_m, 200001)
    w = s.width_m(z)
    assert s.area_m2 == pytest.approx(np.trapezoid(w, z), rel=1e-9)
    assert s.second_moment_lateral_m4 == pytest.approx(np.trapezoid(w**3, z) / 12, rel=1e-9)
    a = 2 * s.height_m * s.tan_theta / s.width_top_m  # equations.md §2.3 closed form
    ratio = s.second_moment_lateral_m4 / TrapezoidSection(0.0).second_moment_lateral_m4
    assert ratio == pytest.approx(1 - 1.5 * a + a**2 - a**3 / 4, rel=1e-12)


def test_nominal_layout_matches_the_beam_theory_estimate():
    """Rigid frames and clamped roots (no k_s, k_a): the issue's beam-theory estimate of the layout is
    K ≈ 400.6 N/m, Γ ≈ 1.19e11 N/m³; the 3-D solid adds the ≈ 1.7 % Poisson stiffening seen above."""
    x = np.arange(16) * 2e-6
    si = Material(E, 0.28)
    section = TrapezoidSection(0.0)
    external = BeamModel(800e-6, section, MESH_PRESETS["default"], BeamSupport("free")).solve_path(x, si)
    internal = BeamModel(1660e-6, section, MESH_PRESETS["default"], BeamSupport("fixed")).solve_path(x, si)
    K, G, _ = fit_cubic_stiffness(x, 4 * external.force_N + 4 * internal.force_N)
    assert K == pytest.approx(400.6, rel=0.025)
    assert G == pytest.approx(1.19e11, rel=0.025)
