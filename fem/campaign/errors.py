"""Exceptions of the campaign runner (subclasses of builtins, as in the rest of the project)."""

from __future__ import annotations

__all__ = ["CampaignError", "ConfigError", "StoreConflictError", "IncompleteCampaignError"]


class CampaignError(RuntimeError):
    """A campaign cannot be run, resumed or exported (not a bad config: see `ConfigError`)."""


class ConfigError(ValueError):
    """A campaign config (or a runner parameter) is invalid; the message names the key and what is allowed."""


class StoreConflictError(CampaignError):
    """An output directory already holds a different campaign (write-once: pick a new ``--out``)."""


class IncompleteCampaignError(CampaignError):
    """Export was asked for while cases are still pending or failed."""
