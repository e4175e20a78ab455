"""The README's commands stay true: every `gyrobeam PKG ...` line (and `gyrobeam serve ...`) parses with its real CLI, and its
blocks run as written in a new shell whose PATH holds the venv's `bin` (what `. .venv/bin/activate` does)."""

from __future__ import annotations

import importlib
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from gyrobeam import COMMANDS

README = Path(__file__).resolve().parents[1] / "README.md"
COMMAND = re.compile(r"^\s*gyrobeam (fem|surrogate|dynamics|serve) (.+?)\s*(#.*)?$")
#: Everyday commands the run-as-written test leaves out: minutes of work, a server that runs until stopped, or
#: the output of one of those. Each of them still parses (test_readme_command_parses).
LONG = ("campaign run data/campaigns/paper.toml", "campaign status out/paper", "serve ", "report ",
        "transition-sets ", "sweep ", "sensitivity ", "temperature-stability ")


def _readme_commands() -> list[tuple[str, list[str]]]:
    commands = []
    for line in README.read_text(encoding="utf-8").splitlines():
        match = COMMAND.match(line)
        if match:
            commands.append((match.group(1), shlex.split(match.group(2))))
    return commands


def _block(begin: str, end: str | None = None) -> str:
    text = README.read_text(encoding="utf-8")
    if end is None:  # the first ```bash block after the heading `begin`
        return text.split(begin, 1)[1].split("```bash", 1)[1].split("```", 1)[0]
    block = text.split(begin, 1)[1].split(end, 1)[0]
    return block.split("```bash", 1)[1].rsplit("```", 1)[0]


def _activated_shell(tmp_path: Path) -> dict[str, str]:
    """The environment of a new shell after `. .venv/bin/activate`: this venv's bin first on PATH, no other
    set-up (HOME and the per-user store in `tmp_path`)."""
    bin_dir = Path(sys.executable).parent
    if shutil.which("gyrobeam", path=str(bin_dir)) is None:
        pytest.fail(f"the gyrobeam command is not installed in {bin_dir}: run `{sys.executable} -m pip install -e .` "
                    "(the README's set-up) to install the [project.scripts] entry")
    return {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}", "VIRTUAL_ENV": str(bin_dir.parent),
            "MPLBACKEND": "Agg", "HOME": str(tmp_path), "XDG_DATA_HOME": str(tmp_path / "data")}


def test_readme_lists_commands_of_every_package_and_no_bare_python():
    """Every block uses the installed command, and says how to activate the venv that provides it."""
    assert {pkg for pkg, _ in _readme_commands()} == set(COMMANDS)
    text = README.read_text(encoding="utf-8")
    blocks = re.findall(r"```bash\n(.*?)```", text, flags=re.S)
    bare = [line for b in blocks for line in b.splitlines() if re.match(r"\s*python3? -m (fem|surrogate|dynamics)", line)]
    assert bare == []
    assert ". .venv/bin/activate" in text


@pytest.mark.parametrize(("pkg", "argv"), _readme_commands(), ids=lambda v: " ".join(v) if isinstance(v, list) else v)
def test_readme_command_parses(pkg, argv):
    """argparse accepts the documented subcommand and flags (a renamed flag exits with status 2)."""
    parser = importlib.import_module(COMMANDS[pkg][0]).build_parser()
    args = parser.parse_args(argv)
    assert callable(getattr(args, "func", None)), f"{pkg} {argv[0]} has no handler"


def test_readme_own_device_section_runs_as_written(tmp_path):
    """The README's "Your own device" block, run with bash in an empty directory of an activated shell: every
    step succeeds and the dynamics figure is written."""
    script = _block("<!-- own-device:begin -->", "<!-- own-device:end -->")
    work = tmp_path / "work"
    work.mkdir()
    proc = subprocess.run(["bash", "-euo", "pipefail", "-c", script], cwd=work, env=_activated_shell(tmp_path),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (work / "response.png").stat().st_size > 10_000
    assert "device: {'name': 'mygyro'" in proc.stdout and "f_x_Hz" in proc.stdout


@pytest.mark.slow
def test_readme_everyday_commands_run_as_written(tmp_path):
    """The everyday block's commands that take seconds, as written, in an activated shell in a directory like a
    fresh clone (its `data/` and nothing else): each exits 0, and the output folders the block
    names (out/theta1.vtu, out/figs, out/response.png) are created by the commands themselves. About 1.5 min
    on the loaded 2-core machine."""
    lines = [line for line in _block("## Everyday commands").splitlines()
             if line.startswith("gyrobeam ") and not any(f" {long}" in line for long in LONG)]
    assert len(lines) >= 10
    work = tmp_path / "work"
    work.mkdir()
    (work / "data").symlink_to(README.parent / "data")
    env = _activated_shell(tmp_path)
    for line in lines:
        proc = subprocess.run(["bash", "-euo", "pipefail", "-c", line], cwd=work, env=env, capture_output=True,
                              text=True, timeout=300)
        assert proc.returncode == 0, (line, proc.stderr[-2000:])
    assert (work / "out" / "theta1.vtu").stat().st_size > 10_000 and (work / "out" / "response.png").is_file()
    assert len(list((work / "out" / "figs").glob("*.png"))) == 2
