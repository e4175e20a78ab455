"""The dynamics endpoints of ``gyrobeam serve`` against the same work called directly, side by side in one
run: ``POST /v1/regions`` against :func:`dynamics.batch.engine.classify_regions` and ``POST /v1/yield``
against :func:`dynamics.analysis.wafer_yield.yield_estimate` on the example wafer. Prints the medians, the
per-point costs (the figures of docs/guide/timings.rst) and the service/direct ratios (the price of the
HTTP hop, JSON and the work process).

    .venv/bin/python benchmarks/bench_service_dynamics.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

WAFER = Path(__file__).resolve().parents[1] / "data" / "wafers" / "zhang2022-wafer.toml"


def _median(call, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        call()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _post(port: int, path: str, body: dict) -> None:
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
    connection.request("POST", path, json.dumps(body).encode(), {"Content-Type": "application/json"})
    response = connection.getresponse()
    response.read()
    if response.status != 200:
        raise SystemExit(f"{path} answered {response.status}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="runs of each case (default 3)")
    args = ap.parse_args(argv)

    from dynamics.analysis.wafer_yield import yield_estimate
    from dynamics.batch.engine import classify_regions
    from dynamics.core.model import GyroscopeModel, GyroscopeParameters
    from gyrobase.device import load_device
    from surrogate import load

    device = load_device(WAFER)
    model = GyroscopeModel(GyroscopeParameters.from_device(device), load("zhang2022"), vd_V=30.0, va_V=16.0,
                           temperature_K=device.operating.reference_K, omega_z_rad_per_s=0.0)
    env = {k: v for k, v in os.environ.items() if not k.startswith("GYROBEAM_")}
    env.update(HOME=tempfile.mkdtemp(), XDG_DATA_HOME=tempfile.mkdtemp())
    server = subprocess.Popen([sys.executable, "-m", "gyrobeam", "serve", "--port", "0", "--no-access-log",
                               "--device-dir", str(WAFER.parent)],
                              stdout=subprocess.PIPE, text=True, env=env)
    try:
        port = int(server.stdout.readline().rsplit(":", 1)[1])
        for _ in range(120):  # until the work processes have started
            try:
                _post(port, "/v1/regions", {"vd_V": 30, "va_V": 16})
                break
            except (SystemExit, OSError):
                time.sleep(0.5)
        print(f"{'case':<34} {'direct s':>9} {'service s':>10} {'ratio':>6}")
        rows = {}
        for n in (100, 1000):
            vd = np.geomspace(5, 80, n)
            direct = _median(lambda: classify_regions(model, vd_V=vd, va_V=10.0, theta_deg=0.5, temperature_K=300.0),
                             args.repeats)
            served = _median(lambda: _post(port, "/v1/regions", {"vd_V": vd.tolist(), "va_V": 10.0, "theta_deg": 0.5,
                                                                 "temperature_K": 300.0}), args.repeats)
            rows[f"regions {n}"] = direct
            print(f"{f'regions, {n} points':<34} {direct:9.2f} {served:10.2f} {served / direct:6.2f}")
        for chips in (128, 512):
            direct = _median(lambda: yield_estimate(model, device.spread, device.operating, device.spec, vd_V=30.0,
                                                    va_V=16.0, n_samples=chips), args.repeats)
            served = _median(lambda: _post(port, "/v1/yield", {"device": WAFER.stem, "vd_V": 30, "va_V": 16,
                                                               "samples": chips}), args.repeats)
            rows[f"yield {chips}"] = direct
            print(f"{f'yield, {chips} chips x 3 T':<34} {direct:9.2f} {served:10.2f} {served / direct:6.2f}")
        per_point = (rows["regions 1000"] - rows["regions 100"]) / 900
        per_chip_t = (rows["yield 512"] - rows["yield 128"]) / (384 * 3)
        print(f"direct, marginal cost: regions {1e3 * per_point:.2f} ms a point, yield {1e3 * per_chip_t:.2f} ms a "
              "chip-temperature")
    finally:
        server.terminate()
        server.wait(timeout=30)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
