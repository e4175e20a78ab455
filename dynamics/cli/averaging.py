"""Averaging subcommands: ``response``, ``averaging-figures``, ``region``, ``transition-sets``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from gyrobase.cli import output_dir, output_file
from gyrobase.numbers import argparse_integer as integer
from gyrobase.numbers import argparse_number as number

from dynamics.averaging import transition as transition_module
from dynamics.averaging.regions import USABLE_REGIONS, classify_region, verdict
from dynamics.averaging.response import frequency_response
from dynamics.averaging.validity import EPSILON_MAX, OMEGA_WINDOW, REGION_WINDOW, check_omega_window
from dynamics.cli.options import add_command, add_force_law_option, add_model_options, model_from_args
from dynamics.cli.output import emit, figure_title, inputs_text, region_verdict, show_progress
from dynamics.core.model import GyroscopeModel
from dynamics.errors import DynamicsError
from dynamics.timedomain.sweep import MAX_STATIONS

__all__ = ["add_subcommands"]

_WINDOW = f"[{OMEGA_WINDOW[0]:.4f}, {OMEGA_WINDOW[1]:.4f}]"
_VALIDITY = (f"The averaging holds for Omega in {_WINDOW} = [1/sqrt 2, sqrt 2] and small dimensionless forcing, "
             f"comb stiffness, damping and Coriolis drive (each <= {EPSILON_MAX:g}); outside, or when the drive "
             "pulls in at the peak of its AC voltage, the command refuses in one line.")
#: Most RK stations per sweep of averaging-figures (Fig. 14: two sweeps at each of four points).
MAX_FIGURE_RK_POINTS = 500


def _window(args: argparse.Namespace) -> tuple[float, float]:
    """(--omega-from, --omega-to), checked against the averaging's window and naming the flags."""
    if not args.omega_from < args.omega_to:
        raise DynamicsError(f"--omega-from must be < --omega-to; got {args.omega_from!r} >= {args.omega_to!r}.")
    check_omega_window(args.omega_from, args.omega_to, names={"lo": "--omega-from", "hi": "--omega-to"})
    return args.omega_from, args.omega_to


def _cmd_response(args: argparse.Namespace) -> None:
    window = _window(args)
    if args.rk_points == 1:
        raise DynamicsError(f"--rk-points must be 0 (no RK sweeps) or 2 to {MAX_STATIONS}; got 1.")
    model = model_from_args(args)
    resp = frequency_response(model, window=window, force_law=args.force_law,
                              multistart=not args.no_multistart)
    data = resp.to_dict()
    data["model"] = {k: v for k, v in model.to_dict().items() if k != "params"}
    data["region_verdict"] = region_verdict(model, args.force_law)
    sweeps = []
    if args.rk_points:
        from dynamics.timedomain.sweep import frequency_sweep

        omega = np.linspace(window[0], window[1], args.rk_points)
        for direction in ("up", "down"):
            sweeps.append(frequency_sweep(model, omega, direction=direction))
        data["rk_sweeps"] = [s.to_dict() for s in sweeps]
    if args.plot is not None:
        from dynamics.report.plots import response_plot, save_figure

        save_figure(response_plot(resp, sweeps, title=figure_title(
            model, f"V_D={args.vd:g} V, V_A={args.va:g} V, θ={args.theta:g}°, f_x = {model.f_x_Hz:.6g} Hz "
                   f"(region {data['region_verdict']['region'] or '-'})")), args.plot)
        data["plot"] = str(args.plot)
    if args.json:
        emit(data, True, model)
        return
    print(data["region_verdict"]["verdict"])
    print(inputs_text(model))
    print(f"pull-in amplitude: {data['pull_in_amplitude_m'] * 1e6:.3f} um; {resp.message}")
    for k, b in enumerate(resp.branches):
        print(f"branch {k}: Omega (dimensionless) {b.Omega.min():.5f}..{b.Omega.max():.5f}, max A_d "
              f"{b.A_d.max() * resp.x0_m * 1e6:.3f} um, max A_s {b.A_s.max() * resp.x0_m * 1e6:.3f} um, "
              f"{int((~b.stable).sum())}/{len(b.stable)} points unstable")
    for f in data["folds"]:
        print(f"fold ({f['kind']}) at Omega={f['Omega']:.6f}: A_d={f['A_d_m'] * 1e6:.3f} um, "
              f"A_s={f['A_s_m'] * 1e6:.3f} um")


def _cmd_averaging_figures(args: argparse.Namespace) -> None:
    from dynamics.report.figures import write_averaging_figures

    if args.rk_points == 1:
        raise DynamicsError(f"--rk-points must be 0 (no RK sweeps) or 2 to {MAX_FIGURE_RK_POINTS}; got 1.")
    model = model_from_args(args)
    with show_progress(transition_module, verbose=getattr(args, "verbose", False)):   # progress of the transition sets
        paths = write_averaging_figures(Path(args.out), model, rk_points=args.rk_points, sets=not args.no_sets)
    for path in paths:
        print(path)


