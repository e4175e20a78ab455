"""A read-only JSON HTTP API over a surrogate store (stdlib ``http.server``, no extra dependency).

Routes (all ``GET``; ``HEAD`` gives the same status and headers)::

    /health                                   {"status": "ok", ...}
    /openapi.json                             the OpenAPI 3.1 description of this API
    /surrogates                               built-in and stored surrogates with versions
    /surrogates/{name}                        versions of one surrogate
    /surrogates/{name}/{version}              one version (``version`` may be ``latest``)
    /surrogates/{name}/{version}/eval?theta_deg=…&temperature_K=…[&extrapolate=true]

``eval`` answers the fields of ``python -m surrogate eval --json``; repeated ``theta_deg`` and
``temperature_K`` evaluate many points (equal counts, or one of them given once and broadcast).
Bad requests answer 4xx with ``{"error": {"status", "type", "message"}}``: 400 malformed parameters or
names, 404 unknown routes, names or versions, 405 other methods, 422 points outside the validity domain.
A stored file failing its integrity or schema check is a server-side fault (500). Names and versions
are validated by :mod:`surrogate.store` before any path is built, and the service only ever returns
JSON built from parsed documents, never a file.
"""

from __future__ import annotations

import json
import logging
import math
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any
from urllib.parse import parse_qs, unquote, urlsplit

from surrogate.errors import (IntegrityError, InvalidReferenceError, OutOfDomainError, SchemaVersionError,
                              SurrogateError, UnknownSurrogateError)
from surrogate.payloads import describe, eval_payload, list_payload
from surrogate.store import SurrogateStore, parse_version, validate_name

logger = logging.getLogger(__name__)

MAX_POINTS = 10_000
_EVAL_PARAMS = ("theta_deg", "temperature_K", "extrapolate")
_TRUE, _FALSE = ("true", "1", "yes"), ("false", "0", "no")


class RequestError(Exception):
    """An HTTP error answer (status, short type, message)."""

    def __init__(self, status: int, message: str, kind: str = "bad_request") -> None:
        super().__init__(message)
        self.status, self.kind = status, kind


def _numbers(query: dict[str, list[str]], key: str) -> list[float]:
    if key not in query:
        raise RequestError(400, f"missing query parameter {key!r}; give it once or more, e.g. "
                                f"?theta_deg=0.5&temperature_K=300.", "missing_parameter")
    values = []
    for text in query[key]:
        try:
            value = float(text)
        except ValueError:
            raise RequestError(400, f"query parameter {key}={text!r} is not a number.", "invalid_parameter") from None
        if not math.isfinite(value):
            raise RequestError(400, f"query parameter {key}={text!r} must be a finite number.", "invalid_parameter")
        values.append(value)
    return values


