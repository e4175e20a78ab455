"""Independent references the FE model is checked against: the paper's fits and beam theory.

Used only for comparison and for the two-parameter calibration at θ = 0, T = 300 K.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from fem.geometry import TrapezoidSection

__all__ = ["published_K_N_per_m", "published_Gamma_N_per_m3", "PUBLISHED_FORCE_20UM_N",
           "guided_beam_K_N_per_m", "restrained_guided_beam_Gamma_N_per_m3"]

PUBLISHED_FORCE_20UM_N = 7.5151e-3
"""Restoring force at x = 20 µm, θ = 0, 300 K (paper Fig. 5 caption), N."""


def published_K_N_per_m(theta_deg: ArrayLike, temperature_K: ArrayLike):
    """Paper eq. (16), signs restored: K = (239.256777 − 0.014240 T)(−0.002240 θ³ + 0.045442 θ² − 0.403463 θ + 1.449929)."""
    th = np.asarray(theta_deg, dtype=float)
    T = np.asarray(temperature_K, dtype=float)
    return (239.256777 - 0.014240 * T) * (-0.002240 * th**3 + 0.045442 * th**2 - 0.403463 * th + 1.449929)


def published_Gamma_N_per_m3(theta_deg: ArrayLike, temperature_K: ArrayLike):
    """Paper eq. (16), signs restored: Γ = (3470048.686995 − 58.727757 T)(−2072.612565 θ + 25236.871261)."""
    th = np.asarray(theta_deg, dtype=float)
    T = np.asarray(temperature_K, dtype=float)
    return (3470048.686995 - 58.727757 * T) * (-2072.612565 * th + 25236.871261)


def guided_beam_K_N_per_m(E_Pa: float, length_m: float, section: TrapezoidSection) -> float:
    """Euler–Bernoulli fixed-guided beam, 12 E I / L³ with I = ∫ w(z)³ dz / 12, N/m."""
    return 12.0 * E_Pa * section.second_moment_lateral_m4 / length_m**3


def restrained_guided_beam_Gamma_N_per_m3(E_Pa: float, length_m: float, section: TrapezoidSection) -> float:
    """Stretching cubic of an axially restrained fixed-guided beam in the small-x limit, 0.72 E A / L³.

    With the cubic shape v = δ(3ξ² − 2ξ³): ∫v'² dx = 1.2 δ²/L, axial strain 0.6 δ²/L²,
    energy ½ E A (0.6 δ²/L²)² L, so dU/dδ = 0.72 E A δ³ / L³ (N/m³).
    """
    return 0.72 * E_Pa * section.area_m2 / length_m**3