def _cmd_region(args: argparse.Namespace) -> None:
    window = _window(args)
    model = model_from_args(args)
    res = classify_region(model, window=window, force_law=args.force_law)
    data = res.to_dict()
    data.update(vd_V=model.vd_V, va_V=model.va_V, theta_deg=model.theta_deg, temperature_K=model.temperature_K,
                omega_z_rad_per_s=model.omega_z_rad_per_s, force_factor=model.params.force_factor,
                usable=res.region in USABLE_REGIONS)
    if args.json:
        emit(data, True, model)
        return
    print(verdict(res.region))
    print(f"curve topology {res.topology}; pull-in on the up-sweep: {res.pulled_in_up}, on the down-sweep: "
          f"{res.pulled_in_down}")
    print(inputs_text(model))
    print(f"drive folds at Omega (dimensionless) = {', '.join(f'{w:.5f}' for w in res.fold_Omega) or 'none'}; "
          f"max A_d = {res.max_A_d_m * 1e6:.3f} um; pull-in amplitude {res.pull_in_amplitude_m * 1e6:.3f} um")


def _cmd_transition_sets(args: argparse.Namespace) -> None:
    from dynamics.averaging.transition import transition_sets
    from dynamics.batch import boundaries

    from dynamics.batch.ranges import voltage_range

    model = model_from_args(args, vd_V=30.0, va_V=30.0)
    v_max = model.max_voltage_V
    device_range = voltage_range(model)
    vd_min = device_range.lo_V if args.vd_min is None else args.vd_min
    vd_max = device_range.hi_V if args.vd_max is None else args.vd_max
    if not 0 < vd_min < vd_max <= v_max:
        raise DynamicsError(f"--vd-min and --vd-max must satisfy 0 < --vd-min < --vd-max <= {v_max:.4g} V (the "
                            f"breakdown voltage of the finger gap); got {vd_min!r}, {vd_max!r}.")
    engine = args.method == "engine"
    solve = boundaries.transition_sets_engine if engine else transition_sets
    with show_progress(boundaries if engine else transition_module,   # progress: the map or the ray, then each set
                       verbose=getattr(args, "verbose", False)):
        sets = solve(model, vd_range_V=(vd_min, vd_max), va_max_V=min(device_range.hi_V, v_max),
                     force_law=args.force_law)
    data = sets.to_dict()
    if args.plot is not None:
        from dynamics.report.plots import save_figure, transition_sets_plot

        save_figure(transition_sets_plot(sets, title=figure_title(
            model, f"θ={args.theta:g}°, N factor {model.params.force_factor:g}"),
            points=_labelled_points(model, vd_min, vd_max, args.force_law)), args.plot)
        data["plot"] = str(args.plot)
    if args.json:
        emit(data, True, model)
        return
    print(sets.message)
    for c in sets.curves:
        print(f"{c.kind}: {len(c.vd_V)} points, V_D {c.vd_V.min():.2f}..{c.vd_V.max():.2f} V, "
              f"V_A {c.va_V.min():.2f}..{c.va_V.max():.2f} V, ends {c.end_reasons}")


#: Points on the ray V_A = V_D labelled with their region in the transition-sets plot.
LABELLED_POINTS = 5


def _labelled_points(model: GyroscopeModel, vd_min: float, vd_max: float,
                     force_law: str) -> list[tuple[float, float, str]]:
    """Points on V_A = V_D spread geometrically over the plotted V_D range, each labelled with the region the
    batched engine finds there for this device ("-" where the averaging does not hold or V_D + V_A is above
    the breakdown voltage)."""
    from dynamics.batch.engine import classify_regions

    v = np.geomspace(vd_min, vd_max, LABELLED_POINTS + 2)[1:-1]
    regions = np.full(v.size, "-", dtype="<U1")
    fits = 2.0 * v <= model.max_voltage_V
    if np.any(fits):
        regions[fits] = classify_regions(model, vd_V=v[fits], va_V=v[fits], force_law=force_law).region
    return [(float(a), float(a), str(r)) for a, r in zip(v, regions)]


