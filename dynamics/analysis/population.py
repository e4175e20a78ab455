"""Statistics of a chip population: quasi-random sampling of the process spread, the yield's confidence
interval, a stopping rule, failures by spec, the worst chips and which process parameter drives the failures
(docs/guide/dynamics.rst, 'Yield').

Sampling. The spread parameters that are not fixed span a unit cube, one axis each in sorted name order (so the
answer does not depend on the order of the device file's keys). A scrambled Sobol' sequence
(:class:`scipy.stats.qmc.Sobol`, Owen scrambling seeded by ``seed``: same seed, same chips, bit for bit) fills
it, and each coordinate goes through its distribution's inverse CDF (:func:`inverse_cdf`).
Samples are drawn in powers of two, where Sobol' points are balanced.

The interval. The yield is the pass fraction k/n, given with the Wilson score interval at 95 % confidence.
Wilson assumes n independent Bernoulli trials. A scrambled Sobol' sample is not i.i.d., but each point is
uniform on the cube (so k/n is unbiased) and for an indicator whose pass set has a piecewise-smooth boundary
the variance of k/n is O(n^(-1-1/d)) instead of p(1 − p)/n: the binomial interval is then conservative, wider
than the true spread of the estimate (tests/dynamics/test_population.py measures the coverage over 100 seeds).
For a rough pass set (fine fractal structure) the gain vanishes and Wilson is about right; it is never
anti-conservative by more than the i.i.d. case's own error.

Stopping rule. With ``target_half_width`` the sample doubles (256, 512, …) until the Wilson half-width is at most
that, or ``max_samples`` is reached (stated in the result). With ``n_samples`` the chips are evaluated in blocks of
``block_size`` (the progress line's steps; the chips are the sequence's first n_samples whatever the blocks).

Ranking. For each spread parameter the failure indicator is binned on the parameter's own quantile (8 bins of
equal probability; for n a power of two every bin holds exactly n/8 Sobol' points) and the correlation ratio
η² = Σ_b n_b (f_b − f̄)² / (n f̄(1 − f̄)) is reported: the fraction of the failures' variance explained by that
parameter alone (a binned first-order Sobol' index of the failure indicator). Unlike a point-biserial
correlation it sees failures at both ends of a parameter's range (a θ window fails on either side, with
correlation ≈ 0). With no effect η² is about (bins − 1)/n (``noise_floor``), so only values well above it mean
something; the failure rate per bin says where the failures sit.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtr, ndtri
from scipy.stats import qmc

from dynamics.errors import ParameterError

__all__ = ["inverse_cdf", "CONFIDENCE", "MAX_SAMPLES", "FIRST_BLOCK", "BLOCK_SIZE", "RANKING_BINS", "ChipChecks",
           "YieldStats", "wilson_interval", "spread_dimensions", "sample_spread", "estimate_yield", "failure_ranking",
           "worst_chips"]

Array = NDArray[np.float64]

#: Confidence of every reported interval.
CONFIDENCE = 0.95
#: Most chips of one yield estimate (2^20 ≈ 10^6; the binomial half-width is then below 1e-3).
MAX_SAMPLES = 1 << 20
#: First block of the stopping rule (a power of two).
FIRST_BLOCK = 256
#: Chips per block with a fixed n_samples (a power of two: the batched engine is fastest on large batches, and
#: a block is the unit of progress).
BLOCK_SIZE = 4096
#: Quantile bins of the failure ranking (dyadic: exact Sobol' balance).
RANKING_BINS = 8
#: Worst chips reported.
N_WORST = 10


def wilson_interval(n_pass: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Wilson score interval (low, high) for a pass fraction n_pass/n at `confidence`."""
    if not (isinstance(n, (int, np.integer)) and n >= 1 and 0 <= n_pass <= n):
        raise ParameterError(f"wilson_interval needs 0 <= n_pass <= n and n >= 1; got n_pass={n_pass!r}, n={n!r}.")
    if not 0 < confidence < 1:
        raise ParameterError(f"confidence must be in (0, 1); got {confidence!r}.")
    z = float(ndtri(0.5 + 0.5 * confidence))
    p = n_pass / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def inverse_cdf(dist: Any, u: Any) -> Array:
    """Values of the distribution `dist` (:class:`gyrobase.process.Distribution`) at probabilities `u` ∈ (0, 1),
    vectorised: fixed, uniform (low + (high − low)u), normal truncated to [low, high]
    (μ + σΦ⁻¹(Φ(a) + u(Φ(b) − Φ(a)))), lognormal (median·exp(σΦ⁻¹(u)))."""
    u = np.asarray(u, dtype=float)
    if dist.kind == "fixed":
        return np.full(u.shape, dist.a)
    if dist.kind == "uniform":
        return dist.a + (dist.b - dist.a) * u
    if dist.kind == "normal":
        lo = ndtr((dist.low - dist.a) / dist.b)
        hi = ndtr((dist.high - dist.a) / dist.b)
        return np.clip(dist.a + dist.b * ndtri(lo + (hi - lo) * u), dist.low, dist.high)
    if dist.kind == "lognormal":
        return dist.a * np.exp(dist.b * ndtri(u))
    raise ParameterError(f"unknown distribution kind {dist.kind!r}.")


