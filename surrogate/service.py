"""The surrogate HTTP API: a FastAPI application over the shipped and the user store (read-only).

Routes (``GET`` routes also answer ``HEAD``; the OpenAPI 3.1 document is generated from the pydantic
models below and served at ``/openapi.json``; the interactive page ``/docs`` is Swagger UI served from
package data, so it works without internet access)::

    GET  /docs                                 Swagger UI over /openapi.json (assets under /docs/assets/)
    GET  /health                               {"status": "ok"|"degraded", "n_stored", "entries": [...]}
    GET  /surrogates                           built-in, shipped and user-store surrogates with versions
    GET  /surrogates/{name}                    versions of one surrogate
    GET  /surrogates/{name}/{version}          one version: domain, device, model, metrics, checksum
    GET  /surrogates/{name}/{version}/eval?theta_deg=…&temperature_K=…[&edge_shift_m=…&height_m=…][&extrapolate=true]
    POST /surrogates/{name}/{version}/eval     {"theta_deg": [...], "temperature_K": [...], "extrapolate": false}

``eval`` answers the fields of ``python -m surrogate eval --json``; many points are repeated query
parameters or JSON arrays (equal counts, or one side a single value that is broadcast), at most
:data:`MAX_POINTS` per request. Numbers are plain ASCII decimals (:mod:`surrogate.numbers`, the CLI's
parser). Errors are ``{"error": {"status", "type", "message"}}``: 400 malformed input, 403 unsigned in
require-signed mode, 404 unknown route, name or version, 405 method, 413 body too large, 415 not JSON,
422 outside the validity domain, 500 a stored version that fails its integrity checks (details only in
the server log); 503 with ``Retry-After`` when too many large evaluations are in flight (see below);
the connection guard of :mod:`surrogate.server` adds 408, 414, 431 and 503. Answers never carry server
paths, campaign paths or git commits unless the service was started with ``expose_provenance``;
``/health`` stays 200 and reports each entry's state.

**The event loop does no heavy work.** An eval above ``INLINE_BYTES`` of numbers (about 400 points)
runs whole (JSON or query parsing, number checks, loading, evaluation, encoding) in a pool of
:data:`~surrogate.service_work.EVAL_PROCESSES` processes (threads would not do: the JSON decoder and
encoder hold the interpreter lock for tens of milliseconds per batch, which starved the loop); a smaller
one, under a millisecond of work, is answered on the loop (a process hop would cost more than it; its
load is the store's cache check, five ``lstat`` calls, unless the version changed). ``/health``, the
listings and the documents are read in one store thread. So the loop answers
``/health`` within a second under any load the limits admit. Heavy evals (and bodies of unknown length)
are admitted at most ``MAX_HEAVY_IN_FLIGHT`` at a time per process, at most ``MAX_HEAVY_WAITING`` more
wait up to ``HEAVY_WAIT_S`` for a slot, and the rest are answered 503 at once (by the connection guard,
before the body is read, while the server is saturated); the bounds are in :mod:`surrogate.service_work`.
The point cap is enforced while the body arrives: its ``Content-Length`` first, then a running count of commas (a valid
body has at most ``2 * (MAX_POINTS - 1) + 2``), so an oversized batch is refused after its first 40 kB.

A service built on this one adds POST routes whose work also runs in processes with
:meth:`FrontDoor.add_heavy_route`: each :class:`HeavyRoute` has its own :class:`Admission` (slots, waiting
room, 503) and body bounds, applied by the front door and the connection guard exactly as for the evals
(``gyrobeam.service`` adds the dynamics endpoints so, above this package, which imports no dynamics).
"""

from __future__ import annotations

import asyncio
import json
import logging
import re
import time
from dataclasses import dataclass
from typing import Annotated, Any, Literal, MutableMapping

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field, StrictBool
from starlette.exceptions import HTTPException as StarletteHTTPException

from surrogate.errors import InvalidInputError, InvalidReferenceError, SurrogateError
from surrogate.numbers import shown
from surrogate.payloads import describe
from surrogate.service_work import (ACCESS_LOG_BURST, ACCESS_LOG_PER_S, HEAVY_WAIT_S, INLINE_BYTES, MAX_BODY_BYTES,
                                    MAX_BODY_COMMAS, MAX_HEAVY_IN_FLIGHT, MAX_HEAVY_WAITING,
                                    MAX_LOGGED_TARGET, MAX_POINTS, PROCESS_AXES, RETRY_AFTER_S, ApiError, Catalogue,
                                    EvalPool, ServiceSettings, error_bytes, get_job, parse_query, post_job)
