"""Exceptions raised by the surrogate package (all subclass builtins)."""

from __future__ import annotations


class SurrogateError(ValueError):
    """Base class of the surrogate package's expected errors."""


class OutOfDomainError(SurrogateError):
    """A (θ, T) point lies outside the validity domain of a surrogate."""


class UnknownSurrogateError(SurrogateError):
    """A surrogate reference names no known surrogate or version."""
