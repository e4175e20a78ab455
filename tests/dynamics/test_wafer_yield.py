"""Yield of a chip population (dynamics.analysis.wafer_yield): the known answer from an independent bisection
with the continuation classifier, agreement with today's per-chip analyses, reproducibility, Dask, the map."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from dynamics.analysis.population import ChipChecks, estimate_yield
from dynamics.analysis.sensitivity import sensitivity
from dynamics.analysis.temperature import temperature_stability
from dynamics.analysis.wafer_yield import evaluate_chips, yield_estimate, yield_map
from dynamics.averaging.regions import classify_region
from dynamics.core.model import GyroscopeModel, GyroscopeParameters
from gyrobase.process import Distribution, Operating, Spec

#: (30, 16) V on the paper's device: region C below θ ≈ −0.5° and above θ ≈ 0.9°, B between (with the sweep
#: meaning of the regions, docs/theory/batch.rst): the feasible θ window lies inside [−1°, 1°], failing at both ends.
VD, VA = 30.0, 16.0
MODEL = GyroscopeModel(vd_V=VD, va_V=VA)
THETA = {"theta_deg": Distribution("uniform", -1.0, 1.0)}


def _usable(theta_deg: float) -> bool:
    return classify_region(MODEL.with_operating_point(theta_deg=theta_deg)).region in ("A", "B")


def _boundary(fails: float, passes: float) -> float:
    """The θ where the region changes between a failing and a passing angle, by bisection to 1e-4 deg."""
    while abs(passes - fails) > 1e-4:
        mid = 0.5 * (fails + passes)
        if _usable(mid):
            passes = mid
        else:
            fails = mid
    return 0.5 * (fails + passes)


@pytest.fixture(scope="module")
def feasible_window():
    """Independent answer: both ends of the usable θ window by bisection with the continuation classifier
    (classify_region, not the batched engine), to 1e-4 deg."""
    assert not _usable(-1.0) and _usable(0.0) and not _usable(1.0)
    return _boundary(-1.0, 0.0), _boundary(1.0, 0.0)


@pytest.fixture(scope="module")
def feasible_fraction(feasible_window):
    """The yield of θ ~ U(−1°, 1°): the window's length over 2°."""
    lo, hi = feasible_window
    return (hi - lo) / 2.0


@pytest.mark.slow
def test_known_answer_theta_window(feasible_fraction, feasible_window):
    res = yield_estimate(MODEL, THETA, Operating(), Spec(), vd_V=VD, va_V=VA, n_samples=256, seed=0)
    stats = res.stats
    assert stats.ci_low <= feasible_fraction <= stats.ci_high
    # Sobol' points in one dimension: the count is within about 2 chips of n·p (much tighter than Wilson)
    assert abs(stats.yield_fraction - feasible_fraction) <= 3.0 / 256
    assert stats.failures == {"region": 256 - stats.n_pass}
    assert stats.ranking[0]["parameter"] == "theta_deg" and stats.ranking[0]["eta2"] > 0.5
    lo, hi = feasible_window   # the worst chips lie outside the window (1e-3 deg: the bisection's and the engine's
    assert all(not lo + 1e-3 < w["parameters"]["theta_deg"] < hi - 1e-3 and w["misses"] == ["region"]  # boundary)
               for w in stats.worst)


@pytest.mark.slow
def test_known_answer_coverage_over_100_seeds(feasible_fraction):
    """The 95 % interval covers the bisection's answer for at least 90 of 100 seeds (64 chips each).

    The engine is fastest on large batches, so the 6400 chips of all seeds are evaluated in one batch: a first
    pass of estimate_yield records each seed's chips, the engine classifies them all at once, and a second pass
    (same seeds, so the same chips bit for bit) reads each chip's result back."""
    seen: list[np.ndarray] = []

    def record(values, n):
        seen.append(values["theta_deg"])
        return ChipChecks({"region": np.zeros(n)})
    for seed in range(100):
        estimate_yield(record, THETA, seed=seed, n_samples=64)
    theta = np.concatenate(seen)
    check = evaluate_chips(MODEL, {"theta_deg": theta}, vd_V=[VD], va_V=[VA], temperatures_K=[300.0],
                           reference_K=300.0, rates_rad_per_s=np.linspace(0.0, 50.0, 11), spec=Spec())[0]
    region_violation = dict(zip(theta.tolist(), check.violation["region"].tolist()))

    def lookup(values, n):
        return ChipChecks({"region": np.array([region_violation[t] for t in values["theta_deg"].tolist()])})
    covered = 0
    for seed in range(100):
        s = estimate_yield(lookup, THETA, seed=seed, n_samples=64)
        covered += s.ci_low <= feasible_fraction <= s.ci_high
    assert covered >= 90


def test_same_seed_is_bit_for_bit_and_json_has_the_keys():
    a = yield_estimate(MODEL, THETA, Operating(), Spec(), vd_V=VD, va_V=VA, n_samples=32, seed=5).to_dict()
    b = yield_estimate(MODEL, THETA, Operating(), Spec(), vd_V=VD, va_V=VA, n_samples=32, seed=5).to_dict()
    a.pop("elapsed_s"), b.pop("elapsed_s")
    assert json.dumps(a) == json.dumps(b)
    for key in ("yield", "ci_low", "ci_high", "confidence", "n_samples", "n_pass", "failures", "worst", "ranking"):
        assert key in a


