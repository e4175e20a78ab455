"""Wall time of the fast test suite in one process (``-n 0``) and on every core (``-n auto``, the default).

The two runs alternate, `--repeats` times each, in one invocation, so both see the same machine; the
medians and their ratio are printed, with the load average before and after (a loaded machine inflates
both). The unit tier (``-m unit -n 0``) is timed the same way. Extra arguments after ``--`` go to pytest
(e.g. ``-- tests/dynamics`` for one folder).

    .venv/bin/python benchmarks/bench_test_suite.py --repeats 1
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(args: list[str]) -> tuple[float, str]:
    """(wall time [s], pytest's closing line) of one pytest run from the checkout."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    started = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *args], cwd=ROOT,
                          env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - started
    lines = proc.stdout.strip().splitlines()
    if proc.returncode != 0:
        raise SystemExit(f"pytest {' '.join(args)} exited {proc.returncode}: {lines[-1] if lines else proc.stderr[-500:]}")
    return seconds, lines[-1] if lines else ""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1, help="runs of each variant (1 to 5; default 1)")
    parser.add_argument("pytest_args", nargs="*", help="after --: passed to every pytest run")
    args = parser.parse_args()
    if not 1 <= args.repeats <= 5:
        parser.error(f"--repeats must be 1 to 5; got {args.repeats}")
    variants = {"serial (-n 0)": ["-n", "0"], "xdist (-n auto)": [], "unit tier (-m unit -n 0)": ["-m", "unit", "-n", "0"]}
    times: dict[str, list[float]] = {name: [] for name in variants}
    print(f"load average before: {os.getloadavg()[0]:.2f} (1 min), cores: {os.cpu_count()}")
    for _ in range(args.repeats):
        for name, extra in variants.items():
            seconds, closing = _run([*extra, *args.pytest_args])
            times[name].append(seconds)
            print(f"  {name}: {seconds:.1f} s  ({closing})", flush=True)
    print(f"load average after: {os.getloadavg()[0]:.2f} (1 min)")
    med = {name: statistics.median(v) for name, v in times.items()}
    for name, value in med.items():
        print(f"median_wall_s[{name}] = {value:.1f}")
    print(f"ratio serial/xdist = {med['serial (-n 0)'] / med['xdist (-n auto)']:.2f}")


if __name__ == "__main__":
    main()
