"""Force–displacement response of the whole x-suspension: F = 4 F_ext(x) + 4 F_seg(x) (paper eq. 8).

* external path (×4): fixed-guided 800 µm beam, guided end axially free, in series with the lateral
  spring k_s (by default scaled with ∫w³dz(θ): the extra compliance is in-plane bending of silicon
  etched with the same sidewalls; see `Calibration.series_spring_theta_scaling`). The spring is an extra DOF of the FE system: the prescribed dof is the system
  displacement x, the beam end moves by x − F/k_s (solved consistently by Newton);
* internal path (×4 segments = 2 clamped–clamped units): fixed-guided 1660 µm segment whose guided
  end is prescribed laterally and tied axially to ground by the axial support k_a.

The springs are silicon: they are multiplied by E(T)/E0, so without thermal strain
F(x; θ, T) = E(T)/E0 · F(x; θ, 300 K) holds exactly.
"""

from __future__ import annotations

import functools
import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fem.beam import BeamModel, BeamPathResult, BeamSupport, NewtonSettings
from fem.calibration import Calibration, default_calibration
from fem.errors import FemInputError
from fem.fit import fit_cubic_stiffness
from fem.geometry import PAPER_LAYOUT, FlexureLayout, TrapezoidSection
from fem.material import DEFAULT_POISSON_RATIO, E0_PA, Material, check_temperature
from fem.mesh import MeshDivisions, mesh_divisions

__all__ = ["PAPER_DISPLACEMENTS_M", "FlexureResult", "solve_flexure_system", "solve_flexure_units", "flexure_models"]

logger = logging.getLogger(__name__)

PAPER_DISPLACEMENTS_M = np.arange(16) * 2e-6
"""0, 2, ..., 30 µm: the paper's 16 displacement points (Sec. 2.3), m."""


@dataclass(frozen=True)
class FlexureResult:
    """Force–displacement curve of the flexure system at one (θ, T) and its cubic fit (SI units).

    ``force_N`` is the total restoring force 4 F_ext + 4 F_seg; ``external_force_N`` and
    ``internal_force_N`` are per beam / per segment. ``newton_iterations`` per displacement step is the
    larger of the two unit solves (0 at x = 0). ``success`` is True for every returned result: a solve
    that cannot converge raises `fem.ConvergenceError` instead of returning a wrong number.
    ``calibration_matches_model`` is True when the calibration's recorded inputs (mesh, Poisson ratio,
    also in ``calibration``) are the solve's, False when they differ (logged as a warning: K and Γ then do
    not reproduce the calibration targets), None when the calibration records no inputs.
    """

    theta_deg: float
    temperature_K: float
    displacement_m: NDArray[np.float64]
    force_N: NDArray[np.float64]
    K_N_per_m: float
    Gamma_N_per_m3: float
    fit_rms_residual_N: float
    newton_iterations: list[int]
    success: bool
    message: str
    external_force_N: NDArray[np.float64] = field(repr=False)
    internal_force_N: NDArray[np.float64] = field(repr=False)
    external_newton_iterations: list[int] = field(repr=False)
    internal_newton_iterations: list[int] = field(repr=False)
    residual_norm_N: list[float] = field(repr=False)
    step_cuts: int = 0
    youngs_modulus_Pa: float = E0_PA
    poisson_ratio: float = DEFAULT_POISSON_RATIO
    thermal_strain: bool = False
    mesh: dict = field(default_factory=dict)
    n_dofs: dict = field(default_factory=dict)
    calibration: dict = field(default_factory=dict)
    calibration_matches_model: bool | None = None
    wall_s: float = 0.0

    def to_dict(self) -> dict:
        """JSON-able dict (arrays as lists)."""
        out = {}
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            out[name] = v.tolist() if isinstance(v, np.ndarray) else v
        return out


@functools.lru_cache(maxsize=2)  # ~130 MB per (θ, mesh) pair of default-mesh models
def _models(theta_deg: float, divisions: MeshDivisions, layout: FlexureLayout, k_s: float, k_a: float):
    section = layout.section(theta_deg)
    external = BeamModel(layout.external_length_m, section, divisions,
                         BeamSupport("free", series_spring_N_per_m=k_s))
    internal = BeamModel(layout.internal_length_m, section, divisions, BeamSupport("spring", axial_spring_N_per_m=k_a))
    return external, internal


def flexure_models(theta_deg: float, *, mesh: str | MeshDivisions = "default",
                   calibration: Calibration | None = None,
                   layout: FlexureLayout = PAPER_LAYOUT) -> tuple[BeamModel, BeamModel]:
    """The (external, internal) unit models at `theta_deg` (cached; springs at E0)."""
    TrapezoidSection(theta_deg, layout.width_top_m, layout.height_m)  # validates θ
    cal = calibration if calibration is not None else default_calibration()
    return _models(float(theta_deg), mesh_divisions(mesh), layout, cal.series_spring_at(theta_deg, layout),
                   cal.axial_spring_N_per_m)


