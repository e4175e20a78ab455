"""A solve compares its mesh and Poisson ratio with the calibration's recorded inputs (warns, records),
and k_s(θ) follows the section of the layout being solved, not always the paper's."""

import json
import logging

import numpy as np
import pytest

import fem
from fem._cli import main
from fem.calibration import Calibration
from fem.flexure import flexure_models
from fem.geometry import PAPER_LAYOUT, FlexureLayout

X = np.array([0.0, 10e-6, 20e-6, 30e-6])
COARSE = {"length": 16, "width": 1, "depth": 2}
DEFAULT = {"length": 40, "width": 2, "depth": 4}


def _with_inputs(cal: Calibration, **inputs) -> Calibration:
    doc = dict(cal.document, inputs={**cal.document["inputs"], **inputs})
    return Calibration(cal.series_spring_N_per_m, cal.axial_spring_N_per_m, cal.series_spring_theta_scaling,
                       document=doc)


def test_a_mesh_other_than_the_calibrations_is_warned_and_recorded(caplog):
    with caplog.at_level(logging.WARNING, logger="fem.flexure"):
        r = fem.solve_flexure_system(0.0, 300.0, mesh="coarse", displacement_m=X)
    assert r.calibration_matches_model is False
    assert r.calibration["mesh"] == DEFAULT and r.calibration["poisson_ratio"] == 0.28
    d = json.loads(json.dumps(r.to_dict()))
    assert d["calibration_matches_model"] is False and d["mesh"] == COARSE
    [record] = [rec for rec in caplog.records if rec.name == "fem.flexure" and rec.levelno == logging.WARNING]
    message = record.getMessage()
    assert "mesh {'length': 40, 'width': 2, 'depth': 4} and poisson_ratio 0.28" in message
    assert "uses mesh {'length': 16, 'width': 1, 'depth': 2} and poisson_ratio 0.28" in message


def test_a_poisson_ratio_other_than_the_calibrations_is_warned_and_recorded(caplog):
    cal = _with_inputs(fem.default_calibration(), mesh=COARSE)
    with caplog.at_level(logging.WARNING, logger="fem.flexure"):
        same = fem.solve_flexure_system(0.0, 300.0, mesh="coarse", calibration=cal, displacement_m=X)
    assert same.calibration_matches_model is True and not caplog.records
    with caplog.at_level(logging.WARNING, logger="fem.flexure"):
        other = fem.solve_flexure_system(0.0, 300.0, mesh="coarse", calibration=cal, poisson_ratio=0.22,
                                         displacement_m=X)
    assert other.calibration_matches_model is False and "poisson_ratio 0.22" in caplog.records[0].getMessage()


def test_the_default_calibration_matches_the_default_mesh(caplog):
    with caplog.at_level(logging.WARNING, logger="fem.flexure"):
        r = fem.solve_flexure_system(0.0, 300.0, displacement_m=X)
    assert r.calibration_matches_model is True and r.calibration["mesh"] == DEFAULT and not caplog.records


def test_a_calibration_without_recorded_inputs_is_unknown_not_a_match():
    cal = fem.default_calibration()
    bare = Calibration(cal.series_spring_N_per_m, cal.axial_spring_N_per_m)
    r = fem.solve_flexure_system(0.0, 300.0, mesh="coarse", calibration=bare, displacement_m=X)
    assert r.calibration_matches_model is None and r.calibration["mesh"] is None


def test_cli_stiffness_json_records_the_mismatch(capsys):
    assert main(["stiffness", "--theta", "0", "--temperature", "300", "--mesh", "coarse", "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["calibration_matches_model"] is False


def test_series_spring_follows_the_layout_section():
    cal = fem.default_calibration()
    wide = FlexureLayout(width_top_m=20e-6)
    ratio_wide = wide.section(2.0).second_moment_lateral_m4 / wide.section(0.0).second_moment_lateral_m4
    ratio_paper = PAPER_LAYOUT.section(2.0).second_moment_lateral_m4 / PAPER_LAYOUT.section(0.0).second_moment_lateral_m4
    assert ratio_wide != pytest.approx(ratio_paper, rel=1e-3)
    assert cal.series_spring_at(2.0, wide) == pytest.approx(cal.series_spring_N_per_m * ratio_wide, rel=1e-14)
    assert cal.series_spring_at(2.0) == cal.series_spring_at(2.0, PAPER_LAYOUT)
    external, _ = flexure_models(2.0, mesh="coarse", calibration=cal, layout=wide)
    assert external.support.series_spring_N_per_m == cal.series_spring_at(2.0, wide)
    r = fem.solve_flexure_system(2.0, 300.0, mesh="coarse", displacement_m=X, layout=wide)
    assert r.calibration["series_spring_at_theta_N_per_m"] == cal.series_spring_at(2.0, wide)
