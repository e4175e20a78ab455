"""Least-squares fit F = K x + Γ x³ through the origin (the paper's eq. 15 on its 16 points)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from fem.errors import FemInputError

__all__ = ["fit_cubic_stiffness"]


def fit_cubic_stiffness(displacement_m: ArrayLike, force_N: ArrayLike) -> tuple[float, float, float]:
    """Return (K in N/m, Γ in N/m³, RMS residual in N) of the fit F = K x + Γ x³ (no constant term).

    Examples
    --------
    >>> x = np.arange(16) * 2e-6
    >>> K, G, rms = fit_cubic_stiffness(x, 340.71 * x + 8.7128e10 * x**3)
    >>> round(K, 2), f"{G:.4e}"
    (340.71, '8.7128e+10')
    """
    x = np.asarray(displacement_m, dtype=float)
    F = np.asarray(force_N, dtype=float)
    if x.shape != F.shape or x.ndim != 1 or np.count_nonzero(x) < 2:
        raise FemInputError(f"fit_cubic_stiffness needs two 1-D arrays of equal length with at least two "
                            f"non-zero displacements. Got shapes {x.shape} and {F.shape}.")
    xs = np.max(np.abs(x))
    A = np.column_stack([x / xs, (x / xs) ** 3])
    coef, *_ = np.linalg.lstsq(A, F, rcond=None)
    K, G = coef[0] / xs, coef[1] / xs**3
    rms = float(np.sqrt(np.mean((F - K * x - G * x**3) ** 2)))
    return float(K), float(G), rms