from surrogate.service_work import HEADERS as _HEADERS
from surrogate.store import validate_name

logger = logging.getLogger(__name__)
access_logger = logging.getLogger("surrogate.access")



# --------------------------------------------------------------------------- pydantic models (OpenAPI)
Numbers = float | list[float]


class ErrorDetail(BaseModel):
    status: int = Field(description="HTTP status code")
    type: str = Field(description="short machine-readable kind, e.g. invalid_parameter, out_of_domain")
    message: str = Field(description="one line naming the value and what is allowed")


class ErrorBody(BaseModel):
    error: ErrorDetail


class HealthEntry(BaseModel):
    entry: str = Field(description="NAME@VERSION, or the refused directory entry")
    source: Literal["shipped", "user"]
    status: Literal["ok", "refused"]
    check: str | None = Field(default=None, description="the check a refused entry failed: listing, sha256, "
                                                        "signature, document or identity")
    signature: Literal["verified", "unsigned", "untrusted signer", "not checked"] | None = Field(
        default=None, description="signature state of an entry that passed its checks (docs/guide/surrogates.rst)")
    reason: str | None = None


class Trust(BaseModel):
    trusted_keys: list[str] = Field(description="key ids trusted for user-store versions")
    require_signed: bool


class Health(BaseModel):
    status: Literal["ok", "degraded"] = Field(description="degraded: some entry is refused (still HTTP 200)")
    n_stored: int = Field(description="stored versions (shipped and user) that pass their checks")
    n_unverified: int = Field(description="user versions served without a verified signature although a key is "
                                          "trusted (unsigned, or signed only by keys not trusted)")
    trust: Trust
    entries: list[HealthEntry]


class Versions(BaseModel):
    name: str
    versions: list[int]
    latest: int
    builtin: bool
    source: Literal["built-in", "shipped", "user"]


class SurrogateList(BaseModel):
    surrogates: list[Versions]


