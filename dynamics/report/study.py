"""The study behind the report: one base model at the paper's operating points, with cached responses.

Every model of the study is the base model (parameters and stiffness) at another operating point
(:data:`~dynamics.report.cases.TABLE1_OPERATING_POINT` with changes); the continued frequency
responses, which several computations and figures share, are computed once per case.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dynamics.batch.engine import classify_regions
from dynamics.averaging.response import FrequencyResponse, frequency_response
from dynamics.averaging.validity import RESPONSE_WINDOW
from dynamics.core.model import GyroscopeModel, GyroscopeParameters
from dynamics.core.stiffness import StiffnessProvider
from dynamics.report.cases import TABLE1_OPERATING_POINT
from dynamics.report.values import StudyValues

__all__ = ["Study", "peak"]


@dataclass
class Study:
    """Everything the report computes for one base model (parameters and stiffness), with lazily cached
    responses; `values` collects the computed records, `out_dir` receives the figures."""

    base: GyroscopeModel
    fast: bool
    out_dir: Path
    values: StudyValues = field(default_factory=StudyValues)
    _responses: dict[tuple[Any, ...], FrequencyResponse] = field(default_factory=dict)

    @property
    def params(self) -> GyroscopeParameters:
        return self.base.params

    @property
    def stiffness(self) -> StiffnessProvider:
        return self.base.stiffness

    def model(self, **op: Any) -> GyroscopeModel:
        """The base model at the Table-1 operating point with the changes `op`."""
        return self.base.with_operating_point(**{**TABLE1_OPERATING_POINT, **op})

    def response(self, vd: float, va: float, theta: float,
                 window: tuple[float, float] = RESPONSE_WINDOW) -> FrequencyResponse:
        """Continued frequency response at ω_z = 50 rad/s (V_D, V_A in V, θ in degrees), cached."""
        key = (round(vd, 9), round(va, 9), theta, window)
        if key not in self._responses:
            self._responses[key] = frequency_response(self.model(vd_V=vd, va_V=va, theta_deg=theta),
                                                      window=window, multistart=not self.fast)
        return self._responses[key]

    def region(self, vd: float, va: float, theta: float) -> str:
        """The region (A-D, "-" outside the averaging) of (V_D, V_A) in V at θ in degrees, on the batched
        engine (its agreement with the continuation classifier: docs/theory/batch.rst)."""
        return str(classify_regions(self.model(), vd_V=vd, va_V=va, theta_deg=theta).region[()])


def peak(resp: FrequencyResponse) -> tuple[float, float, float]:
    """(max A_d [m], Ω at it, max A_s [m]) over the branch that starts at the low end of the window."""
    b = next((b for b in resp.branches if b.end_reasons[0] == "omega-min"), resp.branches[0])
    i = int(np.argmax(b.A_d))
    return float(b.A_d[i] * resp.x0_m), float(b.Omega[i]), float(np.max(b.A_s) * resp.x0_m)
