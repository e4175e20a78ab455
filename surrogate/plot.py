"""Figures like the paper's Figs. 6 and 7 (matplotlib is imported only here).

Fig. 6: restoring force F = Kx + Γx³ versus displacement, (a) per θ at 300 K and (b) per T at θ = 0:
FEM points from the campaign's ``forces.csv``, the surrogate's lines, the reference's dashed lines.
Fig. 7: (a) K and (b) Γ versus θ at 240, 300 and 360 K: FEM points from ``stiffness.csv``, fitted lines,
published (reference) lines beside them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from surrogate.base import StiffnessSurrogate
from surrogate.campaign import Campaign

FIG6_THETA_DEG = (-2.0, -1.0, 0.0, 1.0, 2.0)
FIG_TEMPERATURE_K = (240.0, 300.0, 360.0)
DISPLACEMENT_M = np.linspace(0.0, 30e-6, 61)


def _nearest(values: np.ndarray, target: float) -> float:
    unique = np.unique(values)
    return float(unique[np.argmin(np.abs(unique - target))])


def _clip(surrogate: StiffnessSurrogate, name: str, values: tuple[float, ...]) -> list[float]:
    lo, hi = surrogate.domain[name]
    return [v for v in values if lo - 1e-9 <= v <= hi + 1e-9]


def force_displacement_plot(surrogate: StiffnessSurrogate, reference: StiffnessSurrogate,
                            campaign: Campaign | None, path: Path) -> Path:
    """Draw Fig. 6 to `path` (PNG); FEM points only if `campaign` has a force table."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    forces = campaign.forces if campaign is not None else None
    panels = ((axes[0], [(t, 300.0) for t in _clip(surrogate, "theta_deg", FIG6_THETA_DEG)], "θ = {:+.2f}°"),
              (axes[1], [(0.0, T) for T in _clip(surrogate, "temperature_K", FIG_TEMPERATURE_K)], "T = {:.0f} K"))
    for ax, cases, label in panels:
        for k, (theta, temp) in enumerate(cases):
            color = f"C{k}"
            if forces is not None:
                theta = _nearest(forces["theta_deg"], theta)
                temp = _nearest(forces["temperature_K"], temp)
                rows = (forces["theta_deg"] == theta) & (forces["temperature_K"] == temp)
                ax.plot(forces["displacement_m"][rows] * 1e6, forces["force_N"][rows] * 1e3, "o", color=color,
                        ms=4, label=f"FEM, {label.format(theta if ax is axes[0] else temp)}")
            for model, style in ((surrogate, "-"), (reference, "--")):
                v = model.evaluate(theta, temp, extrapolate=True)
                force = float(v.K_N_per_m) * DISPLACEMENT_M + float(v.Gamma_N_per_m3) * DISPLACEMENT_M ** 3
                ax.plot(DISPLACEMENT_M * 1e6, force * 1e3, style, color=color, lw=1.2,
                        label=f"{model.ref}" if k == 0 else None)
        ax.set_xlabel("displacement x [µm]")
        ax.set_ylabel("restoring force F [mN]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_title("(a) per θ at T = 300 K")
    axes[1].set_title("(b) per T at θ = 0°")
    fig.suptitle(f"Force–displacement: {surrogate.ref} (lines), {reference.ref} (dashed)")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def stiffness_plot(surrogate: StiffnessSurrogate, reference: StiffnessSurrogate,
                   campaign: Campaign | None, path: Path) -> Path:
    """Draw Fig. 7 to `path` (PNG): K and Γ versus θ at three temperatures (top), and their relative
    difference from the reference in % (bottom; FEM points too)."""
    import matplotlib.pyplot as plt

    lo, hi = surrogate.domain["theta_deg"]
    theta = np.linspace(lo, hi, 201)
    fig, grid = plt.subplots(2, 2, figsize=(11, 7.5), constrained_layout=True, sharex=True,
                             gridspec_kw={"height_ratios": [2, 1]})
    axes, diff_axes = grid[0], grid[1]
    table = campaign.stiffness if campaign is not None else None
    for k, temp in enumerate(_clip(surrogate, "temperature_K", FIG_TEMPERATURE_K)):
        color = f"C{k}"
        ours = surrogate.evaluate(theta, temp)
        theirs = reference.evaluate(theta, temp, extrapolate=True)
        for ax, dax, key, scale in ((axes[0], diff_axes[0], "K_N_per_m", 1.0),
                                    (axes[1], diff_axes[1], "Gamma_N_per_m3", 1e-10)):
            if table is not None:
                t_near = _nearest(table["temperature_K"], temp)
                rows = table["temperature_K"] == t_near
                ax.plot(table["theta_deg"][rows], table[key][rows] * scale, "o", ms=3, color=color,
                        label=f"FEM, T = {t_near:.0f} K")
                published = getattr(reference.evaluate(table["theta_deg"][rows], t_near, extrapolate=True), key)
                dax.plot(table["theta_deg"][rows], 100 * (table[key][rows] / published - 1), "o", ms=3, color=color)
            ax.plot(theta, getattr(ours, key) * scale, "-", color=color, label=f"{surrogate.ref}, {temp:.0f} K")
            ax.plot(theta, getattr(theirs, key) * scale, "--", color=color, label=f"{reference.ref}, {temp:.0f} K")
            dax.plot(theta, 100 * (getattr(ours, key) / getattr(theirs, key) - 1), "-", color=color,
                     label=f"{temp:.0f} K")
    axes[0].set_ylabel("K [N/m]")
    axes[1].set_ylabel("Γ [10¹⁰ N/m³]")
    for ax, title in zip(axes, ("(a) linear stiffness", "(b) cubic stiffness")):
        ax.set_title(title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for dax, symbol in zip(diff_axes, ("K", "Γ")):
        dax.set_xlabel("inclination θ [deg]")
        dax.set_ylabel(f"{symbol} / {symbol}[{reference.ref}] − 1 [%]")
        dax.axhline(0.0, color="k", lw=0.6)
        dax.grid(alpha=0.3)
        dax.legend(fontsize=7)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
