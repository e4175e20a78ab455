"""Frequency-response curves of the averaged gyroscope by pseudo-arclength continuation in σ.

Steady states of the slow flow (:mod:`dynamics.slowflow`) solve S(z, σ) = 0 with z = (p1, q1, p2, q2)
and Ω² = 1 + σ. :func:`pseudo_arclength` follows such a curve y = (z, σ) with

* the tangent from the null space of the n×(n+1) Jacobian [S_z | S_σ] (bordered solve, oriented
  along the previous tangent; SVD at the start),
* a bordered Newton corrector on {S = 0, t·(y − y_pred) = 0},
* adaptive steps (grown on fast convergence, halved on failure or on a turn sharper than
  ``max_turn_rad``),
* folds detected by a sign change of the σ-component of the tangent and located by a secant
  (Illinois) iteration in arclength to |t_σ| < 1e-9.

:func:`frequency_response` assembles the whole picture over a window of Ω: the branch through the
small-amplitude linear solution at both window ends, multistart (vectorised Newton from a grid of
drive and sense amplitudes and phases) for branches not connected to it, stability from the
eigenvalues of the slow-flow Jacobian S_z/Ω (a Hopf flag when a complex pair crosses; none can, since
each diagonal block has trace −ξΩ), and termination at the pull-in boundary A1 = X_p or A2 = X_p.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from dynamics.errors import ContinuationError, DynamicsError
from dynamics.pullin import pull_in_point
from dynamics.slowflow import SlowFlow

__all__ = [
    "ContinuationOptions",
    "Fold",
    "FrequencyResponse",
    "ResponseBranch",
    "frequency_response",
    "add_subcommands",
    "pseudo_arclength",
    "steady_states_at",
]

log = logging.getLogger(__name__)
Array = NDArray[np.float64]
Residual = Callable[[Array], tuple[Array, Array]]


# ---------------------------------------------------------------------------------------------------
# Generic pseudo-arclength continuation
# ---------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ContinuationOptions:
    """Step control of :func:`pseudo_arclength` (lengths in the units of y)."""

    ds_initial: float = 2e-3
    ds_min: float = 1e-8
    ds_max: float = 2.5e-2
    max_steps: int = 4000
    newton_tol: float = 1e-7
    newton_max_iter: int = 8
    max_turn_rad: float = 0.2

    def __post_init__(self) -> None:
        if not (0 < self.ds_min <= self.ds_initial <= self.ds_max):
            raise DynamicsError(f"ContinuationOptions need 0 < ds_min <= ds_initial <= ds_max; got "
                                f"{self.ds_min!r}, {self.ds_initial!r}, {self.ds_max!r}.")


class _OutsideDomain(Exception):
    """A trial point where the residual is undefined (e.g. Ω² = 1 + σ ≤ 0); the corrector rejects it."""


@dataclass
class _Curve:
    y: list[Array] = field(default_factory=list)
    t: list[Array] = field(default_factory=list)
    reason: str = ""


def _tangent(J: Array, t_prev: Array | None) -> Array:
    """Unit null vector of J (n×(n+1)), oriented along t_prev (or with positive last entry)."""
    if t_prev is None:
        t = np.linalg.svd(J)[2][-1]
        return t if t[-1] >= 0 else -t
    B = np.vstack([J, t_prev])
    rhs = np.zeros(J.shape[0] + 1)
    rhs[-1] = 1.0
    t = np.linalg.solve(B, rhs)
    return t / np.linalg.norm(t)


def _correct(fun: Residual, y_pred: Array, t: Array, tol: float, max_iter: int) -> tuple[Array, Array, int] | None:
    """Bordered Newton on {F(y) = 0, t·(y − y_pred) = 0}; returns (y, J, iterations) or None.

    Converged when the Newton step is below `tol` (then, by quadratic convergence, y is accurate to
    ~tol²); J is the Jacobian of the last iteration, evaluated within `tol` of y.
    """
    y = y_pred.copy()
    for it in range(1, max_iter + 1):
        try:
            F, J = fun(y)
        except _OutsideDomain:          # a diverging iterate left the physical domain: no solution here
            return None
        if not (np.all(np.isfinite(F)) and np.all(np.isfinite(J))):
            return None
        B = np.vstack([J, t])
        r = np.append(F, t @ (y - y_pred))
        try:
            dy = np.linalg.solve(B, -r)
        except np.linalg.LinAlgError:
            return None
        y = y + dy
        if np.max(np.abs(dy)) < tol:
            return y, J, it
    return None


def _point_at(fun: Residual, y0: Array, t0: Array, s: float, opts: ContinuationOptions
              ) -> tuple[Array, Array] | None:
    """Corrected point at arclength s along t0 from y0 and its tangent."""
    res = _correct(fun, y0 + s * t0, t0, opts.newton_tol, opts.newton_max_iter + 4)
    if res is None:
        return None
    return res[0], _tangent(res[1], t0)


def locate_zero(fun: Residual, y0: Array, t0: Array, ds: float, g: Callable[[Array, Array], float],
                opts: ContinuationOptions, tol: float = 1e-10) -> tuple[Array, Array] | None:
    """Point between y0 (s = 0) and arclength ds where g(y, t) changes sign (Illinois secant)."""
    a, b = 0.0, ds
    ga, gb = g(y0, t0), None
    pb = _point_at(fun, y0, t0, b, opts)
    if pb is None:
        return None
    gb = g(*pb)
    best = pb
    side = 0
    for _ in range(60):
        if gb == ga:
            break
        s = b - gb * (b - a) / (gb - ga)
        p = _point_at(fun, y0, t0, s, opts)
        if p is None:
            return best
        gs = g(*p)
        best = p
        if abs(gs) < tol or abs(b - a) < 1e-14:
            return p
        if gs * gb < 0:
            a, ga = b, gb
            b, gb = s, gs
            side = 0
        else:
            b, gb = s, gs
            if side == -1:
                ga /= 2.0
            side = -1
    return best


def pseudo_arclength(fun: Residual, y0: Array, t0: Array | None, opts: ContinuationOptions,
                     stop: Callable[[Array, Array, Array, Array], tuple[str, Array, Array] | None],
                     closable: bool = True) -> _Curve:
    """Follow F(y) = 0 (F: R^{n+1} → R^n) from the solution y0 along t0.

    Parameters
    ----------
    fun : callable
        ``fun(y) -> (F (n,), J (n, n+1))``.
    y0 : ndarray
        A point on the curve (corrected by the caller).
    t0 : ndarray or None
        Initial direction; None picks the null vector with a positive last (parameter) component.
    stop : callable
        ``stop(y_prev, t_prev, y_new, t_new)`` returns None to go on, or ``(reason, y_end, t_end)``
        to end the curve at a boundary point.
    closable : bool
        End with reason "closed" when the curve returns to its start (an isola).

    Returns
    -------
    _Curve
        Lists of points and unit tangents and the reason it ended ("max-steps", "step-underflow", ...).
    """
    F, J = fun(y0)
    t = _tangent(J, None)
    if t0 is not None and t @ t0 < 0:
        t = -t
    curve = _Curve([y0.copy()], [t.copy()])
    y, ds = y0.copy(), opts.ds_initial
    travelled = 0.0
    for _ in range(opts.max_steps):
        res = _correct(fun, y + ds * t, t, opts.newton_tol, opts.newton_max_iter)
        if res is not None:
            y_new, J_new, iters = res
            t_new = _tangent(J_new, t)
            turn = math.acos(min(1.0, max(-1.0, float(t_new @ t))))
            if turn > opts.max_turn_rad and ds > opts.ds_min:
                res = None
        if res is None:
            ds /= 2.0
            if ds < opts.ds_min:
                curve.reason = "step-underflow"
                return curve
            continue
        ended = stop(y, t, y_new, t_new)
        if ended is not None:
            reason, y_end, t_end = ended
            curve.y.append(y_end)
            curve.t.append(t_end)
            curve.reason = reason
            return curve
        travelled += float(np.linalg.norm(y_new - y))
        y, t = y_new, t_new
        curve.y.append(y.copy())
        curve.t.append(t.copy())
        if closable and travelled > 20 * opts.ds_max and np.linalg.norm(y - y0) < 1.5 * ds and t @ curve.t[0] > 0:
            curve.y.append(y0.copy())
            curve.t.append(curve.t[0].copy())
            curve.reason = "closed"
            return curve
        ds = min(opts.ds_max, ds * (1.5 if iters <= 2 else 1.25 if iters <= 3 else 1.0 if iters <= 4 else 0.6))
    curve.reason = "max-steps"
    return curve


# ---------------------------------------------------------------------------------------------------
# Frequency response
# ---------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ResponseBranch:
    """One continued branch: states, stability and how it ended.

    ``sigma`` (n,), ``z`` (n, 4) non-dimensional; ``stable`` (n,) bool; ``n_unstable`` (n,) int;
    ``end_reasons`` (start, end), each one of "omega-min", "omega-max", "pull-in", "closed", ...
    """

    sigma: Array
    z: Array
    stable: NDArray[np.bool_]
    n_unstable: NDArray[np.int64]
    end_reasons: tuple[str, str]

    @property
    def Omega(self) -> Array:
        return np.sqrt(1.0 + self.sigma)

    @property
    def A_d(self) -> Array:
        """Drive amplitude A1 (units of x0)."""
        return np.hypot(self.z[:, 0], self.z[:, 1])

    @property
    def A_s(self) -> Array:
        """Sense amplitude A2 (units of x0); NaN for a drive-only response."""
        if self.z.shape[1] < 4:
            return np.full(len(self.sigma), np.nan)
        return np.hypot(self.z[:, 2], self.z[:, 3])


@dataclass(frozen=True)
class Fold:
    """A located limit point (saddle-node) of the frequency response."""

    sigma: float
    z: Array
    kind: str            # "drive" or "sense": which 2×2 block of the Jacobian is singular
    branch: int

    @property
    def Omega(self) -> float:
        return math.sqrt(1.0 + self.sigma)


@dataclass(frozen=True)
class FrequencyResponse:
    """Result of :func:`frequency_response` (non-dimensional inside, SI in :meth:`to_dict`)."""

    branches: list[ResponseBranch]
    folds: list[Fold]
    hopf_Omega: list[float]
    amplitude_limit: float
    omega_range: tuple[float, float]
    force_model: str
    x0_m: float
    success: bool
    message: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-able: per branch Omega, A_d_m, A_s_m, stable; folds with Omega, A_d_m, A_s_m, kind."""
        x0 = self.x0_m
        return {
            "schema": "gyrobeam/frequency-response", "schema_version": 1,
            "force_model": self.force_model, "omega_range": list(self.omega_range),
            "pull_in_amplitude_m": self.amplitude_limit * x0,
            "branches": [{"Omega": b.Omega.tolist(), "A_d_m": (b.A_d * x0).tolist(),
                          "A_s_m": (b.A_s * x0).tolist() if b.z.shape[1] == 4 else None,
                          "stable": b.stable.tolist(),
                          "ends": list(b.end_reasons)} for b in self.branches],
            "folds": [{"Omega": f.Omega, "A_d_m": float(np.hypot(*f.z[:2]) * x0),
                       "A_s_m": float(np.hypot(*f.z[2:]) * x0) if len(f.z) == 4 else None,
                       "kind": f.kind, "branch": f.branch}
                      for f in self.folds],
            "hopf_Omega": list(self.hopf_Omega),
            "success": self.success, "message": self.message,
        }


