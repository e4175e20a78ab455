"""The batched engine (dynamics.batch) against its independent oracles: the continuation classifier
(classify_region), the slow flow's closed form and quadrature, the scalar model."""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import multiprocessing
from pathlib import Path

import numpy as np
import pytest

from dynamics import GyroscopeModel
from dynamics.averaging.regions import classify_region
from dynamics.averaging.slowflow import SlowFlow, cartesian_from_polar, polar_rates_closed_form
from dynamics.batch.coefficients import drive_coefficients
from dynamics.batch.engine import classify_regions
from dynamics.batch.params import nondim_batch
from dynamics.errors import ParameterError


@pytest.fixture(scope="module")
def model():
    return GyroscopeModel()


def test_nondim_batch_equals_the_scalar_model_bit_for_bit(model):
    vd, va, th = np.array([10.0, 33.0]), np.array([5.0, 20.0, 41.0]), np.array([-1.3, 0.0, 1.9])
    b = nondim_batch(model, vd_V=vd[:, None, None], va_V=va[None, :, None], theta_deg=th)
    assert b.shape == (2, 3, 3) and b.b.shape == (2, 3, 3, 7)
    k = 0
    for i in range(2):
        for j in range(3):
            for m in range(3):
                assert b.point(k) == model.with_operating_point(vd_V=vd[i], va_V=va[j], theta_deg=th[m]).nondim
                k += 1


@pytest.mark.parametrize("force_law", ["taylor", "exact"])
def test_fixed_amplitude_reduction_equals_the_slow_flow(model, force_law):
    """The five coefficient functions reproduce the averaged drive rates at random (A, θ1, σ): the closed
    form (27)–(28) to 1e-15 (Taylor) and the quadrature SlowFlow to 1e-13 (both laws; the quadrature's own
    accuracy is ~1e-15 of the rates, which are O(0.1))."""
    p = model.with_operating_point(vd_V=40.0, va_V=40.0, theta_deg=1.5).nondim
    prm = {f.name: np.asarray(getattr(p, f.name), dtype=float) for f in dataclasses.fields(p)}
    rng = np.random.default_rng(1)
    A, th, sig = rng.uniform(0.01, 0.98, 40), rng.uniform(-math.pi, math.pi, 40), rng.uniform(-0.2, 0.3, 40)
    co = drive_coefficients(prm, A, force_law=force_law)
    c, s, Om = np.cos(th), np.sin(th), np.sqrt(1 + sig)
    dA = (-s * (co.p0 + co.p1 * c) - p.xi * Om * A / 2) / Om
    AdT = (A / 2) * (co.sigma(c) - sig) / Om
    if force_law == "taylor":
        ref = polar_rates_closed_form(p, A, th, np.full(40, 1e-3), np.zeros(40), sig)
        assert np.max(np.abs(dA - ref[0])) < 1e-15 and np.max(np.abs(AdT - ref[1])) < 1e-15
    flow = SlowFlow(p, force_law)
    pq = np.stack(cartesian_from_polar(A, th), -1)
    S = np.array([flow.drive_derivatives(pq[i], sig[i], order=0)[0] for i in range(40)]) / Om[:, None]
    assert np.max(np.abs(dA * c - AdT * s - S[:, 0])) < 1e-13
    assert np.max(np.abs(-dA * s - AdT * c - S[:, 1])) < 1e-13


def test_fig14_points_are_A_B_C_D(model):
    r = classify_regions(model, vd_V=[10.0, 30.0, 30.0, 40.0], va_V=[10.0, 10.0, 30.0, 40.0], theta_deg=0.0)
    assert r.region.tolist() == ["A", "B", "C", "D"]
    assert r.valid.all()


