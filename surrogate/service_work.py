"""The work of the surrogate service that runs off the event loop, with no web framework imported (so
the eval processes start quickly): settings, the catalogue of surrogates, request parsing, the eval
jobs and the pool of processes that runs them. :mod:`surrogate.service` is the HTTP layer over it.
"""

from __future__ import annotations

import asyncio
import json
import logging
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from typing import Any
from urllib.parse import unquote_plus

from surrogate.errors import (IntegrityError, InvalidInputError, InvalidReferenceError, OutOfDomainError,
                              SchemaVersionError, StoreNotFoundError, SurrogateError, UnknownSurrogateError,
                              UnsignedSurrogateError)
from surrogate.numbers import parse_number, shown
from surrogate.payloads import eval_payload, list_payload
from surrogate.store import SurrogateStore, TrustPolicy, parse_version, shipped_store, validate_name

logger = logging.getLogger("surrogate.service")

MAX_POINTS = 10_000
#: Largest request body (a 10,000-point batch is about 0.5 MB of JSON) and longest logged target.
MAX_BODY_BYTES = 1_048_576
MAX_LOGGED_TARGET = 200
#: Optional inputs of a surrogate over process axes (metres), by their [process] names.
PROCESS_AXES = ("edge_shift_m", "height_m")
_POINT_KEYS = ("theta_deg", "temperature_K", *PROCESS_AXES)
#: A valid eval body has at most this many commas (one array of MAX_POINTS values per input, the key
#: separators and "extrapolate").
MAX_BODY_COMMAS = len(_POINT_KEYS) * MAX_POINTS
#: An eval whose body or query string is above this many bytes (about 400 points) is *heavy*: about
#: 1 ms of work and up to 40 ms for 10,000 points (benchmarks/bench_service.py).
INLINE_BYTES = 8192
#: Heavy evals admitted at once per server process (the rest: 503 with Retry-After), and the processes
#: doing their work. Eight 10,000-point batches are about 8 MB of bodies and
#: 0.3 s of work queued on two processes, so an admitted request is answered well within the response
#: deadline.
MAX_HEAVY_IN_FLIGHT = 8
EVAL_PROCESSES = 2
#: Heavy evals beyond MAX_HEAVY_IN_FLIGHT wait (their bodies unread beyond uvicorn's 64 kB buffer) for a
#: slot, at most this many and this long; the rest are answered 503 at once. Waiting instead of a 503
#: spares the loop a reconnect-and-resend churn of clients that retry at once.
MAX_HEAVY_WAITING = 64
HEAVY_WAIT_S = 5.0
#: Eval processes run at this lower scheduling priority (nice), so the loop, and /health, wins the CPU.
EVAL_NICE = 5
RETRY_AFTER_S = 1
#: Access-log lines per second (burst of ACCESS_LOG_BURST); the rest are counted in one line per 10 s.
ACCESS_LOG_PER_S = 50
ACCESS_LOG_BURST = 200
SETTINGS_ENV = "GYROBEAM_SERVICE_SETTINGS"
_EVAL_PARAMS = (*_POINT_KEYS, "extrapolate")
_TRUE, _FALSE = ("true", "1", "yes"), ("false", "0", "no")
HEADERS = {"cache-control": "no-store", "x-content-type-options": "nosniff"}


@dataclass(frozen=True)
class ServiceSettings:
    """What the application serves and how (JSON-serialisable, so worker processes read it from
    ``$GYROBEAM_SERVICE_SETTINGS``).

    Attributes
    ----------
    store : str or None
        User store directory (None: ``$GYROBEAM_STORE`` or the per-user default).
    require_signed, trusted_keys
        Signature policy of the user store (None: from the environment, see :class:`TrustPolicy`).
    expose_provenance : bool
        Include full documents and provenance (paths, commits) in ``/surrogates/{name}/{version}``.
    allowed_hosts : tuple of str
        If non-empty, requests whose ``Host`` is not listed answer 400.
    """

    store: str | None = None
    require_signed: bool | None = None
    trusted_keys: tuple[str, ...] | None = None
    expose_provenance: bool = False
    allowed_hosts: tuple[str, ...] = field(default=())

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> "ServiceSettings":
        data = json.loads(text)
        for key in ("trusted_keys", "allowed_hosts"):
            if data.get(key) is not None:
                data[key] = tuple(data[key])
        return cls(**data)


