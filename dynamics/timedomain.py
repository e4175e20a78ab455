"""Direct time integration of the non-dimensional 2-DOF gyroscope (eq. 17) and stepped sweeps.

    X'' + X + γX³ + ξX' = F_EX(X, cos φ),   Y'' + G X' + Y + γY³ + ξY' = F_EY(Y),   φ' = Ω

Integration runs in the forcing phase φ (dτ = dφ/Ω), so lanes with different Ω advance together and
every period is φ ∈ [0, 2π]. Two integrators share one interface (`propagate`):

- ``"rk4"``: classical fixed-step RK4 (the paper's method), `steps_per_period` steps per period,
  vectorised over lanes (the states of many runs at once, shape (4, n_lanes)).
- ``"dop853"``: scipy's adaptive DOP853 with tight tolerances, the reference.

Force laws: ``"exact"`` (eq. 19), ``"taylor"`` (eq. 24: f replaced by its analytic sextic) and
``"harmonic"`` (electrostatics off, drive forced by ``harmonic_force``·cos φ: a pure Duffing system).

Pull-in is a terminal event: a run stops when |X| or |Y| reaches the static barrier peak X_p of
eq. (22) (the paper's pull-in boundary amplitude, the same potential for both axes at β = 0).

Stepped sweeps carry the state from one frequency to the next at φ ≡ 0 (mod 2π), so the forcing phase
is continuous, and settle each station before recording its first harmonics (see `frequency_sweep`).
"""

from __future__ import annotations

import logging
import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from dynamics.errors import ConvergenceWarning, NoBarrierError, ParameterError
from dynamics.model import GyroscopeModel, NondimParams
from dynamics.pullin import pull_in_point

__all__ = ["ForceLaw", "propagate", "PeriodRun", "SettleOptions", "SteadyState", "steady_state",
           "SweepResponse", "frequency_sweep", "first_harmonic", "duffing_amplitude", "METHODS", "FORCE_LAWS"]

logger = logging.getLogger(__name__)

METHODS = ("rk4", "dop853")
FORCE_LAWS = ("exact", "taylor", "harmonic")


class ForceLaw:
    """Right-hand side of eq. (17) for a force law, vectorised over lanes.

    ``accelerations(pos, vel, w, fx)`` takes positions/velocities of shape (2, n) (rows X, Y),
    the comb weights column w = [(1+βc)², 1, −(1−βc)², −1] and the direct drive term fx (a scalar).
    """

    def __init__(self, p: NondimParams, force_law: str = "exact", harmonic_force: float = 0.0,
                 pull_in_threshold: float | None = None) -> None:
        if force_law not in FORCE_LAWS:
            raise ParameterError(f"force_law must be one of {FORCE_LAWS}; got {force_law!r}.")
        if not math.isfinite(harmonic_force):
            raise ParameterError(f"harmonic_force must be finite; got {harmonic_force!r}.")
        self.p = p
        self.force_law = force_law
        self.electrostatic = force_law != "harmonic" and p.E != 0.0
        self.c1E, self.c7E = p.c1 * p.E, p.c7 * p.E
        self.taylor_b = np.asarray(p.b[::-1], dtype=float)  # highest power first for Horner
        self.drive_amplitude = harmonic_force if force_law == "harmonic" else 4.0 * p.c4 * p.beta * p.E
        if pull_in_threshold is None:
            pull_in_threshold = math.inf
            if self.electrostatic:
                try:
                    pull_in_threshold = pull_in_point(p)
                except NoBarrierError as err:
                    raise ParameterError(f"no stable equilibrium to integrate about: {err}") from None
        self.pull_in_threshold = float(pull_in_threshold)

    def weights(self, cos_phase: float) -> tuple[NDArray[np.float64], float]:
        """Comb weight column and direct drive term at forcing phase cos φ = `cos_phase`."""
        b = self.p.beta * cos_phase
        w = np.array([[(1.0 + b) ** 2], [1.0], [-(1.0 - b) ** 2], [-1.0]])
        return w, self.drive_amplitude * cos_phase

    def accelerations(self, pos: NDArray[np.float64], vel: NDArray[np.float64],
                      w: NDArray[np.float64], fx: float) -> NDArray[np.float64]:
        p = self.p
        acc = -pos * (1.0 + p.gamma * pos * pos) - p.xi * vel
        if self.electrostatic:
            u = np.concatenate((pos, -pos))
            if self.force_law == "taylor":
                fu = self.taylor_b[0]
                for coef in self.taylor_b[1:]:
                    fu = fu * u + coef
            else:
                s = p.c5 + p.c6 * u
                fu = (1.0 + 1.0 / s) / (s + np.log(s))
                # (X at ±1 is caught by the pull-in threshold before this singularity matters)
            g = (self.c1E * fu + self.c7E / (1.0 - u) ** 2) * w
            acc += g[:2] + g[2:]
        acc[0] += fx
        acc[1] -= p.G * vel[0]
        return acc


