"""The report: claims table structure, figure files, honest 'not evaluated' entries, surrogate comparison."""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from dataclasses import dataclass

import numpy as np
import pytest

import surrogate
from dynamics.cli import main
from dynamics.errors import ParameterError
from dynamics.report import build, computations, writers
from dynamics.report.comparison import compare_conclusions
from dynamics.report.provenance import source_commit
from dynamics.report.claims import _EVALUATORS, CLAIMS, evaluate_claims
from dynamics.report.cases import FIG11_REGION_CASES
from dynamics.report.values import (RECORDS, AmplitudeDifference, BeamGeometry, FeasibilityCheck, Fig18Peaks,
                                    Fig19Case, Fig19Fit, PerformanceGrid, RayThresholds, RegionChecks, StaticChecks,
                                    StiffnessChecks, StudyValues, Table2Peaks, TemperatureChecks, TimeDomainCheck,
                                    VEThetaGrid)


def test_claim_list_is_the_27_claims_and_nothing_is_evaluated_without_values():
    assert [n for n, _ in CLAIMS] == list(range(1, 28)) == sorted(_EVALUATORS)
    res = evaluate_claims(StudyValues(), {"stiffness": "restricted by --only"})
    assert len(res) == 27 and all(r.agrees is None and r.note.startswith("not computed") for r in res)
    assert sum("restricted by --only" in r.note for r in res) == 7       # claims 1-4, 24, 26, 27


def test_claims_read_only_study_records_and_every_record_has_one_computation():
    """The typed study: each claim names StudyValues attributes (a renamed record would fail here and
    in the evaluation, not turn the claim into "not evaluated"), each record is filled by exactly one
    computation (the design-window record by its figure), and values.json is the union of the records'
    fields, each key from one record."""
    fields = {f.name for f in dataclasses.fields(StudyValues)}
    assert {n for names, _ in _EVALUATORS.values() for n in names} <= fields
    filled = [record for _, record, _ in computations.COMPUTATIONS]
    assert sorted(filled) == sorted(set(filled)) and set(filled) | {"design_window"} == set(RECORDS)
    hints = typing.get_type_hints(StudyValues)
    records = [t for name in RECORDS if name != "design_window" for t in typing.get_args(hints[name])
               if t is not type(None)]
    keys = [f.name for rec in records for f in dataclasses.fields(rec)]
    assert len(records) == len(RECORDS) - 1 and len(keys) == len(set(keys))


def test_every_evaluator_takes_the_records_it_names_with_their_types():
    """Each evaluator's parameters are annotated with the types of the StudyValues records it is handed
    (so mypy checks every field it reads against the record's definition)."""
    hints = typing.get_type_hints(StudyValues)
    for number, (names, fn) in _EVALUATORS.items():
        params = [t for k, t in typing.get_type_hints(fn).items() if k != "return"]
        wanted = [next(t for t in typing.get_args(hints[n]) or (hints[n],) if t is not type(None)) for n in names]
        assert params == wanted, (number, params, wanted)


