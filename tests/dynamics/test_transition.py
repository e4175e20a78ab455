"""Transition sets H, B, DL: the Duffing cusp in closed form and agreement with the region classifier."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from dynamics import GyroscopeModel, GyroscopeParameters
from dynamics.cli import main
from dynamics.averaging.continuation import NewtonOptions, correct
from dynamics.core.model import PAPER_FORCE_FACTOR
from dynamics.averaging.regions import classify_region
from dynamics.averaging.transition import ExtendedSystem, transition_sets


def test_hysteresis_set_reproduces_the_duffing_cusp():
    """Electrostatics off (c1 = c7 = 0, forcing F = 4c4βE only): the H system at V_D = 30 V gives
    A_c² = 8ξ/(3√3γ), F_c² = 32ξ³/(9√3γ), σ_c = √3ξ within 2 % (the closed form holds damping ξ,
    the slow flow ξΩ: a ~1 % shift)."""
    m = GyroscopeModel(GyroscopeParameters(force_factor=PAPER_FORCE_FACTOR), vd_V=30.0, va_V=5.0)
    p = m.nondim.replace(c1=0.0, c7=0.0)
    g, xi = p.gamma, p.xi
    A_c = math.sqrt(8 * xi / (3 * math.sqrt(3) * g))
    F_c = math.sqrt(32 * xi**3 / (9 * math.sqrt(3) * g))
    s_c = math.sqrt(3) * xi
    # phase guess from the Duffing slow flow: sin θ = −ξA/F, cos θ = −(σ − ¾γA²)A/F
    th = math.atan2(-xi * A_c / F_c, -(s_c - 0.75 * g * A_c**2) * A_c / F_c)
    va_guess = F_c / (4 * p.c4 * p.E / 30.0)            # F = 4c4 E V_A/V_D at V_D = 30 V
    system = ExtendedSystem("H", p, vd_ref_V=30.0)
    w0 = np.array([A_c * math.cos(th) * 1.05, -A_c * math.sin(th) * 0.95, s_c * 1.1, va_guess / 10, 3.0])
    t = np.zeros(5)
    t[-1] = 1.0
    res = correct(system.fun, w0, t, NewtonOptions(tol=1e-11, max_iter=40))
    assert res is not None
    w = res[0]
    F = 4 * p.c4 * (w[3] / w[4]) * p.E
    assert math.hypot(w[0], w[1]) == pytest.approx(A_c, rel=0.02)
    assert F == pytest.approx(F_c, rel=0.02)
    assert w[2] == pytest.approx(s_c, rel=0.02)


@pytest.fixture(scope="module")
def sets_theta0():
    """The sets at θ = 0, seeded along V_A = V_D at 8, 16, 26, 40 V: one region change in each interval
    (the changes are near 12.2, 21.5, 36.4 V), which the seeding bisects as it does on the default
    2 V grid, with fewer classifications."""
    m = GyroscopeModel(GyroscopeParameters(force_factor=PAPER_FORCE_FACTOR), vd_V=30.0, va_V=30.0)
    return m, transition_sets(m, ray_V=np.array([8.0, 16.0, 26.0, 40.0]))


def test_all_three_sets_are_found_and_continued(sets_theta0):
    _, sets = sets_theta0
    assert [(s["from"], s["to"]) for s in sets.seeds] == [("A", "B"), ("B", "C"), ("C", "D")]
    kinds = sorted(c.kind for c in sets.curves)
    assert kinds == ["B", "DL", "H"], sets.message
    for c in sets.curves:
        assert len(c.vd_V) > 20
        assert all(r not in ("step-underflow", "max-steps") for r in c.end_reasons), (c.kind, c.end_reasons)


@pytest.mark.parametrize("vd", [10.0, 20.0, 30.0, 40.0])
def test_each_set_separates_the_regions_it_bounds(sets_theta0, vd):
    """Just below/above each set (±2 % in V_A at fixed V_D) the curve topology is A|B (H), B|C (B),
    C|D (DL): the extended-system solutions are the topology's boundaries, found independently (region C
    ends below DL, where a down-sweep's jump starts to overshoot X_p; docs/theory/batch.rst)."""
    m, sets = sets_theta0
    pairs = {"H": ("A", "B"), "B": ("B", "C"), "DL": ("C", "D")}
    for kind, (below, above) in pairs.items():
        for va in sets.va_on(kind, vd):
            r_lo = classify_region(m.with_operating_point(vd_V=vd, va_V=va * 0.98)).topology
            r_hi = classify_region(m.with_operating_point(vd_V=vd, va_V=va * 1.02)).topology
            assert (r_lo, r_hi) == (below, above), (kind, vd, va)


def test_hysteresis_set_follows_the_duffing_forcing_product(sets_theta0):
    """The cusp needs a fixed forcing amplitude ∝ V_D V_A; the electrostatic stiffness (∝ V_D²) moves
    it by under 2 % between 10 and 40 V."""
    _, sets = sets_theta0
    products = [vd * sets.va_on("H", vd)[0] for vd in (10.0, 20.0, 30.0, 40.0)]
    assert max(products) / min(products) < 1.02


@pytest.mark.slow
@pytest.mark.parametrize("method", ["engine", "newton"])
def test_transition_sets_cli(tmp_path, capsys, method):
    png = tmp_path / "sets.png"
    assert main(["transition-sets", "--theta", "1", "--method", method, "--json", "--plot", str(png)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert sorted(c["kind"] for c in data["curves"]) == ["B", "DL", "H"]
    assert png.stat().st_size > 10_000