@pytest.mark.parametrize("force_law", ["taylor", "exact"])
def test_folds_and_jumps_equal_the_continuation(model, force_law):
    """Jump frequencies equal the continuation's located folds to 1e-6 relative (the brief's tolerance;
    both locate the same fold of the same slow flow to round-off, so a bug shows as ≥ 1e-4), and the
    curve topology is the continuation's."""
    from dynamics.averaging.regions import curve_topology
    from dynamics.averaging.response import frequency_response
    from dynamics.averaging.validity import REGION_WINDOW

    pts = [(30.0, 10.0), (30.0, 30.0), (40.0, 40.0), (20.0, 20.0), (30.0, 40.0)]
    if force_law == "exact":
        pts = pts[::2]
    r = classify_regions(model, vd_V=[p[0] for p in pts], va_V=[p[1] for p in pts], theta_deg=0.0,
                         force_law=force_law)
    for k, (vd, va) in enumerate(pts):
        resp = frequency_response(model.with_operating_point(vd_V=vd, va_V=va, theta_deg=0.0), window=REGION_WINDOW,
                                  force_law=force_law, multistart=False, sense=False)
        top = curve_topology(resp)
        assert r.topology[k] == top.letter
        assert r.up_jump_Omega[k] == pytest.approx(top.up_fold.Omega, rel=1e-6)
        assert r.down_jump_Omega[k] == pytest.approx(top.down_fold.Omega, rel=1e-6)


def test_the_disagreeing_points_are_D_by_the_sweeps(model):
    """(30, 40) and (40, 30) V at θ = 0: the curves' fold ranges overlap (topology C) but both sweeps' jumps
    pull in (region D), as the RK4 sweeps of the full equations do (docs/theory/batch.rst, 'One meaning
    of region')."""
    r = classify_regions(model, vd_V=[30.0, 40.0], va_V=[40.0, 30.0], theta_deg=0.0)
    assert r.topology.tolist() == ["C", "C"] and r.region.tolist() == ["D", "D"]
    assert r.pulled_in_up.all() and r.pulled_in_down.all()


@pytest.mark.slow
def test_the_three_classifiers_agree_where_they_used_to_differ(model):
    """classify_region (continuation), classify_chip (slow-flow sweeps, same window) and the engine give the
    same region on {10, 20, 30, 40}² V at θ = 0 (they disagreed at (30, 40) and (40, 30) before)."""
    from dynamics.analysis.design_window import classify_chip

    v = np.array([10.0, 20.0, 30.0, 40.0])
    r = classify_regions(model, vd_V=v[:, None], va_V=v[None, :], theta_deg=0.0)
    for i, vd in enumerate(v):
        for j, va in enumerate(v):
            m = model.with_operating_point(vd_V=vd, va_V=va, theta_deg=0.0)
            assert r.region[i, j] == classify_region(m).region == classify_chip(m, rates_rad_per_s=None).region


def test_bad_input_names_the_value(model):
    with pytest.raises(ParameterError, match="broadcast"):
        classify_regions(model, vd_V=[10.0, 20.0], va_V=[1.0, 2.0, 3.0])
    with pytest.raises(ParameterError, match="vd_V must be finite values > 0; got -3.0"):
        classify_regions(model, vd_V=[10.0, -3.0], va_V=[1.0, 2.0])
    with pytest.raises(ParameterError, match="va_V must be finite values >= 0; got nan"):
        classify_regions(model, vd_V=[10.0, 3.0], va_V=[1.0, float("nan")])
    with pytest.raises(ParameterError, match="at most"):
        nondim_batch(model, vd_V=np.ones((4000, 4000)), va_V=1.0)


# ---------------------------------------------------------------------------------------------------
# Agreement with the continuation classifier on random points of two devices
# ---------------------------------------------------------------------------------------------------

class Soi50Stiffness:
    """A stand-in stiffness for the soi50 example device (none is shipped): K and Γ smooth in θ and T,
    of the size its 10 um beams give. The engine's agreement is about the dynamics, not the beams."""

    ref = "soi50-standin@1"
    domain = {"theta_deg": (-1.5, 1.5), "temperature_K": (250.0, 350.0)}

    def __init__(self):
        from dynamics.core.model import GyroscopeParameters

        self.device = GyroscopeParameters.from_device("soi50").device_record

    def evaluate(self, theta_deg, temperature_K, *, extrapolate=False):
        from types import SimpleNamespace

        th, T = np.asarray(theta_deg, dtype=float), np.asarray(temperature_K, dtype=float)
        K = 150.0 * (1.0 + 0.12 * th) * (1.0 - 6e-5 * (T - 300.0))
        return SimpleNamespace(K_N_per_m=K, Gamma_N_per_m3=7.5e10 * (1.0 + 0.2 * th) + 0.0 * T)