def _complete_values() -> StudyValues:
    """A hand-made study in which every record is present (numbers chosen to make each trend hold)."""
    thetas = ("-2", "-1", "0", "1", "2")
    return StudyValues(
        force_factor=2.0,
        stiffness=StiffnessChecks(F_re_20um_N=7.5151e-3, K_cubic_resid=1e-5, Gamma_linear_resid=1e-5,
                                  K_T_effect=0.005, K_T_slope_per_K=-5e-5, surrogate_grid=None,
                                  geometry_um=BeamGeometry(800.0, 1660.0, 15.0), table1_mismatch={}),
        static=StaticChecks(taylor_max_error={k: 0.01 for k in thetas}, barrier_vs_theta=[1, 2, 3, 4, 5],
                            barrier_vs_vd=[4, 3, 2, 1], Xp_vs_vd=[0.9, 0.8, 0.7, 0.6],
                            Xp_vs_theta=[0.9, 0.8, 0.7, 0.6, 0.5], Xp_vs_theta_frozen=[0.5, 0.6, 0.7, 0.8, 0.9],
                            f_n_vs_theta_Hz=[5, 4, 3, 2, 1]),
        time_domain=TimeDomainCheck(AmplitudeDifference(A_d_rel=1e-3, A_s_rel=1e-3)),
        regions=RegionChecks(force_factor=2.0, fig11_regions=dict(zip(FIG11_REGION_CASES, "AABCDAA")),
                             fig11c_peak_A=0.9,
                             fig14_regions={"10,10": "A", "30,10": "B", "30,30": "C", "40,40": "D"},
                             feasibility_check=FeasibilityCheck(True, True, ["(30,30) C: pull-in"],
                                                                ["(10,10) A: no pull-in"])),
        thresholds=RayThresholds({k: 20.0 - abs(float(k)) for k in thetas}, {k: 9.0 - abs(float(k)) for k in thetas}),
        table2=Table2Peaks({"0": [1.0] * 5, "2": [2.0] * 5}, {"0": 0.01, "2": 0.01},
                           {"8,8": 1.0, "10,10": 2.0, "5,20": 2.0, "20,5": 2.0, "15,15": 3.0}),
        fig18=Fig18Peaks([1, 2, 3], [1.0, 1.01, 1.02], [5, 4, 3, 4, 4.5], [1, 2, 3, 4, 5]),
        fig19=Fig19Fit({k: Fig19Case(S=1e-9, dnl=0.01, A_s0_m=0.0, increasing=True) for k in ("-1", "1")}, results=[]),
        temperature=TemperatureChecks(temperature_table1={}, change_240K=-0.2, change_360K=0.1, kappa_table1=0.9,
                                      peak_frequency_variation=0.005, change_by_force_factor={"1": [-0.2, 0.1]},
                                      change_xi_half_over_Q=[-0.2, 0.1]),
        grid=PerformanceGrid(VEThetaGrid(
            VE=[10.0, 15.0, 20.0], theta=[-2.0, -1.0, 0.0, 1.0, 2.0], T=[240.0, 300.0, 360.0],
            S=[[3, 2, 1, 2, 3.5], [4, 3, 2, 3, 4.5], [5, 4, 3, 4, 5.5]],
            dnl=[[3, 2, 1, 2, 3.5], [4, 3, 2, 3, 4.5], [5, 4, 3, 4, 5.5]],
            kappa=[[0.5, 0.8, 1.0, 0.9, 0.7], [1.0, 1.5, 2.0, 1.8, 1.6], [0.7, 1.0, 1.5, 1.3, 1.1]],
            S_T_change={})))


def test_a_complete_study_gets_a_verdict_on_every_claim_and_a_missing_field_is_an_error():
    """With every record present, each claim is judged (agrees or disagrees) except claims 2 and 17,
    which the dynamics does not judge by design. A record lacking a field the claims read makes the
    evaluation raise, never a claim that turns "not evaluated"."""
    res = evaluate_claims(_complete_values())
    assert [r.number for r in res if r.agrees is None] == [2, 17]
    assert all(r.agrees for r in res if r.number not in (2, 17)), [r for r in res if r.agrees is False]
    values = _complete_values()
    regions = {f.name: getattr(values.regions, f.name) for f in dataclasses.fields(RegionChecks)}
    del regions["feasibility_check"]
    values.regions = typing.cast(RegionChecks, types.SimpleNamespace(**regions))
    with pytest.raises(AttributeError, match="feasibility_check"):
        evaluate_claims(values)