# --------------------------------------------------------------------------- errors
class ApiError(Exception):
    """An error answer (status, type, message); picklable, so eval processes raise it to the server."""

    def __init__(self, status: int, kind: str, message: str, headers: dict[str, str] | None = None) -> None:
        super().__init__(message)
        self.status, self.kind, self.headers = status, kind, headers or {}

    def __reduce__(self) -> Any:
        return ApiError, (self.status, self.kind, str(self), self.headers)


def error_bytes(status: int, kind: str, message: str) -> bytes:
    """The JSON body of an error answer (also written by the connection guard)."""
    return json.dumps({"error": {"status": status, "type": kind, "message": message}}).encode("utf-8") + b"\n"


# --------------------------------------------------------------------------- the service state
class Catalogue:
    """Built-in, shipped and user-store surrogates, with verified documents cached by the stores; the
    routes run every filesystem access in one store thread (:meth:`off_loop`)."""

    def __init__(self, settings: ServiceSettings) -> None:
        from surrogate import BUILTIN

        self.settings = settings
        self.builtin = {name: cls() for name, cls in BUILTIN.items()}
        self.shipped = shipped_store()
        self.shipped_names = frozenset(self.shipped.names())
        self.user = SurrogateStore(settings.store, trust=TrustPolicy.from_options(
            settings.require_signed, list(settings.trusted_keys) if settings.trusted_keys is not None else None))
        self._store_thread = ThreadPoolExecutor(1, thread_name_prefix="gyrobeam-store")
        self._health: asyncio.Future[dict[str, Any]] | None = None

    async def off_loop(self, function: Any, *args: Any) -> Any:
        return await asyncio.get_running_loop().run_in_executor(self._store_thread, function, *args)

    async def health_off_loop(self) -> dict[str, Any]:
        """:meth:`health`, computed in the store thread; concurrent requests share one computation."""
        if self._health is None or self._health.done():
            self._health = asyncio.ensure_future(self.off_loop(self.health))
        return await asyncio.shield(self._health)

    async def listing_off_loop(self) -> list[dict[str, Any]]:
        """``list_payload`` without the versions that :meth:`health` reports refused."""
        from surrogate import BUILTIN

        health = await self.health_off_loop()
        refused = {e["entry"] for e in health["entries"] if e["status"] == "refused"}
        listing = await self.off_loop(list_payload, BUILTIN, self.shipped, self.user)
        out = []
        for entry in listing:
            versions = [v for v in entry["versions"] if f"{entry['name']}@{v}" not in refused]
            if versions:
                out.append({**entry, "versions": versions, "latest": versions[-1]})
        return out

    def store_of(self, name: str) -> SurrogateStore:
        return self.shipped if name in self.shipped_names else self.user

    def versions(self, name: str) -> tuple[list[int], str]:
        if name in self.builtin:
            return [1], "built-in"
        store = self.store_of(name)
        versions = store.versions(name) if store.exists() else []
        if not versions:
            raise ApiError(404, "unknown_surrogate", f"no surrogate named {name!r}; see /surrogates.")
        return versions, store.source

    def load(self, name: str, version_text: str) -> Any:
        version = parse_version(version_text)
        if name in self.builtin:
            if version not in (None, 1):
                raise ApiError(404, "unknown_surrogate", f"built-in surrogate {name!r} has only version 1.")
            return self.builtin[name]
        store = self.store_of(name)
        ref = f"{name}@{version if version is not None else 'latest'}"
        try:
            return store.load(ref)
        except (UnknownSurrogateError, StoreNotFoundError):
            versions = store.versions(name) if store.exists() else []
            if not versions:
                raise ApiError(404, "unknown_surrogate", f"no surrogate named {name!r}; see /surrogates.") from None
            raise ApiError(404, "unknown_surrogate", f"surrogate {name!r} has no version {version}; versions: "
                                                     f"{versions[-20:]}.") from None
        except UnsignedSurrogateError:
            raise ApiError(403, "unsigned_surrogate", f"{ref} is not signed by a key this service trusts; it "
                                                      "requires signatures.") from None
        except (IntegrityError, SchemaVersionError, OSError) as err:
            logger.error("stored surrogate %s refused: %s", ref, err)
            raise ApiError(500, "stored_surrogate_refused", f"stored surrogate {ref} fails its integrity checks "
                                                            "and is refused (details in the server log).") from None

    def health(self) -> dict[str, Any]:
        """Every stored entry with its state, and the trust settings (see docs/guide/surrogates.rst)."""
        entries = [asdict(e) for e in self.shipped.entry_statuses()]
        if self.user.exists():
            entries += [asdict(e) for e in self.user.entry_statuses()
                        if e.entry.split("@")[0].split("/")[0] not in {*self.builtin, *self.shipped_names}]
        ok = sum(e["status"] == "ok" for e in entries)
        unverified = sum(e["status"] == "ok" and e["source"] == "user"
                         and e["signature"] in ("unsigned", "untrusted signer") for e in entries)
        trust = self.user.trust
        return {"status": "ok" if ok == len(entries) else "degraded", "n_stored": ok, "n_unverified": unverified,
                "trust": {"trusted_keys": [k.key_id for k in trust.trusted], "require_signed": trust.require_signed},
                "entries": entries}