def device_model(name: str) -> GyroscopeModel:
    from dynamics.core.model import GyroscopeParameters

    if name == "zhang2022":
        return GyroscopeModel()
    return GyroscopeModel(GyroscopeParameters.from_device(name), Soi50Stiffness())


_spec = importlib.util.spec_from_file_location(
    "engine_agreement", Path(__file__).resolve().parents[2] / "scripts" / "engine_agreement.py")
engine_agreement = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(engine_agreement)
_POOL_MODEL: GyroscopeModel | None = None


def _oracle_job(point):
    return engine_agreement.oracle(_POOL_MODEL, *point)[0]


def check_agreement(name: str, n: int, seed: int) -> None:
    """The engine's region against classify_region's at `n` random points (the oracle on two forked
    processes); a disagreement must lie within 0.05 V of a boundary of the oracle's map (bisection)."""
    global _POOL_MODEL
    model = device_model(name)
    vd, va, th, T = engine_agreement.random_points(model, n, seed)
    r = classify_regions(model, vd_V=vd, va_V=va, theta_deg=th, temperature_K=T)
    _POOL_MODEL = model
    with multiprocessing.get_context("fork").Pool(2) as pool:
        oracle = pool.map(_oracle_job, list(zip(vd, va, th, T)), chunksize=8)
    far, n_dis = [], 0
    for k in np.flatnonzero(np.array(oracle) != r.region):
        n_dis += 1
        d = engine_agreement.boundary_distance_V(model, vd[k], va[k], th[k], T[k], str(r.region[k]))
        if not d <= engine_agreement.BOUNDARY_REACH_V:
            far.append((vd[k], va[k], th[k], T[k], r.region[k], oracle[k]))
    assert far == [], f"{name}: disagreements farther than 0.05 V from a region boundary: {far}"
    assert n_dis <= n // 1000, f"{name}: {n_dis} of {n} points disagree (the bound is 0.1 %, rounded down)"


@pytest.mark.slow
@pytest.mark.timeout(1800)
@pytest.mark.parametrize("name", ["zhang2022", "soi50"])
def test_agrees_with_the_continuation_on_random_points(name):
    """500 random points per device: the regions agree at >= 99.9 % of them (so at none of the 500 may
    they differ), and a disagreement would have to lie within 0.05 V of a boundary of the continuation's
    map. The oracle follows every jump in slow time with scipy, 0.1-2 s a point, so the fast suite has
    none; scripts/engine_agreement.py runs 10^4 points."""
    check_agreement(name, 500, seed=2026)


# ---------------------------------------------------------------------------------------------------
# Steady states, sweeps, scale-out, command line
# ---------------------------------------------------------------------------------------------------

def test_steady_states_are_zeros_of_the_slow_flow_with_its_stability(model):
    """Every state drive_steady_states returns is a zero of the quadrature slow flow (residual ≤ 1e-12,
    the rates are O(0.1)) and its stability equals the sign test of the slow flow's own Jacobian
    eigenvalues; at (30, 10) V, Ω = 1.02 (inside the hysteresis) there are three: stable, unstable, stable."""
    from dynamics.batch.states import drive_steady_states

    b = nondim_batch(model, vd_V=[30.0, 30.0, 40.0], va_V=[10.0, 30.0, 40.0], theta_deg=0.0)
    st = drive_steady_states(b, 1.02)
    assert st.count.tolist()[0] == 3 and st.stable[0, :3].tolist() == [True, False, True]
    sigma = 1.02**2 - 1
    for i in range(3):
        flow = SlowFlow(b.point(i))
        for j in range(int(st.count[i])):
            pq = np.array(cartesian_from_polar(st.A_d[i, j], st.theta[i, j]))
            S, J = flow.drive_derivatives(pq, sigma, order=1)
            assert np.max(np.abs(S)) < 1e-12
            assert bool(np.all(np.linalg.eigvals(J[:, :2]).real < 0)) == bool(st.stable[i, j])


