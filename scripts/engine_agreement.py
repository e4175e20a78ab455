"""The batched engine's regions against the continuation classifier on many random points of a device.

N random points (θ and T uniform over the device's process ranges, V_D and V_A log-uniform over its
valid voltage range, :mod:`dynamics.batch.ranges`) are classified by the engine
(:func:`dynamics.batch.classify_regions`) and, one by one, by ``classify_region`` (continuation plus
slow-flow jumps, the engine's independent oracle) on ``--workers`` processes. Printed: the agreement,
each disagreement with its distance to the oracle's region boundary (bisection along the four axis
directions in V_D and V_A, to 0.05/2⁸ V), and the largest relative difference of the up- and down-jump
frequencies where both classifiers find the same jump. The oracle's answers are appended to
``OUT/oracle.csv`` as they come, so an interrupted run resumes where it stopped; ``OUT/disagreements.json``
lists the disagreeing points for ``scripts/validate_engine.py --include`` (the RK4 check).

Run: ``.venv/bin/python scripts/engine_agreement.py --points 10000 --workers 2 --out out/agree-zhang2022``
(classify_region takes about 0.1–0.3 s a point on this project's 2-core machine: about 20 min per 10⁴
points on 2 workers.) For a device without a shipped surrogate pass ``--surrogate NAME@V --store DIR``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from dynamics import GyroscopeModel, GyroscopeParameters  # noqa: E402
from dynamics.averaging.regions import classify_region  # noqa: E402
from dynamics.averaging.validity import averaging_problem  # noqa: E402
from dynamics.batch.engine import classify_regions  # noqa: E402
from dynamics.batch.ranges import voltage_range  # noqa: E402

#: How far [V] from a disagreeing point a boundary of the oracle's map may lie (the issue's bound).
BOUNDARY_REACH_V = 0.05
#: Largest number of points per run (the oracle is ~0.2 s a point).
MAX_POINTS = 100_000

_MODEL: GyroscopeModel | None = None


def random_points(model: GyroscopeModel, n: int, seed: int) -> tuple[np.ndarray, ...]:
    """(V_D, V_A, θ, T) arrays of `n` points: θ, T uniform over the process ranges, voltages log-uniform; the
    first k points do not depend on `n`, so a run stopped early is a smaller run of the same points."""
    vr = voltage_range(model)
    u = np.random.default_rng(seed).uniform(size=(n, 4))      # row k is the same point for every n >= k
    lo, hi = np.array([np.log(vr.lo_V), np.log(vr.lo_V), vr.theta_deg[0], vr.temperature_K[0]]), \
        np.array([np.log(vr.hi_V), np.log(vr.hi_V), vr.theta_deg[1], vr.temperature_K[1]])
    x = lo + u * (hi - lo)
    return np.exp(x[:, 0]), np.exp(x[:, 1]), x[:, 2], x[:, 3]


def oracle(model: GyroscopeModel, vd: float, va: float, th: float, T: float) -> tuple[str, float, float]:
    """classify_region's (region, up-jump Ω, down-jump Ω) at one point; "-" outside the averaging's validity."""
    m = model.with_operating_point(vd_V=vd, va_V=va, theta_deg=th, temperature_K=T)
    if averaging_problem(m) is not None:
        return "-", math.nan, math.nan
    r = classify_region(m)
    return (r.region, math.nan if r.up_jump_Omega is None else r.up_jump_Omega,
            math.nan if r.down_jump_Omega is None else r.down_jump_Omega)


def boundary_distance_V(model: GyroscopeModel, vd: float, va: float, th: float, T: float, engine_region: str,
                        reach: float = BOUNDARY_REACH_V) -> float:
    """Distance [V] from (vd, va) to where the oracle's region becomes the engine's, by bisection along the
    four axis directions of (V_D, V_A) (inf if it is not within `reach`)."""
    best = math.inf
    for dvd, dva in ((reach, 0.0), (-reach, 0.0), (0.0, reach), (0.0, -reach)):
        if oracle(model, vd + dvd, va + dva, th, T)[0] != engine_region:
            continue
        lo, hi = 0.0, 1.0                 # the oracle differs from the engine at lo and agrees at hi
        for _ in range(8):
            mid = 0.5 * (lo + hi)
            if oracle(model, vd + mid * dvd, va + mid * dva, th, T)[0] == engine_region:
                hi = mid
            else:
                lo = mid
        best = min(best, hi * reach)
    return best


def _init(device: str, surrogate: str, store: str | None) -> None:
    global _MODEL
    _MODEL = _model(device, surrogate, store)


def _model(device: str, surrogate: str, store: str | None) -> GyroscopeModel:
    if store:
        os.environ["GYROBEAM_STORE"] = store
    return GyroscopeModel(GyroscopeParameters.from_device(device), surrogate)


def _work(job: tuple[int, float, float, float, float]) -> tuple[int, str, float, float, float]:
    k, vd, va, th, T = job
    assert _MODEL is not None
    t = time.perf_counter()
    region, up, down = oracle(_MODEL, vd, va, th, T)
    return k, region, up, down, time.perf_counter() - t


def _read_done(path: Path, header: list[str]) -> dict[int, tuple[str, float, float]]:
    if not path.exists():
        return {}
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    if not rows or rows[0] != header:
        raise SystemExit(f"{path} is not an oracle table of this script (header {rows[:1]}); use a new --out.")
    done = {}
    for row in rows[1:]:
        if len(row) == len(header):              # a line cut by an interrupted write is recomputed
            done[int(row[0])] = (row[1], float(row[2]), float(row[3]))
    return done


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=10_000, help=f"random points, 1 to {MAX_POINTS} (default 10000)")
    ap.add_argument("--device", default="zhang2022", help="shipped device name or device file")
    ap.add_argument("--surrogate", default="zhang2022", help="stiffness surrogate fitted for the device")
    ap.add_argument("--store", default=None, help="surrogate store holding --surrogate")
    ap.add_argument("--workers", type=int, default=2, help="oracle processes (default 2)")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--out", type=Path, required=True, help="folder for oracle.csv and disagreements.json")
    args = ap.parse_args()
    if not 1 <= args.points <= MAX_POINTS:
        ap.error(f"--points must be in [1, {MAX_POINTS}]; got {args.points}")
    if not 1 <= args.workers <= (os.cpu_count() or 1):
        ap.error(f"--workers must be in [1, {os.cpu_count()}] (this machine's cores); got {args.workers}")
    args.out.mkdir(parents=True, exist_ok=True)
    model = _model(args.device, args.surrogate, args.store)
    n = args.points
    vd, va, th, T = random_points(model, n, args.seed)
    t0 = time.perf_counter()
    res = classify_regions(model, vd_V=vd, va_V=va, theta_deg=th, temperature_K=T)
    t_engine = time.perf_counter() - t0
    print(f"device {args.device}, surrogate {model.stiffness_ref}, seed {args.seed}: {n} points; engine "
          f"{t_engine:.2f} s ({1e6 * t_engine / n:.1f} us per point)", flush=True)
    header = ["k", "oracle_region", "up_jump_Omega", "down_jump_Omega", "seconds"]
    run = {"device": args.device, "surrogate": model.stiffness_ref, "seed": args.seed}   # not n: points are prefix-stable
    run_file = args.out / "run.json"
    if run_file.exists() and json.loads(run_file.read_text()) != run:
        raise SystemExit(f"{args.out} holds another run ({run_file.read_text().strip()}); use a new --out.")
    run_file.write_text(json.dumps(run) + "\n")
    path = args.out / "oracle.csv"
    done = _read_done(path, header)
    todo = [(k, float(vd[k]), float(va[k]), float(th[k]), float(T[k])) for k in range(n) if k not in done]
    print(f"oracle: {len(done)} points on record in {path}, {len(todo)} to go on {args.workers} workers", flush=True)
    new_file = not path.exists()
    t1 = time.perf_counter()
    with path.open("a", newline="") as f:
        w = csv.writer(f)
        if new_file:
            w.writerow(header)
        with mp.Pool(args.workers, initializer=_init, initargs=(args.device, args.surrogate, args.store)) as pool:
            for i, (k, region, up, down, sec) in enumerate(pool.imap_unordered(_work, todo, chunksize=4), 1):
                w.writerow([k, region, repr(up), repr(down), f"{sec:.4f}"])
                f.flush()
                done[k] = (region, up, down)
                if i % 100 == 0 or i == len(todo):
                    el = time.perf_counter() - t1
                    print(f"\r  {i}/{len(todo)} oracle points, {el:.0f} s, ETA {el / i * (len(todo) - i):.0f} s",
                          end="", flush=True)
    print()
    oracle_region = np.array([done[k][0] for k in range(n)])      # every k < n is on record by now
    agree = oracle_region == res.region
    print(f"agreement: {int(agree.sum())}/{n} = {100 * agree.mean():.3f} % (goal >= 99.9 %)")
    for name, eng, col in (("up", res.up_jump_Omega, 1), ("down", res.down_jump_Omega, 2)):
        ora = np.array([done[k][col] for k in range(n)])
        both = agree & np.isfinite(eng) & np.isfinite(ora)
        rel = np.abs(eng[both] - ora[both]) / ora[both]
        print(f"{name}-jump Omega where both find it: {int(both.sum())} points, max relative difference "
              f"{float(rel.max()) if rel.size else float('nan'):.2e} (goal <= 1e-6)")
    rows = []
    for k in np.flatnonzero(~agree):
        d = boundary_distance_V(model, vd[k], va[k], th[k], T[k], str(res.region[k]))
        rows.append({"vd_V": float(vd[k]), "va_V": float(va[k]), "theta_deg": float(th[k]),
                     "temperature_K": float(T[k]), "engine": str(res.region[k]), "oracle": str(oracle_region[k]),
                     "boundary_distance_V": d if math.isfinite(d) else None})
        print(f"  disagreement at vd {vd[k]:.4f} V, va {va[k]:.4f} V, theta {th[k]:.4f} deg, T {T[k]:.1f} K: "
              f"engine {res.region[k]}, oracle {oracle_region[k]}; oracle boundary within "
              f"{'> %g' % BOUNDARY_REACH_V if not math.isfinite(d) else '%.4f' % d} V")
    far = [r for r in rows if r["boundary_distance_V"] is None]
    print(f"disagreements: {len(rows)}, of them farther than {BOUNDARY_REACH_V} V from a boundary: {len(far)}")
    (args.out / "disagreements.json").write_text(json.dumps({"device": args.device,
                                                             "surrogate": model.stiffness_ref,
                                                             "points": rows}, indent=1) + "\n")
    return 0 if agree.mean() >= 0.999 and not far else 1


if __name__ == "__main__":
    raise SystemExit(main())