class Device(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str
    sha256: str | None = None
    stiffness_sha256: str | None = None


class SurrogateInfo(BaseModel):
    surrogate: str = Field(description="exact NAME@VERSION")
    builtin: bool
    source: Literal["built-in", "shipped", "user"]
    domain: dict[str, list[float]] = Field(description="theta_deg [deg] and temperature_K [K] as [lo, hi]")
    device: Device
    form: str | None = None
    created_utc: str | None = None
    model: dict[str, Any] | None = None
    metrics: dict[str, Any] | None = None
    document_sha256: str | None = None
    signed_by: list[str] | None = Field(default=None, description="trusted key ids whose signatures verified")
    document: dict[str, Any] | None = Field(default=None, description="only with --expose-provenance")
    provenance: dict[str, Any] | None = Field(default=None, description="only with --expose-provenance")


class Evaluation(BaseModel):
    surrogate: str = Field(description="exact NAME@VERSION")
    theta_deg: Numbers
    temperature_K: Numbers
    K_N_per_m: Numbers = Field(description="linear stiffness K [N/m]")
    Gamma_N_per_m3: Numbers = Field(description="cubic stiffness Γ [N/m³]")
    edge_shift_m: Numbers | None = Field(default=None, description="process edge shift [m] (surrogates over it)")
    height_m: Numbers | None = Field(default=None, description="process device-layer thickness [m] (surrogates over it)")
    K_std_N_per_m: Numbers | None = Field(default=None, description="predictive sd of K [N/m] (Gaussian process)")
    Gamma_std_N_per_m3: Numbers | None = Field(default=None, description="predictive sd of Γ [N/m³] (Gaussian process)")
    extrapolated: bool


Points = Annotated[list[float], Field(min_length=1, max_length=MAX_POINTS)] | float


class EvalRequest(BaseModel):
    """A batch of (θ [deg], T [K]) points: equal-length arrays, or one side a single number."""

    model_config = ConfigDict(extra="forbid")
    theta_deg: Points = Field(description="inclination θ in degrees")
    temperature_K: Points = Field(description="temperature T in kelvin")
    edge_shift_m: Points | None = Field(default=None, description="process edge shift in m (surrogates over it)")
    height_m: Points | None = Field(default=None, description="process thickness in m (surrogates over it)")
    extrapolate: StrictBool = Field(default=False, description="allow points outside the validity domain")


def _json_response(payload: Any, status: int = 200, headers: dict[str, str] | None = None) -> Response:
    body = json.dumps(payload, allow_nan=False).encode("utf-8") + b"\n"
    return Response(body, status_code=status, media_type="application/json", headers={**_HEADERS, **(headers or {})})


def _error_response(err: ApiError) -> Response:
    return Response(error_bytes(err.status, err.kind, str(err)), status_code=err.status,
                    media_type="application/json", headers={**_HEADERS, **err.headers})


# --------------------------------------------------------------------------- request parsing
def _query(request: Request) -> dict[str, list[str]]:
    return parse_query(request.scope.get("query_string", b""))


def no_query(request: Request) -> None:
    """Refuse (400) a query string on a route that takes none."""
    query = _query(request)
    if query:
        raise ApiError(400, "invalid_parameter", f"this route takes no query parameters; got "
                                                 f"{[shown(k) for k in sorted(query)][:5]}.")


async def json_body(request: Request) -> bytes:
    """The raw body of a POST that takes JSON (415 for another media type; parsed off the loop)."""
    media = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if media != "application/json":
        raise ApiError(415, "unsupported_media_type", f"the body must be application/json; got "
                                                      f"{shown(media or 'no Content-Type', 60)}.")
    return await request.body()


# --------------------------------------------------------------------------- the application
_ERRORS: dict[int | str, dict[str, Any]] = {400: {"model": ErrorBody, "description": "malformed request"},
           404: {"model": ErrorBody, "description": "unknown name or version"},
           "4XX": {"model": ErrorBody, "description": "other client errors: 405 method, 408 request not received in "
                                                      "time, 413/414/431 too large"},
           503: {"model": ErrorBody, "description": "every connection slot is busy answering a request, or too many "
                                                      "large evaluations are in flight (see Retry-After)"}}
_STORED_ERRORS: dict[int | str, dict[str, Any]] = {403: {"model": ErrorBody, "description": "unsigned (require-signed mode)"},
                  500: {"model": ErrorBody, "description": "the stored version fails its integrity checks"}}
#: Path parameters of the eval routes, declared here: those handlers read ``request.path_params`` directly
#: (FastAPI's per-parameter validation costs about a fifth of an eval answer; the store validates them).
_PATH_PARAMETERS = [
    {"name": "name", "in": "path", "required": True, "description": "surrogate name",
     "schema": {"type": "string", "pattern": "^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$"}},
    {"name": "version", "in": "path", "required": True, "description": "N, vNNNN or latest",
     "schema": {"type": "string"}},
]
_QUERY_PARAMETERS = [
    {"name": "theta_deg", "in": "query", "required": True, "style": "form", "explode": True,
     "description": "Inclination θ in degrees (plain ASCII decimal); repeat for many points.",
     "schema": {"type": "array", "items": {"type": "number"}, "minItems": 1, "maxItems": MAX_POINTS}},
    {"name": "temperature_K", "in": "query", "required": True, "style": "form", "explode": True,
     "description": "Temperature T in kelvin; repeat for many points (or give once to broadcast).",
     "schema": {"type": "array", "items": {"type": "number"}, "minItems": 1, "maxItems": MAX_POINTS}},
    *({"name": axis, "in": "query", "required": False, "style": "form", "explode": True,
       "description": f"Process axis {axis} in metres, for a surrogate over it; repeat or give once.",
       "schema": {"type": "array", "items": {"type": "number"}, "minItems": 1, "maxItems": MAX_POINTS}}
      for axis in PROCESS_AXES),
    {"name": "extrapolate", "in": "query", "required": False, "description": "Allow points outside the domain.",
     "schema": {"type": "boolean", "default": False}},
]


def create_app(settings: ServiceSettings | None = None) -> "FrontDoor":
    """The service over the shipped store and the user store of `settings`: the FastAPI application
    behind its :class:`FrontDoor` (whose ``app`` attribute is the FastAPI object).

    Raises
    ------
    SigningKeyError
        If the signature policy cannot be built (unreadable key, signatures required without a key).
    """
    settings = settings or ServiceSettings()
    catalogue = Catalogue(settings)
    eval_pool = EvalPool(settings)
    app = FastAPI(title="gyrobeam stiffness surrogates", version="2",
                  description="Read-only access to versioned K(θ, T) [N/m] and Γ(θ, T) [N/m³] surrogates.",
                  docs_url=None, redoc_url=None, swagger_ui_oauth2_redirect_url=None, redirect_slashes=False)
    app.state.catalogue = catalogue

    async def evaluated(job: Any, size: int, *args: Any) -> Response:
        """`job`'s answer: in the eval processes if the request is heavy (`size` bytes of numbers above
        INLINE_BYTES), else here (at most about 400 points: under a millisecond, less than the hop)."""
        body = await eval_pool.run(job, *args) if size > INLINE_BYTES else job(catalogue, *args)
        return Response(body, media_type="application/json", headers=_HEADERS)

    heads: list[tuple[str, Any]] = []

    def get(path: str, **options: Any) -> Any:
        """Register a GET route, and (after all others, so GET matches first) HEAD on the same handler:
        HEAD is GET without the body, not listed in the schema."""
        def register(endpoint: Any) -> Any:
            heads.append((path, endpoint))
            return app.get(path, **options)(endpoint)
        return register

    @app.exception_handler(ApiError)
    async def _api_error(request: Request, err: ApiError) -> Response:
        return _error_response(err)

    @app.exception_handler(InvalidReferenceError)
    async def _bad_reference(request: Request, err: InvalidReferenceError) -> Response:
        return _error_response(ApiError(400, "invalid_reference", str(err)))

    @app.exception_handler(InvalidInputError)
    async def _bad_input(request: Request, err: InvalidInputError) -> Response:
        return _error_response(ApiError(400, "invalid_parameter", str(err)))

    @app.exception_handler(SurrogateError)
    async def _surrogate_error(request: Request, err: SurrogateError) -> Response:
        logger.error("refused %s %s: %s", request.method, request.url.path[:MAX_LOGGED_TARGET], err)
        return _error_response(ApiError(500, "stored_surrogate_refused", "the store cannot answer this request "
                                                                          "(details in the server log)."))

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, err: StarletteHTTPException) -> Response:
        kind = {404: "not_found", 405: "method_not_allowed"}.get(err.status_code, "http_error")
        message = {404: f"no route {shown(request.url.path, 80)}; see /openapi.json.",
                   405: f"method {shown(request.method, 20)} is not allowed here; allowed: "
                        f"{(err.headers or {}).get('allow', 'GET, HEAD')}."}.get(err.status_code, str(err.detail))
        return _error_response(ApiError(err.status_code, kind, message, dict(err.headers or {})))

    @app.exception_handler(Exception)
    async def _bug(request: Request, err: Exception) -> Response:
        # Starlette answers with this, then re-raises to the front door, which logs it once.
        return _error_response(ApiError(500, "internal_error", "internal server error (logged)."))

    @app.exception_handler(RequestValidationError)
    async def _validation_error(request: Request, err: RequestValidationError) -> Response:
        first = err.errors()[0] if err.errors() else {"loc": (), "msg": "invalid request"}
        return _error_response(ApiError(400, "invalid_parameter", f"{'.'.join(map(str, first['loc']))}: "
                                                                  f"{first['msg']}."))

    @get("/docs", include_in_schema=False)
    async def docs(request: Request) -> Response:
        """Swagger UI over /openapi.json, its script and style served from package data."""
        no_query(request)
        from fastapi.openapi.docs import get_swagger_ui_html

        page = get_swagger_ui_html(openapi_url="/openapi.json", title=f"{app.title} - API",
                                   swagger_js_url=f"{_DOCS_ASSETS}/swagger-ui-bundle.js",
                                   swagger_css_url=f"{_DOCS_ASSETS}/swagger-ui.css",
                                   swagger_favicon_url=f"{_DOCS_ASSETS}/favicon.png",
                                   swagger_ui_parameters={"validatorUrl": None})  # the default validator is online
        return Response(page.body, media_type="text/html", headers=_HEADERS)

    @get("/docs/assets/{asset}", include_in_schema=False)
    async def docs_asset(asset: str, request: Request) -> Response:
        no_query(request)
        return Response(_docs_asset(asset), media_type=_DOCS_FILES[asset],
                        headers={**_HEADERS, "cache-control": "public, max-age=86400"})

    @get("/health", response_model=None,
                   responses={200: {"model": Health, "description": "the service and each stored entry"},
                              400: _ERRORS[400], "4XX": _ERRORS["4XX"], 503: _ERRORS[503]})
    async def health(request: Request) -> Response:
        """Liveness and the state of every stored version; 200 even when some entry is refused."""
        no_query(request)
        return _json_response(await catalogue.health_off_loop())

    @get("/surrogates", response_model=None,
                   responses={200: {"model": SurrogateList, "description": "built-in, shipped and user surrogates"},
                              400: _ERRORS[400], "4XX": _ERRORS["4XX"], 503: _ERRORS[503]})
    async def surrogates(request: Request) -> Response:
        """List surrogates and their versions that pass their checks (refused ones: see /health)."""
        no_query(request)
        return _json_response({"surrogates": await catalogue.listing_off_loop()})

    @get("/surrogates/{name}", response_model=None,
                   responses={200: {"model": Versions, "description": "versions"}, **_ERRORS})
    async def versions(name: str, request: Request) -> Response:
        """Versions of one surrogate."""
        no_query(request)
        found, source = await catalogue.off_loop(catalogue.versions, validate_name(name))
        return _json_response({"name": name, "versions": found, "latest": found[-1], "builtin": source == "built-in",
                               "source": source})

    @get("/surrogates/{name}/{version}", response_model=None,
                   responses={200: {"model": SurrogateInfo, "description": "the surrogate version"}, **_ERRORS,
                              **_STORED_ERRORS})
    async def info(name: str, version: str, request: Request) -> Response:
        """One surrogate version (``version``: N, vNNNN or latest): domain, device, model, metrics, checksum."""
        no_query(request)
        surrogate = await catalogue.off_loop(catalogue.load, validate_name(name), version)
        return _json_response(describe(surrogate, provenance=settings.expose_provenance))

    eval_responses = {200: {"model": Evaluation, "description": "K and Γ at the points"}, **_ERRORS,
                      **_STORED_ERRORS, 422: {"model": ErrorBody, "description": "a point outside the domain"}}

    @get("/surrogates/{name}/{version}/eval", response_model=None,
                   responses=eval_responses, openapi_extra={"parameters": _PATH_PARAMETERS + _QUERY_PARAMETERS})
    async def evaluate_get(request: Request) -> Response:
        """Evaluate K and Γ at one or many (θ, T) points given as query parameters."""
        query = request.scope.get("query_string", b"")
        return await evaluated(get_job, len(query), query, request.path_params["name"], request.path_params["version"])

    @app.post("/surrogates/{name}/{version}/eval", response_model=None,
              responses={**eval_responses, 413: {"model": ErrorBody, "description": "body too large"},
                         415: {"model": ErrorBody, "description": "not application/json"}},
              openapi_extra={"parameters": _PATH_PARAMETERS, "requestBody": {"required": True, "content": {
                  "application/json": {
                  "schema": EvalRequest.model_json_schema()}}}})
    async def evaluate_post(request: Request) -> Response:
        """Evaluate K and Γ at a batch of up to 10,000 (θ, T) points given as a JSON body."""
        no_query(request)
        raw = await json_body(request)
        return await evaluated(post_job, len(raw), raw, request.path_params["name"], request.path_params["version"])

    for path, endpoint in heads:
        app.add_api_route(path, endpoint, methods=["HEAD"], include_in_schema=False, response_model=None)
    app.state.eval_pool = eval_pool
    return FrontDoor(app, settings)