class _ResponseProblem:
    """S(z, σ) = 0 with pull-in and window boundaries, for :func:`pseudo_arclength`."""

    def __init__(self, flow: SlowFlow, sigma_range: tuple[float, float], a_lim: float,
                 opts: ContinuationOptions, sense: bool) -> None:
        self.flow, self.sigma_range, self.a_lim, self.opts = flow, sigma_range, a_lim, opts
        self.n = 4 if sense else 2

    def fun(self, y: Array) -> tuple[Array, Array]:
        if not y[-1] > -1.0:            # Ω = √(1 + σ) must be real; only a wild Newton iterate gets here
            raise _OutsideDomain(f"sigma = {y[-1]!r} <= -1 (imaginary Omega)")
        if self.n == 2:
            S, J = self.flow.drive_derivatives(y[:2], y[2], order=1)
        else:
            S, J = self.flow.derivatives(y[:4], y[4], order=1)
        return S, J

    def amplitude(self, y: Array) -> float:
        a = math.hypot(y[0], y[1])
        return a if self.n == 2 else max(a, math.hypot(y[2], y[3]))

    def stop(self, y0: Array, t0: Array, y1: Array, t1: Array) -> tuple[str, Array, Array] | None:
        lo, hi = self.sigma_range
        ds = float(np.linalg.norm(y1 - y0)) * 1.05
        if self.amplitude(y1) >= self.a_lim:
            p = locate_zero(self.fun, y0, t0, ds, lambda y, t: self.amplitude(y) - self.a_lim, self.opts)
            return ("pull-in", *(p if p is not None else (y1, t1)))
        for bound, name in ((lo, "omega-min"), (hi, "omega-max")):
            if (y1[-1] - bound) * (y0[-1] - bound) < 0 or y1[-1] == bound:
                p = locate_zero(self.fun, y0, t0, ds, lambda y, t, b=bound: y[-1] - b, self.opts)
                return (name, *(p if p is not None else (y1, t1)))
        return None

    def solve_at(self, z0: Array, sigma: float, max_iter: int = 40) -> Array | None:
        """Newton in z at fixed σ (damped to steps of 0.1 in amplitude)."""
        z = z0.copy()
        for _ in range(max_iter):
            S, J = self.fun(np.append(z, sigma))
            try:
                dz = np.linalg.solve(J[:, :-1], -S)
            except np.linalg.LinAlgError:
                return None
            step = np.max(np.abs(dz))
            z = z + dz * min(1.0, 0.1 / step) if step > 0 else z
            if not np.all(np.isfinite(z)) or self.amplitude(np.append(z, sigma)) >= 1.0:
                return None
            if step < 1e-13:
                return z
        return None


