"""The installed ``gyrobeam`` command: ``gyrobeam fem|surrogate|dynamics ...`` runs that package's command line,
and ``gyrobeam serve`` the HTTP service built on all of them (:mod:`gyrobeam.service`).

``gyrobeam fem stiffness ...`` is ``python -m fem stiffness ...`` (the same parser, exit status and help,
with ``gyrobeam fem`` as the program name); ``python -m gyrobeam ...`` works too. This module sits on top
of the three packages and imports only the one named, when it is named.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import sys
from collections.abc import Sequence

from gyrobase.cli import EXIT_USAGE, suggest

__all__ = ["main", "COMMANDS"]

#: Command -> (module whose ``main(argv, prog)`` runs it, what it does).
COMMANDS = {
    "fem": ("fem._cli", "3-D FE stiffness of a device's beams: stiffness, calibrate, device, campaign"),
    "surrogate": ("surrogate._cli", "versioned stiffness surrogates K(theta, T): fit, list, show, eval, compare, "
                                    "serve, keygen, sign, verify"),
    "dynamics": ("dynamics.cli", "nonlinear gyroscope dynamics: model, pull-in, sweep, response, region, ..., report"),
    "serve": ("gyrobeam.serve", "the HTTP service: the surrogates' stiffness endpoints and the dynamics ones "
                                "(/v1/regions, /v1/yield); see /docs"),
}
_USAGE = "usage: gyrobeam [-h] [--version] {" + ",".join(COMMANDS) + "} ..."


def _help() -> str:
    rows = "\n".join(f"  {name:<10} {text}" for name, (_, text) in COMMANDS.items())
    return (f"{_USAGE}\n\nMEMS gyroscope toolkit: FE stiffness of DRIE-inclined beams, stiffness surrogates and the "
            f"nonlinear dynamics they feed.\n\ncommands:\n{rows}\n\n'gyrobeam COMMAND --help' lists each one's "
            "subcommands. Example:\n  gyrobeam fem stiffness --theta 1 --temperature 300 --mesh coarse\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``gyrobeam COMMAND ...`` and return its exit status (that of the command; 2 for an unknown one)."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print(_help(), end="", file=sys.stdout if args else sys.stderr)
        return 0 if args else EXIT_USAGE
    if args[0] == "--version":
        print(f"gyrobeam {importlib.metadata.version('gyrobeam')}")
        return 0
    if args[0] not in COMMANDS:
        print(_USAGE, file=sys.stderr)
        hint = suggest(args[0], COMMANDS, quote=True)
        print(f"gyrobeam: error: argument command: invalid choice: {args[0]!r}{hint}; choose from "
              f"{', '.join(map(repr, COMMANDS))}", file=sys.stderr)
        return EXIT_USAGE
    module = importlib.import_module(COMMANDS[args[0]][0])
    return int(module.main(args[1:], prog=f"gyrobeam {args[0]}"))
