"""Inclined-comb electrostatics of the gyroscope (paper eqs. 9–13, 19–20, 23–24).

All forces here are non-dimensional (divided by K·x0) and take the displacement X = x/x0.
Signs restored per ../shared/reference/equations.md.

With s = c5 + c6·X (the normalised overlap term 1 + c2(l + x)), the fringe-field gradient is

    f(X) = (1 + 1/s) / (s + ln s)                                       (eq. 20, carries no c1)

and the exact forces, for a forcing phase with c = cos Ωτ, are

    F_EX = 4 c4 β E c + c1 E [f(X)(1 + βc)² − f(−X)(1 − βc)²]
           + c7 E [(1 + βc)²/(1 − X)² − (1 − βc)²/(1 + X)²]             (eq. 19)
    F_EY = c1 E [f(Y) − f(−Y)] + c7 E [1/(1 − Y)² − 1/(1 + Y)²]

The Taylor coefficients b_k = f⁽ᵏ⁾(0)/k! are computed analytically by power-series arithmetic
(series of 1/s and ln s about s = c5, then a Cauchy division), exact to rounding.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:  # pragma: no cover
    from dynamics.model import GyroscopeModel, NondimParams

__all__ = [
    "f", "f_derivative", "taylor_coefficients", "f_taylor", "taylor_relative_error",
    "drive_force", "sense_force", "drive_force_taylor", "sense_force_taylor",
    "drive_force_derivative", "sense_force_derivative", "comb_capacitance_F",
    "capacitance_gradient_F_per_m",
]

#: Order of the Taylor form of f(X) used by the paper (eq. 23).
TAYLOR_ORDER = 6


def f(X: ArrayLike, c5: float, c6: float) -> NDArray[np.float64]:
    """Non-dimensional fringe-field gradient f(X) of eq. (20) (dimensionless; X = x/x0)."""
    s = c5 + c6 * np.asarray(X, dtype=float)
    return (1.0 + 1.0 / s) / (s + np.log(s))


def f_derivative(X: ArrayLike, c5: float, c6: float) -> NDArray[np.float64]:
    """df/dX of eq. (20) (dimensionless), for Jacobians and stiffness estimates."""
    s = c5 + c6 * np.asarray(X, dtype=float)
    num = 1.0 + 1.0 / s
    den = s + np.log(s)
    return c6 * (-1.0 / s**2 * den - num * (1.0 + 1.0 / s)) / den**2


def taylor_coefficients(c5: float, c6: float, order: int = TAYLOR_ORDER) -> NDArray[np.float64]:
    """Analytic Taylor coefficients b0..b_order of f(X) about X = 0 (eq. 23).

    With t = c6·X: 1/(c5 + t) = Σ (−t)^k / c5^(k+1) and ln(c5 + t) = ln c5 + Σ_{k≥1} (−1)^(k+1) t^k/(k c5^k),
    so f = n(t)/d(t) with n = 1 + 1/s and d = s + ln s as power series; the quotient follows from the
    Cauchy recursion q_k = (n_k − Σ_{j=1..k} d_j q_{k−j}) / d_0, and b_k = q_k c6^k.
    """
    if not (np.isfinite(c5) and np.isfinite(c6) and c5 > 0):
        raise ValueError(f"taylor_coefficients needs finite c5 > 0 and c6; got c5={c5!r}, c6={c6!r}.")
    if not (isinstance(order, (int, np.integer)) and order >= 0):
        raise ValueError(f"order must be a non-negative int; got {order!r}.")
    k = np.arange(order + 1)
    inv_s = (-1.0) ** k / c5 ** (k + 1)
    log_s = np.zeros(order + 1)
    log_s[0] = np.log(c5)
    log_s[1:] = (-1.0) ** (k[1:] + 1) / (k[1:] * c5 ** k[1:])
    num = inv_s.copy()
    num[0] += 1.0
    den = log_s.copy()
    den[0] += c5
    if order >= 1:
        den[1] += 1.0
    q = np.zeros(order + 1)
    for n in range(order + 1):
        q[n] = (num[n] - np.dot(den[1:n + 1], q[n - 1::-1][:n])) / den[0] if n else num[0] / den[0]
    return q * c6**k


def f_taylor(X: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """Evaluate the Taylor form Σ b_k X^k of f (eq. 23)."""
    return np.polynomial.polynomial.polyval(np.asarray(X, dtype=float), np.asarray(b, dtype=float))


def taylor_relative_error(X: ArrayLike, c5: float, c6: float,
                          order: int = TAYLOR_ORDER) -> NDArray[np.float64]:
    """Relative error (f_taylor − f)/f of the analytic Taylor form (the curve of Fig. 10)."""
    exact = f(X, c5, c6)
    return (f_taylor(X, taylor_coefficients(c5, c6, order)) - exact) / exact


def _force_scales(p: "NondimParams") -> tuple[float, float]:
    """(c1·E, c7·E): scales of the longitudinal (fringe, f-term) and transverse (finger-tip) forces."""
    return p.c1 * p.E, p.c7 * p.E


def drive_force(X: ArrayLike, cos_phase: ArrayLike, p: "NondimParams") -> NDArray[np.float64]:
    """Exact non-dimensional drive force F_EX(X, cos Ωτ) of eq. (19)."""
    X = np.asarray(X, dtype=float)
    c = np.asarray(cos_phase, dtype=float)
    c1E, c7E = _force_scales(p)
    plus = (1.0 + p.beta * c) ** 2
    minus = (1.0 - p.beta * c) ** 2
    return (4.0 * p.c4 * p.beta * p.E * c
            + c1E * (f(X, p.c5, p.c6) * plus - f(-X, p.c5, p.c6) * minus)
            + c7E * (plus / (1.0 - X) ** 2 - minus / (1.0 + X) ** 2))


def sense_force(Y: ArrayLike, p: "NondimParams") -> NDArray[np.float64]:
    """Exact non-dimensional sense force F_EY(Y) of eq. (19) (DC bias V_D only)."""
    Y = np.asarray(Y, dtype=float)
    c1E, c7E = _force_scales(p)
    return (c1E * (f(Y, p.c5, p.c6) - f(-Y, p.c5, p.c6))
            + c7E * (1.0 / (1.0 - Y) ** 2 - 1.0 / (1.0 + Y) ** 2))


def drive_force_derivative(X: ArrayLike, cos_phase: ArrayLike, p: "NondimParams") -> NDArray[np.float64]:
    """∂F_EX/∂X (non-dimensional electrostatic stiffness, negative of a spring constant)."""
    X = np.asarray(X, dtype=float)
    c = np.asarray(cos_phase, dtype=float)
    c1E, c7E = _force_scales(p)
    plus = (1.0 + p.beta * c) ** 2
    minus = (1.0 - p.beta * c) ** 2
    return (c1E * (f_derivative(X, p.c5, p.c6) * plus + f_derivative(-X, p.c5, p.c6) * minus)
            + 2.0 * c7E * (plus / (1.0 - X) ** 3 + minus / (1.0 + X) ** 3))


def sense_force_derivative(Y: ArrayLike, p: "NondimParams") -> NDArray[np.float64]:
    """∂F_EY/∂Y (non-dimensional)."""
    Y = np.asarray(Y, dtype=float)
    c1E, c7E = _force_scales(p)
    return (c1E * (f_derivative(Y, p.c5, p.c6) + f_derivative(-Y, p.c5, p.c6))
            + 2.0 * c7E * (1.0 / (1.0 - Y) ** 3 + 1.0 / (1.0 + Y) ** 3))


def drive_force_taylor(X: ArrayLike, cos_phase: ArrayLike, p: "NondimParams") -> NDArray[np.float64]:
    """Taylor form F_EXT of eq. (24): f replaced by its sextic, tip terms kept exact."""
    X = np.asarray(X, dtype=float)
    c = np.asarray(cos_phase, dtype=float)
    b = np.asarray(p.b, dtype=float)
    c1E, c7E = _force_scales(p)
    even = b[0] + b[2] * X**2 + b[4] * X**4 + b[6] * X**6
    odd = b[1] * X + b[3] * X**3 + b[5] * X**5
    return (4.0 * p.c4 * p.beta * p.E * c + 4.0 * c1E * p.beta * even * c
            + 2.0 * c1E * odd * (1.0 + p.beta**2 * c**2)
            + c7E * ((1.0 + p.beta * c) ** 2 / (1.0 - X) ** 2 - (1.0 - p.beta * c) ** 2 / (1.0 + X) ** 2))


def sense_force_taylor(Y: ArrayLike, p: "NondimParams") -> NDArray[np.float64]:
    """Taylor form F_EYT of eq. (24)."""
    Y = np.asarray(Y, dtype=float)
    b = np.asarray(p.b, dtype=float)
    c1E, c7E = _force_scales(p)
    return (2.0 * c1E * (b[1] * Y + b[3] * Y**3 + b[5] * Y**5)
            + c7E * (1.0 / (1.0 - Y) ** 2 - 1.0 / (1.0 + Y) ** 2))


def comb_capacitance_F(x_m: ArrayLike, model: "GyroscopeModel") -> NDArray[np.float64]:
    """Capacitance C_r(x) [F] of the right drive comb, eqs. (9)–(10): C_L(l + x) + εNh(w − hθ)/(x0 − x).

    N here includes the parameters' `force_factor` (it scales the capacitance like N does).
    Used to check the closed-form gradient of eq. (11) against a finite difference.
    """
    prm = model.params
    x = np.asarray(x_m, dtype=float)
    th = np.deg2rad(model.theta_deg)
    h, eps = prm.thickness_m, prm.permittivity_F_per_m
    N = prm.fingers_per_side * prm.force_factor
    g = prm.finger_gap_m + h * th
    lo = prm.overlap_length_m + x
    u = np.pi * lo / g
    v = np.pi * h / g
    c_l = (eps * N * h * lo / g + eps * N * h / np.pi * (1.0 + np.log(1.0 + u + np.log(1.0 + u)))
           + eps * N * lo / np.pi * (1.0 + np.log(1.0 + v + np.log(1.0 + v))))
    c_t = eps * N * h * (prm.finger_width_m - h * th) / (prm.comb_gap_x0_m - x)
    return c_l + c_t


def capacitance_gradient_F_per_m(x_m: ArrayLike, model: "GyroscopeModel") -> NDArray[np.float64]:
    """Closed-form ∂C_r/∂x = εN[c4 + c1 f(x/x0) + c3/(x0 − x)²] in F/m (eq. 11 with eq. 13)."""
    p = model.nondim
    prm = model.params
    x = np.asarray(x_m, dtype=float)
    N = prm.fingers_per_side * prm.force_factor
    return prm.permittivity_F_per_m * N * (p.c4 + p.c1 * f(x / p.x0_m, p.c5, p.c6)
                                          + p.c3_m2 / (p.x0_m - x) ** 2)