#: Swagger UI 5 (it renders OpenAPI 3.1; the 4.x of ``swagger-ui-bundle`` does not) from the
#: ``fastapi-offline`` package's data, served under this prefix with these media types.
_DOCS_ASSETS = "/docs/assets"
_DOCS_FILES = {"swagger-ui-bundle.js": "text/javascript", "swagger-ui.css": "text/css", "favicon.png": "image/png"}


def _docs_asset(name: str) -> bytes:
    if name not in _DOCS_FILES:
        raise ApiError(404, "not_found", f"no asset {shown(name, 60)}; see /docs.")
    from importlib import resources

    return resources.files("fastapi_offline").joinpath("static", name).read_bytes()


# --------------------------------------------------------------------------- the front door (ASGI)
class _Disconnected(Exception):
    """The client went away before sending the whole request."""


#: ``Host`` is ``host[:port]``: a DNS name or IPv4 address, or an IPv6 address in brackets, and digits.
_HOST = re.compile(r"(\[[0-9a-f:.]+\]|[a-z0-9.-]+)(?::([0-9]{1,5}))?", re.ASCII)


def _host_of(value: str) -> str | None:
    """The host of a ``Host`` header value (lower case, IPv6 without brackets), or None if malformed."""
    match = _HOST.fullmatch(value.strip().lower())
    if match is None or (match.group(2) is not None and int(match.group(2)) > 65535):
        return None
    host = match.group(1)
    return host[1:-1] if host.startswith("[") else host


