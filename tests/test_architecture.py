"""Architecture guards: the public API exists, the packages are ours, and data flows one way."""

from __future__ import annotations

import importlib
import importlib.metadata
import subprocess
import sys

import pytest

PACKAGES = ["fem", "surrogate", "dynamics"]


@pytest.mark.parametrize("pkg", PACKAGES)
def test_all_names_exist_and_package_is_ours(pkg):
    mod = importlib.import_module(pkg)
    missing = [name for name in getattr(mod, "__all__", []) if not hasattr(mod, name)]
    assert missing == [], f"{pkg}.__all__ names missing attributes: {missing}"
    # A same-named distribution installed beside ours (PyPI has 'fem', 'surrogate', 'dynamics') would shadow it.
    # (A set: an editable install run from the checkout can list the same distribution twice.)
    assert set(importlib.metadata.packages_distributions()[pkg]) == {"gyrobeam"}


@pytest.mark.parametrize(
    ("pkg", "forbidden"),
    [
        ("fem", {"surrogate", "dynamics", "sklearn"}),
        ("surrogate", {"fem", "dynamics", "skfem"}),
        ("dynamics", {"fem", "skfem", "sklearn"}),
    ],
)
def test_dependency_direction(pkg, forbidden):
    """fem imports neither of the others; dynamics pulls in neither scikit-fem nor scikit-learn."""
    code = (f"import sys, {pkg}; bad = sorted(set({sorted(forbidden)!r}) & set(sys.modules)); "
            "print(','.join(bad)); sys.exit(1 if bad else 0)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, f"importing {pkg} also imported {proc.stdout.strip()} {proc.stderr[-500:]}"
