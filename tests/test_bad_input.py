"""The bad-input set: hostile invocations of ``fem stiffness``, ``surrogate eval`` and every dynamics subcommand.

Each invocation must end in a one-line error (exit 1, or exit 2 after argparse's usage synopsis) that
names the flag or quantity, the value and what is allowed — or in a correct answer, checked against an
independent result. No traceback, and no success outside a validity range: the invocations that once
answered silently wrong (a tame response at V_A = 1000 V, "settled" amplitudes at Ω = 1e300, ...) are
here. They run in-process through each package's ``main(argv)``; a few run as subprocesses to prove the
exit codes the shell sees (and that a closed pipe is not an error).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any, Callable

import pytest

import dynamics.cli
import fem._cli
import surrogate._cli

MAINS: dict[str, Callable[[list[str]], int]] = {"dynamics": dynamics.cli.main, "fem": fem._cli.main,
                                                "surrogate": surrogate._cli.main}
PROGS = {"dynamics": "python -m dynamics", "fem": "python -m fem", "surrogate": "python -m surrogate"}

PI = ["pull-in", "--vd", "30"]
SW = ["sweep", "--vd", "30", "--va", "10", "--omega-from", "0.99", "--omega-to", "1.0", "--points", "2"]
RE = ["response", "--vd", "30", "--va", "10", "--no-multistart"]
RG = ["region", "--vd", "30", "--va", "10"]
SE = ["sensitivity", "--vd", "30", "--va", "10", "--rate-points", "3"]
TS = ["temperature-stability", "--vd", "30", "--va", "10", "--t-min", "290", "--t-max", "310"]
DW = ["design-window", "--points", "2", "--theta-samples", "1", "--t-samples", "1", "--spot-checks", "0"]
FS = ["stiffness", "--theta", "1", "--temperature", "300", "--mesh", "coarse"]
SV = ["eval", "zhang2022", "--theta", "1", "--temperature", "300"]


def _with(base: list[str], flag: str, *values: str) -> list[str]:
    """`base` with `flag` set to `values` (replacing the flag and as many values if present)."""
    out = list(base)
    if flag in out:
        i = out.index(flag)
        del out[i:i + 1 + len(values)]
    return out + [flag, *values]


def _without(base: list[str], flag: str) -> list[str]:
    i = base.index(flag)
    return base[:i] + base[i + 2:]


#: (category, package, argv, exit code, what the one error line must contain)
REFUSED: list[tuple[str, str, list[str], int, str]] = [
    # --- NaN and infinity: not numbers (surrogate.numbers / fem's ascii_float), at parse time
    ("nan", "dynamics", _with(PI, "--theta", "nan"), 2, "argument --theta: 'nan' is not a number"),
    ("nan", "dynamics", _with(SW, "--va", "NaN"), 2, "argument --va: 'NaN' is not a number"),
    ("nan", "dynamics", _with(SE, "--omega", "nan"), 2, "argument --omega: 'nan'"),
    ("nan", "dynamics", _with(TS, "--t-step", "nan"), 2, "argument --t-step: 'nan'"),
    ("nan", "dynamics", _with(DW, "--theta-spread", "nan"), 2, "argument --theta-spread: 'nan'"),
    ("nan", "fem", _with(FS, "--theta", "nan"), 2, "argument --theta"),
    ("nan", "surrogate", _with(SV, "--theta", "nan"), 2, "argument --theta: 'nan' is not a number"),
    ("inf", "dynamics", _with(PI, "--vd", "inf"), 2, "argument --vd: 'inf' is not a number"),
    ("inf", "dynamics", _with(SW, "--omega-to", "inf"), 2, "argument --omega-to: 'inf'"),
    ("inf", "dynamics", [*RG, "--temperature=-inf"], 2, "argument --temperature: '-inf'"),
    ("inf", "dynamics", _with(RE, "--omega-z", "Infinity"), 2, "argument --omega-z: 'Infinity'"),
    ("inf", "fem", _with(FS, "--temperature", "inf"), 2, "argument --temperature"),
    ("inf", "surrogate", _with(SV, "--temperature", "inf"), 2, "argument --temperature: 'inf'"),
    # --- empty values
    ("empty", "dynamics", _with(PI, "--vd", ""), 2, "argument --vd: '' is not a number"),
    ("empty", "dynamics", _with(SW, "--points", ""), 2, "argument --points: '' is not an integer"),
    ("empty", "dynamics", _with(SE, "--rate-max", ""), 2, "argument --rate-max: ''"),
    ("empty", "fem", _with(FS, "--theta", ""), 2, "argument --theta"),
    ("empty", "surrogate", _with(SV, "--theta", ""), 2, "argument --theta: ''"),
    # --- huge values and sizes
    ("huge", "dynamics", _with(PI, "--vd", "1e308"), 1, "vd_V + va_V = 1e+308 V (the peak comb voltage) is above 4000 V"),
    ("huge", "dynamics", _with(PI, "--vd", "1e309"), 2, "argument --vd: '1e309' overflows a double"),
    ("huge", "dynamics", _with(SW, "--points", "1000000000"), 2,
     "argument --points: 1000000000 is out of range; allowed: an integer in [2, 2000]"),
    ("huge", "dynamics", _with(SW, "--steps-per-period", "1000000000"), 2,
     "argument --steps-per-period: 1000000000 is out of range; allowed: an integer in [8, 4096]"),
    ("huge", "dynamics", _with(SW, "--va", "1e6"), 1, "is above 4000 V, the breakdown field"),
    ("huge", "dynamics", _with(RE, "--va", "1e6"), 1, "is above 4000 V, the breakdown field"),
    ("huge", "dynamics", _with(SE, "--rate-points", "100000000"), 2,
     "argument --rate-points: 100000000 is out of range; allowed: an integer in [2, 1001]"),
    ("huge", "dynamics", _with(SW, "--omega-to", "1e300"), 1, "--omega-to 1e+300 is outside the time-domain window"),
    ("huge", "dynamics", _with(RE, "--rk-points", "1000000"), 2, "argument --rk-points: 1000000 is out of range"),
    ("huge", "dynamics", _with(DW, "--points", "1000"), 2, "argument --points: 1000 is out of range; allowed: an integer in [2, 30]"),
    ("huge", "dynamics", _with(TS, "--t-step", "1e-9"), 1, "at most 1001 are allowed"),
    ("huge", "dynamics", ["transition-sets", "--vd-max", "1e9"], 1, "--vd-max <= 4000 V"),
    ("huge", "dynamics", _with(PI, "--theta", "1e308"), 1, "theta_deg=1e+308 is outside the validity domain"),
    ("huge", "dynamics", _with(SE, "--rate-max", "1e5"), 1, "G = 2 m_p omega_z/(M omega_x)"),
    ("huge", "fem", _with(FS, "--theta", "1e309"), 2, "argument --theta"),
    ("huge", "fem", _with(FS, "--theta", "1e308"), 1, "theta_deg must lie in the open range"),
    ("huge", "fem", _with(FS, "--temperature", "1e6"), 1, "temperature_K must lie in [100, 1000] K"),
    ("huge", "surrogate", _with(SV, "--theta", "1e309"), 2, "argument --theta: '1e309' overflows a double"),
    # --- negative values
    ("negative", "dynamics", _with(PI, "--vd", "-30"), 1, "vd_V must be > 0; got -30.0"),
    ("negative", "dynamics", _with(SW, "--points", "-5"), 2, "argument --points: -5 is out of range"),
    ("negative", "dynamics", _with(RE, "--rk-points", "-5"), 2, "argument --rk-points: -5 is out of range"),
    ("negative", "dynamics", _with(SE, "--rate-max", "-50"), 1, "--rate-max must be > 0 rad/s; got -50.0"),
    ("negative", "dynamics", _with(TS, "--t-step", "-10"), 1, "--t-step must be > 0 K; got -10.0"),
    ("negative", "dynamics", _with(RG, "--va", "-1"), 1, "va_V must be >= 0; got -1.0"),
    ("negative", "dynamics", _with(DW, "--theta-spread", "-1"), 1, "--theta-spread must be >= 0 degrees; got -1.0"),
    ("negative", "dynamics", _with(SW, "--omega-from", "-0.9"), 1, "--omega-from must be > 0; got -0.9"),
    ("negative", "dynamics", ["model", "--temperature", "-5"], 1, "temperature_K must be > 0; got -5.0"),
    ("negative", "dynamics", _with(SW, "--steps-per-period", "-64"), 2, "argument --steps-per-period: -64"),
    ("negative", "fem", _with(FS, "--temperature", "-5"), 1, "temperature_K must be a finite number of kelvin > 0"),
    ("negative", "surrogate", _with(SV, "--temperature", "-5"), 1, "temperature_K must be > 0 K"),
    # --- out of range (of the model, the surrogate, a count, or a validity range)
    ("range", "dynamics", _with(PI, "--theta", "2.5"), 1, "theta_deg=2.5 is outside the validity domain"),
    ("range", "dynamics", _with(RE, "--omega-from", "0.5"), 1,
     "--omega-from is 0.5, outside the averaging's window around resonance"),
    ("range", "dynamics", _with(RG, "--omega-to", "2"), 1, "--omega-to is 2.0, outside the averaging's window"),
    ("range", "dynamics", _with(SE, "--omega", "0.75"), 1, "is 0.65, outside the averaging's window"),
    ("range", "dynamics", _with(_with(SW, "--omega-from", "0.3"), "--omega-to", "0.4"), 1,
     "--steps-per-period 64 at Omega = 0.3 is 19.2 RK4 steps per natural period; at least 32"),
    ("range", "dynamics", _with(SW, "--omega-from", "0.1"), 1, "--omega-from 0.1 is outside the time-domain window"),
    ("range", "dynamics", _with(TS, "--t-min", "100"), 1, "temperature_K=100.0 is outside the validity domain"),
    ("range", "dynamics", _with(PI, "--vd", "1300"), 1, "X = 0 is unstable (net stiffness -0.09492 <= 0)"),
    ("range", "dynamics", _with(SW, "--initial-state", "1.5", "0", "0", "0"), 1, "initial_state must be 4 finite"),
    ("range", "dynamics", _with(DW, "--theta-samples", "0"), 2, "argument --theta-samples: 0 is out of range"),
    ("range", "dynamics", _with(DW, "--spot-checks", "11"), 2, "argument --spot-checks: 11 is out of range"),
    ("range", "dynamics", _with(RE, "--rk-points", "1"), 1, "--rk-points must be 0 (no RK sweeps) or 2 to 2000; got 1"),
    ("range", "dynamics", _with(PI, "--freeze-stiffness-at", "9"), 1, "--freeze-stiffness-at 9.0 is outside"),
    ("range", "dynamics", _with(PI, "--force-factor", "0"), 1, "force_factor must be a finite number > 0; got 0.0"),
    ("range", "dynamics", ["transition-sets", "--vd-min", "0"], 1, "0 < --vd-min < --vd-max"),
    ("range", "dynamics", ["averaging-figures", "--rk-points", "1"], 1, "--rk-points must be 0 (no RK sweeps)"),
    ("range", "dynamics", ["report", "--out", "unused", "--compare", *"abcdefghi"], 1, "--compare takes at most 8"),
    ("range", "fem", _with(FS, "--theta", "30"), 1, "theta_deg must lie in the open range (-5.356, 5.356)"),
    ("range", "surrogate", _with(SV, "--theta", "5"), 1, "theta_deg=5.0 is outside the validity domain"),
    # --- outside the averaging's validity: an error or a pull-in, never a success
    ("validity", "dynamics", _with(RE, "--va", "1000"), 1, "the drive is beyond pull-in: at the peak of the AC drive"),
    ("validity", "dynamics", _with(RG, "--va", "1000"), 1, "the drive is beyond pull-in: at the peak of the AC drive"),
    ("validity", "dynamics", _with(_with(RE, "--vd", "2"), "--va", "700"), 1, "the peak comb stiffness at rest / K is 0.3175"),
    ("validity", "dynamics", _with(RE, "--va", "420"), 1, "F0, the peak comb force on the mass at rest / (K x0) is 0.2024"),
    ("validity", "dynamics", _with(SE, "--va", "1000"), 1, "the drive is beyond pull-in"),
    ("validity", "dynamics", _with(TS, "--va", "1000"), 1, "the drive is beyond pull-in"),
    ("validity", "dynamics", _with(SE, "--va", "200"), 1, "no sensitivity: drive pulled in at Omega=0.9"),
    ("validity", "dynamics", [*DW, "--vd-range", "900", "1000", "--va-range", "900", "1000"], 1,
     "no (V_D, V_A) of the grid keeps every chip in regions A/B"),
    ("validity", "dynamics", _with(RE, "--va", "400"), 1, "No steady state found at Omega=0.9000 from rest"),
    # --- missing values and files
    ("missing", "dynamics", _without(SW, "--omega-from"), 2, "the following arguments are required: --omega-from"),
    ("missing", "dynamics", ["pull-in", "--vd"], 2, "argument --vd: expected one argument"),
    ("missing", "dynamics", _without(RE, "--va"), 2, "the following arguments are required: --va"),
    ("missing", "dynamics", ["report"], 2, "the following arguments are required: --out"),
    ("missing", "dynamics", _with(SE, "--device", "no/such/device.toml"), 1, "no/such/device.toml"),
    ("missing", "dynamics", _with(PI, "--surrogate", "nope"), 1, "'nope' is not a built-in or shipped surrogate"),
    ("missing", "dynamics", ["region", "--vd", "30"], 2, "the following arguments are required: --va"),
    ("missing", "fem", _without(FS, "--temperature"), 2, "the following arguments are required: --temperature"),
    ("missing", "fem", _with(FS, "--calibration", "no/such/calibration.json"), 1, "does not exist"),
    ("missing", "fem", _with(FS, "--device", "nope"), 1, "no shipped device named 'nope'"),
    ("missing", "surrogate", _without(SV, "--temperature"), 2, "the following arguments are required: --temperature"),
    ("missing", "surrogate", ["eval", "nope@1", "--theta", "1", "--temperature", "300"], 1, "'nope@1' is not a built-in"),
    # --- other scripts' digits (Python's float() takes them)
    ("non-ascii", "dynamics", _with(PI, "--theta", "\u0661"), 2, "argument --theta: '\\u0661' is not a number"),
    ("non-ascii", "dynamics", _with(SW, "--va", "\uff13\uff10"), 2, "argument --va: '\\uff13\\uff10' is not a number"),
    ("non-ascii", "dynamics", _with(SE, "--omega", "\uff11"), 2, "argument --omega"),
    ("non-ascii", "dynamics", _with(TS, "--t-step", "\u06f1\u06f0"), 2, "argument --t-step"),
    ("non-ascii", "dynamics", _with(DW, "--points", "\u0668"), 2, "argument --points: '\\u0668' is not an integer"),
    ("non-ascii", "fem", _with(FS, "--theta", "\u0661"), 2, "argument --theta"),
    ("non-ascii", "surrogate", _with(SV, "--theta", "\u0661"), 2, "argument --theta: '\\u0661' is not a number"),
    # --- underscores (Python's float('0_5') is 5.0)
    ("underscore", "dynamics", _with(PI, "--theta", "0_5"), 2, "argument --theta: '0_5' is not a number"),
    ("underscore", "dynamics", _with(SW, "--points", "1_0"), 2, "argument --points: '1_0' is not an integer"),
    ("underscore", "dynamics", _with(RE, "--vd", "3_0"), 2, "argument --vd: '3_0' is not a number"),
    ("underscore", "fem", _with(FS, "--theta", "0_5"), 2, "argument --theta"),
    ("underscore", "surrogate", _with(SV, "--theta", "0_5"), 2, "argument --theta: '0_5' is not a number"),
    # --- garbage
    ("garbage", "dynamics", _with(PI, "--vd", "thirty"), 2, "argument --vd: 'thirty' is not a number"),
    ("garbage", "dynamics", _with(SW, "--omega-from", "0x1"), 2, "argument --omega-from: '0x1' is not a number"),
    ("garbage", "dynamics", _with(RG, "--theta", "1 "), 2, "argument --theta: '1 ' is not a number"),
    ("garbage", "dynamics", _with(SE, "--rate-points", "3.5"), 2, "argument --rate-points: '3.5' is not an integer"),
    ("garbage", "dynamics", _with(PI, "--vd", "1e"), 2, "argument --vd: '1e' is not a number"),
    ("garbage", "dynamics", [*DW, "--vd-range", "5"], 2, "argument --vd-range: expected 2 arguments"),
    ("garbage", "dynamics", ["pullin", "--vd", "30"], 2, "argument command: invalid choice: 'pullin'"),
    ("garbage", "dynamics", _with(SW, "--direction", "sideways"), 2, "argument --direction: invalid choice"),
    ("garbage", "dynamics", ["report", "--out", "unused", "--only", "fig99"], 2, "argument --only: invalid choice"),
    ("garbage", "fem", _with(FS, "--theta", "abc"), 2, "argument --theta"),
    ("garbage", "fem", _with(FS, "--mesh", "huge"), 2, "argument --mesh: invalid choice: 'huge'"),
    ("garbage", "surrogate", ["eval", "zhang2022@x", "--theta", "1", "--temperature", "300"], 1,
     "Invalid surrogate version 'x'"),
]


def _run(package: str, argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """Exit code, stdout and stderr of ``python -m package *argv`` run in-process; an exception other
    than SystemExit (a traceback) propagates and fails the test."""
    try:
        code = MAINS[package](argv)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    out, err = capsys.readouterr()
    return code, out, err


def _error_line(package: str, code: int, err: str) -> str:
    """The one error line of stderr, checked: the last line, the only one saying "error:", preceded only
    by argparse's usage synopsis (exit 2) or by warnings and progress lines (exit 1)."""
    assert "Traceback" not in err
    lines = err.rstrip("\n").splitlines()
    assert lines, "no error message"
    last = lines[-1]
    assert last.startswith(PROGS[package]) and ": error: " in last, last
    assert sum(": error: " in line for line in lines) == 1, err
    if code == 2:
        assert lines[0].startswith("usage: "), err
    else:
        assert all(": warning: " in line or "Warning" in line or line.startswith("[") for line in lines[:-1]), err
    return last