class _AccessLog:
    """At most :data:`ACCESS_LOG_PER_S` access-log lines per second (a burst of :data:`ACCESS_LOG_BURST`);
    lines beyond that are counted and reported in one line per 10 s, so a flood cannot fill a disk."""

    def __init__(self) -> None:
        self.tokens, self.refilled, self.suppressed, self.reported = float(ACCESS_LOG_BURST), 0.0, 0, 0.0

    def line(self, *args: Any) -> None:
        if not access_logger.isEnabledFor(logging.INFO):
            return
        now = time.monotonic()
        self.tokens = min(float(ACCESS_LOG_BURST), self.tokens + (now - self.refilled) * ACCESS_LOG_PER_S)
        self.refilled = now
        if self.suppressed and now - self.reported >= 10.0:
            access_logger.warning("access log: %d lines suppressed in the last %.0f s (at most %d lines/s)",
                                  self.suppressed, now - self.reported, ACCESS_LOG_PER_S)
            self.suppressed, self.reported = 0, now
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            access_logger.info(*args)
        else:
            if not self.suppressed:
                self.reported = now
            self.suppressed += 1


class Admission:
    """Admission of one kind of heavy request: at most `in_flight` at a time, at most `waiting` more waiting
    up to `wait_s` for a slot, the rest refused at once (503 with Retry-After). `what` names the requests
    in the refusal ("large evaluations")."""

    def __init__(self, in_flight: int, waiting: int, wait_s: float, what: str) -> None:
        self.in_flight, self.max_waiting, self.wait_s, self.what = in_flight, waiting, wait_s, what
        self.slots: asyncio.Semaphore | None = None  # made in the serving loop
        self.waiting = 0

    def saturated(self) -> bool:
        """Every slot taken and the waiting room full: a new request would be refused now."""
        return self.slots is not None and self.slots.locked() and self.waiting >= self.max_waiting

    def busy_message(self) -> str:
        return f"{self.in_flight} {self.what} are in flight and {self.max_waiting} waiting; retry in {RETRY_AFTER_S} s."

    async def enter(self) -> bool:
        """Take a slot (True; :meth:`leave` gives it back), or False if refused."""
        if self.slots is None:
            self.slots = asyncio.Semaphore(self.in_flight)
        if self.saturated():
            return False
        self.waiting += 1
        try:
            await asyncio.wait_for(self.slots.acquire(), self.wait_s)
        except asyncio.TimeoutError:
            return False
        finally:
            self.waiting -= 1
        return True

    def leave(self) -> None:
        if self.slots is not None:
            self.slots.release()


