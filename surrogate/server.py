"""Running the surrogate service: uvicorn (httptools parser) behind a connection guard.

uvicorn has no deadline for receiving a request (its keep-alive timer is only armed after a response and
is cancelled by the first byte of the next request) and no bound on a request's head with the httptools
parser. :class:`GuardedProtocol` adds, per connection:

* a **request deadline**: the whole request (head and body) must arrive within ``request_timeout_s`` of
  the connection opening or the previous response; else 408 (or a silent close if nothing was sent);
* a **response deadline**: the answer must be taken by the client within ``response_timeout_s``;
* **bounded heads**: the request target at most ``max_url_bytes`` (414), the head at most
  ``max_head_bytes`` and :data:`MAX_HEADERS` header fields (431);
* a **connection cap** below the process's descriptor limit (``max_connections`` ≤ soft RLIMIT_NOFILE −
  ``ACCEPT_BURSTS * ACCEPT_BATCH`` − ``FD_RESERVE``, see :mod:`surrogate.limits`: asyncio accepts
  ``ACCEPT_BATCH`` sockets per loop turn, and holds them, and closed ones, for a few turns before the guard
  can count them; the kernel's listen queue is set to the larger backlog after startup). At the cap a new
  connection evicts the connection that has waited longest for its request to arrive (idle keep-alive or
  slow sender); only when every slot is busy answering a request is it answered 503. Slow clients
  therefore cannot lock out fresh ones.

Malformed requests are answered with the API's JSON error body and logged in one line; deadline closes
and evictions are counted and logged as one summary line per 10 s, never a traceback (the request's own
access-log line says the server closed it). A client that half-closes after sending still gets its answer.

``serve --workers N`` runs N worker processes on one listening socket (``SO_REUSEADDR``, so a restart
binds at once after any kill), supervised by the serving process: a worker ends with its supervisor
however the supervisor dies (``PR_SET_PDEATHSIG`` set between fork and exec on Linux, and a parent-pid
watchdog), and a worker that ends by itself is restarted, at most ``max_restarts`` times in
:data:`~surrogate.limits.RESTART_WINDOW_S`; then the service stops and the command exits 1.
"""

from __future__ import annotations

import asyncio
import logging
import os
import signal
import socket
import sys
import threading
from collections import Counter, OrderedDict
from typing import Any

import httptools
import uvicorn
from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

from surrogate.errors import ServiceError
from surrogate.limits import ACCEPT_BATCH, DEFAULT_MAX_RESTARTS, MAX_HEADERS, RESTART_WINDOW_S, Limits
from surrogate.service import create_app
from surrogate.service_work import (RETRY_AFTER_S, SETTINGS_ENV, ServiceSettings, error_bytes,
                                    set_parent_death_signal)

logger = logging.getLogger(__name__)
access_logger = logging.getLogger("surrogate.access")
SUMMARY_INTERVAL_S = 10.0

class _Refusal(Exception):
    def __init__(self, status: int, kind: str, message: str) -> None:
        super().__init__(message)
        self.status, self.kind = status, kind


class _Guard:
    """Connection accounting of one server process: open count, connections waiting for their
    request (oldest first: the ones to evict), and counters for the periodic summary line."""

    def __init__(self, limits: Limits) -> None:
        self.limits = limits
        self.open = 0
        self.waiting: OrderedDict[GuardedProtocol, None] = OrderedDict()
        self.counts: Counter[str] = Counter()
        self.started = False

    def start(self, loop: asyncio.AbstractEventLoop) -> None:
        if not self.started:
            self.started = True
            loop.set_exception_handler(_one_line_loop_errors)
            loop.call_later(SUMMARY_INTERVAL_S, self._summary, loop)

    def _summary(self, loop: asyncio.AbstractEventLoop) -> None:
        if self.counts:
            parts = ", ".join(f"{n} {what}" for what, n in sorted(self.counts.items()))
            logger.warning("connections in the last %.0f s: %s (open now %d, cap %d)", SUMMARY_INTERVAL_S, parts,
                           self.open, self.limits.max_connections)
            self.counts.clear()
        loop.call_later(SUMMARY_INTERVAL_S, self._summary, loop)


