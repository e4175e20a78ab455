"""Transition sets on the batched engine (dynamics.batch.boundaries): the extended system's solution, the
topology boundaries on two devices of their own voltage ranges, the requested V_D range, no raw warnings."""

from __future__ import annotations

import importlib.util
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from dynamics import GyroscopeModel, GyroscopeParameters
from dynamics.averaging.continuation import NewtonOptions, correct
from dynamics.averaging.transition import ExtendedSystem
from dynamics.batch.boundaries import SET_SIDES, curve_topologies, transition_sets_engine
from dynamics.batch.engine import classify, classify_regions
from dynamics.batch.params import nondim_batch
from dynamics.batch.ranges import voltage_range
from dynamics.cli import main
from dynamics.core.model import PAPER_FORCE_FACTOR

LOWVOLT = Path(__file__).parent / "fixtures" / "lowvolt.toml"


def paper_model(theta_deg: float = 0.0) -> GyroscopeModel:
    return GyroscopeModel(GyroscopeParameters(force_factor=PAPER_FORCE_FACTOR), vd_V=30.0, va_V=30.0,
                          theta_deg=theta_deg)


def lowvolt_model() -> GyroscopeModel:
    return GyroscopeModel(GyroscopeParameters.from_device(LOWVOLT), vd_V=3.0, va_V=3.0)


def soi50_model() -> GyroscopeModel:
    """soi50 with the engine tests' stand-in stiffness (none is shipped; test_batch.py defines it)."""
    spec = importlib.util.spec_from_file_location("_batch_tests", Path(__file__).with_name("test_batch.py"))
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.device_model("soi50")


@pytest.mark.parametrize("theta", [pytest.param(-2.0, marks=pytest.mark.slow), 0.0,
                                   pytest.param(2.0, marks=pytest.mark.slow)])
def test_engine_sets_solve_the_extended_system(theta):
    """From 8 points of each engine set, the extended system of dynamics.averaging.transition (quadrature slow
    flow, its own equations: ψᵀG_uu[v, v] for H, the rank minor for B, two folds for DL), started 0.1 % off
    in V_A at the same V_D, converges back to the engine's V_A within 1e-6 relative (the issue's bound; both
    solve their equations to ~1e-10, so a different set or a wrong equation would show as ≥ 1e-3)."""
    m = paper_model(theta)
    sets = transition_sets_engine(m, vd_range_V=(2.0, 60.0), va_max_V=80.0)
    assert sorted(c.kind for c in sets.curves) == ["B", "DL", "H"], sets.message
    for c in sets.curves:
        system = ExtendedSystem(c.kind, m.nondim, float(m.vd_V))
        t_fix = np.zeros(system.n + 1)
        t_fix[-1] = 1.0
        for k in np.linspace(0, len(c.vd_V) - 1, 8).astype(int):
            w0 = np.concatenate([c.states[k], [1.001 * c.va_V[k] / 10.0, c.vd_V[k] / 10.0]])
            res = correct(system.fun, w0, t_fix, NewtonOptions(tol=1e-11, max_iter=30))
            assert res is not None, (c.kind, c.vd_V[k])
            assert res[0][-2] * 10.0 == pytest.approx(c.va_V[k], rel=1e-6), (c.kind, c.vd_V[k])


def test_engine_topology_is_the_classifiers():
    """curve_topologies (walks only) gives classify's topology on a 5 × 5 grid of the low-voltage device, all
    four letters on it (the same rule without the jumps; this keeps the two from drifting apart)."""
    m = lowvolt_model()
    v = np.geomspace(1.0, 20.0, 5)
    batch = nondim_batch(m, vd_V=v[:, None], va_V=v[None, :])
    mine = curve_topologies(batch).topology
    assert set(mine) == set("ABCD")
    assert mine.tolist() == classify(batch).topology.ravel().tolist()


def _sets_and_sides(model: GyroscopeModel, vd_range: tuple[float, float]):
    """The sets in `vd_range` (all three found, every point inside it, ≥ 20 points each) and, per set,
    (V_D, V_A) at 20 of its points with the two batches 1 % below and above in V_A at the same V_D."""
    sets = transition_sets_engine(model, vd_range_V=vd_range, va_max_V=voltage_range(model).hi_V)
    assert sorted(c.kind for c in sets.curves) == ["B", "DL", "H"], sets.message
    out = {}
    for c in sets.curves:
        assert np.all((c.vd_V >= vd_range[0]) & (c.vd_V <= vd_range[1])), c.kind
        assert len(c.vd_V) >= 20, (c.kind, len(c.vd_V))
        k = np.linspace(0, len(c.vd_V) - 1, 20).astype(int)
        vd, va = c.vd_V[k], c.va_V[k]
        out[c.kind] = (vd, va, nondim_batch(model, vd_V=np.concatenate([vd, vd]),
                                            va_V=np.concatenate([0.99 * va, 1.01 * va])))
    return out


DEVICES = {"lowvolt": (lowvolt_model, (1.5, 20.0)), "soi50": (soi50_model, (3.0, 40.0))}


@pytest.mark.parametrize("device", sorted(DEVICES))
def test_each_set_separates_the_topologies_on_either_side(device):
    """1 % below and above each set in V_A, at 20 points of it, the curve's topology is the set's lower and
    upper letter (H: A|B, B: B|C, DL: C|D) on two devices of their own voltage ranges (the low-voltage one's
    regions change below 10 V). 1 %: the sets are solved to ~1e-10 relative and the topology changes within
    0.1 % of them, so a set off by more than 1 % fails."""
    make, vd_range = DEVICES[device]
    for kind, (vd, va, batch) in _sets_and_sides(make(), vd_range).items():
        t = curve_topologies(batch).topology
        assert list(zip(t[:20], t[20:])) == [SET_SIDES[kind]] * 20, (kind, vd, va, t)


