"""Reduced assembly: banded Cholesky and CSR agree; an indefinite tangent falls back to SuperLU."""

import numpy as np
import pytest

from fem import MESH_PRESETS, BeamModel, BeamSupport, TrapezoidSection
from fem.kernel import svk_residual_and_tangent


@pytest.fixture(scope="module")
def tangent():
    m = BeamModel(800e-6, TrapezoidSection(-1.0), MESH_PRESETS["coarse"],
                  BeamSupport("spring", axial_spring_N_per_m=2e5, series_spring_N_per_m=500.0))
    q = np.zeros(m.n_reduced)
    q[-1] = 5e-6
    _, K_el = svk_residual_and_tangent(m.data, m.assembler.element_values(q).reshape(-1, 20, 3), 1.1e11, 6.6e10)
    return m.assembler, K_el


def test_banded_cholesky_solves_the_csr_system(tangent):
    asm, K_el = tangent
    K, k_fp = asm.matrix(K_el)
    fact, k_fp2 = asm.factorise(K_el)
    assert fact.kind == "banded-cholesky"
    np.testing.assert_array_equal(k_fp, k_fp2)
    b = np.random.default_rng(0).normal(size=asm.n_free)
    x = fact.solve(b)
    assert np.linalg.norm(K @ x - b) <= 1e-8 * np.linalg.norm(b)


def test_indefinite_tangent_falls_back_to_superlu(tangent):
    asm, K_el = tangent
    flipped = K_el.copy()
    flipped[:3] *= -50.0  # a few elements with negative stiffness: symmetric, indefinite
    fact, _ = asm.factorise(flipped)
    assert fact.kind == "superlu"
    K, _ = asm.matrix(flipped)
    b = np.random.default_rng(1).normal(size=asm.n_free)
    assert np.linalg.norm(K @ fact.solve(b) - b) <= 1e-6 * np.linalg.norm(b)