@pytest.mark.slow
@pytest.mark.parametrize("split_Hz", [None, 20.0])
def test_matched_and_split_chips_equal_the_per_chip_analyses(split_Hz):
    """S, δ_NL and the output change of each chip equal sensitivity() and temperature_stability() to 1e-9
    (the same steady states, both Newton-converged to 1e-12)."""
    prm = dataclasses.replace(GyroscopeParameters(), sense_frequency_split_Hz=split_Hz)
    model = GyroscopeModel(prm, vd_V=30.0, va_V=10.0)
    theta = np.array([-1.0, 0.0, 0.7])
    temps = [240.0, 300.0, 360.0]
    spec = Spec(min_sensitivity_m_per_rad_s=1e-12, max_nonlinearity=10.0, max_output_change=10.0)
    ch = evaluate_chips(model, {"theta_deg": theta}, vd_V=[30.0], va_V=[10.0], temperatures_K=temps, reference_K=300.0,
                        rates_rad_per_s=np.linspace(0.0, 50.0, 11), spec=spec)[0]
    for i, th in enumerate(theta):
        chip = model.with_operating_point(theta_deg=float(th))
        ts = temperature_stability(chip, temps)
        assert ch.detail["min_S_m_per_rad_s"][i] == pytest.approx(np.min(ts.S_m_per_rad_s), rel=1e-9)
        assert ch.detail["max_nonlinearity"][i] == pytest.approx(np.max(ts.nonlinearity), rel=1e-9)
        assert ch.detail["max_abs_output_change"][i] == pytest.approx(np.max(np.abs(ts.output_change)), rel=1e-9)
    one = evaluate_chips(model, {"theta_deg": theta[1:2]}, vd_V=[30.0], va_V=[10.0], temperatures_K=[300.0],
                         reference_K=300.0, rates_rad_per_s=np.linspace(0.0, 50.0, 11), spec=spec)[0]
    assert one.detail["min_S_m_per_rad_s"][0] == pytest.approx(sensitivity(model).S_m_per_rad_s, rel=1e-9)


def test_specs_fail_where_they_should():
    ok = yield_estimate(MODEL, {}, Operating(), Spec(), vd_V=30.0, va_V=10.0, n_samples=8).stats
    assert ok.yield_fraction == 1.0 and ok.n_samples == 8
    strict = Spec(min_sensitivity_m_per_rad_s=1.0)                   # 1 m/(rad/s): no chip
    s = yield_estimate(MODEL, {}, Operating(), strict, vd_V=30.0, va_V=10.0, n_samples=8).stats
    assert s.yield_fraction == 0.0 and s.failures["sensitivity"] == 8
    split = Spec(max_frequency_split_Hz=5.0)
    chips = {"theta_mismatch_deg": Distribution("uniform", -0.5, 0.5)}
    r = yield_estimate(MODEL.with_operating_point(vd_V=30.0, va_V=10.0), chips, Operating(), split, vd_V=30.0,
                       va_V=10.0, n_samples=64).stats
    assert 0 < r.failures["frequency_split"] < 64 and r.ranking[0]["parameter"] == "theta_mismatch_deg"


@pytest.mark.slow
def test_local_and_dask_are_identical():
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        remote = yield_estimate(MODEL, THETA, Operating(), Spec(), vd_V=VD, va_V=VA, n_samples=48, seed=2,
                                scheduler=cluster.scheduler_address, chunk_chips=16).stats
    local = yield_estimate(MODEL, THETA, Operating(), Spec(), vd_V=VD, va_V=VA, n_samples=48, seed=2,
                           chunk_chips=16).stats
    assert remote.to_dict() == local.to_dict()


def test_yield_map_reproduces_the_single_point_and_ranks_best_points():
    vd, va = np.array([30.0, 32.0]), np.array([10.0, 15.0])
    ymap = yield_map(MODEL, THETA, Operating(), Spec(), vd_V=vd, va_V=va, n_samples=32, seed=1)
    single = yield_estimate(MODEL, THETA, Operating(), Spec(), vd_V=30.0, va_V=15.0, n_samples=32, seed=1).stats
    assert ymap.yield_fraction[0, 1] == single.yield_fraction
    assert ymap.best[0]["yield"] == ymap.yield_fraction.max()
    rows = ymap.csv_rows()
    assert rows[0][:3] == ["vd_V", "va_V", "yield"] and len(rows) == 5
    json.dumps(ymap.to_dict())


WAFER = """schema = "gyrobeam/device"
schema_version = 1
name = "wafer"
extends = "zhang2022"
[process.spread]
theta_deg = { distribution = "uniform", low = -1.0, high = 1.0 }
[spec]
max_nonlinearity = 0.05
"""


