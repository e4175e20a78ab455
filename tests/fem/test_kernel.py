"""The vectorised kernel against the scikit-fem forms (same weak form, independent code) and
against finite differences of its own residual."""

import numpy as np
import pytest
import scipy.sparse as sp
from skfem import Basis, ElementHexS2, ElementVector, asm

from fem.forms import tl_svk_residual, tl_svk_tangent
from fem.geometry import TrapezoidSection
from fem.kernel import QUADRATURE_ORDER, element_data, svk_residual, svk_residual_and_tangent
from fem.mesh import MeshDivisions, beam_mesh

LAM, MU = 1.05e11, 6.6e10


@pytest.fixture(scope="module")
def setting():
    mesh = beam_mesh(100e-6, TrapezoidSection(1.5), MeshDivisions(3, 1, 2))
    data = element_data(mesh)
    rng = np.random.default_rng(3)
    u = 2e-6 * rng.normal(size=(data.n_nodes, 3))  # large, non-smooth strains: all terms matter
    return mesh, data, u


@pytest.mark.parametrize("eps_th", [0.0, 1.5e-4])
def test_kernel_equals_skfem_forms(setting, eps_th):
    mesh, data, u = setting
    vb = Basis(mesh, ElementVector(ElementHexS2()), intorder=QUADRATURE_ORDER)
    w = dict(disp=vb.interpolate(u.ravel()), lam=LAM, mu=MU, eps_th=eps_th)
    f_ref, K_ref = asm(tl_svk_residual, vb, **w), asm(tl_svk_tangent, vb, **w).toarray()
    f_el, K_el = svk_residual_and_tangent(data, u[data.scalar_dofs], LAM, MU, eps_th)
    n = 3 * data.n_nodes
    f = np.bincount(data.vector_dofs.ravel(), f_el.ravel(), minlength=n)
    K = sp.coo_matrix((K_el.ravel(), (data.matrix_rows.ravel(), data.matrix_cols.ravel())), shape=(n, n)).toarray()
    assert np.abs(f - f_ref).max() <= 1e-12 * np.abs(f_ref).max()
    assert np.abs(K - K_ref).max() <= 1e-12 * np.abs(K_ref).max()


def test_tangent_is_the_derivative_of_the_residual(setting):
    _, data, u = setting
    ue = u[data.scalar_dofs]
    _, K_el = svk_residual_and_tangent(data, ue, LAM, MU)
    du = 1e-12 * np.random.default_rng(4).normal(size=ue.shape)
    fd = (svk_residual(data, ue + du, LAM, MU) - svk_residual(data, ue - du, LAM, MU)) / 2
    K = K_el.reshape(-1, 20, 20, 3, 3).transpose(0, 1, 3, 2, 4).reshape(-1, 60, 60)
    lin = np.einsum("eab,eb->ea", K, du.reshape(len(du), 60))
    assert np.abs(fd - lin).max() <= 1e-7 * np.abs(lin).max()