def add_subcommands(sub: Any) -> None:
    """Register ``response``, ``averaging-figures``, ``region`` and ``transition-sets``."""
    p = add_command(sub, "response", "frequency response by continuation of the slow flow (branches, stability, "
                                     "folds; amplitudes in metres)",
                    details="Continues the averaged equations (27)-(28) in Omega from both window ends, "
                            "searches detached branches (multistart), and locates folds; branches end at the "
                            f"pull-in amplitude X_p. {_VALIDITY}",
                    example="response --vd 30 --va 10 --theta 0 --json --plot out/response.png",
                    expected_time="about 1 s (2 s with --rk-points 60)")
    add_model_options(p)
    p.add_argument("--omega-from", type=number("--omega-from"), default=0.9,
                   help=f"lowest Ω = ω/ω_x (dimensionless), in {_WINDOW}")
    p.add_argument("--omega-to", type=number("--omega-to"), default=1.15,
                   help=f"highest Ω (dimensionless), in {_WINDOW}")
    add_force_law_option(p, default="taylor",
                         help="forces averaged: Taylor eq. (24) = paper's (27)-(28), or exact eq. (19)")
    p.add_argument("--no-multistart", action="store_true",
                   help="skip the search for detached branches (default: search)")
    p.add_argument("--rk-points", type=integer("--rk-points", 0, MAX_STATIONS), default=0, metavar="N",
                   help=f"also run RK4 up and down sweeps with N stations for comparison, 0 (none) or 2 to "
                        f"{MAX_STATIONS}")
    p.add_argument("--json", action="store_true", help="print JSON (default: a summary)")
    p.add_argument("--plot", type=output_file, default=None, metavar="PNG", help="also save a plot (default: none)")
    p.set_defaults(func=_cmd_response)

    p = add_command(sub, "averaging-figures", "write Figs. 11, 12, 14, 15 analogues (slow flow, RK overlay, sets)",
                    details="Frequency responses at the paper's operating points, RK4 sweeps over them and the "
                            "transition sets at theta = 0.",
                    example="averaging-figures --out out/figs --rk-points 40",
                    expected_time="about 15 s (about 8 s with --no-sets)")
    p.add_argument("--out", type=output_dir, default=Path("figures"), help="output directory")
    add_model_options(p, vd=False, va=False, theta=False, temperature=False, omega_z=False, freeze=False,
                      extrapolate=False)
    p.add_argument("--rk-points", type=integer("--rk-points", 0, MAX_FIGURE_RK_POINTS), default=60,
                   help=f"RK stations per sweep for Fig. 14, 0 (none) or 2 to {MAX_FIGURE_RK_POINTS}")
    p.add_argument("--no-sets", action="store_true",
                   help="skip the transition sets, a few seconds of the run (default: draw them)")
    p.set_defaults(func=_cmd_averaging_figures)

    p = add_command(sub, "region", "classify an operating point into regions A-D (Fig. 12)",
                    details="A: unique response; B: hysteresis, no pull-in; C: one sweep pulls in; D: both "
                            "sweeps pull in (the up- and down-sweeps' jumps followed in slow time from the folds of "
                            f"the continued drive response over the Omega window; the curve's topology is printed "
                            f"too). {_VALIDITY}",
                    example="region --vd 30 --va 30 --theta 0 --json")
    add_model_options(p)
    p.add_argument("--omega-from", type=number("--omega-from"), default=REGION_WINDOW[0],
                   help=f"lowest Ω = ω/ω_x (dimensionless) of the analysed window, in {_WINDOW}")
    p.add_argument("--omega-to", type=number("--omega-to"), default=REGION_WINDOW[1],
                   help=f"highest Ω (dimensionless), in {_WINDOW}")
    add_force_law_option(p, default="taylor", help="forces averaged (taylor: the paper's slow flow)")
    p.add_argument("--json", action="store_true", help="print JSON (default: two lines)")
    p.set_defaults(func=_cmd_region)

    p = add_command(sub, "transition-sets", "transition sets B, H, DL in the V_D-V_A plane (Figs. 12-15)",
                    details="engine (default): maps the response curve's topology on the batched engine over "
                            "the V_D range and solves each set as the boundary between the topologies on either "
                            "side (Newton on the engine's curve function); newton: scans regions along "
                            "V_A = V_D for seeds, then continues each set's extended system in V_D (the "
                            "check). A set ends at pull-in, at the voltage bounds or where the averaging stops "
                            "holding.",
                    example="transition-sets --theta 0 --json --plot out/sets.png",
                    expected_time="about 1 s per angle (7-15 s with --method newton)")
    add_model_options(p, vd=False, va=False)
    p.add_argument("--vd-min", type=number("--vd-min"), default=None,
                   help="lowest V_D of the sets in V, > 0 (default: the bottom of the device's voltage range, "
                        "dynamics.batch.ranges.voltage_range)")
    p.add_argument("--vd-max", type=number("--vd-max"), default=None,
                   help="highest V_D in V, > --vd-min and at most the finger gap's breakdown voltage (default: the "
                        "top of the device's range, which also bounds V_A)")
    add_force_law_option(p, default="taylor", help="forces averaged")
    p.add_argument("--method", choices=("engine", "newton"), default="engine",
                   help="engine: topology map and Newton on the batched engine; newton: the extended system "
                        "continued in V_D (default: engine)")
    p.add_argument("--json", action="store_true", help="print JSON (default: a summary)")
    p.add_argument("--plot", type=output_file, default=None, metavar="PNG", help="also save a plot (default: none)")
    p.set_defaults(func=_cmd_transition_sets)