def _batched_newton(flow: SlowFlow, sigma: Array, z0: Array, rows: slice, a_lim: float,
                    max_iter: int = 25) -> tuple[Array, NDArray[np.bool_]]:
    """Vectorised damped Newton for the drive (rows 0:2) or sense (rows 2:4) pair at fixed σ."""
    z = z0.copy()
    ok = np.ones(len(z), dtype=bool)
    done = np.zeros(len(z), dtype=bool)
    for _ in range(max_iter):
        act = ok & ~done
        if not act.any():
            break
        if rows.start == 0:
            d = flow.drive_derivatives(z[act, :2], sigma[act], order=1)
            S, Jz = d[0], d[1][..., :2]
        else:
            S_full, J_full = flow.derivatives(z[act], sigma[act], order=1)
            S, Jz = S_full[:, 2:], J_full[:, 2:, 2:4]
        with np.errstate(all="ignore"):
            dz = np.linalg.solve(Jz, -S[..., None])[..., 0]
        step = np.max(np.abs(dz), axis=-1)
        scale = np.minimum(1.0, 0.2 / np.maximum(step, 1e-300))
        zi = z[act]
        zi[:, rows] += dz * scale[:, None]
        z[act] = zi
        amp = np.hypot(zi[:, rows.start], zi[:, rows.start + 1])
        bad = ~np.isfinite(amp) | (amp >= a_lim)
        idx = np.nonzero(act)[0]
        ok[idx[bad]] = False
        done[idx[~bad & (step < 1e-11)]] = True
    return z, ok & done


