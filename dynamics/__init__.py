"""Nonlinear dynamics of the inclined-comb MEMS gyroscope (Zhang et al. 2022, eqs. 17–24).

Core modules: :mod:`dynamics.model` (parameters, model at an operating point), :mod:`dynamics.electrostatics`
(comb forces and the Taylor form of f), :mod:`dynamics.pullin` (static pull-in), :mod:`dynamics.timedomain`
(RK4 / DOP853 integration and stepped sweeps). The averaging slow flow lives in :mod:`dynamics.slowflow`.

>>> from dynamics import GyroscopeModel
>>> round(GyroscopeModel().nondim.c1, 1)
20.0
"""

from __future__ import annotations

from dynamics.errors import (ContinuationError, ConvergenceWarning, DynamicsError, NoBarrierError,
                             ParameterError)
from dynamics.model import GyroscopeModel, GyroscopeParameters, NondimParams, build_model

__all__ = ["GyroscopeModel", "GyroscopeParameters", "NondimParams", "build_model", "DynamicsError",
           "ParameterError", "NoBarrierError", "ContinuationError", "ConvergenceWarning"]