def _one_line_loop_errors(loop: asyncio.AbstractEventLoop, context: dict[str, Any]) -> None:
    """Event-loop errors in one line each; accept failures for want of descriptors (asyncio retries them
    a second later) are only counted, for the periodic summary."""
    error = context.get("exception")
    guard = _PROCESS_GUARD.get("guard")
    if guard is not None and "accept() out of system resource" in str(context.get("message")):
        guard.counts["accepts deferred: out of descriptors"] += 1
        return
    logger.error("event loop: %s%s", context.get("message", "error"), f" ({type(error).__name__}: {error})"
                 if error else "")


_PROCESS_GUARD: dict[str, "_Guard"] = {}


def _guard_of(server_state: Any, config: Any) -> _Guard:
    guard = getattr(server_state, "gyrobeam_guard", None)
    if guard is None:
        guard = server_state.gyrobeam_guard = _PROCESS_GUARD["guard"] = _Guard(config.gyrobeam_limits)
    return guard


def _http_error(status: int, kind: str, message: str) -> bytes:
    from http import HTTPStatus

    body = error_bytes(status, kind, message)
    retry = f"retry-after: {RETRY_AFTER_S}\r\n" if status == 503 else ""
    return (f"HTTP/1.1 {status} {HTTPStatus(status).phrase}\r\ncontent-type: application/json\r\n"
            f"content-length: {len(body)}\r\nconnection: close\r\nserver: gyrobeam-surrogate\r\n"
            f"cache-control: no-store\r\n{retry}\r\n").encode("ascii") + body


