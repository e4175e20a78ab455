"""Command line: ``python -m fem stiffness|calibrate`` (and ``campaign`` when fem.campaign provides it)."""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import math
import sys
from collections.abc import Sequence
from pathlib import Path

from fem.errors import FemError

__all__ = ["main"]

DEFAULT_CALIBRATION_PATH = Path("data/calibration/zhang2022_theta0_T300.json")


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def _load_calibration(path: Path | None):
    from fem.calibration import default_calibration, load_calibration

    return default_calibration() if path is None else load_calibration(path)


def _stiffness(args: argparse.Namespace) -> int:
    from fem.flexure import solve_flexure_units

    result, units = solve_flexure_units(args.theta, args.temperature, mesh=args.mesh,
                                        thermal_strain=args.thermal_strain, poisson_ratio=args.poisson_ratio,
                                        calibration=_load_calibration(args.calibration))
    if args.vtu is not None:
        from fem.vtu import write_flexure_vtu

        write_flexure_vtu(args.vtu, units)
    if args.json:
        print(json.dumps(result.to_dict()))
    else:
        print(f"theta = {result.theta_deg:g} deg, T = {result.temperature_K:g} K, E = {result.youngs_modulus_Pa:.6g} Pa, "
              f"nu = {result.poisson_ratio:g}, mesh = {args.mesh}, thermal strain = {result.thermal_strain}")
        print(f"K     = {result.K_N_per_m:.6g} N/m")
        print(f"Gamma = {result.Gamma_N_per_m3:.6g} N/m^3")
        print(f"fit RMS residual = {result.fit_rms_residual_N:.3g} N")
        print("x_um,force_N,newton_iterations")
        for x, F, it in zip(result.displacement_m, result.force_N, result.newton_iterations):
            print(f"{x * 1e6:g},{F:.9g},{it}")
        if args.vtu is not None:
            print(f"wrote {args.vtu}")
    return 0


def _calibrate(args: argparse.Namespace) -> int:
    from fem.calibrate import calibrate_supports

    def refuse_existing() -> None:
        if args.output.exists() and not args.overwrite:
            raise FemError(f"{args.output} exists; calibrations are written once. Pass --overwrite or a new path.")

    refuse_existing()  # before the fit (minutes on the default mesh), not after it
    cal = calibrate_supports(mesh=args.mesh, poisson_ratio=args.poisson_ratio)
    refuse_existing()  # the file may have appeared meanwhile
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(cal.to_dict(), indent=1) + "\n")
    print(args.output)
    return 0


def _register_campaign(sub) -> None:
    """Let fem.campaign (owned by the campaign engineer) add its subcommands, if it provides them."""
    try:
        module = importlib.import_module("fem.campaign._cli")
    except ModuleNotFoundError as err:
        if err.name not in ("fem.campaign", "fem.campaign._cli"):
            raise
        return
    module.add_subcommands(sub)


def build_parser() -> argparse.ArgumentParser:
    from fem.mesh import MESH_PRESETS
    from fem.material import DEFAULT_POISSON_RATIO

    parser = argparse.ArgumentParser(prog="python -m fem", description="3-D nonlinear FE stiffness of the "
                                     "DRIE-inclined flexure of Zhang et al. 2022.")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("stiffness", help="force-displacement curve and K, Gamma of the flexure system at (theta, T)")
    p.add_argument("--theta", type=_finite_float, required=True, help="sidewall inclination, degrees (>0 over-etch)")
    p.add_argument("--temperature", type=_finite_float, required=True, help="temperature, K (> 0)")
    p.add_argument("--mesh", choices=sorted(MESH_PRESETS), default="default", help="mesh preset (default: default)")
    p.add_argument("--poisson-ratio", type=_finite_float, default=DEFAULT_POISSON_RATIO,
                   help=f"isotropic Poisson ratio (default {DEFAULT_POISSON_RATIO})")
    p.add_argument("--thermal-strain", action="store_true", help="apply silicon thermal strain (reference 300 K)")
    p.add_argument("--calibration", type=Path, default=None,
                   help="calibration JSON (default: the packaged copy of data/calibration/zhang2022_theta0_T300.json)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--vtu", type=Path, default=None, help="write the deformed meshes at the last step (VTU)")
    p.set_defaults(func=_stiffness)

    c = sub.add_parser("calibrate", help="fit the support springs k_s, k_a at theta=0, T=300 K")
    c.add_argument("--mesh", choices=sorted(MESH_PRESETS), default="default")
    c.add_argument("--poisson-ratio", type=_finite_float, default=DEFAULT_POISSON_RATIO)
    c.add_argument("--output", type=Path, default=DEFAULT_CALIBRATION_PATH, help="where to write the JSON")
    c.add_argument("--overwrite", action="store_true", help="replace an existing calibration file")
    c.set_defaults(func=_calibrate)

    _register_campaign(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.verbose:
        logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(name)s: %(message)s")
    try:
        return args.func(args)
    except (FemError, OSError) as err:
        parser.exit(1, f"{parser.prog}: error: {err}\n")