@pytest.mark.slow
@pytest.mark.parametrize("device", sorted(DEVICES))
def test_each_set_separates_the_regions_on_either_side(device):
    """The same points with the engine's regions (the sweeps, jumps followed): H is the region boundary A|B;
    below B the region is still B (no sweep pulls in before the curve splits); above DL it is D (both do).
    Region C starts at B only at low V_D: above a device-dependent V_D both jumps still land after the split
    (docs/theory/batch.rst), so B is not asserted to be a region boundary."""
    make, vd_range = DEVICES[device]
    for kind, (vd, va, batch) in _sets_and_sides(make(), vd_range).items():
        r = classify(batch)
        assert "".join(r.topology) == "".join(SET_SIDES[kind][0] * 20 + SET_SIDES[kind][1] * 20), kind
        expect = {"H": ("A" * 20, "B" * 20), "B": ("B" * 20, None), "DL": (None, "D" * 20)}[kind]
        for got, want in zip(("".join(r.region[:20]), "".join(r.region[20:])), expect):
            assert want is None or got == want, (kind, vd, va, r.region)


def test_low_voltage_device_changes_region_below_10_V():
    """The fixture is what it claims: on V_A = V_D its regions change below 10 V (A near 1 V, C or D by 10 V)."""
    r = classify_regions(lowvolt_model(), vd_V=[1.0, 10.0], va_V=[1.0, 10.0]).region
    assert r[0] == "A" and r[1] in ("C", "D")


def test_engine_sets_raise_no_raw_numpy_warning():
    """Trial points of the walks and of Newton may leave (0, 1); those are silenced where they occur, so
    nothing reaches the terminal (a warning would be an error here)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        transition_sets_engine(lowvolt_model(), vd_range_V=(1.5, 20.0), va_max_V=24.0)


def test_transition_sets_default_to_the_devices_own_range(capsys):
    """Without --vd-min/--vd-max the sets span the device's voltage range (dynamics.batch.ranges), not the
    paper's 2-60 V: on the low-voltage device all three are found below its 24 V top."""
    vr = voltage_range(lowvolt_model())
    assert main(["transition-sets", "--device", str(LOWVOLT), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert sorted(c["kind"] for c in data["curves"]) == ["B", "DL", "H"]
    assert data["vd_range_V"] == pytest.approx([vr.lo_V, vr.hi_V], rel=1e-12)
    for c in data["curves"]:
        assert max(c["va_V"]) <= vr.hi_V and vr.lo_V <= min(c["vd_V"]) and max(c["vd_V"]) <= vr.hi_V


def test_transition_sets_cli_honours_the_vd_range_on_the_engine(capsys):
    assert main(["transition-sets", "--device", str(LOWVOLT), "--vd-min", "2", "--vd-max", "12", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert sorted(c["kind"] for c in data["curves"]) == ["B", "DL", "H"]
    for c in data["curves"]:
        assert min(c["vd_V"]) >= 2.0 and max(c["vd_V"]) <= 12.0, c["kind"]


def test_bad_range_names_the_value():
    with pytest.raises(Exception, match=r"vd_range_V must satisfy 0 < lo < hi"):
        transition_sets_engine(paper_model(), vd_range_V=(10.0, 5.0))


@pytest.mark.slow
def test_engine_sets_with_the_exact_force_solve_the_exact_extended_system():
    """The same check for the exact comb force (the engine's series of f against the quadrature), 5 points
    per set, 1e-6 relative."""
    m = paper_model()
    sets = transition_sets_engine(m, vd_range_V=(2.0, 60.0), va_max_V=80.0, force_law="exact")
    assert sorted(c.kind for c in sets.curves) == ["B", "DL", "H"], sets.message
    for c in sets.curves:
        system = ExtendedSystem(c.kind, m.nondim, float(m.vd_V), "exact")
        t_fix = np.zeros(system.n + 1)
        t_fix[-1] = 1.0
        for k in np.linspace(0, len(c.vd_V) - 1, 5).astype(int):
            w0 = np.concatenate([c.states[k], [1.001 * c.va_V[k] / 10.0, c.vd_V[k] / 10.0]])
            res = correct(system.fun, w0, t_fix, NewtonOptions(tol=1e-11, max_iter=30))
            assert res is not None and res[0][-2] * 10.0 == pytest.approx(c.va_V[k], rel=1e-6), (c.kind, k)


@pytest.mark.slow
def test_continuation_seeded_on_the_devices_own_ray_finds_the_same_sets():
    """The check path (dynamics.averaging.transition, its ray now geometric over the requested range, not the
    paper's 4-60 V) finds all three sets on the low-voltage device too, on the engine's curves: V_A at the
    continuation's points, interpolated linearly between the engine's 48 points (error below 1e-3 at their
    spacing), within 1e-3 relative."""
    from dynamics.averaging.transition import transition_sets

    m = lowvolt_model()
    vr = voltage_range(m)
    today = transition_sets(m, vd_range_V=(vr.lo_V, vr.hi_V), va_max_V=vr.hi_V)
    fast = {c.kind: c for c in transition_sets_engine(m).curves}
    assert sorted(c.kind for c in today.curves) == ["B", "DL", "H"], today.message
    for c in today.curves:
        e = fast[c.kind]
        inside = (c.vd_V > e.vd_V[0]) & (c.vd_V < e.vd_V[-1])
        assert inside.sum() >= 10, c.kind
        va = np.exp(np.interp(np.log(c.vd_V[inside]), np.log(e.vd_V), np.log(e.va_V)))
        assert np.max(np.abs(va / c.va_V[inside] - 1)) < 1e-3, c.kind
