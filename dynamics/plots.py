"""Matplotlib figures of the dynamics results (plotting only: every function takes computed data).

Figures: `potential_plot` (Fig. 8), `pull_in_plot` (Fig. 9), `taylor_error_plot` (Fig. 10),
`sweep_plot` (RK4 amplitude–frequency curves). Each returns a matplotlib Figure; `save_figure` writes it.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from dynamics.pullin import PullInMap
    from dynamics.timedomain import SweepResponse

__all__ = ["potential_plot", "pull_in_plot", "taylor_error_plot", "sweep_plot", "save_figure"]


def _figure(ncols: int, width: float = 5.0, height: float = 3.8) -> tuple["Figure", Any]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width * ncols, height), layout="constrained")
    axes = fig.subplots(1, ncols, squeeze=False)[0]
    return fig, axes


def potential_plot(panels: Sequence[Mapping[str, Any]]) -> "Figure":
    """Fig. 8: V_C(X) curves. Each panel: {"title", "X", "curves": [(label, V_C array)], "zoom": (lo, hi)}.

    Each panel is drawn over the full X range and, to its right, zoomed on the barrier near X = 1.
    """
    fig, axes = _figure(2 * len(panels), width=4.2)
    for k, panel in enumerate(panels):
        X = np.asarray(panel["X"])
        for ax, zoom in ((axes[2 * k], None), (axes[2 * k + 1], panel.get("zoom"))):
            for label, V in panel["curves"]:
                ax.plot(X, V, label=label)
            if zoom is not None:
                lo, hi = zoom
                sel = (X >= lo) & (X <= hi)
                vals = np.concatenate([np.asarray(V)[sel] for _, V in panel["curves"]])
                ax.set_xlim(lo, hi)
                ax.set_ylim(vals.min() - 0.02, vals.max() + 0.02)
                ax.set_title(f"{panel['title']} (barrier)")
            else:
                ax.set_ylim(-0.05, 1.0)
                ax.set_title(panel["title"])
            ax.set_xlabel("X = x/x0")
            ax.set_ylabel("V_C (energy / K x0²)")
            ax.grid(alpha=0.3)
        axes[2 * k].legend(fontsize=8)
    return fig


def pull_in_plot(by_vd: "PullInMap", by_theta: "PullInMap",
                 by_vd_frozen: "PullInMap | None" = None, by_theta_frozen: "PullInMap | None" = None) -> "Figure":
    """Fig. 9: X_p vs V_D (one curve per θ) and X_p vs θ (one curve per V_D); dashed: stiffness frozen."""
    fig, (ax1, ax2) = _figure(2)
    for i, th in enumerate(by_vd.theta_deg):
        line, = ax1.plot(by_vd.vd_V, by_vd.X_p[i], label=f"θ = {th:g}°")
        if by_vd_frozen is not None:
            ax1.plot(by_vd_frozen.vd_V, by_vd_frozen.X_p[i], "--", color=line.get_color())
    for j, vd in enumerate(by_theta.vd_V):
        line, = ax2.plot(by_theta.theta_deg, by_theta.X_p[:, j], label=f"V_D = {vd:g} V")
        if by_theta_frozen is not None:
            ax2.plot(by_theta_frozen.theta_deg, by_theta_frozen.X_p[:, j], "--", color=line.get_color())
    ax1.set_xlabel("V_D [V]")
    ax2.set_xlabel("θ [deg]")
    for ax in (ax1, ax2):
        ax.set_ylabel("pull-in boundary amplitude X_p")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    if by_vd_frozen is not None or by_theta_frozen is not None:
        ax2.set_title("solid: K, Γ at θ; dashed: K, Γ frozen at θ = 0", fontsize=9)
    return fig


def taylor_error_plot(X: np.ndarray, errors: Sequence[tuple[str, np.ndarray]]) -> "Figure":
    """Fig. 10: relative error (Taylor − exact)/exact of the sextic f(X), in percent."""
    fig, (ax,) = _figure(1)
    for label, err in errors:
        ax.plot(X, 100.0 * np.asarray(err), label=label)
    ax.axhline(3.0, color="k", lw=0.8, ls=":")
    ax.axhline(-3.0, color="k", lw=0.8, ls=":")
    ax.set_xlabel("X = x/x0")
    ax.set_ylabel("relative error of Taylor f(X) [%]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def sweep_plot(sweeps: Sequence["SweepResponse"], labels: Sequence[str] | None = None,
               title: str | None = None) -> "Figure":
    """Drive and sense first-harmonic amplitudes [µm] vs Ω for stepped sweeps (up ▲ / down ▼)."""
    fig, (ax1, ax2) = _figure(2)
    for k, sw in enumerate(sweeps):
        marker = "^" if sw.direction == "up" else "v"
        label = labels[k] if labels is not None else sw.direction
        ax1.plot(sw.Omega, 1e6 * sw.A_d_m, marker=marker, ms=3, lw=0.8, label=label)
        ax2.plot(sw.Omega, 1e6 * sw.A_s_m, marker=marker, ms=3, lw=0.8, label=label)
        if sw.pulled_in and sw.pull_in_Omega is not None:
            for ax in (ax1, ax2):
                ax.axvline(sw.pull_in_Omega, color="r", lw=0.8, ls="--")
    ax1.set_ylabel("drive amplitude A_d [µm]")
    ax2.set_ylabel("sense amplitude A_s [µm]")
    for ax in (ax1, ax2):
        ax.set_xlabel("Ω = ω/ω_x")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


def save_figure(fig: "Figure", path: str | Path, dpi: int = 130) -> Path:
    """Write `fig` to `path` (format from the suffix); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path
