"""Design window under process spread: (V_D, V_A) that work for every chip at every temperature.

"Beyond the paper": a wafer has a spread of DRIE inclination θ (e.g. nominal ± 0.5°) and the device
sees a temperature range (240–360 K). A chip (θ, T) is **feasible** at (V_D, V_A) when it is in region
A or B of the paper (Sec. 4.1): a static pull-in barrier exists and neither a quasi-static upward nor
a downward sweep of the drive over the Ω window reaches the pull-in amplitude X_p. That is the
operational meaning of regions C and D (C pulls in after a jump, D on both sweeps), evaluated with the
slow-flow sweeps of :mod:`dynamics.performance` (the drive pair only; it does not depend on ω_z).
The averaging engineer's region classifier (:mod:`dynamics.regions`, transition sets B, H, DL) is the
independent cross-check: :func:`design_window` and :func:`spot_check` classify with it by default
(``classifier="auto"`` or ``"regions"``); the sweep criterion only with ``classifier="sweep"``.

Each chip works at its own 300 K natural frequency, so at T its drive frequency is
Ω = √(K(θ, 300 K)/K(θ, T)) (as in :mod:`dynamics.temperature`). The window's objective is the
worst-case sensitivity min over chips and temperatures of S (eq. 33) at that working frequency.

On the grid, a point is in the window when every sampled chip is feasible; the window drawn is the
union of grid cells whose four corners are in it (a conservative interpolation that the spot checks
test with random interior points and fresh random chips).
"""

from __future__ import annotations

import argparse
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dynamics._cli import _check_freeze_angle, _print, add_stiffness_options
from dynamics.errors import NoBarrierError, ParameterError
from dynamics.model import GyroscopeModel, GyroscopeParameters
from dynamics.performance import DEFAULT_RATES_RAD_PER_S, sense_at_drive_state, sensitivity, slowflow_sweep
from dynamics.pullin import pull_in_point
from dynamics.regions import classify_region

__all__ = ["ChipClass", "classify_chip", "DesignWindow", "design_window", "SpotCheck", "spot_check",
           "region_classifier", "add_subcommands", "DEFAULT_OMEGA_RANGE"]

log = logging.getLogger(__name__)
Array = NDArray[np.float64]

#: Ω window of the feasibility sweeps (the hardening peak reaches Ω ≈ 1.06 at (30, 30) V).
DEFAULT_OMEGA_RANGE = (0.95, 1.15)
_OMEGA_STEP = 2.5e-3


@dataclass(frozen=True)
class ChipClass:
    """Region of one chip at one (V_D, V_A): "A" (no jump), "B" (jump, no pull-in), "C" (pull-in on
    one sweep), "D" (pull-in on both sweeps or no static barrier); S at its working frequency."""

    region: str
    theta_deg: float
    temperature_K: float
    pulled_in_up: bool
    pulled_in_down: bool
    jumped: bool
    S_m_per_rad_s: float | None
    nonlinearity: float | None
    A_d_m: float | None

    @property
    def feasible(self) -> bool:
        return self.region in ("A", "B")


