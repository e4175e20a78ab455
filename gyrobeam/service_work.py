"""The work of the dynamics endpoints, run in the service's work processes (docs/guide/service.rst).

``POST /v1/regions`` and ``POST /v1/yield`` are answered here, whole (JSON parsing, number checks, the
device and the surrogate, the analysis, encoding), in :data:`WORK_PROCESSES` spawned processes of their
own, so the event loop only moves bytes and a long analysis never delays ``/health`` or a stiffness
eval. The surrogate is loaded through the service's catalogue (:class:`surrogate.service_work.Catalogue`),
so its trust policy, signatures and refusals are those of the stiffness endpoints; a device is a shipped
device or a file of the ``--device-dir`` the server was started with, never a path from a request.

Bounds (each stated in the refusal): at most :data:`MAX_REGION_POINTS` operating points per regions
request, at most :data:`MAX_CHIP_TEMPERATURES` chips × operating temperatures per yield (``samples``, or
the most chips the stopping rule can need for ``target_half_width``), and every request's work at most
the work deadline (:data:`WORK_DEADLINE_S` by default): a job past it is stopped (its process killed and
replaced) and answered 504. This module imports no web framework and loads dynamics only in the work
processes.
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import os
from dataclasses import asdict, dataclass
from typing import Any

from surrogate.errors import InvalidReferenceError, OutOfDomainError, SurrogateError
from surrogate.numbers import shown
from surrogate.service_work import (RETRY_AFTER_S, ApiError, Catalogue, ServiceSettings, check_counts, check_keys,
                                    json_kind, json_number, json_numbers, json_object, process_catalogue,
                                    start_eval_process, surrogate_api_error)
from surrogate.store import validate_name

logger = logging.getLogger("gyrobeam.service")

#: Operating points of one regions request: a full one is a few seconds of work (docs/guide/timings.rst).
MAX_REGION_POINTS = 2_000
#: Chip-temperature points of one yield request (1,024 chips at 3 temperatures): chips times the operating
#: temperatures each chip is analysed at. A full request is about 0.5 s of work on the quiet 2-core machine
#: with the compiled engine (1-2 s with the exact comb force, a few seconds loaded), well inside the default
#: work deadline. With ``target_half_width`` the bound holds for the worst case of the
#: stopping rule (:func:`worst_case_chips`).
MAX_CHIP_TEMPERATURES = 3_072
#: The stopping rule's target when a yield request gives neither ``samples`` nor ``target_half_width``
#: (met by 512 chips at the latest).
DEFAULT_TARGET_HALF_WIDTH = 0.05
#: Processes doing the dynamics work (one job each at a time), requests waiting for one, and how long.
WORK_PROCESSES = 2
MAX_WORK_WAITING = 8
WORK_WAIT_S = 5.0
#: Longest wait for a work process to start (spawn, import numpy, scipy and dynamics: 1-3 s on a 2-core
#: machine); a request that finds none started by then is answered 503 with Retry-After.
STARTUP_S = 8.0
#: Default deadline of one request's work, in seconds (``gyrobeam serve --work-deadline``). Waiting for a
#: slot and for a process plus the work stays inside the connection's response deadline (30 s by default),
#: so an admitted request is answered or refused, never cut off.
WORK_DEADLINE_S = 15.0
#: Largest bodies: 4 arrays of MAX_REGION_POINTS numbers of up to 25 characters, and a yield's tables.
MAX_REGIONS_BODY_BYTES = 262_144
MAX_YIELD_BODY_BYTES = 65_536
#: Most commas of a valid body: the regions arrays and the keys between them; a yield's tables.
MAX_REGIONS_COMMAS = 4 * MAX_REGION_POINTS + 16
MAX_YIELD_COMMAS = 512
#: The default device and surrogate (those of the dynamics command line).
DEFAULT_DEVICE = "zhang2022"
DEFAULT_SURROGATE = "zhang2022"
FORCE_LAWS = ("taylor", "exact")
DYNAMICS_SETTINGS_ENV = "GYROBEAM_DYNAMICS_SETTINGS"

_POINT_KEYS = ("vd_V", "va_V", "theta_deg", "temperature_K")
REGIONS_KEYS = ("device", "surrogate", *_POINT_KEYS, "points", "omega_z_rad_per_s", "force_law", "extrapolate")
YIELD_KEYS = ("device", "surrogate", "vd_V", "va_V", "theta_deg", "force_law", "samples", "target_half_width",
              "seed", "spread", "operating", "spec")
MAX_SEED = 2**31 - 1


@dataclass(frozen=True)
class DynamicsSettings:
    """What the dynamics endpoints use beside the surrogate service's settings (JSON, so the work
    processes read it from ``$GYROBEAM_DYNAMICS_SETTINGS``).

    Attributes
    ----------
    device_dir : str or None
        Folder of device files ``NAME.toml`` a request may name, beside the shipped devices.
    deadline_s : float
        Longest work of one request, in seconds; past it the job is stopped and answered 504.
    """

    device_dir: str | None = None
    deadline_s: float = WORK_DEADLINE_S

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> "DynamicsSettings":
        return cls(**json.loads(text))


# --------------------------------------------------------------------------- request parsing
def _text(data: dict[str, Any], key: str, default: str) -> str:
    value = data.get(key, default)
    if not isinstance(value, str):
        raise ApiError(400, "invalid_parameter", f"{key} must be a JSON string; got {json_kind(value)}.")
    return value


def _flag(data: dict[str, Any], key: str) -> bool:
    value = data.get(key, False)
    if not isinstance(value, bool):
        raise ApiError(400, "invalid_parameter", f"{key} must be the JSON constant true or false; got "
                                                 f"{json_kind(value)}.")
    return value


def _force_law(data: dict[str, Any]) -> str:
    law = _text(data, "force_law", "taylor")
    if law not in FORCE_LAWS:
        raise ApiError(400, "invalid_parameter", f"force_law = {shown(law, 20)} is not allowed; choose from "
                                                 f"{list(FORCE_LAWS)}.")
    return law


def _whole(data: dict[str, Any], key: str, lo: int, hi: int) -> int | None:
    """An optional whole number in [lo, hi] (JSON integer; 400 otherwise)."""
    if key not in data or data[key] is None:
        return None
    value = json_number(data[key], key)
    if not (value.is_integer() and lo <= value <= hi) or not str(data[key]).lstrip("-").isdigit():
        raise ApiError(400, "invalid_parameter", f"{key} = {str(data[key])[:30]} is not allowed: it must be a "
                                                 f"whole number in [{lo}, {hi}].")
    return int(value)


def _plain(value: Any, where: str) -> Any:
    """A decoded table with its numbers as Python ints and floats (what the device reader checks)."""
    if isinstance(value, dict):
        return {k: _plain(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if json_kind(value) == "a number":
        text = str(value)
        if text.lstrip("-").isdigit():
            if len(text) > 20:
                raise ApiError(400, "invalid_parameter", f"{where} = {shown(text, 30)} is not allowed: a whole "
                                                         "number of at most 20 digits.")
            return int(text)
        return json_number(value, where)
    return value


def _table(data: dict[str, Any], key: str) -> dict[str, Any] | None:
    if key not in data:
        return None
    if not isinstance(data[key], dict):
        raise ApiError(400, "invalid_parameter", f"{key} must be a JSON object (the device file's table); got "
                                                 f"{json_kind(data[key])}.")
    return _plain(data[key], key)


# --------------------------------------------------------------------------- device, surrogate, model
def find_device(name: str, device_dir: str | None) -> Any:
    """The device `name`: a shipped device, else ``DEVICE_DIR/NAME.toml`` (a name, never a path; answers
    and refusals name it ``device 'NAME'``, never by its path on the server)."""
    from gyrobase.device import device_from_dict, load_device, shipped_devices
    from gyrobase.errors import DeviceError

    if not isinstance(name, str) or not _is_name(name):
        raise ApiError(400, "invalid_parameter", f"device = {shown(str(name), 70)} is not allowed: a device name (1-64 "
                                                 "letters, digits, '-' or '_'), not a path.")
    if name in shipped_devices():
        return load_device(name)
    path = os.path.join(device_dir, f"{name}.toml") if device_dir is not None else None
    if path is not None and os.path.isfile(path):
        try:
            return device_from_dict(load_device(path).to_dict(), source=f"device {name!r}")
        except DeviceError as err:
            logger.error("device file refused: %s", err)
            raise ApiError(500, "device_refused", f"device {name!r} of the service's device folder fails its checks "
                                                  "(details in the server log).") from None
    where = f"the shipped devices {shipped_devices()}" + (" and the service's device folder" if device_dir else "")
    raise ApiError(404, "unknown_device", f"no device named {name!r} in {where}.")


def _is_name(name: str) -> bool:
    """Whether `name` follows the name rule of devices and surrogates (1-64 letters, digits, '-', '_')."""
    try:
        return bool(validate_name(name))
    except InvalidReferenceError:
        return False


def load_surrogate(catalogue: Catalogue, ref: str) -> Any:
    """The surrogate ``NAME[@VERSION]`` through the service's catalogue (its trust policy and refusals)."""
    name, _, version = ref.partition("@")
    return catalogue.load(validate_name(name), version or "latest")


