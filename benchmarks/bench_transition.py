"""Transition sets H, B, DL on the batched engine against one default frequency response, side by side.

For each θ (default −2, 0, 2 deg; Table 1 with the paper's force factor; V_D 2–60 V, V_A up to 80 V, the
range of today's continuation): the median wall time of
``dynamics.batch.boundaries.transition_sets_engine`` and of one default ``frequency_response`` at
(V_D, V_A) = (30, 10) V (the continuation), their ratio (goal ≤ 5×; the sets ≤ 1 s), and the check:
from every engine point the extended system of ``dynamics.averaging.transition`` (quadrature slow flow,
Newton at that V_D with V_A and the state free, started 0.1 % off in V_A) is solved, and the largest relative difference in V_A
is printed (goal ≤ 1e-6). ``--continuation`` also times today's seeded continuation once per θ.

Run: ``OMP_NUM_THREADS=1 PYTHONPATH=. .venv/bin/python benchmarks/bench_transition.py [--repeats 3]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from dynamics import GyroscopeModel, GyroscopeParameters  # noqa: E402
from dynamics.averaging.continuation import NewtonOptions, correct  # noqa: E402
from dynamics.averaging.response import frequency_response  # noqa: E402
from dynamics.averaging.transition import ExtendedSystem, TransitionSets, transition_sets  # noqa: E402
from dynamics.batch.boundaries import transition_sets_engine  # noqa: E402
from dynamics.core.model import PAPER_FORCE_FACTOR  # noqa: E402

_VSCALE = 10.0      # the extended system's voltage unit (dynamics.averaging.transition)


def _median_time(fn, repeats: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def extended_system_check(model: GyroscopeModel, sets: TransitionSets) -> dict[str, tuple[float, int, int]]:
    """Per set: (largest |V_A,ext / V_A,engine − 1|, points checked, points where Newton failed)."""
    out = {}
    for c in sets.curves:
        system = ExtendedSystem(c.kind, model.nondim, float(model.vd_V), sets.force_law)
        t_fix = np.zeros(system.n + 1)
        t_fix[-1] = 1.0                                  # V_D held: the corrector moves the state and V_A
        worst, failed = 0.0, 0
        for vd, va, x in zip(c.vd_V, c.va_V, c.states):
            # started 0.1 % off in V_A so that the corrector has to converge on its own
            res = correct(system.fun, np.concatenate([x, [1.001 * va / _VSCALE, vd / _VSCALE]]), t_fix,
                          NewtonOptions(tol=1e-11, max_iter=30))
            if res is None:
                failed += 1
                continue
            worst = max(worst, abs(res[0][-2] * _VSCALE / va - 1.0))
        out[c.kind] = (worst, len(c.vd_V), failed)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--thetas", type=float, nargs="+", default=[-2.0, 0.0, 2.0], help="inclinations [deg]")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs of each (median), 1 to 20")
    ap.add_argument("--continuation", action="store_true", help="also time today's seeded continuation once")
    args = ap.parse_args()
    if not 1 <= args.repeats <= 20:
        ap.error(f"--repeats must be 1 to 20; got {args.repeats}")
    params = GyroscopeParameters(force_factor=PAPER_FORCE_FACTOR)
    print("theta_deg  sets_s  response_s  ratio  max_rel_dVA(H, B, DL)  points  newton_failed")
    ratios, worst = [], 0.0
    for theta in args.thetas:
        m = GyroscopeModel(params, vd_V=30.0, va_V=30.0, theta_deg=theta)
        m_resp = m.with_operating_point(vd_V=30.0, va_V=10.0)
        t_resp, _ = _median_time(lambda: frequency_response(m_resp), args.repeats)
        t_sets, sets = _median_time(lambda: transition_sets_engine(m, vd_range_V=(2.0, 60.0), va_max_V=80.0),
                                    args.repeats)
        check = extended_system_check(m, sets)
        ratios.append(t_sets / t_resp)
        worst = max([worst] + [v[0] for v in check.values()])
        rel = ", ".join(f"{k} {check[k][0]:.1e}" if k in check else f"{k} missing" for k in ("H", "B", "DL"))
        print(f"{theta:9.1f}  {t_sets:6.3f}  {t_resp:10.3f}  {t_sets / t_resp:5.2f}  {rel}  "
              f"{sum(v[1] for v in check.values())}  {sum(v[2] for v in check.values())}")
        if args.continuation:
            t0 = time.perf_counter()
            today = transition_sets(m)
            print(f"           today's seeded continuation: {time.perf_counter() - t0:.2f} s "
                  f"({today.message})")
    print(f"largest ratio sets/response {max(ratios):.2f} (goal <= 5), largest relative V_A difference "
          f"{worst:.2e} (goal <= 1e-6)")


if __name__ == "__main__":
    main()