class SurrogateService:
    """Routing and answers, independent of the socket layer: ``answer(method, target) -> (status, body)``."""

    def __init__(self, store: SurrogateStore) -> None:
        from surrogate import BUILTIN, load  # late: surrogate/__init__ imports nothing from here

        self.store, self._builtin, self._load = store, BUILTIN, load

    def answer(self, method: str, target: str) -> tuple[int, dict[str, Any]]:
        try:
            if method not in ("GET", "HEAD"):
                raise RequestError(405, f"method {method} is not allowed; this API is read-only (GET).",
                                   "method_not_allowed")
            return 200, self._route(target)
        except RequestError as err:
            return err.status, _error(err.status, err.kind, str(err))
        except InvalidReferenceError as err:
            return 400, _error(400, "invalid_reference", str(err))
        except UnknownSurrogateError as err:
            return 404, _error(404, "unknown_surrogate", str(err))
        except OutOfDomainError as err:
            return 422, _error(422, "out_of_domain", str(err))
        except (IntegrityError, SchemaVersionError) as err:
            logger.error("stored surrogate refused: %s", err)
            return 500, _error(500, "stored_surrogate_refused", str(err))
        except SurrogateError as err:
            return 400, _error(400, "bad_request", str(err))
        except Exception:  # noqa: BLE001 - a server must answer JSON even on a bug; logged with traceback
            logger.exception("internal error answering %s %s", method, target)
            return 500, _error(500, "internal_error", "internal server error (logged)")

    def respond(self, method: str, target: str) -> tuple[int, bytes]:
        """:meth:`answer` serialised as the JSON response body. Any failure, including a payload
        that cannot be serialised (e.g. a non-finite number), answers a JSON 500, never no answer."""
        try:
            status, payload = self.answer(method, target)
            return status, _encode(payload)
        except Exception:  # noqa: BLE001 - a server must answer JSON even on a bug; logged with traceback
            logger.exception("internal error serialising the answer to %s %s", method, target)
            return 500, _encode(_error(500, "internal_error", "internal server error (logged)"))

    def _route(self, target: str) -> dict[str, Any]:
        parts = urlsplit(target)
        segments = [unquote(s) for s in parts.path.split("/")[1:]]
        if segments and segments[-1] == "" and len(segments) > 1:
            segments = segments[:-1]
        try:
            query = parse_qs(parts.query, keep_blank_values=True, max_num_fields=2 * MAX_POINTS + 1)
        except ValueError as err:
            raise RequestError(400, f"malformed query string: {err}.", "invalid_query") from None
        route = tuple(segments)
        if route == ("health",):
            self._no_query(query)
            return {"status": "ok", "n_stored": len(self.store.names())}  # no server path to clients
        if route == ("openapi.json",):
            self._no_query(query)
            return OPENAPI
        if not route or route[0] != "surrogates" or len(route) > 4:
            raise RequestError(404, f"no route {parts.path!r}; see /openapi.json.", "not_found")
        if len(route) == 1:
            self._no_query(query)
            return list_payload(self.store, self._builtin)
        name = validate_name(route[1])
        if len(route) == 2:
            self._no_query(query)
            versions = [1] if name in self._builtin else self.store.versions(name)
            if not versions:
                raise UnknownSurrogateError(f"no surrogate named {name!r}; see /surrogates.")
            return {"name": name, "versions": versions, "latest": versions[-1], "builtin": name in self._builtin}
        version = parse_version(route[2])
        ref = f"{name}@{version if version is not None else 'latest'}"
        if len(route) == 3:
            self._no_query(query)
            return describe(self._load(ref, store=self.store.root))
        if route[3] != "eval":
            raise RequestError(404, f"no route {parts.path!r}; see /openapi.json.", "not_found")
        unknown = sorted(set(query) - set(_EVAL_PARAMS))
        if unknown:
            raise RequestError(400, f"unknown query parameter(s) {unknown}; allowed: {list(_EVAL_PARAMS)}.",
                               "invalid_parameter")
        theta, temp = _numbers(query, "theta_deg"), _numbers(query, "temperature_K")
        if not (len(theta) == len(temp) or len(theta) == 1 or len(temp) == 1):
            raise RequestError(400, f"got {len(theta)} theta_deg and {len(temp)} temperature_K values; give "
                                    "equal counts, or one of them once.", "invalid_parameter")
        if max(len(theta), len(temp)) > MAX_POINTS:
            raise RequestError(400, f"at most {MAX_POINTS} points per request.", "invalid_parameter")
        extrapolate = self._flag(query)
        surrogate = self._load(ref, store=self.store.root)
        single = len(theta) == 1 and len(temp) == 1
        return eval_payload(surrogate, theta[0] if single else theta, temp[0] if single else temp,
                            extrapolate=extrapolate)

    @staticmethod
    def _no_query(query: dict[str, list[str]]) -> None:
        if query:
            raise RequestError(400, f"this route takes no query parameters; got {sorted(query)}.",
                               "invalid_parameter")

    @staticmethod
    def _flag(query: dict[str, list[str]]) -> bool:
        values = query.get("extrapolate", ["false"])
        if len(values) != 1 or values[0].lower() not in _TRUE + _FALSE:
            raise RequestError(400, f"query parameter extrapolate={values!r} must be given once as true or false.",
                               "invalid_parameter")
        return values[0].lower() in _TRUE


def _error(status: int, kind: str, message: str) -> dict[str, Any]:
    return {"error": {"status": status, "type": kind, "message": message}}


def _encode(payload: dict[str, Any]) -> bytes:
    return (json.dumps(payload, allow_nan=False) + "\n").encode("utf-8")


class _Handler(BaseHTTPRequestHandler):
    server_version = "gyrobeam-surrogate"
    protocol_version = "HTTP/1.1"
    default_request_version = "HTTP/1.0"  # answer even malformed (HTTP/0.9-looking) requests with a status line
    timeout = 30  # seconds a client may keep a connection idle

    service: SurrogateService  # set on the subclass made by make_server

    def _respond(self, send_body: bool) -> None:
        status, body = self.service.respond(self.command, self.path)
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        if send_body:
            self.wfile.write(body)

    def do_GET(self) -> None:  # noqa: N802 - http.server's naming
        self._respond(send_body=True)

    def do_HEAD(self) -> None:  # noqa: N802
        self._respond(send_body=False)

    def send_error(self, code: int, message: str | None = None, explain: str | None = None) -> None:
        """http.server's own errors (bad request line, unknown method, oversized header) as JSON.
        An unsupported method is a client error here (405), not 501."""
        if code == HTTPStatus.NOT_IMPLEMENTED:
            code, message = HTTPStatus.METHOD_NOT_ALLOWED, f"method {self.command!r} is not allowed; use GET."
        text = message or HTTPStatus(code).phrase
        body = (json.dumps(_error(int(code), "http_error", text)) + "\n").encode("utf-8")
        self.log_error("code %d, message %s", code, text)
        self.send_response(code, text)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Connection", "close")
        self.end_headers()
        if self.command != "HEAD" and code >= 200 and code not in (204, 304):
            self.wfile.write(body)
        self.close_connection = True

    def __getattr__(self, name: str) -> Any:
        # Every other method (POST, PUT, DELETE, PATCH, OPTIONS, ...) answers 405 JSON.
        if name.startswith("do_"):
            return lambda: self._respond(send_body=True)
        raise AttributeError(name)

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - signature of http.server
        logger.info("%s %s", self.address_string(), format % args)