def _model(catalogue: Catalogue, device: Any, surrogate_ref: str, **operating_point: Any) -> Any:
    from dynamics.core.model import GyroscopeModel, GyroscopeParameters

    return GyroscopeModel(GyroscopeParameters.from_device(device), load_surrogate(catalogue, surrogate_ref),
                          **operating_point)


def _from_point_list(data: dict[str, Any]) -> dict[str, Any]:
    """A regions body with ``"points": [{"vd_V": .., "va_V": .., "theta_deg": .., "temperature_K": ..}, ...]``
    as the same body with one array per quantity (a point may leave out θ and T, which take their defaults
    only if every point leaves them out)."""
    given = sorted(set(data) & set(_POINT_KEYS))
    if given:
        raise ApiError(400, "invalid_parameter", f"give the points as \"points\": [{{...}}, ...] or as arrays "
                                                 f"{list(_POINT_KEYS)}, not both; got points and {given}.")
    items = data["points"]
    if not isinstance(items, list) or not 1 <= len(items) <= MAX_REGION_POINTS:
        got = f"{len(items)} points" if isinstance(items, list) else json_kind(items)
        raise ApiError(400, "invalid_parameter", f"points must be an array of 1 to {MAX_REGION_POINTS} objects; got "
                                                 f"{got}.")
    arrays: dict[str, list[Any]] = {}
    for i, item in enumerate(items):
        if not isinstance(item, dict):
            raise ApiError(400, "invalid_parameter", f"points[{i}] must be a JSON object {{\"vd_V\": .., \"va_V\": "
                                                     f"..}}; got {json_kind(item)}.")
        check_keys(item, _POINT_KEYS, ("vd_V", "va_V"))
        for key in _POINT_KEYS:
            if key in item:
                arrays.setdefault(key, []).append(item[key])
    for key, values in arrays.items():
        if len(values) != len(items):
            raise ApiError(400, "invalid_parameter", f"{key} is given at {len(values)} of the {len(items)} points; "
                                                     "give it at every point or at none.")
    return {**{k: v for k, v in data.items() if k != "points"}, **arrays}


