"""Transition sets H, B and DL on the batched engine: the boundaries of the curve topology (docs/theory/batch.rst).

The sets are the boundaries of the response curve's topology (:mod:`dynamics.averaging.regions`):
H = A|B (a fold pair is born at a cusp), B = B|C (the curve pinches into two), DL = C|D (the up-sweep's
and the down-sweep's folds at one Ω). Each is found in three steps, every step on all points at once:

1. a coarse map of the topology (:func:`curve_topologies`: the engine's curve walks of
   :mod:`dynamics.batch.trace`, no jumps) on a grid of V_D over the requested range and, at each V_D, of
   V_A geometric up to the highest V_A asked for;
2. at every V_D where the topology along V_A changes from the set's lower letter to its upper one, the
   set's defining equations are solved by Newton with V_A as an unknown, from the folds the walk found
   on the upper side (a bracket where Newton fails is bisected on the topology to :data:`BRACKET_RTOL`
   and tried again);
3. the curve V_A(V_D) is filled in on :data:`CURVE_POINTS` V_D values by Newton from guesses
   interpolated between the solved ones.

The defining equations are those of :mod:`dynamics.averaging.transition` written on the engine's curve
function 𝒢(A, ϑ) (σ eliminated) and its fold function D = dσ/ds along the curve (both from
:mod:`dynamics.batch.trace`): a fold is 𝒢 = D = 0; H is a fold where also det ∂(𝒢, D)/∂(A, ϑ) = 0
(d²σ/ds² = 0: the cusp); B is a singular point of the curve, 𝒢 = 𝒢_A = 𝒢_ϑ = 0 (rank [G_u | G_σ] < 2);
DL is two folds with one σ. The extended system of :mod:`dynamics.averaging.transition` (quadrature slow
flow, continuation) is independent of this and stays the check.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from dynamics.averaging.transition import TransitionCurve, TransitionSets, check_set_ranges
from dynamics.averaging.validity import REGION_WINDOW
from dynamics.batch.coefficients import exact_series_order
from dynamics.batch.engine import OUTSIDE, _cols, _Cols, _linear_state, pull_in_amplitudes, validity
from dynamics.batch.params import NondimBatch, nondim_batch
from dynamics.batch.ranges import voltage_range
from dynamics.batch.trace import OMEGA_MAX, CurveWalk, _evaluate, steady_state_at, walk
from dynamics.core.electrostatics import check_force_law, taylor_coefficients
from dynamics.core.model import GyroscopeModel

__all__ = ["transition_sets_engine", "TopologyBatch", "curve_topologies", "SET_SIDES", "solve_set", "fold_guess",
           "bisect_brackets", "BRACKET_RTOL", "CURVE_POINTS", "MAP_VD_POINTS", "MAP_VA_POINTS", "MAP_VA_DECADES",
           "NEWTON_ITERATIONS"]

log = logging.getLogger(__name__)
Array = NDArray[np.float64]

#: The topology letters each set separates: (below, above) along increasing V_A.
SET_SIDES = {"H": ("A", "B"), "B": ("B", "C"), "DL": ("C", "D")}
#: V_D and V_A values of the coarse topology map (cost ∝ their product, about 1 ms per point).
MAP_VD_POINTS = 10
MAP_VA_POINTS = 22
#: The map's V_A runs geometrically over this many decades below the highest V_A.
MAP_VA_DECADES = 3.0
#: Relative width in V_A to which a bracket is bisected when Newton from the map's guess fails there.
BRACKET_RTOL = 0.02
#: V_D values of each returned curve (geometric over the V_D span where the set was bracketed).
CURVE_POINTS = 48
#: Most Newton iterations; a point not converged by then is dropped.
NEWTON_ITERATIONS = 40
_STEP_TOL = 1e-11          # converged when every unknown moves less than this (A, ϑ in units of x0, rad; ln V_A)
_H_FOLD = 1e-5             # central-difference step for the derivatives of D in the cusp condition
_H_JAC = 1e-7              # forward-difference step of the Newton Jacobian (it only steers: the residual is exact)


@dataclass(frozen=True)
class TopologyBatch:
    """Curve topology per point ("A".."D", or "-" outside the averaging's validity), the two walks' folds
    (``left``: from Ω_lo; ``right``: from Ω_hi, NaN rows where the left curve reached Ω_hi) and X_p."""

    topology: NDArray[np.str_]
    left: CurveWalk
    right_fold_A: Array
    right_fold_theta: Array
    right_fold_Omega: Array
    x_p: Array


def _series(cols: _Cols, law: str, a_max: float) -> Array | None:
    return None if law == "taylor" else taylor_coefficients(cols["c5"], cols["c6"],
                                                            exact_series_order(cols["c5"], cols["c6"], a_max))


def curve_topologies(batch: NondimBatch, *, window: tuple[float, float] = REGION_WINDOW,
                     force_law: str = "taylor") -> TopologyBatch:
    """The response curve's topology at every point of `batch` (flattened): the rule of
    :func:`dynamics.batch.engine.classify` without following the jumps (tests check that they agree)."""
    check_force_law(force_law)
    flat = batch.flat()
    n = flat.size
    valid, _, x_p = validity(flat, window)
    topo = np.full(n, OUTSIDE, dtype="<U1")
    nan = np.full((n, 6), np.nan)
    left_all = CurveWalk(np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64), nan.copy(), nan.copy(),
                         nan.copy(), np.full(n, np.nan))
    right = [nan.copy(), nan.copy(), nan.copy()]
    idx = np.flatnonzero(valid)
    if idx.size == 0:
        return TopologyBatch(topo, left_all, right[0], right[1], right[2], x_p)
    c = _Cols({k: v[idx] for k, v in _cols(flat).items()})
    a_lim = x_p[idx]
    series = _series(c, force_law, float(np.max(a_lim)))
    lo, hi = window
    s_lo, s_hi = np.full(idx.size, lo**2 - 1.0), np.full(idx.size, hi**2 - 1.0)

    def start(cc: _Cols, Om: float, lim: Array, ser: Array | None) -> tuple[Array, Array]:
        m = lim.size
        A0, t0 = _linear_state(cc, np.full(m, Om))
        return steady_state_at(cc, np.minimum(A0, 0.5 * lim), t0, np.full(m, Om**2 - 1.0), force_law, ser)[:2]

    left = walk(c, *start(c, lo, a_lim, series), True, s_lo - 1e-12, s_hi, a_lim, force_law, series)
    one = left.end == OMEGA_MAX
    t = np.where(one, np.where(left.n_folds > 0, "B", "A"), "D")
    two = np.flatnonzero(~one)
    if two.size:
        c2 = _Cols({k: v[two] for k, v in c.items()})
        ser2 = None if series is None else series[two]
        r = walk(c2, *start(c2, hi, a_lim[two], ser2), False, s_lo[two], s_hi[two] + 1e-12, a_lim[two], force_law,
                 ser2)
        u, d = left.fold_Omega[two, 0], r.fold_Omega[:, 0]
        t[two] = np.where(np.isfinite(u) & np.isfinite(d) & (d < u), "C", "D")
        for arr, val in zip(right, (r.fold_A, r.fold_theta, r.fold_Omega)):
            arr[idx[two]] = val
    topo[idx] = t
    for name in ("end", "n_folds", "fold_Omega", "fold_A", "fold_theta", "max_A"):
        getattr(left_all, name)[idx] = getattr(left, name)
    return TopologyBatch(topo, left_all, right[0], right[1], right[2], x_p)


# ---------------------------------------------------------------------------------------------------
# The defining equations, on arrays of points (one V_D each); unknowns y with ln V_A last
# ---------------------------------------------------------------------------------------------------

def _at_va(cols: _Cols, vd: Array, ln_va: Array) -> _Cols:
    """The columns at V_A = exp(ln_va): β = V_A/V_D (ℰ ∝ V_D² is fixed by the point's V_D)."""
    out = _Cols(cols)
    out["beta"] = np.exp(ln_va) / vd
    return out


def _curve(cols: _Cols, A: Array, th: Array, law: str, series: Array | None) -> tuple[Array, ...]:
    """𝒢, 𝒢_A, 𝒢_ϑ, σ_ss and D at (A, ϑ) (:func:`dynamics.batch.trace._evaluate`)."""
    with np.errstate(all="ignore"):        # a Newton trial may leave (0, 1): NaN there, and the point fails
        return _evaluate(cols, A, th, law, series)[:5]


def _residual(kind: str, cols: _Cols, vd: Array, y: Array, law: str, series: Array | None) -> Array:
    """The set's equations at unknowns y (rows: points): (A, ϑ, ln V_A) for H and B, (A1, ϑ1, A2, ϑ2, ln V_A)
    for DL."""
    c = _at_va(cols, vd, y[:, -1])
    xi = c["xi"]
    if kind == "B":
        G, GA, Gt, _, _ = _curve(c, y[:, 0], y[:, 1], law, series)
        return np.stack([G / xi, GA / xi, Gt / xi], axis=1)
    if kind == "H":
        A, th = y[:, 0], y[:, 1]
        G, GA, Gt, _, D = _curve(c, A, th, law, series)
        h = _H_FOLD
        DA = (_curve(c, A + h, th, law, series)[4] - _curve(c, A - h, th, law, series)[4]) / (2 * h)
        Dt = (_curve(c, A, th + h, law, series)[4] - _curve(c, A, th - h, law, series)[4]) / (2 * h)
        return np.stack([G / xi, D / xi**2, (GA * Dt - Gt * DA) / xi**3], axis=1)
    G1, _, _, s1, D1 = _curve(c, y[:, 0], y[:, 1], law, series)
    G2, _, _, s2, D2 = _curve(c, y[:, 2], y[:, 3], law, series)
    return np.stack([G1 / xi, D1 / xi**2, G2 / xi, D2 / xi**2, (s1 - s2) / xi], axis=1)


def solve_set(kind: str, cols: _Cols, vd: Array, y0: Array, law: str = "taylor",
              series: Array | None = None) -> tuple[Array, NDArray[np.bool_]]:
    """Newton on the equations of set `kind` from y0 (one row per point at V_D = vd [V]); returns y and
    whether each point converged (every unknown's step below 1e-11, residual finite). The Jacobian is a
    forward difference of the residual; steps are limited to 0.05 in A, 0.3 rad in ϑ and 0.2 in ln V_A."""
    y = np.array(y0, dtype=float)
    n, k = y.shape
    ok = np.zeros(n, dtype=bool)
    live = np.arange(n)
    cap = np.array([0.05, 0.3] * ((k - 1) // 2) + [0.2])

    def res(rows: NDArray[np.intp], yy: Array) -> Array:
        sub = _Cols({kk: v[rows] for kk, v in cols.items()})
        return _residual(kind, sub, vd[rows], yy, law, None if series is None else series[rows])

    for _ in range(NEWTON_ITERATIONS):
        if live.size == 0:
            break
        yl = y[live]
        F = res(live, yl)
        J = np.empty((live.size, k, k))
        for j in range(k):
            step = np.zeros(k)
            step[j] = _H_JAC
            J[:, :, j] = (res(live, yl + step) - F) / _H_JAC
        good = np.all(np.isfinite(F), axis=1) & np.all(np.isfinite(J), axis=(1, 2))
        good &= np.abs(np.linalg.det(np.where(good[:, None, None], J, np.eye(k)))) > 1e-300
        dy = np.zeros_like(yl)
        if np.any(good):
            dy[good] = np.linalg.solve(J[good], -F[good][..., None])[..., 0]
        scale = np.max(np.abs(dy) / cap, axis=1)
        dy /= np.maximum(scale, 1.0)[:, None]
        y[live] = yl + dy
        done = good & (np.max(np.abs(dy), axis=1) < _STEP_TOL)
        ok[live[done]] = True
        live = live[good & ~done]
    return y, ok


# ---------------------------------------------------------------------------------------------------
# Guesses from the walks' folds, brackets and their bisection
# ---------------------------------------------------------------------------------------------------

def fold_guess(kind: str, top: TopologyBatch, rows: NDArray[np.intp]) -> Array:
    """(A, ϑ[, A2, ϑ2]) guesses at points `rows` of a topology map, taken on the set's upper side: H the
    midpoint of the left curve's two folds, B the left curve's up fold (the pinch forms just above it),
    DL the up fold of the left curve and the down fold of the right one."""
    L = top.left
    if kind == "DL":
        return np.stack([L.fold_A[rows, 0], L.fold_theta[rows, 0], top.right_fold_A[rows, 0],
                         top.right_fold_theta[rows, 0]], axis=1)
    if kind == "H":
        return np.stack([0.5 * (L.fold_A[rows, 0] + L.fold_A[rows, 1]),
                         0.5 * (L.fold_theta[rows, 0] + L.fold_theta[rows, 1])], axis=1)
    return np.stack([L.fold_A[rows, 0], L.fold_theta[rows, 0]], axis=1)


def bisect_brackets(topology_at: Callable[[Array, Array], TopologyBatch], vd: Array, lo: Array, hi: Array,
                    below: str, above: str, rtol: float) -> tuple[Array, Array, TopologyBatch]:
    """Narrow brackets [lo, hi] in V_A (topology `below` at lo, `above` at hi, at V_D = vd) by bisection of the
    topology in ln V_A until hi/lo − 1 ≤ rtol (at most 40 halvings); a midpoint of neither letter ends that
    bracket's narrowing (another boundary lies in between). Returns lo, hi and the topology at hi."""
    lo, hi = lo.copy(), hi.copy()
    top_hi = topology_at(vd, hi)
    for _ in range(40):
        live = np.flatnonzero(hi / lo - 1.0 > rtol)
        if live.size == 0:
            break
        mid = np.sqrt(lo[live] * hi[live])
        t = topology_at(vd[live], mid)
        is_above, is_below = t.topology == above, t.topology == below
        lo[live[is_below]] = mid[is_below]
        hi[live[is_above]] = mid[is_above]
        _copy_rows(top_hi, live[is_above], t, np.flatnonzero(is_above))
        stuck = live[~is_above & ~is_below]
        lo[stuck] = hi[stuck] / (1.0 + rtol)
    return lo, hi, top_hi


def _copy_rows(dst: TopologyBatch, rows: NDArray[np.intp], src: TopologyBatch, src_rows: NDArray[np.intp]) -> None:
    dst.topology[rows] = src.topology[src_rows]
    for name in ("end", "n_folds", "fold_Omega", "fold_A", "fold_theta", "max_A"):
        getattr(dst.left, name)[rows] = getattr(src.left, name)[src_rows]
    for name in ("right_fold_A", "right_fold_theta", "right_fold_Omega", "x_p"):
        getattr(dst, name)[rows] = getattr(src, name)[src_rows]


# ---------------------------------------------------------------------------------------------------
# The sets of one model
# ---------------------------------------------------------------------------------------------------

class _Problem:
    """The model, bounds and law of one call, and the columns at given V_D."""

    def __init__(self, model: GyroscopeModel, vd_range: tuple[float, float], va_max_V: float,
                 window: tuple[float, float], law: str) -> None:
        self.model, self.vd_range, self.va_max, self.window, self.law = model, vd_range, va_max_V, window, law

    def va_top(self, vd: Array) -> Array:
        """Highest V_A [V] at V_D = vd: the requested one, and V_D + V_A at most the breakdown voltage."""
        return np.minimum(self.va_max, self.model.max_voltage_V - vd)

    def topology_at(self, vd: Array, va: Array) -> TopologyBatch:
        return curve_topologies(nondim_batch(self.model, vd_V=vd, va_V=va), window=self.window, force_law=self.law)

    def columns(self, vd: Array) -> tuple[_Cols, Array | None]:
        """The groups at V_D = vd (β is set per evaluation) and the exact law's series up to the largest X_p."""
        batch = nondim_batch(self.model, vd_V=vd, va_V=np.minimum(vd, self.va_top(vd))).flat()
        cols = _cols(batch)
        if self.law == "taylor":
            return cols, None
        x_p = pull_in_amplitudes(batch)
        return cols, _series(cols, self.law, float(np.nanmax(x_p)) if np.any(np.isfinite(x_p)) else 0.5)

    def solve(self, kind: str, vd: Array, guess: Array, ln_lo: Array, ln_hi: Array) -> tuple[Array, Array]:
        """Newton from `guess` at V_D = vd; the accepted solutions (inside ln V_A ∈ (ln_lo, ln_hi)) and their V_D."""
        cols, series = self.columns(vd)
        y, ok = solve_set(kind, cols, vd, guess, self.law, series)
        keep = ok & (y[:, -1] > ln_lo) & (y[:, -1] < ln_hi) & self.accepted(kind, vd, y)
        return vd[keep], y[keep]

    def accepted(self, kind: str, vd: Array, y: Array) -> NDArray[np.bool_]:
        """Solutions inside the voltage bounds and the averaging's validity, below X_p, DL's folds distinct."""
        va = np.exp(np.where(np.isfinite(y[:, -1]), y[:, -1], 0.0))
        ok = np.all(np.isfinite(y), axis=1) & (va <= self.va_top(vd))
        idx = np.flatnonzero(ok)
        if idx.size == 0:
            return ok
        valid, _, x_p = validity(nondim_batch(self.model, vd_V=vd[idx], va_V=va[idx]).flat(), self.window)
        amps = y[idx][:, 0:-1:2]
        good = valid & np.all((amps > 0) & (amps < x_p[:, None]), axis=1)
        if kind == "DL":
            z = y[idx]
            good &= np.hypot(z[:, 0] * np.cos(z[:, 1]) - z[:, 2] * np.cos(z[:, 3]),
                             z[:, 0] * np.sin(z[:, 1]) - z[:, 2] * np.sin(z[:, 3])) > 1e-3
        ok[idx] = good
        return ok

    def curve(self, kind: str, vd: Array, y: Array) -> TransitionCurve:
        """The solutions (sorted by V_D) as a :class:`TransitionCurve` with the extended system's states."""
        order = np.argsort(vd)
        vd, y = vd[order], y[order]
        cols, series = self.columns(vd)
        sigma = _curve(_at_va(cols, vd, y[:, -1]), y[:, 0], y[:, 1], self.law, series)[3]
        pq = []
        for k in range(0, y.shape[1] - 1, 2):
            pq += [y[:, k] * np.cos(y[:, k + 1]), -y[:, k] * np.sin(y[:, k + 1])]
        return TransitionCurve(kind, vd, np.exp(y[:, -1]), np.column_stack(pq + [sigma]),
                               (self.end_reason(vd, y[:, -1], 0), self.end_reason(vd, y[:, -1], -1)))

    def end_reason(self, vd: Array, ln_va: Array, end: int) -> str:
        """Why a curve ends at its first (`end` 0) or last (−1) point: a V_D bound, or where V_A, extrapolated
        one step further, leaves the mapped V_A range ("va-max" above the highest V_A, "va-map-floor" below
        the map's lowest), else "not-found" (no solution beyond, e.g. the averaging stops holding)."""
        lo, hi = self.vd_range
        if vd[end] == lo or vd[end] == hi:
            return "vd-min" if vd[end] == lo else "vd-max"
        if vd.size < 2:
            return "not-found"
        inner = 1 if end == 0 else -2
        nxt = ln_va[end] + (ln_va[end] - ln_va[inner]) * 1.5
        top = float(np.log(self.va_top(vd[end:end + 1] if end == 0 else vd[-1:])[0]))
        return "va-max" if nxt >= top else "va-map-floor" if nxt <= top - MAP_VA_DECADES * np.log(10.0) else "not-found"


def transition_sets_engine(model: GyroscopeModel, *, vd_range_V: tuple[float, float] | None = None,
                           va_max_V: float | None = None, window: tuple[float, float] = REGION_WINDOW,
                           force_law: str = "taylor") -> TransitionSets:
    """Transition sets H, B, DL of `model` at its θ and T on the engine (the module docstring), the result of
    :func:`dynamics.averaging.transition.transition_sets`: every point inside `vd_range_V` and at most
    `va_max_V` (both in V; default the device's range :func:`dynamics.batch.ranges.voltage_range`, its top
    also bounding V_A), each curve on up to :data:`CURVE_POINTS` V_D values.

    Raises
    ------
    DynamicsError
        For a bad voltage range: voltages must be > 0 and at most the model's breakdown voltage.
    """
    check_force_law(force_law)
    if vd_range_V is None or va_max_V is None:
        device = voltage_range(model)
        vd_range_V = (device.lo_V, device.hi_V) if vd_range_V is None else vd_range_V
        va_max_V = device.hi_V if va_max_V is None else va_max_V
    lo, hi = check_set_ranges(model, vd_range_V, va_max_V)
    prob = _Problem(model, (lo, hi), float(va_max_V), window, force_law)
    vd_map = np.geomspace(lo, hi, MAP_VD_POINTS)
    va_map = prob.va_top(vd_map)[:, None] * np.geomspace(10.0 ** -MAP_VA_DECADES, 1.0, MAP_VA_POINTS)[None, :]
    vd_all = np.broadcast_to(vd_map[:, None], va_map.shape).ravel()
    t0 = time.perf_counter()
    log.info("transition sets, theta = %g deg: curve topology at %d points, V_D %.3g..%.3g V", model.theta_deg,
             vd_all.size, lo, hi)
    top = prob.topology_at(vd_all, va_map.ravel())
    letters = top.topology.reshape(va_map.shape)
    curves: list[TransitionCurve] = []
    notes: list[str] = []
    seeds: list[dict[str, Any]] = []
    for kind, (below, above) in SET_SIDES.items():
        r, j = np.nonzero((letters[:, :-1] == below) & (letters[:, 1:] == above))
        if r.size == 0:
            notes.append(f"no {below}|{above} change on the map: set {kind} not found")
            continue
        vd, b_lo, b_hi = vd_map[r], va_map[r, j], va_map[r, j + 1]
        guess = np.column_stack([fold_guess(kind, top, r * va_map.shape[1] + j + 1), np.log(b_hi)])
        # a solution more than 20 % outside its bracket is another set's (H's equations also hold at B's
        # singular points)
        v1, y1 = prob.solve(kind, vd, guess, np.log(b_lo / 1.2), np.log(b_hi * 1.2))
        failed = ~np.isin(vd, v1)
        if np.any(failed):                         # Newton again from a bisected bracket
            f_lo, f_hi, t_hi = bisect_brackets(prob.topology_at, vd[failed], b_lo[failed], b_hi[failed], below,
                                               above, BRACKET_RTOL)
            g = np.column_stack([fold_guess(kind, t_hi, np.arange(f_hi.size)), np.log(f_hi)])
            v2, y2 = prob.solve(kind, vd[failed], g, np.log(f_lo / 1.2), np.log(f_hi * 1.2))
            v1, y1 = np.concatenate([v1, v2]), np.concatenate([y1, y2])
        seeds += [{"kind": kind, "from": below, "to": above, "vd_V": float(v), "va_lo_V": float(a),
                   "va_hi_V": float(b), "converged": bool(np.isin(v, v1))} for v, a, b in zip(vd, b_lo, b_hi)]
        if v1.size == 0:
            notes.append(f"Newton failed for set {kind} at every bracket")
            continue
        curves.append(prob.curve(kind, *_fill(prob, kind, v1, y1)))
        log.info("transition sets: set %s, %d points (%.1f s)", kind, curves[-1].vd_V.size, time.perf_counter() - t0)
    found = sorted(c.kind for c in curves)
    msg = f"sets found: {found}" + (f"; {'; '.join(notes)}" if notes else "")
    return TransitionSets(float(model.theta_deg), float(model.params.force_factor), force_law, curves, seeds,
                          (lo, hi), len(curves) == len(SET_SIDES), msg)


def _fill(prob: _Problem, kind: str, v1: Array, y1: Array) -> tuple[Array, Array]:
    """The set on :data:`CURVE_POINTS` V_D values from the solved ones' span to one map step beyond each end,
    by Newton from guesses interpolated in ln V_D (a solution more than 10 % from its guess is dropped);
    the solved points themselves if fewer converge."""
    order = np.argsort(v1)
    v1, y1 = v1[order], y1[order]
    lo, hi = prob.vd_range
    ratio = (hi / lo) ** (1.0 / (MAP_VD_POINTS - 1))
    vf = np.geomspace(max(lo, v1[0] / ratio), min(hi, v1[-1] * ratio), CURVE_POINTS)
    x, xf = np.log(v1), np.log(vf)
    guess = np.column_stack([_interp_linear(xf, x, y1[:, k]) for k in range(y1.shape[1])])
    v2, y2 = prob.solve(kind, vf, guess, guess[:, -1] - 0.1, guess[:, -1] + 0.1)
    return (v2, y2) if v2.size >= v1.size else (v1, y1)


def _interp_linear(x: Array, xp: Array, fp: Array) -> Array:
    """Linear interpolation, extrapolated linearly from the two end points beyond them."""
    out = np.interp(x, xp, fp)
    if xp.size >= 2:
        lo, hi = x < xp[0], x > xp[-1]
        out[lo] = fp[0] + (x[lo] - xp[0]) * (fp[1] - fp[0]) / (xp[1] - xp[0])
        out[hi] = fp[-1] + (x[hi] - xp[-1]) * (fp[-1] - fp[-2]) / (xp[-1] - xp[-2])
    return out
