"""Sensitivity S and nonlinearity δ_NL of the gyroscope (paper Sec. 4.2, eqs. 33–34).

The working point is a steady state of the averaged 4-D slow flow (:class:`dynamics.slowflow.SlowFlow`)
at a fixed drive frequency Ω (Ω = 1 is the mechanical natural frequency ω_x):

* the **drive** pair (p1, q1) does not depend on the rate ω_z, so it is found once by a quasi-static
  stepped sweep of the slow flow from a low frequency up to Ω (``direction="up"``, the way the drive is
  brought to its working frequency; ``"down"`` comes from above). Each station is a Newton solve from
  the carried state, accepted only if it is stable (det J > 0 suffices: the trace is −ξΩ for every state);
  otherwise the slow flow is integrated in slow time from the carried state (a jump) and polished by
  Newton. A drive amplitude reaching the static pull-in amplitude X_p ends the sweep (pull-in).
* the **sense** pair is then continued in ω_z from ω_z = 0 (where A2 = 0 exactly) through the rate
  grid, with the same Newton-or-integrate rule, G = 2 m_p ω_z/(M ω_x).

S is the least-squares slope through the origin of A_s(ω_z) (eq. 33), δ_NL = max|A_s − S ω_z| /
max(S ω_z) (eq. 34). Amplitudes are first-harmonic amplitudes in metres (A·x0).
"""

from __future__ import annotations

import argparse
import logging
import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from dynamics._cli import _add_operating_point, _print, build_model_from_args
from dynamics.errors import NoBarrierError, ParameterError
from dynamics.model import GyroscopeModel, NondimParams
from dynamics.pullin import pull_in_point
from dynamics.slowflow import FORCE_MODELS, SlowFlow

__all__ = ["QuasiStaticSweep", "SensitivityResult", "slowflow_sweep", "sensitivity", "fit_sensitivity",
           "coriolis_gain_per_rate", "check_drive_amplitude", "sense_at_drive_state", "add_subcommands", "DEFAULT_RATES_RAD_PER_S", "DEFAULT_OMEGA_STEP"]

log = logging.getLogger(__name__)
Array = NDArray[np.float64]

#: Rate grid of Figs. 19–21: ω_z = 0 … 50 rad/s (eq. 33).
DEFAULT_RATES_RAD_PER_S = np.linspace(0.0, 50.0, 11)
#: Station spacing in Ω of the quasi-static sweeps (the half-power bandwidth is ξ = 1/Q ≈ 8.6e-3).
DEFAULT_OMEGA_STEP = 1e-3
_NEWTON_TOL = 1e-12


# ---------------------------------------------------------------------------------------------------
# Steady states of one oscillator pair (drive rows 0:2 or sense rows 2:4)
# ---------------------------------------------------------------------------------------------------

def _pair(flow: SlowFlow, z: Array, sigma: float, rows: slice) -> tuple[Array, Array]:
    """Residual S (2,) and Jacobian (2, 2) of one pair with the other pair frozen."""
    if rows.start == 0:
        d = flow.drive_derivatives(z[:2], sigma, order=1)
        return d[0], d[1][:, :2]
    S, J = flow.derivatives(z, sigma, order=1)
    return S[2:], J[2:, 2:4]


def _newton_pair(flow: SlowFlow, z: Array, sigma: float, rows: slice, a_lim: float,
                 max_iter: int = 25) -> Array | None:
    """Stable steady state of one pair by Newton from z, or None (diverged, unstable, past a_lim)."""
    z = z.copy()
    for _ in range(max_iter):
        S, J = _pair(flow, z, sigma, rows)
        try:
            dz = np.linalg.solve(J, -S)
        except np.linalg.LinAlgError:
            return None
        step = float(np.max(np.abs(dz)))
        z[rows] += dz * min(1.0, 0.05 / step) if step > 0 else 0.0
        if not np.all(np.isfinite(z)) or math.hypot(z[rows.start], z[rows.start + 1]) >= a_lim:
            return None
        if step < _NEWTON_TOL:
            S, J = _pair(flow, z, sigma, rows)
            return z if np.linalg.det(J) > 0 else None
    return None