@pytest.mark.parametrize("category, package, argv, code, match", REFUSED,
                         ids=[f"{c[0]}-{c[1]}-{i}" for i, c in enumerate(REFUSED)])
def test_refused_in_one_line(category, package, argv, code, match, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)   # nothing a refused command might write lands in the checkout
    got, out, err = _run(package, argv, capsys)
    line = _error_line(package, got, err)
    assert got == code, line
    assert match in line, line
    if code == 2:
        assert out == ""


def _json(package: str, argv: list[str], capsys: pytest.CaptureFixture[str]) -> dict[str, Any]:
    code, out, err = _run(package, argv, capsys)
    assert code == 0 and "Traceback" not in err, err
    return dict(json.loads(out))


def _forcing_m(vd: float, va: float) -> float:
    """The static deflection (m) under the comb force amplitude at rest: eq. (19) at X = 0 is
    4βE(c4 + c1 b0 + c7) cos φ in units of K·x0."""
    from dynamics import GyroscopeModel

    p = GyroscopeModel(vd_V=vd, va_V=va).nondim
    return 4.0 * p.beta * p.E * (p.c4 + p.c1 * p.b[0] + p.c7) * p.x0_m


def test_answer_time_domain_pull_in_where_the_averaging_refuses(capsys):
    """V_A = 1000 V (refused by the averaging as a drive pull-in, once a silent tame response) pulls in
    at the first station of the time-domain sweep. V_D = 2 V, V_A = 700 V at Ω = 0.9 (refused by the
    averaging, once a math domain error deep in the RK4 kernel: a stage past the stops) pulls in at the
    first station too, with RK4 and with the adaptive DOP853 alike."""
    data = _json("dynamics", [*_with(SW, "--va", "1000"), "--json"], capsys)
    assert data["pulled_in"] is True and data["pull_in_Omega"] == 0.99
    base = _with(_with(_with(_with(SW, "--vd", "2"), "--va", "700"), "--omega-from", "0.9"), "--omega-to", "0.91")
    for method in ("rk4", "dop853"):
        data = _json("dynamics", [*base, "--method", method, "--json"], capsys)
        assert data["pulled_in"] is True and data["pull_in_Omega"] == 0.9


