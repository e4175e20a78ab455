"""Vectorised Total-Lagrangian St. Venant–Kirchhoff kernel for ElementHexS2 (20-node serendipity).

Per element e and quadrature point q (3×3×3 Gauss, skfem ``intorder=4``) with reference-configuration
shape-function gradients ``∂_J N_a`` and weights ``w`` (= det J · Gauss weight):

    F = I + Σ_a u_a ⊗ ∇N_a,  E = ½(FᵀF − I) − ε_th I,  S = λ tr(E) I + 2μ E,  P = F S
    f_e[a, i]     = Σ_q w P_iJ ∂_J N_a
    K_e[a,b,i,k]  = Σ_q w [ λ g_ai g_bk + μ g_bi g_ak + μ (∇N_a·∇N_b)(F Fᵀ)_ik + δ_ik ∇N_a·S∇N_b ]

with g_ai = (F ∇N_a)_i; the first three terms are the material tangent, the last the geometric one.
The tangent is batched matrix products over (element, quadrature point), in chunks of elements so
the temporaries stay in cache. The residual alone (a Newton iteration's cost) works on whole meshes
with the 3×3 fields stored component-major, (i, J, point): F and P come from one batched product
each with the gradients in the layout ``dN_Jq`` / ``wdN_Jq``, and the 3×3 algebra in between is a few
vector operations over all points (about 4× faster than batched 3×3 matrix products). Element matrices are returned in the layout (e, a, b, i, k); the
matching global row/column dofs are `ElementData.matrix_rows` / `matrix_cols`.

Anisotropic St. Venant–Kirchhoff (`svk_anisotropic_residual_and_tangent`), with a general stiffness
C_IJKL (6×6 Voigt in the beam frame, see `fem.elasticity`):

    S = C : (E − ε_th I),   K_e[a,b,i,k] = Σ_q w Σ_JL ∂_J N_a D_iJkL ∂_L N_b,
    D_iJkL = F_iI C_IJKL F_kK + δ_ik S_JL

(material and geometric tangent in one contraction). The isotropic functions above do not go
through this path; with C built from (λ, μ) both give the same residual and tangent.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from numpy.typing import ArrayLike
from skfem import CellBasis, ElementHexS2, MeshHex

from fem.elasticity import voigt_to_tensor

__all__ = ["QUADRATURE_ORDER", "ElementData", "element_data", "svk_residual", "svk_residual_and_tangent",
           "svk_anisotropic_residual", "svk_anisotropic_residual_and_tangent"]

QUADRATURE_ORDER = 4
"""skfem ``intorder`` giving the 3×3×3 tensor Gauss rule (27 points) on hexahedra."""

_CHUNK = 32  # elements per batch: ~1 MB of element matrices, cache-resident temporaries


@dataclass(frozen=True)
class ElementData:
    """Precomputed reference-configuration data of one mesh (all SI: m, m³, 1/m)."""

    basis: CellBasis
    dN: NDArray[np.float64]  # (n_el, n_qp, 20, 3) shape-function gradients
    weight: NDArray[np.float64]  # (n_el, n_qp) quadrature weights × det J
    scalar_dofs: NDArray[np.int64]  # (n_el, 20) node number of each local node
    dof_locations: NDArray[np.float64]  # (n_nodes, 3) node coordinates
    wdN_T: NDArray[np.float64]  # (n_el, 20, n_qp·3): w ∂_J N_a, columns (q, J)
    dN_T: NDArray[np.float64]  # (n_el, n_qp, 3, 20): ∂_J N_a transposed
    wD_T: NDArray[np.float64]  # (n_el, 400, n_qp): w ∇N_a·∇N_b, rows (a, b)
    dN_Jq: NDArray[np.float64]  # (n_el, 20, 3·n_qp): ∂_J N_a, columns (J, q)
    wdN_Jq: NDArray[np.float64]  # (n_el, 3·n_qp, 20): w ∂_J N_a, rows (J, q)

    @property
    def n_nodes(self) -> int:
        return self.dof_locations.shape[0]

    @property
    def vector_dofs(self) -> NDArray[np.int64]:
        """(n_el, 60) global vector dof 3·node + component, local order (a, i)."""
        return (3 * self.scalar_dofs[:, :, None] + np.arange(3)).reshape(len(self.scalar_dofs), 60)

    @property
    def matrix_rows(self) -> NDArray[np.int64]:
        """(n_el, 3600) global row dof of each element-matrix entry in layout (a, b, i, k)."""
        v = self.vector_dofs.reshape(-1, 20, 3)
        return np.broadcast_to(v[:, :, None, :, None], (len(v), 20, 20, 3, 3)).reshape(len(v), 3600)

    @property
    def matrix_cols(self) -> NDArray[np.int64]:
        """(n_el, 3600) global column dof of each element-matrix entry in layout (a, b, i, k)."""
        v = self.vector_dofs.reshape(-1, 20, 3)
        return np.broadcast_to(v[:, None, :, None, :], (len(v), 20, 20, 3, 3)).reshape(len(v), 3600)


def element_data(mesh: MeshHex) -> ElementData:
    """Shape-function gradients and weights of ElementHexS2 on `mesh` with 3×3×3 Gauss points."""
    basis = CellBasis(mesh, ElementHexS2(), intorder=QUADRATURE_ORDER)
    grads = np.stack([basis.basis[a][0].grad for a in range(basis.Nbfun)])  # (20, 3, n_el, n_qp)
    dN = np.ascontiguousarray(grads.transpose(2, 3, 0, 1))
    w = np.ascontiguousarray(basis.dx)
    n_el, n_qp = w.shape
    wdN = dN * w[..., None, None]
    return ElementData(
        basis=basis, dN=dN, weight=w,
        scalar_dofs=np.ascontiguousarray(basis.element_dofs.T.astype(np.int64)),
        dof_locations=np.ascontiguousarray(basis.doflocs.T),
        wdN_T=np.ascontiguousarray(wdN.transpose(0, 2, 1, 3).reshape(n_el, 20, 3 * n_qp)),
        dN_T=np.ascontiguousarray(dN.transpose(0, 1, 3, 2)),
        wD_T=np.ascontiguousarray((wdN @ dN.transpose(0, 1, 3, 2)).reshape(n_el, n_qp, 400).transpose(0, 2, 1)),
        dN_Jq=np.ascontiguousarray(dN.transpose(0, 2, 3, 1).reshape(n_el, 20, 3 * n_qp)),
        wdN_Jq=np.ascontiguousarray(wdN.transpose(0, 3, 1, 2).reshape(n_el, 3 * n_qp, 20)),
    )


def _deformation_gradient(dN, u_el):
    """F = I + Σ_a u_a ⊗ ∇N_a at every quadrature point, (e, q, i, J); u_el is (e, 20, 3)."""
    F = np.einsum("eai,eqaJ->eqiJ", u_el, dN, optimize=True)
    F[..., 0, 0] += 1.0
    F[..., 1, 1] += 1.0
    F[..., 2, 2] += 1.0
    return F


def _stress(dN, u_el, lam, mu, eps_th):
    """F and the PK2 stress S at every quadrature point of a chunk; u_el is (n, 20, 3)."""
    F = _deformation_gradient(dN, u_el)
    C = F.transpose(0, 1, 3, 2) @ F
    S = mu * C
    diag = lam * (0.5 * (C[..., 0, 0] + C[..., 1, 1] + C[..., 2, 2]) - 1.5 - 3.0 * eps_th) - mu * (1.0 + 2.0 * eps_th)
    S[..., 0, 0] += diag
    S[..., 1, 1] += diag
    S[..., 2, 2] += diag
    return F, S


def _deformation_gradient_fields(data: ElementData, u_el: NDArray[np.float64]) -> NDArray[np.float64]:
    """F = I + Σ_a u_a ⊗ ∇N_a at every point of the mesh, component-major (3, 3, n_el·n_qp)."""
    n_el, n_qp = data.weight.shape
    H = (u_el.transpose(0, 2, 1) @ data.dN_Jq).reshape(n_el, 3, 3, n_qp)  # (e, i, J, q)
    F = np.ascontiguousarray(H.transpose(1, 2, 0, 3)).reshape(3, 3, n_el * n_qp)
    F[0, 0] += 1.0
    F[1, 1] += 1.0
    F[2, 2] += 1.0
    return F


def _nodal_forces(data: ElementData, F: NDArray[np.float64], S: NDArray[np.float64]) -> NDArray[np.float64]:
    """f[e, (a, i)] = Σ_qJ w P_iJ ∂_J N_a with P = F S, both component-major (3, 3, n_el·n_qp)."""
    n_el, n_qp = data.weight.shape
    P = np.einsum("iKn,KJn->iJn", F, S).reshape(3, 3, n_el, n_qp).transpose(2, 0, 1, 3)
    return (P.reshape(n_el, 3, 3 * n_qp) @ data.wdN_Jq).transpose(0, 2, 1).reshape(n_el, 60)


def svk_residual(data: ElementData, u_el: NDArray[np.float64], lam: float, mu: float,
                 eps_th: float = 0.0) -> NDArray[np.float64]:
    """Element internal-force vectors (n_el, 60), local order (a, i), in N."""
    F = _deformation_gradient_fields(data, u_el)
    C = np.einsum("kIn,kJn->IJn", F, F)
    S = mu * C  # S = λ tr(E) I + 2μ E with E = ½(C − I) − ε_th I
    diag = lam * (0.5 * (C[0, 0] + C[1, 1] + C[2, 2]) - 1.5 - 3.0 * eps_th) - mu * (1.0 + 2.0 * eps_th)
    S[0, 0] += diag
    S[1, 1] += diag
    S[2, 2] += diag
    return _nodal_forces(data, F, S)


def svk_residual_and_tangent(data: ElementData, u_el: NDArray[np.float64], lam: float, mu: float,
                             eps_th: float = 0.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Element internal forces (n_el, 60) in N and consistent tangents (n_el, 3600) in N/m.

    Tangent entries are in the layout (a, b, i, k) (see `ElementData.matrix_rows`).
    """
    n_el, n_qp = data.weight.shape
    f = np.empty((n_el, 60))
    K = np.empty((n_el, 20, 20, 3, 3))
    for s in range(0, n_el, _CHUNK):
        e = slice(s, min(s + _CHUNK, n_el))
        n = e.stop - e.start
        dN, w = data.dN[e], data.weight[e]
        F, S = _stress(dN, u_el[e], lam, mu, eps_th)
        P = F @ S
        wdN_T = data.wdN_T[e]
        f[e] = (wdN_T @ P.transpose(0, 1, 3, 2).reshape(n, 3 * n_qp, 3)).reshape(n, 60)
        # μ (∇N_a·∇N_b)(F Fᵀ)_ik, written straight into the (a, b, i, k) layout
        B = mu * (F @ F.transpose(0, 1, 3, 2))
        Ke = K[e]
        np.matmul(data.wD_T[e], B.reshape(n, n_qp, 9), out=Ke.reshape(n, 400, 9))
        # geometric δ_ik ∇N_a·S∇N_b
        A = wdN_T @ (S @ data.dN_T[e]).reshape(n, 3 * n_qp, 20)
        Ke[..., 0, 0] += A
        Ke[..., 1, 1] += A
        Ke[..., 2, 2] += A
        # λ g_ai g_bk + μ g_bi g_ak with g = F ∇N
        G = (dN @ F.transpose(0, 1, 3, 2)).reshape(n, n_qp, 60)
        Kgg = ((G * w[..., None]).transpose(0, 2, 1) @ G).reshape(n, 20, 3, 20, 3)
        Ke += lam * Kgg.transpose(0, 1, 3, 2, 4)
        Ke += mu * Kgg.transpose(0, 1, 3, 4, 2)
    return f, K.reshape(n_el, 3600)