def _integrate_pair(flow: SlowFlow, z: Array, sigma: float, rows: slice, a_lim: float,
                    xi: float) -> Array | None:
    """Integrate one pair of the slow flow in slow time from z until it settles; None on pull-in."""
    Om = math.sqrt(1.0 + sigma)
    base = z.copy()

    def rhs(_t: float, y: Array) -> Array:
        base[rows] = y
        return _pair(flow, base, sigma, rows)[0] / Om

    def hit(_t: float, y: Array) -> float:
        return math.hypot(y[0], y[1]) - a_lim
    hit.terminal = True  # type: ignore[attr-defined]

    y = z[rows].copy()
    chunk = 40.0 / xi                                   # ~20 slow-time constants 2/ξ
    out = z.copy()
    for _ in range(60):
        # loose tolerances are enough to reach the attractor's basin; Newton polishes the end state
        sol = solve_ivp(rhs, (0.0, chunk), y, method="RK45", rtol=1e-6, atol=1e-9, events=hit)
        if sol.status == 1:
            return None
        y = sol.y[:, -1]
        out[rows] = y
        if float(np.max(np.abs(rhs(0.0, y)))) < 1e-5:
            polished = _newton_pair(flow, out, sigma, rows, a_lim)
            if polished is not None and math.hypot(*(polished[rows] - y)) < 1e-3:
                return polished
    log.warning("slow flow did not settle at sigma=%.6g within %d slow-time units; keeping the last "
                "state (|z'| = %.2e)", sigma, int(60 * chunk), float(np.max(np.abs(rhs(0.0, y)))))
    return out


def _advance_pair(make: Callable[[float], tuple[SlowFlow, float]], z: Array, lam_from: float,
                  lam_to: float, rows: slice, a_lim: float, xi: float,
                  depth: int = 0) -> tuple[Array | None, bool]:
    """Carry the stable steady state of one pair from parameter lam_from to lam_to.

    ``make(lam) -> (flow, sigma)``. Newton from the carried state is accepted if it converges to a
    stable steady state close by; otherwise the step is bisected (up to 4 levels, so steep but continuous
    parts of a branch are followed) and, if that fails too, the slow flow is integrated in slow time
    (a jump). Returns (state or None on pull-in, jumped).
    """
    flow, sigma = make(lam_to)
    z_new = _newton_pair(flow, z, sigma, rows, a_lim)
    if z_new is not None and math.hypot(*(z_new[rows] - z[rows])) < 0.05:
        return z_new, False
    if depth < 4:
        mid = 0.5 * (lam_from + lam_to)
        z_mid, j1 = _advance_pair(make, z, lam_from, mid, rows, a_lim, xi, depth + 1)
        if z_mid is None:
            return None, True
        z_end, j2 = _advance_pair(make, z_mid, mid, lam_to, rows, a_lim, xi, depth + 1)
        return z_end, j1 or j2
    z_int = _integrate_pair(flow, z, sigma, rows, a_lim, xi)
    return z_int, True


def _amplitude_limit(params: NondimParams, amplitude_limit: float | None) -> float:
    if amplitude_limit is not None:
        return float(amplitude_limit)
    try:
        return pull_in_point(params)
    except NoBarrierError:
        return 0.0


# ---------------------------------------------------------------------------------------------------
# Quasi-static sweep of the slow flow
# ---------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class QuasiStaticSweep:
    """Stable slow-flow steady states along a stepped frequency sweep (non-dimensional inside).

    ``Omega`` (n,) in sweep order, ``z`` (n, 4) = (p1, q1, p2, q2) in units of x0 (NaN rows after a
    pull-in), ``jumped`` (n,) True where the station was reached by a jump (slow-time integration).
    """

    direction: str
    Omega: Array
    z: Array
    jumped: NDArray[np.bool_]
    pulled_in: bool
    pull_in_Omega: float | None
    amplitude_limit: float
    x0_m: float
    force_model: str

    @property
    def A_d(self) -> Array:
        return np.hypot(self.z[:, 0], self.z[:, 1])

    @property
    def A_s(self) -> Array:
        return np.hypot(self.z[:, 2], self.z[:, 3])

    @property
    def A_d_m(self) -> Array:
        return self.A_d * self.x0_m

    @property
    def A_s_m(self) -> Array:
        return self.A_s * self.x0_m

    def to_dict(self) -> dict[str, Any]:
        def clean(a: Array) -> list[float | None]:
            return [float(v) if math.isfinite(v) else None for v in a]
        return {"schema": "gyrobeam/slowflow-sweep", "schema_version": 1, "direction": self.direction,
                "Omega": self.Omega.tolist(), "A_d_m": clean(self.A_d_m), "A_s_m": clean(self.A_s_m),
                "jumped": self.jumped.tolist(), "pulled_in": self.pulled_in,
                "pull_in_Omega": self.pull_in_Omega, "pull_in_amplitude_m": self.amplitude_limit * self.x0_m,
                "force_model": self.force_model}