# --------------------------------------------------------------------------- request parsing
def parse_query(raw: bytes) -> dict[str, list[str]]:
    if not raw:
        return {}
    try:
        text = raw.decode("ascii")
        pairs: dict[str, list[str]] = {}
        for part in text.split("&"):
            if part:
                key, _, value = part.partition("=")
                pairs.setdefault(unquote_plus(key, errors="strict"), []).append(unquote_plus(value, errors="strict"))
    except UnicodeDecodeError:
        raise ApiError(400, "invalid_query", "the query string is not percent-encoded UTF-8.") from None
    return pairs


def _query_numbers(query: dict[str, list[str]], key: str) -> list[float]:
    if key not in query:
        raise ApiError(400, "missing_parameter", f"missing query parameter {key!r}; give it once or more, e.g. "
                                                 "?theta_deg=0.5&temperature_K=300.")
    return [parse_number(text, f"query parameter {key}") for text in query[key]]


def check_counts(counts: dict[str, int], max_points: int = MAX_POINTS) -> None:
    """Every input given the same number of times, or once (broadcast), and at most `max_points` points."""
    if len({n for n in counts.values() if n != 1}) > 1:
        raise ApiError(400, "invalid_parameter", "got " + " and ".join(f"{n} {k}" for k, n in counts.items())
                       + " values; give equal counts, or some of them once.")
    if max(counts.values()) > max_points:
        raise ApiError(400, "invalid_parameter", f"at most {max_points} points per request; got "
                                                 f"{max(counts.values())}.")


class _Literal(str):
    """The source text of a JSON number or constant (so it goes through the one number parser)."""


def json_kind(item: Any) -> str:
    """What a decoded JSON value is, in words ("a string", "null", ...), for an error message."""
    kind = {str: "a string", bool: "a boolean", type(None): "null", list: "an array", dict: "an object",
            _Literal: "a number"}
    return kind.get(type(item), type(item).__name__)


def json_number(item: Any, where: str) -> float:
    """A number of a body decoded by :func:`json_object`, through the one number parser (400 otherwise)."""
    if not isinstance(item, _Literal):
        raise ApiError(400, "invalid_parameter", f"{where} must be a JSON number; got {json_kind(item)}.")
    return parse_number(str(item), where)


def json_numbers(value: Any, key: str, max_count: int = MAX_POINTS) -> float | list[float]:
    """A number, or an array of 1 to `max_count` numbers, of a body decoded by :func:`json_object`."""
    if isinstance(value, list):
        if not value:
            raise ApiError(400, "invalid_parameter", f"{key}: give 1 to {max_count} numbers; got an empty array.")
        if len(value) > max_count:
            raise ApiError(400, "invalid_parameter", f"{key} has {len(value)} values; at most {max_count} per "
                                                     "request.")
        return [json_number(item, f"{key}[{i}]") for i, item in enumerate(value)]
    return json_number(value, key)


def json_object(raw: bytes, example: str) -> dict[str, Any]:
    """Decode a POST body: a UTF-8 JSON object whose numbers stay their source text (:func:`json_number`
    reads them); `example` shows the expected object in the refusal of anything else."""
    try:
        text = raw.decode("utf-8")
        data = json.loads(text, parse_float=_Literal, parse_int=_Literal, parse_constant=_Literal)
    except UnicodeDecodeError:
        raise ApiError(400, "invalid_body", "the body is not UTF-8 text.") from None
    except RecursionError:
        raise ApiError(400, "invalid_body", "the JSON body is nested too deeply.") from None
    except json.JSONDecodeError as err:
        raise ApiError(400, "invalid_body", f"the body is not JSON: {err.msg} at character {err.pos}.") from None
    if not isinstance(data, dict):
        raise ApiError(400, "invalid_body", f"the body must be a JSON object {example}.")
    return data