def spread_dimensions(spread: Mapping[str, Any]) -> list[str]:
    """The spread parameters that are sampled (not fixed), in sorted order: the axes of the unit cube."""
    return sorted(k for k, d in spread.items() if not d.is_fixed)


def sample_spread(spread: Mapping[str, Any], u: Array) -> dict[str, Array]:
    """Values of every spread parameter for unit-cube points `u` (n, d) (columns: :func:`spread_dimensions`)."""
    dims = spread_dimensions(spread)
    n = u.shape[0]
    out = {}
    for key, dist in spread.items():
        out[key] = inverse_cdf(dist, u[:, dims.index(key)]) if key in dims else np.full(n, dist.nominal)
    return out


@dataclass
class ChipChecks:
    """What an evaluation of n chips returns: per spec, the relative violation (0 = met, > 0 = missed by that
    fraction of the limit, inf = not evaluable, e.g. pulled in) and per quantity a value to report."""

    violation: dict[str, Array]
    detail: dict[str, Array] = field(default_factory=dict)

    @property
    def passed(self) -> NDArray[np.bool_]:
        viol = list(self.violation.values())
        return np.logical_and.reduce([v <= 0 for v in viol]) if viol else np.ones(0, bool)


@dataclass(frozen=True)
class YieldStats:
    """A yield estimate: pass fraction, its Wilson interval, failures per spec, the worst chips and the ranking."""

    yield_fraction: float
    ci_low: float
    ci_high: float
    confidence: float
    n_samples: int
    n_pass: int
    failures: dict[str, int]
    worst: list[dict[str, Any]]
    ranking: list[dict[str, Any]]
    seed: int
    stopped_by: str

    @property
    def half_width(self) -> float:
        return 0.5 * (self.ci_high - self.ci_low)

    def to_dict(self) -> dict[str, Any]:
        return {"yield": self.yield_fraction, "ci_low": self.ci_low, "ci_high": self.ci_high,
                "confidence": self.confidence, "n_samples": self.n_samples, "n_pass": self.n_pass,
                "failures": dict(self.failures), "worst": self.worst, "ranking": self.ranking, "seed": self.seed,
                "stopped_by": self.stopped_by}


def failure_ranking(u: Array, failed: NDArray[np.bool_], names: Sequence[str],
                    bins: int = RANKING_BINS) -> list[dict[str, Any]]:
    """Rank the sampled parameters by the correlation ratio η² of the failure indicator over `bins` quantile bins
    of each (module docstring); each entry has ``parameter, eta2, noise_floor, failure_rate_by_quantile``."""
    n = failed.size
    f = failed.astype(float)
    mean = float(f.mean()) if n else 0.0
    var = mean * (1.0 - mean)
    out = []
    for j, name in enumerate(names):
        b = np.minimum((u[:, j] * bins).astype(int), bins - 1)
        counts = np.bincount(b, minlength=bins)
        rates = np.bincount(b, weights=f, minlength=bins) / np.maximum(counts, 1)
        eta2 = float(np.sum(counts * (rates - mean) ** 2) / (n * var)) if var > 0 else 0.0
        out.append({"parameter": name, "eta2": eta2, "noise_floor": (bins - 1) / max(n, 1),
                    "failure_rate_by_quantile": [float(r) for r in rates]})
    return sorted(out, key=lambda r: -r["eta2"])


def worst_chips(checks: ChipChecks, values: Mapping[str, Array], k: int = N_WORST) -> list[dict[str, Any]]:
    """The `k` worst failing chips: most specs missed, then the largest total violation; each with its spread
    values, the specs it misses and its reported quantities."""
    names = list(checks.violation)
    if not names:
        return []
    viol = np.stack([checks.violation[s] for s in names], axis=1)
    missed = viol > 0
    n_missed = missed.sum(axis=1)
    total = np.where(np.isfinite(viol), np.maximum(viol, 0), 1e300).sum(axis=1)
    order = np.lexsort((-total, -n_missed))
    out = []
    for i in order[:k]:
        if n_missed[i] == 0:
            break
        out.append({"index": int(i), "parameters": {key: float(v[i]) for key, v in values.items()},
                    "misses": [s for s, m in zip(names, missed[i]) if m],
                    **{key: _plain(v[i]) for key, v in checks.detail.items()}})
    return out


def _plain(value: Any) -> Any:
    """A JSON-able scalar: str as is, a float (None when not finite)."""
    if isinstance(value, (str, np.str_)):
        return str(value)
    v = float(value)
    return v if math.isfinite(v) else None


Progress = Callable[[int, int, float, float, float], None]


