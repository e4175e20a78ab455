"""Validate the batched engine's regions with RK4 time-domain sweeps of the full equations of motion.

N random points of a device (θ and T over its process ranges, V_D and V_A log-uniform over its voltage
range) plus every point where the engine and ``classify_region`` disagree among them: for each, RK4
stepped up- and down-sweeps (``dynamics.timedomain.sweep.frequency_sweep``, the exact comb force) over
the resonance, and a check that they do what the region says — A: no jump and no pull-in; B: a jump
on some sweep, no pull-in; C: pull-in on exactly one sweep; D: on both. A jump is hysteresis: the
settled drive amplitudes of the up- and down-sweep differ by more than 2 % at some station. A B point
whose two folds are closer than two sweep steps cannot show it at this step and is counted as
unresolved, not as confirmed. Prints one table row per point and the counts.

Run: ``.venv/bin/python scripts/validate_engine.py [--points 50] [--device zhang2022] [--step 0.0025]
[--include OUT/disagreements.json]`` (the last adds the disagreeing points ``scripts/engine_agreement.py`` found)
(about 10–40 s per point on the project's 2-core machine).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from dynamics import GyroscopeModel, GyroscopeParameters  # noqa: E402
from dynamics.averaging.regions import classify_region  # noqa: E402
from dynamics.averaging.validity import REGION_WINDOW, averaging_problem  # noqa: E402
from dynamics.batch.engine import classify_regions  # noqa: E402
from dynamics.batch.ranges import voltage_range  # noqa: E402
from dynamics.timedomain.sweep import frequency_sweep  # noqa: E402

#: Expected (pulled in on the up-sweep or the down-sweep: how many) and whether a jump must occur.
EXPECTED = {"A": (0, False), "B": (0, True), "C": (1, None), "D": (2, None)}


def sweep_behaviour(model: GyroscopeModel, omega: np.ndarray) -> tuple[int, bool, list[str]]:
    """(number of RK4 sweeps that pull in, whether the two sweeps show hysteresis, notes)."""
    pulls, notes, amps = 0, [], {}
    for direction in ("up", "down"):
        s = frequency_sweep(model, omega, direction=direction, force_law="exact")
        if s.pulled_in:
            pulls += 1
            notes.append(f"{direction}: pull-in at {s.pull_in_Omega:.4f}")
        amps[direction] = dict(zip(np.round(s.Omega, 9), s.A_d_m))
    common = [w for w in amps["up"] if w in amps["down"]]
    diff = [abs(amps["up"][w] - amps["down"][w]) / max(amps["up"][w], amps["down"][w]) for w in common
            if np.isfinite(amps["up"][w]) and np.isfinite(amps["down"][w])]
    jumped = bool(diff) and max(diff) > 0.02
    if jumped:
        notes.append(f"hysteresis: up and down differ by up to {100 * max(diff):.0f} %")
    return pulls, jumped, notes


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=50, help="random points (default 50)")
    ap.add_argument("--device", default="zhang2022", help="shipped device or device file (its surrogate: --surrogate)")
    ap.add_argument("--surrogate", default="zhang2022", help="stiffness surrogate fitted for the device")
    ap.add_argument("--step", type=float, default=0.0025, help="Ω step of the RK4 sweeps (default 0.0025)")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--store", default=None, help="surrogate store holding --surrogate")
    ap.add_argument("--include", type=Path, default=None,
                    help="disagreements.json of scripts/engine_agreement.py: its points are checked too")
    args = ap.parse_args()
    if args.store:
        os.environ["GYROBEAM_STORE"] = args.store
    model = GyroscopeModel(GyroscopeParameters.from_device(args.device), args.surrogate)
    vr = voltage_range(model)
    rng = np.random.default_rng(args.seed)
    n = args.points
    th, T = rng.uniform(*vr.theta_deg, n), rng.uniform(*vr.temperature_K, n)
    lv = (np.log(vr.lo_V), np.log(vr.hi_V))
    vd, va = np.exp(rng.uniform(*lv, n)), np.exp(rng.uniform(*lv, n))
    if args.include is not None:
        extra = json.loads(args.include.read_text())["points"]
        vd, va, th, T = (np.concatenate([a, [p[key] for p in extra]])
                         for a, key in ((vd, "vd_V"), (va, "va_V"), (th, "theta_deg"), (T, "temperature_K")))
        print(f"{len(extra)} disagreeing points from {args.include} added to the {n} random ones")
        n += len(extra)
    res = classify_regions(model, vd_V=vd, va_V=va, theta_deg=th, temperature_K=T)
    lo, hi = max(REGION_WINDOW[0], 0.95), min(REGION_WINDOW[1], 1.15)
    omega = np.arange(lo, hi + 0.5 * args.step, args.step)
    print(f"device {args.device}, surrogate {model.stiffness_ref}: {n} points, RK4 sweeps over Omega {lo:g}-{hi:g} "
          f"step {args.step:g} (exact comb force)")
    print(f"{'vd_V':>8} {'va_V':>8} {'theta_deg':>9} {'T_K':>7} {'engine':>6} {'oracle':>6} {'rk_pull_ins':>11} "
          f"{'rk_jump':>7} {'confirmed':>10}  notes")
    confirmed = checked = disagreements = unresolved = 0
    for k in range(n):
        m = model.with_operating_point(vd_V=vd[k], va_V=va[k], theta_deg=th[k], temperature_K=T[k])
        oracle = "-" if averaging_problem(m) is not None else classify_region(m).region
        region = str(res.region[k])
        disagreements += oracle != region
        if region == "-":
            print(f"{vd[k]:8.3f} {va[k]:8.3f} {th[k]:9.3f} {T[k]:7.1f} {region:>6} {oracle:>6} {'':>11} {'':>7} "
                  f"{'n/a':>9}  {res.reason[k]}")
            continue
        pulls, jumped, notes = sweep_behaviour(m, omega)
        want_pulls, want_jump = EXPECTED[region]
        fold_gap = float(res.up_jump_Omega[k] - res.down_jump_Omega[k])
        if region == "B" and not jumped and pulls == 0 and abs(fold_gap) < 2 * args.step:
            verdict = "unresolved"
            notes.append(f"folds {abs(fold_gap):.2g} apart in Omega, under two steps")
            unresolved += 1
        else:
            ok = pulls == want_pulls and (want_jump is None or jumped == want_jump)
            verdict = str(ok)
            checked += 1
            confirmed += ok
        print(f"{vd[k]:8.3f} {va[k]:8.3f} {th[k]:9.3f} {T[k]:7.1f} {region:>6} {oracle:>6} {pulls:>11d} "
              f"{str(jumped):>7} {verdict:>10}  {'; '.join(notes)}", flush=True)
    print(f"confirmed by RK4: {confirmed}/{checked} resolved points ({unresolved} B points with folds closer than "
          f"two sweep steps); engine vs classify_region disagreements: {disagreements}/{n}")
    return 0 if confirmed == checked else 1


if __name__ == "__main__":
    raise SystemExit(main())
