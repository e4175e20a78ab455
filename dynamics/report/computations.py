"""The computations of the report: each fills one typed record of the study (no figures).

:data:`COMPUTATIONS` lists them in the order they run, with the :class:`~dynamics.report.values.StudyValues`
record each fills; :data:`FIGURE_NEEDS` the computations a figure reads when the report is restricted
with ``only``. Cases are those of :mod:`dynamics.report.cases`.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from dynamics.analysis.design_window import classify_chip
from dynamics.analysis.sensitivity import sensitivity
from dynamics.analysis.temperature import temperature_stability
from dynamics.analysis.wafer_yield import sensitivity_over_temperature
from dynamics.batch.engine import classify_regions
from dynamics.core.electrostatics import taylor_relative_error
from dynamics.core.model import GyroscopeModel
from dynamics.core.pullin import static_pull_in
from dynamics.core.stiffness import StiffnessProvider
from dynamics.report.cases import (FIG11_REGION_CASES, FIG14_POINTS, FIG16_CASES, TABLE1, TABLE1_OPERATING_POINT,
                                   TABLE2, THETAS_DEG, angle_key, pair_key)
from dynamics.report.study import Study, peak
from dynamics.report.values import (AmplitudeDifference, BeamGeometry, FeasibilityCheck, Fig18Peaks, Fig19Case,
                                    Fig19Fit, PerformanceGrid, RayThresholds, RegionChecks, StaticChecks,
                                    StiffnessChecks, Table2Peaks, TemperatureChecks, TimeDomainCheck, VEThetaGrid)
from dynamics.timedomain.sweep import frequency_sweep

__all__ = ["COMPUTATIONS", "FIGURE_NEEDS"]

log = logging.getLogger(__name__)

Array = NDArray[np.float64]

def _stiffness_values(st: Study) -> StiffnessChecks:
    s = st.stiffness
    v = s.evaluate(0.0, 300.0)
    x = 20e-6
    lo, hi = s.domain["theta_deg"]
    th = np.linspace(max(lo, -2.0), min(hi, 2.0), 51)
    sv = s.evaluate(th, 300.0)
    K, G = np.asarray(sv.K_N_per_m), np.asarray(sv.Gamma_N_per_m3)
    tlo, thi = s.domain["temperature_K"]
    T = np.linspace(max(tlo, 240.0), min(thi, 360.0), 13)
    KT = np.asarray(s.evaluate(0.0, T).K_N_per_m)
    K300 = float(np.asarray(v.K_N_per_m))
    p = st.params
    d = p.to_dict()
    mismatch: dict[str, Any] = {k: (d[k], want) for k, want in TABLE1.items()
                                if not math.isclose(float(d[k]), want, rel_tol=1e-12)}
    m = st.model()
    if (m.vd_V, m.va_V, m.omega_z_rad_per_s, m.temperature_K, m.theta_deg) != (30.0, 10.0, 50.0, 300.0, 0.0):
        mismatch["operating point"] = "report default differs"
    return StiffnessChecks(
        F_re_20um_N=K300 * x + float(np.asarray(v.Gamma_N_per_m3)) * x**3,
        K_cubic_resid=float(np.max(np.abs(np.polyval(np.polyfit(th, K, 3), th) - K)) / np.max(K)),
        Gamma_linear_resid=float(np.max(np.abs(np.polyval(np.polyfit(th, G, 1), th) - G)) / np.max(G)),
        K_T_effect=float(np.max(np.abs(KT / K300 - 1))),
        K_T_slope_per_K=float((KT[-1] - KT[0]) / ((T[-1] - T[0]) * K300)),
        surrogate_grid=_campaign_grid(s),
        geometry_um=_beam_geometry_um(p),
        table1_mismatch=mismatch)


def _beam_geometry_um(params: Any) -> BeamGeometry:
    """The beams of the device the parameters came from (the shipped zhang2022 for the defaults), µm."""
    from gyrobase.device import DEFAULT_DEVICE, load_device

    device = params.device if params.device is not None else load_device(DEFAULT_DEVICE)
    f, sec = device.flexure, device.section
    return BeamGeometry(outer_beam_length=round(f["external_length_m"] * 1e6, 6),
                        inner_beam_length=round(f["internal_length_m"] * 1e6, 6),
                        beam_width=round(sec["width_top_m"] * 1e6, 6))


def _campaign_grid(s: StiffnessProvider) -> str | None:
    """The FEM campaign grid behind a fitted surrogate (from its provenance), or None."""
    camp = (getattr(s, "provenance", {}) or {}).get("campaign")
    if not isinstance(camp, dict) or "path" not in camp:
        return None
    try:
        from surrogate.campaign import read_campaign

        c = read_campaign(camp["path"])
    except Exception as err:            # campaign files not here (e.g. another checkout): say so
        return f"campaign {camp.get('campaign_id')} (files not readable: {err})"

    def axis(a: Any, unit: str, scale: float = 1.0) -> str:
        u = np.unique(np.round(np.asarray(a) * scale, 9))
        step = np.diff(u)
        return f"{u[0]:g}…{u[-1]:g} {unit} ({u.size} values, step {np.median(step):.3g})" if u.size > 1 else f"{u[0]:g} {unit}"

    parts = [f"campaign {c.campaign_id}: θ {axis(c.stiffness['theta_deg'], '°')}",
             f"T {axis(c.stiffness['temperature_K'], 'K')}"]
    if c.forces is not None:
        parts.append(f"x {axis(c.forces['displacement_m'], 'µm', 1e6)}")
    return ", ".join(parts)


def _static_values(st: Study) -> StaticChecks:
    X = np.linspace(-1.0, 1.0, 2001)
    return StaticChecks(
        taylor_max_error={angle_key(th): float(np.max(np.abs(taylor_relative_error(X, m.nondim.c5, m.nondim.c6))))
                          for th in THETAS_DEG for m in [st.model(theta_deg=th)]},
        barrier_vs_theta=[static_pull_in(st.model(theta_deg=th)).barrier for th in THETAS_DEG],
        barrier_vs_vd=[static_pull_in(st.model(vd_V=vd)).barrier for vd in (10.0, 20.0, 30.0, 40.0)],
        Xp_vs_vd=[static_pull_in(st.model(vd_V=vd)).X_p for vd in (10.0, 20.0, 30.0, 40.0)],
        Xp_vs_theta=[static_pull_in(st.model(theta_deg=th)).X_p for th in THETAS_DEG],
        Xp_vs_theta_frozen=[static_pull_in(st.model(theta_deg=th, stiffness_theta_deg=0.0)).X_p for th in THETAS_DEG],
        f_n_vs_theta_Hz=[st.model(theta_deg=th).f_x_Hz for th in THETAS_DEG])


def _rk4_check(st: Study) -> TimeDomainCheck:
    m = st.model()
    r = sensitivity(m)
    sw = frequency_sweep(m, np.linspace(0.95, 1.0, 26), direction="up", force_law="taylor")
    return TimeDomainCheck(AmplitudeDifference(A_d_rel=abs(sw.A_d_m[-1] / r.A_d_m - 1),
                                               A_s_rel=abs(sw.A_s_m[-1] / r.A_s_m[-1] - 1)))


def _region_values(st: Study) -> RegionChecks:
    fig11 = {k: st.region(*c) for k, c in FIG11_REGION_CASES.items()}
    peak_A = max(peak(st.response(10, 30, th))[0] / st.params.comb_gap_x0_m for th in (-1.0, 1.0))
    regions = {pair_key(vd, va): st.region(vd, va, 0.0) for vd, va in FIG14_POINTS.values()}
    cd: list[tuple[str, bool]] = []
    ab: list[tuple[str, bool]] = []
    for vd, va in FIG14_POINTS.values():
        r = regions[pair_key(vd, va)]
        c = classify_chip(st.model(vd_V=vd, va_V=va), rates_rad_per_s=None)
        pulled = c.pulled_in_up or c.pulled_in_down
        (cd if r in ("C", "D") else ab).append((f"({vd:g},{va:g}) {r}", pulled))
    return RegionChecks(
        force_factor=st.params.force_factor, fig11_regions=fig11, fig11c_peak_A=peak_A, fig14_regions=regions,
        feasibility_check=FeasibilityCheck(
            cd_pull_in=bool(cd) and all(p for _, p in cd), ab_no_pull_in=all(not p for _, p in ab),
            cd_detail=[f"{n}: {'pull-in' if p else 'no pull-in'}" for n, p in cd] or "none in C/D",
            ab_detail=[f"{n}: {'pull-in' if p else 'no pull-in'}" for n, p in ab]))


def _ray_thresholds(st: Study) -> RayThresholds:
    """Per θ of the study, the first V on the ray V_A = V_D = V leaving A ∪ B (in 10–60 V) and leaving A (the
    jump onset, in 5–30 V): bisection of every θ and both thresholds at once on the batched engine
    (`hi` where the ray never leaves; the region at `lo` is taken as good)."""
    th = np.tile(np.asarray(THETAS_DEG, dtype=float), 2)
    n = len(THETAS_DEG)
    lo = np.repeat([10.0, 5.0], n)
    hi = np.repeat([60.0, 30.0], n)
    # the onsets at θ = −1 and 0 differ by only ≈ 0.15 V (docs/theory/readings.rst, 'Forcing scale'), hence 0.05 V
    tol = np.repeat([0.2 if st.fast else 0.05, 0.05], n)
    feasible_set = np.repeat([True, False], n)          # A ∪ B for the threshold, A alone for the onset
    model = st.model()

    def is_bad(v: Array) -> NDArray[np.bool_]:
        r = classify_regions(model, vd_V=v, va_V=v, theta_deg=th).region
        return np.where(feasible_set, ~np.isin(r, ("A", "B")), r != "A")

    leaves = is_bad(hi)
    while np.any(hi - lo > tol):
        mid = np.where(hi - lo > tol, 0.5 * (lo + hi), lo)
        b = is_bad(mid) & (hi - lo > tol)
        lo, hi = np.where(b, lo, mid), np.where(b, mid, hi)
    v = np.where(leaves, 0.5 * (lo + hi), hi)
    keys = [angle_key(t) for t in THETAS_DEG]
    return RayThresholds(feasible_threshold_V=dict(zip(keys, v[:n].tolist())),
                         jump_onset_V=dict(zip(keys, v[n:].tolist())))


def _table2_values(st: Study) -> Table2Peaks:
    peaks, spread = {}, {}
    for th, cases in TABLE2.items():
        p = [peak(st.response(vd, va, float(th)))[0] * 1e6 for vd, va in cases]
        peaks[th] = p
        spread[th] = (max(p) - min(p)) / max(p)
    return Table2Peaks(table2_peaks_um=peaks, table2_spread=spread,
                       fig16_peaks_um={pair_key(vd, va): peak(st.response(vd, va, 0.0))[0] * 1e6
                                       for vd, va in FIG16_CASES})


def _fig18_values(st: Study) -> Fig18Peaks:
    ve = [peak(st.response(v, v, 0.0)) for v in (10.0, 15.0, 20.0)]
    th = [peak(st.response(15.0, 15.0, t)) for t in THETAS_DEG]
    return Fig18Peaks(fig18_ve_peak_um=[p[0] * 1e6 for p in ve], fig18_ve_peak_Omega=[p[1] for p in ve],
                      fig18_theta_peak_um=[p[0] * 1e6 for p in th],
                      fig18_theta_peak_sense_um=[p[2] * 1e6 for p in th])


def _performance_grid(st: Study) -> PerformanceGrid:
    """S, δ_NL, κ and S(T) over V_E × θ (Figs. 20, 21, 23, 24): every (V_E, θ, T) at once on the batched
    engine (:func:`dynamics.analysis.wafer_yield.sensitivity_over_temperature`, equal to
    ``temperature_stability`` point by point; the θ values are its chips, V_D = V_A = V_E its pairs)."""
    ves = [5.0, 10.0, 15.0, 20.0, 25.0] if st.fast else [5.0, 7.5, 10.0, 12.5, 15.0, 17.5, 20.0, 22.5, 25.0]
    ths = list(THETAS_DEG) if st.fast else [-2.0, -1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5, 2.0]
    temps = [240.0, 270.0, 300.0, 330.0, 360.0] if st.fast else list(np.arange(240.0, 361.0, 10.0))
    log.info("report: V_E x theta grid, %d x %d points at %d temperatures", len(ves), len(ths), len(temps))
    out = sensitivity_over_temperature(st.model(), {"theta_deg": np.asarray(ths)}, vd_V=ves, va_V=ves,
                                       temperatures_K=temps, reference_K=300.0)
    i300 = temps.index(300.0)
    S = out["S_m_per_rad_s"]                                    # (θ, T, V_E)
    rel = S / S[:, i300:i300 + 1, :] - 1.0
    with np.errstate(invalid="ignore"):
        kappa = np.where(np.all(np.isfinite(S), axis=1), np.max(np.abs(rel), axis=1), np.nan)
    curves = {pair_key(ve, th): rel[j, :, k].tolist() for k, ve in enumerate(ves) for j, th in enumerate(ths)}
    return PerformanceGrid(VEThetaGrid(VE=ves, theta=ths, T=temps, S=S[:, i300, :].T.tolist(),
                                       dnl=out["nonlinearity"][:, i300, :].T.tolist(), kappa=kappa.T.tolist(),
                                       S_T_change=curves))


def _temperature_values(st: Study) -> TemperatureChecks:
    temps = (240.0, 300.0, 360.0) if st.fast else np.arange(240.0, 361.0, 10.0)
    r = temperature_stability(st.model(), temps, peak=True)
    # How the Table-1 changes depend on the forcing scale (docs/theory/readings.rst, 'Forcing scale') and on
    # ξ = 1/(2Q): the evidence for claim 24's note, at the study's surrogate.
    # 1 = literal N; 1.5 and 2.05 bound the factors that reproduce Figs. 11b/14 (dynamics.averaging.regions),
    # 1.7 and 2.9 those that reproduce the curve topology alone. All of them, and the base with 2Q, in one
    # batched call: each is a "chip" of its own force factor and quality factor.
    factors = sorted({1.0, 1.5, 1.7, 2.0, 2.05, 2.9, float(st.params.force_factor)})
    q = float(st.params.quality_factor)
    chips = {"force_factor": np.array(factors + [float(st.params.force_factor)]),
             "quality_factor": np.array([q] * len(factors) + [2.0 * q])}
    T3 = [240.0, 300.0, 360.0]
    out = sensitivity_over_temperature(GyroscopeModel(st.params, st.stiffness, **TABLE1_OPERATING_POINT), chips,
                                       vd_V=[TABLE1_OPERATING_POINT["vd_V"]], va_V=[TABLE1_OPERATING_POINT["va_V"]],
                                       temperatures_K=T3, reference_K=300.0)
    change = out["A_s_m"][:, :, 0] / out["A_s_m"][:, 1:2, 0] - 1.0          # (chip, T)
    def pair(i: int) -> list[float | None]:          # (240 K, 360 K); None where the sense output is missing
        return [float(c) if math.isfinite(c) else None for c in (change[i, 0], change[i, 2])]

    by_factor = {f"{f:g}": pair(i) for i, f in enumerate(factors)}
    return TemperatureChecks(temperature_table1=r.to_dict(), change_240K=r.change_at_240K,
                             change_360K=r.change_at_360K, kappa_table1=r.kappa,
                             peak_frequency_variation=r.peak_frequency_variation, change_by_force_factor=by_factor,
                             change_xi_half_over_Q=pair(len(factors)))


def _fig19_values(st: Study) -> Fig19Fit:
    res = {angle_key(th): sensitivity(st.model(vd_V=15.0, va_V=15.0, theta_deg=th)) for th in (-1.0, 1.0)}
    return Fig19Fit({k: Fig19Case(S=r.S_m_per_rad_s, dnl=r.nonlinearity, A_s0_m=float(r.A_s_m[0]),
                                  increasing=bool(np.all(np.diff(r.A_s_m) > 0))) for k, r in res.items()},
                    results=list(res.values()))


#: (label, StudyValues record it fills, function computing the record), in the order they run.
COMPUTATIONS: list[tuple[str, str, Callable[[Study], Any]]] = [
    ("stiffness", "stiffness", _stiffness_values),
    ("static pull-in", "static", _static_values),
    ("RK4 check", "time_domain", _rk4_check),
    ("regions", "regions", _region_values),
    ("feasible thresholds", "thresholds", _ray_thresholds),
    ("Table 2 / Fig. 16", "table2", _table2_values),
    ("Fig. 18 peaks", "fig18", _fig18_values),
    ("Fig. 19", "fig19", _fig19_values),
    ("temperature", "temperature", _temperature_values),
    ("V_E x theta grid", "grid", _performance_grid),
]
#: The computations a figure needs when the report is restricted with ``only`` (figure id -> labels).
FIGURE_NEEDS = {"fig19": ("Fig. 19",), "fig20-21-23-24": ("V_E x theta grid",)}