def classify_chip(model: GyroscopeModel, *, omega_range: tuple[float, float] = DEFAULT_OMEGA_RANGE,
                  omega_step: float = _OMEGA_STEP, working_Omega: float | None = None,
                  rates_rad_per_s: ArrayLike | None = DEFAULT_RATES_RAD_PER_S,
                  force_model: str = "taylor") -> ChipClass:
    """Region of `model` by up and down drive sweeps; S at `working_Omega` (default 1) if feasible.

    ``rates_rad_per_s=None`` skips the sensitivity (classification only).
    """
    p = model.nondim
    Om_work = 1.0 if working_Omega is None else float(working_Omega)
    base = dict(theta_deg=model.theta_deg, temperature_K=model.temperature_K)
    try:
        pull_in_point(p)
    except NoBarrierError:
        return ChipClass("D", **base, pulled_in_up=True, pulled_in_down=True, jumped=False,
                         S_m_per_rad_s=None, nonlinearity=None, A_d_m=None)
    grid = np.append(np.arange(omega_range[0], omega_range[1] + 0.5 * omega_step, omega_step), Om_work)
    up = slowflow_sweep(p, grid, direction="up", sense=False, force_model=force_model)
    down = slowflow_sweep(p, grid, direction="down", sense=False, force_model=force_model)
    jumped = bool(up.jumped.any() or down.jumped.any())
    n_pull = int(up.pulled_in) + int(down.pulled_in)
    region = "D" if n_pull == 2 else "C" if n_pull == 1 else "B" if jumped else "A"
    S = dnl = A_d = None
    if region in ("A", "B") and rates_rad_per_s is not None:
        k = int(np.nonzero(up.Omega == Om_work)[0][0])
        r = sense_at_drive_state(model, up.z[k], Omega=Om_work, omega_z_rad_per_s=rates_rad_per_s,
                                 force_model=force_model, amplitude_limit=up.amplitude_limit)
        S, dnl, A_d = r.S_m_per_rad_s, r.nonlinearity, r.A_d_m
    return ChipClass(region, **base, pulled_in_up=up.pulled_in, pulled_in_down=down.pulled_in,
                     jumped=jumped, S_m_per_rad_s=S, nonlinearity=dnl, A_d_m=A_d)


# ---------------------------------------------------------------------------------------------------
# Window on a (V_D, V_A) grid
# ---------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class DesignWindow:
    """Feasibility and worst-case sensitivity on a (V_D, V_A) grid, arrays of shape (n_vd, n_va).

    ``feasible``: every sampled chip in A or B; ``nominal_feasible``: the nominal chip at 300 K only;
    ``worst_S_m_per_rad_s``: min over chips of S (NaN where not feasible); ``failing``: "θ=…, T=…: C"
    for the first chip found outside A ∪ B.
    """

    vd_V: Array
    va_V: Array
    theta_deg: Array
    temperatures_K: Array
    theta_nominal_deg: float
    feasible: NDArray[np.bool_]
    nominal_feasible: NDArray[np.bool_]
    worst_S_m_per_rad_s: Array
    worst_nonlinearity: Array
    failing: list[list[str]]
    best_vd_V: float | None
    best_va_V: float | None
    best_S_m_per_rad_s: float | None
    surrogate: str
    omega_range: tuple[float, float]
    criterion: str
    meta: dict[str, Any] = field(default_factory=dict)

    def inside_cells(self) -> NDArray[np.bool_]:
        """(n_vd − 1, n_va − 1): cells whose four corners are feasible."""
        f = self.feasible
        return f[:-1, :-1] & f[1:, :-1] & f[:-1, 1:] & f[1:, 1:]

    def to_dict(self) -> dict[str, Any]:
        def clean(a: Array) -> list[list[float | None]]:
            return [[float(v) if math.isfinite(v) else None for v in row] for row in a]
        return {"schema": "gyrobeam/design-window", "schema_version": 1,
                "vd_V": self.vd_V.tolist(), "va_V": self.va_V.tolist(), "theta_deg": self.theta_deg.tolist(),
                "temperatures_K": self.temperatures_K.tolist(), "theta_nominal_deg": self.theta_nominal_deg,
                "feasible": self.feasible.tolist(), "nominal_feasible": self.nominal_feasible.tolist(),
                "worst_S_m_per_rad_s": clean(self.worst_S_m_per_rad_s),
                "worst_nonlinearity": clean(self.worst_nonlinearity), "failing": self.failing,
                "best": {"vd_V": self.best_vd_V, "va_V": self.best_va_V,
                         "worst_S_m_per_rad_s": self.best_S_m_per_rad_s},
                "surrogate": self.surrogate, "omega_range": list(self.omega_range),
                "criterion": self.criterion, **self.meta}


def _theta_samples(theta_nominal_deg: float, spread_deg: float, n: int) -> Array:
    if not (spread_deg >= 0 and n >= 1):
        raise ParameterError(f"theta spread must be >= 0 deg and samples >= 1; got {spread_deg!r}, {n!r}.")
    if spread_deg == 0 or n == 1:
        return np.array([float(theta_nominal_deg)])
    return np.linspace(theta_nominal_deg - spread_deg, theta_nominal_deg + spread_deg, max(n, 2))