def _branch_distance(branches: list[ResponseBranch], z: Array, sigma: float) -> float:
    """Smallest |z − z_branch(σ)| over branch segments that bracket σ (linear interpolation)."""
    best = math.inf
    for b in branches:
        s = b.sigma
        cross = np.nonzero((s[:-1] - sigma) * (s[1:] - sigma) <= 0)[0]
        for i in cross:
            w = 0.0 if s[i + 1] == s[i] else (sigma - s[i]) / (s[i + 1] - s[i])
            zi = b.z[i] + w * (b.z[i + 1] - b.z[i])
            best = min(best, float(np.max(np.abs(zi - z))))
        for i in np.nonzero(np.abs(s - sigma) < 1e-8)[0]:       # located end points sit at σ ± 1e-10
            best = min(best, float(np.max(np.abs(b.z[i] - z))))
    return best


def _stability(flow: SlowFlow, sigma: Array, z: Array) -> tuple[NDArray[np.bool_], NDArray[np.int64], Array]:
    """Stable flags, unstable-eigenvalue counts and eigenvalues of the slow-flow Jacobian S_z/Ω."""
    if z.shape[1] == 2:
        J = flow.drive_derivatives(z, sigma, order=1)[1][:, :, :2]
    else:
        J = flow.derivatives(z, sigma, order=1)[1][:, :, :4]
    J = J / np.sqrt(1.0 + sigma)[:, None, None]
    ev = np.linalg.eigvals(J)
    n_unst = np.sum(ev.real > 0, axis=1)
    return n_unst == 0, n_unst, ev