@dataclass(frozen=True)
class HeavyRoute:
    """A POST route whose work runs off the loop: its admission, and the bounds its body is held to while it
    arrives (bytes, and commas: a valid body has at most `max_commas`, so an oversized batch is refused
    early); `points` names the bound in the refusal ("at most 2000 points per request")."""

    admission: Admission
    max_body_bytes: int
    max_commas: int
    points: str


class FrontDoor:
    """The ASGI layer in front of the FastAPI app: HTTP version, ``Host`` (required for HTTP/1.1, and
    checked against the allow-list), admission of eval work, the body limits (read whole before routing,
    refused as soon as it is known to be too large), a relative redirect for a trailing slash, at most
    :data:`ACCESS_LOG_PER_S` access-log lines per second, and a JSON 500 if the application fails.

    Attributes
    ----------
    app : FastAPI
        The application behind it (its ``openapi()`` is the API description).
    """

    def __init__(self, app: FastAPI, settings: ServiceSettings) -> None:
        self.app, self.settings = app, settings
        self.allowed_hosts = frozenset(h.lower() for h in settings.allowed_hosts)
        self.eval_admission = Admission(MAX_HEAVY_IN_FLIGHT, MAX_HEAVY_WAITING, HEAVY_WAIT_S, "large evaluations")
        self.heavy_routes: dict[str, HeavyRoute] = {}
        self.access_log = _AccessLog()

    def add_heavy_route(self, path: str, route: HeavyRoute) -> None:
        """Admit POSTs to `path` (an exact path) by `route` instead of as an ordinary request."""
        self.heavy_routes[path] = route

    def openapi(self) -> dict[str, Any]:
        return self.app.openapi()

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = time.perf_counter()
        answer: dict[str, Any] = {"status": 0, "bytes": 0, "note": ""}
        admission: Admission | None = None   # the admission whose slot this request holds (released below)
        async def send_logged(message: MutableMapping[str, Any]) -> None:
            if message["type"] == "http.response.start":
                answer["status"] = message["status"]
            elif message["type"] == "http.response.body":
                answer["bytes"] += len(message.get("body", b""))
            await send(message)

        try:
            refusal = self._refusal(scope)
            if refusal is not None:
                await _send_error(send_logged, *refusal)
                return
            if scope["method"] in ("GET", "HEAD") and len(scope["path"]) > 1 and scope["path"].endswith("/"):
                await _redirect_without_slash(send_logged, scope)
                return
            gate = self._admission(scope)
            if gate is not None:
                if not await gate.enter():
                    await _send_error(send_logged, 503, "busy", gate.busy_message(), close=True,
                                      headers={"retry-after": str(RETRY_AFTER_S)})
                    return
                admission = gate
            if scope["method"] == "POST":
                body = await self._read_body(scope, receive)
                receive = _replay(body, receive)
            await self.app(scope, receive, send_logged)
        except ApiError as err:
            await _send_error(send_logged, err.status, err.kind, str(err), close=True)
        except _Disconnected:
            answer["note"] = (scope.get("gyrobeam.closed_by")
                              or " (client disconnected before sending the whole request)")
        except Exception:  # noqa: BLE001 - a server answers JSON even on a bug; logged once with its traceback
            logger.exception("internal error answering %s %s", scope.get("method"), _target(scope))
            if answer["status"] == 0:
                await _send_error(send_logged, 500, "internal_error", "internal server error (logged).", close=True)
        finally:
            if admission is not None:
                admission.leave()
            client = scope.get("client") or ("-", 0)
            self.access_log.line('%s:%s "%s %s HTTP/%s" %s %dB %.1fms%s', client[0], client[1],
                                 shown(scope.get("method", "-"), 16)[1:-1], _target(scope), scope.get("http_version"),
                                 answer["status"] or "-", answer["bytes"], 1e3 * (time.perf_counter() - started),
                                 answer["note"])

    def busy_refusal(self, target: bytes, headers: list[tuple[bytes, bytes]]) -> str | None:
        """The 503 message for a POST to `target` with `headers` if it would be refused now, else None
        (called by the connection guard before the body is read, so a flood of batches costs the loop
        only their heads)."""
        path = target.split(b"?", 1)[0].decode("latin-1")
        route = self.heavy_routes.get(path)
        if route is not None:
            return route.admission.busy_message() if route.admission.saturated() else None
        if not self.eval_admission.saturated() or not path.endswith("/eval"):
            return None
        lengths = [v for k, v in headers if k.lower() == b"content-length"]
        heavy = not lengths or not lengths[0].isdigit() or int(lengths[0]) > INLINE_BYTES
        return self.eval_admission.busy_message() if heavy else None

    def _admission(self, scope: dict[str, Any]) -> Admission | None:
        """The admission a request must pass: its heavy route's (POST), the evals' for a heavy eval (a body
        or query above INLINE_BYTES, or a body of unknown length), None for a light request (answered on
        the loop, not counted)."""
        if scope["method"] == "POST" and scope["path"] in self.heavy_routes:
            return self.heavy_routes[scope["path"]].admission
        if not scope["path"].endswith("/eval"):
            return None
        if scope["method"] == "POST":
            lengths = [v for k, v in scope["headers"] if k == b"content-length"]
            heavy = not lengths or not lengths[0].isdigit() or int(lengths[0]) > INLINE_BYTES
        else:
            heavy = len(scope.get("query_string", b"")) > INLINE_BYTES
        return self.eval_admission if heavy else None

    def _refusal(self, scope: dict[str, Any]) -> tuple[int, str, str] | None:
        if scope.get("http_version") not in ("1.0", "1.1"):
            return 400, "unsupported_http_version", (f"HTTP/{shown(scope.get('http_version'))[1:-1]} is not served; "
                                                     "use HTTP/1.1 or HTTP/1.0.")
        hosts = [v for k, v in scope["headers"] if k == b"host"]
        if len(hosts) > 1 or (not hosts and scope["http_version"] == "1.1"):
            return 400, "invalid_host", "an HTTP/1.1 request needs exactly one Host header."
        if self.allowed_hosts:
            text = hosts[0].decode("latin-1") if hosts else ""
            host = _host_of(text)
            if host not in self.allowed_hosts:
                return 400, "invalid_host", f"Host {shown(text, 60)} is not served here."
        return None

    async def _read_body(self, scope: dict[str, Any], receive: Any) -> bytes:
        """The whole body, refused (413, 400) as soon as its Content-Length or what has arrived shows that
        it is too large or holds more values than its route may."""
        route = self.heavy_routes.get(scope["path"])
        if route is not None:
            max_bytes, max_commas, points = route.max_body_bytes, route.max_commas, route.points
        elif scope["path"].endswith("/eval"):
            max_bytes, max_commas, points = MAX_BODY_BYTES, MAX_BODY_COMMAS, f"at most {MAX_POINTS} points"
        else:
            max_bytes, max_commas, points = MAX_BODY_BYTES, None, ""
        for key, value in scope["headers"]:
            if key == b"content-length" and (not value.isdigit() or int(value) > max_bytes):
                raise ApiError(413, "body_too_large", f"the body may have at most {max_bytes} bytes"
                                                      + (f" ({points} per request)." if points else "."))
        chunks, total, commas = [], 0, 0
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                raise _Disconnected
            chunk = message.get("body", b"")
            total += len(chunk)
            if total > max_bytes:
                raise ApiError(413, "body_too_large", f"the body may have at most {max_bytes} bytes.")
            if max_commas is not None:
                commas += chunk.count(b",")
                if commas > max_commas:
                    raise ApiError(400, "invalid_parameter", f"the body holds more than {max_commas} "
                                                             f"separators: {points} per request.")
            chunks.append(chunk)
            if not message.get("more_body", False):
                return b"".join(chunks)