def slowflow_sweep(params: NondimParams, Omega: ArrayLike, *, direction: str = "up", sense: bool = True,
                   force_model: str = "taylor", amplitude_limit: float | None = None,
                   initial_state: ArrayLike | None = None) -> QuasiStaticSweep:
    """Quasi-static stepped sweep of the averaged equations (27)–(28) (or their exact-force version).

    Parameters
    ----------
    params : NondimParams
        Non-dimensional model; its G (rate) drives the sense pair.
    Omega : array_like
        Distinct drive frequencies Ω = ω/ω_x > 0; traversed increasing (``"up"``) or decreasing.
    sense : bool
        Also carry the sense pair (otherwise it stays at rest; the drive is independent of it).
    amplitude_limit : float, optional
        Pull-in boundary in units of x0 (default: static barrier peak X_p of eq. 22; no barrier means
        immediate pull-in).
    initial_state : array (4,), optional
        Carried state before the first station (default rest).

    Raises
    ------
    ParameterError
        For an empty or non-positive Ω grid, a bad direction or force model.
    """
    if direction not in ("up", "down"):
        raise ParameterError(f"direction must be 'up' or 'down'; got {direction!r}.")
    if force_model not in FORCE_MODELS:
        raise ParameterError(f"force_model must be one of {list(FORCE_MODELS)}; got {force_model!r}.")
    om = np.unique(np.asarray(Omega, dtype=float).ravel())
    if om.size == 0 or not np.all(np.isfinite(om) & (om > 0)):
        raise ParameterError(f"Omega must be finite values > 0; got {Omega!r}.")
    if direction == "down":
        om = om[::-1]
    flow = SlowFlow(params, force_model)
    a_lim = _amplitude_limit(params, amplitude_limit)
    z = np.zeros(4) if initial_state is None else np.asarray(initial_state, dtype=float).reshape(4).copy()
    Z = np.full((om.size, 4), np.nan)
    jumped = np.zeros(om.size, dtype=bool)
    pull_in_Omega = None
    make = lambda lam: (flow, lam)                                   # noqa: E731  (λ = σ)
    sigma_prev = float(om[0] ** 2 - 1.0)
    for i, w in enumerate(om):
        sigma = float(w * w - 1.0)
        if a_lim <= 0:
            zd, jd = None, True
        else:
            zd, jd = _advance_pair(make, z, sigma_prev, sigma, slice(0, 2), a_lim, params.xi)
        if zd is not None and sense:
            zd, js = _advance_pair(make, zd, sigma_prev, sigma, slice(2, 4), a_lim, params.xi)
            jd = jd or js
        if zd is None:
            pull_in_Omega = float(w)
            jumped[i] = True
            log.info("slow-flow sweep %s: pull-in at Omega=%.5f", direction, w)
            break
        z, Z[i], jumped[i] = zd, zd, jd
        sigma_prev = sigma
    return QuasiStaticSweep(direction, om, Z, jumped, pull_in_Omega is not None, pull_in_Omega, a_lim,
                            float(params.x0_m), force_model)


# ---------------------------------------------------------------------------------------------------
# Sensitivity
# ---------------------------------------------------------------------------------------------------

