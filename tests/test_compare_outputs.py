"""scripts/compare_outputs.py, the golden comparison of two checkouts: what it counts as equal and as different."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("compare_outputs", ROOT / "scripts" / "compare_outputs.py")
compare_outputs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(compare_outputs)


def _compare(a, b):
    c = compare_outputs.Comparison()
    c.walk(a, b)
    return c


def test_equal_documents_give_zero_and_count_every_number():
    doc = {"K_N_per_m": 340.7, "force_N": [0.0, 1e-3, 2e-3], "nested": {"n": 3, "ok": True, "name": "x"}}
    c = _compare(doc, doc)
    assert len(c.numbers) == 5 and c.worst()[1] == 0.0 and not (c.differ or c.only_before or c.only_after)


def test_a_changed_number_is_its_relative_difference_at_its_path():
    c = _compare({"a": [1.0, 2.0]}, {"a": [1.0, 2.0 * (1 + 1e-6)]})
    path, worst = c.worst()
    assert path == ".a[1]" and worst == pytest.approx(1e-6, rel=1e-5)  # |a - b| / max(|a|, |b|)


def test_keys_of_one_side_are_listed_and_skipped_keys_ignored():
    c = _compare({"old": 1, "wall_s": 1.0, "residual_norm_N": [1e-13]}, {"new": 1, "wall_s": 9.0})
    assert c.only_before == [".old"] and c.only_after == [".new"] and c.numbers == []


def test_strings_booleans_and_lengths_that_differ_are_reported():
    c = _compare({"s": "A", "b": True, "v": [1, 2]}, {"s": "B", "b": False, "v": [1]})
    assert len(c.differ) == 3
    # a boolean is not a number: True vs 1 is a difference, not a zero relative error
    assert _compare({"b": True}, {"b": 1}).differ


def test_the_cli_exits_1_when_a_checkout_cannot_run_the_commands(tmp_path, capsys):
    fake = tmp_path / "before"
    (fake / ".venv" / "bin").mkdir(parents=True)
    python = fake / ".venv" / "bin" / "python"  # a "Python" that fails every command, as a broken checkout would
    python.write_text("#!/bin/sh\necho 'No module named fem' >&2\nexit 1\n")
    python.chmod(0o755)
    assert compare_outputs.main(["--before", str(fake), "--after", str(fake), "--timeout", "60"]) == 1
    assert capsys.readouterr().out.count("failed:") == len(compare_outputs.COMMANDS)


def _fake_report_tree(root, verdict, note):
    """A checkout whose "python -m dynamics report --out DIR" writes a values.json and a claims.json."""
    (root / ".venv" / "bin").mkdir(parents=True)
    python = root / ".venv" / "bin" / "python"
    claims = json.dumps({"git_commit": str(root), "claims": [{"number": 1, "verdict": verdict, "note": note}]})
    python.write_text("#!/bin/sh\nout=$5\nmkdir -p \"$out\"\n"
                      f"echo '{{\"X_p\": 0.99}}' > \"$out/values.json\"\necho '{claims}' > \"$out/claims.json\"\n")
    python.chmod(0o755)
    return root


def test_report_comparison_ignores_notes_and_commit_but_not_verdicts(tmp_path):
    a = compare_outputs.run_report(_fake_report_tree(tmp_path / "a", "agrees", "old words"), tmp_path / "ra", 60)
    b = compare_outputs.run_report(_fake_report_tree(tmp_path / "b", "agrees", "new words"), tmp_path / "rb", 60)
    c = _compare(a, b)
    assert not c.differ and c.worst() == (".values.X_p", 0.0)
    d = compare_outputs.run_report(_fake_report_tree(tmp_path / "d", "DISAGREES", "old words"), tmp_path / "rd", 60)
    assert _compare(a, d).differ == [".verdicts.1: 'agrees' vs 'DISAGREES'"]
