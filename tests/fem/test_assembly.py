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


def _half_bandwidth(K, order):
    """Largest |position(i) − position(j)| over the nonzeros of K with the unknowns in `order`."""
    position = np.empty(K.shape[0], dtype=np.int64)
    position[order] = np.arange(K.shape[0])
    coo = K.tocoo()
    return int(np.max(np.abs(position[coo.row] - position[coo.col])))


def test_the_band_order_is_narrower_than_ordering_along_the_axis_alone():
    """The default mesh's banded tangent: unknowns along x, then by depth and width inside each layer of
    nodes. Its half-bandwidth (the factorisation's cost goes as its square) must be the band of the
    actual sparsity pattern, and narrower than ordering by x alone (the stable order of the node
    numbering within a layer), by at least 10 % (measured 188 against 236)."""
    m = BeamModel(800e-6, TrapezoidSection(1.5), MESH_PRESETS["default"], BeamSupport("free", series_spring_N_per_m=500.0))
    asm = m.assembler
    _, K_el = svk_residual_and_tangent(m.data, asm.element_values(np.zeros(m.n_reduced)).reshape(-1, 20, 3),
                                       1.1e11, 6.6e10)
    K, _ = asm.matrix(K_el)
    assert _half_bandwidth(K, asm.band_order) == asm.half_bandwidth
    x_of_free = np.full(asm.n_free, m.length_m)
    free = (m.reduced_index >= 0) & (m.reduced_index < asm.n_free)
    x_of_free[m.reduced_index[free]] = np.repeat(m.data.dof_locations[:, 0], 3)[free]
    along_axis = _half_bandwidth(K, np.argsort(x_of_free, kind="stable"))
    assert asm.half_bandwidth <= 0.9 * along_axis
    b = np.random.default_rng(2).normal(size=asm.n_free)
    assert np.linalg.norm(K @ asm.factorise(K_el)[0].solve(b) - b) <= 1e-8 * np.linalg.norm(b)
