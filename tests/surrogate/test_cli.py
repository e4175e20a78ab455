"""The CLI, in-process: fit, list, show, eval, compare (with figures) and error exits."""

from __future__ import annotations

import json

import pytest

import surrogate
from surrogate._cli import main


def _json(capsys):
    return json.loads(capsys.readouterr().out)


def test_fit_list_show_eval_compare(quick_campaign, store_dir, tmp_path, capsys):
    store = ["--store", str(store_dir)]
    assert main(["fit", str(quick_campaign), "--name", "quick-fem", "--json", *store]) == 0
    fitted = _json(capsys)
    assert fitted["surrogate"] == "quick-fem@1"
    assert main(["fit", str(quick_campaign), "--name", "quick-fem", "--form", "polynomial", *store]) == 0
    assert capsys.readouterr().out.strip().endswith("quick-fem/v0002/surrogate.json")

    assert main(["list", "--json", *store]) == 0
    listed = {e["name"]: e for e in _json(capsys)["surrogates"]}
    assert listed["quick-fem"]["versions"] == [1, 2] and listed["zhang2022"]["builtin"]
    assert main(["list", *store]) == 0
    assert "quick-fem@2\tstandardized-polynomial" in capsys.readouterr().out

    assert main(["show", "quick-fem@1", "--json", *store]) == 0
    shown = _json(capsys)
    assert shown["document"]["provenance"]["campaign"]["campaign_id"] == "quick"
    assert shown["document"]["provenance"]["versions"]["numpy"]
    assert main(["show", "quick-fem@1", *store]) == 0
    assert "separable-polynomial" in capsys.readouterr().out

    assert main(["eval", "quick-fem@latest", "--theta", "0.5", "--temperature", "310", "--json", *store]) == 0
    answer = _json(capsys)
    expected = surrogate.load("quick-fem@2", store=store_dir).evaluate(0.5, 310.0)
    assert answer["surrogate"] == "quick-fem@2"
    assert answer["K_N_per_m"] == float(expected.K_N_per_m)
    assert answer["Gamma_N_per_m3"] == float(expected.Gamma_N_per_m3)

    plots = tmp_path / "figs"
    assert main(["compare", "quick-fem@1", "--against", "zhang2022", "--json", "--plot", str(plots), *store]) == 0
    compared = _json(capsys)
    assert compared["n_points"] == 51 * 13 and compared["against"] == "zhang2022@1"
    # The synthetic beam is not the paper's beam: K(0, 300 K) differs by 379/340.7 - 1 = 11 %.
    assert 0.05 < compared["K_max_rel_err"] < 0.5
    assert {r["coefficient"] for r in compared["coefficients"]} == {"a", "b_per_K", "c3", "c2", "c1", "c0"}
    slopes = [r for r in compared["invariants"] if r["invariant"] == "relative_T_slope_per_K"]
    # The closed form scales with E(T): slope -5e-5 /K; published eq. 16: -0.014240/235.08 = -6.06e-5 /K.
    assert [r["surrogate"] for r in slopes] == pytest.approx([-5e-5, -5e-5], rel=1e-3)
    assert slopes[0]["against"] == pytest.approx(-6.06e-5, rel=1e-3)
    assert len(compared["figures"]) == 2 and all((plots / p.split("/")[-1]).stat().st_size > 10_000
                                                 for p in compared["figures"])
    assert main(["compare", "quick-fem@1", *store]) == 0
    assert "c3" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["eval", "zhang2022", "--theta", "5", "--temperature", "300"], "theta_deg=5.0 is outside"),
    (["eval", "nope@1", "--theta", "0", "--temperature", "300"], "No surrogate named 'nope'"),
    (["eval", "a/../b", "--theta", "0", "--temperature", "300"], "Invalid surrogate name"),
    (["fit", "/nonexistent-campaign", "--name", "x"], "is not a campaign directory"),
    (["show", "zhang2022@3"], "only version 1"),
    pytest.param(["eval", "zhang2022", "--theta", "1e200", "--temperature", "300", "--extrapolate", "--json"],
                 "non-finite K_N_per_m=-inf at theta_deg=1e+200",
                 marks=pytest.mark.filterwarnings("ignore:extrapolating surrogate:UserWarning")),
])
def test_expected_failures_exit_1_with_one_line(argv, message, store_dir, capsys):
    assert main([*argv, "--store", str(store_dir)]) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_usage_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["eval", "zhang2022", "--theta", "nan", "--temperature", "300"])
    assert exc.value.code == 2
    assert "expected a finite number" in capsys.readouterr().err
