"""Yield of a chip population at one operating point and over a (V_D, V_A) map (docs/guide/dynamics.rst, 'Yield').

A chip is one draw of the device's process spread (:mod:`dynamics.analysis.population`). It passes when it
meets every spec (:class:`gyrobase.process.Spec`) at every operating temperature, driven at its own drive
frequency ω_x(chip, reference_K) (so at T the non-dimensional drive frequency is Ω = ω_x(ref)/ω_x(T), as in
:func:`dynamics.analysis.temperature.temperature_stability`). Everything is batched, chips × temperatures ×
voltages as array axes:

1. the groups of every (chip, T, V) point at once (:func:`dynamics.batch.nondim_batch`, the sense mode's own
   r, ξ_s, γ_s included) and the region of each (:func:`dynamics.batch.classify`);
2. where a spec needs the output (S, δ_NL, output change), the drive state the up-sweep is on at Ω (a
   vectorised quasi-static sweep from Ω − 0.1, as :func:`dynamics.analysis.sensitivity.sensitivity`; in a few
   stations where the region's own trace shows no fold below Ω, see :func:`_fold_free_below`), then
   the sense amplitude over the rate grid
   (:func:`dynamics.averaging.sense.sense_amplitudes`) and S, δ_NL of eqs. (33)–(34);
3. the frequency split f_sense − f_drive, and for a voltage-margin spec the regions at the eight neighbours
   (V_D ± m, V_A), (V_D, V_A ± m), (V_D ± m/√2, V_A ± m/√2): the four on the axes first, the diagonal four only
   for the chips that keep an allowed region at all of those.

Violations are relative (0 met, > 0 missed by that fraction of the limit); S, δ_NL, the output change and the
voltage margin are judged only where the chip is in an allowed region at every temperature (elsewhere it
already fails ``region``), and a chip whose drive or sense cannot reach a steady state there misses them (inf).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence, cast

import numpy as np
from numpy.typing import NDArray

from dynamics.analysis.population import (CONFIDENCE, MAX_SAMPLES, ChipChecks, YieldStats, estimate_yield,
                                          failure_ranking, sample_spread, spread_dimensions, wilson_interval,
                                          worst_chips)
from dynamics.analysis.sensitivity import DEFAULT_RATES_RAD_PER_S
from dynamics.averaging.sense import sense_amplitudes
from dynamics.batch.engine import MAX_CHUNK_POINTS, _linear_state, classify
from dynamics.batch.params import NondimBatch, nondim_batch
from dynamics.batch.trace import steady_state_at
from dynamics.core.model import GyroscopeModel
from dynamics.errors import ParameterError

__all__ = ["YieldResult", "YieldMap", "yield_estimate", "yield_map", "evaluate_chips", "sensitivity_over_temperature",
           "SPEC_NAMES",
           "MAX_MAP_POINTS", "POINTS_PER_BLOCK"]

Array = NDArray[np.float64]

#: The specs, in report order (``region`` is always judged).
SPEC_NAMES = ("region", "sensitivity", "nonlinearity", "output_change", "frequency_split", "voltage_margin")
#: Most voltage pairs of one yield map.
MAX_MAP_POINTS = 10_000
#: (chip, T, V) points evaluated together, in one engine call (memory: a few hundred arrays of this length,
#: well under 1 GB).
POINTS_PER_BLOCK = 50_000
#: Chip chunks per block of a fixed-size yield (a block is one step of the progress line).
BLOCKS_OF_CHUNKS = 4
#: The up-sweep that brings each drive to its working frequency: span in Ω and stations (those of
#: :func:`dynamics.analysis.sensitivity.sensitivity`, whose Ω step is 1e-3, are 0.1 and 100).
SWEEP_SPAN = 0.1
SWEEP_STATIONS = 50
#: A station of the sweep is accepted when its Newton state lies within this of the previous one [x0].
SWEEP_MAX_JUMP = 0.05
#: The adaptive sweep (where the curve has no fold below Ω): its amplitude change aimed at per station [x0],
#: first Ω step, smallest Ω step and most stations before it hands the point to the even sweep.
ADAPTIVE_TARGET_STEP = 0.02
ADAPTIVE_FIRST_STEP = 0.02
ADAPTIVE_MIN_STEP = 1e-5
ADAPTIVE_MAX_STATIONS = 80
#: Geometric keys of the spread that are not [gyroscope] fields.
_PROCESS_KEYS = ("theta_deg", "theta_mismatch_deg", "edge_shift_m", "height_m")


@dataclass(frozen=True)
class YieldResult:
    """A yield at one operating point: the statistics, the conditions and the nominal chip's figures."""

    stats: YieldStats
    vd_V: float
    va_V: float
    temperatures_K: tuple[float, ...]
    reference_K: float
    spec: dict[str, Any]
    spread: dict[str, Any]
    nominal: dict[str, Any]
    device: dict[str, Any]
    surrogate: str
    force_law: str
    elapsed_s: float

    def to_dict(self) -> dict[str, Any]:
        return {"schema": "gyrobeam/yield", "schema_version": 1, **self.stats.to_dict(), "vd_V": self.vd_V,
                "va_V": self.va_V, "temperatures_K": list(self.temperatures_K), "reference_K": self.reference_K,
                "spec": self.spec, "spread": self.spread, "nominal": self.nominal, "device": self.device,
                "surrogate": self.surrogate, "force_model": self.force_law, "elapsed_s": self.elapsed_s}