def check_keys(data: dict[str, Any], allowed: tuple[str, ...], required: tuple[str, ...]) -> None:
    """Refuse (400) unknown and missing keys of a decoded body."""
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise ApiError(400, "invalid_parameter", f"unknown key(s) {[shown(k) for k in unknown][:5]}; allowed: "
                                                 f"{list(allowed)}.")
    missing = [k for k in required if k not in data]
    if missing:
        raise ApiError(400, "missing_parameter", f"missing key(s) {missing} in the JSON body.")


@dataclass(frozen=True)
class EvalPoints:
    """A decoded eval body: θ [deg], T [K] and the process axes given (`axes`, by name, in m), each a number
    or a list of 1 to MAX_POINTS numbers."""

    theta_deg: float | list[float]
    temperature_K: float | list[float]
    extrapolate: bool
    axes: dict[str, float | list[float]]

    def counts(self) -> dict[str, int]:
        values = {"theta_deg": self.theta_deg, "temperature_K": self.temperature_K, **self.axes}
        return {k: len(v) if isinstance(v, list) else 1 for k, v in values.items()}


def parse_eval_body(raw: bytes) -> EvalPoints:
    """Decode and validate a POST eval body (UTF-8 JSON object; numbers through the shared parser)."""
    data = json_object(raw, "{\"theta_deg\": [...], \"temperature_K\": [...], \"extrapolate\": false}")
    check_keys(data, _EVAL_PARAMS, ("theta_deg", "temperature_K"))
    points = {k: json_numbers(data[k], k) for k in _POINT_KEYS if k in data}
    extrapolate = data.get("extrapolate", False)
    if not isinstance(extrapolate, bool):
        raise ApiError(400, "invalid_parameter", "extrapolate must be the JSON constant true or false; got "
                                                 f"{shown(str(extrapolate), 20)}.")
    axes = {k: points[k] for k in PROCESS_AXES if k in points}
    return EvalPoints(points["theta_deg"], points["temperature_K"], extrapolate, axes)


def _answer(surrogate: Any, theta: Any, temp: Any, extrapolate: bool, axes: dict[str, Any]) -> bytes:
    try:  # "extrapolated" says it, so no warning
        payload = eval_payload(surrogate, theta, temp, extrapolate=extrapolate, warn=False, **axes)
    except OutOfDomainError as err:
        raise ApiError(422, "out_of_domain", f"{err.where}; add extrapolate=true to the query (GET) or "
                                             "\"extrapolate\": true to the JSON body (POST) to evaluate "
                                             "anyway.") from None
    return json.dumps(payload, allow_nan=False).encode("utf-8") + b"\n"


def get_job(catalogue: "Catalogue", query_string: bytes, name: str, version: str) -> bytes:
    """The whole work of a GET eval (query parsing, checks, loading, evaluation, encoding): off the loop."""
    query = parse_query(query_string)
    unknown = sorted(set(query) - set(_EVAL_PARAMS))
    if unknown:
        raise ApiError(400, "invalid_parameter", f"unknown query parameter(s) {[shown(k) for k in unknown][:5]}; "
                                                 f"allowed: {list(_EVAL_PARAMS)}.")
    theta, temp = _query_numbers(query, "theta_deg"), _query_numbers(query, "temperature_K")
    axes = {k: _query_numbers(query, k) for k in PROCESS_AXES if k in query}
    check_counts({"theta_deg": len(theta), "temperature_K": len(temp), **{k: len(v) for k, v in axes.items()}})
    flags = query.get("extrapolate", ["false"])
    if len(flags) != 1 or flags[0].lower() not in _TRUE + _FALSE:
        raise ApiError(400, "invalid_parameter", f"query parameter extrapolate={[shown(f) for f in flags][:3]} "
                                                 "must be given once as true or false.")
    surrogate = catalogue.load(validate_name(name), version)
    single = len(theta) == 1 and len(temp) == 1 and all(len(v) == 1 for v in axes.values())
    return _answer(surrogate, theta[0] if single else theta, temp[0] if single else temp, flags[0].lower() in _TRUE,
                   {k: v[0] if single else v for k, v in axes.items()})


