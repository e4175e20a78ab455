"""Every figure the package writes: one file-name scheme, the data, and the figure sets.

File names (:func:`figure_file`): ``fig{NN}{panel}_{topic}[_theta{±θ}].png`` with NN the paper's figure
number in two digits (``fig08_potential.png``, ``fig11a_response_theta-2.png``, ``fig14_region_C.png``),
``{topic}.png`` for the figures the paper does not have (``design_window.png``, ``rk_sweep_1.png``).

The compute functions (`potential_curves`, `pull_in_maps`, `taylor_error_curves`, `rk_sweeps`) return
plain data; the drawing is :mod:`dynamics.report.plots`. Three sets use them:

- core, the ``figures`` command (:func:`write_core_figures`): Figs. 8, 9, 10 and RK sweep curves;
- averaging, the ``averaging-figures`` command (:func:`write_averaging_figures`): the responses of
  Fig. 11 (20 V/5 V at θ = ±2°, 20 V/10 V at 0°, 10 V/30 V at θ = ±1°), the four region points of
  Fig. 14 at θ = 0 with RK up/down sweeps overlaid, and the transition sets at θ = 0 (Fig. 12) and
  for θ = −2 … 2 (Fig. 15);
- the report's Figs. 6-24 and the design window (:data:`REPORT_FIGURES`, drawn from a
  :class:`~dynamics.report.study.Study`; surrogate Figs. 6–7 with :mod:`surrogate.plot`).

Every model derives from one base :class:`~dynamics.core.model.GyroscopeModel` (parameters and
stiffness; default Table 1 with ``zhang2022``) whose operating point each figure replaces.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, Callable, Sequence, cast

import numpy as np

from dynamics.analysis.design_window import design_window, spot_check
from dynamics.averaging.quasistatic import slowflow_sweep
from dynamics.averaging.regions import classify_region
from dynamics.averaging.response import frequency_response
from dynamics.averaging.transition import TransitionSets
from dynamics.averaging.validity import FIGURE_RESPONSE_WINDOW, FIGURE_SWEEP_WINDOW
from dynamics.batch.boundaries import transition_sets_engine
from dynamics.core.electrostatics import taylor_relative_error
from dynamics.core.model import GyroscopeModel
from dynamics.core.pullin import PullInMap, potential, pull_in_map
from dynamics.jsonio import dumps_json
from dynamics.report.cases import FIG11_PANELS, FIG14_POINTS, FIG16_CASES, TABLE2, THETAS_DEG, VDS_V, pair_key
from dynamics.report.plots import (design_window_plot, metric_panels_plot, potential_plot, pull_in_plot,
                                   response_plot, responses_plot, save_figure, sensitivity_fit_plot, sweep_plot,
                                   taylor_error_plot, temperature_response_plot, transition_sets_by_theta_plot,
                                   transition_sets_plot)
from dynamics.report.study import Study
from dynamics.timedomain.sweep import SweepResponse, frequency_sweep

__all__ = ["figure_file", "potential_curves", "pull_in_maps", "taylor_error_curves", "rk_sweeps",
           "write_core_figures", "write_averaging_figures", "REPORT_FIGURES"]

logger = logging.getLogger(__name__)
#: The V_D range and V_A bound [V] of the paper's Figs. 12 and 15, where the report draws the transition sets.
PAPER_SET_AXES: dict[str, Any] = {"vd_range_V": (2.0, 60.0), "va_max_V": 80.0}


def figure_file(number: int | None, topic: str, *, panel: str = "", theta_deg: float | None = None) -> str:
    """The file name of a figure: ``fig{number:02d}{panel}_{topic}[_theta{theta_deg:+g}].png``, or
    ``{topic}.png`` for a figure the paper does not number.

    >>> figure_file(8, "potential"), figure_file(11, "response", panel="a", theta_deg=-2.0)
    ('fig08_potential.png', 'fig11a_response_theta-2.png')
    >>> figure_file(None, "design_window")
    'design_window.png'
    """
    stem = topic if number is None else f"fig{number:02d}{panel}_{topic}"
    return stem + ("" if theta_deg is None else f"_theta{theta_deg:+g}") + ".png"


def potential_curves(model: GyroscopeModel | None = None, n: int = 4001) -> list[dict[str, Any]]:
    """Fig. 8 data: V_C(X) for θ ∈ THETAS_DEG at the model's V_D, and for V_D ∈ VDS_V at its θ."""
    model = GyroscopeModel() if model is None else model
    X = np.linspace(-0.9995, 0.9995, n)
    by_theta = [(f"θ = {th:g}°", potential(X, model.with_operating_point(theta_deg=th)))
                for th in THETAS_DEG]
    by_vd = [(f"V_D = {vd:g} V", potential(X, model.with_operating_point(vd_V=vd))) for vd in VDS_V]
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


