"""Figures of the averaging analysis as PNG files: ``python -m dynamics averaging-figures --out DIR``.

Computes with :mod:`dynamics.continuation`, :mod:`dynamics.transition` and the RK sweeps of
:mod:`dynamics.timedomain`, and draws with :mod:`dynamics.plots_response`:

* ``fig11a.png`` … ``fig11c.png`` — responses of Fig. 11 (20 V/5 V at θ = ±2°, 20 V/10 V at 0°,
  10 V/30 V at θ = ±1°);
* ``fig14_{A,B,C,D}.png`` — the four region points at θ = 0 with RK up/down sweeps overlaid;
* ``fig12_sets.png`` and ``fig15_sets_by_theta.png`` — transition sets at θ = 0 and for θ = −2 … 2.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np

from dynamics.continuation import frequency_response
from dynamics.model import GyroscopeModel, GyroscopeParameters
from dynamics.regions import classify_region

log = logging.getLogger(__name__)

FIG11_CASES = {"fig11a": (20.0, 5.0, (-2.0, 2.0)), "fig11b": (20.0, 10.0, (0.0,)),
               "fig11c": (10.0, 30.0, (-1.0, 1.0))}
FIG14_POINTS = {"A": (10.0, 10.0), "B": (30.0, 10.0), "C": (30.0, 30.0), "D": (40.0, 40.0)}


def make_figures(out: Path, *, force_factor: float, rk_points: int = 60, sets: bool = True,
                 window: tuple[float, float] = (0.95, 1.12)) -> list[Path]:
    """Write the figures listed in the module docstring to `out`; returns their paths."""
    from dynamics.plots_response import (response_plot, save_figure, transition_sets_by_theta_plot,
                                         transition_sets_plot)
    from dynamics.timedomain import frequency_sweep
    from dynamics.transition import transition_sets

    out.mkdir(parents=True, exist_ok=True)
    params = GyroscopeParameters(force_factor=force_factor)
    paths = []
    for name, (vd, va, thetas) in FIG11_CASES.items():
        for theta in thetas:
            m = GyroscopeModel(params, theta_deg=theta, vd_V=vd, va_V=va)
            resp = frequency_response(m.nondim, omega_range=window)
            region = classify_region(m.nondim).region
            suffix = "" if len(thetas) == 1 else f"_theta{theta:+g}"
            title = f"{name}: V_D={vd:g} V, V_A={va:g} V, θ={theta:+g}° (region {region})"
            paths.append(save_figure(response_plot(resp, title=title), out / f"{name}{suffix}.png"))
            log.info("wrote %s", paths[-1])
    for region, (vd, va) in FIG14_POINTS.items():
        m = GyroscopeModel(params, vd_V=vd, va_V=va)
        resp = frequency_response(m.nondim, omega_range=window)
        sweeps = []
        if rk_points:
            omega = np.linspace(*window, rk_points)
            sweeps = [frequency_sweep(m, omega, direction=d) for d in ("up", "down")]
        got = classify_region(m.nondim).region
        title = f"Fig. 14 point {region}: V_D={vd:g} V, V_A={va:g} V, θ=0 (classified {got})"
        paths.append(save_figure(response_plot(resp, sweeps, title=title), out / f"fig14_{region}.png"))
        log.info("wrote %s", paths[-1])
    if sets:
        by_theta: list[Any] = []
        for theta in (-2.0, -1.0, 0.0, 1.0, 2.0):
            ts = transition_sets(GyroscopeModel(params, theta_deg=theta))
            by_theta.append(ts)
            log.info("transition sets at θ=%+g: %s", theta, ts.message)
            if theta == 0.0:
                pts = [(vd, va, r) for r, (vd, va) in FIG14_POINTS.items()]
                paths.append(save_figure(transition_sets_plot(ts, title="θ = 0", points=pts),
                                         out / "fig12_sets.png"))
        paths.append(save_figure(transition_sets_by_theta_plot(by_theta), out / "fig15_sets_by_theta.png"))
    return paths


def _cmd_figures(args: Any) -> int:
    for path in make_figures(Path(args.out), force_factor=args.force_factor, rk_points=args.rk_points,
                             sets=not args.no_sets):
        print(path)
    return 0


def add_figures_subcommand(subparsers: Any) -> None:
    """Register ``averaging-figures`` (called from :func:`dynamics.continuation.add_subcommands`)."""
    from dynamics._cli import add_force_factor_option

    p = subparsers.add_parser("averaging-figures",
                              help="write Figs. 11, 12, 14, 15 analogues (slow flow, RK overlay, sets)")
    p.add_argument("--out", type=Path, default=Path("figures"), help="output directory (default ./figures)")
    add_force_factor_option(p)
    p.add_argument("--rk-points", type=int, default=60, help="RK stations per sweep for Fig. 14 (0: none)")
    p.add_argument("--no-sets", action="store_true", help="skip the transition sets (about 1-2 min)")
    p.set_defaults(func=_cmd_figures)
