"""Quasi-static stepped sweeps of the slow flow: stable steady states carried from station to station.

The drive pair (p1, q1) does not depend on the rate ω_z, so it can be carried alone; the sense pair
(p2, q2) is carried on a fixed drive state. At each new parameter value (σ along a frequency sweep, or
ω_z along a rate sweep) a damped Newton solve from the carried state is accepted if it converges to a
stable steady state close by (det J > 0 suffices: the trace of each block is −ξΩ for every state);
otherwise the step is bisected, and if that fails too, the slow flow is integrated in slow time from
the carried state (a jump) and polished by Newton. An amplitude reaching the static pull-in amplitude
X_p ends the sweep (pull-in).

A sweep holds where the averaging does (:func:`dynamics.averaging.validity.check_averaging`): Ω in the
window around resonance, small forcing, damping and Coriolis drive, and a drive below pull-in at the
peak of its AC voltage; a static pull-in amplitude X_p of 0 (no barrier at the DC bias) pulls in at the
first station.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from dynamics.averaging.slowflow import FORCE_LAWS, SlowFlow
from dynamics.averaging.validity import check_averaging, check_omega_window
from dynamics.core.model import GyroscopeModel, NondimParams, nondim_of
from dynamics.core.pullin import pull_in_point
from dynamics.errors import NoBarrierError, ParameterError
from dynamics.jsonio import json_ready
from dynamics.numerics import damped_newton

__all__ = ["QuasiStaticSweep", "slowflow_sweep", "advance_pair", "amplitude_limit_of", "jump_pulls_in", "JUMP_OFFSET",
           "DRIVE", "SENSE"]

log = logging.getLogger(__name__)
Array = NDArray[np.float64]

#: Columns of the drive pair (p1, q1) and of the sense pair (p2, q2) in z = (p1, q1, p2, q2).
DRIVE, SENSE = slice(0, 2), slice(2, 4)
_NEWTON_TOL = 1e-12


def _pair(flow: SlowFlow, z: Array, sigma: float, rows: slice) -> tuple[Array, Array]:
    """Residual S (2,) and Jacobian (2, 2) of one pair with the other pair frozen."""
    if rows.start == 0:
        d = flow.drive_derivatives(z[:2], sigma, order=1)
        return d[0], d[1][:, :2]
    S, J = flow.derivatives(z, sigma, order=1)
    return S[2:], J[2:, 2:4]


def _newton_pair(flow: SlowFlow, z: Array, sigma: float, rows: slice, a_lim: float,
                 max_iter: int = 25) -> Array | None:
    """Stable steady state of one pair by damped Newton from z (steps of at most 0.05), or None
    (diverged, unstable, past a_lim)."""
    def fun(zz: Array, _rows: NDArray[np.intp]) -> tuple[Array, Array]:
        S, J = _pair(flow, zz[0], sigma, rows)
        return S[None], J[None]

    def valid(zz: Array) -> NDArray[np.bool_]:
        return np.array([math.hypot(zz[0, rows.start], zz[0, rows.start + 1]) < a_lim])

    out, ok = damped_newton(fun, z[None], free=rows, max_step=0.05, tol=_NEWTON_TOL, max_iter=max_iter,
                            valid=valid)
    if not ok[0]:
        return None
    _, J = _pair(flow, out[0], sigma, rows)
    return out[0] if np.linalg.det(J) > 0 else None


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
        # A trial stage of RK45 during a jump that pulls in can land far beyond X_p, where the comb force's
        # polynomial overflows (inf, then inf - inf = NaN), or where the stages are finite but so large that
        # the error norm itself overflows. Such a step's error estimate is not finite, so solve_ivp rejects it
        # and shrinks the step: the values are never used, and the warnings are noise.
        with np.errstate(over="ignore", invalid="ignore"):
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


def advance_pair(make: Callable[[float], tuple[SlowFlow, float]], z: Array, lam_from: float,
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
        z_mid, j1 = advance_pair(make, z, lam_from, mid, rows, a_lim, xi, depth + 1)
        if z_mid is None:
            return None, True
        z_end, j2 = advance_pair(make, z_mid, mid, lam_to, rows, a_lim, xi, depth + 1)
        return z_end, j1 or j2
    z_int = _integrate_pair(flow, z, sigma, rows, a_lim, xi)
    return z_int, True


#: Where a sweep's jump from a fold starts: the fold state at Ω_fold·(1 ± JUMP_OFFSET), just past the fold
#: in the sweep's direction (an infinitely slow sweep in the limit; 1e-4 keeps the passage past the
#: fold's ghost, ~π/√(δσ) slow-time units, well inside the integration).
JUMP_OFFSET = 1e-4


def jump_pulls_in(model: GyroscopeModel | NondimParams, z_fold: ArrayLike, sigma_fold: float, direction: str, *,
                  force_law: str = "taylor", amplitude_limit: float | None = None) -> bool:
    """Whether the drive jump of an `direction` ("up"/"down") sweep leaving a fold pulls in.

    The drive slow flow at Ω = Ω_fold·(1 ± :data:`JUMP_OFFSET`) (the sweep a step past the fold) is
    integrated in slow time from the fold state `z_fold` = (p1, q1) until it settles on a steady state
    (no pull-in) or its amplitude reaches X_p (pull-in): the jump transient of a quasi-static sweep.
    """
    if direction not in ("up", "down"):
        raise ParameterError(f"direction must be 'up' or 'down'; got {direction!r}.")
    params = nondim_of(model)
    flow = SlowFlow(params, force_law)
    a_lim = amplitude_limit_of(params, amplitude_limit)
    Om = math.sqrt(1.0 + sigma_fold) * (1.0 + JUMP_OFFSET if direction == "up" else 1.0 - JUMP_OFFSET)
    z = np.zeros(4)
    z[:2] = np.asarray(z_fold, dtype=float)[:2]
    return _integrate_pair(flow, z, Om * Om - 1.0, DRIVE, a_lim, params.xi) is None


def amplitude_limit_of(params: NondimParams, limit: float | None = None) -> float:
    """`limit` if given, else the static pull-in amplitude X_p of `params` (0 without a barrier)."""
    if limit is not None:
        return float(limit)
    try:
        return pull_in_point(params)
    except NoBarrierError:
        return 0.0


@dataclass(frozen=True)
class QuasiStaticSweep:
    """Stable slow-flow steady states along a stepped frequency sweep (non-dimensional inside).

    ``Omega`` (n,) in sweep order, ``z`` (n, 4) = (p1, q1, p2, q2) in units of x0 (NaN rows after a
    pull-in), ``jumped`` (n,) True where the station was reached by a jump (slow-time integration).
    ``success`` is always True (every station ends on a stable state or in pull-in, which ends the
    sweep); it and ``message`` are there as on every solver result.
    """

    direction: str
    Omega: Array
    z: Array
    jumped: NDArray[np.bool_]
    pulled_in: bool
    pull_in_Omega: float | None
    amplitude_limit: float
    x0_m: float
    force_law: str
    success: bool = field(init=False)
    message: str = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "success", True)
        object.__setattr__(self, "message", f"pull-in at Omega={self.pull_in_Omega:.6g}" if self.pulled_in
                           else f"a stable state at each of the {self.Omega.size} stations")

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
        """JSON-able, SI units."""
        return {"schema": "gyrobeam/slowflow-sweep", "schema_version": 1, "direction": self.direction,
                "Omega": self.Omega.tolist(), "A_d_m": json_ready(self.A_d_m), "A_s_m": json_ready(self.A_s_m),
                "jumped": self.jumped.tolist(), "pulled_in": self.pulled_in,
                "pull_in_Omega": self.pull_in_Omega, "pull_in_amplitude_m": self.amplitude_limit * self.x0_m,
                "force_law": self.force_law, "success": self.success, "message": self.message}


def slowflow_sweep(model: GyroscopeModel | NondimParams, Omega: ArrayLike, *, direction: str = "up",
                   sense: bool = True, force_law: str = "taylor", amplitude_limit: float | None = None,
                   initial_state: ArrayLike | None = None) -> QuasiStaticSweep:
    """Quasi-static stepped sweep of the averaged equations (27)–(28) (or their exact-force version).

    Parameters
    ----------
    model : GyroscopeModel or NondimParams
        The operating point; its rate (G) drives the sense pair.
    Omega : array_like
        Distinct drive frequencies Ω = ω/ω_x > 0; traversed increasing (``"up"``) or decreasing.
    sense : bool
        Also carry the sense pair (otherwise it stays at rest; the drive is independent of it).
    amplitude_limit : float, optional
        Pull-in boundary in units of x0 (default: static barrier peak X_p of eq. 22; no barrier at the DC
        bias means pull-in at the first station).
    initial_state : array (4,), optional
        Carried state before the first station (default rest).

    Raises
    ------
    ParameterError
        For an empty or non-positive Ω grid, a bad direction or force law.
    AveragingValidityError
        For Ω outside the averaging's window or a small parameter above its bound
        (:mod:`dynamics.averaging.validity`).
    DrivePullInError
        If the peak of the AC drive leaves no potential well
        (:func:`dynamics.core.pullin.check_drive_below_pull_in`).
    """
    params = nondim_of(model)
    if direction not in ("up", "down"):
        raise ParameterError(f"direction must be 'up' or 'down'; got {direction!r}.")
    if force_law not in FORCE_LAWS:
        raise ParameterError(f"force_law must be one of {list(FORCE_LAWS)}; got {force_law!r}.")
    om = np.unique(np.asarray(Omega, dtype=float).ravel())
    if om.size == 0 or not np.all(np.isfinite(om) & (om > 0)):
        raise ParameterError(f"Omega must be finite values > 0; got {Omega!r}.")
    check_omega_window(float(om[0]), float(om[-1]))
    if direction == "down":
        om = om[::-1]
    flow = SlowFlow(params, force_law)
    a_lim = amplitude_limit_of(params, amplitude_limit)
    if a_lim > 0:                    # (no barrier at the DC bias: pull-in at the first station, below)
        check_averaging(params)
    z = np.zeros(4) if initial_state is None else np.asarray(initial_state, dtype=float).reshape(4).copy()
    Z = np.full((om.size, 4), np.nan)
    jumped = np.zeros(om.size, dtype=bool)
    pull_in_Omega = None
    def make(lam: float) -> tuple[SlowFlow, float]:                 # λ = σ
        return flow, lam

    sigma_prev = float(om[0] ** 2 - 1.0)
    for i, w in enumerate(om):
        sigma = float(w * w - 1.0)
        if a_lim <= 0:
            zd, jd = None, True
        else:
            zd, jd = advance_pair(make, z, sigma_prev, sigma, DRIVE, a_lim, params.xi)
        if zd is not None and sense:
            zd, js = advance_pair(make, zd, sigma_prev, sigma, SENSE, a_lim, params.xi)
            jd = jd or js
        if zd is None:
            pull_in_Omega = float(w)
            jumped[i] = True
            log.info("slow-flow sweep %s: pull-in at Omega=%.5f", direction, w)
            break
        z, Z[i], jumped[i] = zd, zd, jd
        sigma_prev = sigma
    return QuasiStaticSweep(direction, om, Z, jumped, pull_in_Omega is not None, pull_in_Omega, a_lim,
                            float(params.x0_m), force_law)