@pytest.mark.parametrize("omega, steps", [("0.25", "128"), ("3.99", "64")])
def test_answer_at_the_ends_of_the_time_domain_window_is_the_linear_response(omega, steps, capsys):
    """At the window's ends the response is far from resonance and small (A ≈ 0.5 % of x0): the linear
    oscillator's |F0/(1 − Ω²)| (static deflection below, mass line above) to 0.5 %, the electrostatic
    softening (6e-4 of K) and the cubic term (γA² ≈ 6e-6) being the rest."""
    argv = [*_with(_with(_with(SW, "--omega-from", omega), "--omega-to", str(float(omega) + 0.01)),
                   "--steps-per-period", steps), "--json"]
    data = _json("dynamics", argv, capsys)
    om = float(omega)
    assert data["settled"][0] and not data["pulled_in"]
    assert data["A_d_m"][0] == pytest.approx(_forcing_m(30.0, 10.0) / abs(1.0 - om**2), rel=5e-3)


def test_answer_not_usable_where_the_time_domain_pulls_in(capsys):
    """V_A = 100 V (β = V_A/V_D = 3.3), inside the averaging's range: the region is one that pulls in (C or D),
    and the RK4 sweeps of the full equations pull in. Known disagreement, kept visible here: the averaged
    down-sweep's jump stays below X_p (region C) while the RK4 down-sweep (step 0.0025 in Ω) pulls in at
    Ω ≈ 1.06 (D); at so large a β the forcing's 2Ω harmonic, which first-order averaging drops, is strong."""
    data = _json("dynamics", [*_with(RG, "--va", "100"), "--json"], capsys)
    assert data["region"] in ("C", "D") and data["pulled_in_up"] is True
    for direction, lo, hi in (("up", "0.9", "1.15"), ("down", "0.95", "1.15")):
        sweep = _json("dynamics", ["sweep", "--vd", "30", "--va", "100", "--omega-from", lo, "--omega-to", hi,
                                   "--points", "81", "--direction", direction, "--json"], capsys)
        assert sweep["pulled_in"] is True, direction