def taylor_error_curves(model: GyroscopeModel | None = None,
                        n: int = 2001) -> tuple[np.ndarray, list[tuple[str, np.ndarray]]]:
    """Fig. 10 data: relative error of the analytic sextic of f(X) on [−1, 1] for θ ∈ THETAS_DEG."""
    model = GyroscopeModel() if model is None else model
    X = np.linspace(-1.0, 1.0, n)
    out = []
    for th in THETAS_DEG:
        p = model.with_operating_point(theta_deg=th).nondim
        out.append((f"θ = {th:g}°", taylor_relative_error(X, p.c5, p.c6)))
    return X, out


def rk_sweeps(model: GyroscopeModel | None = None,
              cases: tuple[tuple[float, float], ...] = ((30.0, 10.0), (30.0, 20.0), (40.0, 40.0)),
              window: tuple[float, float] = FIGURE_SWEEP_WINDOW, points: int = 120,
              theta_deg: float = 0.0) -> list[tuple[str, list[SweepResponse]]]:
    """RK4 up and down sweeps for (V_D, V_A) cases at θ (other conditions from `model`)."""
    base = GyroscopeModel() if model is None else model
    omega = np.linspace(*window, points)
    out = []
    for vd, va in cases:
        model = base.with_operating_point(theta_deg=theta_deg, vd_V=vd, va_V=va)
        logger.info("RK4 sweeps V_D=%g V, V_A=%g V", vd, va)
        out.append((f"V_D = {vd:g} V, V_A = {va:g} V, θ = {theta_deg:g}°",
                    [frequency_sweep(model, omega, direction=d) for d in ("up", "down")]))
    return out


def write_core_figures(out_dir: Path, model: GyroscopeModel | None = None, points: int = 120) -> list[Path]:
    """Compute and write fig08_potential.png, fig09_pull_in.png, fig10_taylor_error.png, rk_sweep_*.png."""
    model = GyroscopeModel() if model is None else model
    out_dir = Path(out_dir)
    paths = [save_figure(potential_plot(potential_curves(model)), out_dir / figure_file(8, "potential"))]
    maps = pull_in_maps(model)
    paths.append(save_figure(pull_in_plot(maps["by_vd"], maps["by_theta"], maps["by_vd_frozen"],
                                          maps["by_theta_frozen"]), out_dir / figure_file(9, "pull_in")))
    X, errs = taylor_error_curves(model)
    paths.append(save_figure(taylor_error_plot(X, errs), out_dir / figure_file(10, "taylor_error")))
    for k, (title, sweeps) in enumerate(rk_sweeps(model, points=points)):
        paths.append(save_figure(sweep_plot(sweeps, title=title), out_dir / figure_file(None, f"rk_sweep_{k + 1}")))
    return paths


