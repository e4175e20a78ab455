"""Mesh convergence: uniform refinement of the default mesh (40×2×4 → 80×4×8 per beam) changes the
flexure's K and Γ by less than 0.5 % (same calibration, θ = 0 and the extreme θ = 2°)."""

import pytest

import fem


@pytest.mark.slow
@pytest.mark.timeout(1800)
@pytest.mark.parametrize("theta", [0.0, 2.0])
def test_default_mesh_is_converged_to_half_a_percent(theta, paper_flexure):
    springs = fem.support_springs(fem.load_device("zhang2022"), "default")  # the same springs on both meshes
    default = paper_flexure(theta, 300.0)                                   # mesh="default"
    fine = fem.solve_flexure_system(theta, 300.0, mesh="fine", calibration=springs)
    assert fine.K_N_per_m == pytest.approx(default.K_N_per_m, rel=0.005)
    assert fine.Gamma_N_per_m3 == pytest.approx(default.Gamma_N_per_m3, rel=0.005)
