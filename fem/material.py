"""Silicon elastic constants: E(T) of the paper (eq. 14), Poisson ratio, thermal expansion."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from fem.errors import FemInputError

__all__ = [
    "E0_PA",
    "T0_K",
    "E_TEMPERATURE_COEFFICIENT_PER_K",
    "DEFAULT_POISSON_RATIO",
    "SILICON_CTE_PER_K",
    "Material",
    "youngs_modulus_Pa",
    "check_temperature",
    "T_MAX_K",
]

E0_PA = 170e9
"""Young's modulus at the reference temperature (paper Sec. 2.3), Pa."""
T0_K = 300.0
"""Reference temperature of E(T) and of the thermal strain, K."""
E_TEMPERATURE_COEFFICIENT_PER_K = -5e-5
"""υ in E(T) = E0 (1 + υ (T − T0)), 1/K (paper eq. 14, sign restored)."""
DEFAULT_POISSON_RATIO = 0.28
"""Isotropic-averaged Poisson ratio of silicon (Hopcroft et al. 2010 quote 0.22-0.28; 0.28 is the
value commonly paired with E = 170 GPa in isotropic MEMS FE models). Its effect on K and Γ is
measured in ``benchmarks/bench_fem_sensitivity.py``."""
SILICON_CTE_PER_K = 2.6e-6
"""Linear thermal expansion coefficient of silicon near 300 K, 1/K (Okada & Tokumaru 1984)."""
T_MAX_K = T0_K - 1.0 / E_TEMPERATURE_COEFFICIENT_PER_K
"""20300 K: E(T) = E0 (1 − 5e-5 (T − 300 K)) > 0 only below it, so temperatures must be in (0, T_MAX_K)."""


def check_temperature(temperature_K: float) -> float:
    """Return `temperature_K` as float or raise `FemInputError` if it is not a finite value in the open
    range (0 K, `T_MAX_K` = 20300 K), where E(T) of eq. (14) is positive."""
    try:
        value = float(temperature_K)
    except (TypeError, ValueError):
        raise FemInputError(f"temperature_K must be a number of kelvin > 0. Got {temperature_K!r} instead.") from None
    if not math.isfinite(value) or value <= 0.0:
        raise FemInputError(f"temperature_K must be a finite number of kelvin > 0. Got {temperature_K!r} instead.")
    if value >= T_MAX_K:
        raise FemInputError(f"temperature_K must be below {T_MAX_K:g} K: the Young's modulus E(T) = E0 (1 - 5e-5/K "
                            f"(T - 300 K)) is > 0 only in the open range (0, {T_MAX_K:g}) K. Got {temperature_K!r} "
                            "instead.")
    return value


def youngs_modulus_Pa(temperature_K: float) -> float:
    """Young's modulus of the beams at `temperature_K`, E(T) = E0 (1 + υ (T − 300 K)), in Pa.

    Examples
    --------
    >>> round(youngs_modulus_Pa(360.0) / 1e9, 3)
    169.49
    """
    T = check_temperature(temperature_K)
    return E0_PA * (1.0 + E_TEMPERATURE_COEFFICIENT_PER_K * (T - T0_K))


@dataclass(frozen=True)
class Material:
    """Isotropic linear-elastic constants used by the St. Venant–Kirchhoff law.

    Parameters
    ----------
    E_Pa : float
        Young's modulus, Pa.
    poisson_ratio : float
        Poisson ratio, in (-1, 0.5).
    thermal_strain : float, default=0
        Isotropic stress-free strain ε_th = CTE (T − T0) (dimensionless).
    """

    E_Pa: float
    poisson_ratio: float
    thermal_strain: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.E_Pa) and self.E_Pa > 0):
            raise FemInputError(f"E_Pa must be a finite number > 0. Got {self.E_Pa!r} instead.")
        if not (-1.0 < self.poisson_ratio < 0.5):
            raise FemInputError(f"poisson_ratio must be in the open range (-1, 0.5). Got {self.poisson_ratio!r} instead.")

    @classmethod
    def silicon(cls, temperature_K: float, *, poisson_ratio: float = DEFAULT_POISSON_RATIO,
                thermal_strain: bool = False) -> "Material":
        """Silicon at `temperature_K`: E(T) and, if `thermal_strain`, ε_th = 2.6e-6/K · (T − 300 K)."""
        T = check_temperature(temperature_K)
        eps = SILICON_CTE_PER_K * (T - T0_K) if thermal_strain else 0.0
        return cls(E_Pa=youngs_modulus_Pa(T), poisson_ratio=float(poisson_ratio), thermal_strain=eps)

    @property
    def lame_Pa(self) -> tuple[float, float]:
        """Lamé parameters (λ, μ) in Pa."""
        E, nu = self.E_Pa, self.poisson_ratio
        return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))

    def to_dict(self) -> dict:
        return asdict(self)
