"""Model forms of a stored surrogate, evaluated with numpy only (no scikit-learn at load time).

Two forms map (θ [deg], T [K]) to K [N/m] and Γ [N/m³]:

``separable-polynomial`` (the paper's eq. 16 form)
    ``value = (t[0] + t[1]·T) · polyval(p, θ)`` with ``t = "temperature"`` (2 numbers) and
    ``p = "theta"`` (highest power first, as :func:`numpy.polyval`). Only the product is determined by
    data; the split of scale between the two factors is a gauge recorded in the document.
``standardized-polynomial`` (the general fitted model)
    ``z = (x − x_mean)/x_scale``, ``value = intercept + prod(z**powers, axis=1) @ coef`` with
    ``x = (θ, T)``: the plain numbers of scikit-learn's StandardScaler, PolynomialFeatures and
    LinearRegression.

>>> import numpy as np
>>> term = {"temperature": [2.0, 0.0], "theta": [1.0, 3.0]}
>>> float(evaluate_separable(term, np.array(1.0), np.array(300.0)))
8.0
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from surrogate.errors import SchemaVersionError

OUTPUTS = ("K_N_per_m", "Gamma_N_per_m3")
INPUTS = ("theta_deg", "temperature_K")
FORMS = ("separable-polynomial", "standardized-polynomial")


def evaluate_separable(term: Mapping[str, Any], theta_deg: NDArray[np.float64],
                       temperature_K: NDArray[np.float64]) -> NDArray[np.float64]:
    """Evaluate ``(a + b·T)·polyval(theta, θ)`` of one output (θ in degrees, T in kelvin)."""
    a, b = term["temperature"]
    return (a + b * temperature_K) * np.polyval(np.asarray(term["theta"], dtype=float), theta_deg)


def evaluate_standardized(term: Mapping[str, Any], theta_deg: NDArray[np.float64],
                          temperature_K: NDArray[np.float64]) -> NDArray[np.float64]:
    """Evaluate a standardized polynomial ``intercept + Π z**powers @ coef`` of one output."""
    shape = np.shape(theta_deg)
    x = np.column_stack([np.ravel(theta_deg), np.ravel(temperature_K)])
    z = (x - np.asarray(term["x_mean"], dtype=float)) / np.asarray(term["x_scale"], dtype=float)
    powers = np.asarray(term["powers"], dtype=float)
    features = np.prod(z[:, None, :] ** powers[None, :, :], axis=2)
    y = features @ np.asarray(term["coef"], dtype=float) + float(term["intercept"])
    return y.reshape(shape)


_EVALUATORS = {"separable-polynomial": evaluate_separable,
               "standardized-polynomial": evaluate_standardized}

_REQUIRED_KEYS = {"separable-polynomial": ("temperature", "theta"),
                  "standardized-polynomial": ("x_mean", "x_scale", "powers", "coef", "intercept")}


def validate_model(model: Mapping[str, Any], where: str) -> None:
    """Check a document's ``model`` block: known form, both outputs, the form's keys and shapes.

    Raises
    ------
    SchemaVersionError
        If the form is unknown or a term lacks a key or has inconsistent shapes.
    """
    form = model.get("form")
    if form not in _EVALUATORS:
        raise SchemaVersionError(f"{where}: unknown model form {form!r}; this package reads {list(FORMS)}.")
    for output in OUTPUTS:
        term = model.get(output)
        if not isinstance(term, Mapping):
            raise SchemaVersionError(f"{where}: model form {form!r} lacks the term {output!r}.")
        missing = [k for k in _REQUIRED_KEYS[form] if k not in term]
        if missing:
            raise SchemaVersionError(f"{where}: model term {output!r} lacks key(s) {missing}.")
        if form == "separable-polynomial":
            ok = len(term["temperature"]) == 2 and len(term["theta"]) >= 1
        else:
            powers = np.asarray(term["powers"])
            ok = (len(term["x_mean"]) == len(term["x_scale"]) == 2 and powers.ndim == 2
                  and powers.shape[1] == 2 and powers.shape[0] == len(term["coef"]))
        if not ok:
            raise SchemaVersionError(f"{where}: model term {output!r} has inconsistent coefficient shapes.")


def evaluate_model(model: Mapping[str, Any], theta_deg: NDArray[np.float64],
                   temperature_K: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return (K [N/m], Γ [N/m³]) of a validated ``model`` block at broadcast θ [deg], T [K]."""
    evaluate = _EVALUATORS[model["form"]]
    return (evaluate(model["K_N_per_m"], theta_deg, temperature_K),
            evaluate(model["Gamma_N_per_m3"], theta_deg, temperature_K))