@dataclass
class PeriodRun:
    """Result of `propagate`: end state (4, n), samples of (X, Y) at the start of each step
    (n_samples, 2, n) over the *last* integrated period, and per-lane pull-in flags / phase [rad]."""

    state: NDArray[np.float64]
    samples: NDArray[np.float64]
    pulled_in: NDArray[np.bool_]
    pull_in_phase_rad: NDArray[np.float64]


def _rk4_tables(law: ForceLaw, n_steps: int) -> tuple[list[NDArray[np.float64]], list[float]]:
    """Comb weights and drive terms at the 2n+1 half-step phases of one period (same for every Ω)."""
    ws, fxs = [], []
    for j in range(2 * n_steps + 1):
        w, fx = law.weights(math.cos(math.pi * j / n_steps))
        ws.append(w)
        fxs.append(fx)
    return ws, fxs


def _propagate_rk4(law: ForceLaw, state: NDArray[np.float64], Omega: NDArray[np.float64],
                   n_periods: int, n_steps: int) -> PeriodRun:
    ws, fxs = _rk4_tables(law, n_steps)
    h = (2.0 * math.pi / n_steps) / Omega  # τ-step per lane
    h2, h6 = 0.5 * h, h / 6.0
    pos, vel = state[:2].copy(), state[2:].copy()
    samples = np.empty((n_steps, 2, pos.shape[1]))
    thr = law.pull_in_threshold
    acc = law.accelerations
    pulled = np.zeros(pos.shape[1], dtype=bool)
    phase = np.full(pos.shape[1], np.nan)
    with np.errstate(all="ignore"):
        for period in range(n_periods):
            for k in range(n_steps):
                samples[k] = pos
                j = 2 * k
                a1 = acc(pos, vel, ws[j], fxs[j])
                v2 = vel + h2 * a1
                a2 = acc(pos + h2 * vel, v2, ws[j + 1], fxs[j + 1])
                v3 = vel + h2 * a2
                a3 = acc(pos + h2 * v2, v3, ws[j + 1], fxs[j + 1])
                v4 = vel + h * a3
                a4 = acc(pos + h * v3, v4, ws[j + 2], fxs[j + 2])
                pos = pos + h6 * (vel + 2.0 * (v2 + v3) + v4)
                vel = vel + h6 * (a1 + 2.0 * (a2 + a3) + a4)
                if not np.abs(pos).max() < thr:  # also catches NaN
                    hit = ~(np.abs(pos).max(axis=0) < thr)
                    pulled |= hit
                    phase[hit] = 2.0 * math.pi * (period + (k + 1) / n_steps)
                    samples[k + 1:] = np.nan
                    return PeriodRun(np.vstack((pos, vel)), samples, pulled, phase)
    return PeriodRun(np.vstack((pos, vel)), samples, pulled, phase)


def _scalar_accelerations(law: ForceLaw) -> Any:
    """Pure-Python float version of `ForceLaw.accelerations` for one lane (≈10× less overhead than
    numpy on length-1 arrays); tested against the vectorised form to rounding."""
    p = law.p
    c1E, c7E, c5, c6 = law.c1E, law.c7E, p.c5, p.c6
    gam, xi, G = p.gamma, p.xi, p.G
    log = math.log
    taylor = tuple(float(v) for v in law.taylor_b)
    electrostatic, use_taylor = law.electrostatic, law.force_law == "taylor"

    def fringe(u: float) -> float:
        if use_taylor:
            acc = 0.0
            for coef in taylor:
                acc = acc * u + coef
            return acc
        s = c5 + c6 * u
        return (1.0 + 1.0 / s) / (s + log(s))

    def accel(X: float, Y: float, VX: float, VY: float, P: float, Mn: float,
              fx: float) -> tuple[float, float]:
        aX = fx - X * (1.0 + gam * X * X) - xi * VX
        aY = -Y * (1.0 + gam * Y * Y) - xi * VY - G * VX
        if electrostatic:
            dp, dm = 1.0 - X, 1.0 + X
            aX += (c1E * (fringe(X) * P - fringe(-X) * Mn) + c7E * (P / (dp * dp) - Mn / (dm * dm)))
            dp, dm = 1.0 - Y, 1.0 + Y
            aY += c1E * (fringe(Y) - fringe(-Y)) + c7E * (1.0 / (dp * dp) - 1.0 / (dm * dm))
        return aX, aY

    return accel