def test_answer_plain_ascii_forms_are_numbers(capsys):
    """'+1', '1.', '.5e1' and '1E0' are plain ASCII decimals: the same answers as '1' and '5'."""
    x = {t: _json("dynamics", [*_with(PI, "--theta", t), "--json"], capsys)["X_p"] for t in ("1", "+1", "1.", "1E0")}
    assert len(set(x.values())) == 1
    k = [_json("surrogate", [*_with(SV, "--theta", t), "--json"], capsys)["K_N_per_m"] for t in ("0.5", ".5", "5e-1")]
    assert len(set(k)) == 1


def test_answer_extrapolated_surrogate_is_the_polynomial(capsys):
    """--extrapolate outside the domain: a warning and the published polynomial's value there."""
    import surrogate

    with pytest.warns(UserWarning, match="extrapolating"):
        data = _json("surrogate", [*_with(SV, "--theta", "5"), "--extrapolate", "--json"], capsys)
    want = surrogate.load("zhang2022").evaluate(5.0, 300.0, extrapolate=True, warn=False)
    assert data["K_N_per_m"] == float(want.K_N_per_m) and data["extrapolated"] is True


def test_the_set_is_large_and_covers_every_kind_of_bad_input():
    kinds = {c[0] for c in REFUSED}
    assert {"nan", "inf", "empty", "huge", "negative", "range", "missing", "non-ascii", "underscore", "garbage",
            "validity"} <= kinds
    assert {c[1] for c in REFUSED} == {"dynamics", "fem", "surrogate"}
    commands = {c[2][0] for c in REFUSED if c[1] == "dynamics"} - {"pullin"}
    assert commands >= {"model", "pull-in", "sweep", "response", "region", "transition-sets", "sensitivity",
                        "temperature-stability", "design-window", "averaging-figures", "report"}
    assert len(REFUSED) + 9 >= 80      # + the invocations of the answer tests above