def _target(scope: dict[str, Any]) -> str:
    raw = scope.get("raw_path", b"") + (b"?" + scope["query_string"] if scope.get("query_string") else b"")
    text = ascii(raw.decode("latin-1")[:MAX_LOGGED_TARGET])[1:-1]
    return text + ("..." if len(raw) > MAX_LOGGED_TARGET else "")


def _replay(body: bytes, receive: Any) -> Any:
    sent = False

    async def replay() -> dict[str, Any]:
        nonlocal sent
        if not sent:
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return replay


async def _redirect_without_slash(send: Any, scope: dict[str, Any]) -> None:
    """307 to the same path without its trailing slashes, as a relative reference (never built from the
    ``Host`` header, and never ``//host``, which a browser would read as another server)."""
    path = "/" + scope.get("raw_path", scope["path"].encode("ascii", "replace")).decode("latin-1").strip("/")
    query = scope.get("query_string", b"").decode("latin-1")
    location = (path + ("?" + query if query else "")).encode("latin-1")
    await send({"type": "http.response.start", "status": 307,
                "headers": [(b"location", location), (b"content-length", b"0"),
                            *((k.encode(), v.encode()) for k, v in _HEADERS.items())]})
    await send({"type": "http.response.body", "body": b"", "more_body": False})


async def _send_error(send: Any, status: int, kind: str, message: str, close: bool = False,
                      headers: dict[str, str] | None = None) -> None:
    body = error_bytes(status, kind, message)
    fields = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
              *((k.encode(), v.encode()) for k, v in {**_HEADERS, **(headers or {})}.items())]
    if close:
        fields.append((b"connection", b"close"))
    await send({"type": "http.response.start", "status": status, "headers": fields})
    await send({"type": "http.response.body", "body": body, "more_body": False})
