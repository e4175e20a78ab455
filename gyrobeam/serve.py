"""``gyrobeam serve``: the HTTP service with the stiffness and the dynamics endpoints (:mod:`gyrobeam.service`).

The options are those of ``surrogate serve`` (store, trust, address, processes, connection limits), plus
the folder of device files a request may name and the deadline of one request's dynamics work.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any, Sequence

from gyrobase.cli import ArgumentParser, run
from gyrobase.errors import GyrobaseError
from gyrobase.numbers import argparse_number
from surrogate._cli import add_serve_options, add_store_options, serve_from_args
from surrogate.errors import ServiceError, SurrogateError

from gyrobeam.service_work import (DYNAMICS_SETTINGS_ENV, MAX_CHIP_TEMPERATURES, MAX_REGION_POINTS, STARTUP_S,
                                   WORK_DEADLINE_S, WORK_WAIT_S, DynamicsSettings)

__all__ = ["main", "build_parser"]

PROG = "gyrobeam serve"


def _deadline(text: str) -> float:
    value = argparse_number("--work-deadline")(text)
    if not 0.0 < value <= 3600.0:
        raise argparse.ArgumentTypeError(f"{value!r} is out of range; allowed: seconds in (0, 3600]")
    return value


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    parser = ArgumentParser(
        prog=prog, description="Serve the stiffness surrogates and the dynamics they feed as a JSON HTTP API "
                               f"(see /docs): the surrogate service's routes, POST /v1/regions (at most "
                               f"{MAX_REGION_POINTS} operating points) and POST /v1/yield (at most "
                               f"{MAX_CHIP_TEMPERATURES} chips x operating temperatures). Stop with Ctrl-C. Example: {prog} --port 8750 "
                               "--device-dir data/wafers")
    add_store_options(parser)
    add_serve_options(parser)
    parser.add_argument("--device-dir", type=Path, default=None, metavar="DIR",
                        help="folder of device files NAME.toml that requests may name beside the shipped devices "
                             "(default: shipped devices only)")
    parser.add_argument("--work-deadline", type=_deadline, default=WORK_DEADLINE_S, metavar="SECONDS",
                        help=f"longest work of one dynamics request; past it the work is stopped and answered 504 "
                             f"(default {WORK_DEADLINE_S:g}; with the {WORK_WAIT_S + STARTUP_S:g} s a request may "
                             "wait for a slot and a process, below --response-timeout)")
    parser.set_defaults(func=_serve)
    return parser


def _serve(args: argparse.Namespace) -> int:
    device_dir = None
    if args.device_dir is not None:
        if not args.device_dir.is_dir():
            raise ServiceError(f"--device-dir {args.device_dir}: no such folder.")
        device_dir = str(args.device_dir.resolve())

    def prepare(settings: Any, limits: Any) -> None:
        waits = WORK_WAIT_S + STARTUP_S
        if args.work_deadline + waits >= limits.response_timeout_s:
            raise ServiceError(f"--work-deadline {args.work_deadline:g} s plus the {waits:g} s a request may wait (for "
                               f"a slot and a process) must stay below --response-timeout "
                               f"{limits.response_timeout_s:g} s, or an answer could be cut off; lower the one or "
                               "raise the other.")
        os.environ[DYNAMICS_SETTINGS_ENV] = DynamicsSettings(device_dir, args.work_deadline).to_json()

    return serve_from_args(args, app_factory="gyrobeam.service:worker_app", prepare=prepare)


def main(argv: Sequence[str] | None = None, prog: str = PROG) -> int:
    """``gyrobeam serve ...``: the exit status (0 after Ctrl-C or SIGTERM, 1 refused, 2 usage)."""
    return run(build_parser(prog), argv, errors=(SurrogateError, GyrobaseError, OSError))
