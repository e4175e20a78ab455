"""Regions A–D (Figs. 11, 12, 14, 15) and the forcing-scale decision (docs/theory/readings.rst, 'Forcing scale')."""

from __future__ import annotations

import functools
import json

import numpy as np
import pytest

from dynamics import GyroscopeModel, GyroscopeParameters
from dynamics.cli import main
from dynamics.averaging.regions import classify_region
from dynamics.core.model import PAPER_FORCE_FACTOR
from dynamics.numerics import bisect

FIG14_POINTS = [(10.0, 10.0), (30.0, 10.0), (30.0, 30.0), (40.0, 40.0)]


@functools.lru_cache(maxsize=None)   # (30, 30) and (40, 40) V are classified by two tests: once in the module
def _region(vd, va, theta=0.0, factor=PAPER_FORCE_FACTOR):
    m = GyroscopeModel(GyroscopeParameters(force_factor=factor), theta_deg=theta, vd_V=vd, va_V=va)
    return classify_region(m)


def test_fig14_points_classify_a_b_c_d_with_the_chosen_force_factor():
    assert [_region(vd, va).region for vd, va in FIG14_POINTS] == ["A", "B", "C", "D"]


def test_literal_finger_count_does_not_reproduce_fig14():
    """With N taken literally (factor 1) the model gives A, B, B, C: documented, not hidden."""
    assert [_region(vd, va, factor=1.0).region for vd, va in FIG14_POINTS] == ["A", "B", "B", "C"]


def test_fig11a_unique_and_fig11b_jump():
    """Fig. 11a (20 V, 5 V, θ = ±2°) unique; Fig. 11b (20 V, 10 V, θ = 0) jumps only with factor 2."""
    assert _region(20.0, 5.0, theta=-2.0).region == "A"
    assert _region(20.0, 5.0, theta=2.0).region == "A"
    assert _region(20.0, 10.0).region == "B"
    assert _region(20.0, 10.0, factor=1.0).region == "A"


def test_region_c_and_d_structure():
    """C: two curves whose fold ranges overlap (down-sweep jump below the up-sweep jump); D: disjoint."""
    c, d = _region(30.0, 30.0), _region(40.0, 40.0)
    assert c.n_curves == 2 and c.down_jump_Omega < c.up_jump_Omega
    assert d.n_curves == 2 and d.down_jump_Omega >= d.up_jump_Omega
    assert c.max_A_d_m <= c.pull_in_amplitude_m * (1 + 1e-12)


def _feasible_limit(theta, vd=30.0):
    """V_A (V) of the B|C boundary at V_D = 30 V by bisection on the classifier in [8, 18] V (the limits
    lie in 9–16 V) to 0.02 V."""
    lo, hi = bisect(lambda va: _region(vd, va, theta=theta).region in "AB", 8.0, 18.0, 0.02)
    return 0.5 * (lo + hi)


def test_feasible_region_shrinks_for_inclined_combs():
    """Claim 15: the feasible region A ∪ B is smaller for θ = ±1°, ±2° than at θ = 0 (along V_D = 30 V):
    0.2 V below the θ = 0 limit (bisected to 0.02 V) every inclined comb is already outside A ∪ B, i.e.
    its limit is lower by more than 0.2 V (regions are ordered in V_A). Measured limits: 9.19, 13.99,
    15.45, 15.08, 13.77 V at θ = −2 … 2."""
    va = _feasible_limit(0.0) - 0.2
    assert _region(30.0, va).region in "AB"
    for theta in (-2.0, -1.0, 1.0, 2.0):
        assert _region(30.0, va, theta=theta).region not in "AB", theta


def test_region_cli_json(capsys):
    assert main(["region", "--vd", "30", "--va", "30", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["region"] == "C" and data["force_factor"] == PAPER_FORCE_FACTOR
    assert main(["region", "--vd", "30", "--va", "30", "--force-factor", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["region"] == "B"


def test_region_cli_bad_voltage(capsys):
    code = main(["region", "--vd", "-5", "--va", "30"])
    assert code == 1
    assert "vd_V" in capsys.readouterr().err


@pytest.mark.slow
def test_regions_agree_with_slow_flow_sweeps():
    """Quasi-static slow-flow sweeps (with the jump transients): A no jump; B jumps, no pull-in;
    C pull-in on exactly one sweep; D pull-in on both."""
    from dynamics.averaging.quasistatic import slowflow_sweep

    omega = np.linspace(0.85, 1.2, 351)
    for (vd, va), region in zip(FIG14_POINTS, "ABCD"):
        p = GyroscopeModel(GyroscopeParameters(force_factor=PAPER_FORCE_FACTOR), vd_V=vd, va_V=va).nondim
        sweeps = [slowflow_sweep(p, omega, direction=d, sense=False) for d in ("up", "down")]
        pulled = sum(s.pulled_in for s in sweeps)
        jumps = sum(int(s.jumped[1:].sum()) for s in sweeps)
        assert pulled == {"A": 0, "B": 0, "C": 1, "D": 2}[region]
        assert (jumps > 0) == (region != "A")


@pytest.mark.slow
def test_regions_agree_with_rk_sweeps():
    """RK4 sweeps of eq. (17) (exact forces, 86 stations on Ω ∈ [0.95, 1.12]): pull-in on no sweep in
    A and B, on exactly one in C (the up-sweep, at its jump), on both in D."""
    from dynamics.timedomain.sweep import frequency_sweep

    omega = np.linspace(0.95, 1.12, 86)
    for (vd, va), region in zip(FIG14_POINTS, "ABCD"):
        m = GyroscopeModel(GyroscopeParameters(force_factor=PAPER_FORCE_FACTOR), vd_V=vd, va_V=va)
        pulled = [frequency_sweep(m, omega, direction=d).pulled_in for d in ("up", "down")]
        assert pulled == {"A": [False, False], "B": [False, False], "C": [True, False],
                          "D": [True, True]}[region]


def test_fig14_brackets_the_force_factor_rather_than_fixing_it():
    """The qualitative figures only bound the factor (A, B, C, D and the Fig. 11b jump hold for about
    1.5 … 2.05; the curve topology A, B, C, D for 1.7 … 2.9): at 1.45 (20, 10) V has no jump yet; at 1.6
    the (40, 40) point's curves still overlap (topology C) but both sweeps pull in (region D); at 2.1 the
    (30, 30) point's down-sweep pulls in too (D, topology still C); at 3.0 the (10, 10) point already
    jumps. Factor 2 is chosen inside that band for a physical reason (two faces per finger), not fitted."""
    assert _region(20.0, 10.0, factor=1.45).region == "A"
    r = [_region(vd, va, factor=1.6) for vd, va in FIG14_POINTS]
    assert [x.region for x in r] == ["A", "B", "C", "D"] and [x.topology for x in r] == ["A", "B", "C", "C"]
    r = _region(30.0, 30.0, factor=2.1)
    assert (r.region, r.topology) == ("D", "C")
    assert _region(10.0, 10.0, factor=3.0).region == "B"
