"""Fixtures: small hand-made campaign directories in the contract format (surrogate/campaign.py).

The synthetic stiffness is *not* the published polynomial: it is the trapezoidal-beam closed form of
docs/theory/flexure.rst, 'Beam theory of the θ dependence' (both sidewalls inclined by θ, top width 15 µm, depth 80 µm):
K ∝ ∫ w(z)³ dz = h w_b³ (1 − 1.5a + a² − a³/4), Γ ∝ cross-section area h w_b (1 − a/2), with
a = 2h tan θ / w_b, both scaled by E(T)/E0 = 1 − 5e-5 (T − 300 K). With ``exact=True`` tan θ is replaced
by θ [rad], which makes K exactly cubic and Γ exactly linear in θ (the paper's form can then recover the
coefficients to rounding).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

DEPTH_M, TOP_WIDTH_M = 80e-6, 15e-6
K0_N_PER_M, GAMMA0_N_PER_M3 = 379.0, 9.0e10  # beam-theory order of magnitude
E_SLOPE_PER_K = -5e-5
DISPLACEMENT_M = np.arange(0.0, 30e-6 + 1e-12, 2e-6)


def synthetic_stiffness(theta_deg: np.ndarray, temperature_K: np.ndarray, exact: bool = False):
    """Closed-form (K [N/m], Γ [N/m³]) of a trapezoidal beam at θ [deg], T [K]."""
    theta = np.radians(theta_deg)
    a = 2 * DEPTH_M * (theta if exact else np.tan(theta)) / TOP_WIDTH_M
    e = 1.0 + E_SLOPE_PER_K * (temperature_K - 300.0)
    return (K0_N_PER_M * e * (1 - 1.5 * a + a ** 2 - a ** 3 / 4),
            GAMMA0_N_PER_M3 * e * (1 - a / 2))


def _sha(path: Path) -> str:
    return "sha256:" + hashlib.sha256(path.read_bytes()).hexdigest()


def write_campaign(directory: Path, theta_deg, temperature_K, *, exact: bool = False,
                   campaign_id: str = "synthetic", device: dict | None = None) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    theta, temp = (g.ravel() for g in np.meshgrid(np.asarray(theta_deg, float), np.asarray(temperature_K, float),
                                                  indexing="ij"))
    K, gamma = synthetic_stiffness(theta, temp, exact)
    with open(directory / "stiffness.csv", "w") as f:
        f.write("theta_deg,temperature_K,K_N_per_m,Gamma_N_per_m3,fit_rms_residual_N\n")
        for row in zip(theta, temp, K, gamma):
            f.write(",".join(repr(float(v)) for v in row) + ",0.0\n")
    with open(directory / "forces.csv", "w") as f:
        f.write("theta_deg,temperature_K,displacement_m,force_N\n")
        for t, T, k, g in zip(theta, temp, K, gamma):
            for x in DISPLACEMENT_M:
                f.write(f"{float(t)!r},{float(T)!r},{float(x)!r},{float(k * x + g * x ** 3)!r}\n")
    manifest = {"schema": "gyrobeam/campaign-manifest", "schema_version": 1, "campaign_id": campaign_id,
                "created_utc": "2026-01-01T00:00:00Z", "git_commit": None, "versions": {},
                "config_sha256": "sha256:" + "0" * 64, "calibration_sha256": None,
                "files": {n: _sha(directory / n) for n in ("stiffness.csv", "forces.csv")}}
    if device is not None:
        manifest["device"] = device
    (directory / "manifest.json").write_text(json.dumps(manifest, indent=2))
    return directory


@pytest.fixture(autouse=True)
def isolated_user_store(tmp_path_factory, monkeypatch) -> Path:
    """No test reads or writes the real per-user store or trusts keys from the environment: HOME and
    XDG_DATA_HOME point at an empty temporary directory, GYROBEAM_* variables are unset."""
    home = tmp_path_factory.mktemp("home")
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.setenv("XDG_DATA_HOME", str(home / "xdg"))
    for name in ("GYROBEAM_STORE", "GYROBEAM_REQUIRE_SIGNED", "GYROBEAM_TRUSTED_KEYS", "GYROBEAM_SERVICE_SETTINGS"):
        monkeypatch.delenv(name, raising=False)
    return home / "xdg" / "gyrobeam" / "surrogates"


@pytest.fixture
def make_campaign(tmp_path: Path) -> Callable[..., Path]:
    """Factory: ``make_campaign(theta_deg, temperature_K, exact=False, name="campaign") -> Path``."""

    def make(theta_deg, temperature_K, *, exact: bool = False, name: str = "campaign", device: dict | None = None) -> Path:
        return write_campaign(tmp_path / name, theta_deg, temperature_K, exact=exact, campaign_id=name, device=device)

    return make


@pytest.fixture
def quick_campaign(make_campaign) -> Path:
    """9 angles × 3 temperatures of the closed form (tan θ, i.e. not exactly in the paper's form)."""
    return make_campaign(np.linspace(-2, 2, 9), [240.0, 300.0, 360.0], name="quick")


@pytest.fixture
def store_dir(tmp_path: Path) -> Path:
    return tmp_path / "store"


@pytest.fixture(scope="module")
def fitted_store(tmp_path_factory) -> Path:
    """A store holding ``quick@1`` (paper form) and ``quick@2`` (polynomial) fitted to the closed form."""
    from surrogate._cli import main

    root = tmp_path_factory.mktemp("served")
    campaign = write_campaign(root / "campaign", np.linspace(-2, 2, 9), [240.0, 300.0, 360.0], campaign_id="quick")
    for form in ("paper", "polynomial"):
        assert main(["fit", str(campaign), "--name", "quick", "--form", form, "--store", str(root / "store")]) == 0
    return root / "store"


@pytest.fixture
def closed_form() -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    """The synthetic closed form ``closed_form(theta_deg, temperature_K, exact=False) -> (K, Γ)``."""
    return synthetic_stiffness


# --------------------------------------------------------------------------- the HTTP service as a process
class Server:
    """A running ``python -m surrogate serve`` (or ``gyrobeam serve``) process: ``port``, ``log()`` (its stderr so far)."""

    def __init__(self, proc, port: int, log_path: Path) -> None:
        self.proc, self.port, self.log_path = proc, port, log_path

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")


@pytest.fixture(scope="module")
def start_server(tmp_path_factory):
    """Factory ``start_server(*serve_args, nofile=None, command=("surrogate", "serve")) -> Server`` (``--port 0``
    on 127.0.0.1; ``command=("gyrobeam", "serve")`` for the service with the dynamics endpoints); every
    server is stopped with SIGTERM at the end of the module and must exit 0."""
    import os
    import resource
    import subprocess
    import sys

    started = []
    home = tmp_path_factory.mktemp("server-home")

    def start(*args: str, nofile: int | None = None, env: dict | None = None,
              command: tuple[str, ...] = ("surrogate", "serve")) -> Server:
        log_path = tmp_path_factory.mktemp("server-log") / "stderr.txt"
        environment = {k: v for k, v in os.environ.items() if not k.startswith("GYROBEAM_")}
        environment.update(HOME=str(home), XDG_DATA_HOME=str(home / "xdg"), **(env or {}))

        def limit() -> None:
            if nofile is not None:
                resource.setrlimit(resource.RLIMIT_NOFILE, (nofile, nofile))

        with open(log_path, "w") as log:
            proc = subprocess.Popen([sys.executable, "-m", *command, "--host", "127.0.0.1", "--port", "0",
                                     *args], stdout=subprocess.PIPE, stderr=log, text=True, env=environment,
                                    preexec_fn=limit)
        line = proc.stdout.readline()
        if "http://127.0.0.1:" not in line:
            proc.kill()
            raise AssertionError(f"server did not start: {line!r}\n{log_path.read_text()}")
        server = Server(proc, int(line.rsplit(":", 1)[1]), log_path)
        started.append(server)
        _wait_until_answering(server)  # the address is printed before the application is loaded
        return server

    yield start
    for server in started:  # stop every server first, then judge how they ended
        server.proc.terminate()
    for server in started:
        try:
            server.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            server.proc.kill()
            server.proc.wait(timeout=15)
    for server in started:
        assert server.proc.returncode == 0, server.log()[-2000:]  # SIGTERM is a clean shutdown


def _wait_until_answering(server: Server, seconds: float = 60.0) -> None:
    """Poll ``GET /health`` until it answers (any status: a Host allow-list may refuse the probe)."""
    import time

    end = time.monotonic() + seconds
    while time.monotonic() < end and server.proc.poll() is None:
        status, _, _ = exchange(server.port, b"GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n",
                                timeout=5.0)
        if status:
            return
        time.sleep(0.1)


def exchange(port: int, data: bytes, timeout: float = 10.0) -> tuple[int, dict[str, str], bytes]:
    """Send raw bytes on a fresh connection and read one response: (status, headers, body); status 0 if
    the server closed without an answer. Reads the body by Content-Length (HEAD: none)."""
    import socket

    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as sock:
        sock.settimeout(timeout)
        try:
            sock.sendall(data)
        except OSError:
            pass  # the server may answer and close before taking all of a huge request
        buffer = b""
        try:
            while b"\r\n\r\n" not in buffer:
                chunk = sock.recv(65536)
                if not chunk:
                    break
                buffer += chunk
        except (ConnectionResetError, TimeoutError):
            pass
        if b"\r\n\r\n" not in buffer:
            return 0, {}, buffer
        head, _, body = buffer.partition(b"\r\n\r\n")
        lines = head.decode("latin-1").split("\r\n")
        status = int(lines[0].split(" ", 2)[1])
        headers = {}
        for line in lines[1:]:
            name, _, value = line.partition(":")
            headers[name.strip().lower()] = value.strip()
        length = int(headers.get("content-length", "0"))
        if data.split(b" ", 1)[0] == b"HEAD":
            length = 0
        try:
            while len(body) < length:
                chunk = sock.recv(65536)
                if not chunk:
                    break
                body += chunk
        except (ConnectionResetError, TimeoutError):
            pass
        return status, headers, body[:length]


@pytest.fixture
def http():
    """``http(port, method, target, body=None, headers=None) -> (status, headers, body bytes)``."""
    import json as _json

    def call(port: int, method: str, target: str, body=None, headers: dict | None = None, timeout: float = 20.0):
        extra = dict(headers or {})
        payload = b""
        if body is not None:
            payload = body if isinstance(body, bytes) else _json.dumps(body).encode()
            extra.setdefault("Content-Type", "application/json")
            extra["Content-Length"] = str(len(payload))
        lines = [f"{method} {target} HTTP/1.1", "Host: 127.0.0.1", "Connection: close",
                 *(f"{k}: {v}" for k, v in extra.items())]
        return exchange(port, ("\r\n".join(lines) + "\r\n\r\n").encode() + payload, timeout)

    return call


@pytest.fixture
def raw():
    """``raw(port, bytes, timeout=10) -> (status, headers, body)``: :func:`exchange`."""
    return exchange
