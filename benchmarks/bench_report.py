"""The full paper report (``dynamics report``) of this checkout beside an earlier one's, in one run.

Each checkout writes the whole report (Figs. 6–24 and the 27 claims) into a fresh folder with its own
``.venv``; printed: each wall time (and the ratio), every step's time from this checkout's
``figures.json``, whether the 27 claim verdicts are the same, and the largest
relative difference over the numbers of ``values.json`` (``scripts/compare_outputs.py``'s comparison).
The goal of the batched engine's round: the report in ≤ 60 s on the project's 2-core machine.

    git worktree add /tmp/gyrobeam-before REV
    (cd /tmp/gyrobeam-before && python3 -m venv .venv && .venv/bin/python -m pip install -q -e .)
    .venv/bin/python benchmarks/bench_report.py --before /tmp/gyrobeam-before

Without ``--before`` only this checkout's report is timed.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("compare_outputs", ROOT / "scripts" / "compare_outputs.py")
assert _spec is not None and _spec.loader is not None
compare_outputs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(compare_outputs)


def timed_report(tree: Path, out: Path, timeout_s: float) -> tuple[float, dict]:
    t0 = time.perf_counter()
    result = compare_outputs.run_report(tree, out, timeout_s)
    return time.perf_counter() - t0, result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", type=Path, default=None, help="an earlier checkout with its own .venv")
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds per report (default 3600)")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench-report-"))
    print(f"load average at the start: {os.getloadavg()[0]:.1f} (2-core machine)")
    t_after, after = timed_report(ROOT, tmp / "after", args.timeout)
    print(f"this checkout: full report in {t_after:.1f} s (goal <= 60 s)")
    record = json.loads((tmp / "after" / "figures.json").read_text())
    for part in ("computations", "figures"):
        print(f"  {part}: " + ", ".join(f"{k} {v.get('seconds', v.get('status'))} s"
                                        for k, v in record.get(part, {}).items()))
    if args.before is None:
        return 0
    t_before, before = timed_report(args.before, tmp / "before", args.timeout)
    print(f"before ({args.before}): full report in {t_before:.1f} s; ratio before/after {t_before / t_after:.1f}x")
    same = before["verdicts"] == after["verdicts"]
    print(f"claim verdicts: {len(after['verdicts'])} claims, "
          + ("all the same" if same else "DIFFER: " + ", ".join(
              f"{k}: {before['verdicts'].get(k)} -> {after['verdicts'].get(k)}"
              for k in sorted(before["verdicts"].keys() | after["verdicts"].keys(), key=int)
              if before["verdicts"].get(k) != after["verdicts"].get(k))))
    c = compare_outputs.Comparison()
    c.walk(before["values"], after["values"])
    path, worst = c.worst()
    print(f"values.json: {len(c.numbers)} numbers, largest relative difference {worst:.1e} at {path}; "
          f"keys only before {c.only_before or '-'}, only after {c.only_after or '-'}")
    print(f"load average at the end: {os.getloadavg()[0]:.1f}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
