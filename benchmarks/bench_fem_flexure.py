"""Wall time of one whole-flexure (θ, T) force–displacement curve (default mesh), and Newton statistics.

Each run uses a new θ, so the mesh, shape-function gradients and (after the first) nothing else
cached is rebuilt: this is the cost a campaign pays per case.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_fem_flexure.py [--runs 5]
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

import fem  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--mesh", default="default")
    args = ap.parse_args(argv)
    thetas = np.linspace(-1.9, 1.9, args.runs)
    walls = []
    for i, th in enumerate(thetas):
        T = 240.0 + 120.0 * i / max(args.runs - 1, 1)
        t = time.perf_counter()
        r = fem.solve_flexure_system(float(th), T, mesh=args.mesh)
        walls.append(time.perf_counter() - t)
        print(f"theta = {th:+.2f} deg, T = {T:5.1f} K: {walls[-1]:6.2f} s, K = {r.K_N_per_m:8.3f} N/m, "
              f"Gamma = {r.Gamma_N_per_m3:.4e} N/m^3, Newton iterations per step: external "
              f"{r.external_newton_iterations[1:]}, internal {r.internal_newton_iterations[1:]}")
    its = [*r.external_newton_iterations[1:], *r.internal_newton_iterations[1:]]
    print(f"\nmedian wall time per (theta, T) curve: {np.median(walls):.2f} s over {len(walls)} runs "
          f"(min {min(walls):.2f} s, max {max(walls):.2f} s); DOF external {r.n_dofs['external']}, "
          f"internal {r.n_dofs['internal']}; mean Newton iterations per step (last run) {np.mean(its):.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