def fit_sensitivity(omega_z_rad_per_s: ArrayLike, A_s_m: ArrayLike) -> tuple[float, float]:
    """(S [m/(rad/s)], δ_NL) from eq. (33) (LSQ through the origin) and eq. (34)."""
    w = np.asarray(omega_z_rad_per_s, dtype=float)
    a = np.asarray(A_s_m, dtype=float)
    den = float(np.sum(w * w))
    if den <= 0 or not np.all(np.isfinite(a)):
        raise ParameterError("sensitivity fit needs finite amplitudes and at least one rate != 0.")
    S = float(np.sum(a * w) / den)
    line = S * w
    scale = float(np.max(np.abs(line)))
    if not (math.isfinite(scale) and scale > 0):
        raise ParameterError(f"sensitivity fit needs a nonzero fitted output max|S*omega_z| > 0 to define "
                             f"the nonlinearity (eq. 34); got S={S!r} (zero sense amplitude at every rate).")
    return S, float(np.max(np.abs(a - line)) / scale)


def check_drive_amplitude(model: GyroscopeModel, what: str = "sensitivity") -> None:
    """Refuse V_A <= 0: without an AC drive the drive mass is static, there is no Coriolis force and so
    no sense output (S = 0 and the nonlinearity δ_NL of eq. 34 is 0/0)."""
    if not model.va_V > 0:
        raise ParameterError(f"The {what} analysis needs an AC drive amplitude va_V > 0 (--va); got "
                             f"va_V={model.va_V!r}. With no AC drive the drive mode does not oscillate, so "
                             "there is no Coriolis force and no sense output to measure.")


def coriolis_gain_per_rate(model: GyroscopeModel) -> float:
    """dG/dω_z = 2 m_p/(M ω_x) in s/rad (eq. 18)."""
    return 2.0 * model.params.proof_mass_kg / (model.M_kg * model.omega_x_rad_per_s)


@dataclass(frozen=True)
class SensitivityResult:
    """Sense amplitude versus rate at one working point, with S and δ_NL (eqs. 33–34).

    ``S_m_per_rad_s`` and ``nonlinearity`` are None when the drive pulled in before the working
    frequency (``success`` False, reason in ``message``).
    """

    theta_deg: float
    temperature_K: float
    vd_V: float
    va_V: float
    Omega: float
    drive_omega_rad_per_s: float
    omega_z_rad_per_s: Array
    A_s_m: Array
    A_d_m: float
    S_m_per_rad_s: float | None
    nonlinearity: float | None
    direction: str
    force_model: str
    surrogate: str
    success: bool
    message: str
    drive_jumped: bool = False
    meta: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"schema": "gyrobeam/sensitivity", "schema_version": 1, "theta_deg": self.theta_deg,
                "temperature_K": self.temperature_K, "vd_V": self.vd_V, "va_V": self.va_V,
                "Omega": self.Omega, "drive_omega_rad_per_s": self.drive_omega_rad_per_s,
                "omega_z_rad_per_s": self.omega_z_rad_per_s.tolist(),
                "A_s_m": [float(v) if math.isfinite(v) else None for v in self.A_s_m],
                "A_d_m": self.A_d_m if math.isfinite(self.A_d_m) else None,
                "S_m_per_rad_s": self.S_m_per_rad_s, "S_nm_per_deg_s": (
                    None if self.S_m_per_rad_s is None else self.S_m_per_rad_s * 1e9 * math.pi / 180.0),
                "nonlinearity": self.nonlinearity, "direction": self.direction,
                "force_model": self.force_model, "surrogate": self.surrogate,
                "drive_jumped": self.drive_jumped, "success": self.success, "message": self.message,
                **self.meta}


def _check_rates(rates: ArrayLike) -> Array:
    w = np.asarray(rates, dtype=float).ravel()
    if w.size < 2 or not np.all(np.isfinite(w)) or np.any(w < 0) or np.any(np.diff(w) <= 0) or w[-1] <= 0:
        raise ParameterError(f"omega_z_rad_per_s must be an increasing grid of >= 2 rates >= 0 with a "
                             f"positive maximum; got {rates!r}.")
    return w