@dataclass(frozen=True)
class YieldMap:
    """Yield per (V_D, V_A) of one chip sample (arrays of shape (n_vd, n_va))."""

    vd_V: Array
    va_V: Array
    yield_fraction: Array
    ci_low: Array
    ci_high: Array
    failures: dict[str, Array]
    nominal_region: NDArray[np.str_]
    best: list[dict[str, Any]]
    n_samples: int
    seed: int
    temperatures_K: tuple[float, ...]
    spec: dict[str, Any]
    spread: dict[str, Any]
    device: dict[str, Any]
    surrogate: str
    force_law: str
    confidence: float = CONFIDENCE
    at_best: YieldStats | None = None
    elapsed_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        grid = lambda a: np.asarray(a, dtype=float).tolist()  # noqa: E731
        return {"schema": "gyrobeam/yield-map", "schema_version": 1, "vd_V": grid(self.vd_V), "va_V": grid(self.va_V),
                "yield": grid(self.yield_fraction), "ci_low": grid(self.ci_low), "ci_high": grid(self.ci_high),
                "confidence": self.confidence, "n_samples": self.n_samples, "seed": self.seed,
                "failures": {k: np.asarray(v).tolist() for k, v in self.failures.items()},
                "nominal_region": self.nominal_region.tolist(), "best": self.best,
                "at_best": None if self.at_best is None else self.at_best.to_dict(),
                "temperatures_K": list(self.temperatures_K), "spec": self.spec, "spread": self.spread,
                "device": self.device, "surrogate": self.surrogate, "force_model": self.force_law,
                "elapsed_s": self.elapsed_s}

    def csv_rows(self) -> list[list[Any]]:
        """Header and one row per voltage pair: vd_V, va_V, yield, ci_low, ci_high, nominal region, failures per spec."""
        names = list(self.failures)
        rows: list[list[Any]] = [["vd_V", "va_V", "yield", "ci_low", "ci_high", "nominal_region",
                                  *[f"failures_{n}" for n in names]]]
        for i, vd in enumerate(self.vd_V):
            for j, va in enumerate(self.va_V):
                rows.append([float(vd), float(va), float(self.yield_fraction[i, j]), float(self.ci_low[i, j]),
                             float(self.ci_high[i, j]), str(self.nominal_region[i, j]),
                             *[int(self.failures[n][i, j]) for n in names]])
        return rows


# ---------------------------------------------------------------------------------------------------
# Chips → batch
# ---------------------------------------------------------------------------------------------------

def _chip_batch(model: GyroscopeModel, values: Mapping[str, Array], temperatures: Array, vd: Array,
                va: Array, paired: bool = False) -> NondimBatch:
    """Groups of shape (chips, temperatures, voltages); `paired`: chip k at voltage pair k only, shape
    (chips, temperatures, 1)."""
    n = next(iter(values.values())).shape[0] if values else 1
    volts = (-1, 1, 1) if paired else (1, 1, -1)
    chip = lambda a: np.asarray(a, dtype=float).reshape(n, 1, 1)  # noqa: E731
    overrides = {k: chip(v) for k, v in values.items() if k not in _PROCESS_KEYS}
    if "finger_length_m" in values or "overlap_length_m" in values:
        fl = values.get("finger_length_m", model.params.finger_length_m)
        ol = values.get("overlap_length_m", model.params.overlap_length_m)
        overrides["comb_gap_x0_m"] = chip(np.asarray(fl) - np.asarray(ol))
    axes: dict[str, Any] = {k: chip(values[k]) for k in ("edge_shift_m", "height_m") if k in values}
    if "height_m" in values:
        overrides["thickness_m"] = chip(values["height_m"])          # the comb fingers' height is the section's
    return nondim_batch(model, vd_V=vd.reshape(volts), va_V=va.reshape(volts),
                        theta_deg=chip(values["theta_deg"]) if "theta_deg" in values else None,
                        temperature_K=temperatures.reshape(1, -1, 1),
                        theta_mismatch_deg=chip(values["theta_mismatch_deg"]) if "theta_mismatch_deg" in values else None,
                        stiffness_axes=axes or None, **overrides)


def _rows(cols: dict[str, Array], idx: NDArray[np.intp]) -> dict[str, Array]:
    return {k: v[idx] for k, v in cols.items()}


