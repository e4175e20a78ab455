"""Data for the paper's Figs. 8, 9, 10 and the RK sweep curves, and `make_all` that writes them.

Compute functions return plain data; :mod:`dynamics.plots` draws them (never both in one call).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np

from dynamics.electrostatics import taylor_relative_error
from dynamics.model import GyroscopeModel
from dynamics.pullin import PullInMap, potential, pull_in_map
from dynamics.timedomain import SweepResponse, frequency_sweep

__all__ = ["potential_curves", "pull_in_maps", "taylor_error_curves", "rk_sweeps", "make_all"]

logger = logging.getLogger(__name__)

THETAS_DEG = (-2.0, -1.0, 0.0, 1.0, 2.0)
VDS_V = (10.0, 20.0, 30.0, 40.0)


def potential_curves(model: GyroscopeModel | None = None, n: int = 4001) -> list[dict[str, Any]]:
    """Fig. 8 data: V_C(X) for θ ∈ THETAS_DEG at the model's V_D, and for V_D ∈ VDS_V at its θ."""
    model = GyroscopeModel() if model is None else model
    X = np.linspace(-0.9995, 0.9995, n)
    by_theta = [(f"θ = {th:g}°", potential(X, model.with_operating_point(theta_deg=th).nondim))
                for th in THETAS_DEG]
    by_vd = [(f"V_D = {vd:g} V", potential(X, model.with_operating_point(vd_V=vd).nondim)) for vd in VDS_V]
    return [{"title": f"(a) V_D = {model.vd_V:g} V", "X": X, "curves": by_theta, "zoom": (0.975, 0.9995)},
            {"title": f"(b) θ = {model.theta_deg:g}°", "X": X, "curves": by_vd, "zoom": (0.975, 0.9995)}]


def pull_in_maps(model: GyroscopeModel | None = None) -> dict[str, PullInMap]:
    """Fig. 9 data: X_p over V_D (fine) × θ and over θ (fine) × V_D, with and without frozen stiffness."""
    model = GyroscopeModel() if model is None else model
    vd_fine = np.linspace(5.0, 50.0, 46)
    th_fine = np.linspace(-2.0, 2.0, 41)
    return {"by_vd": pull_in_map(model, THETAS_DEG, vd_fine),
            "by_theta": pull_in_map(model, th_fine, VDS_V),
            "by_vd_frozen": pull_in_map(model, THETAS_DEG, vd_fine, freeze_stiffness_at_deg=0.0),
            "by_theta_frozen": pull_in_map(model, th_fine, VDS_V, freeze_stiffness_at_deg=0.0)}


def taylor_error_curves(n: int = 2001) -> tuple[np.ndarray, list[tuple[str, np.ndarray]]]:
    """Fig. 10 data: relative error of the analytic sextic of f(X) on [−1, 1] for θ ∈ THETAS_DEG."""
    X = np.linspace(-1.0, 1.0, n)
    out = []
    for th in THETAS_DEG:
        p = GyroscopeModel(theta_deg=th).nondim
        out.append((f"θ = {th:g}°", taylor_relative_error(X, p.c5, p.c6)))
    return X, out


def rk_sweeps(cases: tuple[tuple[float, float], ...] = ((30.0, 10.0), (30.0, 20.0), (40.0, 40.0)),
              omega_range: tuple[float, float] = (0.98, 1.08), points: int = 120,
              theta_deg: float = 0.0) -> list[tuple[str, list[SweepResponse]]]:
    """RK4 up and down sweeps for (V_D, V_A) cases at θ (Table-1 parameters otherwise)."""
    omega = np.linspace(*omega_range, points)
    out = []
    for vd, va in cases:
        model = GyroscopeModel(theta_deg=theta_deg, vd_V=vd, va_V=va)
        logger.info("RK4 sweeps V_D=%g V, V_A=%g V", vd, va)
        out.append((f"V_D = {vd:g} V, V_A = {va:g} V, θ = {theta_deg:g}°",
                    [frequency_sweep(model, omega, direction=d) for d in ("up", "down")]))
    return out


def make_all(out_dir: Path, points: int = 120) -> list[Path]:
    """Compute and write fig8_potential.png, fig9_pull_in.png, fig10_taylor_error.png, rk_sweep_*.png."""
    from dynamics.plots import potential_plot, pull_in_plot, save_figure, sweep_plot, taylor_error_plot

    out_dir = Path(out_dir)
    paths = [save_figure(potential_plot(potential_curves()), out_dir / "fig8_potential.png")]
    maps = pull_in_maps()
    paths.append(save_figure(pull_in_plot(maps["by_vd"], maps["by_theta"], maps["by_vd_frozen"],
                                          maps["by_theta_frozen"]), out_dir / "fig9_pull_in.png"))
    X, errs = taylor_error_curves()
    paths.append(save_figure(taylor_error_plot(X, errs), out_dir / "fig10_taylor_error.png"))
    for k, (title, sweeps) in enumerate(rk_sweeps(points=points)):
        paths.append(save_figure(sweep_plot(sweeps, title=title), out_dir / f"rk_sweep_{k + 1}.png"))
    return paths
