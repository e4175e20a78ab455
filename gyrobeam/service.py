"""The whole HTTP service: the stiffness surrogates' API (:mod:`surrogate.service`) and the dynamics
endpoints above it (docs/guide/service.rst). ``gyrobeam serve`` runs it.

This module sits above fem, surrogate and dynamics (``surrogate`` must not import ``dynamics``), so the
service that answers regions and yields is built here, on the surrogate service's application, front
door, limits and error format::

    POST /v1/regions    regions A-D, jump frequencies (Ω and Hz), max amplitude and pull-in of a batch of
                        operating points (the batched engine, :func:`dynamics.batch.engine.classify`)
    POST /v1/yield      the yield of a device's process spread at one operating point
                        (:func:`dynamics.analysis.wafer_yield.yield_estimate`), the fields of
                        ``gyrobeam dynamics yield --json``

Both are admitted like the stiffness service's large evaluations (at most
:data:`~gyrobeam.service_work.WORK_PROCESSES` in flight, :data:`~gyrobeam.service_work.MAX_WORK_WAITING`
waiting up to :data:`~gyrobeam.service_work.WORK_WAIT_S`, the rest 503 with ``Retry-After``), their
bodies bounded while they arrive, and their whole work done in processes of their own
(:mod:`gyrobeam.service_work`) within the work deadline (504 past it). Errors are the surrogate
service's ``{"error": {"status", "type", "message"}}``: 400 malformed, 404 unknown device or surrogate,
413/415 body, 422 refused by the device, the model or a validity domain.
"""

from __future__ import annotations

import os
from typing import Annotated, Any, Literal

from fastapi import Request
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field, StrictBool

from gyrobeam.service_work import (DEFAULT_DEVICE, DEFAULT_SURROGATE, DEFAULT_TARGET_HALF_WIDTH, DYNAMICS_SETTINGS_ENV,
                                   MAX_CHIP_TEMPERATURES, MAX_REGION_POINTS, MAX_REGIONS_BODY_BYTES,
                                   MAX_REGIONS_COMMAS, MAX_SEED, MAX_WORK_WAITING, MAX_YIELD_BODY_BYTES,
                                   MAX_YIELD_COMMAS, WORK_PROCESSES, WORK_WAIT_S, DynamicsSettings, WorkPool,
                                   regions_job, yield_job)
from surrogate.service import Admission, Device, ErrorBody, FrontDoor, HeavyRoute, json_body, no_query
from surrogate.service import create_app as create_surrogate_app
from surrogate.service_work import HEADERS, SETTINGS_ENV, ServiceSettings

__all__ = ["create_app", "worker_app", "APP_FACTORY"]

#: What ``gyrobeam serve`` hands to :func:`surrogate.server.serve`.
APP_FACTORY = "gyrobeam.service:worker_app"

Region = Literal["A", "B", "C", "D", "-"]
RegionPoints = Annotated[list[float], Field(min_length=1, max_length=MAX_REGION_POINTS)] | float


class RegionPoint(BaseModel):
    """One operating point of ``points``."""

    model_config = ConfigDict(extra="forbid")
    vd_V: float = Field(description="DC bias V_D in V, > 0")
    va_V: float = Field(description="AC drive amplitude V_A in V, > 0")
    theta_deg: float | None = Field(default=None, description="inclination θ in degrees (default 0)")
    temperature_K: float | None = Field(default=None, description="temperature in K (default: the device's reference)")


class RegionsRequest(BaseModel):
    """Operating points: equal-length arrays (or some of them a single number, broadcast), or ``points``, a
    list of objects; not both."""

    model_config = ConfigDict(extra="forbid")
    device: str = Field(default=DEFAULT_DEVICE, description="a shipped device, or one of the service's --device-dir")
    surrogate: str = Field(default=DEFAULT_SURROGATE, description="NAME[@VERSION], fitted for the device")
    points: Annotated[list[RegionPoint], Field(min_length=1, max_length=MAX_REGION_POINTS)] | None = Field(
        default=None, description="the operating points as objects, instead of the arrays")
    vd_V: RegionPoints | None = Field(default=None, description="DC bias V_D in V, > 0 (required without points)")
    va_V: RegionPoints | None = Field(default=None, description="AC drive amplitude V_A in V, > 0 (required without "
                                                                "points)")
    theta_deg: RegionPoints = Field(default=0.0, description="inclination θ in degrees, inside the surrogate's domain")
    temperature_K: RegionPoints | None = Field(
        default=None, description="temperature in K, inside the surrogate's domain (default: the device's "
                                  "[process.operating] reference_K, 300 K unless it says otherwise)")
    omega_z_rad_per_s: float = Field(default=50.0, description="angular rate in rad/s")
    force_law: Literal["taylor", "exact"] = Field(default="taylor", description="comb forces averaged")
    extrapolate: StrictBool = Field(default=False, description="allow (θ, T) outside the surrogate's domain")