def _propagate_rk4_scalar(law: ForceLaw, state: NDArray[np.float64], Omega: NDArray[np.float64],
                          n_periods: int, n_steps: int) -> PeriodRun:
    """Same scheme as `_propagate_rk4`, lane by lane in Python floats (fast for a few lanes)."""
    ws, fxs = _rk4_tables(law, n_steps)
    P = [float(w[0, 0]) for w in ws]
    Mn = [float(-w[2, 0]) for w in ws]
    accel = _scalar_accelerations(law)
    thr = law.pull_in_threshold
    n = state.shape[1]
    out = np.empty((4, n))
    samples = np.empty((n_steps, 2, n))
    pulled = np.zeros(n, dtype=bool)
    phase = np.full(n, np.nan)
    for lane in range(n):
        X, Y, VX, VY = (float(v) for v in state[:, lane])
        h = 2.0 * math.pi / n_steps / float(Omega[lane])
        h2, h6 = 0.5 * h, h / 6.0
        xs = [0.0] * n_steps
        ys = [0.0] * n_steps
        done = False
        for period in range(n_periods):
            for k in range(n_steps):
                xs[k] = X
                ys[k] = Y
                j = 2 * k
                a1x, a1y = accel(X, Y, VX, VY, P[j], Mn[j], fxs[j])
                v2x, v2y = VX + h2 * a1x, VY + h2 * a1y
                a2x, a2y = accel(X + h2 * VX, Y + h2 * VY, v2x, v2y, P[j + 1], Mn[j + 1], fxs[j + 1])
                v3x, v3y = VX + h2 * a2x, VY + h2 * a2y
                a3x, a3y = accel(X + h2 * v2x, Y + h2 * v2y, v3x, v3y, P[j + 1], Mn[j + 1], fxs[j + 1])
                v4x, v4y = VX + h * a3x, VY + h * a3y
                a4x, a4y = accel(X + h * v3x, Y + h * v3y, v4x, v4y, P[j + 2], Mn[j + 2], fxs[j + 2])
                X += h6 * (VX + 2.0 * (v2x + v3x) + v4x)
                Y += h6 * (VY + 2.0 * (v2y + v3y) + v4y)
                VX += h6 * (a1x + 2.0 * (a2x + a3x) + a4x)
                VY += h6 * (a1y + 2.0 * (a2y + a3y) + a4y)
                if not (abs(X) < thr and abs(Y) < thr):  # also catches NaN
                    pulled[lane] = True
                    phase[lane] = 2.0 * math.pi * (period + (k + 1) / n_steps)
                    for kk in range(k + 1, n_steps):
                        xs[kk] = ys[kk] = math.nan
                    done = True
                    break
            if done:
                break
        out[:, lane] = (X, Y, VX, VY)
        samples[:, 0, lane] = xs
        samples[:, 1, lane] = ys
    return PeriodRun(out, samples, pulled, phase)


#: Up to this many lanes the pure-Python RK4 kernel is faster than the numpy one.
SCALAR_KERNEL_MAX_LANES = 6