def _finite_or_none(values: Any) -> list[float | None]:
    import numpy as np

    return [float(v) if np.isfinite(v) else None for v in np.ravel(values)]


# --------------------------------------------------------------------------- the jobs
def regions_job(catalogue: Catalogue, settings: DynamicsSettings, raw: bytes) -> bytes:
    """``POST /v1/regions``: the region A-D, jumps and pull-in of every operating point of the body."""
    import numpy as np

    from dynamics.batch.engine import classify
    from dynamics.batch.params import nondim_batch

    data = json_object(raw, '{"vd_V": [...], "va_V": [...], "theta_deg": [...], "temperature_K": [...]}')
    if "points" in data:
        data = _from_point_list(data)
    check_keys(data, REGIONS_KEYS, ("vd_V", "va_V"))
    points = {k: json_numbers(data[k], k, MAX_REGION_POINTS) for k in _POINT_KEYS if k in data}
    counts = {k: len(v) if isinstance(v, list) else 1 for k, v in points.items()}
    check_counts(counts, MAX_REGION_POINTS)
    omega_z = json_number(data["omega_z_rad_per_s"], "omega_z_rad_per_s") if "omega_z_rad_per_s" in data else 50.0
    law, extrapolate = _force_law(data), _flag(data, "extrapolate")
    device = find_device(_text(data, "device", DEFAULT_DEVICE), settings.device_dir)
    points.setdefault("theta_deg", 0.0)                                    # the nominal, vertical sidewall
    points.setdefault("temperature_K", device.operating.reference_K)      # the device's reference temperature
    n = max(counts.values())
    arrays = {k: np.broadcast_to(np.asarray(v, dtype=float), (n,)) for k, v in points.items()}
    model = _model(catalogue, device, _text(data, "surrogate", DEFAULT_SURROGATE), extrapolate=extrapolate,
                   omega_z_rad_per_s=omega_z, **{k: float(a[0]) for k, a in arrays.items()})
    batch = nondim_batch(model, vd_V=arrays["vd_V"], va_V=arrays["va_V"], theta_deg=arrays["theta_deg"],
                         temperature_K=arrays["temperature_K"])
    result = classify(batch, force_law=law)
    f_x_Hz = batch.flat().fields["omega_x_rad_per_s"] / (2 * np.pi)
    payload = {"schema": "gyrobeam/regions", "schema_version": 1, "device": model.params.device_record,
               "surrogate": model.stiffness_ref, "force_law": law, "omega_z_rad_per_s": omega_z,
               "omega_window": list(result.window), "n_points": n,
               **{k: a.tolist() for k, a in arrays.items()},
               "region": result.region.tolist(), "valid": result.valid.tolist(), "reason": result.reason.tolist(),
               "f_x_Hz": f_x_Hz.tolist(),
               "up_jump_Omega": _finite_or_none(result.up_jump_Omega),
               "down_jump_Omega": _finite_or_none(result.down_jump_Omega),
               "up_jump_Hz": _finite_or_none(result.up_jump_Omega * f_x_Hz),
               "down_jump_Hz": _finite_or_none(result.down_jump_Omega * f_x_Hz),
               "max_A_d_m": _finite_or_none(result.max_A_d_m),
               "pull_in_amplitude_m": _finite_or_none(result.pull_in_amplitude_m)}
    return json.dumps(payload, allow_nan=False).encode("utf-8") + b"\n"


