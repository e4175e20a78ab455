"""The HTTP service as a real process on loopback, called by real HTTP clients (urllib, http.client)."""

from __future__ import annotations

import http.client
import json
import subprocess
import sys
import urllib.error
import urllib.request
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import surrogate
from surrogate.payloads import describe, eval_payload

pytestmark = pytest.mark.timeout(120)


@pytest.fixture(scope="module")
def server(fitted_store):
    """``python -m surrogate serve --port 0``; yields (host, port); always terminated."""
    proc = subprocess.Popen([sys.executable, "-m", "surrogate", "serve", "--host", "127.0.0.1", "--port", "0",
                             "--store", str(fitted_store)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        line = proc.stdout.readline()  # "serving STORE on http://127.0.0.1:PORT"
        assert "http://127.0.0.1:" in line, (line, proc.poll())
        port = int(line.rsplit(":", 1)[1])
        yield "127.0.0.1", port
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
    assert proc.returncode == 0  # SIGTERM is a clean shutdown


def _get(server, path):
    """(status, parsed JSON) of GET http://host:port{path} with urllib."""
    host, port = server
    try:
        with urllib.request.urlopen(f"http://{host}:{port}{path}", timeout=20) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as err:
        return err.code, json.loads(err.read())


def _raw(server, method, path):
    host, port = server
    connection = http.client.HTTPConnection(host, port, timeout=20)
    try:
        connection.request(method, path)
        response = connection.getresponse()
        return response.status, response.read()
    finally:
        connection.close()


def test_health_list_show_and_openapi(server, fitted_store):
    assert _get(server, "/health") == (200, {"status": "ok", "n_stored": 1})  # never the server's store path
    status, listed = _get(server, "/surrogates")
    assert status == 200
    assert {e["name"]: e["versions"] for e in listed["surrogates"]} == {"zhang2022": [1], "quick": [1, 2]}
    status, shown = _get(server, "/surrogates/quick/latest")
    assert status == 200
    assert shown == json.loads(json.dumps(describe(surrogate.load("quick@2", store=fitted_store))))
    assert _get(server, "/surrogates/quick")[1]["latest"] == 2
    status, spec = _get(server, "/openapi.json")
    assert status == 200 and spec["openapi"].startswith("3.") and "/surrogates/{name}/{version}/eval" in spec["paths"]


@pytest.mark.parametrize("ref, version", [("quick@1", "1"), ("quick@2", "latest"), ("quick@2", "v0002"),
                                          ("zhang2022@1", "1"), ("zhang2022@v1", "v1"), ("zhang2022@01", "01"),
                                          ("zhang2022@latest", "latest"), ("quick@v2", "v2")])
def test_eval_equals_the_python_api_exactly(server, fitted_store, ref, version):
    model = surrogate.load(ref, store=fitted_store)
    name = ref.split("@")[0]
    status, one = _get(server, f"/surrogates/{name}/{version}/eval?theta_deg=0.37&temperature_K=301.5")
    assert status == 200
    assert one == eval_payload(model, 0.37, 301.5)  # floats survive JSON exactly (repr round trip)
    thetas, temps = [-2.0, -0.52, 0.0, 1.04, 2.0], [240.0, 255.5, 300.0, 333.3, 360.0]
    query = "&".join([f"theta_deg={t!r}" for t in thetas] + [f"temperature_K={T!r}" for T in temps])
    status, many = _get(server, f"/surrogates/{name}/{version}/eval?{query}")
    assert status == 200 and many["surrogate"] == model.ref
    values = model.evaluate(thetas, temps)
    assert many["K_N_per_m"] == values.K_N_per_m.tolist()
    assert many["Gamma_N_per_m3"] == values.Gamma_N_per_m3.tolist()
    status, broadcast = _get(server, f"/surrogates/{name}/{version}/eval?theta_deg=0&theta_deg=1&temperature_K=300")
    assert broadcast["K_N_per_m"] == model.evaluate([0.0, 1.0], 300.0).K_N_per_m.tolist()


EVAL = "/surrogates/quick/1/eval"
BAD_REQUESTS = [
    ("GET", EVAL, 400), ("GET", EVAL + "?theta_deg=0", 400), ("GET", EVAL + "?temperature_K=300", 400),
    ("GET", EVAL + "?theta_deg=abc&temperature_K=300", 400), ("GET", EVAL + "?theta_deg=&temperature_K=300", 400),
    ("GET", EVAL + "?theta_deg=nan&temperature_K=300", 400), ("GET", EVAL + "?theta_deg=0&temperature_K=inf", 400),
    ("GET", EVAL + "?theta_deg=0&temperature_K=300&foo=1", 400),
    ("GET", EVAL + "?theta_deg=0&theta_deg=1&theta_deg=2&temperature_K=300&temperature_K=310", 400),
    ("GET", EVAL + "?theta_deg=0&temperature_K=300&extrapolate=maybe", 400),
    ("GET", EVAL + "?theta_deg=5&temperature_K=300", 422), ("GET", EVAL + "?theta_deg=0&temperature_K=-4", 400),
    ("GET", EVAL + "?theta_deg=0&temperature_K=400", 422),
    ("GET", EVAL + "?theta_deg=1e200&temperature_K=300&extrapolate=true", 422),
    ("GET", "/surrogates/zhang2022/1/eval?theta_deg=1e200&temperature_K=300&extrapolate=true", 422),
    ("GET", "/surrogates/nope/1/eval?theta_deg=0&temperature_K=300", 404),
    ("GET", "/surrogates/quick/9/eval?theta_deg=0&temperature_K=300", 404),
    ("GET", "/surrogates/quick/0", 400), ("GET", "/surrogates/quick/abc", 400), ("GET", "/surrogates/zhang2022/2", 404),
    ("GET", "/surrogates/quick@1", 400), ("GET", "/surrogates/nope", 404),
    ("GET", "/surrogates/quick/%D9%A1", 400), ("GET", "/surrogates/quick/v%D9%A1", 400),  # ARABIC-INDIC ONE
    ("GET", "/surrogates/quick/%EF%BC%91/eval?theta_deg=0&temperature_K=300", 400),  # FULLWIDTH ONE
    ("GET", "/surrogates/zhang2022/%D9%A1", 400), ("GET", "/surrogates/qu%C3%ABck/1", 400),
    ("GET", "/surrogates/../../etc/passwd", 404), ("GET", "/surrogates/%2e%2e/1", 400),
    ("GET", "/surrogates/..%2F..%2Fetc/1", 400), ("GET", "/surrogates/quick/..%2F..%2F..%2Fetc%2Fpasswd", 400),
    ("GET", "/surrogates/quick/1/../../../../etc/passwd", 404), ("GET", "/../../etc/passwd", 404),
    ("GET", "/surrogates/quick/1/surrogate.json", 404), ("GET", "/surrogates/quick/1/eval/x", 404),
    ("GET", "/nothing", 404), ("GET", "/", 404), ("GET", "/health?x=1", 400),
    ("POST", "/surrogates", 405), ("PUT", "/surrogates/quick/1", 405), ("DELETE", "/surrogates/quick/1", 405),
    ("PATCH", "/health", 405), ("FOO", "/health", 405),
]


@pytest.mark.parametrize("method, path, expected", BAD_REQUESTS)
def test_bad_requests_answer_4xx_json(server, method, path, expected):
    status, body = _raw(server, method, path)
    assert status == expected, body
    error = json.loads(body)["error"]
    assert error["status"] == expected and error["message"]
    assert b"root:" not in body  # never a file from outside the store


def test_head_answers_headers_only(server):
    status, body = _raw(server, "HEAD", "/health")
    assert status == 200 and body == b""


def test_a_malformed_request_line_is_a_4xx_json_answer(server):
    import socket

    with socket.create_connection(server, timeout=20) as sock:
        sock.sendall(b"GARBAGE\r\n\r\n")
        chunks = []
        while chunk := sock.recv(65536):  # the server closes the connection after an error
            chunks.append(chunk)
        reply = b"".join(chunks).decode()
    assert reply.startswith("HTTP/1.") and " 400 " in reply.splitlines()[0]
    assert '"error"' in reply


def test_fifty_concurrent_requests_are_all_correct(server, fitted_store):
    model = surrogate.load("quick@2", store=fitted_store)
    rng = np.random.default_rng(1)
    points = [(float(t), float(T)) for t, T in zip(rng.uniform(-2, 2, 50), rng.uniform(240, 360, 50))]

    def call(point):
        return _get(server, f"/surrogates/quick/latest/eval?theta_deg={point[0]!r}&temperature_K={point[1]!r}")

    with ThreadPoolExecutor(max_workers=50) as pool:
        answers = list(pool.map(call, points, timeout=60))
    for (theta, temp), (status, body) in zip(points, answers):
        assert status == 200
        assert body == eval_payload(model, theta, temp)


def test_an_answer_that_cannot_be_serialised_is_a_json_500_not_a_dropped_connection(fitted_store, monkeypatch):
    import threading

    from surrogate.service import SurrogateService, make_server
    from surrogate.store import SurrogateStore

    monkeypatch.setattr(SurrogateService, "answer", lambda self, method, target: (200, {"K": float("inf")}))
    httpd = make_server(SurrogateStore(fitted_store))
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    try:
        status, body = _raw(httpd.server_address[:2], "GET", "/health")
    finally:
        httpd.shutdown()
        httpd.server_close()
    assert status == 500
    assert json.loads(body) == {"error": {"status": 500, "type": "internal_error",
                                          "message": "internal server error (logged)"}}