def _calibration_inputs_match(cal: Calibration, divisions: MeshDivisions,
                              poisson_ratio: float) -> tuple[dict | None, float | None, bool | None]:
    """(the calibration's recorded mesh, its Poisson ratio, whether both equal the solve's; None if unrecorded)."""
    inputs = cal.document.get("inputs") if isinstance(cal.document, dict) else None
    inputs = inputs if isinstance(inputs, dict) else {}
    cal_mesh, cal_nu = inputs.get("mesh"), inputs.get("poisson_ratio")
    if cal_mesh is None or cal_nu is None:
        return cal_mesh, cal_nu, None
    try:
        same_nu = float(cal_nu) == poisson_ratio
    except (TypeError, ValueError):
        same_nu = False
    return cal_mesh, cal_nu, bool(cal_mesh == divisions.to_dict() and same_nu)


def _check_displacements(displacement_m: ArrayLike) -> NDArray[np.float64]:
    try:
        x = np.asarray(displacement_m, dtype=float)
    except (TypeError, ValueError):
        raise FemInputError(f"displacement_m must be an array of metres. Got {displacement_m!r} instead.") from None
    if x.ndim != 1 or len(x) < 3 or not np.all(np.isfinite(x)) or x[0] < 0 or np.any(np.diff(x) <= 0):
        raise FemInputError("displacement_m must be a 1-D array of >= 3 finite, strictly increasing values >= 0 m "
                            f"(the paper uses 0..30e-6 in 2e-6 steps). Got {np.array2string(np.asarray(displacement_m))}.")
    if x[-1] > 100e-6:
        raise FemInputError(f"displacement_m must stay <= 1e-4 m (the model is meant for the 30 um stroke). "
                            f"Got max {x[-1]!r}.")
    return x


def solve_flexure_system(theta_deg: float, temperature_K: float, *, mesh: str | MeshDivisions = "default",
                         thermal_strain: bool = False, poisson_ratio: float = DEFAULT_POISSON_RATIO,
                         calibration: Calibration | None = None,
                         displacement_m: ArrayLike = PAPER_DISPLACEMENTS_M,
                         newton: NewtonSettings = NewtonSettings(),
                         layout: FlexureLayout = PAPER_LAYOUT) -> FlexureResult:
    """Solve the x-suspension at (θ, T) under displacement control and fit F = K x + Γ x³.

    Parameters
    ----------
    theta_deg : float
        Sidewall inclination in degrees (> 0 over-etching); |θ| < 5.355° (positive bottom width).
    temperature_K : float
        Temperature in K (> 0); sets E(T) = E0 (1 − 5e-5 (T − 300 K)) of beams and springs.
    mesh : {"coarse", "default", "fine"} or MeshDivisions
        Hexahedra per beam (length × width × depth): 16×1×2, 40×2×4, 80×4×8.
    thermal_strain : bool, default=False
        Add the isotropic thermal strain 2.6e-6/K · (T − 300 K) to the beams, with the anchors and the
        axial supports not expanding (a thermal load, as in the paper's ANSYS runs). Off by default:
        see the module README/report for its measured effect.
    poisson_ratio : float, default=0.28
        Isotropic Poisson ratio of silicon.
    calibration : Calibration or None
        Support springs k_s, k_a; None uses the packaged default (fit at θ = 0, T = 300 K).
    displacement_m : array_like, default=0..30e-6 step 2e-6
        Imposed x displacements, m (strictly increasing, from >= 0).
    newton : NewtonSettings
        Tolerances, iteration and step-cut limits.

    Returns
    -------
    FlexureResult
        Total restoring force (N) at each displacement, K (N/m), Γ (N/m³), per-step Newton iterations.

    Raises
    ------
    FemInputError
        θ outside (−5.355°, 5.355°), T <= 0, bad displacements or Poisson ratio.
    MeshError
        Unknown mesh name.
    ConvergenceError
        Newton fails after the allowed step cuts.

    Examples
    --------
    >>> r = solve_flexure_system(0.0, 300.0, mesh="coarse", displacement_m=[0, 10e-6, 20e-6, 30e-6])
    >>> 330 < r.K_N_per_m < 360
    True
    """
    return solve_flexure_units(theta_deg, temperature_K, mesh=mesh, thermal_strain=thermal_strain,
                               poisson_ratio=poisson_ratio, calibration=calibration, displacement_m=displacement_m,
                               newton=newton, layout=layout)[0]