def sensitivity(model: GyroscopeModel, *, Omega: float = 1.0,
                omega_z_rad_per_s: ArrayLike = DEFAULT_RATES_RAD_PER_S, direction: str = "up",
                force_model: str = "taylor", omega_step: float = DEFAULT_OMEGA_STEP,
                sweep_span: float = 0.1) -> SensitivityResult:
    """A_s(ω_z) at drive frequency Ω·ω_x of `model` and the fitted S and δ_NL.

    Parameters
    ----------
    model : GyroscopeModel
        Operating point (θ, T, V_D, V_A); its own ω_z is ignored (the rate grid replaces it).
    Omega : float
        Drive frequency in units of the model's ω_x (1 = mechanical natural frequency; the
        temperature analysis passes ω_x(θ, 300 K)/ω_x(θ, T)).
    omega_z_rad_per_s : array_like
        Increasing rate grid in rad/s (default 0…50, 11 points).
    direction : {"up", "down"}
        The drive reaches Ω by a quasi-static sweep from Ω − sweep_span (up) or Ω + sweep_span (down).
    omega_step : float
        Station spacing of that sweep in Ω.

    Raises
    ------
    ParameterError
        For va_V <= 0 (no AC drive: no Coriolis output), a bad Ω, Ω step or rate grid.
    """
    check_drive_amplitude(model)
    if not (math.isfinite(Omega) and Omega > 0):
        raise ParameterError(f"Omega must be finite and > 0; got {Omega!r}.")
    if not (0 < omega_step <= 0.05):
        raise ParameterError(f"omega_step must be in (0, 0.05]; got {omega_step!r}.")
    rates = _check_rates(omega_z_rad_per_s)
    p = model.nondim.replace(G=0.0)
    start = Omega - sweep_span if direction == "up" else Omega + sweep_span
    n = max(2, int(math.ceil(sweep_span / omega_step)) + 1)
    grid = np.linspace(max(start, 0.05), Omega, n)
    drive = slowflow_sweep(p, grid, direction=direction, sense=False, force_model=force_model)
    common = dict(theta_deg=model.theta_deg, temperature_K=model.temperature_K, vd_V=model.vd_V,
                  va_V=model.va_V, Omega=float(Omega),
                  drive_omega_rad_per_s=float(Omega * model.omega_x_rad_per_s), omega_z_rad_per_s=rates,
                  direction=direction, force_model=force_model, surrogate=model.stiffness_ref)
    if drive.pulled_in:
        return SensitivityResult(**common, A_s_m=np.full(rates.size, np.nan), A_d_m=math.nan,
                                 S_m_per_rad_s=None, nonlinearity=None, success=False,
                                 message=f"drive pulled in at Omega={drive.pull_in_Omega:.5f} on the "
                                         f"{direction} sweep to the working frequency", drive_jumped=True)
    return sense_at_drive_state(model, drive.z[-1], Omega=Omega, omega_z_rad_per_s=rates,
                                direction=direction, force_model=force_model,
                                amplitude_limit=drive.amplitude_limit,
                                drive_jumped=bool(drive.jumped.any()))


