"""Code provenance recorded in every fitted surrogate: package version, git commit, library versions."""

from __future__ import annotations

import importlib.metadata
import platform
import subprocess
from pathlib import Path
from typing import Any

_PACKAGES = ("gyrobeam", "numpy", "scipy", "scikit-learn")


def package_versions() -> dict[str, str]:
    """Versions of python and the packages that fitting depends on ("not installed" if absent)."""
    versions = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def _git(*args: str) -> str | None:
    repo = Path(__file__).resolve().parent.parent
    try:
        done = subprocess.run(["git", "--no-optional-locks", *args], cwd=repo, capture_output=True,
                              text=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def code_provenance() -> dict[str, Any]:
    """``code_version``, ``git_commit`` (None outside a checkout), ``git_dirty`` (uncommitted changes
    under ``surrogate/``) and ``versions``."""
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--", "surrogate") if commit else None
    return {"code_version": package_versions()["gyrobeam"], "git_commit": commit,
            "git_dirty": bool(status) if status is not None else None, "versions": package_versions()}