def solve_flexure_units(theta_deg: float, temperature_K: float, *, mesh: str | MeshDivisions = "default",
                        thermal_strain: bool = False, poisson_ratio: float = DEFAULT_POISSON_RATIO,
                        calibration: Calibration | None = None, displacement_m: ArrayLike = PAPER_DISPLACEMENTS_M,
                        newton: NewtonSettings = NewtonSettings(), layout: FlexureLayout = PAPER_LAYOUT
                        ) -> tuple[FlexureResult, list[tuple[BeamModel, BeamPathResult, Material]]]:
    """As `solve_flexure_system`, also returning (model, path result, material) of the external beam
    and the internal segment (final states for field output)."""
    t0 = time.perf_counter()
    T = check_temperature(temperature_K)
    x = _check_displacements(displacement_m)
    try:
        theta = float(theta_deg)
    except (TypeError, ValueError):
        raise FemInputError(f"theta_deg must be a number of degrees. Got {theta_deg!r} instead.") from None
    try:
        nu = float(poisson_ratio)
    except (TypeError, ValueError):
        nu = math.nan
    if not math.isfinite(nu):
        raise FemInputError(f"poisson_ratio must be a finite number in (-1, 0.5). Got {poisson_ratio!r} instead.")
    material = Material.silicon(T, poisson_ratio=nu, thermal_strain=bool(thermal_strain))
    if calibration is not None and not isinstance(calibration, Calibration):
        raise FemInputError(f"calibration must be a fem.Calibration or None; load a file with "
                            f"fem.load_calibration(path). Got {type(calibration).__name__} instead.")
    cal = calibration if calibration is not None else default_calibration()
    divisions = mesh_divisions(mesh)
    cal_mesh, cal_nu, matches = _calibration_inputs_match(cal, divisions, nu)
    if matches is False:
        logger.warning("the calibration (sha256 %s) was fitted with mesh %s and poisson_ratio %r, but this solve "
                       "uses mesh %s and poisson_ratio %r: K and Gamma will not reproduce the calibration "
                       "targets; calibrate with these inputs (python -m fem calibrate --mesh ... "
                       "--poisson-ratio ...) for a calibrated model", cal.sha256[:12], cal_mesh, cal_nu,
                       divisions.to_dict(), nu)
    external, internal = flexure_models(theta, mesh=divisions, calibration=cal, layout=layout)
    scale = material.E_Pa / E0_PA
    logger.info("solving theta=%g deg, T=%g K: external beam (%d dof)", theta, T, external.n_dofs)
    ext: BeamPathResult = external.solve_path(x, material, support_scale=scale, newton=newton)
    logger.info("internal segment (%d dof)", internal.n_dofs)
    inn: BeamPathResult = internal.solve_path(x, material, support_scale=scale, newton=newton)
    force = layout.external_beams * ext.force_N + layout.internal_segments * inn.force_N
    K, G, rms = fit_cubic_stiffness(x, force)
    its = [max(a, b) for a, b in zip(ext.newton_iterations, inn.newton_iterations)]
    result = FlexureResult(
        theta_deg=theta, temperature_K=T, displacement_m=x, force_N=force, K_N_per_m=K, Gamma_N_per_m3=G,
        fit_rms_residual_N=rms, newton_iterations=its, success=True,
        message=f"converged: {len(x)} displacement steps, max {max(its)} Newton iterations per step, "
                f"{ext.step_cuts + inn.step_cuts} step cuts",
        external_force_N=ext.force_N, internal_force_N=inn.force_N,
        external_newton_iterations=ext.newton_iterations, internal_newton_iterations=inn.newton_iterations,
        residual_norm_N=[max(a, b) for a, b in zip(ext.residual_norm_N, inn.residual_norm_N)],
        step_cuts=ext.step_cuts + inn.step_cuts, youngs_modulus_Pa=material.E_Pa,
        poisson_ratio=nu, thermal_strain=bool(thermal_strain),
        mesh=divisions.to_dict(), n_dofs={"external": external.n_dofs, "internal": internal.n_dofs},
        calibration={"series_spring_N_per_m": cal.series_spring_N_per_m,
                     "axial_spring_N_per_m": cal.axial_spring_N_per_m,
                     "series_spring_theta_scaling": cal.series_spring_theta_scaling,
                     "series_spring_at_theta_N_per_m": cal.series_spring_at(theta, layout), "sha256": cal.sha256,
                     "mesh": cal_mesh, "poisson_ratio": cal_nu},
        calibration_matches_model=matches,
        wall_s=time.perf_counter() - t0)
    return result, [(external, ext, material), (internal, inn, material)]
