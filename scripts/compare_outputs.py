"""Golden comparison of two checkouts: the same ``--json`` commands run in each, every shared number compared.

A refactor that should change no result is checked by running the README's commands in the checkout
before it and in this one, each with its own venv (``DIR/.venv/bin/python``), and comparing every number
present in both answers (relative difference, 0 when equal). Keys only one side has are listed, not
compared; ``wall_s`` (a timing) and ``residual_norm_N`` (Newton's final residual, 1e-13 to 1e-11 N of
round-off) are skipped.

    git worktree add /tmp/gyrobeam-before REV
    (cd /tmp/gyrobeam-before && python3 -m venv .venv && .venv/bin/python -m pip install -q -e .)
    .venv/bin/python scripts/compare_outputs.py --before /tmp/gyrobeam-before [--tolerance 1e-9] [--report]

``--report`` also runs the full ``dynamics report`` in both (a few minutes each) and compares its
``values.json`` and every claim's verdict.

Exit status 1 when a number differs by more than ``--tolerance`` (relative) or a command fails.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

#: The README's --json commands (as of the dynamics layering), run unchanged in both checkouts.
COMMANDS = [
    "fem stiffness --theta 1.0 --temperature 300 --json",
    "fem stiffness --theta -2 --temperature 240 --json",
    "fem stiffness --theta 2 --temperature 360 --json",
    "surrogate eval fem-paper@1 --theta 1 --temperature 330 --json",
    "surrogate compare fem-paper@1 --against zhang2022 --json",
    "dynamics pull-in --vd 30 --theta 0 --json",
    "dynamics sweep --vd 30 --va 10 --theta 0 --omega-from 0.95 --omega-to 1.1 --points 200 --direction up --json",
    "dynamics response --vd 30 --va 10 --theta 0 --json",
    "dynamics region --vd 30 --va 30 --theta 0 --json",
    "dynamics transition-sets --theta 0 --json",
    "dynamics sensitivity --vd 15 --va 15 --theta 1 --surrogate fem-paper@1 --json",
    "dynamics temperature-stability --vd 30 --va 10 --theta 0 --json",
]
SKIPPED_KEYS = {"wall_s", "residual_norm_N"}
REPORT = "dynamics report (values.json, claim verdicts)"


class Comparison:
    """What two JSON documents share and where they differ."""

    def __init__(self) -> None:
        self.numbers: list[tuple[str, float]] = []   # (path, relative difference)
        self.only_before: list[str] = []
        self.only_after: list[str] = []
        self.differ: list[str] = []                   # non-numeric values or shapes that differ

    def walk(self, a: Any, b: Any, path: str = "") -> None:
        if isinstance(a, dict) and isinstance(b, dict):
            for key in sorted(a.keys() | b.keys()):
                if key in SKIPPED_KEYS:
                    continue
                if key in a and key in b:
                    self.walk(a[key], b[key], f"{path}.{key}")
                else:
                    (self.only_before if key in a else self.only_after).append(f"{path}.{key}")
        elif isinstance(a, list) and isinstance(b, list):
            if len(a) != len(b):
                self.differ.append(f"{path}: length {len(a)} vs {len(b)}")
            for i, (x, y) in enumerate(zip(a, b)):
                self.walk(x, y, f"{path}[{i}]")
        elif _is_number(a) and _is_number(b):
            self.numbers.append((path, 0.0 if a == b else abs(a - b) / max(abs(a), abs(b))))
        elif type(a) is not type(b) or a != b:   # True and 1 are equal in Python, not here
            self.differ.append(f"{path}: {a!r} vs {b!r}")

    def worst(self) -> tuple[str, float]:
        return max(self.numbers, key=lambda n: n[1]) if self.numbers else ("-", 0.0)


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _python_m(tree: Path, args: list[str], timeout_s: float) -> str:
    """The stdout of ``python -m ARGS`` in `tree` with its own venv."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    proc = subprocess.run([str(tree / ".venv" / "bin" / "python"), "-m", *args], cwd=tree, env=env,
                          capture_output=True, text=True, timeout=timeout_s)
    if proc.returncode:
        raise RuntimeError(f"{tree}: python -m {' '.join(args)}: exit {proc.returncode}: "
                           f"{proc.stderr.strip().splitlines()[-1:]}")
    return proc.stdout


def run_report(tree: Path, out: Path, timeout_s: float) -> dict[str, Any]:
    """The full report written by `tree` into `out`: its ``values.json`` and each claim's verdict (the
    claims' notes, creation time and commit are prose and provenance, expected to change)."""
    _python_m(tree, ["dynamics", "report", "--out", str(out)], timeout_s)
    claims = json.loads((out / "claims.json").read_text())["claims"]
    return {"values": json.loads((out / "values.json").read_text()),
            "verdicts": {str(c["number"]): c["verdict"] for c in claims}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", type=Path, required=True, help="the other checkout, with its own .venv")
    ap.add_argument("--after", type=Path, default=Path(__file__).resolve().parents[1],
                    help="this checkout (default: the one holding this script)")
    ap.add_argument("--tolerance", type=float, default=1e-9,
                    help="largest relative difference accepted (default 1e-9, the solver's rtol)")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per command (default 600)")
    ap.add_argument("--report", action="store_true", help="also compare the full report's values and claims")
    args = ap.parse_args(argv)
    failed = False
    print("| command | numbers compared | max rel. diff | at | keys only before | keys only after |")
    print("|---|---|---|---|---|---|")
    tmp = Path(tempfile.mkdtemp(prefix="compare-report-")) if args.report else None

    def answer(tree: Path, side: str, command: str) -> Any:
        if command == REPORT:
            assert tmp is not None
            return run_report(tree, tmp / side, 4 * args.timeout)
        return json.loads(_python_m(tree, command.split(), args.timeout))

    for command in COMMANDS + ([REPORT] if args.report else []):
        try:
            before, after = answer(args.before, "before", command), answer(args.after, "after", command)
        except (RuntimeError, subprocess.TimeoutExpired, json.JSONDecodeError, OSError) as exc:
            print(f"| `{command}` | failed: {exc} | | | | |")
            failed = True
            continue
        c = Comparison()
        c.walk(before, after)
        path, worst = c.worst()
        failed |= worst > args.tolerance or bool(c.differ)
        print(f"| `{command}` | {len(c.numbers)} | {worst:.1e} | `{path}` | {', '.join(c.only_before) or '-'} | "
              f"{', '.join(c.only_after) or '-'} |")
        for line in c.differ[:10]:
            print(f"|   differs: {line} | | | | | |")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