def frequency_response(params: Any, *, omega_range: tuple[float, float] = (0.9, 1.15),
                       force_model: str = "taylor", amplitude_limit: float | None = None,
                       multistart: bool = True, sense: bool = True,
                       options: ContinuationOptions | None = None, n_nodes: int = 64) -> FrequencyResponse:
    """Drive and sense steady-state amplitudes versus Ω by continuation of the slow flow.

    Parameters
    ----------
    params : NondimParams
        Non-dimensional model (``GyroscopeModel(...).nondim``).
    omega_range : (float, float)
        Window of Ω = ω/ω_x, 0 < lo < hi.
    force_model : {"taylor", "exact"}
        Forces averaged by :class:`dynamics.slowflow.SlowFlow`.
    amplitude_limit : float, optional
        Pull-in boundary in units of x0; default the static pull-in amplitude X_p(V_D, θ)
        (:func:`dynamics.pullin.pull_in_point`).
    multistart : bool
        Search a grid of states for branches not connected to the small-amplitude one.
    sense : bool
        Continue drive and sense together (4 unknowns); False follows the drive pair alone (it does
        not depend on the sense) and leaves the sense amplitudes NaN.

    Returns
    -------
    FrequencyResponse
        Branches (with stability), located folds, Hopf flags.

    Raises
    ------
    DynamicsError
        For a bad window or an unknown force model.
    ContinuationError
        If no steady state is found at the window ends.
    """
    lo, hi = (float(v) for v in omega_range)
    if not (0 < lo < hi and math.isfinite(hi)):
        raise DynamicsError(f"omega_range must satisfy 0 < lo < hi; got {omega_range!r}.")
    opts = options or ContinuationOptions()
    flow = SlowFlow(params, force_model, n_nodes)
    a_lim = pull_in_point(params) if amplitude_limit is None else float(amplitude_limit)
    if not (0 < a_lim <= 1):
        raise DynamicsError(f"amplitude_limit must be in (0, 1] (units of x0); got {amplitude_limit!r}.")
    sig_rng = (lo**2 - 1.0, hi**2 - 1.0)
    prob = _ResponseProblem(flow, sig_rng, a_lim, opts, sense)
    n = prob.n
    branches: list[ResponseBranch] = []
    folds: list[Fold] = []
    hopf: list[float] = []

    def add_branch(y0: Array, both_ways: bool, start_reason: str) -> None:
        parts = []
        for sign in ((+1.0, -1.0) if both_ways else (+1.0,)):
            t0 = np.zeros(n + 1)
            t0[-1] = sign
            if not both_ways and y0[-1] > 0.5 * (sig_rng[0] + sig_rng[1]):
                t0[-1] = -1.0
            parts.append(pseudo_arclength(prob.fun, y0, t0, opts, prob.stop, closable=both_ways))
            if parts[-1].reason == "closed":
                break
        if len(parts) == 2:
            ys = parts[1].y[::-1] + parts[0].y[1:]
            ts = [-t for t in parts[1].t[::-1]] + parts[0].t[1:]
            reasons = (parts[1].reason, parts[0].reason)
        else:
            ys, ts = parts[0].y, parts[0].t
            reasons = (parts[0].reason if parts[0].reason == "closed" else start_reason, parts[0].reason)
        Y, T = np.array(ys), np.array(ts)
        stable, n_unst, ev = _stability(flow, Y[:, -1], Y[:, :-1])
        k = len(branches)
        branches.append(ResponseBranch(Y[:, -1], Y[:, :-1], stable, n_unst, reasons))
        for i in np.nonzero(T[:-1, -1] * T[1:, -1] < 0)[0]:
            p = locate_zero(prob.fun, Y[i], T[i], float(np.linalg.norm(Y[i + 1] - Y[i])) * 1.02,
                            lambda y, t: t[-1], opts)
            if p is None:
                continue
            yf = p[0]
            kind = "drive"
            if n == 4:
                J = flow.derivatives(yf[:4], yf[4])[1]
                sv_d = np.linalg.svd(J[:2, :2], compute_uv=False)
                sv_s = np.linalg.svd(J[2:4, 2:4], compute_uv=False)
                kind = "drive" if sv_d[-1] / sv_d[0] < sv_s[-1] / sv_s[0] else "sense"
            folds.append(Fold(float(yf[-1]), yf[:-1].copy(), kind, k))
        im = np.abs(ev.imag) > 1e-12 * np.abs(ev).max()
        n_c = np.sum((ev.real > 0) & im, axis=1)
        for i in np.nonzero(np.diff(n_c) != 0)[0]:
            hopf.append(float(np.sqrt(1 + 0.5 * (Y[i, 4] + Y[i + 1, 4]))))

    # 1) the branch through the small-amplitude solution at the low end, then the high end
    for sigma_end, reason in ((sig_rng[0], "omega-min"), (sig_rng[1], "omega-max")):
        z0 = prob.solve_at(np.zeros(n), sigma_end)
        if z0 is None:
            raise ContinuationError(f"No steady state found at Omega={math.sqrt(1 + sigma_end):.4f} from "
                                    "rest; narrow omega_range.")
        if branches and _branch_distance(branches, z0, sigma_end) < 1e-6:
            continue
        add_branch(np.append(z0, sigma_end), False, reason)

    # 2) multistart for detached branches
    if multistart:
        _multistart(flow, prob, branches, add_branch, sig_rng, a_lim)

    ok = all(b.end_reasons[1] in ("omega-min", "omega-max", "pull-in", "closed") for b in branches)
    msg = "; ".join(f"branch {k}: {b.end_reasons[0]} -> {b.end_reasons[1]}" for k, b in enumerate(branches))
    folds.sort(key=lambda f: (f.branch, f.sigma))
    return FrequencyResponse(branches, folds, hopf, a_lim, (lo, hi), force_model, float(params.x0_m), ok, msg)