def propagate(law: ForceLaw, state: ArrayLike, Omega: ArrayLike, *, n_periods: int = 1,
              method: str = "rk4", steps_per_period: int = 64, rtol: float = 1e-11,
              atol: float = 1e-13, kernel: str = "auto") -> PeriodRun:
    """Integrate `n_periods` forcing periods from phase φ = 0.

    Parameters
    ----------
    state : array (4,) or (4, n)
        [X, Y, X', Y'] (primes are d/dτ) for one or n lanes.
    Omega : float or array (n,)
        Non-dimensional forcing frequency per lane (Ω = ω/ω_x), > 0.
    method : "rk4" or "dop853"
    steps_per_period : int
        RK4 steps per period; for DOP853 the number of output samples per period.
    kernel : "auto", "scalar" or "numpy"
        RK4 implementation: Python floats lane by lane, or numpy over all lanes at once ("auto" picks
        scalar for at most SCALAR_KERNEL_MAX_LANES lanes). Both give the same numbers to rounding.
    """
    z = np.asarray(state, dtype=float)
    if z.ndim == 1:
        z = z[:, None]
    if z.shape[0] != 4:
        raise ParameterError(f"state must have shape (4,) or (4, n); got {z.shape}.")
    om = np.broadcast_to(np.asarray(Omega, dtype=float), (z.shape[1],)).copy()
    if not np.all(np.isfinite(om) & (om > 0)):
        raise ParameterError(f"Omega must be finite and > 0; got {Omega!r}.")
    if not (isinstance(n_periods, (int, np.integer)) and n_periods >= 1):
        raise ParameterError(f"n_periods must be an int >= 1; got {n_periods!r}.")
    if not (isinstance(steps_per_period, (int, np.integer)) and steps_per_period >= 8):
        raise ParameterError(f"steps_per_period must be an int >= 8; got {steps_per_period!r}.")
    if method == "rk4":
        if kernel == "auto":
            kernel = "scalar" if z.shape[1] <= SCALAR_KERNEL_MAX_LANES else "numpy"
        if kernel == "scalar":
            return _propagate_rk4_scalar(law, z, om, int(n_periods), int(steps_per_period))
        if kernel == "numpy":
            return _propagate_rk4(law, z, om, int(n_periods), int(steps_per_period))
        raise ParameterError(f"kernel must be 'auto', 'scalar' or 'numpy'; got {kernel!r}.")
    if method == "dop853":
        return _propagate_dop853(law, z, om, int(n_periods), int(steps_per_period), rtol, atol)
    raise ParameterError(f"method must be one of {METHODS}; got {method!r}.")