def write_averaging_figures(out: Path, model: GyroscopeModel | None = None, *, rk_points: int = 60,
                            sets: bool = True, window: tuple[float, float] = FIGURE_RESPONSE_WINDOW) -> list[Path]:
    """Write the averaging figures listed in the module docstring to `out`; returns their paths."""
    base = GyroscopeModel() if model is None else model
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, (vd, va, thetas) in FIG11_PANELS.items():
        for theta in thetas:
            m = base.with_operating_point(theta_deg=theta, vd_V=vd, va_V=va)
            resp = frequency_response(m, window=window)
            region = classify_region(m).region
            title = f"{name}: V_D={vd:g} V, V_A={va:g} V, θ={theta:+g}° (region {region})"
            path = out / figure_file(11, "response", panel=name[-1], theta_deg=None if len(thetas) == 1 else theta)
            paths.append(save_figure(response_plot(resp, title=title), path))
            logger.info("wrote %s", paths[-1])
    for region, (vd, va) in FIG14_POINTS.items():
        m = base.with_operating_point(theta_deg=0.0, vd_V=vd, va_V=va)
        resp = frequency_response(m, window=window)
        sweeps = []
        if rk_points:
            omega = np.linspace(*window, rk_points)
            sweeps = [frequency_sweep(m, omega, direction=d) for d in ("up", "down")]
        got = classify_region(m).region
        title = f"Fig. 14 point {region}: V_D={vd:g} V, V_A={va:g} V, θ=0 (classified {got})"
        paths.append(save_figure(response_plot(resp, sweeps, title=title), out / figure_file(14, f"region_{region}")))
        logger.info("wrote %s", paths[-1])
    if sets:
        by_theta: list[TransitionSets] = []
        for theta in THETAS_DEG:
            ts = transition_sets_engine(base.with_operating_point(theta_deg=theta), **PAPER_SET_AXES)
            by_theta.append(ts)
            logger.info("transition sets at θ=%+g: %s", theta, ts.message)
            if theta == 0.0:
                pts = [(vd, va, r) for r, (vd, va) in FIG14_POINTS.items()]
                paths.append(save_figure(transition_sets_plot(ts, title="θ = 0", points=pts),
                                         out / figure_file(12, "transition_sets")))
        paths.append(save_figure(transition_sets_by_theta_plot(by_theta),
                                 out / figure_file(15, "transition_sets_by_theta")))
    return paths

# ---------------------------------------------------------------------------------------------------
# The report's figures (Figs. 6-24 and the design window) from a Study
# ---------------------------------------------------------------------------------------------------

def _fig06_07(st: Study) -> list[Path]:
    import surrogate
    from surrogate.plot import force_displacement_plot, stiffness_plot

    ref = surrogate.load("zhang2022")
    s = cast(surrogate.StiffnessSurrogate, st.stiffness)          # the plots need only evaluate/ref/domain
    return [force_displacement_plot(s, ref, None, st.out_dir / figure_file(6, "force_displacement")),
            stiffness_plot(s, ref, None, st.out_dir / figure_file(7, "stiffness"))]


def _fig08_10(st: Study) -> list[Path]:
    m = st.model()
    maps = pull_in_maps(m)
    X, errs = taylor_error_curves(m)
    return [save_figure(potential_plot(potential_curves(m)), st.out_dir / figure_file(8, "potential")),
            save_figure(pull_in_plot(maps["by_vd"], maps["by_theta"], maps["by_vd_frozen"], maps["by_theta_frozen"]),
                        st.out_dir / figure_file(9, "pull_in")),
            save_figure(taylor_error_plot(X, errs), st.out_dir / figure_file(10, "taylor_error"))]


def _fig11(st: Study) -> list[Path]:
    panels = [("(a) V_D = 20 V, V_A = 5 V", [(f"θ = {t:g}°", st.response(20, 5, t)) for t in (-2.0, 2.0)]),
              ("(b) V_D = 20 V, V_A = 10 V", [("θ = 0°", st.response(20, 10, 0.0))]),
              ("(c) V_D = 10 V, V_A = 30 V", [(f"θ = {t:g}°", st.response(10, 30, t)) for t in (-1.0, 1.0)]),
              ("(d) V_D = 20 V, V_A = 20 V", [(f"θ = {t:g}°", st.response(20, 20, t)) for t in (-2.0, 2.0)])]
    return [_save_png(responses_plot(panels, suptitle="Fig. 11: amplitude–frequency curves (continuation)"),
                     st.out_dir / figure_file(11, "responses"))]


def _transition_figure(st: Study, thetas: Sequence[float], number: int, title: str) -> list[Path]:
    paths = []
    for k, th in enumerate(thetas, 1):
        logger.info("report: transition sets at theta = %g deg (%d/%d)", th, k, len(thetas))
        sets = transition_sets_engine(st.model(theta_deg=th), **PAPER_SET_AXES)
        pts = [(vd, va, lab) for lab, (vd, va) in FIG14_POINTS.items()] if th == 0 else []
        name = figure_file(number, "transition_sets", theta_deg=None if len(thetas) == 1 else th)
        paths.append(save_figure(transition_sets_plot(sets, title=f"{title}, θ = {th:g}°", points=pts),
                                 st.out_dir / name))
    return paths