class GuardedProtocol(HttpToolsProtocol):
    """uvicorn's httptools protocol with the deadlines, head bounds and connection cap of this module."""

    def __init__(self, config: Any, server_state: Any, app_state: dict[str, Any],
                 _loop: asyncio.AbstractEventLoop | None = None) -> None:
        super().__init__(config, server_state, app_state, _loop)
        self.guard = _guard_of(server_state, config)
        self.guard.start(self.loop)
        self._timer: asyncio.TimerHandle | None = None
        self._counted = False
        self._receiving = False
        self._head_open = False
        self._pending_head = 0
        self._started_request = False

    # ------------------------------------------------------------------ connection accounting
    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        guard = self.guard
        if guard.open >= guard.limits.max_connections:
            victim = next((c for c in guard.waiting if not c.transport.is_closing()), None)
            if victim is None:
                guard.counts["answered 503 at the connection cap"] += 1
                transport.write(_http_error(503, "over_capacity", f"the server is answering "
                                            f"{guard.limits.max_connections} requests; retry shortly."))
                transport.close()
                return
            victim._drop("evicted at the connection cap (waited longest for its request)")
        guard.open += 1
        self._counted = True
        self._expect_request()

    def connection_lost(self, exc: Exception | None) -> None:
        self._release()
        super().connection_lost(exc)

    def eof_received(self) -> bool | None:  # type: ignore[override]
        """The client half-closed its side: a request being answered still gets its answer (then the
        connection closes); an idle connection closes now."""
        if self.cycle is not None and not self.cycle.response_complete and not self._receiving:
            self.cycle.keep_alive = False
            return True
        return None

    def _release(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        self.guard.waiting.pop(self, None)
        if self._counted:
            self._counted = False
            self.guard.open -= 1

    def _drop(self, why: str) -> None:
        self.guard.counts[why] += 1
        self._closed_by_server(why)
        self._release()
        self.transport.abort()

    def _closed_by_server(self, why: str) -> None:
        """Tell the request's access-log line that the server, not the client, ended the connection."""
        if self.cycle is not None and not self.cycle.response_complete:
            # The project's own key in the request's scope (read by the access log in surrogate/service.py);
            # uvicorn's HTTPScope TypedDict lists only the ASGI keys, the scope itself is a plain dict.
            self.cycle.scope["gyrobeam.closed_by"] = (  # type: ignore[typeddict-unknown-key]
                f" (closed by the server: {why})")

    # ------------------------------------------------------------------ phases and deadlines
    def _arm(self, seconds: float, callback: Any) -> None:
        if self._timer is not None:
            self._timer.cancel()
        self._timer = self.loop.call_later(seconds, callback)

    def _expect_request(self) -> None:
        self._receiving = True
        self._started_request = False
        self.guard.waiting[self] = None
        self.guard.waiting.move_to_end(self)
        self._arm(self.guard.limits.request_timeout_s, self._request_deadline)

    def _request_received(self) -> None:
        self._receiving = False
        self.guard.waiting.pop(self, None)
        self._arm(self.guard.limits.response_timeout_s, self._response_deadline)

    def _request_deadline(self) -> None:
        self._timer = None
        if self.transport.is_closing():
            return
        if self._started_request:
            self.guard.counts["closed at the request deadline"] += 1
            self._closed_by_server("request deadline")
            self._reject(408, "request_timeout", f"the request was not received within "
                                                 f"{self.guard.limits.request_timeout_s:g} s.", log=False)
        else:
            self.guard.counts["idle closed"] += 1
            self._release()
            self.transport.close()

    def _response_deadline(self) -> None:
        self._timer = None
        if not self.transport.is_closing():
            self._drop("aborted at the response deadline (client not reading)")

    def _reject(self, status: int, kind: str, message: str, log: bool = True) -> None:
        if log:
            client = self.client or ("-", 0)
            access_logger.info('%s:%s "-" %d refused before routing: %s', client[0], client[1], status, kind)
        self._release()
        if not self.transport.is_closing():
            if self.cycle is None or not self.cycle.response_started:
                self.transport.write(_http_error(status, kind, message))
            self.transport.close()

    # ------------------------------------------------------------------ parsing
    def data_received(self, data: bytes) -> None:
        if self.transport.is_closing():
            return
        self._unset_keepalive_if_required()
        self._started_request = True
        try:
            self.parser.feed_data(data)
        except httptools.HttpParserUpgrade:
            pass  # Upgrade or CONNECT: answered as plain HTTP, no protocol switch here
        except httptools.HttpParserCallbackError as err:
            cause = err.__context__
            if isinstance(cause, _Refusal):
                self._reject(cause.status, cause.kind, str(cause), log=cause.status != 503)
            else:
                self._reject(400, "invalid_http", "malformed HTTP request (the target or a header is not ASCII or "
                                                  "not valid).")
            return
        except httptools.HttpParserError:
            self._reject(400, "invalid_http", "malformed HTTP request (not HTTP/1.0 or HTTP/1.1 syntax).")
            return
        if self._head_open:
            self._pending_head += len(data)
            if self._pending_head > self.guard.limits.max_head_bytes:
                self._reject(431, "header_too_large", f"the request head exceeds "
                                                      f"{self.guard.limits.max_head_bytes} bytes.")

    def on_message_begin(self) -> None:
        super().on_message_begin()
        self._head_open = True
        self._pending_head = 0
        self._n_headers = 0
        self._head_bytes = 0

    def on_url(self, url: bytes) -> None:
        super().on_url(url)
        if len(self.url) > self.guard.limits.max_url_bytes:
            raise _Refusal(414, "uri_too_long", f"the request target exceeds {self.guard.limits.max_url_bytes} bytes; "
                                                "send large batches as POST .../eval with a JSON body.")

    def on_header(self, name: bytes, value: bytes) -> None:
        self._n_headers += 1
        self._head_bytes += len(name) + len(value) + 4
        if self._n_headers > MAX_HEADERS or len(self.url) + self._head_bytes > self.guard.limits.max_head_bytes:
            raise _Refusal(431, "header_too_large", f"the request head exceeds {self.guard.limits.max_head_bytes} "
                                                    f"bytes or {MAX_HEADERS} header fields.")
        super().on_header(name, value)

    def on_headers_complete(self) -> None:
        self._head_open = False
        self._pending_head = 0
        busy = getattr(self.app, "busy_refusal", None)
        refusal = busy(self.url, self.headers) if busy is not None and self.parser.get_method() == b"POST" else None
        if refusal is not None:
            # Saturated: answer before the body is parsed or copied (the rest of this read is not parsed).
            self.guard.counts["answered 503: heavy requests at their bound"] += 1
            raise _Refusal(503, "busy", refusal)
        super().on_headers_complete()

    def on_message_complete(self) -> None:
        super().on_message_complete()
        self._request_received()

    def on_response_complete(self) -> None:
        super().on_response_complete()
        if self.transport.is_closing():
            return
        if self.cycle is not None and not self.cycle.response_complete:
            return  # a pipelined request already received is being answered
        self._expect_request()


# --------------------------------------------------------------------------- process entry points
def configure_logging(access_log: bool) -> None:
    """Log to stderr: one access line per request (INFO on ``surrogate.access`` when `access_log`),
    warnings and errors of the service and of uvicorn."""
    root = logging.getLogger()
    if not root.handlers:
        root.addHandler(logging.StreamHandler(sys.stderr))
    for handler in root.handlers:
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    if root.level > logging.WARNING or root.level == logging.NOTSET:
        root.setLevel(logging.WARNING)
    logging.getLogger("surrogate.access").setLevel(logging.INFO if access_log else logging.WARNING)
    logging.getLogger("uvicorn.error").setLevel(logging.WARNING)


def worker_app() -> Any:
    """The application factory each server process calls: settings from ``$GYROBEAM_SERVICE_SETTINGS``,
    and the process's logging (``$GYROBEAM_SERVICE_ACCESS_LOG`` = 1 or 0)."""
    configure_logging(os.environ.get("GYROBEAM_SERVICE_ACCESS_LOG", "1") == "1")
    app = create_app(ServiceSettings.from_json(os.environ.get(SETTINGS_ENV, "{}")))
    app.app.state.eval_pool.start()  # from this (the main) thread
    return app


def bind(host: str, port: int, backlog: int) -> socket.socket:
    """A listening TCP socket on (`host`, `port`); port 0 picks a free port.

    Raises
    ------
    ServiceError
        If the address cannot be resolved or bound.
    """
    try:
        family, kind, proto, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM,
                                                             flags=socket.AI_PASSIVE)[0]
        sock = socket.socket(family, kind, proto)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(address)
        sock.listen(backlog)
    except OSError as err:
        raise ServiceError(f"cannot listen on {host}:{port}: {err.strerror or err}.") from None
    sock.set_inheritable(True)
    return sock