def yield_job(catalogue: Catalogue, settings: DynamicsSettings, raw: bytes) -> bytes:
    """``POST /v1/yield``: the yield of the device's process spread at one operating point."""
    from dynamics.analysis.wafer_yield import yield_estimate
    from dynamics.core.stiffness import stiffness_device
    from dynamics.jsonio import json_ready

    data = json_object(raw, '{"device": "...", "vd_V": 30, "va_V": 16, "samples": 256}')
    check_keys(data, YIELD_KEYS, ("vd_V", "va_V"))
    vd, va = json_number(data["vd_V"], "vd_V"), json_number(data["va_V"], "va_V")
    theta = json_number(data["theta_deg"], "theta_deg") if "theta_deg" in data else 0.0
    samples = _whole(data, "samples", 1, MAX_CHIP_TEMPERATURES)
    seed = _whole(data, "seed", 0, MAX_SEED) or 0
    target = None
    if data.get("target_half_width") is not None:
        target = json_number(data["target_half_width"], "target_half_width")
        if not 0 < target < 0.5:
            raise ApiError(400, "invalid_parameter", f"target_half_width = {target!r} is not allowed: it must be in "
                                                     "(0, 0.5).")
    if samples is not None and target is not None:
        raise ApiError(400, "invalid_parameter", "give samples or target_half_width, not both.")
    law = _force_law(data)
    overrides: dict[str, Any] = {}
    process = {k: t for k in ("spread", "operating") if (t := _table(data, k)) is not None}
    if process:
        overrides["process"] = process
    spec = _table(data, "spec")
    if spec is not None:
        overrides["spec"] = spec
    device = find_device(_text(data, "device", DEFAULT_DEVICE), settings.device_dir)
    if overrides:
        device = device.extend(overrides)
    for name, v in (("vd_V", vd), ("va_V", va)):
        if not (math.isfinite(v) and v > 0):
            raise ApiError(422, "invalid_value", f"{name} = {v!r} is not allowed: a voltage > 0 (the yield needs a "
                                                 "DC bias and an AC drive).")
    n_temperatures = len(device.operating.temperatures_K)
    chips = samples if samples is not None else worst_case_chips(target or DEFAULT_TARGET_HALF_WIDTH)
    if chips * n_temperatures > MAX_CHIP_TEMPERATURES:
        asked = f"samples = {samples}" if samples is not None else (
            f"target_half_width = {target or DEFAULT_TARGET_HALF_WIDTH!r} (up to {chips} chips by the stopping rule)")
        raise ApiError(400, "invalid_parameter", f"{asked} at {n_temperatures} operating temperature(s) is "
                                                 f"{chips * n_temperatures} chip-temperatures; at most "
                                                 f"{MAX_CHIP_TEMPERATURES} per request (fewer samples, a wider "
                                                 "target, or fewer [process.operating] temperatures).")
    if samples is None and target is None:
        target = DEFAULT_TARGET_HALF_WIDTH
    model = _model(catalogue, device, _text(data, "surrogate", DEFAULT_SURROGATE), vd_V=vd, va_V=va,
                   theta_deg=theta, temperature_K=device.operating.reference_K, omega_z_rad_per_s=0.0)
    result = yield_estimate(model, device.spread, device.operating, device.spec, vd_V=vd, va_V=va, seed=seed,
                            n_samples=samples, target_half_width=target, force_law=law)
    # The fields of `dynamics yield --json` (dynamics.cli.output.emit), a missing value (NaN) as null.
    payload = {**result.to_dict(), "device": model.params.device_record,
               "stiffness_device": stiffness_device(model.stiffness)}
    return json.dumps(json_ready(payload), allow_nan=False).encode("utf-8") + b"\n"