def _fig12(st: Study) -> list[Path]:
    return _transition_figure(st, (0.0,), 12, "Fig. 12: transition sets")


def _fig15(st: Study) -> list[Path]:
    return _transition_figure(st, (-2.0, -1.0, 1.0, 2.0), 15, "Fig. 15")


def _fig13_14(st: Study) -> list[Path]:
    panels = [(f"({lab}) V_D = {vd:g} V, V_A = {va:g} V: region {st.region(vd, va, 0.0)}",
               [("θ = 0°", st.response(vd, va, 0.0))]) for lab, (vd, va) in FIG14_POINTS.items()]
    return [_save_png(responses_plot(panels, sense=False, x="sigma",
                                    suptitle="Fig. 13: bifurcation diagrams (drive A1 vs σ) per region"),
                     st.out_dir / figure_file(13, "bifurcation_diagrams")),
            _save_png(responses_plot(panels, sense=False, suptitle="Fig. 14: drive response per region"),
                     st.out_dir / figure_file(14, "regions"))]


def _fig16_17(st: Study) -> list[Path]:
    p16 = [("Fig. 16, θ = 0°", [(f"({vd:g}, {va:g}) V", st.response(vd, va, 0.0)) for vd, va in FIG16_CASES])]
    p17 = [(f"({'a' if th == '0' else 'b'}) V_D·V_A = {150 if th == '0' else 250} V², θ = {th}°",
            [(f"({vd:.3g}, {va:.3g}) V", st.response(vd, va, float(th))) for vd, va in cases])
           for th, cases in TABLE2.items()]
    return [_save_png(responses_plot(p16), st.out_dir / figure_file(16, "voltage_cases")),
            _save_png(responses_plot(p17), st.out_dir / figure_file(17, "equal_product"))]


def _fig18(st: Study) -> list[Path]:
    panels = [("(a) θ = 0°, V_E = V_D = V_A", [(f"V_E = {v:g} V", st.response(v, v, 0.0)) for v in (10.0, 15.0, 20.0)]),
              ("(b) V_E = 15 V", [(f"θ = {t:g}°", st.response(15.0, 15.0, t)) for t in THETAS_DEG])]
    return [_save_png(responses_plot(panels, suptitle="Fig. 18: drive (left) and sense (right), ω_z = 50 rad/s"),
                     st.out_dir / figure_file(18, "voltage_theta"))]


def _fig19(st: Study) -> list[Path]:
    assert st.values.fig19 is not None
    return [_save_png(sensitivity_fit_plot(st.values.fig19.results, "Fig. 19: V_E = 15 V, Ω = 1"),
                     st.out_dir / figure_file(19, "sensitivity_fit"))]


