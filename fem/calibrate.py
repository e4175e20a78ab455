"""Fit the two support springs (k_s, k_a) to the paper's K and Γ at θ = 0, T = 300 K only."""

from __future__ import annotations

import logging
import math
from datetime import datetime, timezone

import numpy as np

from fem.beam import BeamModel, BeamSupport
from fem.calibration import CALIBRATION_SCHEMA, Calibration
from fem.errors import CalibrationError
from fem.fit import fit_cubic_stiffness
from fem.geometry import PAPER_LAYOUT, FlexureLayout
from fem.material import DEFAULT_POISSON_RATIO, T0_K, Material
from fem.mesh import MeshDivisions, mesh_divisions
from fem.reference import PUBLISHED_FORCE_20UM_N, published_Gamma_N_per_m3, published_K_N_per_m
from fem.flexure import PAPER_DISPLACEMENTS_M

__all__ = ["calibrate_supports"]

logger = logging.getLogger(__name__)


def calibrate_supports(*, mesh: str | MeshDivisions = "default", poisson_ratio: float = DEFAULT_POISSON_RATIO,
                       layout: FlexureLayout = PAPER_LAYOUT, initial_N_per_m: tuple[float, float] = (560.0, 3.2e5),
                       rtol: float = 1e-6, max_iterations: int = 12) -> Calibration:
    """Solve 4 K_e(k_s) + 4 K_i(k_a) = K*, 4 Γ_e(k_s) + 4 Γ_i(k_a) = Γ* at θ = 0, 300 K.

    K* = 340.71 N/m and Γ* = 8.7128e10 N/m³ are the paper's eq. (16) at that point. Newton on
    (ln k_s, ln k_a) with a forward-difference Jacobian; the external and internal paths are separate
    FE models, so each Jacobian costs one extra solve of each. Returns a `Calibration` whose document
    records inputs, method, iterations and residuals.

    Raises
    ------
    CalibrationError
        If the iteration does not reach `rtol` in `max_iterations`.
    """
    div = mesh_divisions(mesh)
    section = layout.section(0.0)
    x = PAPER_DISPLACEMENTS_M
    material = Material.silicon(T0_K, poisson_ratio=poisson_ratio)
    target = np.array([float(published_K_N_per_m(0.0, T0_K)), float(published_Gamma_N_per_m3(0.0, T0_K))])

    def external(k_s):
        m = BeamModel(layout.external_length_m, section, div, BeamSupport("free", series_spring_N_per_m=k_s))
        return m.solve_path(x, material).force_N

    def internal(k_a):
        m = BeamModel(layout.internal_length_m, section, div, BeamSupport("spring", axial_spring_N_per_m=k_a))
        return m.solve_path(x, material).force_N

    def system(f_ext, f_int):
        F = layout.external_beams * f_ext + layout.internal_segments * f_int
        K, G, _ = fit_cubic_stiffness(x, F)
        return np.array([K, G]), F

    logp = np.log(np.asarray(initial_N_per_m, dtype=float))
    history = []
    h = 1e-3
    for it in range(1, max_iterations + 1):
        fe, fi = external(math.exp(logp[0])), internal(math.exp(logp[1]))
        y, F = system(fe, fi)
        rel = y / target - 1.0
        history.append({"series_spring_N_per_m": math.exp(logp[0]), "axial_spring_N_per_m": math.exp(logp[1]),
                        "K_N_per_m": y[0], "Gamma_N_per_m3": y[1]})
        logger.info("calibration iteration %d: k_s=%.6g N/m k_a=%.6g N/m -> K=%.6g N/m, Gamma=%.6g N/m^3",
                    it, math.exp(logp[0]), math.exp(logp[1]), y[0], y[1])
        if np.max(np.abs(rel)) < rtol:
            break
        ye, _ = system(external(math.exp(logp[0] + h)), fi)
        yi, _ = system(fe, internal(math.exp(logp[1] + h)))
        J = np.column_stack([(ye - y) / h, (yi - y) / h]) / target[:, None]
        logp = logp - np.linalg.solve(J, rel)
    else:
        raise CalibrationError(f"Support calibration did not reach rtol={rtol:g} in {max_iterations} iterations "
                               f"(last relative errors K {rel[0]:.2e}, Gamma {rel[1]:.2e}).")
    k_s, k_a = (float(v) for v in np.exp(logp))
    F20 = float(F[np.argmin(np.abs(x - 20e-6))])
    doc = {
        "schema": CALIBRATION_SCHEMA, "schema_version": 1,
        "series_spring_N_per_m": k_s, "axial_spring_N_per_m": k_a, "series_spring_theta_scaling": "bending",
        "description": ("k_s: lateral spring in series with each of the 4 external 800 um beams; k_a: axial "
                        "support of the guided end of each of the 4 internal 1660 um segments. Values at "
                        "E0 = 170 GPa and theta = 0; both scale with E(T)/E0; k_s scales with the section's "
                        "integral of w(z)^3 dz (series_spring_theta_scaling 'bending'), k_a is independent of theta."),
        "created_utc": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "inputs": {"theta_deg": 0.0, "temperature_K": T0_K, "mesh": div.to_dict(), "poisson_ratio": poisson_ratio,
                   "E0_Pa": material.E_Pa, "layout": layout.to_dict(), "displacement_m": x.tolist(),
                   "element": "ElementHexS2", "quadrature": "3x3x3 Gauss"},
        "method": ("Newton on (ln k_s, ln k_a) with forward-difference Jacobian (step 1e-3) until both relative "
                   f"errors < {rtol:g}; fit F = K x + Gamma x^3 by least squares through the origin on the "
                   "16 points 0..30 um."),
        "targets": {"K_N_per_m": target[0], "Gamma_N_per_m3": target[1],
                    "source": "Zhang et al. 2022 eq. (16) at theta = 0, T = 300 K (signs restored)"},
        "achieved": {"K_N_per_m": y[0], "Gamma_N_per_m3": y[1], "force_20um_N": F20,
                     "force_N": F.tolist()},
        "residuals": {"K_relative": float(rel[0]), "Gamma_relative": float(rel[1]),
                      "force_20um_relative_to_paper_7.5151mN": F20 / PUBLISHED_FORCE_20UM_N - 1.0},
        "iterations": history,
    }
    return Calibration(k_s, k_a, document=doc)
