"""Shared physics fixtures of the FEM tests: a default-mesh flexure solve is done once per session."""

from __future__ import annotations

from typing import Any, Callable

import pytest


@pytest.fixture(scope="session")
def paper_flexure() -> Callable[[float, float], Any]:
    """``paper_flexure(theta_deg, temperature_K)``: ``fem.solve_flexure_system`` of the shipped zhang2022 device
    on its default mesh with its own calibration, memoised for the session. The calibration test, the
    predictions against the published polynomial, the explicit (θ, T) grid and the mesh-convergence test
    ask for the same solves (θ = 0 at 300 K; each θ at 240 K); the result is only read."""
    import fem

    solved: dict[tuple[float, float], Any] = {}

    def solve(theta_deg: float, temperature_K: float) -> Any:
        key = (float(theta_deg), float(temperature_K))
        if key not in solved:
            solved[key] = fem.solve_flexure_system(*key)
        return solved[key]

    return solve