def steady_states_at(response: FrequencyResponse, params: Any, Omega: float) -> list[tuple[Array, bool]]:
    """Every branch state of `response` at frequency Omega, polished by Newton at fixed σ.

    Linear interpolation between continuation points is only a starting guess (its error is
    ~0.5 % off resonance); the returned states solve S(z, σ) = 0 to round-off. Returns
    ``[(z, stable), ...]`` with z in units of x0, one entry per branch crossing of Ω.
    """
    sigma = float(Omega) ** 2 - 1.0
    flow = SlowFlow(params, response.force_model)
    out = []
    for b in response.branches:
        n = b.z.shape[1]
        prob = _ResponseProblem(flow, (-1.0, math.inf), 1.0, ContinuationOptions(), n == 4)
        s = b.sigma
        for i in np.nonzero((s[:-1] - sigma) * (s[1:] - sigma) <= 0)[0]:
            if s[i + 1] == s[i]:
                continue
            w = (sigma - s[i]) / (s[i + 1] - s[i])
            z = prob.solve_at(b.z[i] + w * (b.z[i + 1] - b.z[i]), sigma)
            if z is None:
                continue
            stable = bool(_stability(flow, np.array([sigma]), z[None, :])[0][0])
            if all(np.max(np.abs(z - zo)) > 1e-9 for zo, _ in out):
                out.append((z, stable))
    return out


