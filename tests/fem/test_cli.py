"""`python -m fem stiffness` in-process: text, --json fields, --vtu output."""

import json

import meshio
import numpy as np
import pytest

from fem._cli import main


def test_stiffness_json(capsys):
    assert main(["stiffness", "--theta", "-1", "--temperature", "250", "--mesh", "coarse", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("theta_deg", "temperature_K", "K_N_per_m", "Gamma_N_per_m3", "displacement_m", "force_N"):
        assert key in out
    assert out["theta_deg"] == -1.0 and out["temperature_K"] == 250.0
    assert out["displacement_m"] == pytest.approx(list(np.arange(16) * 2e-6))
    assert len(out["force_N"]) == 16 and out["force_N"][0] == 0.0
    assert 400 < out["K_N_per_m"] < 500  # θ = -1° (under-etch) is stiffer than 341 N/m


def test_stiffness_text_and_vtu(capsys, tmp_path):
    path = tmp_path / "flexure.vtu"
    assert main(["stiffness", "--theta", "0", "--temperature", "300", "--mesh", "coarse", "--vtu", str(path)]) == 0
    out = capsys.readouterr().out
    assert "K     = " in out and "N/m" in out and f"wrote {path}" in out
    m = meshio.read(path)
    assert set(m.point_data) == {"displacement_m"}
    assert {"cauchy_stress_Pa", "von_mises_stress_Pa", "unit"} <= set(m.cell_data)
    u = m.point_data["displacement_m"]
    assert np.max(np.abs(u[:, 1])) == pytest.approx(30e-6, rel=1e-9)  # internal segment: guided face at x
    assert np.all(np.isfinite(m.cell_data["von_mises_stress_Pa"][0]))