def make_server(store: SurrogateStore, host: str = "127.0.0.1", port: int = 0) -> ThreadingHTTPServer:
    """A threading HTTP server answering the API over `store`; port 0 picks a free port
    (``server.server_address`` tells which). Call ``serve_forever()`` to run it."""
    handler = type("SurrogateHandler", (_Handler,), {"service": SurrogateService(store)})
    return _Server((host, port), handler)


class _Server(ThreadingHTTPServer):
    daemon_threads = True
    request_queue_size = 128  # listen backlog: bursts of concurrent clients are queued, not dropped


_POINT_PARAMS = [
    {"name": "theta_deg", "in": "query", "required": True, "style": "form", "explode": True,
     "description": "Etching inclination θ in degrees; repeat for many points.",
     "schema": {"type": "array", "items": {"type": "number"}}},
    {"name": "temperature_K", "in": "query", "required": True, "style": "form", "explode": True,
     "description": "Temperature T in kelvin; repeat for many points (or give once to broadcast).",
     "schema": {"type": "array", "items": {"type": "number"}}},
    {"name": "extrapolate", "in": "query", "required": False, "description": "Allow points outside the domain.",
     "schema": {"type": "boolean", "default": False}},
]
_NAME_PARAM = {"name": "name", "in": "path", "required": True, "schema": {"type": "string",
               "pattern": "^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$"}}
_VERSION_PARAM = {"name": "version", "in": "path", "required": True,
                  "description": "A positive integer, vNNNN, or 'latest'.", "schema": {"type": "string"}}
_ERROR = {"description": "Error", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}}
_NUMBERS = {"oneOf": [{"type": "number"}, {"type": "array", "items": {"type": "number"}}]}

OPENAPI: dict[str, Any] = {
    "openapi": "3.1.0",
    "info": {"title": "gyrobeam stiffness surrogates", "version": "1",
             "description": "Read-only access to versioned K(θ, T) [N/m] and Γ(θ, T) [N/m³] surrogates."},
    "paths": {
        "/health": {"get": {"summary": "Liveness", "responses": {"200": {"description": "ok"}}}},
        "/surrogates": {"get": {"summary": "List surrogates and versions",
                                "responses": {"200": {"description": "built-in and stored surrogates"}}}},
        "/surrogates/{name}": {"get": {"summary": "Versions of one surrogate", "parameters": [_NAME_PARAM],
                                       "responses": {"200": {"description": "versions"}, "400": _ERROR,
                                                     "404": _ERROR}}},
        "/surrogates/{name}/{version}": {"get": {
            "summary": "One surrogate version (document, domain, provenance)",
            "parameters": [_NAME_PARAM, _VERSION_PARAM],
            "responses": {"200": {"description": "the surrogate"}, "400": _ERROR, "404": _ERROR}}},
        "/surrogates/{name}/{version}/eval": {"get": {
            "summary": "Evaluate K and Γ at one or many (θ, T) points",
            "parameters": [_NAME_PARAM, _VERSION_PARAM, *_POINT_PARAMS],
            "responses": {"200": {"description": "values", "content": {"application/json": {"schema": {
                "$ref": "#/components/schemas/Evaluation"}}}},
                "400": _ERROR, "404": _ERROR, "422": _ERROR}}},
    },
    "components": {"schemas": {
        "Evaluation": {"type": "object", "required": ["surrogate", "K_N_per_m", "Gamma_N_per_m3"], "properties": {
            "surrogate": {"type": "string", "description": "exact name@version"},
            "theta_deg": _NUMBERS, "temperature_K": _NUMBERS,
            "K_N_per_m": _NUMBERS, "Gamma_N_per_m3": _NUMBERS, "extrapolated": {"type": "boolean"}}},
        "Error": {"type": "object", "properties": {"error": {"type": "object", "properties": {
            "status": {"type": "integer"}, "type": {"type": "string"}, "message": {"type": "string"}}}}},
    }},
}