@pytest.mark.slow
def test_cli_yield_json_map_csv_and_plot(tmp_path, capsys):
    from dynamics.cli import main

    device = tmp_path / "wafer.toml"
    device.write_text(WAFER)
    assert main(["yield", "--device", str(device), "--vd", "30", "--va", "15", "--samples", "16", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["n_samples"] == 16 and set(data["failures"]) == {"region", "nonlinearity"}
    assert data["spec"]["max_nonlinearity"] == 0.05 and data["device"]["name"] == "wafer"
    png, table = tmp_path / "map.png", tmp_path / "map.csv"
    assert main(["yield", "--device", str(device), "--vd-range", "25", "35", "--va-range", "10", "15", "--points", "2",
                 "--samples", "8", "--plot", str(png), "--csv", str(table), "--json"]) == 0
    ymap = json.loads(capsys.readouterr().out)
    assert np.shape(ymap["yield"]) == (2, 2) and png.stat().st_size > 10_000
    assert len(table.read_text().splitlines()) == 5


@pytest.mark.parametrize(("argv", "says"), [
    (["--vd", "30", "--va", "10", "--samples", "8", "--target-half-width", "0.1"], "not both"),
    (["--vd", "30", "--va", "10", "--target-half-width", "0.7"], "target_half_width"),
    (["--vd-range", "10", "20", "--samples", "8"], "--va-range"),
    (["--vd", "30"], "--va"),
    (["--vd", "30", "--va", "10", "--allowed-regions", "AE"], "--allowed-regions"),
])
def test_cli_yield_refuses_bad_input_in_one_line(argv, says, capsys):
    from dynamics.cli import main

    code = main(["yield", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and says in err[0], err


def test_voltage_margin_is_the_eight_neighbours_and_judged_only_where_the_region_passes():
    """The margin spec, evaluated axis neighbours first and diagonals only for the chips still passing, equals
    the plain definition: a chip in an allowed region at (V_D, V_A) misses it iff one of its eight neighbours at
    distance m is outside the allowed regions (the engine's regions at those eight voltages, all at once); a
    chip already outside the allowed regions is not judged (0). Near the B/C boundary at (28, 16.4) V, with
    m = 0.5 V, all three outcomes occur among nine chips (not judged, missed, kept)."""
    from dynamics.batch.engine import classify_regions

    theta = np.linspace(-1.0, 1.0, 9)
    m, vd, va = 0.5, 28.0, 16.4
    spec = Spec(min_voltage_margin_V=m)
    ch = evaluate_chips(MODEL, {"theta_deg": theta}, vd_V=[vd], va_V=[va], temperatures_K=[300.0], reference_K=300.0,
                        rates_rad_per_s=np.linspace(0.0, 50.0, 11), spec=spec)[0]
    d = m / np.sqrt(2.0)
    nvd = vd + np.array([m, -m, 0, 0, d, d, -d, -d])
    nva = va + np.array([0, 0, m, -m, d, -d, d, -d])
    here = classify_regions(MODEL, vd_V=vd, va_V=va, theta_deg=theta).region
    around = classify_regions(MODEL, vd_V=nvd[None, :], va_V=nva[None, :], theta_deg=theta[:, None]).region
    expected = np.where(np.isin(here, ["A", "B"]) & ~np.isin(around, ["A", "B"]).all(axis=1), 1.0, 0.0)
    assert ch.violation["voltage_margin"].tolist() == expected.tolist()
    assert not np.isin(here, ["A", "B"]).all() and 0 < expected.sum() < np.isin(here, ["A", "B"]).sum()


def test_adaptive_up_sweep_ends_on_the_even_sweeps_state_where_no_fold_lies_below():
    """Where the region's trace has no fold below Ω, the up-sweep in adaptive Ω steps ends on the same drive
    state as the even 50-station sweep (both Newton-converged to 1e-14: equal to 1e-12); with Ω above the folds
    the point is not fold-free and takes the even sweep."""
    from dynamics.analysis import wafer_yield as wy
    from dynamics.batch.engine import classify
    from dynamics.batch.params import nondim_batch

    model = GyroscopeModel(vd_V=30.0, va_V=10.0)
    batch = nondim_batch(model, theta_deg=np.array([-1.0, 0.0, 0.7])[:, None], temperature_K=[240.0, 300.0, 360.0])
    reg = classify(batch)
    ref = nondim_batch(model, theta_deg=np.array([-1.0, 0.0, 0.7])[:, None], temperature_K=300.0)
    Omega = (ref.omega_x_rad_per_s / batch.omega_x_rad_per_s).ravel()
    assert wy._fold_free_below(reg, Omega).all()
    assert not wy._fold_free_below(reg, np.full(Omega.size, 1.1)).any()      # past the folds (1.01 to 1.06)
    cols = batch.flat().fields
    a_lim = reg.pull_in_amplitude_m.ravel() / cols["x0_m"]
    even = wy._drive_on_up_sweep(dict(cols), Omega, a_lim, "taylor")
    adaptive = wy._drive_on_adaptive_sweep(dict(cols), Omega, a_lim, "taylor")
    assert np.all(np.isfinite(adaptive)) and np.allclose(adaptive, even, rtol=1e-12, atol=0)