class Regions(BaseModel):
    """Per-point arrays in the order of the request; null where a point has no such jump."""

    schema_: Literal["gyrobeam/regions"] = Field(alias="schema")
    schema_version: int
    device: Device
    surrogate: str = Field(description="exact NAME@VERSION")
    force_law: str
    omega_z_rad_per_s: float
    omega_window: list[float] = Field(description="Ω = drive frequency / f_x swept, dimensionless [lo, hi]")
    n_points: int
    vd_V: list[float]
    va_V: list[float]
    theta_deg: list[float]
    temperature_K: list[float]
    region: list[Region] = Field(description="A no jump, B jumps without pull-in, C pull-in on one sweep, D on "
                                             "both; '-' where the averaging does not hold (see reason)")
    valid: list[bool]
    reason: list[str]
    f_x_Hz: list[float] = Field(description="drive natural frequency f_x [Hz] at the point")
    up_jump_Omega: list[float | None]
    down_jump_Omega: list[float | None]
    up_jump_Hz: list[float | None] = Field(description="up-sweep jump frequency Ω·f_x [Hz]")
    down_jump_Hz: list[float | None] = Field(description="down-sweep jump frequency Ω·f_x [Hz]")
    max_A_d_m: list[float | None] = Field(description="largest drive amplitude on the sweeps [m]")
    pull_in_amplitude_m: list[float | None] = Field(description="static pull-in amplitude [m]")


class YieldRequest(BaseModel):
    """One operating point and the population: the device's tables, each optionally replaced."""

    model_config = ConfigDict(extra="forbid")
    device: str = Field(default=DEFAULT_DEVICE, description="a shipped device, or one of the service's --device-dir")
    surrogate: str = Field(default=DEFAULT_SURROGATE, description="NAME[@VERSION], fitted for the device")
    vd_V: float = Field(description="DC bias V_D in V, > 0")
    va_V: float = Field(description="AC drive amplitude V_A in V, > 0")
    theta_deg: float = Field(default=0.0, description="nominal θ in degrees where the spread does not spread it")
    force_law: Literal["taylor", "exact"] = "taylor"
    samples: int | None = Field(default=None, ge=1, le=MAX_CHIP_TEMPERATURES,
                                description=f"exactly this many chips; chips x operating temperatures at most "
                                            f"{MAX_CHIP_TEMPERATURES}")
    target_half_width: float | None = Field(
        default=None, gt=0, lt=0.5,
        description=f"double the sample from 256 until the Wilson 95 % half-width is at most this (default "
                    f"{DEFAULT_TARGET_HALF_WIDTH} when samples is not given); the most chips it can need, times "
                    f"the operating temperatures, at most {MAX_CHIP_TEMPERATURES}")
    seed: int = Field(default=0, ge=0, le=MAX_SEED, description="seed of the Sobol' scrambling")
    spread: dict[str, Any] | None = Field(default=None, description="replaces the device's [process.spread]")
    operating: dict[str, Any] | None = Field(default=None, description="replaces the device's [process.operating]")
    spec: dict[str, Any] | None = Field(default=None, description="keys replacing those of the device's [spec]")


class YieldAnswer(BaseModel):
    """The fields of ``gyrobeam dynamics yield --json``."""

    model_config = ConfigDict(extra="allow")
    yield_fraction: float = Field(alias="yield", description="pass fraction of the chips (dimensionless)")
    ci_low: float
    ci_high: float
    confidence: float
    n_samples: int
    n_pass: int
    failures: dict[str, int] = Field(description="chips failing each spec")
    worst: list[dict[str, Any]]
    ranking: list[dict[str, Any]]
    seed: int
    vd_V: float
    va_V: float
    temperatures_K: list[float]


