"""Transition sets B, H and DL of the drive slow flow in the V_D–V_A plane (paper Sec. 4.1, eqs. 29–32).

With u = (p1, q1) (Cartesian form of (A1, θ1), see :mod:`dynamics.averaging.slowflow`), λ = σ and
G(u, λ; V_D, V_A) = Ω·u' (the drive slow flow), each set is the projection onto (V_D, V_A) of the
solutions of an extended system, solved by Newton and continued in V_D by pseudo-arclength:

* **H** (hysteresis, eq. 31): G = 0, det G_u = 0, ψᵀ G_uu[v, v] = 0 with G_u v = 0 and ψᵀ G_u = 0,
  v = (−G1v, G1u), ψ = (G2u, −G1u) (docs/theory/averaging.rst, 'Singularity sets B, H and DL'). Unknowns (p1, q1, σ, V_A) at each V_D.
* **B** (bifurcation, eq. 30): G = 0, det G_u = 0 and rank [G_u | G_λ] < 2 (the minor of G_λ with the
  larger column of G_u; eq. 30 uses the first column, which can vanish in Cartesian coordinates).
* **DL** (double limit, eq. 32): two distinct folds Z1 ≠ Z2 at one σ: G(Z_i) = 0, det G_u(Z_i) = 0.
  Unknowns (Z1, Z2, σ, V_A).

These conditions are invariant under the change from the paper's (A1, θ1) to (p1, q1) and under
using θ1' or A1θ1': at a zero of G the Jacobians differ by non-singular factors.
G, G_u and G_uu are exact quadratures (:class:`dynamics.averaging.slowflow.SlowFlow`); the Jacobian of the
extended system is a central difference of these exact quantities.

Seeds come from the response-curve topology (:func:`dynamics.averaging.regions.curve_topology`) along the
ray V_A = V_D: where the topology changes (A|B → H, B|C → B, C|D → DL) the threshold is bisected and the
response there gives the initial guess. (H is also the region boundary A|B; B is one only at low V_D; DL
bounds the topology, and region C ends below it where a down-sweep's jump starts to overshoot X_p. The
batched engine finds the same sets as topology boundaries, :mod:`dynamics.batch.boundaries`; this
continuation is its check.) The drive does not depend on the sense, so G is the drive pair alone.

The sets are averaging results and hold where the averaging does
(:mod:`dynamics.averaging.validity`): the ray is scanned up to its last voltage inside that range and a
curve ends ("averaging-validity") where it leaves it. For Table 1 neither happens: the forcing F0 ∝
V_D·V_A is nearly constant along each set (at θ = 0: H at F0 ≈ 0.0023, B at 0.006–0.007, DL at 0.018–0.021,
against the bound 0.2).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from dynamics.averaging.continuation import (FAILED_ENDS, ContinuationOptions, ContinuationProblem, NewtonOptions,
                                             continuation,
                                             correct, locate_event)
from dynamics.averaging.regions import curve_topology
from dynamics.averaging.response import FrequencyResponse, frequency_response
from dynamics.averaging.slowflow import SlowFlow
from dynamics.averaging.validity import REGION_WINDOW, averaging_problem
from dynamics.core.model import GyroscopeModel, NondimParams
from dynamics.core.pullin import pull_in_point
from dynamics.errors import DynamicsError
from dynamics.numerics import bisect, crossings

__all__ = ["TRANSITION_KINDS", "TransitionCurve", "TransitionSets", "ExtendedSystem", "transition_sets",
           "MAX_RAY_POINTS", "DEFAULT_RAY_POINTS"]

log = logging.getLogger(__name__)
Array = NDArray[np.float64]

#: The three sets and the region boundary each one is (Fig. 12).
TRANSITION_KINDS = {"H": "A|B (hysteresis: fold pair born at a cusp)",
                    "B": "B|C (bifurcation: the response curve pinches into two)",
                    "DL": "C|D (double limit: the two curves' folds at one frequency)"}
_VSCALE = 10.0          # voltages enter the unknowns in units of 10 V
#: Most voltages of the seed ray (one region classification each, ≈ 0.05 s, plus bisections), and the default.
MAX_RAY_POINTS = 200
DEFAULT_RAY_POINTS = 30
_TRANSITION_OPTIONS = ContinuationOptions(ds_initial=0.02, ds_min=1e-6, ds_max=0.12, max_steps=600,
                                          max_turn_rad=0.35, newton=NewtonOptions(tol=1e-9, max_iter=10))


class ExtendedSystem:
    """Residual Φ(w) of one transition set; w = (x, V_A/10 V, V_D/10 V).

    x = (p1, q1, σ) for "H" and "B", (p1, q1, p1', q1', σ) for "DL". `params` is the model at a
    reference V_D (``vd_ref_V``); other voltages rescale E ∝ V_D² and set β = V_A/V_D.
    """

    def __init__(self, kind: str, params: NondimParams, vd_ref_V: float, force_law: str = "taylor") -> None:
        if kind not in TRANSITION_KINDS:
            raise DynamicsError(f"transition set must be one of {list(TRANSITION_KINDS)}; got {kind!r}.")
        self.kind, self.params, self.vd_ref, self.force_law = kind, params, float(vd_ref_V), force_law
        self.n = 6 if kind == "DL" else 4
        self.xi = float(params.xi)

    def params_at(self, vd_V: float, va_V: float) -> NondimParams:
        return self.params.replace(E=self.params.E * (vd_V / self.vd_ref) ** 2, beta=va_V / vd_V)

    def residual(self, w: Array) -> Array:
        va, vd = w[-2] * _VSCALE, w[-1] * _VSCALE
        sigma = w[-3]
        # a continuation trial may step to V_D <= 0 or to Omega^2 = 1 + sigma <= 0 (no frequency): no residual
        # there (NaN), which the corrector rejects and retries with a shorter step
        if not (vd > 0 and 1.0 + sigma > 0 and np.all(np.isfinite(w))):
            return np.full(self.n, np.nan)
        flow = SlowFlow(self.params_at(vd, va), self.force_law)
        xi = self.xi
        if self.kind == "DL":
            pq = np.array([w[0:2], w[2:4]])
            S, J = flow.drive_derivatives(pq, w[4], order=1)
            det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
            return np.concatenate([S[0] / xi, [det[0] / xi**2], S[1] / xi, [det[1] / xi**2]])
        S, J, H = flow.drive_derivatives(w[:2], w[2], order=2)
        a, b, c, d = J[0, 0], J[0, 1], J[1, 0], J[1, 1]
        det = a * d - b * c
        if self.kind == "B":
            # rank [G_u | G_σ] < 2: the minor of G_σ with the larger column of G_u (the paper's
            # G1u G2λ − G1λ G2u uses the first column, which can vanish in Cartesian coordinates)
            g1, g2 = J[0, 2], J[1, 2]
            if math.hypot(a, c) >= math.hypot(b, d):
                extra = (a * g2 - g1 * c) / (math.hypot(a, c) * xi)
            else:
                extra = (b * g2 - g1 * d) / (math.hypot(b, d) * xi)
        else:
            psi = np.array([c, -a]) / math.hypot(c, a)
            v = np.array([-b, a]) / math.hypot(a, b)
            f = np.einsum("ijk,j,k->i", H[:, :2, :2], v, v)
            extra = psi @ f
        return np.array([S[0] / xi, S[1] / xi, det / xi**2, extra])

    def fun(self, w: Array) -> tuple[Array, Array]:
        """Φ(w) and its Jacobian by central differences (h = 1e-7 per unknown)."""
        F = self.residual(w)
        J = np.empty((self.n, len(w)))
        for j in range(len(w)):
            h = 1e-7 * max(1.0, abs(w[j]))
            wp, wm = w.copy(), w.copy()
            wp[j] += h
            wm[j] -= h
            J[:, j] = (self.residual(wp) - self.residual(wm)) / (2 * h)
        return F, J

    def amplitudes(self, w: Array) -> list[float]:
        if self.kind == "DL":
            return [math.hypot(w[0], w[1]), math.hypot(w[2], w[3])]
        return [math.hypot(w[0], w[1])]


@dataclass(frozen=True)
class TransitionCurve:
    """One continued branch of a transition set: voltages in V and the state at each point.

    ``states`` rows are x = (p1, q1, σ) (H, B) or (p1, q1, p1', q1', σ) (DL), non-dimensional.
    """

    kind: str
    vd_V: Array
    va_V: Array
    states: Array
    end_reasons: tuple[str, str]

    @property
    def Omega(self) -> Array:
        return np.sqrt(1.0 + self.states[:, -1])

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "meaning": TRANSITION_KINDS[self.kind], "vd_V": self.vd_V.tolist(),
                "va_V": self.va_V.tolist(), "Omega": self.Omega.tolist(),
                "A_d": [[math.hypot(r[0], r[1])] + ([math.hypot(r[2], r[3])] if self.kind == "DL" else [])
                        for r in self.states],
                "ends": list(self.end_reasons)}


@dataclass(frozen=True)
class TransitionSets:
    """Transition sets at one inclination; ``seeds`` records where each curve was started.

    ``success`` is False when the corrector failed at a seed or a curve's continuation gave up
    (:data:`~dynamics.averaging.continuation.FAILED_ENDS`); ``message`` lists the sets found and every note."""

    theta_deg: float
    force_factor: float
    force_law: str
    curves: list[TransitionCurve]
    seeds: list[dict[str, Any]]
    vd_range_V: tuple[float, float]
    success: bool
    message: str

    def to_dict(self) -> dict[str, Any]:
        return {"schema": "gyrobeam/transition-sets", "schema_version": 1, "theta_deg": self.theta_deg,
                "force_factor": self.force_factor, "force_law": self.force_law,
                "vd_range_V": list(self.vd_range_V), "curves": [c.to_dict() for c in self.curves],
                "seeds": self.seeds, "success": self.success, "message": self.message}

    def va_on(self, kind: str, vd_V: float) -> list[float]:
        """V_A (V) where the set `kind` crosses the vertical line V_D = vd_V (linear interpolation)."""
        out = [float(c.va_V[i] + w * (c.va_V[i + 1] - c.va_V[i]))
               for c in self.curves if c.kind == kind for i, w in crossings(c.vd_V, vd_V)]
        return sorted(set(round(v, 9) for v in out))


# ---------------------------------------------------------------------------------------------------
# Seeds from region changes
# ---------------------------------------------------------------------------------------------------

#: Finer steps for the response that supplies an initial guess (closest approach of two curves).
_GUESS_OPTIONS = ContinuationOptions(ds_initial=1e-3, ds_max=4e-3)


def _response(model_at: Callable[[float], GyroscopeModel], v: float, window: tuple[float, float],
              force_law: str, options: ContinuationOptions | None = None) -> FrequencyResponse:
    return frequency_response(model_at(v), window=window, force_law=force_law, multistart=False,
                              sense=False, options=options)


def _guess(kind: str, resp: FrequencyResponse) -> Array | None:
    """Initial x for the extended system from a response just inside the 'later' region."""
    drive = [f for f in resp.folds if f.kind == "drive"]
    if kind == "H":
        main = [f for f in drive if f.branch == 0]
        if len(main) < 2:
            return None
        pair = sorted(main, key=lambda f: f.sigma)[:2]
        return np.append(0.5 * (pair[0].z[:2] + pair[1].z[:2]), 0.5 * (pair[0].sigma + pair[1].sigma))
    start = [b for b in resp.branches if b.end_reasons[0] == "omega-min"]
    end = [b for b in resp.branches if b.end_reasons[0] == "omega-max"]
    if not start or not end:
        return None
    if kind == "B":
        # just past the pinch the two curves pass close to each other between their upper folds;
        # points above the highest fold (the tails crowding towards A = 1) are excluded
        a_cap = max((math.hypot(*f.z[:2]) for f in drive), default=1.0) + 1e-9
        Ya = np.column_stack([start[0].z[:, :2], start[0].sigma])[start[0].A_d <= a_cap]
        Yb = np.column_stack([end[0].z[:, :2], end[0].sigma])[end[0].A_d <= a_cap]
        if not len(Ya) or not len(Yb):
            return None
        d = np.linalg.norm(Ya[:, None, :] - Yb[None, :, :], axis=-1)
        i, j = np.unravel_index(np.argmin(d), d.shape)
        return 0.5 * (Ya[i] + Yb[j])
    top = curve_topology(resp)
    fu, fd = top.up_fold, top.down_fold
    if fu is None or fd is None:
        return None
    return np.concatenate([fu.z[:2], fd.z[:2], [0.5 * (fu.sigma + fd.sigma)]])


def _seeds_on_ray(model_at: Callable[[float], GyroscopeModel], window: tuple[float, float], force_law: str,
                  v_grid: Array) -> list[dict[str, Any]]:
    """Region changes along V_A = V_D = v, bisected to 1e-3 V, with extended-system guesses."""
    order = "ABCD"

    def region_at(v: float) -> str:
        return curve_topology(_response(model_at, v, window, force_law)).letter

    regions = [region_at(v) for v in v_grid]
    seeds = []
    kinds = {("A", "B"): "H", ("B", "C"): "B", ("C", "D"): "DL"}
    for k in range(len(v_grid) - 1):
        r0, r1 = regions[k], regions[k + 1]
        if r0 == r1:
            continue
        def not_past_r0(v: float, r0: str = r0) -> bool:
            return order.index(region_at(v)) <= order.index(r0)

        lo, hi = bisect(not_past_r0, float(v_grid[k]), float(v_grid[k + 1]), 1e-3)
        kind = kinds.get((r0, r1))
        if kind is None:
            log.warning("region jumps %s -> %s between V=%.3f and %.3f; no single transition set", r0, r1, lo, hi)
            seeds.append({"from": r0, "to": r1, "v_V": hi, "kind": None})
            continue
        # 0.1 % inside the later region: near a pinch a coarse continuation may hop between the two
        # close curves, so the bisected threshold is only good to about that
        guess = _guess(kind, _response(model_at, hi * 1.001, window, force_law, _GUESS_OPTIONS))
        seeds.append({"from": r0, "to": r1, "v_V": hi, "kind": kind, "guess": guess})
    return seeds


# ---------------------------------------------------------------------------------------------------
# Continuation of one set
# ---------------------------------------------------------------------------------------------------

def _continue_set(system: ExtendedSystem, w0: Array, vd_range: tuple[float, float], va_max: float,
                  opts: ContinuationOptions) -> TransitionCurve:
    d_lo, d_hi = vd_range[0] / _VSCALE, vd_range[1] / _VSCALE
    a_max = va_max / _VSCALE

    def x_pull_in(w: Array) -> float:
        p = system.params_at(w[-1] * _VSCALE, max(w[-2], 1e-9) * _VSCALE)
        try:
            return pull_in_point(p)
        except DynamicsError:
            return 0.0

    def stop(y0: Array, t0: Array, y1: Array, t1: Array) -> tuple[str, Array, Array] | None:
        ds = float(np.linalg.norm(y1 - y0)) * 1.05
        for idx, bound, name in ((-1, d_lo, "vd-min"), (-1, d_hi, "vd-max"), (-2, 0.0, "va-zero"),
                                 (-2, a_max, "va-max")):
            if (y1[idx] - bound) * (y0[idx] - bound) < 0:
                def beyond(y: Array, t: Array, i: int = idx, b: float = bound) -> float:
                    return float(y[i] - b)

                p = locate_event(system.fun, y0, t0, ds, beyond, opts)
                return (name, *(p if p is not None else (y1, t1)))
        if max(system.amplitudes(y1)) >= x_pull_in(y1):
            return ("pull-in", y1, t1)
        if averaging_problem(system.params_at(y1[-1] * _VSCALE, max(y1[-2], 1e-9) * _VSCALE)) is not None:
            return ("averaging-validity", y1, t1)
        if system.kind == "DL" and math.dist(y1[0:2], y1[2:4]) < 1e-3:
            return ("folds-merge", y1, t1)
        return None

    branch = continuation(ContinuationProblem(system.fun, stop), w0, opts, detect_folds=False)
    Y = branch.y
    return TransitionCurve(system.kind, Y[:, -1] * _VSCALE, Y[:, -2] * _VSCALE, Y[:, :-2], branch.end_reasons)


def check_set_ranges(model: GyroscopeModel, vd_range_V: tuple[float, float], va_max_V: float) -> tuple[float, float]:
    """(lo, hi) of `vd_range_V` [V] after checking 0 < lo < hi and 0 < `va_max_V`, both at most the model's
    breakdown voltage; raises DynamicsError naming the value otherwise."""
    lo, hi = (float(v) for v in vd_range_V)
    v_max = model.max_voltage_V
    if not (0 < lo < hi <= v_max):
        raise DynamicsError(f"vd_range_V must satisfy 0 < lo < hi <= {v_max:.4g} V (the breakdown voltage of the "
                            f"finger gap); got {vd_range_V!r}.")
    if not (0 < va_max_V <= v_max):
        raise DynamicsError(f"va_max_V must be in (0, {v_max:.4g}] V; got {va_max_V!r}.")
    return lo, hi


def transition_sets(model: GyroscopeModel, *, vd_range_V: tuple[float, float] = (2.0, 60.0),
                    va_max_V: float = 80.0, window: tuple[float, float] = REGION_WINDOW, force_law: str = "taylor",
                    ray_V: Array | None = None) -> TransitionSets:
    """Transition sets H, B, DL of a gyroscope model at its θ (V_D, V_A of `model` are ignored).

    Parameters
    ----------
    model : GyroscopeModel
        Supplies θ, T, stiffness and force factor; :meth:`with_operating_point` changes the voltages.
    vd_range_V : (float, float)
        V_D interval of the continuation in volts.
    va_max_V : float
        Stop a curve when V_A exceeds this (V).
    ray_V : array, optional
        Voltages V_A = V_D scanned for seeds (default :data:`DEFAULT_RAY_POINTS` geometric over
        `vd_range_V`; at most :data:`MAX_RAY_POINTS`), scanned up to the last one where the averaging holds.

    Raises
    ------
    DynamicsError
        For a bad voltage range or ray: voltages must be > 0 and at most the model's
        :attr:`~dynamics.core.model.GyroscopeModel.max_voltage_V`.
    """
    lo, hi = check_set_ranges(model, vd_range_V, va_max_V)
    v_max = model.max_voltage_V
    grid = (np.geomspace(lo, min(hi, 0.5 * v_max), DEFAULT_RAY_POINTS) if ray_V is None
            else np.asarray(ray_V, dtype=float).ravel())
    if not (2 <= grid.size <= MAX_RAY_POINTS and np.all(np.isfinite(grid) & (grid > 0) & (2 * grid <= v_max))
            and np.all(np.diff(grid) > 0)):
        raise DynamicsError(f"ray_V must be 2 to {MAX_RAY_POINTS} increasing voltages in (0, {v_max / 2:.4g}] V; "
                            f"got {ray_V!r}.")

    def model_at(v: float) -> GyroscopeModel:
        return model.with_operating_point(vd_V=v, va_V=v)

    notes: list[str] = []
    for k, v in enumerate(grid):
        problem = averaging_problem(model_at(float(v)))
        if problem is not None:
            notes.append(f"ray V_A = V_D scanned up to {grid[k - 1]:g} V, the averaging does not hold beyond"
                         if k else f"no ray point inside the averaging's range ({problem})")
            log.info("transition sets: %s: %s", notes[-1], problem)
            grid = grid[:k]
            break
    vd_ref = float(model.vd_V)
    base = model.nondim
    t0 = time.perf_counter()
    log.info("transition sets, theta = %g deg: regions on the ray V_A = V_D at %d voltages, %g..%g V",
             model.theta_deg, grid.size, grid[0] if grid.size else math.nan, grid[-1] if grid.size else math.nan)
    seeds = _seeds_on_ray(model_at, window, force_law, grid) if grid.size >= 2 else []
    log.info("transition sets: %d region change(s) on the ray (%.1f s)", len(seeds), time.perf_counter() - t0)
    curves: list[TransitionCurve] = []
    seeds_out: list[dict[str, Any]] = []
    for i_seed, seed in enumerate(seeds, 1):
        kind, guess = seed["kind"], seed.get("guess")
        seed_out = {k: v for k, v in seed.items() if k != "guess"}
        if kind is None or guess is None:
            notes.append(f"no guess for the {seed['from']}|{seed['to']} change at V={seed['v_V']:.3f} V")
            seed_out["converged"] = False
        else:
            system = ExtendedSystem(kind, base, vd_ref, force_law)
            v = seed["v_V"] / _VSCALE
            w_pred = np.concatenate([guess, [v, v]])
            t_fix = np.zeros(len(w_pred))
            t_fix[-1] = 1.0
            res = correct(system.fun, w_pred, t_fix, NewtonOptions(tol=1e-10, max_iter=30))
            seed_out["converged"] = res is not None
            if res is None:
                notes.append(f"Newton failed for {kind} at V_D={seed['v_V']:.3f} V")
            else:
                w0 = res[0]
                seed_out["va_V"] = float(w0[-2] * _VSCALE)
                t1 = time.perf_counter()
                log.info("transition sets: continuing set %s from V_D = %.3f V (%d/%d)", kind, seed["v_V"], i_seed,
                         len(seeds))
                curves.append(_continue_set(system, w0, (lo, hi), va_max_V, _TRANSITION_OPTIONS))
                log.info("transition sets: set %s: %d points, ends %s (%.1f s)", kind, len(curves[-1].vd_V),
                         "/".join(curves[-1].end_reasons), time.perf_counter() - t1)
        seeds_out.append(seed_out)
    found = sorted({c.kind for c in curves})
    gave_up = [f"set {c.kind} ends {'/'.join(c.end_reasons)}" for c in curves if set(c.end_reasons) & set(FAILED_ENDS)]
    ok = all(s.get("converged", True) for s in seeds_out) and not gave_up
    msg = f"sets found: {found}" + (f"; {'; '.join(notes + gave_up)}" if notes or gave_up else "")
    return TransitionSets(float(model.theta_deg), float(model.params.force_factor), force_law, curves,
                          seeds_out, (lo, hi), ok, msg)
