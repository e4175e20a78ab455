"""``gyrobeam serve``: the dynamics endpoints POST /v1/regions and POST /v1/yield on the surrogate service,
as a real process on loopback. Their answers against direct calls of the engine and the yield, their
bounds, bad input, the work deadline, and the API document.

The service is built in :mod:`gyrobeam.service` on :mod:`surrogate.service` (surrogate imports no dynamics:
tests/test_architecture.py); these tests sit with the other service tests for their server harness.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from openapi_spec_validator import validate as validate_spec

from gyrobeam.service_work import (MAX_CHIP_TEMPERATURES, MAX_REGION_POINTS, MAX_REGIONS_BODY_BYTES,
                                   worst_case_chips)

pytestmark = pytest.mark.timeout(180)
WAFERS = Path(__file__).resolve().parents[2] / "data" / "wafers"
#: The shipped example wafer (zhang2022 with a θ and Q spread, 240-360 K, a spec), served by name.
WAFER = "zhang2022-wafer"


@pytest.fixture(scope="module")
def server(start_server):
    server = start_server("--device-dir", str(WAFERS), "--no-access-log", command=("gyrobeam", "serve"))
    _wait_for_work_processes(server.port)
    return server


def _wait_for_work_processes(port: int, seconds: float = 60.0) -> None:
    """Until a small regions request is not answered 503 (the work processes import dynamics after
    /health answers)."""
    import http.client

    end = time.monotonic() + seconds
    while time.monotonic() < end:
        connection = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
        connection.request("POST", "/v1/regions", b'{"vd_V": 30, "va_V": 16}', {"Content-Type": "application/json"})
        if connection.getresponse().status != 503:
            return
        time.sleep(0.5)


def _post(http, port, path, body, timeout=60.0):
    status, headers, raw = http(port, "POST", path, body, timeout=timeout)
    return status, headers, json.loads(raw)


def _model(device="zhang2022", **operating_point):
    from dynamics.core.model import GyroscopeModel, GyroscopeParameters
    from surrogate import load

    return GyroscopeModel(GyroscopeParameters.from_device(device), load("zhang2022"), **operating_point)


def test_regions_equal_a_direct_classify_regions_call(server, http):
    """Four points spanning regions A, B and D and two temperatures: every field equals
    classify_regions on the same model (the same engine: exact equality after the JSON round trip, which
    keeps every double), and the jumps in Hz are Ω times f_x of the model at that (θ, T), computed by
    GyroscopeModel on its own (relative 1e-12: the two paths differ only by rounding)."""
    from dynamics.batch.engine import classify_regions

    vd = [5.0, 30.0, 60.0, 45.0]
    theta = [0.5, 0.5, 0.5, -1.0]
    temp = [300.0, 300.0, 300.0, 350.0]
    status, _, answer = _post(http, server.port, "/v1/regions", {"vd_V": vd, "va_V": 16, "theta_deg": theta,
                                                                "temperature_K": temp})
    assert status == 200, answer
    direct = classify_regions(_model(vd_V=vd[0], va_V=16.0, theta_deg=theta[0], temperature_K=temp[0]),
                              vd_V=vd, va_V=16.0, theta_deg=theta, temperature_K=temp)
    expected = direct.to_dict()
    for key in ("region", "up_jump_Omega", "down_jump_Omega", "max_A_d_m", "pull_in_amplitude_m", "valid", "reason"):
        assert answer[key] == expected[key], key
    assert set(answer["region"]) >= {"A", "B", "D"}  # the points really span the regions
    assert (answer["vd_V"], answer["theta_deg"], answer["temperature_K"]) == (vd, theta, temp)  # inputs echoed
    assert answer["va_V"] == [16.0] * 4 and answer["n_points"] == 4 and answer["surrogate"] == "zhang2022@1"
    for i, (t, T) in enumerate(zip(theta, temp)):
        f_x = _model(theta_deg=t, temperature_K=T).f_x_Hz
        assert answer["f_x_Hz"][i] == pytest.approx(f_x, rel=1e-12)
        for sweep in ("up", "down"):
            omega = answer[f"{sweep}_jump_Omega"][i]
            hz = answer[f"{sweep}_jump_Hz"][i]
            assert (hz is None) == (omega is None)
            if omega is not None:
                assert hz == pytest.approx(omega * f_x, rel=1e-12)


def test_yield_equals_a_direct_yield_estimate_call(server, http):
    """The example wafer at (30, 16) V, 32 chips, seed 3: the statistics are those of yield_estimate with
    the device's own tables (the same Sobol' points and engine: exact equality)."""
    from dynamics.analysis.wafer_yield import yield_estimate
    from dynamics.jsonio import json_ready
    from gyrobase.device import load_device

    status, _, answer = _post(http, server.port, "/v1/yield", {"device": WAFER, "vd_V": 30, "va_V": 16,
                                                              "samples": 32, "seed": 3})
    assert status == 200, answer
    device = load_device(WAFERS / f"{WAFER}.toml")
    model = _model(device, vd_V=30.0, va_V=16.0, temperature_K=device.operating.reference_K, omega_z_rad_per_s=0.0)
    direct = yield_estimate(model, device.spread, device.operating, device.spec, vd_V=30.0, va_V=16.0, seed=3,
                            n_samples=32).to_dict()
    for key in ("yield", "ci_low", "ci_high", "confidence", "n_samples", "n_pass", "failures", "worst", "ranking",
                "seed", "temperatures_K", "spec", "spread", "nominal"):
        assert answer[key] == json_ready(direct[key]), key  # (a missing value, NaN, is null in JSON)
    assert answer["device"]["name"] == WAFER and answer["vd_V"] == 30.0 and answer["va_V"] == 16.0
    assert answer["stiffness_device"]["name"] == "zhang2022"  # the device the surrogate was fitted for
    assert 0 < answer["n_pass"] < 32  # a population with both outcomes: the comparison means something


def test_yield_overrides_replace_the_devices_tables(server, http):
    """A request's ``spread`` replaces [process.spread] whole and ``spec`` keys replace [spec] keys. Falsifiable
    consequences at (30, 16) V, where about half the wafer's chips fail (C or D): with the spread replaced by θ
    fixed at 0°, the Q spread is gone too and every chip is the nominal one, which passes (region B); a spec
    allowing only region A fails every chip, and keeps the device's other spec keys."""
    base = {"device": WAFER, "vd_V": 30, "va_V": 16, "samples": 8}
    status, _, fixed = _post(http, server.port, "/v1/yield",
                             {**base, "spread": {"theta_deg": {"distribution": "fixed", "value": 0.0}}})
    assert status == 200, fixed
    assert fixed["spread"] == {"theta_deg": {"distribution": "fixed", "value": 0.0}}  # Q spread gone too
    assert fixed["nominal"]["passes"] and fixed["yield"] == 1.0
    status, _, strict = _post(http, server.port, "/v1/yield", {**base, "spec": {"allowed_regions": ["A"]}})
    assert status == 200, strict
    assert strict["spec"]["allowed_regions"] == ["A"] and strict["spec"]["max_nonlinearity"] == 0.1  # key kept
    assert strict["yield"] == 0.0 and strict["failures"]["region"] == 8