REPO = Path(__file__).resolve().parents[1]
SHELL_CASES = [
    (["dynamics", *_with(PI, "--vd", "1e308")], 1, "python -m dynamics: error: vd_V + va_V = 1e+308 V"),
    (["dynamics", *_with(SW, "--points", "1000000000")], 2, "python -m dynamics sweep: error: argument --points"),
    (["fem", *_with(FS, "--theta", "\u0661")], 2, "python -m fem stiffness: error: argument --theta"),
    (["surrogate", *_with(SV, "--theta", "0_5")], 2, "python -m surrogate eval: error: argument --theta: '0_5'"),
]


def test_exit_codes_seen_by_the_shell_and_a_closed_pipe():
    """Four refusals as real processes (exit status and the one error line), and a dynamics command
    writing into a pipe whose reader has gone (`| head`): exit 0, nothing on stderr. Run concurrently."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    procs = [subprocess.Popen([sys.executable, "-m", *argv], cwd=REPO, env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for argv, _, _ in SHELL_CASES]
    read_end, write_end = os.pipe()
    os.close(read_end)            # the reader is gone before anything is written, as after `| head -1`
    try:
        pipe = subprocess.Popen([sys.executable, "-m", "dynamics", "model", "--json"], cwd=REPO, env=env,
                                stdout=write_end, stderr=subprocess.PIPE, text=True)
    finally:
        os.close(write_end)
    for proc, (argv, code, start) in zip(procs, SHELL_CASES):
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == code, (argv, err)
        assert err.splitlines()[-1].startswith(start) and "Traceback" not in err, err
    _, err = pipe.communicate(timeout=120)
    assert (pipe.returncode, err) == (0, "")


@pytest.mark.parametrize("argv", [
    ["fem", "-v", "stiffness", "--theta", "0", "--temperature", "300"],
    ["dynamics", "-v", "transition-sets", "--theta", "0", "--method", "newton"],   # the engine's default takes ~1 s
])
def test_ctrl_c_during_a_long_command_is_one_line_and_exit_130(argv):
    """SIGINT once the command is working (its first progress line is out): the shell sees 130 = 128 + SIGINT
    and one line, not a KeyboardInterrupt traceback. Both commands log progress and take seconds, so the
    signal lands inside the solve, not in the imports. ``-v``: every progress message is a line at once (without
    it a non-terminal stderr gets one every 10 s, and the test waited for the transition sets' first 19 s)."""
    import signal
    env = {**os.environ, "PYTHONPATH": str(REPO), "MPLBACKEND": "Agg"}
    # Ctrl-C as in an interactive shell: SIGINT at its default in the child even when pytest itself was started
    # with SIGINT ignored (`cmd &` in a script), where Python would never raise KeyboardInterrupt.
    proc = subprocess.Popen([sys.executable, "-m", *argv], cwd=REPO, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        first = proc.stderr.readline()             # the first progress line: the work has started
        assert first, "the command ended before logging progress"
        proc.send_signal(signal.SIGINT)
        rest = proc.stderr.read()
        assert proc.wait(timeout=60) == 130, rest
    finally:
        proc.kill()
        proc.wait()
    assert "Traceback" not in rest and rest.splitlines()[-1] == f"{PROGS[argv[0]]}: interrupted", rest


def test_yield_json_of_a_failing_nominal_chip_is_strict_json_with_nulls(capsys):
    """A chip that fails on its region has no sensitivity or nonlinearity: `yield --json` writes those as
    null (strict JSON: a NaN would be the invalid token NaN or a ValueError traceback)."""
    from dynamics.cli import main

    wafer = str(Path(__file__).resolve().parents[1] / "data" / "wafers" / "zhang2022-wafer.toml")
    assert main(["yield", "--device", wafer, "--vd", "30", "--va", "16", "--samples", "16", "--allowed-regions", "A",
                 "--json"]) == 0
    out = capsys.readouterr().out
    data = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c} in the output"))
    assert data["n_pass"] < data["n_samples"] and data["failures"]["region"] > 0
    assert None in [v for chip in data["worst"] for v in chip.values() if not isinstance(v, (dict, list, str))]