_RESPONSES: dict[int | str, dict[str, Any]] = {
    400: {"model": ErrorBody, "description": "malformed request, or above a stated bound"},
    403: {"model": ErrorBody, "description": "the surrogate is unsigned (require-signed mode)"},
    404: {"model": ErrorBody, "description": "unknown device or surrogate"},
    "4XX": {"model": ErrorBody, "description": "other client errors: 405, 408, 413, 414, 415, 431"},
    422: {"model": ErrorBody, "description": "refused by the device, the model or a validity domain"},
    500: {"model": ErrorBody, "description": "the stored surrogate fails its integrity checks"},
    503: {"model": ErrorBody, "description": "too many dynamics requests in flight (see Retry-After)"},
    504: {"model": ErrorBody, "description": "the work passed the service's deadline and was stopped"},
}


def create_app(settings: ServiceSettings | None = None, dynamics: DynamicsSettings | None = None) -> FrontDoor:
    """The surrogate service of `settings` with the dynamics endpoints (`dynamics`: device folder, deadline).

    Raises
    ------
    SigningKeyError
        If the signature policy cannot be built (as :func:`surrogate.service.create_app`).
    """
    settings = settings or ServiceSettings()
    dynamics = dynamics or DynamicsSettings()
    door = create_surrogate_app(settings)
    app = door.app
    app.title = "gyrobeam service"
    app.description = ("Versioned K(θ, T) [N/m] and Γ(θ, T) [N/m³] surrogates (read-only), and the dynamics "
                       "they feed: regions A-D of operating points and the yield of a process spread.")
    pool = WorkPool(settings, dynamics)
    admission = Admission(WORK_PROCESSES, MAX_WORK_WAITING, WORK_WAIT_S, "dynamics requests")
    door.add_heavy_route("/v1/regions", HeavyRoute(admission, MAX_REGIONS_BODY_BYTES, MAX_REGIONS_COMMAS,
                                                   f"at most {MAX_REGION_POINTS} points"))
    door.add_heavy_route("/v1/yield", HeavyRoute(admission, MAX_YIELD_BODY_BYTES, MAX_YIELD_COMMAS,
                                                 "one operating point"))

    async def answered(job: Any, request: Request) -> Response:
        no_query(request)
        body = await pool.run(job, await json_body(request))
        return Response(body, media_type="application/json", headers=HEADERS)

    @app.post("/v1/regions", response_model=None, summary="Regions A-D of a batch of operating points",
              description=f"Regions A-D, jumps (Ω and Hz), largest drive amplitude and pull-in amplitude of up to "
                          f"{MAX_REGION_POINTS} operating points (the batched engine). Work at most the service's "
                          "deadline (504 past it).",
              responses={200: {"model": Regions, "description": "the region of every point"}, **_RESPONSES},
              openapi_extra={"requestBody": {"required": True, "content": {"application/json": {
                  "schema": RegionsRequest.model_json_schema()}}}})
    async def regions(request: Request) -> Response:
        """Regions A-D, jumps (Ω and Hz), largest drive amplitude and pull-in amplitude of a batch of
        operating points (the batched engine; docs/guide/service.rst)."""
        return await answered(regions_job, request)

    @app.post("/v1/yield", response_model=None, summary="Yield of a process spread at one operating point",
              description=f"The yield of the device's process spread at one (V_D, V_A) with its Wilson 95 % "
                          f"interval, failures by spec, worst chips and the failure ranking (the fields of "
                          f"`dynamics yield --json`); chips x operating temperatures at most "
                          f"{MAX_CHIP_TEMPERATURES}. Work at most the service's deadline (504 past it).",
              responses={200: {"model": YieldAnswer, "description": "the yield and its interval"}, **_RESPONSES},
              openapi_extra={"requestBody": {"required": True, "content": {"application/json": {
                  "schema": YieldRequest.model_json_schema()}}}})
    async def wafer_yield(request: Request) -> Response:
        """The yield of the device's process spread at one (V_D, V_A) (docs/guide/service.rst)."""
        return await answered(yield_job, request)

    app.state.work_pool = pool
    return door


def worker_app() -> Any:
    """The application factory of each server process of ``gyrobeam serve``: settings from
    ``$GYROBEAM_SERVICE_SETTINGS`` and ``$GYROBEAM_DYNAMICS_SETTINGS``; the eval and work processes
    started from this (the main) thread."""
    from surrogate.server import configure_logging

    configure_logging(os.environ.get("GYROBEAM_SERVICE_ACCESS_LOG", "1") == "1")
    door = create_app(ServiceSettings.from_json(os.environ.get(SETTINGS_ENV, "{}")),
                      DynamicsSettings.from_json(os.environ.get(DYNAMICS_SETTINGS_ENV, "{}")))
    door.app.state.eval_pool.start()
    door.app.state.work_pool.start()
    return door