def _propagate_dop853(law: ForceLaw, z: NDArray[np.float64], om: NDArray[np.float64],
                              n_periods: int, n_steps: int, rtol: float, atol: float) -> PeriodRun:
    n = z.shape[1]
    inv_omega = 1.0 / om
    thr = law.pull_in_threshold

    def rhs(phi: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        zz = y.reshape(4, n)
        w, fx = law.weights(math.cos(phi))
        a = law.accelerations(zz[:2], zz[2:], w, fx)
        return (np.vstack((zz[2:], a)) * inv_omega).ravel()

    def event(phi: float, y: NDArray[np.float64]) -> float:
        return thr - float(np.abs(y.reshape(4, n)[:2]).max())

    event.terminal = True  # type: ignore[attr-defined]
    samples = np.full((n_steps, 2, n), np.nan)
    pulled = np.zeros(n, dtype=bool)
    phase = np.full(n, np.nan)
    y0 = z.ravel()
    two_pi = 2.0 * math.pi
    for period in range(n_periods):
        t0 = two_pi * period
        t_eval = t0 + two_pi * np.arange(n_steps + 1) / n_steps
        with np.errstate(all="ignore"):
            sol = solve_ivp(rhs, (t0, t0 + two_pi), y0, method="DOP853", rtol=rtol, atol=atol,
                            t_eval=t_eval, events=event if math.isfinite(thr) else None)
        if sol.status == 1:
            zz = sol.y_events[0][0].reshape(4, n)
            got = sol.y.shape[1]
            samples[:] = np.nan
            samples[:got] = sol.y.reshape(4, n, got)[:2].transpose(2, 0, 1)
            hit = np.abs(zz[:2]).max(axis=0) >= thr * (1.0 - 1e-9)
            pulled |= hit
            phase[hit] = sol.t_events[0][0]
            return PeriodRun(zz, samples, pulled, phase)
        if sol.status != 0:
            raise RuntimeError(f"DOP853 failed at phase {t0:.6g} rad: {sol.message}")
        samples[:] = sol.y[:, :n_steps].reshape(4, n, n_steps)[:2].transpose(2, 0, 1)
        y0 = sol.y[:, -1]
    return PeriodRun(y0.reshape(4, n), samples, pulled, phase)


def first_harmonic(samples: NDArray[np.float64]) -> NDArray[np.complex128]:
    """Complex first-harmonic amplitude of equally spaced samples over one period, axis 0.

    For X = A cos(φ + θ) the result is A·e^{iθ} (periodic trapezoid rule: exact for band-limited signals).
    """
    n = samples.shape[0]
    kernel = (2.0 / n) * np.exp(-2j * np.pi * np.arange(n) / n)
    return np.tensordot(kernel, samples, axes=(0, 0))


def duffing_amplitude(Omega: ArrayLike, force: float, gamma: float, xi: float) -> NDArray[np.float64]:
    """Closed-form (one-term harmonic balance) amplitudes of X'' + ξX' + X + γX³ = F cos Ωτ.

    Returns all real roots A > 0 of A²[(1 − Ω² + ¾γA²)² + (ξΩ)²] = F², sorted, per Ω as an object
    array of 1–3 values (a plain float array of shape (n, 3) padded with NaN).
    """
    om = np.atleast_1d(np.asarray(Omega, dtype=float))
    out = np.full((om.size, 3), np.nan)
    for i, w in enumerate(om):
        # cubic in a = A²: (9/16)γ² a³ + (3/2)γ(1−Ω²) a² + [(1−Ω²)² + (ξΩ)²] a − F² = 0
        d = 1.0 - w * w
        roots = np.roots([9.0 / 16.0 * gamma**2, 1.5 * gamma * d, d * d + (xi * w) ** 2, -force**2])
        a = np.sort(roots[(np.abs(roots.imag) < 1e-9 * np.abs(roots).max()) & (roots.real > 0)].real)
        out[i, :a.size] = np.sqrt(a)
    return out


@dataclass(frozen=True)
class SteadyState:
    """A settled (or pulled-in) station.

    ``H_X``, ``H_Y``: complex first harmonics (non-dim), ``A_d = |H_X|``, ``A_s = |H_Y|``;
    ``state``: [X, Y, X', Y'] at φ ≡ 0; ``floquet_max``: largest Floquet multiplier modulus
    (NaN if not computed); ``periods``: periods integrated; ``newton``: Newton acceleration accepted.
    """

    Omega: float
    H_X: complex
    H_Y: complex
    state: NDArray[np.float64]
    settled: bool
    pulled_in: bool
    periods: int
    floquet_max: float
    newton: bool
    residual: float

    @property
    def A_d(self) -> float:
        return abs(self.H_X)

    @property
    def A_s(self) -> float:
        return abs(self.H_Y)


@dataclass(frozen=True)
class SettleOptions:
    """How a station settles (see `frequency_sweep`)."""

    method: str = "rk4"
    steps_per_period: int = 64
    settle_tol: float = 1e-6
    max_periods: int = 3000
    accelerate: bool = True
    newton_trust: float = 0.5
    newton_every: int = 8
    rtol: float = 1e-11
    atol: float = 1e-13
    kernel: str = "auto"


def _scale(s: NDArray[np.float64]) -> float:
    return max(float(np.abs(s).max()), 1e-9)


def _newton(law: ForceLaw, s0: NDArray[np.float64], Omega: float, opt: SettleOptions,
            max_iter: int = 8) -> tuple[NDArray[np.float64] | None, PeriodRun | None, float, float, int]:
    """Newton on the period map P(s) − s = 0 from s0 (forward-difference monodromy, 5 lanes).

    Returns (s*, run from s*, residual, max |Floquet multiplier|, periods used); s* is None on failure.
    """
    s = s0.copy()
    periods = 0
    for _ in range(max_iter):
        scale = _scale(s)
        delta = 1e-7 * scale
        lanes = np.repeat(s[:, None], 5, axis=1)
        lanes[np.arange(4), np.arange(1, 5)] += delta
        run = propagate(law, lanes, Omega, method=opt.method, steps_per_period=opt.steps_per_period,
                        rtol=opt.rtol, atol=opt.atol, kernel=opt.kernel)
        periods += 1
        if run.pulled_in.any():
            return None, run, math.inf, math.nan, periods
        ps = run.state[:, 0]
        resid = ps - s
        monodromy = (run.state[:, 1:] - ps[:, None]) / delta
        rel = float(np.abs(resid).max()) / scale
        if rel <= 0.1 * opt.settle_tol:
            base = PeriodRun(run.state[:, :1], run.samples[:, :, :1], run.pulled_in[:1],
                             run.pull_in_phase_rad[:1])
            mu = float(np.abs(np.linalg.eigvals(monodromy)).max())
            return s, base, rel, mu, periods
        try:
            step = np.linalg.solve(monodromy - np.eye(4), -resid)
        except np.linalg.LinAlgError:
            return None, None, rel, math.nan, periods
        s = s + step
        if float(np.abs(s - s0).max()) > opt.newton_trust * _scale(s0):
            return None, None, rel, math.nan, periods
    return None, None, math.inf, math.nan, periods


def _settle(law: ForceLaw, s0: NDArray[np.float64], Omega: float, opt: SettleOptions) -> SteadyState:
    """Settle one station from s0 at φ ≡ 0: Newton-accelerated when allowed, else plain marching."""
    periods = 0
    s = s0.copy()
    if opt.accelerate and np.abs(s).max() > 0:
        s_star, run, resid, mu, used = _newton(law, s, Omega, opt)
        periods += used
        if s_star is not None and mu < 1.0:
            H = first_harmonic(run.samples[:, :, 0])
            return SteadyState(Omega, complex(H[0]), complex(H[1]), s_star, True, False, periods, mu,
                               True, resid)
    prev: NDArray[np.complex128] | None = None
    prev_change = math.inf
    quiet = 0
    since_newton = 0
    while periods < opt.max_periods:
        run = propagate(law, s, Omega, method=opt.method, steps_per_period=opt.steps_per_period,
                        rtol=opt.rtol, atol=opt.atol, kernel=opt.kernel)
        periods += 1
        since_newton += 1
        H = first_harmonic(run.samples[:, :, 0])
        if run.pulled_in[0]:
            return SteadyState(Omega, complex(H[0]), complex(H[1]), run.state[:, 0], False, True, periods,
                               math.nan, False, math.inf)
        s_new = run.state[:, 0]
        if prev is not None:
            change = float(np.abs(H - prev).max())
            ratio = min(change / prev_change, 0.999) if prev_change > 0 else 0.0
            # remaining change of a geometrically decaying transient: change·r/(1 − r)
            remaining = change * max(ratio, 0.0) / (1.0 - max(ratio, 0.0))
            size = max(float(np.abs(H).max()), 1e-12)
            quiet = quiet + 1 if max(change, remaining) <= opt.settle_tol * size else 0
            if quiet >= 3:
                resid = float(np.abs(s_new - s).max()) / _scale(s_new)
                return SteadyState(Omega, complex(H[0]), complex(H[1]), s_new, True, False, periods,
                                   math.nan, False, resid)
            if opt.accelerate and since_newton >= opt.newton_every and ratio < 0.999:
                since_newton = 0
                s_star, nrun, resid, mu, used = _newton(law, s_new, Omega, opt)
                periods += used
                if s_star is not None and mu < 1.0:
                    Hn = first_harmonic(nrun.samples[:, :, 0])
                    return SteadyState(Omega, complex(Hn[0]), complex(Hn[1]), s_star, True, False,
                                       periods, mu, True, resid)
            prev_change = change
        prev = H
        s = s_new
    warnings.warn(f"station Omega={Omega:.6g} did not settle to {opt.settle_tol:g} within "
                  f"{opt.max_periods} periods", ConvergenceWarning, stacklevel=3)
    return SteadyState(Omega, complex(H[0]), complex(H[1]), s, False, False, periods, math.nan, False,
                       math.nan)


def _law_for(model: GyroscopeModel | NondimParams, force_law: str, harmonic_force: float) -> ForceLaw:
    p = model.nondim if isinstance(model, GyroscopeModel) else model
    if not isinstance(p, NondimParams):
        raise ParameterError(f"model must be a GyroscopeModel or NondimParams; got {type(model).__name__}.")
    return ForceLaw(p, force_law, harmonic_force)


def _options(**kw: Any) -> SettleOptions:
    known = sorted(SettleOptions.__dataclass_fields__)
    unknown = sorted(set(kw) - set(known))
    if unknown:
        raise ParameterError(f"Unknown option(s) {unknown}; known: {known}.")
    opt = SettleOptions(**kw)
    if opt.method not in METHODS:
        raise ParameterError(f"method must be one of {METHODS}; got {opt.method!r}.")
    if not (opt.settle_tol > 0 and math.isfinite(opt.settle_tol)):
        raise ParameterError(f"settle_tol must be finite and > 0; got {opt.settle_tol!r}.")
    if not (isinstance(opt.steps_per_period, int) and opt.steps_per_period >= 8):
        raise ParameterError(f"steps_per_period must be an int >= 8; got {opt.steps_per_period!r}.")
    if not (isinstance(opt.max_periods, int) and opt.max_periods >= 2):
        raise ParameterError(f"max_periods must be an int >= 2; got {opt.max_periods!r}.")
    return opt


def _initial(initial_state: ArrayLike | None) -> NDArray[np.float64]:
    if initial_state is None:
        return np.zeros(4)
    s = np.asarray(initial_state, dtype=float)
    if s.shape != (4,) or not np.all(np.isfinite(s)) or np.abs(s[:2]).max() >= 1.0:
        raise ParameterError(f"initial_state must be 4 finite numbers [X, Y, X', Y'] with |X|, |Y| < 1; "
                             f"got {initial_state!r}.")
    return s


def steady_state(model: GyroscopeModel | NondimParams, Omega: float, *,
                 initial_state: ArrayLike | None = None, force_law: str = "exact",
                 harmonic_force: float = 0.0, **options: Any) -> SteadyState:
    """Settle the response at one forcing frequency Ω from `initial_state` (default: rest).

    Options are those of :class:`SettleOptions` (method, steps_per_period, settle_tol, max_periods,
    accelerate, newton_trust, newton_every, rtol, atol).
    """
    law = _law_for(model, force_law, harmonic_force)
    opt = _options(**options)
    om = float(Omega)
    if not (math.isfinite(om) and om > 0):
        raise ParameterError(f"Omega must be finite and > 0; got {Omega!r}.")
    return _settle(law, _initial(initial_state), om, opt)


@dataclass(frozen=True)
class SweepResponse:
    """A stepped frequency sweep (stations in traversal order).

    ``Omega`` non-dim frequency, ``omega_rad_per_s`` = Ω·ω_x, ``A_d_m``/``A_s_m`` first-harmonic drive
    and sense amplitudes in metres (NaN after pull-in), ``pulled_in`` whether the sweep ended in
    pull-in, ``pull_in_Omega`` the station where it did (None otherwise); ``state`` (n, 4) the settled
    [X, Y, X', Y'] at φ ≡ 0 per station (a sweep can be continued from any of them); ``floquet_max``
    the largest Floquet-multiplier modulus where Newton computed it (< 1: stable), else NaN;
    ``periods`` period-map evaluations per station (a Newton iteration counts one).
    """

    direction: str
    Omega: NDArray[np.float64]
    omega_rad_per_s: NDArray[np.float64]
    A_d_m: NDArray[np.float64]
    A_s_m: NDArray[np.float64]
    phase_d_rad: NDArray[np.float64]
    phase_s_rad: NDArray[np.float64]
    settled: NDArray[np.bool_]
    periods: NDArray[np.int64]
    newton: NDArray[np.bool_]
    floquet_max: NDArray[np.float64]
    state: NDArray[np.float64]
    pulled_in: bool
    pull_in_Omega: float | None
    method: str
    force_law: str
    steps_per_period: int
    x0_m: float
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def A_d(self) -> NDArray[np.float64]:
        return self.A_d_m / self.x0_m

    @property
    def A_s(self) -> NDArray[np.float64]:
        return self.A_s_m / self.x0_m

    def to_dict(self) -> dict[str, Any]:
        def clean(a: NDArray[Any]) -> list[Any]:
            return [None if (isinstance(v, float) and not math.isfinite(v)) else v for v in a.tolist()]

        return {
            "schema": "gyrobeam/dynamics-sweep", "schema_version": 1, "direction": self.direction,
            "Omega": clean(self.Omega), "omega_rad_per_s": clean(self.omega_rad_per_s),
            "A_d_m": clean(self.A_d_m), "A_s_m": clean(self.A_s_m),
            "phase_d_rad": clean(self.phase_d_rad), "phase_s_rad": clean(self.phase_s_rad),
            "settled": self.settled.tolist(), "periods": self.periods.tolist(),
            "newton": self.newton.tolist(), "floquet_max": clean(self.floquet_max),
            "state_at_phase0": [clean(row) for row in self.state], "pulled_in": self.pulled_in,
            "pull_in_Omega": self.pull_in_Omega, "method": self.method, "force_law": self.force_law,
            "steps_per_period": self.steps_per_period, "x0_m": self.x0_m, **self.meta,
        }


def frequency_sweep(model: GyroscopeModel | NondimParams, Omega: Sequence[float] | ArrayLike, *,
                    direction: str = "up", initial_state: ArrayLike | None = None,
                    force_law: str = "exact", harmonic_force: float = 0.0,
                    **options: Any) -> SweepResponse:
    """Stepped frequency sweep that carries the state from station to station.

    Parameters
    ----------
    model : GyroscopeModel or NondimParams
    Omega : array_like
        Distinct positive frequencies (Ω = ω/ω_x); they are traversed increasing for
        ``direction="up"`` and decreasing for ``"down"``, whatever their given order.
    initial_state : array (4,), optional
        [X, Y, X', Y'] at the first station (default: rest).
    force_law : "exact", "taylor" or "harmonic"
    **options
        :class:`SettleOptions` fields.

    Settling: each station starts from the previous station's state at φ ≡ 0 (continuous forcing
    phase). With ``accelerate=True`` (default) Newton's method on the one-period map, started from the
    carried state, is tried first; it is accepted only if it converges (periodicity residual
    ‖P(s) − s‖ ≤ 0.1·settle_tol·‖s‖, so every harmonic is stationary), the orbit is stable (all Floquet
    multipliers inside the unit circle) and stays within ``newton_trust``·‖s0‖ of the carried state.
    Otherwise the station is marched period by period until the first harmonics of X and Y change by
    less than settle_tol (relative, including the geometric estimate of the remaining transient) for
    three consecutive periods, with Newton retried every ``newton_every`` periods of decaying
    transient. Pull-in (|X| or |Y| reaching the barrier peak X_p) ends the sweep.
    """
    if direction not in ("up", "down"):
        raise ParameterError(f"direction must be 'up' or 'down'; got {direction!r}.")
    om = np.asarray(Omega, dtype=float).ravel()
    if om.size == 0 or not np.all(np.isfinite(om) & (om > 0)):
        raise ParameterError(f"Omega must be a non-empty array of finite values > 0; got {Omega!r}.")
    om = np.sort(om)
    if np.any(np.diff(om) == 0):
        raise ParameterError("Omega values must be distinct.")
    if direction == "down":
        om = om[::-1]
    law = _law_for(model, force_law, harmonic_force)
    opt = _options(**options)
    p = law.p
    s = _initial(initial_state)
    n = om.size
    H = np.full((n, 2), np.nan, dtype=complex)
    settled = np.zeros(n, dtype=bool)
    periods = np.zeros(n, dtype=np.int64)
    newton = np.zeros(n, dtype=bool)
    states = np.full((n, 4), np.nan)
    floquet = np.full(n, np.nan)
    pull_in_Omega = None
    for i, w in enumerate(om):
        st = _settle(law, s, float(w), opt)
        periods[i], settled[i], newton[i], floquet[i] = st.periods, st.settled, st.newton, st.floquet_max
        logger.debug("station %d/%d Omega=%.6f A_d=%.4g periods=%d newton=%s", i + 1, n, w, st.A_d,
                     st.periods, st.newton)
        if (i + 1) % max(1, n // 10) == 0:
            logger.info("sweep %s: %d/%d stations, Omega=%.6f, A_d=%.4g x0", direction, i + 1, n, w, st.A_d)
        if st.pulled_in:
            pull_in_Omega = float(w)
            logger.info("pull-in at Omega=%.6f after %d periods", w, st.periods)
            break
        H[i] = (st.H_X, st.H_Y)
        s = states[i] = st.state
    x0 = p.x0_m
    return SweepResponse(
        direction=direction, Omega=om, omega_rad_per_s=om * p.omega_x_rad_per_s,
        A_d_m=np.abs(H[:, 0]) * x0, A_s_m=np.abs(H[:, 1]) * x0,
        phase_d_rad=np.angle(H[:, 0]), phase_s_rad=np.angle(H[:, 1]), settled=settled, periods=periods,
        newton=newton, floquet_max=floquet, state=states, pulled_in=pull_in_Omega is not None, pull_in_Omega=pull_in_Omega,
        method=opt.method, force_law=force_law, steps_per_period=opt.steps_per_period, x0_m=x0,
        meta={"pull_in_threshold": law.pull_in_threshold if math.isfinite(law.pull_in_threshold) else None,
              "settle_tol": opt.settle_tol, "accelerate": opt.accelerate})