def post_job(catalogue: "Catalogue", raw: bytes, name: str, version: str) -> bytes:
    """The whole work of a POST eval (JSON parsing, checks, loading, evaluation, encoding): off the loop."""
    body = parse_eval_body(raw)
    check_counts(body.counts())
    surrogate = catalogue.load(validate_name(name), version)
    return _answer(surrogate, body.theta_deg, body.temperature_K, body.extrapolate, body.axes)


# --------------------------------------------------------------------------- the eval processes
_PROCESS_CATALOGUE: list["Catalogue"] = []


def set_parent_death_signal(signum: int) -> bool:
    """Linux ``prctl(PR_SET_PDEATHSIG, signum)``: the kernel sends `signum` to this process when the
    thread that started it ends (SIGKILL of the parent included); False where unavailable."""
    import ctypes
    import sys

    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(1, ctypes.c_ulong(signum), ctypes.c_ulong(0), ctypes.c_ulong(0), ctypes.c_ulong(0)) == 0
    except (OSError, AttributeError):
        return False


def start_eval_process(settings_json: str, parent_pid: int) -> None:
    """Initializer of an eval process (and of any other work process of the service): die with the server
    process, leave SIGINT to it, run at a lower priority, log to stderr like it, and open the stores once
    (:func:`process_catalogue`)."""
    import os
    import signal

    set_parent_death_signal(signal.SIGKILL)
    if os.getppid() != parent_pid:
        os._exit(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        os.nice(EVAL_NICE)
    except OSError:
        pass  # a priority the system refuses: evaluate at the server's own
    root = logging.getLogger()
    if not root.handlers:
        handler = logging.StreamHandler()
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        root.addHandler(handler)
    _PROCESS_CATALOGUE.append(Catalogue(ServiceSettings.from_json(settings_json)))


def process_catalogue() -> "Catalogue":
    """The catalogue of this work process (opened by :func:`start_eval_process`)."""
    return _PROCESS_CATALOGUE[0]


def surrogate_api_error(err: SurrogateError, work: str) -> ApiError:
    """The answer to a surrogate error met doing `work` in a work process: 400 for a bad reference or
    input; 500 for a stored surrogate that fails its checks (the details only in the log)."""
    if isinstance(err, InvalidReferenceError):
        return ApiError(400, "invalid_reference", str(err))
    if isinstance(err, InvalidInputError):
        return ApiError(400, "invalid_parameter", str(err))
    logger.error("refused %s: %s", work, err)
    return ApiError(500, "stored_surrogate_refused", "the store cannot answer this request (details in the "
                                                     "server log).")


def _in_eval_process(job: Any, *args: Any) -> bytes:
    """Run `job` with this process's catalogue; expected errors become :class:`ApiError` (picklable),
    as the application's exception handlers would word them."""
    try:
        return job(_PROCESS_CATALOGUE[0], *args)
    except SurrogateError as err:
        raise surrogate_api_error(err, "eval") from None


class EvalPool:
    """:data:`EVAL_PROCESSES` spawned processes for eval work, replaced if one of them dies."""

    def __init__(self, settings: ServiceSettings) -> None:
        self.settings = settings
        self.pool: Any = None

    def _new(self) -> Any:
        import multiprocessing
        import os
        from concurrent.futures import ProcessPoolExecutor

        return ProcessPoolExecutor(EVAL_PROCESSES, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=start_eval_process, initargs=(self.settings.to_json(), os.getpid()))

    def start(self) -> None:
        """Start the processes now, from the calling thread (which PR_SET_PDEATHSIG ties them to), without
        waiting for them: they import numpy and the stores while the server starts serving."""
        if self.pool is None:
            self.pool = self._new()
        for _ in range(EVAL_PROCESSES):
            self.pool.submit(int)

    async def run(self, job: Any, *args: Any) -> bytes:
        from concurrent.futures.process import BrokenProcessPool

        if self.pool is None:
            self.pool = self._new()
        pool = self.pool
        try:
            return await asyncio.get_running_loop().run_in_executor(pool, _in_eval_process, job, *args)
        except BrokenProcessPool:
            logger.error("an eval process died; starting new ones")
            if self.pool is pool:
                self.pool = self._new()
            raise ApiError(503, "busy", f"the evaluation was interrupted; retry in {RETRY_AFTER_S} s.",
                           {"retry-after": str(RETRY_AFTER_S)}) from None