def test_the_chip_bound_of_a_target_is_the_stopping_rules_worst_case():
    """worst_case_chips(t) is where the stopping rule (blocks doubling from 256) must stop at the latest:
    the Wilson half-width is widest at a pass fraction of 1/2 for every n (checked over every k at n = 1024),
    it is at most t there, and it is above t one doubling before."""
    from dynamics.analysis.population import wilson_interval

    half = lambda k, n: 0.5 * np.subtract(*reversed(wilson_interval(k, n, 0.95)))  # noqa: E731
    assert max(range(1025), key=lambda k: half(k, 1024)) == 512
    for target in (0.2, 0.05, 0.03, 0.022, 0.01):
        n = worst_case_chips(target)
        assert half(n // 2, n) <= target and (n == 256 or half(n // 4, n // 2) > target), (target, n)
    assert worst_case_chips(0.05) == 512 and worst_case_chips(0.01) == 16384 > MAX_CHIP_TEMPERATURES


@pytest.mark.parametrize(("path", "body", "status", "kind", "words"), [
    ("/v1/regions", {"vd_V": [30.0] * (MAX_REGION_POINTS + 1), "va_V": 16}, 400, "invalid_parameter",
     [str(MAX_REGION_POINTS + 1), str(MAX_REGION_POINTS)]),
    ("/v1/regions", {"vd_V": [30, 40], "va_V": [10, 12, 14]}, 400, "invalid_parameter", ["2 vd_V", "3 va_V"]),
    ("/v1/regions", b'{"vd_V": NaN, "va_V": 16}', 400, "invalid_parameter", ["NaN", "no nan/inf"]),
    ("/v1/regions", b'{"vd_V": [30, 40", "va_V": 16}', 400, "invalid_body", ["not JSON"]),
    ("/v1/regions", {"vd_V": "30", "va_V": 16}, 400, "invalid_parameter", ["vd_V", "JSON number"]),
    ("/v1/regions", {"vd_V": 30, "va_V": 16, "voltage": 1}, 400, "invalid_parameter", ["voltage", "allowed"]),
    ("/v1/regions", {"vd_V": [30, -5], "va_V": 16}, 422, "invalid_value", ["vd_V", "> 0", "-5"]),
    ("/v1/regions", {"vd_V": 30, "va_V": 0}, 422, "invalid_value", ["va_V", "> 0"]),
    ("/v1/regions", {"vd_V": 30, "va_V": 16, "theta_deg": 9}, 422, "out_of_domain", ["theta_deg", "[-2, 2]"]),
    ("/v1/regions", {"vd_V": 30, "va_V": 16, "device": "../../etc/x"}, 400, "invalid_parameter", ["not a path"]),
    ("/v1/regions", {"vd_V": 30, "va_V": 16, "device": "nodevice"}, 404, "unknown_device", ["nodevice"]),
    ("/v1/regions", {"vd_V": 30, "va_V": 16, "surrogate": "nosuch@2"}, 404, "unknown_surrogate", ["nosuch"]),
    ("/v1/regions", {"vd_V": 30, "va_V": 16, "device": "soi50"}, 422, "device_mismatch", ["soi50", "zhang2022"]),
    ("/v1/yield", {"vd_V": 30, "va_V": 16, "samples": MAX_CHIP_TEMPERATURES + 1}, 400, "invalid_parameter",
     [str(MAX_CHIP_TEMPERATURES + 1), str(MAX_CHIP_TEMPERATURES)]),
    ("/v1/yield", {"device": WAFER, "vd_V": 30, "va_V": 16, "samples": 2048}, 400, "invalid_parameter",
     ["samples = 2048", "3 operating temperature", "6144 chip-temperatures", str(MAX_CHIP_TEMPERATURES)]),
    ("/v1/yield", {"device": WAFER, "vd_V": 30, "va_V": 16, "target_half_width": 0.01}, 400, "invalid_parameter",
     ["0.01", "up to 16384 chips", str(MAX_CHIP_TEMPERATURES)]),
    ("/v1/yield", {"vd_V": 30, "va_V": 16, "samples": 8, "target_half_width": 0.1}, 400, "invalid_parameter",
     ["not both"]),
    ("/v1/yield", {"vd_V": -30, "va_V": 16}, 422, "invalid_value", ["vd_V", "-30", "> 0"]),
    ("/v1/yield", {"va_V": 16}, 400, "missing_parameter", ["vd_V"]),
    ("/v1/yield", {"device": WAFER, "vd_V": 30, "va_V": 16, "samples": 4, "spec": {"allowed_regions": ["Q"]}}, 422,
     "invalid_value", ["allowed_regions", "'Q'", f"device '{WAFER}'"]),
    ("/v1/yield", {"device": WAFER, "vd_V": 30, "va_V": 16, "samples": 4,
                   "spread": {"quality_factor": {"distribution": "normal", "mean": 100, "sd": 500}}}, 422,
     "invalid_value", ["quality_factor", "truncate"]),
])
def test_bad_input_and_bounds_are_refused_in_one_line(server, http, path, body, status, kind, words):
    got, _, answer = _post(http, server.port, path, body)
    error = answer["error"]
    assert (got, error["status"], error["type"]) == (status, status, kind), answer
    assert "\n" not in error["message"] and all(w in error["message"] for w in words), error["message"]
    assert str(WAFERS) not in error["message"]  # never the server's paths


def test_an_oversized_body_is_refused_from_its_content_length(server, raw):
    """A Content-Length above the route's bound is answered 413 before any of the body is sent."""
    head = (f"POST /v1/regions HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
            f"Content-Length: {MAX_REGIONS_BODY_BYTES + 1}\r\nConnection: close\r\n\r\n").encode()
    status, _, body = raw(server.port, head, timeout=10)
    assert status == 413 and str(MAX_REGIONS_BODY_BYTES) in json.loads(body)["error"]["message"]


def test_the_api_document_lists_and_describes_the_dynamics_endpoints(server, http):
    """/openapi.json is valid OpenAPI 3.1 with both routes and their request bodies; an answer of each
    validates against its documented schema; /docs (offline Swagger UI) points at that document."""
    status, _, raw_spec = http(server.port, "GET", "/openapi.json")
    spec = json.loads(raw_spec)
    validate_spec(spec)
    assert {"/v1/regions", "/v1/yield", "/surrogates/{name}/{version}/eval"} <= set(spec["paths"])
    regions = spec["paths"]["/v1/regions"]["post"]
    body = regions["requestBody"]["content"]["application/json"]["schema"]
    assert {"vd_V", "va_V", "theta_deg", "temperature_K", "device", "surrogate"} <= set(body["properties"])
    for path, request in (("/v1/regions", {"vd_V": 30, "va_V": 16}), ("/v1/yield", {"vd_V": 30, "va_V": 16,
                                                                                    "samples": 4})):
        got, _, answer = _post(http, server.port, path, request)
        schema = spec["paths"][path]["post"]["responses"][str(got)]["content"]["application/json"]["schema"]
        jsonschema.validate(answer, {**schema, "components": spec["components"]})
    status, _, page = http(server.port, "GET", "/docs")
    assert status == 200 and "/openapi.json" in page.decode() and "https://" not in page.decode()


@pytest.mark.slow  # about 15 s: a server of its own, a yield stopped, a work process restarted
def test_work_past_the_deadline_is_stopped_and_answered_504(start_server, http):
    """With a 0.2 s work deadline a full yield with the exact comb force (3,072 chip-temperatures, about 1 s of
    work on the quiet machine) is answered 504 (never hangs), /health answers meanwhile, and the stopped
    process is replaced: a small request succeeds after."""
    server = start_server("--work-deadline", "0.2", "--no-access-log", command=("gyrobeam", "serve"))
    _wait_for_work_processes(server.port)
    started = time.monotonic()
    status, _, answer = _post(http, server.port, "/v1/yield", {"vd_V": 30, "va_V": 16, "device": "zhang2022",
                                                              "force_law": "exact",
                                                              "samples": MAX_CHIP_TEMPERATURES, "spread": {
                                                                  "theta_deg": {"distribution": "uniform",
                                                                                "low": -1, "high": 1}}})
    elapsed = time.monotonic() - started
    # Tolerance: the deadline (0.2 s) plus the hop and the kill on a loaded 2-core machine: under 6 s.
    assert status == 504 and answer["error"]["type"] == "deadline_exceeded" and elapsed < 6.0, (answer, elapsed)
    assert "deadline of 0.2 s" in answer["error"]["message"]
    assert http(server.port, "GET", "/health", timeout=2.0)[0] == 200
    end = time.monotonic() + 30
    while True:  # the replacement process starts (a few seconds; 503 meanwhile), then answers within its deadline
        status, _, answer = _post(http, server.port, "/v1/regions", {"vd_V": 30, "va_V": 16})
        if status == 200 or time.monotonic() > end:
            break
        time.sleep(1.0)
    assert status == 200 and answer["region"][0] in "ABCD", answer
    assert "Traceback" not in server.log()


@pytest.mark.slow  # about 15 s: a server of its own, ten heavy requests held
def test_dynamics_requests_beyond_their_bound_are_answered_503_while_health_answers(start_server, http):
    """2 dynamics requests in flight and 8 waiting (WORK_PROCESSES, MAX_WORK_WAITING): the next is answered 503
    with Retry-After at once, /health within a second, and the stiffness eval still answers."""
    from concurrent.futures import ThreadPoolExecutor

    from gyrobeam.service_work import MAX_WORK_WAITING, WORK_PROCESSES

    server = start_server("--work-deadline", "3", "--no-access-log", command=("gyrobeam", "serve"))
    _wait_for_work_processes(server.port)
    # each held request: the exact comb force over the full chip bound, about 1 s of work; ten of them on two
    # processes keep both busy for the ~2 s the test needs
    heavy = {"vd_V": 30, "va_V": 16, "samples": MAX_CHIP_TEMPERATURES, "force_law": "exact",
             "spread": {"theta_deg": {"distribution": "uniform", "low": -1, "high": 1}}}
    with ThreadPoolExecutor(WORK_PROCESSES + MAX_WORK_WAITING) as pool:
        held = [pool.submit(_post, http, server.port, "/v1/yield", heavy)
                for _ in range(WORK_PROCESSES + MAX_WORK_WAITING)]
        time.sleep(0.3)  # all of them admitted or waiting, the first two still at work (about 1 s each)
        started = time.monotonic()
        status, headers, answer = _post(http, server.port, "/v1/regions", {"vd_V": 30, "va_V": 16})
        refused_in = time.monotonic() - started
        health_started = time.monotonic()
        health = http(server.port, "GET", "/health", timeout=2.0)[0]
        health_in = time.monotonic() - health_started
        evaluated = http(server.port, "GET", "/surrogates/zhang2022/1/eval?theta_deg=1&temperature_K=300")[0]
        outcomes = sorted(f.result()[0] for f in held)
    # Tolerances: a refusal and /health are answered on the loop, within 1 s even on a loaded machine.
    assert status == 503 and answer["error"]["type"] == "busy" and headers["retry-after"] == "1", answer
    assert refused_in < 1.0 and health == 200 and health_in < 1.0 and evaluated == 200
    # The held ones are answered (200), stopped at their deadline (504) or, still waiting after 5 s, refused
    # (503): none hangs, and at least the two that held the processes were answered one way or the other.
    assert set(outcomes) <= {200, 503, 504} and outcomes.count(200) + outcomes.count(504) >= WORK_PROCESSES, outcomes


def test_the_deadline_must_fit_in_the_response_deadline():
    """A work deadline that waiting plus work would push past the connection's response deadline is
    refused in one line before the port is bound."""
    from gyrobeam import main

    assert main(["serve", "--port", "0", "--work-deadline", "22", "--response-timeout", "30"]) == 1


def test_surrogate_serve_points_at_gyrobeam_serve_for_the_dynamics_endpoints(start_server, capsys):
    """In its --help and in one line on stderr when it serves."""
    from surrogate._cli import main

    assert main(["serve", "--help"]) == 0
    assert "'gyrobeam serve' adds the dynamics endpoints" in " ".join(capsys.readouterr().out.split())
    lines = start_server("--no-access-log").log().splitlines()
    assert [line for line in lines if "gyrobeam serve" in line] == [
        "python -m surrogate serve: the stiffness endpoints only; 'gyrobeam serve' (same options) adds the dynamics "
        "endpoints /v1/regions and /v1/yield"]


def test_regions_take_a_list_of_points_as_well_as_arrays(server, http):
    """``points`` (a list of objects) answers exactly what the same points as arrays answer."""
    vd, va, theta = [5.0, 30.0, 60.0], [16.0, 10.0, 16.0], [0.5, -0.5, 1.0]
    status, _, arrays = _post(http, server.port, "/v1/regions", {"vd_V": vd, "va_V": va, "theta_deg": theta})
    listed = [{"vd_V": a, "va_V": b, "theta_deg": c} for a, b, c in zip(vd, va, theta)]
    status_2, _, points = _post(http, server.port, "/v1/regions", {"points": listed})
    assert (status, status_2) == (200, 200) and points == arrays
    status, _, answer = _post(http, server.port, "/v1/regions", {"points": [listed[0], {"vd_V": 30, "va_V": 16}]})
    assert status == 400 and "theta_deg is given at 1 of the 2 points" in answer["error"]["message"]
    status, _, answer = _post(http, server.port, "/v1/regions", {"points": listed, "vd_V": 3})
    assert status == 400 and "not both" in answer["error"]["message"]


def test_regions_answers_use_null_never_nan(server, http):
    """A point with no jump (region A) answers null jump frequencies, and the body is strict JSON."""
    status, _, raw_answer = http(server.port, "POST", "/v1/regions", {"vd_V": 5, "va_V": 16, "theta_deg": 0.5})
    answer = json.loads(raw_answer, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert status == 200 and answer["region"] == ["A"]
    assert answer["up_jump_Hz"] == [None] and answer["down_jump_Omega"] == [None]
    assert math.isfinite(answer["max_A_d_m"][0]) and np.isfinite(answer["pull_in_amplitude_m"][0])
