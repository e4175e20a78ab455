"""The ``yield`` subcommand: the yield of the device's process spread at one operating point, or a yield map."""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from typing import Any

import numpy as np

from dynamics.analysis.population import MAX_SAMPLES
from dynamics.analysis.wafer_yield import MAX_MAP_POINTS, yield_estimate, yield_map
from dynamics.cli.options import add_command, add_force_law_option, add_model_options, model_from_args
from dynamics.cli.output import CommandFailed, emit
from dynamics.errors import ParameterError
from dynamics.jsonio import json_ready
from gyrobase.cli import output_file
from gyrobase.device import load_device
from gyrobase.numbers import argparse_integer as integer
from gyrobase.numbers import argparse_number as number
from gyrobase.process import REGIONS

__all__ = ["add_subcommands"]

_MAX_MAP_SIDE = int(math.isqrt(MAX_MAP_POINTS))


class ProgressLine:
    """One updating line on stderr: chips done, the current yield and interval, the time left."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.start = time.perf_counter()
        self.width = 0

    def __call__(self, done: int, n_pass: int, lo: float, hi: float, eta_s: float) -> None:
        if not self.enabled:
            return
        text = (f"yield: {done} chips, {100 * n_pass / done:.2f} % [{100 * lo:.2f}, {100 * hi:.2f}] %, "
                f"{time.perf_counter() - self.start:.0f} s, about {eta_s:.0f} s left")
        sys.stderr.write("\r" + text.ljust(self.width))
        sys.stderr.flush()
        self.width = len(text)

    def close(self) -> None:
        if self.enabled and self.width:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _spec(args: argparse.Namespace, device: Any) -> Any:
    regions = None
    if args.allowed_regions is not None:
        regions = tuple(sorted(set(args.allowed_regions.upper().replace(",", ""))))
        if not regions or any(r not in REGIONS for r in regions):
            raise ParameterError(f"--allowed-regions must list regions from {''.join(REGIONS)}, e.g. AB; "
                                 f"got {args.allowed_regions!r}.")
    return device.spec.with_overrides(allowed_regions=regions, min_sensitivity_m_per_rad_s=args.min_sensitivity,
                                      max_nonlinearity=args.max_nonlinearity, max_output_change=args.max_output_change,
                                      max_frequency_split_Hz=args.max_frequency_split,
                                      min_voltage_margin_V=args.min_voltage_margin)


def _range(flag: str, pair: Any) -> tuple[float, float]:
    lo, hi = pair
    if not 0 < lo < hi:
        raise ParameterError(f"{flag} LO HI must satisfy 0 < LO < HI (volts); got {lo!r} {hi!r}.")
    return float(lo), float(hi)


def _cmd_yield(args: argparse.Namespace) -> None:
    device = load_device(args.device)
    spec = _spec(args, device)
    nominal_v = {"vd_V": args.vd if args.vd is not None else (args.vd_range[0] if args.vd_range else 1.0),
                 "va_V": args.va if args.va is not None else (args.va_range[0] if args.va_range else 1.0)}
    model = model_from_args(args, temperature_K=device.operating.reference_K, omega_z_rad_per_s=0.0, **nominal_v)
    progress = ProgressLine(args.progress or sys.stderr.isatty())
    mapping = args.vd_range is not None or args.va_range is not None
    result: Any
    try:
        if mapping:
            if args.vd_range is None or args.va_range is None:
                raise ParameterError("a yield map needs both --vd-range and --va-range.")
            if args.target_half_width is not None:
                raise ParameterError("a yield map takes --samples (one sample for every voltage pair), not "
                                     "--target-half-width.")
            vd = np.linspace(*_range("--vd-range", args.vd_range), args.points)
            va = np.linspace(*_range("--va-range", args.va_range), args.points)
            result = yield_map(model, device.spread, device.operating, spec, vd_V=vd, va_V=va,
                               n_samples=args.samples or 256, seed=args.seed, force_law=args.force_law,
                               scheduler=args.scheduler)
            data = json_ready(result.to_dict())      # a value a failing chip lacks is null
            if args.csv is not None:
                args.csv.parent.mkdir(parents=True, exist_ok=True)
                with open(args.csv, "w", newline="") as fh:
                    csv.writer(fh).writerows(result.csv_rows())
                data["csv"] = str(args.csv)
            if args.plot is not None:
                from dynamics.report.plots import save_figure
                from dynamics.report.yield_plot import yield_map_plot

                data["plot"] = str(save_figure(yield_map_plot(result), args.plot, dpi=120))
        else:
            if args.vd is None or args.va is None:
                raise ParameterError("give --vd and --va (one operating point) or --vd-range and --va-range (a map).")
            result = yield_estimate(model, device.spread, device.operating, spec, vd_V=args.vd, va_V=args.va,
                                    seed=args.seed, n_samples=args.samples, target_half_width=args.target_half_width,
                                    force_law=args.force_law, scheduler=args.scheduler, progress=progress)
            data = json_ready(result.to_dict())      # a value a failing chip lacks is null
    finally:
        progress.close()
    if args.json:
        emit(data, True, model)
    elif mapping:
        best = data["best"][0] if data["best"] else None
        print(f"yield map {len(data['vd_V'])} x {len(data['va_V'])} over {data['n_samples']} chips: best "
              + (f"{100 * best['yield']:.1f} % [{100 * best['ci_low']:.1f}, {100 * best['ci_high']:.1f}] at V_D = "
                 f"{best['vd_V']:g} V, V_A = {best['va_V']:g} V" if best else "none (no chip passes anywhere)"))
    else:
        fails = ", ".join(f"{k} {v}" for k, v in data["failures"].items())
        top = data["ranking"][0] if data["ranking"] else None
        print(f"yield = {100 * data['yield']:.2f} % [{100 * data['ci_low']:.2f}, {100 * data['ci_high']:.2f}] % "
              f"(95 %, {data['n_samples']} chips, seed {data['seed']}); failures: {fails}"
              + (f"; drives the failures: {top['parameter']} (eta2 {top['eta2']:.3f})" if top else ""))
    if mapping and not data["best"]:
        raise CommandFailed("no chip passes the spec at any voltage pair of the map")


def add_subcommands(sub: Any) -> None:
    """Register ``yield``."""
    p = add_command(sub, "yield", "yield of the device's process spread: pass fraction with a Wilson 95 percent interval, failures "
                                  "by spec, worst chips, which parameter drives the failures; or a (V_D, V_A) yield map",
                    details="Chips are drawn from the device's [process.spread] by scrambled Sobol' sampling (same "
                            "--seed, same answer); a chip passes when it meets every spec ([spec], overridden by the "
                            "flags below) at every [process.operating] temperature, driven at its own drive frequency "
                            "at the reference temperature. Yields are fractions (dimensionless), S in m/(rad/s).",
                    example="yield --device mywafer.toml --vd 30 --va 10 --target-half-width 0.01 --json",
                    expected_time="seconds to minutes: it grows with chips x temperatures (x voltage pairs for a map)")
    p.add_argument("--vd", type=number("--vd"), default=None,
                   help="DC bias V_D in volts, > 0, of the one operating point (default: none; a map takes --vd-range)")
    p.add_argument("--va", type=number("--va"), default=None,
                   help="AC drive amplitude V_A in volts, > 0, of the one operating point (default: none; a map "
                        "takes --va-range)")
    add_model_options(p, vd=False, va=False, temperature=False, omega_z=False,
                      theta_help="nominal inclination θ in degrees where [process.spread] does not spread it")
    add_force_law_option(p, default="taylor", help="averaged forces: sextic Taylor (the paper's) or exact")
    p.add_argument("--samples", type=integer("--samples", 1, MAX_SAMPLES), default=None,
                   help=f"number of chips, 1 to {MAX_SAMPLES} (default: the stopping rule at --target-half-width 0.01; "
                        "256 for a map)")
    p.add_argument("--target-half-width", type=number("--target-half-width"), default=None,
                   help="double the sample until the Wilson 95 %% half-width is at most this, in (0, 0.5) "
                        "(default: 0.01 unless --samples)")
    p.add_argument("--seed", type=integer("--seed", 0, 2**31 - 1), default=0,
                   help=f"seed of the Sobol' scrambling, 0 to {2**31 - 1}")
    p.add_argument("--allowed-regions", default=None, metavar="REGIONS",
                   help="regions a chip may be in, e.g. AB (default: [spec] allowed_regions, else A and B)")
    p.add_argument("--min-sensitivity", type=number("--min-sensitivity"), default=None, metavar="M_PER_RAD_S",
                   help="least sensitivity S in m/(rad/s) (default: [spec] min_sensitivity_m_per_rad_s, else none)")
    p.add_argument("--max-nonlinearity", type=number("--max-nonlinearity"), default=None, metavar="FRACTION",
                   help="largest delta_NL, a fraction (default: [spec] max_nonlinearity, else none)")
    p.add_argument("--max-output-change", type=number("--max-output-change"), default=None, metavar="FRACTION",
                   help="largest |A_s(T)/A_s(reference) - 1| at full-scale rate, a fraction (default: [spec], else none)")
    p.add_argument("--max-frequency-split", type=number("--max-frequency-split"), default=None, metavar="HZ",
                   help="largest |f_sense - f_drive| in Hz (default: [spec] max_frequency_split_Hz, else none)")
    p.add_argument("--min-voltage-margin", type=number("--min-voltage-margin"), default=None, metavar="V",
                   help="least distance in V to a region outside the allowed ones (default: [spec], else none)")
    p.add_argument("--vd-range", type=number("--vd-range"), nargs=2, default=None, metavar=("LO", "HI"),
                   help="a yield map: V_D grid range in volts, 0 < LO < HI (default: no map)")
    p.add_argument("--va-range", type=number("--va-range"), nargs=2, default=None, metavar=("LO", "HI"),
                   help="a yield map: V_A grid range in volts, 0 < LO < HI (default: no map)")
    p.add_argument("--points", type=integer("--points", 2, _MAX_MAP_SIDE), default=10,
                   help=f"map grid points per axis, 2 to {_MAX_MAP_SIDE}")
    p.add_argument("--plot", type=output_file, default=None, metavar="PNG", help="save the yield-map figure (default: none)")
    p.add_argument("--csv", type=output_file, default=None, metavar="CSV", help="save the yield map as CSV (default: none)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="Dask scheduler address (tcp://host:8786): chip chunks run there, same results (default: local)")
    p.add_argument("--progress", action="store_true",
                   help="show the updating progress line even when stderr is not a terminal (default: only on a terminal)")
    p.add_argument("--json", action="store_true", help="print the full result as JSON (default: one line)")
    p.set_defaults(func=_cmd_yield)
