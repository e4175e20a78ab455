"""Regions A–D, jumps and pull-in of many operating points at once (docs/theory/batch.rst).

For each point: the averaging's validity (the same tests as :mod:`dynamics.averaging.validity`, on
arrays), the static pull-in amplitude X_p (:func:`dynamics.core.pullin.pull_in_point`, on arrays), then
the drive response curve traced from the small-amplitude state at Ω_lo (:mod:`dynamics.batch.trace`)
and, when it does not reach Ω_hi, from the one at Ω_hi. Topology and region have exactly the meaning of
:mod:`dynamics.averaging.regions`:

* topology A — the curve from Ω_lo reaches Ω_hi without a fold; B — with folds (an up-sweep leaves it
  at the highest fold, a down-sweep at the lowest); otherwise two curves, the up-sweep leaving the one
  from Ω_lo at its first fold, the down-sweep the one from Ω_hi at its first fold: C when both folds
  exist and down < up (the fold ranges overlap), else D;
* region — A for topology A; else B, C or D as neither, one or both sweeps pull in, each jump followed
  by integrating the slow flow from its fold at Ω_fold·(1 ± JUMP_OFFSET)
  (:func:`dynamics.batch.trace.jump_pulls_in`), a sweep with no fold before X_p pulling in.

Outside the averaging's validity the region is :data:`OUTSIDE` ("-") with the reason; never a region.
Work proceeds in chunks of at most :data:`CHUNK_POINTS` points. The classification runs in the compiled
per-point kernel :mod:`dynamics.batch.kernel` (``kernel="numba"``, the default; memory per chunk a few
arrays of its length) or in the vectorised numpy reference (``kernel="numpy"``; a few hundred arrays),
the same algorithm, held equal by the tests.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dynamics.averaging.validity import EPSILON_MAX, HARDENING_MAX, OMEGA_WINDOW, REGION_WINDOW
from dynamics.batch.coefficients import _moment_weights, exact_series_order
from dynamics.batch.params import NondimBatch, nondim_batch
from dynamics.averaging.quasistatic import JUMP_OFFSET
from dynamics.batch.trace import OMEGA_MAX, jump_pulls_in, steady_state_at, walk
from dynamics.core.electrostatics import check_force_law, comb_force
from dynamics.core.electrostatics import taylor_coefficients
from dynamics.core.model import GyroscopeModel, NondimParams
from dynamics.errors import ParameterError

__all__ = ["RegionBatch", "classify", "classify_regions", "pull_in_amplitudes", "validity", "OUTSIDE",
           "CHUNK_POINTS", "MAX_CHUNK_POINTS", "KERNELS"]

Array = NDArray[np.float64]

#: The region of a point where the averaging does not hold.
OUTSIDE = "-"
#: Points per chunk (the default), and the most allowed: a chunk holds a few hundred float arrays of
#: its length, about 0.2 GB at 10⁵ points.
CHUNK_POINTS = 20_000
MAX_CHUNK_POINTS = 100_000
#: The classification kernels: compiled per point (numba), or the vectorised numpy reference.
KERNELS = ("numba", "numpy")


@dataclass(frozen=True)
class RegionBatch:
    """Per-point results, arrays of the batch shape: ``region`` ("A".."D" or "-"), ``up_jump_Omega`` and
    ``down_jump_Omega`` (NaN where none), ``max_A_d_m``, ``pull_in_amplitude_m`` (X_p·x0), ``valid``
    and ``reason`` ("" where valid); ``topology`` (the curve's letter, :mod:`dynamics.averaging.regions`),
    ``pulled_in_up`` / ``pulled_in_down`` (each sweep's outcome); ``window`` the Ω window, ``force_law``."""

    region: NDArray[np.str_]
    up_jump_Omega: Array
    down_jump_Omega: Array
    max_A_d_m: Array
    pull_in_amplitude_m: Array
    valid: NDArray[np.bool_]
    reason: NDArray[np.str_]
    n_folds: NDArray[np.int64]
    topology: NDArray[np.str_]
    pulled_in_up: NDArray[np.bool_]
    pulled_in_down: NDArray[np.bool_]
    window: tuple[float, float]
    force_law: str

    def to_dict(self) -> dict[str, Any]:
        nan = (lambda a: [None if not np.isfinite(v) else float(v) for v in np.ravel(a)])
        return {"schema": "gyrobeam/region-batch", "schema_version": 1, "shape": list(self.region.shape),
                "region": self.region.ravel().tolist(), "up_jump_Omega": nan(self.up_jump_Omega),
                "down_jump_Omega": nan(self.down_jump_Omega), "max_A_d_m": nan(self.max_A_d_m),
                "pull_in_amplitude_m": nan(self.pull_in_amplitude_m), "valid": self.valid.ravel().tolist(),
                "reason": self.reason.ravel().tolist(), "topology": self.topology.ravel().tolist(),
                "pulled_in_up": self.pulled_in_up.ravel().tolist(),
                "pulled_in_down": self.pulled_in_down.ravel().tolist(), "omega_range": list(self.window),
                "force_law": self.force_law}


class _Cols(dict):
    """Field arrays with attribute access (what :func:`comb_force` reads from a NondimParams)."""

    __getattr__ = dict.__getitem__


def _cols(batch: NondimBatch, extra_axes: int = 0) -> _Cols:
    f = batch.flat().fields
    pad = (None,) * extra_axes
    return _Cols({k: (v[(slice(None),) + pad] if k == "b" else v[(slice(None),) + pad]) if extra_axes else v
                  for k, v in f.items()})


# ---------------------------------------------------------------------------------------------------
# Static pull-in amplitude and validity, on arrays
# ---------------------------------------------------------------------------------------------------

_XP_GRID = 1.0 - np.geomspace(1.0 - 1e-4, 1e-12, 96)


def _gradient(X: Array, p: _Cols) -> Array:
    """dV_C/dX = X + γX³ − F_EY(X) (exact comb force, DC bias only)."""
    return X + p["gamma"] * X**3 - comb_force(X, 1.0, 0.0, cast(NondimParams, p), force_law="exact")[0]


def pull_in_amplitudes(batch: NondimBatch, kernel: str = "numpy") -> Array:
    """X_p of every point (flattened), NaN where X = 0 is unstable or no barrier exists in (0, 1): the
    first point of a grid dense near X = 1 where dV_C/dX ≤ 0, bisected to round-off; vectorised, or by
    the compiled kernel (``kernel="numba"``, the same steps per point)."""
    q = _cols(batch)
    with np.errstate(all="ignore"):
        stiff0 = 1.0 - comb_force(0.0, 1.0, 0.0, cast(NondimParams, q), force_law="exact", order=1)[1]
    if kernel == "numba":
        from dynamics.batch.kernel import pull_in_amplitudes as compiled

        out = np.empty(batch.size)
        c1, c5, c6, c7, E, gamma = (np.ascontiguousarray(q[k], dtype=float) for k in ("c1", "c5", "c6", "c7", "E", "gamma"))
        compiled(c1, c5, c6, c7, E, gamma, _XP_GRID, out)
        return np.where(stiff0 > 0, out, np.nan)
    p = _cols(batch, 1)
    with np.errstate(all="ignore"):
        g = _gradient(_XP_GRID[None, :], p)
    neg = ~(g > 0)
    has = neg.any(axis=1) & (stiff0 > 0)
    k = np.argmax(neg, axis=1)
    has &= k > 0
    lo = _XP_GRID[np.maximum(k - 1, 0)]
    hi = _XP_GRID[k]
    for _ in range(60):                               # bisection to the grid's 1e-15 (brentq's xtol)
        mid = 0.5 * (lo + hi)
        with np.errstate(all="ignore"):
            pos = _gradient(mid, q) > 0
        lo, hi = np.where(pos, mid, lo), np.where(pos, hi, mid)
    return np.where(has, 0.5 * (lo + hi), np.nan)


_WELL_PROBE = np.array([0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.98, 0.99])


def validity(batch: NondimBatch, window: tuple[float, float],
             kernel: str = "numpy") -> tuple[NDArray[np.bool_], NDArray[np.str_], Array]:
    """(valid, reason, X_p) per flattened point: the tests of :func:`dynamics.averaging.validity.check_averaging`
    (X_p by :func:`pull_in_amplitudes` and the peak drive's probe on the compiled kernel or in numpy)."""
    n = batch.size
    q = _cols(batch)
    reason = np.full(n, "", dtype=object)
    w_lo, w_hi = OMEGA_WINDOW
    if not (w_lo <= window[0] < window[1] <= w_hi):
        raise ParameterError(f"window must satisfy {w_lo:.4f} <= lo < hi <= {w_hi:.4f} (the averaging's Omega "
                             f"window); got {window!r}.")
    x_p = pull_in_amplitudes(batch, kernel)
    reason[np.isnan(x_p)] = "no static pull-in barrier at the DC bias (beyond static pull-in)"
    # peak of the AC drive (cos phi = 1): a rising zero of X + gamma X^3 - F_EX(X, 1) on (0, 1)
    if kernel == "numba":
        from dynamics.batch.kernel import peak_drive_rises

        rises = np.empty(n, dtype=bool)
        c1, c4, c5, c6, c7, E, beta, gamma = (np.ascontiguousarray(q[k], dtype=float)
                                              for k in ("c1", "c4", "c5", "c6", "c7", "E", "beta", "gamma"))
        peak_drive_rises(c1, c4, c5, c6, c7, E, beta, gamma, _WELL_PROBE, rises)
        no_well = ~rises
    else:
        with np.errstate(all="ignore"):
            g = (_WELL_PROBE[None, :] + q["gamma"][:, None] * _WELL_PROBE**3
                 - comb_force(_WELL_PROBE[None, :], 1.0, q["beta"][:, None], cast(NondimParams, _cols(batch, 1)),
                              force_law="exact")[0])
        no_well = ~np.any(g > 0, axis=1)
    if np.any(no_well):
        from dynamics.core.pullin import peak_drive_has_well   # the fine-grid test, for the few unclear points

        for i in np.flatnonzero(no_well):
            if peak_drive_has_well(batch.point(int(i))):
                no_well[i] = False
    reason[(reason == "") & no_well] = "drive beyond pull-in at the peak of the AC drive"
    force, stiff = comb_force(0.0, 1.0, q["beta"], cast(NondimParams, q), force_law="exact", order=1)
    small = {"forcing F0": np.abs(force), "electrostatic stiffness": np.abs(stiff), "damping xi": np.abs(q["xi"]),
             "coriolis G": np.abs(q["G"])}
    for name, v in small.items():
        bad = (reason == "") & ~(v <= EPSILON_MAX)
        reason[bad] = [f"{name} = {x:.4g} above the averaging's bound {EPSILON_MAX:g}" for x in v[bad]]
    bad = (reason == "") & ~(np.abs(q["gamma"]) <= HARDENING_MAX)
    reason[bad] = [f"hardening gamma = {x:.4g} above {HARDENING_MAX:g}" for x in q["gamma"][bad]]
    return reason == "", reason.astype(str), x_p


# ---------------------------------------------------------------------------------------------------
# Classification
# ---------------------------------------------------------------------------------------------------

def _linear_state(q: _Cols, Omega: Array) -> tuple[Array, Array]:
    """Small-amplitude (linear) drive state at Ω: X'' + ξX' + (1 − k)X = F1 cos Ωτ, as (A, θ)."""
    b0, b1 = q["b"][:, 0], q["b"][:, 1]
    F1 = 4.0 * q["beta"] * q["E"] * (q["c4"] + q["c1"] * b0 + q["c7"])
    k = 2.0 * q["E"] * (q["c1"] * b1 + 2.0 * q["c7"]) * (1.0 + 0.5 * q["beta"] ** 2)
    Z = F1 / (1.0 - k - Omega**2 + 1j * q["xi"] * Omega)
    return np.abs(Z), np.angle(Z)


def _classify_chunk(batch: NondimBatch, window: tuple[float, float], law: str, kernel: str) -> dict[str, Array]:
    n = batch.size
    q = _cols(batch)
    valid, reason, x_p = validity(batch, window, kernel)
    out = {"region": np.full(n, OUTSIDE, dtype="<U1"), "up": np.full(n, np.nan), "down": np.full(n, np.nan),
           "max_A": np.full(n, np.nan), "x_p": x_p, "valid": valid, "reason": reason,
           "n_folds": np.zeros(n, dtype=np.int64), "topology": np.full(n, OUTSIDE, dtype="<U1"),
           "pulled_in_up": np.zeros(n, dtype=bool), "pulled_in_down": np.zeros(n, dtype=bool)}
    idx = np.flatnonzero(valid)
    if idx.size == 0:
        return out
    c = _Cols({k: v[idx] for k, v in q.items()})
    a_lim = x_p[idx]
    series = None
    if law == "exact":
        order = exact_series_order(c["c5"], c["c6"], float(np.max(a_lim)))
        series = taylor_coefficients(c["c5"], c["c6"], order)
    if kernel == "numba":
        res = _compiled_chunk(c, a_lim, window, c["b"] if series is None else series)
    else:
        res = _reference_chunk(c, a_lim, window, law, series)
    out["topology"][idx] = np.array(list("ABCD"))[res["topo"]]
    out["pulled_in_up"][idx], out["pulled_in_down"][idx] = res["pulled_up"], res["pulled_down"]
    n_pull = res["pulled_up"].astype(int) + res["pulled_down"].astype(int)
    out["region"][idx] = np.where(res["topo"] == 0, "A", np.array(list("BCD"))[n_pull])
    out["up"][idx], out["down"][idx] = res["up"], res["down"]
    out["max_A"][idx] = res["max_A"]
    out["n_folds"][idx] = res["n_folds"]
    return out


def _compiled_chunk(c: _Cols, a_lim: Array, window: tuple[float, float], series: Array) -> dict[str, NDArray[Any]]:
    """The classification of the valid points by the compiled kernel (:mod:`dynamics.batch.kernel`)."""
    from dynamics.batch.kernel import classify_points, settings

    m = a_lim.size
    order = series.shape[-1] - 1
    w_e0, w_e2, w_o1, w_o3 = _moment_weights(order)
    be, bo = series[:, 0::2], series[:, 1::2]
    par = np.ascontiguousarray(np.stack([c["c1"], c["c4"], c["c7"], c["E"], c["beta"], c["gamma"], c["xi"],
                                         c["b"][:, 0], c["b"][:, 1]], axis=1), dtype=float)
    res: dict[str, NDArray[Any]] = {"topo": np.empty(m, dtype=np.int64), "up": np.empty(m), "down": np.empty(m), "max_A": np.empty(m),
           "n_folds": np.empty(m, dtype=np.int64), "pulled_up": np.empty(m, dtype=bool),
           "pulled_down": np.empty(m, dtype=bool)}
    classify_points(settings(), par, np.ascontiguousarray(be * w_e0), np.ascontiguousarray(be * w_e2),
                    np.ascontiguousarray(bo * w_o1), np.ascontiguousarray(bo * w_o3),
                    np.ascontiguousarray(a_lim, dtype=float), float(window[0]), float(window[1]), res["topo"],
                    res["up"], res["down"], res["max_A"], res["n_folds"], res["pulled_up"], res["pulled_down"])
    return res


def _reference_chunk(c: _Cols, a_lim: Array, window: tuple[float, float], law: str,
                     series: Array | None) -> dict[str, NDArray[Any]]:
    """The classification of the valid points by the vectorised numpy reference (:mod:`dynamics.batch.trace`)."""
    lo, hi = window
    m = a_lim.size
    s_lo, s_hi = np.full(m, lo**2 - 1.0), np.full(m, hi**2 - 1.0)
    A0, t0 = _linear_state(c, np.full(m, lo))
    A0, t0 = steady_state_at(c, np.minimum(A0, 0.5 * a_lim), t0, np.full(m, lo**2 - 1.0), law, series)[:2]
    left = walk(c, A0, t0, True, s_lo - 1e-12, s_hi, a_lim, law, series)
    topo = np.full(m, "D", dtype="<U1")
    fold = {"up": np.full((3, m), np.nan), "down": np.full((3, m), np.nan)}   # (A, θ, Ω) of each sweep's fold
    one = left.end == OMEGA_MAX
    has = one & (left.n_folds > 0)
    topo[one] = np.where(has[one], "B", "A")
    rows = np.flatnonzero(has)
    if rows.size:
        hi_k = np.nanargmax(left.fold_Omega[rows], axis=1)
        lo_k = np.nanargmin(left.fold_Omega[rows], axis=1)
        for key, k in (("up", hi_k), ("down", lo_k)):
            fold[key][:, rows] = (left.fold_A[rows, k], left.fold_theta[rows, k], left.fold_Omega[rows, k])
    max_A = left.max_A.copy()
    two = np.flatnonzero(~one)
    if two.size:
        c2 = _Cols({k: v[two] for k, v in c.items()})
        ser2 = None if series is None else series[two]
        A1, t1 = _linear_state(c2, np.full(two.size, hi))
        A1, t1 = steady_state_at(c2, np.minimum(A1, 0.5 * a_lim[two]), t1, np.full(two.size, hi**2 - 1.0), law,
                                 ser2)[:2]
        right = walk(c2, A1, t1, False, s_lo[two], s_hi[two] + 1e-12, a_lim[two], law, ser2)
        fold["up"][:, two] = (left.fold_A[two, 0], left.fold_theta[two, 0], left.fold_Omega[two, 0])
        fold["down"][:, two] = (right.fold_A[:, 0], right.fold_theta[:, 0], right.fold_Omega[:, 0])
        u, d = fold["up"][2, two], fold["down"][2, two]
        topo[two] = np.where(np.isfinite(u) & np.isfinite(d) & (d < u), "C", "D")
        max_A[two] = np.maximum(max_A[two], right.max_A)
    # the jumps: a sweep whose curve reaches X_p without a fold pulls in; the others are followed
    pulled = {}
    for key, sign in (("up", 1.0), ("down", -1.0)):
        pulled[key] = topo != "A"
        jump = np.flatnonzero((topo != "A") & np.isfinite(fold[key][2]))
        if jump.size:
            cj = _Cols({k: v[jump] for k, v in c.items()})
            Om_j = fold[key][2, jump] * (1.0 + sign * JUMP_OFFSET)
            pulled[key][jump] = jump_pulls_in(cj, fold[key][0, jump], fold[key][1, jump], Om_j**2 - 1.0, a_lim[jump],
                                              law, None if series is None else series[jump])
    return {"topo": np.searchsorted(np.array(list("ABCD")), topo), "up": fold["up"][2], "down": fold["down"][2],
            "max_A": max_A, "n_folds": left.n_folds, "pulled_up": pulled["up"], "pulled_down": pulled["down"]}


def _classify_fields(fields: dict[str, Array], window: tuple[float, float], law: str, kernel: str) -> dict[str, Array]:
    """One chunk given as plain arrays (what a Dask worker receives)."""
    return _classify_chunk(NondimBatch(**fields), window, law, kernel)


def _run_chunks(batch: NondimBatch, window: tuple[float, float], law: str, kernel: str, chunk_points: int,
                scheduler: Any) -> list[tuple[slice, dict[str, Array]]]:
    """(slice, result) per chunk: in this process, or on a Dask cluster (`scheduler`: a
    ``distributed.Client`` or a scheduler address such as ``"tcp://host:8786"``)."""
    pieces = list(batch.chunks(chunk_points))
    if scheduler is None:
        return [(sl, _classify_chunk(chunk, window, law, kernel)) for sl, chunk in pieces]
    try:
        from distributed import Client
    except ImportError:                                   # pragma: no cover - the cluster extra is missing
        raise ParameterError("scheduler= needs dask.distributed (pip install 'gyrobeam[cluster]').") from None
    client = scheduler if isinstance(scheduler, Client) else Client(str(scheduler))
    try:
        futures = client.map(_classify_fields, [dict(chunk.fields) for _, chunk in pieces], window=window,
                             law=law, kernel=kernel, pure=False)
        return list(zip([sl for sl, _ in pieces], client.gather(futures)))
    finally:
        if client is not scheduler:
            client.close()


def classify(batch: NondimBatch, *, force_law: str = "taylor", window: tuple[float, float] | None = None,
             chunk_points: int = CHUNK_POINTS, scheduler: Any = None, kernel: str = "numba") -> RegionBatch:
    """Region A–D of every point of `batch` (see the module docstring), in chunks of `chunk_points`.

    Parameters
    ----------
    batch : NondimBatch
        The operating points (:func:`dynamics.batch.params.nondim_batch`).
    force_law : {"taylor", "exact"}
    window : (float, float), optional
        Ω window (default :data:`REGION_WINDOW`), inside the averaging's window.
    chunk_points : int
        Points per chunk, 1 to :data:`MAX_CHUNK_POINTS` (memory grows linearly with it).
    scheduler : distributed.Client or str, optional
        Run the chunks on a Dask cluster (a client, or a scheduler address ``tcp://host:port``); the
        same kernel, results identical to the local run. Use chunks of 10⁴–10⁵ points there.
    kernel : {"numba", "numpy"}
        The compiled per-point kernel (:mod:`dynamics.batch.kernel`, the default) or the vectorised
        numpy reference it is tested against (same algorithm, about ten times slower).
    """
    check_force_law(force_law)
    if kernel not in KERNELS:
        raise ParameterError(f"kernel must be one of {KERNELS}; got {kernel!r}.")
    win = REGION_WINDOW if window is None else (float(window[0]), float(window[1]))
    if not isinstance(batch, NondimBatch):
        raise ParameterError(f"batch must be a NondimBatch (see nondim_batch); got {type(batch).__name__}.")
    if not (isinstance(chunk_points, int) and 1 <= chunk_points <= MAX_CHUNK_POINTS):
        raise ParameterError(f"chunk_points must be an int in [1, {MAX_CHUNK_POINTS}]; got {chunk_points!r}.")
    beta = batch.flat().fields["beta"]
    if np.any(~(beta > 0)):
        raise ParameterError("va_V must be > 0 at every point to classify (no AC drive, no response curve); "
                             f"got beta = V_A/V_D = {float(beta[~(beta > 0)][0])!r}.")
    n = batch.size
    parts = {"region": np.empty(n, dtype="<U1"), "up": np.empty(n), "down": np.empty(n), "max_A": np.empty(n),
             "x_p": np.empty(n), "valid": np.empty(n, dtype=bool), "reason": np.empty(n, dtype=object),
             "n_folds": np.empty(n, dtype=np.int64), "topology": np.empty(n, dtype="<U1"),
             "pulled_in_up": np.empty(n, dtype=bool), "pulled_in_down": np.empty(n, dtype=bool)}
    for sl, res in _run_chunks(batch, win, force_law, kernel, chunk_points, scheduler):
        for k, v in res.items():
            parts[k][sl] = v
    x0 = batch.flat().fields["x0_m"]
    sh = batch.shape
    return RegionBatch(region=parts["region"].reshape(sh), up_jump_Omega=parts["up"].reshape(sh),
                       down_jump_Omega=parts["down"].reshape(sh), max_A_d_m=(parts["max_A"] * x0).reshape(sh),
                       pull_in_amplitude_m=(parts["x_p"] * x0).reshape(sh), valid=parts["valid"].reshape(sh),
                       reason=parts["reason"].astype(str).reshape(sh), n_folds=parts["n_folds"].reshape(sh),
                       topology=parts["topology"].reshape(sh), pulled_in_up=parts["pulled_in_up"].reshape(sh),
                       pulled_in_down=parts["pulled_in_down"].reshape(sh),
                       window=win, force_law=force_law)


def classify_regions(model: GyroscopeModel, *, vd_V: ArrayLike, va_V: ArrayLike, theta_deg: ArrayLike | None = None,
                     temperature_K: ArrayLike | None = None, force_law: str = "taylor",
                     window: tuple[float, float] | None = None, scheduler: Any = None, kernel: str = "numba",
                     **batch_options: Any) -> RegionBatch:
    """:func:`classify` of :func:`nondim_batch` ``(model, vd_V=…, va_V=…, theta_deg=…, temperature_K=…,
    **batch_options)``; the arrays broadcast to the result's shape."""
    batch = nondim_batch(model, vd_V=vd_V, va_V=va_V, theta_deg=theta_deg, temperature_K=temperature_K,
                         **batch_options)
    return classify(batch, force_law=force_law, window=window, scheduler=scheduler, kernel=kernel)