def design_window(stiffness: Any = "zhang2022", *, theta_nominal_deg: float = 0.0, theta_spread_deg: float = 0.5,
                  theta_samples: int = 3, temperatures_K: Sequence[float] = (240.0, 300.0, 360.0),
                  vd_V: ArrayLike = np.linspace(5.0, 40.0, 8), va_V: ArrayLike = np.linspace(5.0, 40.0, 8),
                  params: GyroscopeParameters | None = None, theta_values_deg: Sequence[float] | None = None,
                  omega_range: tuple[float, float] = DEFAULT_OMEGA_RANGE,
                  rates_rad_per_s: ArrayLike = DEFAULT_RATES_RAD_PER_S, classifier: str = "auto",
                  progress: Callable[[int, int], None] | None = None, extrapolate: bool = False,
                  stiffness_theta_deg: float | None = None) -> DesignWindow:
    """Feasible (V_D, V_A) for every chip θ ∈ nominal ± spread at every temperature, and worst-case S.

    Parameters
    ----------
    stiffness : surrogate or str
        Stiffness provider (``surrogate.load`` reference or object).
    theta_nominal_deg, theta_spread_deg, theta_samples : float, float, int
        The θ spread [deg] is sampled at `theta_samples` equally spaced angles including both ends.
    theta_values_deg : sequence of float, optional
        Explicit chip angles [deg] instead (e.g. quantiles of a measured θ distribution, such as
        μ ± 2σ and μ); overrides the spread.
    temperatures_K : sequence of float
        Temperatures [K] every chip must work at (include the extremes of the range).
    vd_V, va_V : array_like
        Grid of DC bias and AC amplitude [V] (> 0).
    classifier : {"auto", "regions", "sweep"}
        Region classifier: the averaging engineer's :func:`dynamics.regions.classify_region`
        (topology of the continued drive response; "auto" is an alias of "regions") or this module's
        :func:`classify_chip` (pull-in on quasi-static up/down sweeps).
    progress : callable, optional
        ``progress(done, total)`` after each grid point.
    extrapolate, stiffness_theta_deg : bool, float, optional
        As in :class:`GyroscopeModel` (every chip model derives from one base model and keeps them).

    Raises
    ------
    ParameterError
        For a bad spread or voltage grid.
    surrogate.OutOfDomainError
        If a sampled (θ, T) lies outside the surrogate's domain.
    """
    vds = np.asarray(vd_V, dtype=float).ravel()
    vas = np.asarray(va_V, dtype=float).ravel()
    for name, g in (("vd_V", vds), ("va_V", vas)):
        if g.size < 2 or not np.all(np.isfinite(g) & (g > 0)) or np.any(np.diff(g) <= 0):
            raise ParameterError(f"{name} must be an increasing grid of >= 2 voltages > 0; got {g.tolist()!r}.")
    if theta_values_deg is not None:
        thetas = np.unique(np.asarray(theta_values_deg, dtype=float).ravel())
        if thetas.size == 0 or not np.all(np.isfinite(thetas)):
            raise ParameterError(f"theta_values_deg must be finite angles in degrees; got {theta_values_deg!r}.")
    else:
        thetas = _theta_samples(theta_nominal_deg, theta_spread_deg, theta_samples)
    temps = np.asarray(temperatures_K, dtype=float).ravel()
    base = GyroscopeModel(params, stiffness, theta_deg=float(theta_nominal_deg), temperature_K=300.0,
                          vd_V=float(vds[0]), va_V=float(vas[0]), omega_z_rad_per_s=0.0,
                          stiffness_theta_deg=stiffness_theta_deg, extrapolate=extrapolate)
    chips = [(float(theta_nominal_deg), 300.0)] + [(float(th), float(t)) for th in thetas for t in temps
                                                    if not (th == theta_nominal_deg and t == 300.0)]
    # working frequency of each chip: its own ω_x at 300 K
    work = {}
    for th, t in chips:
        m300 = base.with_operating_point(theta_deg=th, temperature_K=300.0)
        mt = base.with_operating_point(theta_deg=th, temperature_K=t)
        work[th, t] = m300.omega_x_rad_per_s / mt.omega_x_rad_per_s
    fails = {c: 0 for c in chips}
    classify, criterion = region_classifier(classifier, omega_range)
    shape = (vds.size, vas.size)
    feasible = np.zeros(shape, dtype=bool)
    nominal = np.zeros(shape, dtype=bool)
    worst_S = np.full(shape, np.nan)
    worst_d = np.full(shape, np.nan)
    failing = [["" for _ in vas] for _ in vds]
    total, done = vds.size * vas.size, 0
    for i, vd in enumerate(vds):
        for j, va in enumerate(vas):
            order = [chips[0]] + sorted(chips[1:], key=lambda c: -fails[c])
            Ss, ds, ok = [], [], True
            for th, t in order:
                m = base.with_operating_point(theta_deg=th, temperature_K=t, vd_V=float(vd), va_V=float(va))
                region = classify(m)
                res = sensitivity(m, Omega=work[th, t], omega_z_rad_per_s=rates_rad_per_s) \
                    if region in ("A", "B") else None
                good = res is not None and res.success
                if (th, t) == chips[0]:
                    nominal[i, j] = good
                if not good:
                    fails[th, t] += 1
                    why = f"region {region}" if res is None else res.message
                    failing[i][j] = f"theta={th:g} deg, T={t:g} K: {why}"
                    ok = False
                    break
                Ss.append(res.S_m_per_rad_s)
                ds.append(res.nonlinearity)
            if ok:
                feasible[i, j] = True
                worst_S[i, j] = min(Ss)
                worst_d[i, j] = max(ds)
            done += 1
            if progress is not None:
                progress(done, total)
            log.info("design window %d/%d: V_D=%g V_A=%g feasible=%s", done, total, vd, va, ok)
    if feasible.any():
        k = np.nanargmax(np.where(feasible, worst_S, -np.inf))
        bi, bj = np.unravel_index(k, shape)
        best = (float(vds[bi]), float(vas[bj]), float(worst_S[bi, bj]))
    else:
        best = (None, None, None)
    return DesignWindow(vd_V=vds, va_V=vas, theta_deg=thetas, temperatures_K=temps,
                        theta_nominal_deg=float(theta_nominal_deg), feasible=feasible, nominal_feasible=nominal,
                        worst_S_m_per_rad_s=worst_S, worst_nonlinearity=worst_d, failing=failing,
                        best_vd_V=best[0], best_va_V=best[1], best_S_m_per_rad_s=best[2],
                        surrogate=base.stiffness_ref, omega_range=tuple(omega_range),
                        criterion=criterion,
                        meta={"theta_spread_deg": float(theta_spread_deg),
                              "force_factor": base.params.force_factor})