def estimate_yield(evaluate: Callable[[dict[str, Array], int], ChipChecks], spread: Mapping[str, Any], *,
                   seed: int = 0, n_samples: int | None = None, target_half_width: float | None = None,
                   max_samples: int = MAX_SAMPLES, progress: Progress | None = None,
                   confidence: float = CONFIDENCE, block_size: int = BLOCK_SIZE) -> YieldStats:
    """Sample the spread, evaluate the chips and summarise.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(values, n) -> ChipChecks`` for n chips, `values` a dict of arrays (one value per chip for
        every spread key; empty when nothing is spread).
    n_samples : int, optional
        Exactly this many chips (1 … max_samples); else the stopping rule with `target_half_width`.
    target_half_width : float, optional
        Stop when the Wilson half-width is at most this (in (0, 0.5)); default 0.01 when neither is given.
    progress : callable, optional
        ``progress(done, n_pass, ci_low, ci_high, eta_s)`` after each block.
    block_size : int
        Chips per block with `n_samples` (1 … MAX_SAMPLES).
    """
    if not (isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and 0 <= seed < 2**63):
        raise ParameterError(f"seed must be a whole number in [0, 2^63); got {seed!r}.")
    if not (isinstance(max_samples, (int, np.integer)) and 1 <= max_samples <= MAX_SAMPLES):
        raise ParameterError(f"max_samples must be a whole number in [1, {MAX_SAMPLES}]; got {max_samples!r}.")
    if n_samples is not None and target_half_width is not None:
        raise ParameterError("give either n_samples (--samples) or target_half_width (--target-half-width), not both.")
    if n_samples is not None and not (isinstance(n_samples, (int, np.integer)) and 1 <= n_samples <= max_samples):
        raise ParameterError(f"n_samples must be a whole number in [1, {max_samples}]; got {n_samples!r}.")
    if not (isinstance(block_size, (int, np.integer)) and 1 <= block_size <= MAX_SAMPLES):
        raise ParameterError(f"block_size must be a whole number in [1, {MAX_SAMPLES}]; got {block_size!r}.")
    if n_samples is None:
        target_half_width = 0.01 if target_half_width is None else target_half_width
        if not (isinstance(target_half_width, (int, float)) and 0 < target_half_width < 0.5):
            raise ParameterError(f"target_half_width must be in (0, 0.5); got {target_half_width!r}.")
    dims = spread_dimensions(spread)
    sampler = qmc.Sobol(len(dims), scramble=True, rng=int(seed)) if dims else None
    blocks: list[int] = []
    if n_samples is not None:
        left = int(n_samples)
        while left > 0:                        # blocks only for progress; the points are the first n_samples
            blocks.append(min(int(block_size), left))
            left -= blocks[-1]
    u_parts: list[Array] = []
    checks_parts: list[ChipChecks] = []
    values_parts: list[dict[str, Array]] = []
    n_done = n_pass = 0
    start = time.perf_counter()
    stopped_by = "samples"
    k = 0
    while True:
        if n_samples is not None:
            if k >= len(blocks):
                break
            size = blocks[k]
        else:
            size = min(FIRST_BLOCK, max_samples) if n_done == 0 else n_done
            if n_done and n_done + size > max_samples:
                stopped_by = "max_samples"
                break
        k += 1
        if sampler is not None:
            with warnings.catch_warnings():                      # non-power-of-two n: balance is lost, not bias
                warnings.simplefilter("ignore", UserWarning)
                u = sampler.random(size)
        else:
            u = np.zeros((size, 0))
        values = sample_spread(spread, u)
        checks = evaluate(values, size)
        n_done += size
        n_pass += int(np.count_nonzero(checks.passed))
        u_parts.append(u)
        checks_parts.append(checks)
        values_parts.append(values)
        lo, hi = wilson_interval(n_pass, n_done, confidence)
        if progress is not None:
            elapsed = time.perf_counter() - start
            total = n_samples if n_samples is not None else n_done * 2
            progress(n_done, n_pass, lo, hi, elapsed * max(total - n_done, 0) / n_done)
        if n_samples is None and 0.5 * (hi - lo) <= float(target_half_width):   # type: ignore[arg-type]
            stopped_by = "half_width"
            break
    u_all = np.concatenate(u_parts) if u_parts else np.zeros((0, len(dims)))
    checks_all = ChipChecks({s: np.concatenate([c.violation[s] for c in checks_parts]) for s in checks_parts[0].violation},
                            {q: np.concatenate([c.detail[q] for c in checks_parts]) for q in checks_parts[0].detail})
    values_all = {key: np.concatenate([v[key] for v in values_parts]) for key in values_parts[0]}
    failed = ~checks_all.passed
    lo, hi = wilson_interval(n_pass, n_done, confidence)
    return YieldStats(yield_fraction=n_pass / n_done, ci_low=lo, ci_high=hi, confidence=confidence, n_samples=n_done,
                      n_pass=n_pass, failures={s: int(np.count_nonzero(v > 0)) for s, v in checks_all.violation.items()},
                      worst=worst_chips(checks_all, values_all), ranking=failure_ranking(u_all, failed, dims),
                      seed=int(seed), stopped_by=stopped_by)