def _drive_on_up_sweep(cols: dict[str, Array], Omega: Array, a_lim: Array, law: str) -> Array:
    """Drive amplitude (x0) of the state an up-sweep holds at Ω, per point; NaN where none (pull-in).

    As :func:`dynamics.analysis.sensitivity.sensitivity`: a quasi-static sweep from Ω − :data:`SWEEP_SPAN`
    in :data:`SWEEP_STATIONS` stations, Newton at fixed Ω from the previous station's state; where that finds
    no state close by (past a fold: the sweep jumps) it restarts from the small-amplitude state there."""
    sigma_of = lambda Om: Om**2 - 1.0  # noqa: E731
    Om = Omega - SWEEP_SPAN
    A, th, ok = _restart(cols, Om, a_lim, law, np.arange(Omega.size), np.zeros(Omega.size), np.zeros(Omega.size))
    for k in range(1, SWEEP_STATIONS + 1):
        Om = Omega - SWEEP_SPAN * (1.0 - k / SWEEP_STATIONS)
        An, tn, conv, _ = steady_state_at(cols, A, th, sigma_of(Om), law, None, iters=12)
        close = conv & (np.abs(An - A) < SWEEP_MAX_JUMP) & (An < a_lim)
        A, th = np.where(close, An, A), np.where(close, tn, th)
        lost = np.flatnonzero(~close & ok)
        if lost.size:
            A, th, ok_l = _restart(cols, Om, a_lim, law, lost, A, th)
            ok[lost] = ok_l
    return np.where(ok & (A < a_lim), A, np.nan)


def _drive_on_adaptive_sweep(cols: dict[str, Array], Omega: Array, a_lim: Array, law: str) -> Array:
    """The up-sweep of :func:`_drive_on_up_sweep` with its Ω steps sized per point so that each station moves
    the state by about :data:`ADAPTIVE_TARGET_STEP` (and always less than :data:`SWEEP_MAX_JUMP`): far from
    resonance a few long steps, near it short ones. For curves with no fold below Ω (:func:`_fold_free_below`),
    where the state the sweep carries is the curve's one state at each Ω; NaN where it cannot keep within
    the jump limit (the even sweep then decides)."""
    n = Omega.size
    Om = Omega - SWEEP_SPAN
    A, th, ok = _restart(cols, Om, a_lim, law, np.arange(n), np.zeros(n), np.zeros(n))
    h = np.full(n, ADAPTIVE_FIRST_STEP)
    live = np.flatnonzero(ok)
    for _ in range(ADAPTIVE_MAX_STATIONS):
        if live.size == 0:
            break
        Om_t = np.minimum(Om[live] + h[live], Omega[live])
        An, tn, conv, _ = steady_state_at(_rows(cols, live), A[live], th[live], Om_t**2 - 1.0, law, None, iters=12)
        dA = np.abs(An - A[live])
        acc = conv & (dA < SWEEP_MAX_JUMP) & (An < a_lim[live])
        i = live[acc]
        A[i], th[i], Om[i] = An[acc], tn[acc], Om_t[acc]
        h[i] *= np.minimum(2.0, ADAPTIVE_TARGET_STEP / np.maximum(dA[acc], 1e-300))
        j = live[~acc]
        h[j] *= 0.25
        ok[j[h[j] < ADAPTIVE_MIN_STEP]] = False
        live = live[ok[live] & (Om[live] < Omega[live])]
    ok[live] = False                                   # out of stations
    return np.where(ok, A, np.nan)


def _fold_free_below(reg: Any, Omega: Array) -> NDArray[np.bool_]:
    """Per flattened point: whether the drive curve the region was traced on (from the window's low end) has
    neither a fold nor a pull-in below Ω, with the approach sweep [Ω − :data:`SWEEP_SPAN`, Ω] inside the
    region's window. There the curve is single-valued up to Ω, and the adaptive sweep
    (:func:`_drive_on_adaptive_sweep`) ends on the same state as the even one: topology A; B with its two folds
    above Ω; C or D with the first fold of the curve from the low end above Ω (:mod:`dynamics.batch.engine`)."""
    topo = reg.topology.ravel()
    up, down = reg.up_jump_Omega.ravel(), reg.down_jump_Omega.ravel()
    lo, hi = reg.window
    with np.errstate(invalid="ignore"):
        inside = (Omega - SWEEP_SPAN >= lo) & (Omega <= hi)
        b = (topo == "B") & (reg.n_folds.ravel() == 2) & (np.fmin(up, down) > Omega)
        cd = ((topo == "C") | (topo == "D")) & (up > Omega)
    return inside & ((topo == "A") | b | cd)