def _anisotropic_stress(dN, u_el, C99, eps_th):
    """F and S = C : (E − ε_th I) at every quadrature point; C99 is C_IJKL as a 9×9 matrix (IJ, KL)."""
    F = _deformation_gradient(dN, u_el)
    E = 0.5 * (F.transpose(0, 1, 3, 2) @ F)
    diag = 0.5 + eps_th
    E[..., 0, 0] -= diag
    E[..., 1, 1] -= diag
    E[..., 2, 2] -= diag
    S = (E.reshape(-1, 9) @ C99).reshape(F.shape)  # C99 is symmetric (major symmetry)
    return F, S


def svk_anisotropic_residual(data: ElementData, u_el: NDArray[np.float64], stiffness_voigt_Pa: ArrayLike,
                             eps_th: float = 0.0) -> NDArray[np.float64]:
    """Element internal-force vectors (n_el, 60), local order (a, i), in N, for a 6×6 Voigt stiffness in Pa."""
    F = _deformation_gradient_fields(data, u_el)
    E = 0.5 * np.einsum("kIn,kJn->IJn", F, F)
    diag = 0.5 + eps_th
    E[0, 0] -= diag
    E[1, 1] -= diag
    E[2, 2] -= diag
    C99 = voigt_to_tensor(stiffness_voigt_Pa).reshape(9, 9)  # symmetric (major symmetry)
    return _nodal_forces(data, F, (C99 @ E.reshape(9, -1)).reshape(E.shape))