def test_sweep_state_follows_the_slow_flow_sweep(model):
    """drive_response_on_sweep equals the quasi-static slow-flow sweep (dynamics.averaging.quasistatic)
    at every station to 1e-9 of x0 where both settle, and pulls in at the same station."""
    from dynamics.averaging.quasistatic import slowflow_sweep
    from dynamics.batch.states import drive_response_on_sweep

    om = np.arange(1.0, 1.06, 0.01)
    b = nondim_batch(model, vd_V=[30.0, 30.0], va_V=[10.0, 30.0], theta_deg=0.0)
    A, _ = drive_response_on_sweep(b, om, "up")
    for i in range(2):
        ref = slowflow_sweep(b.point(i), om, direction="up", sense=False)
        assert np.array_equal(np.isnan(A[i]), np.isnan(ref.A_d_m))
        ok = np.isfinite(A[i])
        assert np.max(np.abs(A[i][ok] - ref.A_d_m[ok])) < 1e-9 * 3e-5


@pytest.mark.parametrize("force_law, n", [("taylor", 200), ("exact", 100)])
def test_compiled_kernel_equals_the_numpy_reference(model, force_law, n):
    """The numba kernel and the vectorised numpy path run the same algorithm, so on random points of the
    benchmark's sampler the regions, topologies, pull-in flags and X_p are identical, and the fold
    frequencies and largest amplitudes equal to 1e-9 relative: only the order of floating-point operations
    differs (round-off, ~1e-15), while a difference in the walk moves its samples, hence the largest
    amplitude, by a fraction of a step (≥ 1e-6), and one in the jumps flips pull-in flags."""
    from dynamics.batch.engine import classify
    from dynamics.batch.ranges import voltage_range

    vr = voltage_range(model)
    rng = np.random.default_rng(11)
    lv = (np.log(vr.lo_V), np.log(vr.hi_V))
    batch = nondim_batch(model, vd_V=np.exp(rng.uniform(*lv, n)), va_V=np.exp(rng.uniform(*lv, n)),
                         theta_deg=rng.uniform(*vr.theta_deg, n), temperature_K=rng.uniform(*vr.temperature_K, n))
    fast = classify(batch, force_law=force_law, kernel="numba")
    ref = classify(batch, force_law=force_law, kernel="numpy")
    assert set(ref.region[ref.valid].tolist()) == set("ABCD")           # every region is exercised
    for name in ("region", "topology", "valid", "n_folds", "pulled_in_up", "pulled_in_down"):
        assert np.array_equal(getattr(fast, name), getattr(ref, name)), name
    for name in ("up_jump_Omega", "down_jump_Omega", "max_A_d_m", "pull_in_amplitude_m"):
        a, b = getattr(fast, name), getattr(ref, name)
        assert np.array_equal(np.isnan(a), np.isnan(b)), name
        ok = np.isfinite(b)
        assert np.max(np.abs(a[ok] - b[ok]) / np.abs(b[ok])) < 1e-9, name


def test_compiled_validity_equals_the_numpy_reference(model):
    """Validity, reason and X_p of the compiled kernel equal numpy's on points spread up to ten times the
    device's range, so that every reason occurs (X_p to 1e-14: the same bisection, round-off apart)."""
    from dynamics.averaging.validity import REGION_WINDOW
    from dynamics.batch.engine import validity

    rng = np.random.default_rng(3)
    batch = nondim_batch(model, vd_V=np.exp(rng.uniform(np.log(5.0), np.log(650.0), 600)),
                         va_V=np.exp(rng.uniform(0.0, np.log(650.0), 600)), theta_deg=rng.uniform(-2.0, 2.0, 600))
    ok0, why0, xp0 = validity(batch, REGION_WINDOW, "numpy")
    ok1, why1, xp1 = validity(batch, REGION_WINDOW, "numba")
    assert {r.split(" =")[0] for r in why0} >= {"", "drive beyond pull-in at the peak of the AC drive", "forcing F0"}
    assert np.array_equal(ok0, ok1) and np.array_equal(why0, why1)
    assert np.array_equal(np.isnan(xp0), np.isnan(xp1))
    assert np.nanmax(np.abs(xp1 - xp0) / xp0) < 1e-14


