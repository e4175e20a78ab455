"""One definition of a number (gyrobase.numbers), behind every front end: fem's, surrogate's and dynamics'
command-line flags and the HTTP service's parser accept and refuse the same texts, with the same values."""

from __future__ import annotations

import argparse

import pytest

from fem._cli import build_parser as fem_parser
from gyrobase.numbers import MAX_NUMBER_CHARS, NumberError, argparse_number, parse_number
from surrogate import InvalidInputError
from surrogate.numbers import parse_number as service_parse_number

pytestmark = pytest.mark.unit   # pure functions: the `pytest -m unit` tier

ACCEPTED = ["0", "-0", "+2", "-1.5", "1.", ".5", "3e2", "1E-6", "-2.5e+3", "00012", "1e308", "-1.7976931348623157e308",
            "0e-400", "0.000e9999",                        # zero written in any way: exactly 0.0
            "2.2250738585072014e-308",                   # the smallest normal double
            "1" * MAX_NUMBER_CHARS, "0." + "0" * (MAX_NUMBER_CHARS - 3) + "1"]
REFUSED = ["", " ", " 1", "1 ", "\t1", "1\n", "0_5", "1_000", "\u0661", "\uff11", "\u06f1\u06f0", "\u00bd", "\u00b2",
           "nan", "NaN", "-nan", "inf", "-inf", "+inf", "Infinity", "0x10", "0b1", "1e", "e3", "1e+", ".", "+", "-",
           "--1", "+-1", "1.2.3", "1,5", "1e309", "-1e309", "1e3.5", "1j", "one",
           "1e-400", "-1e-400", "1e-320",               # underflow: a double would read 0 or a denormal
           "1" * (MAX_NUMBER_CHARS + 1), "0." + "0" * MAX_NUMBER_CHARS + "1"]


def _front_ends(text: str) -> list[float | None]:
    """What each front end makes of `text` (None: refused)."""
    out: list[float | None] = []
    for parse, errors in ((lambda t: parse_number(t, "--x"), NumberError),
                          (lambda t: service_parse_number(t, "theta_deg"), InvalidInputError),
                          (argparse_number("--x"), argparse.ArgumentTypeError)):
        try:
            out.append(parse(text))
        except errors:
            out.append(None)
    return out


@pytest.mark.parametrize("text", ACCEPTED)
def test_every_front_end_accepts_with_the_same_value(text):
    assert _front_ends(text) == [float(text)] * 3


@pytest.mark.parametrize("text", REFUSED)
def test_every_front_end_refuses(text):
    assert _front_ends(text) == [None] * 3


@pytest.mark.parametrize("text, expected", [("1e-400", "'1e-400' underflows a double (it would be read as 0.0)"),
                                            ("1e309", "'1e309' overflows a double")])
def test_underflow_and_overflow_are_one_line_naming_the_flag(capsys, text, expected):
    with pytest.raises(SystemExit):
        fem_parser().parse_args(["stiffness", "--theta", text, "--temperature", "300"])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "argument --theta" in err and expected in err