def _restart(cols: dict[str, Array], Omega: Array, a_lim: Array, law: str, idx: NDArray[np.intp], A: Array,
             th: Array) -> tuple[Array, Array, NDArray[np.bool_]]:
    """Newton from the small-amplitude state at Ω for the points `idx` (the others keep A, θ)."""
    A, th = A.copy(), th.copy()
    c = _rows(cols, idx)
    A0, t0 = _linear_state(cast(Any, c), Omega[idx])           # reads the fields by key only
    An, tn, conv, _ = steady_state_at(c, np.minimum(A0, 0.5 * a_lim[idx]), t0, Omega[idx] ** 2 - 1.0, law, None, iters=60)
    A[idx], th[idx] = An, tn
    return A, th, conv & (An < a_lim[idx])


def evaluate_chips(model: GyroscopeModel, values: Mapping[str, Array], *, vd_V: Sequence[float] | Array,
                   va_V: Sequence[float] | Array, temperatures_K: Sequence[float] | Array, reference_K: float,
                   rates_rad_per_s: Array, spec: Any, force_law: str = "taylor",
                   with_output: bool = False) -> list[ChipChecks]:
    """The spec checks of chips `values` (one array per spread key, n chips) at each voltage pair
    (vd_V[k], va_V[k]): one :class:`ChipChecks` per pair. `with_output` computes S, δ_NL and the output change
    (details ``min_S_m_per_rad_s``, ``max_nonlinearity``, ``max_abs_output_change``) even where no spec needs them."""
    vd = np.asarray(vd_V, dtype=float).ravel()
    va = np.asarray(va_V, dtype=float).ravel()
    n = next(iter(values.values())).shape[0] if values else 1
    temps = [float(t) for t in temperatures_K]
    cols_T = temps + ([] if float(reference_K) in temps else [float(reference_K)])
    i_ref = cols_T.index(float(reference_K))
    n_op = len(temps)
    T = np.asarray(cols_T)
    full_scale = float(rates_rad_per_s[-1])
    wmodel = model.with_operating_point(omega_z_rad_per_s=full_scale)
    needs_output = with_output or any(getattr(spec, k) is not None for k in
                                      ("min_sensitivity_m_per_rad_s", "max_nonlinearity", "max_output_change"))
    allowed = np.asarray(spec.allowed_regions)
    # each chip's reference drive frequency (independent of the voltages)
    ref = _chip_batch(wmodel, values, np.asarray([float(reference_K)]), vd[:1], np.maximum(va[:1], 1e-300))
    omega_ref = ref.omega_x_rad_per_s.reshape(n, 1, 1)
    out: list[ChipChecks] = []
    per_pair = n * T.size
    block = max(1, POINTS_PER_BLOCK // per_pair)
    for start in range(0, vd.size, block):
        sl = slice(start, min(vd.size, start + block))
        batch = _chip_batch(wmodel, values, T, vd[sl], va[sl])
        shape = batch.shape                                        # (n, nT, nV)
        reg = classify(batch, force_law=force_law, chunk_points=min(batch.size, MAX_CHUNK_POINTS))
        region = reg.region
        ok_region = np.isin(region, allowed)                        # (n, nT, nV)
        viol: dict[str, Array] = {"region": np.where(ok_region[:, :n_op].all(axis=1), 0.0, 1.0)}
        # (region, then the output specs, judged only where every operating temperature is in an allowed region)
        # the regions at the operating temperatures as one string per (chip, pair): the letters side by side
        letters = np.ascontiguousarray(region[:, :n_op].transpose(0, 2, 1), dtype="<U1")
        detail: dict[str, NDArray[Any]] = {"regions": letters.view(f"<U{n_op}")[..., 0]}
        detail["region_at_reference"] = region[:, i_ref, :]
        reasons = reg.reason[:, :n_op, :]                          # why a point is outside the averaging ('' if not)
        first = np.argmax(reasons != "", axis=1)
        detail["outside_averaging"] = np.take_along_axis(reasons, first[:, None, :], axis=1)[:, 0, :]
        ok_op = ok_region[:, :n_op].all(axis=1)
        flat = batch.flat().fields
        f_x = flat["omega_x_rad_per_s"] / (2 * math.pi)
        split = (np.sqrt(flat["sense_stiffness_ratio"]) - 1.0) * f_x
        split_max = np.max(np.abs(split.reshape(shape)[:, :n_op]), axis=1)
        detail["max_frequency_split_Hz"] = split_max
        if spec.max_frequency_split_Hz is not None:
            lim = spec.max_frequency_split_Hz
            viol["frequency_split"] = np.maximum(split_max - lim, 0.0) / max(lim, 1e-300) \
                if lim > 0 else np.where(split_max > 0, np.inf, 0.0)
        if needs_output:
            Omega = (omega_ref / batch.omega_x_rad_per_s).ravel()
            S, dnl, As_full = _output(batch, reg, ok_region.ravel(), Omega, rates_rad_per_s, full_scale, force_law)
            S, dnl, As_full = (a.reshape(shape) for a in (S, dnl, As_full))
            change = As_full / As_full[:, i_ref:i_ref + 1] - 1.0
            S_min = np.min(S[:, :n_op], axis=1)
            dnl_max = np.max(dnl[:, :n_op], axis=1)
            ch_max = np.max(np.abs(change[:, :n_op]), axis=1)
            detail.update({"min_S_m_per_rad_s": S_min, "max_nonlinearity": dnl_max, "max_abs_output_change": ch_max})
            for name, key, value, sense in (("sensitivity", "min_sensitivity_m_per_rad_s", S_min, -1),
                                            ("nonlinearity", "max_nonlinearity", dnl_max, 1),
                                            ("output_change", "max_output_change", ch_max, 1)):
                lim = getattr(spec, key)
                if lim is None:
                    continue
                v = np.maximum(sense * (value - lim), 0.0) / lim
                viol[name] = np.where(ok_op, np.where(np.isfinite(value), v, np.inf), 0.0)
        if spec.min_voltage_margin_V is not None and spec.min_voltage_margin_V > 0:
            viol["voltage_margin"] = _margin_violation(wmodel, values, T[:n_op], vd[sl], va[sl],
                                                       spec.min_voltage_margin_V, allowed, force_law,
                                                       np.asarray(ok_op, dtype=bool))
        for k in range(shape[2]):
            out.append(ChipChecks({s: viol[s][:, k] for s in SPEC_NAMES if s in viol},
                                  {q: v[:, k] for q, v in detail.items()}))
    return out


def sensitivity_over_temperature(model: GyroscopeModel, values: Mapping[str, Array], *,
                                 vd_V: Sequence[float] | Array, va_V: Sequence[float] | Array,
                                 temperatures_K: Sequence[float] | Array, reference_K: float = 300.0,
                                 rates_rad_per_s: Array = DEFAULT_RATES_RAD_PER_S,
                                 force_law: str = "taylor") -> dict[str, NDArray[Any]]:
    """S [m/(rad/s)], δ_NL and the sense amplitude at the largest rate ``A_s_m`` [m] of chips `values` at
    each temperature and voltage pair (vd_V[k], va_V[k]), arrays of shape (chips, temperatures, pairs):
    :func:`dynamics.analysis.temperature.temperature_stability` for every chip and pair at once (each chip
    driven at its own drive frequency at `reference_K`), plus ``region``. NaN where the averaging does not
    hold or the up-sweep pulls in."""
    vd = np.asarray(vd_V, dtype=float).ravel()
    va = np.asarray(va_V, dtype=float).ravel()
    n = next(iter(values.values())).shape[0] if values else 1
    T = np.asarray(temperatures_K, dtype=float).ravel()
    rates = np.asarray(rates_rad_per_s, dtype=float)
    full_scale = float(rates[-1])
    wmodel = model.with_operating_point(omega_z_rad_per_s=full_scale)
    ref = _chip_batch(wmodel, values, np.asarray([float(reference_K)]), vd[:1], np.maximum(va[:1], 1e-300))
    batch = _chip_batch(wmodel, values, T, vd, va)
    reg = classify(batch, force_law=force_law, chunk_points=min(batch.size, MAX_CHUNK_POINTS))
    Omega = (ref.omega_x_rad_per_s.reshape(n, 1, 1) / batch.omega_x_rad_per_s).ravel()
    S, dnl, As = _output(batch, reg, reg.valid.ravel(), Omega, rates, full_scale, force_law)
    return {"S_m_per_rad_s": S.reshape(batch.shape), "nonlinearity": dnl.reshape(batch.shape),
            "A_s_m": As.reshape(batch.shape), "region": reg.region}


def _output(batch: NondimBatch, reg: Any, ok: NDArray[np.bool_], Omega: Array,
            rates: Array, full_scale: float, law: str) -> tuple[Array, Array, Array]:
    """S [m/(rad/s)], δ_NL and A_s at full scale [m] per flattened point (NaN where not evaluated)."""
    N = batch.size
    S = np.full(N, np.nan)
    dnl = np.full(N, np.nan)
    As_full = np.full(N, np.nan)
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return S, dnl, As_full
    pts = batch.take(idx)
    cols = pts.fields
    x0 = cols["x0_m"]
    a_lim = reg.pull_in_amplitude_m.ravel()[idx] / x0
    Om = Omega[idx]
    A1 = np.full(idx.size, np.nan)
    fast = np.flatnonzero(_fold_free_below(reg, Omega)[idx])
    A1[fast] = _drive_on_adaptive_sweep(_rows(cols, fast), Om[fast], a_lim[fast], law)
    even = np.flatnonzero(np.isnan(A1))              # a fold below Ω, or the adaptive sweep lost its state
    A1[even] = _drive_on_up_sweep(_rows(cols, even), Om[even], a_lim[even], law)
    G_rates = (cols["G"] / full_scale)[:, None] * rates[None, :]
    A2 = sense_amplitudes(pts, A1, Om, G_rates, force_law=law, amplitude_limit=a_lim) * x0[:, None]
    den = float(np.sum(rates * rates))
    s = (A2 @ rates) / den
    scale = np.abs(s) * float(np.max(np.abs(rates)))
    with np.errstate(invalid="ignore", divide="ignore"):
        d = np.max(np.abs(A2 - s[:, None] * rates[None, :]), axis=1) / scale
    good = np.all(np.isfinite(A2), axis=1) & (scale > 0)
    S[idx] = np.where(good, s, np.nan)
    dnl[idx] = np.where(good, d, np.nan)
    As_full[idx] = np.where(good, A2[:, -1], np.nan)
    return S, dnl, As_full


def _margin_violation(model: GyroscopeModel, values: Mapping[str, Array], T: Array, vd: Array, va: Array,
                      margin: float, allowed: Array, law: str, judged: NDArray[np.bool_]) -> Array:
    """(chips, pairs): 1 where some neighbour at distance `margin` V (8 directions) is outside the allowed
    regions at some T (or at a voltage <= 0), for the chips `judged` (in an allowed region at every T at the
    pair itself); 0 elsewhere. The axis neighbours are classified first, the diagonal ones only for the chips
    that still keep the margin, each (chip, neighbour) once: one engine call per group of four."""
    d = margin / math.sqrt(2.0)
    keeps = judged.copy()
    axes = ((margin, 0.0), (-margin, 0.0), (0.0, margin), (0.0, -margin))
    for offsets in (axes, ((d, d), (d, -d), (-d, d), (-d, -d))):
        chip, pair = np.nonzero(keeps)
        if chip.size == 0:
            break
        nvd = np.concatenate([vd[pair] + o[0] for o in offsets])
        nva = np.concatenate([va[pair] + o[1] for o in offsets])
        rows = np.tile(chip, len(offsets))
        batch = _chip_batch(model, {k: v[rows] for k, v in values.items()}, T, np.maximum(nvd, 1e-6),
                            np.maximum(nva, 1e-6), paired=True)
        region = classify(batch, force_law=law, chunk_points=min(batch.size, MAX_CHUNK_POINTS)).region
        ok = np.isin(region, allowed).all(axis=(1, 2)) & (nvd > 0) & (nva > 0)
        keeps[chip, pair] = ok.reshape(len(offsets), chip.size).all(axis=0)
    return np.where(judged & ~keeps, 1.0, 0.0)


# ---------------------------------------------------------------------------------------------------
# Public entry points
# ---------------------------------------------------------------------------------------------------

def _chunked(evaluate: Callable[[dict[str, Array]], Any], scheduler: Any,
             chunk: int) -> Callable[[dict[str, Array], dict[str, Array] | None], Any]:
    """`evaluate` over chip chunks of `chunk`, locally or on a Dask scheduler (same chunks, same order: the
    results are identical); `extra` chips (the nominal one) ride along at the end of the last chunk, so they
    cost no engine call of their own."""
    def run(values: dict[str, Array], extra: dict[str, Array] | None = None) -> Any:
        n = next(iter(values.values())).shape[0]
        parts = [{k: v[i:i + chunk] for k, v in values.items()} for i in range(0, n, chunk)]
        if extra is not None:
            parts[-1] = {k: np.concatenate([v, extra[k]]) for k, v in parts[-1].items()}
        if scheduler is None:
            return [evaluate(p) for p in parts]
        from dask.distributed import Client   # only for --scheduler: `import dynamics` does not load Dask

        with Client(scheduler) as client:
            return client.gather(client.map(evaluate, parts, pure=False))
    return run


def _take(checks: ChipChecks, rows: slice) -> ChipChecks:
    return ChipChecks({s: v[rows] for s, v in checks.violation.items()}, {q: v[rows] for q, v in checks.detail.items()})


def _merge(results: list[list[ChipChecks]]) -> list[ChipChecks]:
    merged = []
    for k in range(len(results[0])):
        parts = [r[k] for r in results]
        merged.append(ChipChecks({s: np.concatenate([p.violation[s] for p in parts]) for s in parts[0].violation},
                                 {q: np.concatenate([p.detail[q] for p in parts]) for q in parts[0].detail}))
    return merged


@dataclass(frozen=True)
class _Evaluator:
    """Picklable chip evaluator for one set of voltage pairs (what a Dask worker runs)."""

    model: GyroscopeModel
    vd: Array
    va: Array
    temperatures_K: tuple[float, ...]
    reference_K: float
    rates: Array
    spec: Any
    force_law: str
    spread: Mapping[str, Any] = field(default_factory=dict)

    def __call__(self, values: dict[str, Array]) -> list[ChipChecks]:
        full = dict(values) if values else {"theta_deg": np.full(1, self.model.theta_deg)}
        return evaluate_chips(self.model, full, vd_V=self.vd, va_V=self.va, temperatures_K=self.temperatures_K,
                              reference_K=self.reference_K, rates_rad_per_s=self.rates, spec=self.spec,
                              force_law=self.force_law)


def _describe(spread: Mapping[str, Any]) -> dict[str, Any]:
    return {k: d.to_dict() for k, d in spread.items()}


def _check_voltages(vd: float, va: float) -> None:
    for name, v, lo in (("vd_V", vd, 0.0), ("va_V", va, 0.0)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > lo):
            raise ParameterError(f"{name} must be a finite voltage > 0 (the yield needs an AC drive: va_V > 0); got {v!r}.")


def yield_estimate(model: GyroscopeModel, spread: Mapping[str, Any], operating: Any, spec: Any, *, vd_V: float,
                   va_V: float, seed: int = 0, n_samples: int | None = None, target_half_width: float | None = None,
                   force_law: str = "taylor", scheduler: Any = None, chunk_chips: int = 4096,
                   progress: Any = None) -> YieldResult:
    """Yield of the population `spread` at (vd_V, va_V) over `operating` against `spec`.

    Parameters
    ----------
    model : GyroscopeModel
        The device's model and stiffness surrogate; its θ is the nominal chip's where θ is not spread.
    spread : dict
        Spread key → :class:`gyrobase.process.Distribution` (``Device.spread``).
    operating, spec : gyrobase.process.Operating, gyrobase.process.Spec
    n_samples, target_half_width, seed : see :func:`dynamics.analysis.population.estimate_yield`.
    scheduler : str, optional
        A Dask scheduler address (``tcp://host:8786``): chip chunks of `chunk_chips` run there, with results
        identical to the local run.
    """
    _check_voltages(vd_V, va_V)
    if not (isinstance(chunk_chips, int) and 1 <= chunk_chips <= 1 << 20):
        raise ParameterError(f"chunk_chips must be a whole number in [1, 2^20]; got {chunk_chips!r}.")
    t0 = time.perf_counter()
    ev = _Evaluator(model, np.array([float(vd_V)]), np.array([float(va_V)]), tuple(operating.temperatures_K),
                    float(operating.reference_K), np.asarray(operating.rates_rad_per_s), spec, force_law)
    run = _chunked(ev, scheduler, chunk_chips)
    found: list[ChipChecks] = []                           # the nominal chip, evaluated with the first block

    def evaluate(values: dict[str, Array], n: int) -> ChipChecks:
        if not values:                                     # nothing spread: every chip is the nominal one
            one = found[0] if found else ev({})[0]
            found[:] = [one]
            return ChipChecks({s: np.repeat(v, n) for s, v in one.violation.items()},
                              {q: np.repeat(v, n) for q, v in one.detail.items()})
        extra = None if found else {k: np.full(1, spread[k].nominal) for k in values}
        checks = _merge(run(values, extra))[0]
        if extra is not None:
            found.append(_take(checks, slice(n, n + 1)))
        return _take(checks, slice(0, n))

    stats = estimate_yield(evaluate, spread, seed=seed, n_samples=n_samples, target_half_width=target_half_width,
                           progress=progress, block_size=min(BLOCKS_OF_CHUNKS * chunk_chips, MAX_SAMPLES))
    nominal = found[0]
    return YieldResult(stats=stats, vd_V=float(vd_V), va_V=float(va_V),
                       temperatures_K=tuple(operating.temperatures_K), reference_K=float(operating.reference_K),
                       spec=spec.to_dict(), spread=_describe(spread),
                       nominal={"passes": bool(nominal.passed[0]), **{f"violation_{k}": float(v[0])
                                                                       for k, v in nominal.violation.items()},
                                **{k: (v[0].item() if hasattr(v[0], "item") else v[0]) for k, v in nominal.detail.items()}},
                       device=model.params.device_record, surrogate=model.stiffness_ref, force_law=force_law,
                       elapsed_s=time.perf_counter() - t0)


def yield_map(model: GyroscopeModel, spread: Mapping[str, Any], operating: Any, spec: Any, *,
              vd_V: Sequence[float] | Array, va_V: Sequence[float] | Array, n_samples: int = 256, seed: int = 0,
              force_law: str = "taylor", scheduler: Any = None, chunk_chips: int = 4096, n_best: int = 5,
              progress: Any = None) -> YieldMap:
    """Yield at every (V_D, V_A) of the grid vd_V × va_V, one chip sample (`n_samples`, `seed`) for all pairs.

    The best points are ranked by yield, then by their margin: the distance in V to the nearest grid point
    whose yield is lower by more than the interval's half-width (``yield_margin_V``) and to the nearest
    grid point where the nominal chip is outside the allowed regions (``region_margin_V``)."""
    vd = np.asarray(vd_V, dtype=float).ravel()
    va = np.asarray(va_V, dtype=float).ravel()
    if vd.size * va.size > MAX_MAP_POINTS or vd.size < 1 or va.size < 1:
        raise ParameterError(f"a yield map has 1 to {MAX_MAP_POINTS} voltage pairs; got {vd.size} x {va.size}.")
    for name, a in (("vd_V", vd), ("va_V", va)):
        if not np.all(np.isfinite(a) & (a > 0)):
            raise ParameterError(f"{name} must be finite voltages > 0; got {a.tolist()!r}.")
    if not (isinstance(n_samples, int) and 1 <= n_samples <= 1 << 16):
        raise ParameterError(f"n_samples of a yield map must be a whole number in [1, 65536]; got {n_samples!r}.")
    t0 = time.perf_counter()
    VD, VA = np.meshgrid(vd, va, indexing="ij")
    ev = _Evaluator(model, VD.ravel(), VA.ravel(), tuple(operating.temperatures_K), float(operating.reference_K),
                    np.asarray(operating.rates_rad_per_s), spec, force_law)
    dims = spread_dimensions(spread)
    from scipy.stats import qmc
    import warnings
    if dims:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            u = qmc.Sobol(len(dims), scramble=True, rng=int(seed)).random(n_samples)
    else:
        u = np.zeros((1, 0))
    values = sample_spread(spread, u) if spread else {"theta_deg": np.full(u.shape[0], model.theta_deg)}
    n = u.shape[0]
    extra = {k: np.full(1, spread[k].nominal if k in spread else model.theta_deg) for k in values}
    both = _merge(_chunked(ev, scheduler, chunk_chips)(values, extra))     # the sample, then the nominal chip
    checks = [_take(c, slice(0, n)) for c in both]
    nominal = [_take(c, slice(n, n + 1)) for c in both]
    shape = VD.shape
    n_pass = np.array([int(np.count_nonzero(c.passed)) for c in checks]).reshape(shape)
    ci = np.array([wilson_interval(int(k), n) for k in n_pass.ravel()]).reshape(shape + (2,))
    failures = {s: np.array([int(np.count_nonzero(c.violation[s] > 0)) if s in c.violation else 0 for c in checks]
                            ).reshape(shape) for s in checks[0].violation}
    nominal_region = np.array([c.detail["region_at_reference"][0] for c in nominal]).reshape(shape)
    nominal_ok = np.array([c.violation["region"][0] == 0 for c in nominal]).reshape(shape)
    y = n_pass / n
    best = _best_points(vd, va, y, ci, nominal_ok, n_best)
    at_best = None
    if best:
        k = best[0]["index"]
        c = checks[k]
        at_best = YieldStats(yield_fraction=float(y.ravel()[k]), ci_low=float(ci.reshape(-1, 2)[k, 0]),
                             ci_high=float(ci.reshape(-1, 2)[k, 1]), confidence=CONFIDENCE, n_samples=n,
                             n_pass=int(n_pass.ravel()[k]),
                             failures={s: int(np.count_nonzero(v > 0)) for s, v in c.violation.items()},
                             worst=worst_chips(c, values), ranking=failure_ranking(u, ~c.passed, dims),
                             seed=int(seed), stopped_by="samples")
    return YieldMap(vd_V=vd, va_V=va, yield_fraction=y, ci_low=ci[..., 0], ci_high=ci[..., 1], failures=failures,
                    nominal_region=nominal_region, best=best, n_samples=n, seed=int(seed),
                    temperatures_K=tuple(operating.temperatures_K), spec=spec.to_dict(), spread=_describe(spread),
                    device=model.params.device_record, surrogate=model.stiffness_ref, force_law=force_law,
                    at_best=at_best, elapsed_s=time.perf_counter() - t0)


def _best_points(vd: Array, va: Array, y: Array, ci: Array, nominal_ok: NDArray[np.bool_], k: int) -> list[dict[str, Any]]:
    """The `k` best grid points: highest yield, then the largest margins (see :func:`yield_map`)."""
    VD, VA = np.meshgrid(vd, va, indexing="ij")
    half = 0.5 * (ci[..., 1] - ci[..., 0])
    pts = np.stack([VD.ravel(), VA.ravel()], axis=1)
    out = []
    for i in range(y.size):
        lower = (y.ravel() < y.ravel()[i] - half.ravel()[i])
        dist = np.hypot(*(pts - pts[i]).T)
        ym = float(np.min(dist[lower])) if lower.any() else math.inf
        rm = float(np.min(dist[~nominal_ok.ravel()])) if (~nominal_ok).any() else math.inf
        out.append((float(y.ravel()[i]), min(ym, rm), i, ym, rm))
    out.sort(key=lambda r: (-r[0], -r[1]))
    return [{"index": i, "vd_V": float(pts[i, 0]), "va_V": float(pts[i, 1]), "yield": yy,
             "ci_low": float(ci.reshape(-1, 2)[i, 0]), "ci_high": float(ci.reshape(-1, 2)[i, 1]),
             "yield_margin_V": None if math.isinf(ym) else ym, "region_margin_V": None if math.isinf(rm) else rm}
            for yy, _, i, ym, rm in out[:k] if yy > 0]