# ---------------------------------------------------------------------------------------------------
# Validation by spot checks
# ---------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SpotCheck:
    """Random interior points (must be A/B for random chips) and points just outside the boundary
    (must fail for some sampled chip). Each entry: dict with vd_V, va_V, theta_deg, temperature_K,
    region, passed."""

    inside: list[dict[str, Any]]
    outside: list[dict[str, Any]]
    classifier: str

    @property
    def passed(self) -> bool:
        return all(p["passed"] for p in self.inside) and all(p["passed"] for p in self.outside)

    def to_dict(self) -> dict[str, Any]:
        return {"inside": self.inside, "outside": self.outside, "classifier": self.classifier,
                "passed": self.passed}


def region_classifier(name: str = "auto", omega_range: tuple[float, float] | None = None
                      ) -> tuple[Callable[[GyroscopeModel], str], str]:
    """A function model -> region letter, and its label.

    "regions" (and "auto", its alias): :func:`dynamics.regions.classify_region` (continued drive
    response, window ``dynamics.regions.DEFAULT_WINDOW``); "sweep": :func:`classify_chip` over
    `omega_range`, only when asked for by name (never a silent fallback).
    """
    if name not in ("auto", "regions", "sweep"):
        raise ParameterError(f"classifier must be 'auto', 'regions' or 'sweep'; got {name!r}.")
    if name in ("auto", "regions"):
        return ((lambda m: str(classify_region(m.nondim).region)),
                "dynamics.regions.classify_region (continued drive response)")
    rng = DEFAULT_OMEGA_RANGE if omega_range is None else omega_range
    return ((lambda m: classify_chip(m, omega_range=rng, rates_rad_per_s=None).region),
            "slow-flow up/down drive sweeps: no pull-in (dynamics.design_window.classify_chip)")


