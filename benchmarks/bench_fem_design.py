"""Wall time of a 3-axis space-filling campaign: a scrambled Sobol design over (θ, edge shift, height) of
default-mesh curves on N workers, against one serial curve of the same device in the same run.

The device extends zhang2022 with process ranges for the edge shift and the device-layer thickness; the
campaign is E-scaling (one FE solve per design point gives all its temperatures), written to a
temporary directory. The script prints the campaign's wall time, curves (FE solves) per second, the
wall time per curve times the workers against the median serial curve (1.0 is perfect scaling), the
CPU time per solve the cases record with the time the solves alone would take on idle cores, and the
load average before and after (the machine's other work inflates every wall time here).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_fem_design.py [--samples 256] [--workers 2]
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import fem  # noqa: E402
import fem.flexure  # noqa: E402
from fem.campaign import load_config, make_executor, run_campaign  # noqa: E402

DEVICE = '''schema = "gyrobeam/device"
schema_version = 1
name = "zhang2022-process"
extends = "zhang2022"
[process]
edge_shift_m = {{ start = {shift_lo!r}, stop = {shift_hi!r}, step = {shift_step!r} }}
height_m = {{ start = {height_lo!r}, stop = {height_hi!r}, step = {height_step!r} }}
'''

CAMPAIGN = '''schema = "gyrobeam/campaign"
schema_version = 1
campaign_id = "bench-sobol-3-axis"
[grid]
design = "sobol"
samples = {samples}
seed = {seed}
[model]
device = "device.toml"
mesh = "{mesh}"
thermal_strain = false
[solve]
temperature_mode = "e_scaling"
'''

MAX_SAMPLES = 4096
"""Largest design this script runs (4096 default-mesh curves: about an hour on 2 idle cores)."""


def _serial_curve_s(device: fem.Device, mesh: str, runs: int) -> float:
    """Median wall time, s, of one curve at the centre of the box, models built afresh as a campaign does."""
    walls = []
    for _ in range(runs):
        fem.flexure._models.cache_clear()
        t = time.perf_counter()
        fem.solve_flexure_system(0.0, 300.0, device=device, mesh=mesh, edge_shift_m=0.0)
        walls.append(time.perf_counter() - t)
    return statistics.median(walls)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=256, help=f"Sobol points, a power of two in 2..{MAX_SAMPLES}")
    ap.add_argument("--workers", type=int, default=2, help="worker processes (1-64)")
    ap.add_argument("--seed", type=int, default=23, help="the design's scrambling seed")
    ap.add_argument("--mesh", default="default", choices=sorted(fem.MESH_PRESETS))
    ap.add_argument("--serial-runs", type=int, default=3, help="serial reference curves (1-20)")
    args = ap.parse_args(argv)
    if not 2 <= args.samples <= MAX_SAMPLES or args.samples & (args.samples - 1):
        ap.error(f"--samples must be a power of two in 2..{MAX_SAMPLES} (a Sobol design). Got {args.samples}.")
    if not 1 <= args.workers <= 64:
        ap.error(f"--workers must be in 1..64. Got {args.workers}.")
    if not 1 <= args.serial_runs <= 20:
        ap.error(f"--serial-runs must be in 1..20. Got {args.serial_runs}.")
    print(f"load average before: {os.getloadavg()[0]:.2f} (1 min), OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}")
    ranges = dict(shift_lo=-0.2e-6, shift_hi=0.2e-6, shift_step=0.1e-6, height_lo=76e-6, height_hi=84e-6, height_step=2e-6)
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        (directory / "device.toml").write_text(DEVICE.format(**ranges))
        (directory / "campaign.toml").write_text(CAMPAIGN.format(samples=args.samples, seed=args.seed, mesh=args.mesh))
        config = load_config(directory / "campaign.toml")
        device = fem.load_device(directory / "device.toml")
        serial_before = _serial_curve_s(device, args.mesh, args.serial_runs)
        out = directory / "out"
        with make_executor(workers=args.workers) as executor:
            t0 = time.perf_counter()
            summary = run_campaign(config, out, executor=executor)
            wall = time.perf_counter() - t0
        serial_after = _serial_curve_s(device, args.mesh, args.serial_runs)
        cpu = [json.loads(p.read_text())["provenance"]["solve_cpu_s"] for p in (out / "cases").glob("*.json")]
    serial = statistics.median([serial_before, serial_after])
    per_curve = wall / summary.solves
    bounds = ", ".join(f"{k} {lo:g}..{hi:g}" for k, (lo, hi) in config.bounds.items())
    print(f"design: sobol, {args.samples} points over {bounds} (seed {args.seed}), {args.mesh} mesh, "
          f"{summary.total} cases (all temperatures) from {summary.solves} FE solves")
    print(f"campaign wall time: {wall:.1f} s = {wall / 60:.2f} min on {args.workers} workers; "
          f"{summary.solves / wall:.3f} curves per second")
    print(f"serial curve (median of {args.serial_runs} before and {args.serial_runs} after): {serial:.3f} s "
          f"(before {serial_before:.3f} s, after {serial_after:.3f} s)")
    print(f"wall per curve x workers / serial curve: {per_curve * args.workers / serial:.2f} "
          f"(1.00 = perfect scaling; {per_curve:.3f} s wall per curve)")
    cpu_solve = statistics.median(cpu)
    idle = cpu_solve * summary.solves / args.workers
    print(f"CPU time per solve recorded by the cases: median {cpu_solve:.3f} s; the solves alone on "
          f"{args.workers} otherwise idle cores (load-independent estimate): {idle:.0f} s = {idle / 60:.2f} min")
    print(f"load average after: {os.getloadavg()[0]:.2f} (1 min)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