def test_only_fig19_writes_its_figure_and_claims_files(tmp_path, capsys):
    code = main(["report", "--out", str(tmp_path), "--only", "fig19", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert (tmp_path / "fig19_sensitivity_fit.png").stat().st_size > 10_000
    doc = json.loads((tmp_path / "claims.json").read_text())
    assert doc["schema"] == "gyrobeam/claims" and len(doc["claims"]) == 27
    by_n = {c["number"]: c for c in doc["claims"]}
    assert by_n[21]["verdict"] == "agrees" and "nm/(rad/s)" in by_n[21]["computed"]
    assert by_n[24]["verdict"] == "not evaluated" and "restricted by --only" in by_n[24]["note"]
    assert out["figures"]["fig19"]["status"] == "ok"
    md = (tmp_path / "claims.md").read_text()
    assert md.count("\n| ") == 28            # header row + 27 claims


def test_a_failing_computation_is_reported_not_faked(tmp_path, monkeypatch, capsys):
    """A computation that raises is recorded as failed with its reason; the claims it feeds are "not
    evaluated" with that reason, its figure fails, and the command exits 1 with one line."""
    def broken(study):
        raise FloatingPointError("sense pair diverged")

    comps = [(label, record, broken if label == "Fig. 19" else fn) for label, record, fn in computations.COMPUTATIONS]
    monkeypatch.setattr(computations, "COMPUTATIONS", comps)
    res = build.build_report(tmp_path, only=["fig19"])
    assert res["figures"]["fig19"]["status"] == "failed"          # its data is missing
    claim21 = next(c for c in json.loads((tmp_path / "claims.json").read_text())["claims"] if c["number"] == 21)
    assert claim21["agrees"] is None and "FloatingPointError: sense pair diverged" in claim21["note"]
    assert not (tmp_path / "fig19_sensitivity_fit.png").exists()
    code = main(["report", "--out", str(tmp_path / "cli"), "--only", "fig19"])
    err = capsys.readouterr().err
    lines = err.splitlines()   # the failure is logged as a warning as it happens, then the one error line
    assert code == 1 and lines[-1].startswith("python -m dynamics: error: figure(s) fig19 failed")
    assert sum(": error: " in line for line in lines) == 1 and any("Fig. 19 failed: sense pair diverged" in x for x in lines)


@dataclass(frozen=True)
class _Values:
    K_N_per_m: np.ndarray
    Gamma_N_per_m3: np.ndarray


class _StiffenedSurrogate:
    """zhang2022 with K scaled by a constant: f_x must scale by its square root."""

    def __init__(self, factor: float) -> None:
        self.base, self.factor = surrogate.load("zhang2022"), factor
        self.ref, self.domain, self.provenance = f"stiffened{factor:g}@1", self.base.domain, {}

    def evaluate(self, theta_deg, temperature_K, *, extrapolate=False):
        v = self.base.evaluate(theta_deg, temperature_K, extrapolate=extrapolate)
        return _Values(np.asarray(v.K_N_per_m) * self.factor, np.asarray(v.Gamma_N_per_m3))


@pytest.mark.slow
def test_comparison_table_moves_the_natural_frequency_by_sqrt_of_stiffness(tmp_path):
    table = compare_conclusions(["zhang2022", _StiffenedSurrogate(1.1)])
    a, b = table["zhang2022@1"], table["stiffened1.1@1"]
    assert b["f_x_Hz(θ=0)"] / a["f_x_Hz(θ=0)"] == pytest.approx(np.sqrt(1.1), rel=1e-12)
    assert b["regions θ=0 (10,10),(30,10),(30,30),(40,40)"][0] == "A"
    # stiffer support → smaller E = NηV²/(2Kx0) → smaller drive and sense: S must drop
    assert b["S_nm_per_rad_s(Table 1)"] < a["S_nm_per_rad_s(Table 1)"]
    paths = writers.write_comparison(table, tmp_path)
    md = (tmp_path / "comparison.md").read_text()
    assert "| +4.88 %" in md and "pp" in md and paths["comparison_json"].endswith("comparison.json")


def test_comparison_markdown_gives_relative_changes_points_for_percentages_and_same_for_text(tmp_path):
    """comparison.md: Δ columns are relative changes for plain numbers, percentage points for quantities
    already in %, and same/differs for text (a cheap check of the table the slow test above fills)."""
    table = {"a@1": {"f_x_Hz": 3000.0, "change_%_240K": -17.5, "regions": "ABCD", "surrogate": "a@1"},
             "b@1": {"f_x_Hz": 3146.4, "change_%_240K": -16.0, "regions": "ABCC", "surrogate": "b@1"}}
    paths = writers.write_comparison(table, tmp_path)
    rows = {line.split(" | ")[0].lstrip("| "): line for line in (tmp_path / "comparison.md").read_text().splitlines()}
    assert rows["f_x_Hz"].endswith("| +4.88 % |") and rows["change_%_240K"].endswith("| +1.50 pp |")
    assert rows["regions"].endswith("| differs |")
    doc = json.loads((tmp_path / "comparison.json").read_text())
    assert doc["surrogates"] == ["a@1", "b@1"] and paths["comparison_json"].endswith("comparison.json")


def test_unknown_figure_id_is_refused(tmp_path):
    with pytest.raises(ParameterError, match="unknown figure"):
        build.build_report(tmp_path, only=["fig99"])


#: The claims summary README.md states for the report (the fast subset reaches the same verdicts).
README_SUMMARY = {"agrees": 23, "DISAGREES": 2, "not evaluated": 2}


@pytest.mark.slow
@pytest.mark.timeout(1800)  # the full report: about 70 s alone on the 2-core machine, more under the suite's load
def test_full_report_has_the_claims_summary_the_readme_states(tmp_path):
    """README: "of the 27 checkable claims, 23 agree, 2 are not evaluated ..., and 2 disagree" (claims
    12 and 24 disagree; 2 and 17 are not evaluated by the dynamics)."""
    res = build.build_report(tmp_path)
    assert res["summary"] == README_SUMMARY
    verdicts = {c["number"]: c["verdict"] for c in json.loads((tmp_path / "claims.json").read_text())["claims"]}
    assert [n for n, v in verdicts.items() if v == "DISAGREES"] == [12, 24]
    assert [n for n, v in verdicts.items() if v == "not evaluated"] == [2, 17]
    assert all(s["status"] == "ok" for s in res["figures"].values())


@pytest.mark.slow
def test_fast_report_produces_every_fast_figure_and_the_claims(tmp_path, capsys):
    code = main(["report", "--out", str(tmp_path), "--fast"])
    assert code == 0
    figs = json.loads((tmp_path / "figures.json").read_text())["figures"]
    for fid, s in figs.items():
        if fid in ("fig12", "fig15"):
            assert s["status"] == "skipped"
        else:
            assert s["status"] == "ok", (fid, s)
            for name in s["paths"]:
                assert (tmp_path / name).stat().st_size > 10_000
    names = {p.name for p in tmp_path.glob("fig*.png")}
    for n in (6, 7, 8, 9, 10, 11, 13, 14, 16, 17, 18, 19, 20, 21, 22, 23, 24):
        assert any(name.startswith(f"fig{n:02d}_") for name in names), n
    doc = json.loads((tmp_path / "claims.json").read_text())
    verdicts = {c["number"]: c["verdict"] for c in doc["claims"]}
    assert doc["force_factor"] == 2.0
    assert doc["summary"] == README_SUMMARY
    # Figs. 11b/14 agree under the default forcing reading (docs/theory/readings.rst, 'Forcing scale'); claim 24 misses at
    # 240 K under it and the note gives the forcing dependence with the literal-N value.
    assert all(verdicts[n] == "agrees" for n in (11, 13, 19, 20, 21, 22, 23, 25))
    by_n = {c["number"]: c for c in doc["claims"]}
    assert verdicts[24] == "DISAGREES" and "forcing scale" in by_n[24]["note"]
    # docs/theory/readings.rst, 'Damping: ξ = 1/Q' and 'Forcing scale': −20.0 % / +9.2 % with the literal N, −17.5 % / +10.9 % with 2N
    assert "1: -20.0 % / +9.2 %" in by_n[24]["note"] and "2: -17.5 % / +10.9 %" in by_n[24]["note"]
    assert all(c["note"] for c in doc["claims"] if c["verdict"] == "DISAGREES")


def _claim24(c240, c360, factor=2.0, slope=-6.06e-5, by_factor=None, half=None):
    stiffness = StiffnessChecks(F_re_20um_N=7.5e-3, K_cubic_resid=0.0, Gamma_linear_resid=0.0, K_T_effect=0.0,
                                K_T_slope_per_K=slope, surrogate_grid=None,
                                geometry_um=BeamGeometry(800.0, 1660.0, 15.0), table1_mismatch={})
    temperature = TemperatureChecks(temperature_table1={}, change_240K=c240, change_360K=c360, kappa_table1=None,
                                    peak_frequency_variation=None, change_by_force_factor=by_factor or {},
                                    change_xi_half_over_Q=half or [])
    v = StudyValues(force_factor=factor, stiffness=stiffness, temperature=temperature)
    return {r.number: r for r in evaluate_claims(v)}[24]


def test_claim24_note_names_the_cause_it_was_given():
    """3 pp band on both temperatures; the note blames the stiffness slope only when the surrogate's
    slope differs from the published fit, and the forcing only when the forcing table is given."""
    ok = _claim24(-0.200, 0.092, factor=1.0)
    assert ok.agrees and "within 3 pp" in ok.note
    band = {"1": [-0.200, 0.092], "1.5": [-0.184, 0.103], "1.7": [-0.181, 0.106], "2": [-0.175, 0.109],
            "2.05": [-0.174, 0.110], "2.9": [-0.162, 0.117]}
    bad = _claim24(-0.175, 0.109, by_factor=band, half=[-0.218, 0.213])
    assert bad.agrees is False and "at 240 K;" in bad.note and "forcing scale" in bad.note
    assert "every factor in 1.5–2.05" in bad.note and "literal N" in bad.note
    assert "does not rescue it" in bad.note and "stiffness change" not in bad.note
    fem = _claim24(-0.16, 0.092, factor=1.0, slope=-5e-5)
    assert fem.agrees is False and "stiffness change" in fem.note and "forcing" not in fem.note
    assert _claim24(-0.215, 0.16).note.startswith("outside the 3 pp band at 360 K")


def test_provenance_is_the_commit_of_the_package_source_not_of_the_working_directory(tmp_path, monkeypatch):
    """source_commit asks git about the directory of the dynamics package: from a foreign working
    directory it still names the checkout's commit (when the tests run from one), and a copy of the
    package outside any checkout says so instead of guessing."""
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    import dynamics

    monkeypatch.chdir(tmp_path)
    pkg = Path(dynamics.__file__).parent
    tracked = subprocess.run(["git", "-C", str(pkg), "ls-files", "--error-unmatch", "__init__.py"],
                             capture_output=True).returncode == 0
    commit, note = source_commit()
    if tracked:
        head = subprocess.run(["git", "-C", str(pkg), "rev-parse", "HEAD"], capture_output=True, text=True).stdout
        assert commit is not None and commit.split("-")[0] == head.strip() and note == ""
    copy = tmp_path / "copy"
    shutil.copytree(pkg, copy / "dynamics", ignore=shutil.ignore_patterns("__pycache__"))
    code = ("import sys; sys.path.insert(0, sys.argv[1]); from dynamics.report.provenance import source_commit; "
            "c, n = source_commit(); print(c, '|', n)")
    out = subprocess.run([sys.executable, "-c", code, str(copy)], capture_output=True, text=True, check=True).stdout
    assert out.startswith("None |") and "not a tracked part of a git checkout" in out and str(copy) in out
