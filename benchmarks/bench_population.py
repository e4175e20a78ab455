"""Benchmark of the batched engine against the continuation classifier, side by side in one run.

N random (θ, T, V_D, V_A) points of the paper's device (θ and T uniform over the device's process
ranges, V_D and V_A log-uniform over its voltage range, dynamics.batch.ranges) are classified by
``dynamics.batch.classify`` (the compiled per-point kernel by default, ``--kernel numpy`` for the
vectorised reference); in the same run ``classify_region`` (continuation + slow-flow jumps, the
oracle) classifies the first M of them. Printed: the first call's time (numba compiling the kernel,
or loading it from its on-disk cache), then wall and CPU time per point of each (the oracle's the
median over its points), their ratios (goal ≥ 3000×; the CPU ratio is the steadier one on a shared
machine), the agreement on the M points, the region counts, and the peak resident memory of the
process (goal ≤ 2 GB for 10⁶ points, bounded by the chunk size).

Run: ``OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_population.py [--points 1000000] [--oracle 200]``
"""

from __future__ import annotations

import argparse
import os
import resource
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from dynamics import GyroscopeModel  # noqa: E402
from dynamics.averaging.regions import classify_region  # noqa: E402
from dynamics.averaging.validity import averaging_problem  # noqa: E402
from dynamics.batch.engine import CHUNK_POINTS, KERNELS, classify  # noqa: E402
from dynamics.batch.params import nondim_batch  # noqa: E402
from dynamics.batch.ranges import voltage_range  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=1_000_000, help="points for the engine (default 10^6)")
    ap.add_argument("--oracle", type=int, default=200, help="of them, points for classify_region (default 200)")
    ap.add_argument("--chunk", type=int, default=CHUNK_POINTS, help="engine chunk size")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--kernel", choices=KERNELS, default="numba", help="engine kernel (default numba)")
    args = ap.parse_args()
    model = GyroscopeModel()
    vr = voltage_range(model)
    rng = np.random.default_rng(args.seed)
    n = args.points
    th = rng.uniform(*vr.theta_deg, n)
    T = rng.uniform(*vr.temperature_K, n)
    lv = (np.log(vr.lo_V), np.log(vr.hi_V))
    vd, va = np.exp(rng.uniform(*lv, n)), np.exp(rng.uniform(*lv, n))
    print(f"device zhang2022, voltage range {vr.lo_V:.3g}-{vr.hi_V:.3g} V, theta {vr.theta_deg} deg, "
          f"T {vr.temperature_K} K; {n} points, chunks of {args.chunk}")
    t0 = time.perf_counter()
    classify(nondim_batch(model, vd_V=vd[:8], va_V=va[:8], theta_deg=th[:8], temperature_K=T[:8]), kernel=args.kernel)
    print(f"first call on 8 points (numba compiles the kernel or loads it from its cache): "
          f"{time.perf_counter() - t0:.1f} s")
    t0, c0 = time.perf_counter(), time.process_time()
    batch = nondim_batch(model, vd_V=vd, va_V=va, theta_deg=th, temperature_K=T)
    res = classify(batch, chunk_points=args.chunk, kernel=args.kernel)
    t_engine, c_engine = time.perf_counter() - t0, time.process_time() - c0
    per_engine, cpu_engine = t_engine / n, c_engine / n
    regions, counts = np.unique(res.region, return_counts=True)
    print(f"engine ({args.kernel}): {t_engine:.1f} s, {per_engine * 1e6:.1f} us per point (CPU {cpu_engine * 1e6:.1f} us); "
          f"regions {dict(zip(regions.tolist(), counts.tolist()))}")
    m = min(args.oracle, n)
    if m == 0:
        return
    times, cpus, agree, disagree = [], [], 0, []
    for k in range(m):
        mm = model.with_operating_point(theta_deg=th[k], temperature_K=T[k], vd_V=vd[k], va_V=va[k])
        t, c = time.perf_counter(), time.process_time()
        o = "-" if averaging_problem(mm) is not None else classify_region(mm).region
        times.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
        if o == res.region[k]:
            agree += 1
        else:
            disagree.append((float(vd[k]), float(va[k]), float(th[k]), float(T[k]), str(res.region[k]), o))
    per_oracle, cpu_oracle = float(np.median(times)), float(np.median(cpus))
    print(f"classify_region: {m} points, median {per_oracle:.3f} s per point (mean {np.mean(times):.3f} s; "
          f"CPU median {cpu_oracle:.3f} s)")
    print(f"ratio (median oracle per point / engine per point): {per_oracle / per_engine:.0f}x wall, "
          f"{cpu_oracle / cpu_engine:.0f}x CPU (goal >= 3000x)")
    print(f"agreement on the {m} points: {agree}/{m}; disagreements (vd_V, va_V, theta_deg, T_K, engine, oracle): "
          f"{disagree}")
    peak_kB = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(f"peak resident memory: {peak_kB / 1024**2:.2f} GB (goal <= 2 GB for 10^6 points)")


if __name__ == "__main__":
    main()