def worst_case_chips(target_half_width: float) -> int:
    """The most chips the stopping rule (:func:`dynamics.analysis.population.estimate_yield`: blocks
    doubling from 256) can draw for `target_half_width`: the first block size whose Wilson 95 % half-width
    at a pass fraction of 1/2, the widest for a given number of chips, is at most the target."""
    from dynamics.analysis.population import CONFIDENCE, FIRST_BLOCK, MAX_SAMPLES, wilson_interval

    n = FIRST_BLOCK
    while True:
        lo, hi = wilson_interval(n // 2, n, CONFIDENCE)
        if 0.5 * (hi - lo) <= target_half_width or n >= MAX_SAMPLES:  # (where the rule stops in any case)
            return n
        n *= 2


# --------------------------------------------------------------------------- the work processes
_PROCESS_SETTINGS: list[DynamicsSettings] = []


def _start_work_process(settings_json: str, dynamics_json: str, parent_pid: int) -> None:
    """Initializer of a work process: that of the eval processes, then the dynamics modules imported
    once (while the server already answers)."""
    start_eval_process(settings_json, parent_pid)
    _PROCESS_SETTINGS.append(DynamicsSettings.from_json(dynamics_json))
    import dynamics.analysis.wafer_yield  # noqa: F401
    from dynamics import GyroscopeModel
    from dynamics.batch.engine import classify_regions

    # one point through the compiled kernel: numba loads it from its cache (or compiles it once after an
    # install, about 30 s) here, while this process still answers 503 "starting", not inside a request's deadline
    classify_regions(GyroscopeModel(), vd_V=30.0, va_V=10.0)


def _in_work_process(job: Any, raw: bytes) -> bytes:
    """Run `job` with this process's catalogue and settings; expected errors become :class:`ApiError`
    (picklable): 400 malformed, 422 refused by the device, the model or a domain, 500 a stored surrogate
    that fails its checks (details only in the log)."""
    from dynamics.errors import DeviceMismatchError, DynamicsError
    from gyrobase.errors import GyrobaseError

    try:
        return job(process_catalogue(), _PROCESS_SETTINGS[0], raw)
    except ApiError:
        raise
    except OutOfDomainError as err:
        raise ApiError(422, "out_of_domain", f"{err.where}; add \"extrapolate\": true to the body to evaluate "
                                             "anyway (regions only).") from None
    except SurrogateError as err:
        raise surrogate_api_error(err, "dynamics request") from None
    except DeviceMismatchError as err:
        raise ApiError(422, "device_mismatch", str(err)) from None
    except (DynamicsError, GyrobaseError) as err:
        raise ApiError(422, "invalid_value", str(err)) from None


def _warm() -> int:
    return os.getpid()


class WorkPool:
    """:data:`WORK_PROCESSES` single-process executors, one job each at a time (the front door admits at
    most that many), so a job past the deadline is stopped by killing its own process only. The deadline
    counts the job's own work: a request first waits (at most :data:`STARTUP_S`) for its process to have
    started and imported dynamics, so a replaced process does not spend the next request's deadline."""

    def __init__(self, settings: ServiceSettings, dynamics: DynamicsSettings) -> None:
        self.settings, self.dynamics = settings, dynamics
        self.free: list[tuple[Any, Any]] = []  # (executor, future of its start-up)

    def _new(self) -> tuple[Any, Any]:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        executor = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"),
                                       initializer=_start_work_process,
                                       initargs=(self.settings.to_json(), self.dynamics.to_json(), os.getpid()))
        return executor, executor.submit(_warm)  # start the process (and its imports) now, not at a request

    def start(self) -> None:
        """Start the processes now, from the calling thread (which PR_SET_PDEATHSIG ties them to)."""
        while len(self.free) < WORK_PROCESSES:
            self.free.append(self._new())

    @staticmethod
    def _kill(executor: Any) -> None:
        # concurrent.futures (before Python 3.14's terminate_workers) has no public way to stop a running task.
        for process in list(getattr(executor, "_processes", {}).values()):
            process.kill()
        executor.shutdown(wait=False, cancel_futures=True)

    async def run(self, job: Any, raw: bytes) -> bytes:
        """`job` on `raw` in a free process, within the deadline (504 past it, 503 if the process died or
        did not start)."""
        from concurrent.futures.process import BrokenProcessPool

        executor, ready = self.free.pop() if self.free else self._new()
        future: Any = None
        try:
            await asyncio.wait_for(asyncio.shield(asyncio.wrap_future(ready)), STARTUP_S)
            future = asyncio.get_running_loop().run_in_executor(executor, _in_work_process, job, raw)
            body: bytes = await asyncio.wait_for(future, self.dynamics.deadline_s)
            return body
        except asyncio.TimeoutError:
            if future is None:
                raise ApiError(503, "busy", f"the work processes are starting; retry in {RETRY_AFTER_S} s.",
                               {"retry-after": str(RETRY_AFTER_S)}) from None
            logger.warning("dynamics work stopped at its deadline of %g s", self.dynamics.deadline_s)
            raise ApiError(504, "deadline_exceeded", f"the work took longer than the service's deadline of "
                                                     f"{self.dynamics.deadline_s:g} s and was stopped; ask for fewer "
                                                     "points or chips.") from None
        except BrokenProcessPool:
            logger.error("a dynamics work process died; starting a new one")
            raise ApiError(503, "busy", f"the work was interrupted; retry in {RETRY_AFTER_S} s.",
                           {"retry-after": str(RETRY_AFTER_S)}) from None
        finally:
            self.free.append(self._after(executor, ready, future))

    def _after(self, executor: Any, ready: Any, future: Any) -> tuple[Any, Any]:
        """The process to keep after a request: the same one if its job ended (an answer or an error) or
        it is still starting; a new one if it died, or its job was stopped at the deadline or cut off by a
        cancelled request (then it is killed)."""
        from concurrent.futures.process import BrokenProcessPool

        if future is None:
            broken = ready.done() and ready.exception() is not None
        else:
            broken = not future.done() or future.cancelled() or isinstance(future.exception(), BrokenProcessPool)
        if not broken:
            return executor, ready
        self._kill(executor)
        return self._new()
