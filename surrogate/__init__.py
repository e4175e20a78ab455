"""Versioned stiffness surrogates K(θ, T), Γ(θ, T) for the gyroscope's support beams.

>>> from surrogate import load
>>> round(float(load("zhang2022").evaluate(0.0, 300.0).K_N_per_m), 2)
340.71
"""

from __future__ import annotations

from pathlib import Path

from surrogate.base import StiffnessSurrogate, StiffnessValues
from surrogate.errors import OutOfDomainError, SurrogateError, UnknownSurrogateError
from surrogate.published import PublishedPolynomial

__all__ = ["load", "StiffnessSurrogate", "StiffnessValues", "PublishedPolynomial",
           "SurrogateError", "OutOfDomainError", "UnknownSurrogateError"]

_BUILTIN = {"zhang2022": PublishedPolynomial}


def load(ref: str, store: str | Path | None = None) -> StiffnessSurrogate:
    """Load a stiffness surrogate by reference.

    Parameters
    ----------
    ref : str
        ``"zhang2022"`` (the built-in published polynomial, also ``"zhang2022@1"``), or
        ``"NAME@N"`` / ``"NAME@latest"`` for a stored version.
    store : path, optional
        Surrogate store directory (default ``./data/surrogates``).

    Raises
    ------
    UnknownSurrogateError
        If `ref` names no known surrogate.
    """
    name, _, version = ref.partition("@")
    if name in _BUILTIN and version in ("", "1", "latest"):
        return _BUILTIN[name]()
    raise UnknownSurrogateError(f"Unknown surrogate reference {ref!r}; built in: "
                                f"{sorted(_BUILTIN)} (stored versions are not available yet).")