def spot_check(window: DesignWindow, stiffness: Any = "zhang2022", *, n_inside: int = 4, n_outside: int = 3,
               chips_per_point: int = 2, seed: int = 0, margin_V: float = 1.0,
               params: GyroscopeParameters | None = None, classifier: str = "auto", extrapolate: bool = False,
               stiffness_theta_deg: float | None = None) -> SpotCheck:
    """Validate `window`: random interior points with random (θ, T) from the spread must be A or B;
    points `margin_V` beyond the bisected boundary (along V_A) must fail for one of the sampled chips.

    The boundary is located per V_D column where the grid changes from feasible to infeasible, by
    bisection in V_A to 0.1 V on the chip that failed there.
    """
    rng = np.random.default_rng(seed)
    classify, label = region_classifier(classifier, window.omega_range)
    base = GyroscopeModel(params, stiffness, theta_deg=window.theta_nominal_deg, vd_V=10.0, va_V=10.0,
                          omega_z_rad_per_s=0.0, stiffness_theta_deg=stiffness_theta_deg, extrapolate=extrapolate)

    def region(th: float, t: float, vd: float, va: float) -> str:
        return classify(base.with_operating_point(theta_deg=th, temperature_K=t, vd_V=vd, va_V=va))

    th_lo, th_hi = float(window.theta_deg.min()), float(window.theta_deg.max())
    t_lo, t_hi = float(window.temperatures_K.min()), float(window.temperatures_K.max())
    inside = []
    cells = np.argwhere(window.inside_cells())
    if cells.size:
        for k in rng.choice(len(cells), size=min(n_inside, len(cells)), replace=False):
            i, j = cells[k]
            vd = float(rng.uniform(window.vd_V[i], window.vd_V[i + 1]))
            va = float(rng.uniform(window.va_V[j], window.va_V[j + 1]))
            for _ in range(chips_per_point):
                th, t = float(rng.uniform(th_lo, th_hi)), float(rng.uniform(t_lo, t_hi))
                r = region(th, t, vd, va)
                inside.append(dict(vd_V=vd, va_V=va, theta_deg=th, temperature_K=t, region=r,
                                   passed=r in ("A", "B")))
    outside = []
    columns = [i for i in range(window.vd_V.size)
               if window.feasible[i].any() and not window.feasible[i].all()]
    for i in (rng.choice(columns, size=min(n_outside, len(columns)), replace=False) if columns else []):
        j = int(np.nonzero(window.feasible[i])[0].max())
        if j + 1 >= window.va_V.size:
            continue
        vd = float(window.vd_V[i])
        lo, hi = float(window.va_V[j]), float(window.va_V[j + 1])
        th_f, t_f = _parse_failing(window.failing[i][j + 1], window)
        while hi - lo > 0.1:
            mid = 0.5 * (lo + hi)
            if region(th_f, t_f, vd, mid) in ("A", "B"):
                lo = mid
            else:
                hi = mid
        va = hi + margin_V
        chips = [(th_f, t_f)] + [(th, t) for th in (th_lo, th_hi) for t in (t_lo, t_hi)]
        regions = [region(th, t, vd, va) for th, t in chips]
        outside.append(dict(vd_V=vd, va_V=va, boundary_va_V=0.5 * (lo + hi), chips=[list(c) for c in chips],
                            regions=regions, passed=any(r not in ("A", "B") for r in regions)))
    return SpotCheck(inside, outside, label)


def _parse_failing(text: str, window: DesignWindow) -> tuple[float, float]:
    try:
        a, b = text.split(":")[0].split(",")
        return float(a.split("=")[1].split()[0]), float(b.split("=")[1].split()[0])
    except (IndexError, ValueError):
        return float(window.theta_deg.max()), float(window.temperatures_K.max())


# ---------------------------------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------------------------------