class _Server(uvicorn.Server):
    """uvicorn's server; after startup the kernel's listen queue is set to the configured backlog (asyncio
    was given :data:`ACCEPT_BATCH`, the number of sockets it accepts per loop turn)."""

    async def startup(self, sockets: list[socket.socket] | None = None) -> None:
        await super().startup(sockets=sockets)
        for sock in sockets or []:
            sock.listen(self.config.gyrobeam_limits.backlog)  # type: ignore[attr-defined]  # set by serve()


#: How often a worker checks that its supervisor is alive (where PR_SET_PDEATHSIG is not available, and
#: as a second guard where it is), and how often the supervisor checks its workers.
WATCHDOG_INTERVAL_S = 0.5


def _exit_when_orphaned(supervisor_pid: int) -> None:
    while os.getppid() == supervisor_pid:
        threading.Event().wait(WATCHDOG_INTERVAL_S)
    os._exit(1)


_WORKER_ENV = "GYROBEAM_SERVICE_WORKER"  # JSON: listening descriptor, supervisor pid, limits


#: The application factory of ``surrogate serve`` (``gyrobeam serve`` passes its own, built on it).
APP_FACTORY = "surrogate.server:worker_app"


def _config(limits: Limits, app_factory: str = APP_FACTORY) -> Any:
    config = uvicorn.Config(app_factory, factory=True, http=GuardedProtocol, ws="none",
                            lifespan="off", loop="asyncio", interface="asgi3", log_config=None, access_log=False,
                            server_header=False, headers=[("server", "gyrobeam-surrogate")], backlog=ACCEPT_BATCH,
                            timeout_keep_alive=int(limits.keep_alive_s), timeout_graceful_shutdown=5,
                            proxy_headers=False)
    config.gyrobeam_limits = limits  # type: ignore[attr-defined]  # read by GuardedProtocol (pickled to workers)
    return config


