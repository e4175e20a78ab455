"""JSON payloads shared by the CLI (``--json``) and the HTTP service, so both answer identically."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from surrogate.base import StiffnessSurrogate
from surrogate.store import StoredSurrogate, SurrogateStore


def _plain(values: np.ndarray) -> float | list[float]:
    return float(values) if np.ndim(values) == 0 else [float(v) for v in np.ravel(values)]


def eval_payload(surrogate: StiffnessSurrogate, theta_deg: ArrayLike, temperature_K: ArrayLike, *,
                 extrapolate: bool = False) -> dict[str, Any]:
    """``{"surrogate": "name@version", "theta_deg", "temperature_K", "K_N_per_m", "Gamma_N_per_m3"}``:
    numbers for scalar inputs, lists (flattened, broadcast) otherwise; SI units as the keys say."""
    values = surrogate.evaluate(theta_deg, temperature_K, extrapolate=extrapolate)
    return {"surrogate": surrogate.ref, "theta_deg": _plain(values.theta_deg),
            "temperature_K": _plain(values.temperature_K), "K_N_per_m": _plain(values.K_N_per_m),
            "Gamma_N_per_m3": _plain(values.Gamma_N_per_m3), "extrapolated": bool(extrapolate)}


def describe(surrogate: StiffnessSurrogate) -> dict[str, Any]:
    """``show`` payload: the exact reference, domain, provenance and (for stored ones) the document."""
    out: dict[str, Any] = {"surrogate": surrogate.ref, "builtin": not isinstance(surrogate, StoredSurrogate),
                           "domain": {k: list(v) for k, v in surrogate.domain.items()}}
    if isinstance(surrogate, StoredSurrogate):
        out["document"] = surrogate.document
        out["document_sha256"] = surrogate.provenance["document_sha256"]
    else:
        out["provenance"] = dict(surrogate.provenance)
    return out


def list_payload(store: SurrogateStore, builtin: dict[str, type]) -> dict[str, Any]:
    """``list`` payload: built-in and stored surrogates with their versions."""
    entries = [{"name": name, "versions": [1], "latest": 1, "builtin": True} for name in sorted(builtin)]
    for name in store.names():
        versions = store.versions(name)
        entries.append({"name": name, "versions": versions, "latest": versions[-1], "builtin": False})
    return {"store": str(Path(store.root)), "surrogates": entries}
