"""The ``report`` subcommand: Figs. 6–24 as PNG and the 27-claim table."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from gyrobase.cli import output_dir

from dynamics.cli.options import add_command, add_model_options, model_from_args
from dynamics.cli.output import CommandFailed, emit, show_progress
from dynamics.core.model import GyroscopeParameters
from dynamics.errors import ParameterError
import dynamics.report
from dynamics.averaging import transition
from dynamics.report.build import build_report
from dynamics.report.figures import REPORT_FIGURES

__all__ = ["add_subcommands"]

#: Most surrogates ``--compare`` tabulates (the headline conclusions are recomputed for each).
MAX_COMPARE = 8


#: The device the report reproduces: the paper's gyroscope.
PAPER_DEVICE = "zhang2022"


def _cmd_report(args: argparse.Namespace) -> None:
    device = GyroscopeParameters.from_device(args.device).device
    if device.name != PAPER_DEVICE:
        raise ParameterError(f"report reproduces the paper's figures and claims for device {PAPER_DEVICE!r} only; for "
                             f"device {device.name!r} run python -m dynamics datasheet --device {args.device} "
                             "--surrogate REF --out DIR")
    if args.compare is not None and len(args.compare) > MAX_COMPARE:
        raise ParameterError(f"--compare takes at most {MAX_COMPARE} surrogate references; got {len(args.compare)}.")
    model = model_from_args(args)
    # each step with its time, and inside the long ones
    with show_progress(dynamics.report, transition, verbose=getattr(args, "verbose", False)):
        res = build_report(args.out, model, fast=args.fast, only=args.only, compare=list(args.compare or []),
                           store=args.store)
    if args.json:
        emit(res, True)
    else:
        for fid, s in res["figures"].items():
            print(f"{fid}: {s['status']}" + (f" ({s.get('reason')})" if s["status"] != "ok" else
                                              f" -> {', '.join(s.get('paths', []))}"))
        print(f"claims: {res['summary']}  -> {res['claims_md']}")
        if "comparison_md" in res:
            print(f"comparison -> {res['comparison_md']}")
    failed = [fid for fid, s in res["figures"].items() if s["status"] == "failed"]
    if failed:
        raise CommandFailed(f"figure(s) {', '.join(failed)} failed (reasons in {Path(args.out) / 'figures.json'})")


def add_subcommands(sub: Any) -> None:
    """Register ``report``."""
    p = add_command(sub, "report", "regenerate the paper's Figs. 6-24 as PNG and the 27-claim table",
                    details="The paper's reproduction, for its device zhang2022 (any other device: the datasheet "
                            "subcommand). V_E is the paper's name for equal drive voltages, V_D = V_A = V_E. "
                            "Computes every number a claim of the paper needs, draws the figures and writes "
                            "claims.md / claims.json, values.json and figures.json (with each step's time) to "
                            "--out. Each step is logged on stderr with its time as it runs.",
                    example="report --out out/report --fast",
                    expected_time="about 70 s for the full report, 35 s with --fast")
    p.add_argument("--out", type=output_dir, required=True, help="output directory; required")
    add_model_options(p, vd=False, va=False, theta=False, temperature=False, omega_z=False, freeze=False,
                      extrapolate=False)
    p.add_argument("--fast", action="store_true",
                   help="coarse demo subset without the transition sets (default: the full report)")
    p.add_argument("--compare", nargs="*", default=None, metavar="REF",
                   help=f"also tabulate headline conclusions for these surrogates, at most {MAX_COMPARE} "
                        "(comparison.md; default: none)")
    p.add_argument("--only", nargs="+", default=None, metavar="FIG", choices=[f[0] for f in REPORT_FIGURES],
                   help=f"restrict to these figure ids, from {', '.join(f[0] for f in REPORT_FIGURES)} (default: all)")
    p.add_argument("--json", action="store_true", help="print the result summary as JSON (default: text)")
    p.set_defaults(func=_cmd_report)