def worker_main() -> None:
    """Entry point of one worker process (``python -c``, started by :func:`_supervise`): serve on the
    inherited listening socket until SIGTERM. The kernel already ends it with its supervisor
    (PR_SET_PDEATHSIG, set before exec); a parent-pid watchdog is the second guard."""
    import json

    spec = json.loads(os.environ.pop(_WORKER_ENV))
    threading.Thread(target=_exit_when_orphaned, args=(spec["supervisor_pid"],), name="orphan-watchdog",
                     daemon=True).start()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the supervisor stops workers with SIGTERM
    sock = socket.socket(fileno=spec["fd"])
    _Server(_config(Limits(**spec["limits"]), spec["app_factory"])).run(sockets=[sock])


def serve(settings: ServiceSettings, sock: socket.socket, limits: Limits, *, workers: int = 1,
          access_log: bool = True, max_restarts: int = DEFAULT_MAX_RESTARTS, app_factory: str = APP_FACTORY) -> None:
    """Serve the API on the listening socket `sock` until SIGINT or SIGTERM (then a graceful shutdown of
    at most 5 s). With ``workers > 1``, that many processes share the socket (the cap is per process),
    supervised by this one (:func:`_supervise`). `app_factory` (``module:function``) builds each
    process's application, like :func:`worker_app`.

    Raises
    ------
    ServiceError
        If workers kept dying: more than `max_restarts` restarts within :data:`RESTART_WINDOW_S`.
    """
    os.environ[SETTINGS_ENV] = settings.to_json()
    os.environ["GYROBEAM_SERVICE_ACCESS_LOG"] = "1" if access_log else "0"
    stop = threading.Event()
    # uvicorn shuts down gracefully on SIGINT/SIGTERM, then raises the signal again for the handler it
    # found: make that one only note the request, so a requested shutdown ends the command with status 0.
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        if workers == 1:
            _Server(_config(limits, app_factory)).run(sockets=[sock])
        else:
            _supervise(limits, sock, workers, stop, max_restarts, app_factory)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _supervise(limits: Limits, sock: socket.socket, workers: int, stop: threading.Event, max_restarts: int,
               app_factory: str) -> None:
    """Run `workers` worker processes on `sock` until SIGINT/SIGTERM, restarting one that ends by itself
    (at most `max_restarts` times within :data:`RESTART_WINDOW_S`; then all are stopped and
    :class:`ServiceError` is raised, so the command exits non-zero); finally stop them all with SIGTERM
    (SIGKILL after 10 s). Each worker gets PR_SET_PDEATHSIG between fork and exec, so it dies with this
    process from its first instruction on, however this process dies."""
    import dataclasses
    import json
    import subprocess
    import time

    supervisor = os.getpid()
    environment = {**os.environ, _WORKER_ENV: json.dumps({"fd": sock.fileno(), "supervisor_pid": supervisor,
                                                          "limits": dataclasses.asdict(limits),
                                                          "app_factory": app_factory})}

    def tie_to_supervisor() -> None:  # runs in the child between fork and exec
        set_parent_death_signal(signal.SIGKILL)
        if os.getppid() != supervisor:
            os._exit(1)

    def start() -> subprocess.Popen[bytes]:
        return subprocess.Popen([sys.executable, "-c", "from surrogate.server import worker_main; worker_main()"],
                                env=environment, pass_fds=[sock.fileno()], preexec_fn=tie_to_supervisor)

    processes = [start() for _ in range(workers)]
    restarts: list[float] = []
    try:
        while not stop.wait(WATCHDOG_INTERVAL_S):
            for index, process in enumerate(processes):
                if process.poll() is None or stop.is_set():
                    continue
                now = time.monotonic()
                restarts = [t for t in restarts if now - t < RESTART_WINDOW_S] + [now]
                if len(restarts) > max_restarts:
                    raise ServiceError(f"worker process {process.pid} ended (exit code {process.returncode}); "
                                       f"{len(restarts) - 1} restarts in the last {RESTART_WINDOW_S:.0f} s "
                                       f"(at most {max_restarts}): stopping the service.")
                logger.error("worker process %s ended (exit code %s); restarting it (%d of at most %d within "
                             "%.0f s)", process.pid, process.returncode, len(restarts), max_restarts,
                             RESTART_WINDOW_S)
                processes[index] = start()
    finally:
        for process in processes:
            if process.poll() is None:
                process.terminate()
        for process in processes:
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(timeout=5)
