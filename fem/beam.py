"""One fixed-guided 3-D beam under displacement control (Total-Lagrangian SVK, ElementHexS2).

Boundary conditions
-------------------
* root face x = 0: clamped (all displacement components zero);
* guided face x = L: rigid in translation. All its nodes share one lateral displacement (y) and one
  axial displacement (x); z is held (the frame moves in-plane). The lateral master is driven by the
  prescribed displacement, either directly or through a series spring ``k_s``; the axial master is
  ``"free"`` (floats), ``"fixed"``, or tied to ground by an axial spring ``k_a``.

The reaction force is the lateral internal force at the prescribed dof: the summed y-reactions of the
loaded face, or k_s (x − u_face) with a series spring (the spring is an extra DOF of the FE system).
"""

from __future__ import annotations

import contextlib
import logging
import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fem.assembly import Factorisation, ReducedAssembler, Spring
from fem.errors import ConvergenceError, FemInputError
from fem.geometry import TrapezoidSection
from fem.kernel import (ElementData, element_data, svk_anisotropic_residual, svk_anisotropic_residual_and_tangent,
                        svk_residual, svk_residual_and_tangent)
from fem.material import AnisotropicMaterial, CubicMaterial, Material
from fem.mesh import MeshDivisions, beam_mesh

__all__ = ["BeamSupport", "BeamModel", "BeamPathResult", "NewtonSettings"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class BeamSupport:
    """Guided-end conditions of a fixed-guided beam.

    Parameters
    ----------
    axial : {"free", "fixed", "spring"}
        Axial (x) condition of the rigid guided face.
    axial_spring_N_per_m : float
        Axial support stiffness k_a to ground when ``axial == "spring"``, N/m.
    series_spring_N_per_m : float or None
        Lateral spring k_s between the prescribed displacement and the guided face, N/m; None = rigid.
    """

    axial: str = "free"
    axial_spring_N_per_m: float = math.inf
    series_spring_N_per_m: float | None = None

    def __post_init__(self) -> None:
        if self.axial not in ("free", "fixed", "spring"):
            raise FemInputError(f"BeamSupport.axial must be one of ['fixed', 'free', 'spring']. Got {self.axial!r} instead.")
        if self.axial == "spring" and not (0 < self.axial_spring_N_per_m < math.inf):
            raise FemInputError(f"axial_spring_N_per_m must be finite and > 0 for axial='spring'. "
                                f"Got {self.axial_spring_N_per_m!r} instead.")
        if self.series_spring_N_per_m is not None and not (0 < self.series_spring_N_per_m < math.inf):
            raise FemInputError(f"series_spring_N_per_m must be None or finite and > 0. "
                                f"Got {self.series_spring_N_per_m!r} instead.")


@dataclass(frozen=True)
class NewtonSettings:
    """Newton–Raphson controls.

    ``rtol``: converged when ‖r_free‖₂ ≤ rtol · ‖f_e‖₂ + ``atol_N``, with ‖f_e‖₂ the norm of all element
    internal-force vectors (so support reactions set the scale).
    A step whose Newton loop needs more than ``max_iterations`` is halved, at most ``max_step_cuts``
    times in a row, before `ConvergenceError` is raised.

    ``method``:

    * ``"modified"`` (default): the predictor extrapolates the last converged states along the load
      path (a polynomial through up to `_PREDICTOR_POINTS` of them, with the mirror images y → −y of
      the first ones at −x when the path starts at 0); the iterations reuse the last factorised
      tangent, across steps too, with good Broyden updates of its inverse. A new tangent is assembled
      and factorised only when an iteration shrinks the residual by less than ``refactor_ratio``
      (twice in a row within `_NEAR_TOLERANCE` times the tolerance), or at once when the predicted
      residual is far above the tolerance (the first steps). An iteration costs one residual and one
      back-substitution, about a fifteenth of a tangent and its factorisation (docs/theory/fem.rst).
    * ``"full"``: the increment through the last tangent as predictor and a new tangent at every
      iteration (the reference the modified method is measured against in
      ``benchmarks/bench_fem_flexure.py``).

    Both stop at the same tolerance; their K and Γ agree to about 1e-9 relative (measured there).
    """

    rtol: float = 1e-9
    atol_N: float = 1e-13
    max_iterations: int = 12
    max_step_cuts: int = 8
    method: str = "modified"
    refactor_ratio: float = 0.9

    def __post_init__(self) -> None:
        if self.method not in ("modified", "full"):
            raise FemInputError(f"NewtonSettings.method must be 'modified' or 'full'. Got {self.method!r} instead.")
        if not 0.0 < self.refactor_ratio < 1.0:
            raise FemInputError(f"NewtonSettings.refactor_ratio must lie in (0, 1). Got {self.refactor_ratio!r} instead.")


@dataclass(frozen=True)
class BeamPathResult:
    """Force–displacement path of one beam (SI units). A path is returned only when every step converged
    (otherwise :class:`~fem.errors.ConvergenceError` is raised), so ``success`` is True; ``message`` gives
    the steps, Newton iterations and step cuts. ``newton_iterations``: residual evaluations after the
    predictor, per step; ``tangent_factorisations``: tangents assembled and factorised on the path."""

    displacement_m: NDArray[np.float64]
    force_N: NDArray[np.float64]
    newton_iterations: list[int]
    residual_norm_N: list[float]
    step_cuts: int
    face_axial_displacement_m: NDArray[np.float64]
    face_lateral_displacement_m: NDArray[np.float64]
    n_dofs: int
    success: bool
    message: str
    final_state: NDArray[np.float64] = field(repr=False)
    tangent_factorisations: int = 0


def _single_threaded_blas():
    """The kernel's many small matrix products run ~2x slower with a multi-threaded BLAS on a shared
    2-core machine; limit BLAS to one thread while solving (threadpoolctl, when installed)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - optional
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


@dataclass(frozen=True)
class _Topology:
    face_nodes: NDArray[np.int64]
    axial_master: int | None
    lateral_master: int
    reduced_index: NDArray[np.int64]
    n_reduced: int
    assembler: ReducedAssembler
    mirror_index: NDArray[np.int64]
    mirror_sign: NDArray[np.float64]


_TOPOLOGIES: dict[tuple, _Topology] = {}

_PREDICTOR_POINTS = 7
"""Converged states the modified method's predictor extrapolates (a polynomial of one degree less; 5 to 8
points measured within 5 % of each other in benchmarks/bench_fem_flexure.py's cost)."""

_FRESH_TANGENT_RESIDUAL = 1e6
"""A predicted state whose residual exceeds this many times the tolerance (the first steps of a path,
where the extrapolation has too few points) gets a new tangent at once, before any iteration."""

_NEAR_TOLERANCE = 10.0
"""An iteration that does not shrink the residual enough while it is within this many times the tolerance
keeps the factorised tangent for one more Broyden iteration (there, one more cheap iteration usually
converges; a second such iteration in a row renews the tangent)."""

_MAX_BROYDEN_UPDATES = 40
"""Broyden updates kept on one factorised tangent before it is renewed (each costs two dot products per
iteration)."""


def _lateral_mirror(data: ElementData, index: NDArray[np.int64], n_reduced: int,
                    length_m: float) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """The reduced state of the mirror image y → −y: q_mirror = sign · q[mirror_index].

    The section and its mesh are symmetric in y at every θ (y = η w(z) with η in [−½, ½]), so a node
    at (x, y, z) has a partner at (x, −y, z); its displacement (u_x, u_y, u_z) maps to (u_x, −u_y, u_z),
    and the lateral masters and the prescribed displacement change sign. The state at −x is the
    mirror of the state at +x for an isotropic beam (and for a crystal whose beam-frame stiffness has
    that mirror); the modified Newton method uses it only in its predictor.
    """
    xyz = data.dof_locations
    key = np.round(xyz / length_m, 9)
    mirrored = key * np.array([1.0, -1.0, 1.0]) + 0.0  # + 0.0: -0.0 -> 0.0
    node_at = {tuple(row): i for i, row in enumerate(key)}
    partner = np.array([node_at[tuple(row)] for row in mirrored], dtype=np.int64)
    mirror_index = np.arange(n_reduced)
    mirror_sign = np.ones(n_reduced)
    dofs = 3 * np.arange(len(xyz))[:, None] + np.arange(3)
    source = index[3 * partner[:, None] + np.arange(3)]
    target = index[dofs]
    free = target >= 0
    mirror_index[target[free]] = source[free]
    mirror_sign[target[free]] = np.broadcast_to(np.array([1.0, -1.0, 1.0]), target.shape)[free]
    mirror_sign[n_reduced - 1] = -1.0  # the prescribed lateral displacement
    return mirror_index, mirror_sign


def _topology(length_m: float, divisions: MeshDivisions, axial: str, series: bool, data: ElementData) -> _Topology:
    """Reduced-dof numbering and sparse structure; they depend on the mesh topology only, not on θ
    (θ moves nodes in y), so they are built once per (length, divisions, support kind)."""
    key = (length_m, divisions, axial, series)
    if key in _TOPOLOGIES:
        return _TOPOLOGIES[key]
    x = data.dof_locations[:, 0]
    tol = 1e-9 * length_m
    root = np.flatnonzero(np.abs(x) < tol)
    face = np.flatnonzero(np.abs(x - length_m) < tol)
    index = np.full(3 * data.n_nodes, -2, dtype=np.int64)  # -2: interior, numbered below
    index[3 * root[:, None] + np.arange(3)] = -1  # clamped root
    index[3 * face + 2] = -1  # guided face moves in-plane only
    index[3 * face] = -3  # masters, numbered after the interior
    index[3 * face + 1] = -3
    interior = np.flatnonzero(index == -2)
    index[interior] = np.arange(len(interior))
    n = len(interior)
    springs: list[Spring] = []
    if axial == "fixed":
        index[3 * face] = -1
        axial_master = None
    else:
        axial_master = n
        index[3 * face] = n
        n += 1
        if axial == "spring":
            springs.append(Spring(axial_master, -1, 1.0))
    lateral_master = n
    index[3 * face + 1] = n
    n += 1
    if series:  # the series spring's far end is the prescribed dof
        springs.append(Spring(lateral_master, n, 1.0))
        n += 1
    # Free dofs ordered along the beam axis, and within a cross-section layer by depth z, then width y
    # (the masters and the spring dof last, at x = L): a banded tangent whose half-bandwidth is about one
    # element layer plus one element's share of the next (188 instead of 236 by x alone on the default
    # mesh; the factorisation's cost goes as its square). Rounded keys keep each layer together, and the
    # order is the same at every θ (θ scales y at each z).
    sort_key = np.full((3, n - 1), np.inf)
    free = (index >= 0) & (index < n - 1)
    for row, coordinate in enumerate((0, 2, 1)):
        sort_key[row, index[free]] = np.repeat(np.round(data.dof_locations[:, coordinate] / length_m, 9), 3)[free]
    sort_key[:, len(interior):] = np.inf  # the masters and the spring dof
    assembler = ReducedAssembler(data.vector_dofs, data.matrix_rows, data.matrix_cols, index, n, springs,
                                 band_order=np.lexsort(sort_key[::-1]))
    mirror_index, mirror_sign = _lateral_mirror(data, index, n, length_m)
    topology = _Topology(face, axial_master, lateral_master, index, n, assembler, mirror_index, mirror_sign)
    if len(_TOPOLOGIES) > 16:
        _TOPOLOGIES.clear()
    _TOPOLOGIES[key] = topology
    return topology


class BeamModel:
    """Precomputed FE model of one straight fixed-guided beam.

    Parameters
    ----------
    length_m : float
        Beam length, m.
    section : TrapezoidSection
        Cross-section (θ and dimensions).
    divisions : MeshDivisions
        Hexahedra along length, width, depth.
    support : BeamSupport
        Guided-end conditions.
    """

    def __init__(self, length_m: float, section: TrapezoidSection, divisions: MeshDivisions, support: BeamSupport):
        self.length_m = float(length_m)
        self.section = section
        self.divisions = divisions
        self.support = support
        self.mesh = beam_mesh(length_m, section, divisions)
        self.data: ElementData = element_data(self.mesh)
        topology = _topology(self.length_m, divisions, support.axial, support.series_spring_N_per_m is not None,
                             self.data)
        self.face_nodes = topology.face_nodes
        self.axial_master = topology.axial_master
        self.lateral_master = topology.lateral_master
        self.reduced_index = topology.reduced_index
        self.n_reduced = topology.n_reduced
        self._mirror = (topology.mirror_index, topology.mirror_sign)
        springs: list[Spring] = []
        if support.axial == "spring":
            assert self.axial_master is not None          # a non-fixed axial support has an axial master dof
            springs.append(Spring(self.axial_master, -1, support.axial_spring_N_per_m))
        if support.series_spring_N_per_m is not None:
            springs.append(Spring(self.lateral_master, self.n_reduced - 1, support.series_spring_N_per_m))
        self.assembler = topology.assembler.with_springs(springs)

    @property
    def n_dofs(self) -> int:
        """Number of unknowns of the FE system (free dofs incl. masters)."""
        return self.n_reduced - 1

    def _kernels(self, material: Material | AnisotropicMaterial | CubicMaterial
                 ) -> tuple[Callable[..., Any], Callable[..., Any]]:
        """(residual, residual_and_tangent) of the element kernel for `material`, as functions of u_el."""
        data = self.data
        if isinstance(material, Material):
            lam, mu = material.lame_Pa
            eps = material.thermal_strain
            return (lambda u_el: svk_residual(data, u_el, lam, mu, eps),
                    lambda u_el: svk_residual_and_tangent(data, u_el, lam, mu, eps))
        if isinstance(material, (AnisotropicMaterial, CubicMaterial)):
            C = material.stiffness_voigt_Pa
            eps = material.thermal_strain
            return (lambda u_el: svk_anisotropic_residual(data, u_el, C, eps),
                    lambda u_el: svk_anisotropic_residual_and_tangent(data, u_el, C, eps))
        raise FemInputError(f"material must be a fem.Material, fem.AnisotropicMaterial or fem.CubicMaterial. "
                            f"Got {type(material).__name__} instead.")

    def displacement_field(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Nodal displacements (n_nodes, 3) in m from the reduced state `q`."""
        return np.append(q, 0.0)[np.where(self.reduced_index >= 0, self.reduced_index, self.n_reduced)].reshape(-1, 3)

    def _assembler_for(self, support_scale: float) -> ReducedAssembler:
        if support_scale == 1.0:
            return self.assembler
        return self.assembler.with_springs([Spring(s.i, s.j, s.stiffness_N_per_m * support_scale)
                                            for s in self.assembler.springs])

    def solve_path(self, displacement_m: ArrayLike, material: Material | AnisotropicMaterial | CubicMaterial, *,
                   support_scale: float = 1.0, newton: NewtonSettings = NewtonSettings()) -> BeamPathResult:
        """Impose the lateral displacements `displacement_m` (m, increasing from 0) and record the reaction.

        `material` is isotropic (`Material`, the Lamé kernel) or anisotropic (`AnisotropicMaterial`,
        `CubicMaterial`: the general-stiffness kernel, stiffness in this beam's frame).

        Each step: a predictor, then Newton iterations (``newton.method``: Broyden-updated reuse of
        factorised tangents, or a new tangent every iteration; see `NewtonSettings`). A failing step
        is halved up to ``newton.max_step_cuts`` times.

        Raises
        ------
        ConvergenceError
            If a step does not converge after the allowed cuts.
        """
        with _single_threaded_blas():
            return self._solve_path(displacement_m, material, support_scale, newton)

    def _solve_path(self, displacement_m: ArrayLike, material: Material | AnisotropicMaterial | CubicMaterial,
                    support_scale: float, newton: NewtonSettings) -> BeamPathResult:
        targets = np.asarray(displacement_m, dtype=float)
        element_residual, element_residual_and_tangent = self._kernels(material)
        asm = self._assembler_for(support_scale)
        p = asm.prescribed
        modified = newton.method == "modified"
        factorisations = 0
        lu: Factorisation   # the last factorised tangent and its coupling column, set before the first step
        k_fp: NDArray[np.float64]

        def residual(q):
            """Reduced internal forces at q and the convergence scale ‖f_e‖₂ (N)."""
            f_el = element_residual(asm.element_values(q).reshape(-1, 20, 3))
            return asm.vector(f_el, q), float(np.linalg.norm(f_el))

        def factorised_tangent(q):
            nonlocal factorisations
            factorisations += 1
            updates.clear()
            _, K_el = element_residual_and_tangent(asm.element_values(q).reshape(-1, 20, 3))
            return asm.factorise(K_el)

        def converged(r, scale):
            res = float(np.linalg.norm(r[:p]))
            return res, res <= newton.rtol * scale + newton.atol_N

        def inverse(v):
            """The current inverse-tangent approximation applied to v: Broyden's updates of lu⁻¹."""
            z = lu.solve(v)
            for u, s in updates:
                z += u * (s @ z)
            return z

        def newton_loop(q, r, scale, res):
            """Newton on the free dofs at fixed q[p] from a predicted q -> (q, r, scale, iterations, residual)
            or None. Full: a new tangent every iteration. Modified: the good Broyden update H ← (I + u sᵀ) H
            of the last factorised tangent's inverse (one back-substitution per iteration; the updates are
            kept across steps), and a new tangent when an iteration shrinks the residual by less than
            `refactor_ratio` (twice in a row within `_NEAR_TOLERANCE` of the tolerance) or
            `_MAX_BROYDEN_UPDATES` updates are stored."""
            nonlocal lu, k_fp
            if not modified or res > _FRESH_TANGENT_RESIDUAL * (newton.rtol * scale + newton.atol_N):
                lu, k_fp = factorised_tangent(q)
            dq = -inverse(r[:p])
            stalled = False
            for it in range(1, newton.max_iterations + 1):
                if not np.all(np.isfinite(dq)):
                    return None
                q = q.copy()
                q[:p] += dq
                r, scale = residual(q)
                previous, (res, ok) = res, converged(r, scale)
                if not np.isfinite(res):
                    return None
                if ok:
                    return q, r, scale, it, res
                tolerance = newton.rtol * scale + newton.atol_N
                stalled, stalled_before = res > newton.refactor_ratio * previous, stalled
                if (not modified or len(updates) >= _MAX_BROYDEN_UPDATES
                        or (stalled and (stalled_before or res > _NEAR_TOLERANCE * tolerance))):
                    lu, k_fp = factorised_tangent(q)
                    dq = -lu.solve(r[:p])
                    stalled = False
                else:
                    a = -inverse(r[:p])
                    u = a / (dq @ dq - dq @ a)
                    updates.append((u, dq))
                    dq = a + u * (dq @ a)
            return None

        def predictor(trial, current, q):
            """Predicted state at the prescribed displacement `trial`, from the converged state at `current`:
            full, the increment applied through the last factorised tangent; modified, a polynomial through
            the last converged states, with the mirror images of the first ones at −x when the path starts
            at x = 0 (the tangent predictor while fewer than three points exist)."""
            points = history[-_PREDICTOR_POINTS:]
            if modified and len(points) < _PREDICTOR_POINTS and history and history[0][0] == 0.0:
                index, sign = self._mirror
                points = [(-x, sign * qi[index]) for x, qi in history[1:_PREDICTOR_POINTS - len(points) + 1]] + points
            if modified and len(points) >= 3:
                xs = [x for x, _ in points]
                weights = [math.prod((trial - xj) / (xi - xj) for xj in xs if xj != xi) for xi in xs]
                qt = sum((w * qi for w, (_, qi) in zip(weights, points)), np.zeros_like(q))
            else:
                qt = q.copy()
                qt[:p] -= lu.solve(k_fp * (trial - current))
            qt[p] = trial
            return qt

        updates: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []  # Broyden's (u, s), oldest first
        q = np.zeros(self.n_reduced)
        r, scale = residual(q)
        lu, k_fp = factorised_tangent(q)
        history: list[tuple[float, NDArray[np.float64]]] = []  # converged (prescribed x, state), modified method
        forces, iterations, residuals, axial, lateral = [], [], [], [], []
        cuts_total = 0
        current = 0.0
        for step, target in enumerate(targets, 1):
            step_its = 0
            step_res, done = converged(r, scale)
            cuts = 0
            # A target equal to the current state is still equilibrated (thermal strain loads x = 0).
            while not (target == current and done):
                trial = current + (target - current) / 2**cuts
                qt = predictor(trial, current, q)
                converged_tangent = lu, k_fp
                rt, st = residual(qt)
                res, ok = converged(rt, st)
                result = (qt, rt, st, 0, res) if ok else newton_loop(qt, rt, st, res)
                if result is None:
                    cuts += 1
                    cuts_total += 1
                    if cuts > newton.max_step_cuts:
                        raise ConvergenceError(
                            f"Newton did not converge at lateral displacement {trial * 1e6:.4g} um (target "
                            f"{target * 1e6:.4g} um) after {newton.max_step_cuts} step cuts (max "
                            f"{newton.max_iterations} iterations per step, rtol={newton.rtol:g}); "
                            "use smaller displacement steps or check the supports.")
                    logger.info("step to %.4g um failed; cutting the increment to %.4g um", trial * 1e6,
                                (trial - current) / 2 * 1e6)
                    # modified: a new tangent at the last converged state; full: the one it was reached with
                    lu, k_fp = factorised_tangent(q) if modified else converged_tangent
                    continue
                q, r, scale, its, step_res = result
                step_its += its
                current = trial
                done = True
                cuts = max(cuts - 1, 0)
                if modified:
                    history.append((current, q))
            if modified and not history:
                history.append((current, q))
            forces.append(r[p])
            iterations.append(step_its)
            residuals.append(step_res)
            axial.append(q[self.axial_master] if self.axial_master is not None else 0.0)
            lateral.append(q[self.lateral_master])
            logger.info("%.0f um beam, step %d/%d: x = %.3g um, F = %.6g N, %d Newton iterations",
                        self.length_m * 1e6, step, len(targets), target * 1e6, r[p], step_its)
        return BeamPathResult(displacement_m=targets, force_N=np.asarray(forces), newton_iterations=iterations,
                              residual_norm_N=residuals, step_cuts=cuts_total,
                              face_axial_displacement_m=np.asarray(axial),
                              face_lateral_displacement_m=np.asarray(lateral), n_dofs=self.n_dofs,
                              success=True, message=f"{len(targets)} steps converged in {sum(iterations)} Newton "
                              f"iterations, {cuts_total} step cuts", final_state=q,
                              tangent_factorisations=factorisations)