def sense_at_drive_state(model: GyroscopeModel, drive_state: ArrayLike, *, Omega: float,
                         omega_z_rad_per_s: ArrayLike = DEFAULT_RATES_RAD_PER_S, direction: str = "up",
                         force_model: str = "taylor", amplitude_limit: float | None = None,
                         drive_jumped: bool = False) -> SensitivityResult:
    """Sense response versus rate for a given drive steady state (p1, q1[, …]) at Ω; S and δ_NL.

    The sense pair is continued in ω_z from ω_z = 0 (A2 = 0 exactly) through the rate grid.
    Raises ParameterError for va_V <= 0 (see :func:`check_drive_amplitude`).
    """
    check_drive_amplitude(model)
    rates = _check_rates(omega_z_rad_per_s)
    p = model.nondim.replace(G=0.0)
    z = np.zeros(4)
    z[:2] = np.asarray(drive_state, dtype=float).ravel()[:2]
    common = dict(theta_deg=model.theta_deg, temperature_K=model.temperature_K, vd_V=model.vd_V,
                  va_V=model.va_V, Omega=float(Omega),
                  drive_omega_rad_per_s=float(Omega * model.omega_x_rad_per_s), omega_z_rad_per_s=rates,
                  direction=direction, force_model=force_model, surrogate=model.stiffness_ref,
                  drive_jumped=drive_jumped)
    A_d_m = float(math.hypot(z[0], z[1]) * p.x0_m)
    g_rate = coriolis_gain_per_rate(model)
    a_lim = _amplitude_limit(p, amplitude_limit)
    sigma = float(Omega**2 - 1.0)
    amps = np.full(rates.size, np.nan)
    message = "ok"
    flows: dict[float, SlowFlow] = {}

    def make(rate: float) -> tuple[SlowFlow, float]:
        if rate not in flows:
            flows[rate] = SlowFlow(p.replace(G=g_rate * rate), force_model)
        return flows[rate], sigma

    rate_prev = 0.0
    for i, w in enumerate(rates):
        z_new, _ = _advance_pair(make, z, rate_prev, float(w), slice(2, 4), a_lim, p.xi)
        if z_new is None:
            message = f"sense pulled in at omega_z={w:g} rad/s"
            break
        z, rate_prev = z_new, float(w)
        amps[i] = math.hypot(z[2], z[3]) * p.x0_m
    if not np.all(np.isfinite(amps)):
        return SensitivityResult(**common, A_s_m=amps, A_d_m=A_d_m, S_m_per_rad_s=None, nonlinearity=None,
                                 success=False, message=message)
    S, dnl = fit_sensitivity(rates, amps)
    return SensitivityResult(**common, A_s_m=amps, A_d_m=A_d_m, S_m_per_rad_s=S, nonlinearity=dnl,
                             success=True, message=message)


# ---------------------------------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------------------------------

def add_model_arguments(p: argparse.ArgumentParser, *, temperature: bool = True) -> None:
    """The options of this module's and :mod:`dynamics.temperature`'s subcommands: the one operating-point
    builder of :mod:`dynamics._cli` (``--vd --va --theta [--temperature] --surrogate --store
    --force-factor --freeze-stiffness-at --extrapolate``; no ``--omega-z``: the rate grid replaces it)
    plus ``--force-model`` and ``--json``."""
    _add_operating_point(p, va=True, temperature=temperature, omega_z=False)
    p.add_argument("--force-model", choices=FORCE_MODELS, default="taylor",
                   help="averaged forces: sextic Taylor (paper, default) or exact")
    p.add_argument("--json", action="store_true", help="print the full result as JSON")


def _cmd_sensitivity(args: argparse.Namespace) -> int:
    if args.rate_max <= 0 or args.rate_points < 2:
        raise ParameterError(f"--rate-max must be > 0 and --rate-points >= 2; got {args.rate_max!r}, "
                             f"{args.rate_points!r}.")
    model = build_model_from_args(args)
    res = sensitivity(model, Omega=args.omega, omega_z_rad_per_s=np.linspace(0, args.rate_max, args.rate_points),
                      direction=args.direction, force_model=args.force_model)
    if args.json:
        _print(res.to_dict(), True)
    elif res.success:
        print(f"S = {res.S_m_per_rad_s:.6e} m/(rad/s)  delta_NL = {res.nonlinearity:.4%}  "
              f"A_d = {res.A_d_m * 1e6:.3f} um  (theta={res.theta_deg:g} deg, T={res.temperature_K:g} K, "
              f"V_D={res.vd_V:g} V, V_A={res.va_V:g} V, {res.surrogate})")
    else:
        print(f"no sensitivity: {res.message}")
    return 0 if res.success else 1


def add_subcommands(subparsers: Any) -> None:
    """Register ``sensitivity`` on the dynamics CLI."""
    p = subparsers.add_parser("sensitivity", help="sense amplitude vs rate at the working frequency: S, "
                                                  "nonlinearity (eqs. 33-34)")
    add_model_arguments(p)
    p.add_argument("--omega", type=float, default=1.0, help="drive frequency / omega_x (default 1)")
    p.add_argument("--rate-max", type=float, default=50.0, help="largest rate in rad/s (default 50)")
    p.add_argument("--rate-points", type=int, default=11, help="rate grid points (default 11)")
    p.add_argument("--direction", choices=("up", "down"), default="up",
                   help="how the drive reaches the working frequency (default up)")
    p.set_defaults(func=_cmd_sensitivity)