def _grid_figures(st: Study) -> list[Path]:
    assert st.values.grid is not None
    g = st.values.grid.grid
    ves, ths = np.array(g.VE), np.array(g.theta)
    S, D, K = np.array(g.S) * 1e9, np.array(g.dnl) * 100, np.array(g.kappa)
    sel_th = [j for j, t in enumerate(ths) if t in THETAS_DEG]
    sel_ve = [i for i, v in enumerate(ves) if v in (10.0, 15.0, 20.0)]
    by_ve = lambda A, ylabel, title: {"x": ves, "series": {f"θ = {ths[j]:g}°": A[:, j] for j in sel_th},  # noqa: E731
                                      "xlabel": "V_E (V)", "ylabel": ylabel, "title": title}
    by_th = lambda A, ylabel, title: {"x": ths, "series": {f"V_E = {ves[i]:g} V": A[i] for i in sel_ve},  # noqa: E731
                                      "xlabel": "θ (deg)", "ylabel": ylabel, "title": title}
    paths = [_save_png(metric_panels_plot([by_ve(S, "S (nm per rad/s)", "(a) sensitivity"),
                                          by_ve(D, "δ_NL (%)", "(b) nonlinearity")], "Fig. 20: Ω = 1"),
                      st.out_dir / figure_file(20, "voltage_effect")),
             _save_png(metric_panels_plot([by_th(S, "S (nm per rad/s)", "(a) sensitivity"),
                                          by_th(D, "δ_NL (%)", "(b) nonlinearity")], "Fig. 21: Ω = 1"),
                      st.out_dir / figure_file(21, "theta_effect"))]
    T = np.array(g.T)
    ch = g.S_T_change
    j0 = int(np.argmin(np.abs(ths)))
    i15 = int(np.argmin(np.abs(ves - 15.0)))
    pa = {"x": T, "series": {f"V_E = {ves[i]:g} V": 100 * np.array(ch[pair_key(ves[i], ths[j0])]) for i in sel_ve},
          "xlabel": "T (K)", "ylabel": "S_T/S_300 − 1 (%)", "title": f"(a) θ = {ths[j0]:g}°"}
    pb = {"x": T, "series": {f"θ = {ths[j]:g}°": 100 * np.array(ch[pair_key(ves[i15], ths[j])]) for j in sel_th},
          "xlabel": "T (K)", "ylabel": "S_T/S_300 − 1 (%)", "title": f"(b) V_E = {ves[i15]:g} V"}
    paths.append(_save_png(metric_panels_plot([pa, pb], "Fig. 23: sensitivity vs temperature"),
                          st.out_dir / figure_file(23, "sensitivity_vs_T")))
    paths.append(_save_png(metric_panels_plot([by_ve(K, "κ", "(a) effect of the voltage"),
                                              by_th(K, "κ", "(b) effect of the inclination")],
                                             "Fig. 24: full-temperature stability κ (eq. 35)"),
                          st.out_dir / figure_file(24, "kappa")))
    return paths


def _fig22(st: Study) -> list[Path]:
    ref = st.model()
    f_work = ref.f_x_Hz
    f = np.linspace(0.985, 1.02, 71 if st.fast else 141) * f_work
    curves = []
    for T in (240.0, 270.0, 300.0, 330.0, 360.0):
        m = st.model(temperature_K=T)
        p = m.nondim_at_rate(50.0)
        sw = slowflow_sweep(p, f / m.f_x_Hz)
        curves.append((T, sw.Omega * m.f_x_Hz, sw.A_s_m))
    return [_save_png(temperature_response_plot(curves, f_work, "Fig. 22: V_D = 30 V, V_A = 10 V, θ = 0, ω_z = 50 rad/s "
                                                             "(upward slow-flow sweep)"),
                     st.out_dir / figure_file(22, "sense_vs_T"))]


def _design_window_fig(st: Study) -> list[Path]:
    n = 3 if st.fast else 8
    win = design_window(st.model(), theta_nominal_deg=0.0, theta_spread_deg=0.5,
                        theta_samples=2 if st.fast else 3,
                        temperatures_K=(240.0, 360.0) if st.fast else (240.0, 300.0, 360.0),
                        vd_V=np.linspace(10.0, 40.0, n), va_V=np.linspace(10.0, 40.0, n))
    chk = spot_check(win, st.model(), n_inside=2, n_outside=1 if st.fast else 2)   # continuation checks, ~2 s each
    st.values.design_window = {**win.to_dict(), "spot_check": chk.to_dict()}
    (st.out_dir / "design_window.json").write_text(dumps_json(st.values.design_window, indent=1))
    return [_save_png(design_window_plot(win, chk), st.out_dir / figure_file(None, "design_window"))]


def _save_png(fig: Any, path: Path) -> Path:
    """The report's multi-panel figures are written at 120 dpi (the others at save_figure's 130)."""
    return save_figure(fig, path, dpi=120)


#: The report's figures: (figure id, function, runs in --fast).
REPORT_FIGURES: list[tuple[str, Callable[[Study], list[Path]], bool]] = [
    ("fig06-07", _fig06_07, True), ("fig08-10", _fig08_10, True), ("fig11", _fig11, True),
    ("fig12", _fig12, False), ("fig13-14", _fig13_14, True), ("fig15", _fig15, False),
    ("fig16-17", _fig16_17, True), ("fig18", _fig18, True), ("fig19", _fig19, True),
    ("fig20-21-23-24", _grid_figures, True), ("fig22", _fig22, True), ("design-window", _design_window_fig, True),
]