def _cmd_design_window(args: argparse.Namespace) -> int:
    import surrogate

    if args.points < 2:
        raise ParameterError(f"--points must be >= 2; got {args.points!r}.")
    log.setLevel(logging.INFO)             # one progress line per grid point on stderr
    stiffness = surrogate.load(args.surrogate, store=args.store)
    if args.freeze_stiffness_at is not None:
        _check_freeze_angle(stiffness, args.freeze_stiffness_at, args.extrapolate)
    model_opts = dict(params=GyroscopeParameters(force_factor=args.force_factor), extrapolate=args.extrapolate,
                      stiffness_theta_deg=args.freeze_stiffness_at)
    temps = np.linspace(args.t_min, args.t_max, args.t_samples) if args.t_samples > 1 else np.array([args.t_min])
    win = design_window(stiffness, theta_nominal_deg=args.theta, theta_spread_deg=args.theta_spread,
                        theta_samples=args.theta_samples, temperatures_K=temps, theta_values_deg=args.theta_values,
                        vd_V=np.linspace(*args.vd_range, args.points), va_V=np.linspace(*args.va_range, args.points),
                        **model_opts)
    data = win.to_dict()
    if args.spot_checks > 0:
        chk = spot_check(win, stiffness, n_inside=args.spot_checks, n_outside=args.spot_checks, **model_opts)
        data["spot_check"] = chk.to_dict()
    else:
        chk = None
    if args.plot is not None:
        from dynamics.plots_report import design_window_plot, save_png

        data["plot"] = str(save_png(design_window_plot(win, chk), args.plot))
    if args.json:
        _print(data, True)
    else:
        print(f"feasible grid points: {int(win.feasible.sum())}/{win.feasible.size} "
              f"(nominal chip alone: {int(win.nominal_feasible.sum())})")
        if win.best_vd_V is not None:
            print(f"best: V_D = {win.best_vd_V:g} V, V_A = {win.best_va_V:g} V, worst-case S = "
                  f"{win.best_S_m_per_rad_s:.4e} m/(rad/s)")
        if chk is not None:
            print(f"spot checks ({chk.classifier}): {'passed' if chk.passed else 'FAILED'}")
    return 0 if win.best_vd_V is not None and (chk is None or chk.passed) else 1


def add_subcommands(subparsers: Any) -> None:
    """Register ``design-window`` on the dynamics CLI."""
    p = subparsers.add_parser("design-window", help="(V_D, V_A) keeping every chip of a θ spread in regions "
                                                    "A/B at every temperature; max worst-case S")
    p.add_argument("--theta", type=float, default=0.0, help="nominal inclination in degrees (default 0)")
    p.add_argument("--theta-spread", type=float, default=0.5, help="± spread in degrees (default 0.5)")
    p.add_argument("--theta-samples", type=int, default=3, help="angles sampled over the spread (default 3)")
    p.add_argument("--theta-values", type=float, nargs="+", default=None, metavar="DEG",
                   help="explicit chip angles (e.g. quantiles of a θ distribution); overrides the spread")
    p.add_argument("--t-min", type=float, default=240.0, help="lowest temperature in K (default 240)")
    p.add_argument("--t-max", type=float, default=360.0, help="highest temperature in K (default 360)")
    p.add_argument("--t-samples", type=int, default=3, help="temperatures sampled (default 3)")
    p.add_argument("--vd-range", type=float, nargs=2, default=(5.0, 40.0), metavar=("LO", "HI"),
                   help="V_D grid range in volts (default 5 40)")
    p.add_argument("--va-range", type=float, nargs=2, default=(5.0, 40.0), metavar=("LO", "HI"),
                   help="V_A grid range in volts (default 5 40)")
    p.add_argument("--points", type=int, default=8, help="grid points per axis (default 8)")
    p.add_argument("--spot-checks", type=int, default=3, help="random interior / boundary checks (default 3)")
    add_stiffness_options(p)
    p.add_argument("--plot", type=Path, default=None, metavar="PNG", help="also save the window plot")
    p.add_argument("--json", action="store_true", help="print the full result as JSON")
    p.set_defaults(func=_cmd_design_window)
