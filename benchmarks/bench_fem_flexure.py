"""Wall time of one whole-flexure (θ, T) force–displacement curve: today's full Newton against the modified
method (Broyden reuse of factorised tangents, extrapolating predictor), on the same curves in one run.

Every solve builds its models afresh (mesh, shape-function gradients: the cost a campaign pays per case),
the two methods alternate curve by curve so a change of machine load hits both, and the script prints
the median wall time of each, their ratio, the tangent factorisations and Newton iterations per curve,
and the largest relative differences in K and Γ.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_fem_flexure.py [--runs 5] [--mesh default]
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

import fem  # noqa: E402
import fem.flexure  # noqa: E402

METHODS = ("full", "modified")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help="curves per method (1-50)")
    ap.add_argument("--mesh", default="default", choices=sorted(fem.MESH_PRESETS))
    ap.add_argument("--device", default=fem.DEFAULT_DEVICE)
    args = ap.parse_args(argv)
    if not 1 <= args.runs <= 50:
        ap.error(f"--runs must be in 1..50. Got {args.runs}.")
    device = fem.load_device(args.device)
    thetas, temperatures = device.grid("theta_deg"), device.grid("temperature_K")
    rng = np.random.default_rng(20221569)
    cases = [(float(rng.uniform(thetas[0], thetas[-1])), float(rng.uniform(temperatures[0], temperatures[-1])))
             for _ in range(args.runs)]
    print(f"load average before: {os.getloadavg()[0]:.2f} (1 min), OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}")
    walls = {m: [] for m in METHODS}
    results = {m: [] for m in METHODS}
    for theta, T in cases:
        for method in METHODS:
            fem.flexure._models.cache_clear()  # both methods pay the model build, as a campaign case does
            t = time.perf_counter()
            r = fem.solve_flexure_system(theta, T, device=device, mesh=args.mesh,
                                         newton=fem.NewtonSettings(method=method))
            walls[method].append(time.perf_counter() - t)
            results[method].append(r)
        full, new = results["full"][-1], results["modified"][-1]
        print(f"theta = {theta:+.3f} deg, T = {T:5.1f} K: full {walls['full'][-1]:6.2f} s "
              f"({full.tangent_factorisations} tangents, {sum(full.external_newton_iterations) + sum(full.internal_newton_iterations)} "
              f"iterations), modified {walls['modified'][-1]:6.2f} s ({new.tangent_factorisations} tangents, "
              f"{sum(new.external_newton_iterations) + sum(new.internal_newton_iterations)} iterations), "
              f"K_N_per_m = {new.K_N_per_m:.6f}, Gamma_N_per_m3 = {new.Gamma_N_per_m3:.6e}")
    dK = max(abs(b.K_N_per_m / a.K_N_per_m - 1) for a, b in zip(results["full"], results["modified"]))
    dG = max(abs(b.Gamma_N_per_m3 / a.Gamma_N_per_m3 - 1) for a, b in zip(results["full"], results["modified"]))
    med = {m: float(np.median(walls[m])) for m in METHODS}
    print(f"\nmesh {args.mesh}, device {device.name}, {args.runs} curves each")
    print(f"median wall time per curve: full {med['full']:.3f} s, modified {med['modified']:.3f} s; "
          f"ratio full/modified {med['full'] / med['modified']:.2f}")
    print(f"median tangent factorisations per curve: full {np.median([r.tangent_factorisations for r in results['full']]):.0f}, "
          f"modified {np.median([r.tangent_factorisations for r in results['modified']]):.0f}")
    print(f"largest relative difference modified vs full: K {dK:.2e}, Gamma {dG:.2e}")
    print(f"load average after: {os.getloadavg()[0]:.2f} (1 min)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
