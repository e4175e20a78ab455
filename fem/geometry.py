"""Trapezoidal DRIE beam section and the paper's flexure layout (Fig. 4, Table 1, eq. 8).

Coordinates: x along the beam, y lateral (in-plane, the drive direction), z depth measured down
from the mask-side top face. Both sidewalls incline by θ, the top width ``w_b`` is held:
``w(z) = w_b − 2 z tan θ``; θ > 0 is over-etching (the beam narrows downwards).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from fem.errors import FemInputError

__all__ = ["TrapezoidSection", "FlexureLayout", "PAPER_LAYOUT", "max_inclination_deg"]


def max_inclination_deg(width_top_m: float, height_m: float) -> float:
    """Largest |θ| in degrees for which the bottom width w_b − 2 h tan|θ| stays positive.

    Over-etching beyond it leaves no beam; the same bound is used for under-etching (symmetric domain).
    """
    return math.degrees(math.atan(width_top_m / (2.0 * height_m)))


@dataclass(frozen=True)
class TrapezoidSection:
    """Beam cross-section with both sidewalls inclined by `theta_deg`.

    Parameters
    ----------
    theta_deg : float
        Sidewall inclination in degrees; > 0 over-etching. |θ| < atan(w_b / 2h) (5.36° here).
    width_top_m : float
        Mask-side (top) width w_b in metres.
    height_m : float
        Structural depth h in metres.
    """

    theta_deg: float
    width_top_m: float = 15e-6
    height_m: float = 80e-6

    def __post_init__(self) -> None:
        try:
            theta = float(self.theta_deg)
        except (TypeError, ValueError):
            raise FemInputError(f"theta_deg must be a number of degrees. Got {self.theta_deg!r} instead.") from None
        limit = max_inclination_deg(self.width_top_m, self.height_m)
        if not (math.isfinite(theta) and abs(theta) < limit):
            raise FemInputError(
                f"theta_deg must lie in the open range (-{limit:.3f}, {limit:.3f}) degrees, where the bottom "
                f"width w_b - 2 h tan(theta) of the {self.width_top_m * 1e6:g} um x {self.height_m * 1e6:g} um "
                f"section stays positive (symmetric bound for under-etching). Got {self.theta_deg!r} instead.")

    @property
    def tan_theta(self) -> float:
        return math.tan(math.radians(self.theta_deg))

    def width_m(self, depth_m):
        """Local width w(z) = w_b − 2 z tan θ in metres at depth `depth_m` (array-friendly)."""
        return self.width_top_m - 2.0 * depth_m * self.tan_theta

    @property
    def width_bottom_m(self) -> float:
        return float(self.width_m(self.height_m))

    @property
    def area_m2(self) -> float:
        """Cross-section area ∫ w dz in m²."""
        return self.height_m * (self.width_top_m - self.height_m * self.tan_theta)

    @property
    def second_moment_lateral_m4(self) -> float:
        """Second moment for in-plane (lateral, y) bending, I = ∫ w(z)³ dz / 12, in m⁴ (exact)."""
        wt, wb = self.width_top_m, self.width_bottom_m
        # ∫_0^h w^3 dz for linear w: h (wt^4 - wb^4) / (4 (wt - wb)), or h wt^3 if wt == wb.
        if abs(wt - wb) < 1e-18:
            integral = self.height_m * wt**3
        else:
            integral = self.height_m * (wt**4 - wb**4) / (4.0 * (wt - wb))
        return integral / 12.0

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class FlexureLayout:
    """The x-suspension of the paper's gyroscope, as reconstructed from the fits (issue 2).

    K = 4 k_o + 2 k_i, Γ = 4 α_o + 2 α_i (paper eq. 8), with

    * 4 external fixed-guided beams of length `external_length_m`; the guided end translates
      laterally with the frame and floats axially; each is in series with a spring ``k_s``
      (the extra compliance of the external path: frame and anchor flexibility, calibrated);
    * 2 internal clamped–clamped units, each = 2 fixed-guided segments of `internal_length_m`
      (symmetry about the loaded centre), whose guided end is axially tied to ground through an
      axial support spring ``k_a`` (calibrated). Hence ``internal_segments = 4`` segments.
    """

    external_length_m: float = 800e-6
    internal_length_m: float = 1660e-6
    width_top_m: float = 15e-6
    height_m: float = 80e-6
    comb_base_m: float = 30e-6
    external_beams: int = 4
    internal_segments: int = 4

    def section(self, theta_deg: float) -> TrapezoidSection:
        return TrapezoidSection(theta_deg, self.width_top_m, self.height_m)

    def to_dict(self) -> dict:
        return asdict(self)


PAPER_LAYOUT = FlexureLayout()
"""Dimensions of Zhang et al. 2022, Fig. 4 and Table 1 (c_b is recorded, not used by the model)."""
