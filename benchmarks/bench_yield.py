"""Yield speed: the batched population analysis against today's per-chip analyses, side by side in one run.

Today's analyses of one chip (the way to decide, before the batched yield, whether a chip meets the spec at every
operating temperature): one ``classify_region`` (the continuation classifier) at each of the 5 operating
temperatures and, when every region is allowed, one ``temperature_stability`` (a ``sensitivity`` solve, S and
δ_NL, at each temperature, each at the chip's own 300 K drive frequency). The batched path
(``dynamics.analysis.wafer_yield``) does all chips × temperatures (× voltage pairs) as array axes on the engine
(``dynamics.batch.classify``). The per-chip ratio is (median seconds per chip of today's analyses) /
(batched seconds / chips), for the map per chip and voltage pair. Printed for the one-point yield and the map:
the batched time, the time per chip, the ratio, and the peak memory (the peak resident set during that phase
above the RSS before it, sampled every 20 ms).

    .venv/bin/python benchmarks/bench_yield.py            # 10^5 chips x 5 T; a 30 x 30 map over 10^3 chips x 5 T;
                                                          # today's analyses on 100 chips (an hour or more)
    .venv/bin/python benchmarks/bench_yield.py --small    # 2^12 chips; a 6 x 6 map over 64 chips; 5 chips (minutes)
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import threading
import time

import numpy as np

from dynamics.analysis.temperature import temperature_stability
from dynamics.analysis.wafer_yield import yield_estimate, yield_map
from dynamics.averaging.regions import classify_region
from dynamics.core.model import GyroscopeModel
from gyrobase.process import Distribution, Operating, Spec

SPREAD = {"theta_deg": Distribution("normal", 0.0, 0.4), "quality_factor": Distribution("lognormal", 116.95, 0.1)}
OPERATING = Operating(temperatures_K=(240.0, 270.0, 300.0, 330.0, 360.0))
SPEC = Spec(min_sensitivity_m_per_rad_s=6e-8, max_nonlinearity=0.05, max_output_change=0.2)
VD, VA = 30.0, 10.0


def _per_chip_today(model: GyroscopeModel, thetas: np.ndarray) -> list[float]:
    """Seconds per chip of today's analyses: classify_region and sensitivity at each operating temperature."""
    times = []
    for th in thetas:
        chip = model.with_operating_point(theta_deg=float(th))
        t0 = time.perf_counter()
        regions = [classify_region(chip.with_operating_point(temperature_K=t)).region for t in OPERATING.temperatures_K]
        if all(r in SPEC.allowed_regions for r in regions):
            temperature_stability(chip, OPERATING.temperatures_K)
        times.append(time.perf_counter() - t0)
    return times


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _timed(fn, *args, **kwargs):
    """fn(*args, **kwargs), its wall time [s] and its peak memory [bytes]: the resident set's high-water mark
    during the call above the resident set before it (sampled every 20 ms by a thread: no tracing overhead)."""
    before = _rss_bytes()
    peak = [before]
    done = threading.Event()

    def sample() -> None:
        while not done.wait(0.02):
            peak[0] = max(peak[0], _rss_bytes())
    watcher = threading.Thread(target=sample, daemon=True)
    watcher.start()
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    dt = time.perf_counter() - t0
    done.set()
    watcher.join()
    return out, dt, max(peak[0], _rss_bytes()) - before


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--small", action="store_true", help="a quick run: 2^12 chips, a 6 x 6 map over 64 chips")
    ap.add_argument("--chips", type=int, default=None, help="chips of the one-point yield (default 10^5; small 4096)")
    ap.add_argument("--map-chips", type=int, default=None, help="chips of the map (default 1000; small 64)")
    ap.add_argument("--map-points", type=int, default=None, help="map points per axis (default 30; small 6)")
    ap.add_argument("--baseline-chips", type=int, default=None,
                    help="chips of today's per-chip analyses (default 100; small 5)")
    args = ap.parse_args()
    chips = args.chips or (4096 if args.small else 100_000)
    map_chips = args.map_chips or (64 if args.small else 1000)
    points = args.map_points or (6 if args.small else 30)
    base_n = args.baseline_chips or (5 if args.small else 100)
    n_T = len(OPERATING.temperatures_K)
    print(f"load average before: {os.getloadavg()[0]:.2f} (1 min); device zhang2022, (V_D, V_A) = ({VD:g}, {VA:g}) V, "
          f"{n_T} temperatures, spec S >= {SPEC.min_sensitivity_m_per_rad_s:g} m/(rad/s), "
          f"delta_NL <= {SPEC.max_nonlinearity:g}, |output change| <= {SPEC.max_output_change:g}")
    model = GyroscopeModel(vd_V=VD, va_V=VA)

    thetas = np.random.default_rng(0).normal(0.0, 0.4, base_n).clip(-1.5, 1.5)
    t0 = time.perf_counter()
    base = _per_chip_today(model, thetas)
    base_med = statistics.median(base)
    print(f"today's per-chip analyses (classify_region at each of {n_T} T, then temperature_stability over them) "
          f"on {base_n} chips: median {base_med:.3f} s per chip (min {min(base):.3f}, max {max(base):.3f}; "
          f"{time.perf_counter() - t0:.0f} s)")

    res, dt, mem = _timed(yield_estimate, model, SPREAD, OPERATING, SPEC, vd_V=VD, va_V=VA, n_samples=chips, seed=0)
    s = res.stats
    per = dt / chips
    print(f"one-point yield, {chips} chips x {n_T} T: batched {dt:.1f} s, {per * 1e3:.3f} ms per chip; per-chip ratio "
          f"(today / batched) {base_med / per:.0f}x (target >= 1000x); peak memory {mem / 2**20:.0f} MiB; "
          f"yield {100 * s.yield_fraction:.2f} % [{100 * s.ci_low:.2f}, {100 * s.ci_high:.2f}]")

    ymap, dt_map, mem_map = _timed(yield_map, model, SPREAD, OPERATING, SPEC, vd_V=np.linspace(10.0, 40.0, points),
                                   va_V=np.linspace(2.0, 20.0, points), n_samples=map_chips, seed=0)
    n_eval = points * points * map_chips
    per_map = dt_map / n_eval
    best = ymap.best[0] if ymap.best else None
    print(f"yield map {points} x {points} over {map_chips} chips x {n_T} T: batched {dt_map:.1f} s, "
          f"{per_map * 1e3:.3f} ms per chip and voltage pair; per-chip ratio {base_med / per_map:.0f}x "
          f"(target >= 1000x); peak memory {mem_map / 2**20:.0f} MiB; best "
          f"{None if best is None else (best['vd_V'], best['va_V'], best['yield'])}")
    print(f"peak RSS of the run: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB; "
          f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