def _multistart(flow: SlowFlow, prob: _ResponseProblem, branches: list[ResponseBranch],
                add_branch: Callable[[Array, bool, str], None], sig_rng: tuple[float, float],
                a_lim: float, n_sigma: int = 9, n_amp: int = 6, n_phase: int = 6) -> None:
    """Vectorised Newton from a grid of (A, θ) at several σ; continue any new solution both ways."""
    sig = np.linspace(sig_rng[0], sig_rng[1], n_sigma + 2)[1:-1]
    amp = np.linspace(0.1, 0.95 * a_lim, n_amp)
    ph = np.linspace(-np.pi, np.pi, n_phase, endpoint=False)
    S, A, P = np.meshgrid(sig, amp, ph, indexing="ij")
    S, A, P = S.ravel(), A.ravel(), P.ravel()
    z0 = np.zeros((len(S), 4))
    z0[:, 0], z0[:, 1] = A * np.cos(P), -A * np.sin(P)
    z_d, ok = _batched_newton(flow, S, z0, slice(0, 2), a_lim)
    S, z_d = S[ok], z_d[ok]
    # unique drive solutions per σ
    keys = np.round(np.column_stack([S, z_d[:, :2]]), 7)
    _, first = np.unique(keys, axis=0, return_index=True)
    S, z_d = S[first], z_d[first]
    if prob.n == 2:
        for i in range(len(S)):
            if _branch_distance(branches, z_d[i, :2], S[i]) > 2e-3:
                log.info("multistart: new drive branch at Omega=%.4f A1=%.3f", math.sqrt(1 + S[i]),
                         math.hypot(z_d[i, 0], z_d[i, 1]))
                add_branch(np.append(z_d[i, :2], S[i]), True, "multistart")
        return
    # sense multistart on each drive solution: start from rest and from a grid of amplitudes/phases
    n_s = 1 + 3 * 3
    S2 = np.repeat(S, n_s)
    z2 = np.repeat(z_d, n_s, axis=0)
    a2 = np.concatenate([[0.0], np.repeat(np.linspace(0.25, 0.85 * a_lim, 3), 3)])
    p2 = np.concatenate([[0.0], np.tile(np.linspace(-np.pi, np.pi, 3, endpoint=False), 3)])
    z2[:, 2] = np.tile(a2 * np.cos(p2), len(S))
    z2[:, 3] = np.tile(-a2 * np.sin(p2), len(S))
    z2, ok2 = _batched_newton(flow, S2, z2, slice(2, 4), a_lim)
    S2, z2 = S2[ok2], z2[ok2]
    keys = np.round(np.column_stack([S2, z2]), 7)
    _, first = np.unique(keys, axis=0, return_index=True)
    for i in first:
        if _branch_distance(branches, z2[i], S2[i]) > 2e-3:
            log.info("multistart: new branch at Omega=%.4f A1=%.3f", math.sqrt(1 + S2[i]),
                     math.hypot(z2[i, 0], z2[i, 1]))
            add_branch(np.append(z2[i], S2[i]), True, "multistart")


