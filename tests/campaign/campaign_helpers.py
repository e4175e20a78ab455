"""Helpers shared by the campaign tests (importable by name: conftest puts this folder on sys.path)."""

from __future__ import annotations

import json
from pathlib import Path


def write_config(directory: Path, *, name: str = "campaign.toml", theta="[-1.0, 0.0, 1.0]",
                 temperature="[240.0, 300.0, 360.0]", displacement="{ start = 0.0, stop = 30e-6, step = 2e-6 }",
                 mode="e_scaling", mesh="coarse", thermal_strain="false", extra_model="poisson_ratio = 0.22",
                 campaign_id="test-grid", extra_top="") -> Path:
    """Write a small TOML campaign config (and its calibration file) into `directory`."""
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "calibration.json").write_text(json.dumps({"schema": "test/calibration", "schema_version": 1}))
    text = f'''schema = "gyrobeam/campaign"
schema_version = 1
campaign_id = "{campaign_id}"
{extra_top}
[grid]
theta_deg = {theta}
temperature_K = {temperature}
displacement_m = {displacement}

[model]
mesh = "{mesh}"
thermal_strain = {thermal_strain}
calibration = "calibration.json"
{extra_model}

[solve]
temperature_mode = "{mode}"
'''
    path = directory / name
    path.write_text(text)
    return path