def svk_anisotropic_residual_and_tangent(data: ElementData, u_el: NDArray[np.float64], stiffness_voigt_Pa: ArrayLike,
                                         eps_th: float = 0.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Element internal forces (n_el, 60) in N and consistent tangents (n_el, 3600) in N/m, for a 6×6 Voigt
    stiffness in Pa (beam frame, order xx, yy, zz, yz, xz, xy). Tangent layout (a, b, i, k) as in
    `svk_residual_and_tangent`."""
    n_el, n_qp = data.weight.shape
    C4 = voigt_to_tensor(stiffness_voigt_Pa)
    C99, C3 = C4.reshape(9, 9), C4.reshape(3, 27)
    f = np.empty((n_el, 60))
    K = np.empty((n_el, 20, 20, 3, 3))
    for s in range(0, n_el, _CHUNK):
        e = slice(s, min(s + _CHUNK, n_el))
        n = e.stop - e.start
        dN = data.dN[e]
        F, S = _anisotropic_stress(dN, u_el[e], C99, eps_th)
        wdN_T = data.wdN_T[e]
        f[e] = (wdN_T @ (F @ S).transpose(0, 1, 3, 2).reshape(n, 3 * n_qp, 3)).reshape(n, 60)
        # Σ_I F_iI C_IJKL, then Σ_K (...) F_kK: C_IJKL = C_IJLK lets the last index contract with F,
        # giving D_iJkL in the layout (i, J, L, k)
        FC = (F.reshape(-1, 3) @ C3).reshape(n, n_qp, 27, 3)
        D = (FC @ F.transpose(0, 1, 3, 2)).reshape(n, n_qp, 3, 3, 3, 3).transpose(0, 1, 3, 4, 2, 5)
        D = np.ascontiguousarray(D).reshape(n, n_qp, 3, 3, 9)  # (J, L, (i, k))
        D[..., 0] += S  # geometric δ_ik S_JL
        D[..., 4] += S
        D[..., 8] += S
        Z = dN[:, :, None] @ D  # (e, q, J, b, (i, k)) = Σ_L ∂_L N_b D_iJkL
        np.matmul(wdN_T, Z.reshape(n, 3 * n_qp, 180), out=K[e].reshape(n, 20, 180))
    return f, K.reshape(n_el, 3600)
