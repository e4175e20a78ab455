"""The three command lines help a newcomer: --version, a description with an example on every subcommand,
help text on every option, and the default of every optional value stated in its help."""

from __future__ import annotations

import argparse
import importlib

import pytest

CLIS = {"fem": "fem._cli", "surrogate": "surrogate._cli", "dynamics": "dynamics.cli"}


def _leaves(parser: argparse.ArgumentParser, path: str):
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield path, parser
    for action in subs:
        for name, sub in action.choices.items():
            yield from _leaves(sub, f"{path} {name}")


def _problems(parser: argparse.ArgumentParser, path: str) -> list[str]:
    out = []
    description = parser.description or ""
    if "example" not in description.lower():
        out.append(f"{path}: the description gives no example")
    formatter = parser._get_formatter()  # the help as printed (a defaults formatter appends "(default: ...)")
    for a in parser._actions:
        if isinstance(a, (argparse._HelpAction, argparse._VersionAction)):
            continue
        name = "/".join(a.option_strings) or a.dest
        text = formatter._get_help_string(a) if a.help else ""
        if not text:
            out.append(f"{path} {name}: no help text")
        elif (a.option_strings and not a.required and "default" not in text.lower()
              and not isinstance(a, argparse._StoreConstAction)):
            out.append(f"{path} {name}: the help does not state the default")
    return out


#: Commands of the ``gyrobeam`` dispatcher beside the three packages' (the same standards).
GYROBEAM_COMMANDS = {"serve": "gyrobeam.serve"}


@pytest.mark.parametrize("package", sorted({**CLIS, **GYROBEAM_COMMANDS}))
def test_every_subcommand_and_option_is_explained(package):
    parser = importlib.import_module({**CLIS, **GYROBEAM_COMMANDS}[package]).build_parser()
    problems = [p for path, leaf in _leaves(parser, package) for p in _problems(leaf, path)]
    assert problems == []


@pytest.mark.parametrize("package", sorted(CLIS))
def test_version_everywhere(package, capsys):
    main = importlib.import_module(CLIS[package]).main
    code = main(["--version"])
    assert code == 0 and "0.1.0" in capsys.readouterr().out