# ---------------------------------------------------------------------------------------------------
# Command line: python -m dynamics response
# ---------------------------------------------------------------------------------------------------

def _cmd_response(args: Any) -> int:
    from dynamics._cli import _print, build_model_from_args

    model = build_model_from_args(args)
    try:
        resp = frequency_response(model.nondim, omega_range=(args.omega_from, args.omega_to),
                                  force_model=args.force_law, multistart=not args.no_multistart)
    except ContinuationError as err:          # an expected failure for the CLI: one line, exit 1
        raise DynamicsError(str(err)) from err
    data = resp.to_dict()
    data["model"] = {k: v for k, v in model.to_dict().items() if k != "params"}
    sweeps = []
    if args.rk_points:
        from dynamics.timedomain import frequency_sweep

        omega = np.linspace(args.omega_from, args.omega_to, args.rk_points)
        for direction in ("up", "down"):
            sweeps.append(frequency_sweep(model, omega, direction=direction))
        data["rk_sweeps"] = [s.to_dict() for s in sweeps]
    if args.plot is not None:
        from dynamics.plots_response import response_plot, save_figure

        save_figure(response_plot(resp, sweeps, title=f"V_D={args.vd:g} V, V_A={args.va:g} V, "
                                                      f"θ={args.theta:g}°"), args.plot)
        data["plot"] = str(args.plot)
    if args.json:
        _print(data, True)
    else:
        print(f"pull-in amplitude: {data['pull_in_amplitude_m'] * 1e6:.3f} um; {resp.message}")
        for k, b in enumerate(resp.branches):
            print(f"branch {k}: Omega {b.Omega.min():.5f}..{b.Omega.max():.5f}, max A_d "
                  f"{b.A_d.max() * resp.x0_m * 1e6:.3f} um, max A_s {b.A_s.max() * resp.x0_m * 1e6:.3f} um, "
                  f"{int((~b.stable).sum())}/{len(b.stable)} points unstable")
        for f in data["folds"]:
            print(f"fold ({f['kind']}) at Omega={f['Omega']:.6f}: A_d={f['A_d_m'] * 1e6:.3f} um, "
                  f"A_s={f['A_s_m'] * 1e6:.3f} um")
    return 0


def add_subcommands(subparsers: Any) -> None:
    """Register ``response`` with the dynamics CLI (called by :mod:`dynamics._cli`)."""
    from pathlib import Path

    from dynamics._cli import _add_operating_point

    p = subparsers.add_parser("response", help="frequency response by continuation of the slow flow "
                                               "(branches, stability, folds; amplitudes in metres)")
    _add_operating_point(p, va=True)
    p.add_argument("--omega-from", type=float, default=0.9, help="lowest Ω = ω/ω_x (default 0.9)")
    p.add_argument("--omega-to", type=float, default=1.15, help="highest Ω (default 1.15)")
    p.add_argument("--force-law", choices=("taylor", "exact"), default="taylor",
                   help="forces averaged: Taylor eq. (24) = paper's (27)-(28), or exact eq. (19)")
    p.add_argument("--no-multistart", action="store_true", help="skip the search for detached branches")
    p.add_argument("--rk-points", type=int, default=0, metavar="N",
                   help="also run RK4 up and down sweeps with N stations for comparison (default 0: none)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--plot", type=Path, default=None, metavar="PNG", help="also save a plot")
    p.set_defaults(func=_cmd_response)

    from dynamics._avg_figures import add_figures_subcommand

    add_figures_subcommand(subparsers)