def test_kernel_must_be_known(model):
    with pytest.raises(ParameterError, match="kernel must be one of"):
        classify_regions(model, vd_V=10.0, va_V=10.0, kernel="fortran")


def test_dask_local_cluster_gives_the_local_result(model):
    """The same kernel on a distributed.LocalCluster (threads) in chunks: results identical to the local run."""
    distributed = pytest.importorskip("distributed")
    batch = nondim_batch(model, vd_V=[10.0, 40.0, 30.0, 45.0, 80.0], va_V=[10.0, 40.0, 30.0, 60.0, 80.0],
                         theta_deg=[0.0, 1.0, -1.0, 0.5, 0.0])
    from dynamics.batch.engine import classify

    local = classify(batch, chunk_points=2)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cl, \
            distributed.Client(cl) as client:
        remote = classify(batch, chunk_points=2, scheduler=client)
    for name in ("region", "topology", "valid", "reason", "pulled_in_up", "pulled_in_down"):
        assert np.array_equal(getattr(local, name), getattr(remote, name)), name
    for name in ("up_jump_Omega", "down_jump_Omega", "max_A_d_m", "pull_in_amplitude_m"):
        assert np.array_equal(getattr(local, name), getattr(remote, name), equal_nan=True), name


def test_region_map_cli_json_and_plot(tmp_path, capsys):
    import json

    from dynamics.cli import main

    assert main(["region-map", "--points", "3", "--vd-range", "10", "40", "--va-range", "10", "40", "--json",
                 "--plot", str(tmp_path / "map.png")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["device"]["name"] == "zhang2022" and out["surrogate"] == "zhang2022@1"
    assert out["vd_V"] == pytest.approx([10.0, 20.0, 40.0], rel=1e-12) and len(out["worst_region"]) == 3
    assert out["worst_region"][0][0] == "A" and out["worst_region"][2][2] == "D"
    assert (tmp_path / "map.png").stat().st_size > 0
    assert main(["region-map", "--vd-range", "40", "10"]) == 1
    assert "--vd-range must satisfy 0 < LO < HI" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize(("vd", "va"), [(30.0, 40.0), (30.0, 30.0), (30.0, 10.0)])
def test_rk4_sweeps_confirm_the_engines_region(model, vd, va):
    """RK4 up and down sweeps of the full equations (exact comb force) do what the engine's region says:
    B a jump without pull-in, C pull-in on one sweep, D on both (scripts/validate_engine.py does this for
    50 random points)."""
    from dynamics.timedomain.sweep import frequency_sweep

    r = classify_regions(model, vd_V=vd, va_V=va, theta_deg=0.0)
    m = model.with_operating_point(vd_V=vd, va_V=va, theta_deg=0.0)
    omega = np.arange(0.95, 1.15 + 1e-9, 0.0025)
    sweeps = [frequency_sweep(m, omega, direction=d, force_law="exact") for d in ("up", "down")]
    pulls = sum(s.pulled_in for s in sweeps)
    assert pulls == {"B": 0, "C": 1, "D": 2}[str(r.region[()])]
    assert [s.pulled_in for s in sweeps] == [bool(r.pulled_in_up[()]), bool(r.pulled_in_down[()])]
    if r.region[()] == "B":
        A = sweeps[0].A_d_m
        assert np.max(np.abs(np.diff(A))) > 0.2 * float(r.pull_in_amplitude_m[()])
