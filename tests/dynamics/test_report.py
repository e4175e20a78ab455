"""The report: claims table structure, figure files, honest 'not evaluated' entries, surrogate comparison."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest

import surrogate
from dynamics import report
from dynamics.claims import CLAIMS, evaluate_claims
from dynamics.errors import ParameterError
from dynamics._cli import main


def test_claim_list_is_the_27_claims_and_nothing_is_evaluated_without_values():
    assert [n for n, _ in CLAIMS] == list(range(1, 28))
    res = evaluate_claims({})
    assert len(res) == 27 and all(r.agrees is None and r.note for r in res)
    assert sum(r.note.startswith("not computed") for r in res) == 26      # claim 2 needs FEM data only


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


def test_a_failing_layer_is_reported_not_faked(tmp_path, monkeypatch):
    def broken(study):
        raise ImportError("dynamics.transition is not ready")

    comps = [(label, broken if label == "Fig. 19" else fn, keys) for label, fn, keys in report.COMPUTATIONS]
    monkeypatch.setattr(report, "COMPUTATIONS", comps)
    res = report.build_report(tmp_path, only=["fig19"])
    assert res["figures"]["fig19"]["status"] == "failed"          # its data is missing
    claim21 = next(c for c in json.loads((tmp_path / "claims.json").read_text())["claims"] if c["number"] == 21)
    assert claim21["agrees"] is None and "not ready" in claim21["note"]
    assert not (tmp_path / "fig19_sensitivity_fit.png").exists()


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


def test_comparison_table_moves_the_natural_frequency_by_sqrt_of_stiffness(tmp_path):
    table = report.compare_surrogates(["zhang2022", _StiffenedSurrogate(1.1)])
    a, b = table["zhang2022@1"], table["stiffened1.1@1"]
    assert b["f_x_Hz(θ=0)"] / a["f_x_Hz(θ=0)"] == pytest.approx(np.sqrt(1.1), rel=1e-12)
    assert b["regions θ=0 (10,10),(30,10),(30,30),(40,40)"][0] == "A"
    # stiffer support → smaller E = NηV²/(2Kx0) → smaller drive and sense: S must drop
    assert b["S_nm_per_rad_s(Table 1)"] < a["S_nm_per_rad_s(Table 1)"]
    paths = report._write_comparison(table, tmp_path)
    md = (tmp_path / "comparison.md").read_text()
    assert "| +4.88 %" in md and "pp" in md and paths["comparison_json"].endswith("comparison.json")


def test_unknown_figure_id_is_refused(tmp_path):
    with pytest.raises(ParameterError, match="unknown figure"):
        report.build_report(tmp_path, only=["fig99"])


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
    # Figs. 11b/14 agree under the default forcing reading (equations.md §(c)7); claim 24 misses at
    # 240 K under it and the note gives the forcing dependence with the literal-N value.
    assert all(verdicts[n] == "agrees" for n in (11, 13, 19, 20, 21, 22, 23, 25))
    by_n = {c["number"]: c for c in doc["claims"]}
    assert verdicts[24] == "DISAGREES" and "forcing scale" in by_n[24]["note"]
    # equations.md §(c)6-7: −20.0 % / +9.2 % with the literal N, −17.5 % / +10.9 % with 2N
    assert "1: -20.0 % / +9.2 %" in by_n[24]["note"] and "2: -17.5 % / +10.9 %" in by_n[24]["note"]
    assert all(c["note"] for c in doc["claims"] if c["verdict"] == "DISAGREES")


def _claim24(c240, c360, factor=2.0, slope=-6.06e-5, by_factor=None, half=None):
    v = {"change_240K": c240, "change_360K": c360, "force_factor": factor, "K_T_slope_per_K": slope}
    if by_factor is not None:
        v["change_by_force_factor"] = by_factor
    if half is not None:
        v["change_xi_half_over_Q"] = half
    return {r.number: r for r in evaluate_claims(v)}[24]


def test_claim24_note_names_the_cause_it_was_given():
    """3 pp band on both temperatures; the note blames the stiffness slope only when the surrogate's
    slope differs from the published fit, and the forcing only when the forcing table is given."""
    ok = _claim24(-0.200, 0.092, factor=1.0)
    assert ok.agrees and "within 3 pp" in ok.note
    band = {"1": [-0.200, 0.092], "1.7": [-0.181, 0.106], "2": [-0.175, 0.109], "2.9": [-0.162, 0.117]}
    bad = _claim24(-0.175, 0.109, by_factor=band, half=[-0.218, 0.213])
    assert bad.agrees is False and "at 240 K;" in bad.note and "forcing scale" in bad.note
    assert "every factor in 1.7–2.9" in bad.note and "literal N" in bad.note
    assert "does not rescue it" in bad.note and "stiffness change" not in bad.note
    fem = _claim24(-0.16, 0.092, factor=1.0, slope=-5e-5)
    assert fem.agrees is False and "stiffness change" in fem.note and "forcing" not in fem.note
    assert _claim24(-0.215, 0.16).note.startswith("outside the 3 pp band at 360 K")
