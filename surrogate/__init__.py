"""Versioned stiffness surrogates K(θ, T), Γ(θ, T) for the gyroscope's support beams.

``load`` is the entry point of the dynamics layer; it never imports scikit-learn or scipy (fitting,
in :mod:`surrogate.fit`, does).

>>> from surrogate import load
>>> round(float(load("zhang2022").evaluate(0.0, 300.0).K_N_per_m), 2)
340.71
"""

from __future__ import annotations

from pathlib import Path

from surrogate.base import StiffnessSurrogate, StiffnessValues
from surrogate.errors import (CampaignError, FitError, IntegrityError, InvalidInputError, InvalidReferenceError,
                              OutOfDomainError,
                              SchemaVersionError, SurrogateError, UnknownSurrogateError)
from surrogate.published import PublishedPolynomial
from surrogate.store import StoredSurrogate, SurrogateStore, parse_ref

__all__ = ["load", "StiffnessSurrogate", "StiffnessValues", "PublishedPolynomial", "StoredSurrogate",
           "SurrogateStore", "SurrogateError", "OutOfDomainError", "UnknownSurrogateError",
           "InvalidReferenceError", "InvalidInputError", "SchemaVersionError", "IntegrityError", "CampaignError", "FitError"]

#: Built-in surrogates: name -> class (each has the single version 1).
BUILTIN = {"zhang2022": PublishedPolynomial}


def load(ref: str, store: str | Path | None = None) -> StiffnessSurrogate:
    """Load a stiffness surrogate by reference.

    Parameters
    ----------
    ref : str
        ``"zhang2022"`` (the built-in published polynomial, also ``"zhang2022@1"``), or
        ``"NAME@N"`` / ``"NAME@latest"`` / ``"NAME"`` for a stored version; ``latest`` resolves to the
        highest version and the returned object's ``ref`` records it exactly.
    store : path, optional
        Surrogate store directory (default ``./data/surrogates``).

    Raises
    ------
    UnknownSurrogateError
        If `ref` names no known surrogate or version (:class:`InvalidReferenceError` if malformed).
    IntegrityError
        If the stored file fails its sha256 integrity check.
    SchemaVersionError
        If the stored document has an unknown schema or schema_version.
    """
    name, version = parse_ref(ref)  # the store's parser, so built-ins accept exactly what the service does
    if name in BUILTIN:
        if version in (None, 1):
            return BUILTIN[name]()
        raise UnknownSurrogateError(f"Built-in surrogate {name!r} has only version 1 (or 'latest'); got {ref!r}.")
    return SurrogateStore(store).load(ref)
