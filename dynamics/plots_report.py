"""Figures of the performance analysis and the report (Figs. 13, 16–24 and the design window).

Drawing only: data come from :mod:`dynamics.performance`, :mod:`dynamics.temperature`,
:mod:`dynamics.design_window` and :mod:`dynamics.continuation`. matplotlib is imported inside each
function (Agg backend) so ``import dynamics`` stays light.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

__all__ = ["save_png", "responses_plot", "sensitivity_fit_plot", "metric_panels_plot",
           "temperature_response_plot", "design_window_plot"]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def save_png(fig: Any, path: str | Path, dpi: int = 120) -> Path:
    """Save `fig` as PNG (parents created) and close it; returns the path."""
    plt = _plt()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path


def responses_plot(panels: Sequence[tuple[str, Sequence[tuple[str, Any]]]], *, sense: bool = True,
                   x: str = "Omega", suptitle: str | None = None) -> Any:
    """Frequency-response curves, one row per panel: drive (and sense) amplitude in µm.

    Each panel is ``(title, [(label, FrequencyResponse), ...])``; stable parts solid, unstable dashed,
    folds as black dots, each response's pull-in amplitude X_p·x0 dotted. ``x="sigma"`` plots versus
    the detuning σ = Ω² − 1 (bifurcation-diagram projection, Fig. 13).
    """
    plt = _plt()
    ncol = 2 if sense else 1
    fig, axes = plt.subplots(len(panels), ncol, figsize=(5.2 * ncol, 3.4 * len(panels)), squeeze=False)
    for row, (title, responses) in enumerate(panels):
        for k, (label, resp) in enumerate(responses):
            x0_um = resp.x0_m * 1e6
            for b in resp.branches:
                xs = b.Omega if x == "Omega" else b.sigma
                for col, A in enumerate((b.A_d, b.A_s)[:ncol]):
                    y = A * x0_um
                    axes[row, col].plot(xs, np.where(b.stable, y, np.nan), "-", color=f"C{k}", lw=1.4,
                                        label=label)
                    axes[row, col].plot(xs, np.where(~b.stable, y, np.nan), "--", color=f"C{k}", lw=1.0)
            for f in resp.folds:
                if f.kind == "drive":
                    xf = f.Omega if x == "Omega" else f.sigma
                    axes[row, 0].plot(xf, np.hypot(*f.z[:2]) * x0_um, "k.", ms=5)
            axes[row, 0].axhline(resp.amplitude_limit * x0_um, ls=":", color=f"C{k}", lw=0.8)
        for col in range(ncol):
            ax = axes[row, col]
            ax.set_xlabel("Ω = ω/ω_x" if x == "Omega" else "σ = Ω² − 1")
            ax.set_ylabel(("drive A_d", "sense A_s")[col] + " (µm)")
            ax.grid(alpha=0.3)
            handles, labels = ax.get_legend_handles_labels()
            uniq = dict(zip(labels, handles))
            if uniq:
                ax.legend(uniq.values(), uniq.keys(), fontsize=7)
        axes[row, 0].set_title(title, fontsize=9)
    if suptitle:
        fig.suptitle(suptitle, fontsize=10)
    fig.tight_layout()
    return fig


def sensitivity_fit_plot(results: Sequence[Any], suptitle: str | None = None) -> Any:
    """Fig. 19: A_s versus ω_z (points) and the least-squares line S·ω_z through the origin."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for k, r in enumerate(results):
        w = r.omega_z_rad_per_s
        ax.plot(w, r.A_s_m * 1e6, "o", color=f"C{k}", ms=4,
                label=f"θ = {r.theta_deg:g}°, V_E = {r.vd_V:g} V (slow flow)")
        if r.S_m_per_rad_s is not None:
            ax.plot(w, r.S_m_per_rad_s * w * 1e6, "-", color=f"C{k}", lw=1,
                    label=f"S = {r.S_m_per_rad_s * 1e9:.2f} nm/(rad/s), δ_NL = {100 * r.nonlinearity:.2f} %")
    ax.set_xlabel("ω_z (rad/s)")
    ax.set_ylabel("sense amplitude A_s (µm)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    if suptitle:
        ax.set_title(suptitle, fontsize=9)
    fig.tight_layout()
    return fig


def metric_panels_plot(panels: Sequence[Mapping[str, Any]], suptitle: str | None = None) -> Any:
    """Generic line panels: each ``{"x": array, "series": {label: y}, "xlabel", "ylabel", "title"}``."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(panels), figsize=(5.0 * len(panels), 3.8), squeeze=False)
    for ax, panel in zip(axes[0], panels):
        for k, (label, y) in enumerate(panel["series"].items()):
            ax.plot(panel["x"], y, "o-", color=f"C{k}", ms=3, lw=1.2, label=label)
        ax.set_xlabel(panel["xlabel"])
        ax.set_ylabel(panel["ylabel"])
        ax.set_title(panel.get("title", ""), fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    if suptitle:
        fig.suptitle(suptitle, fontsize=10)
    fig.tight_layout()
    return fig


def temperature_response_plot(curves: Sequence[tuple[float, np.ndarray, np.ndarray]], f_work_Hz: float,
                              title: str | None = None) -> Any:
    """Fig. 22: sense amplitude (µm) versus drive frequency (Hz) per temperature; the 300 K working
    frequency as a vertical line. ``curves``: (T_K, f_Hz, A_s_m)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    for k, (T, f, a) in enumerate(curves):
        ax.plot(f, a * 1e6, "-", color=f"C{k}", label=f"T = {T:g} K")
    ax.axvline(f_work_Hz, color="k", ls=":", lw=1, label=f"working frequency {f_work_Hz:.1f} Hz")
    ax.set_xlabel("drive frequency (Hz)")
    ax.set_ylabel("sense amplitude A_s (µm)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


def design_window_plot(window: Any, check: Any | None = None) -> Any:
    """The design window on the V_D–V_A plane: worst-case S (colour) on feasible grid points, the
    nominal-chip boundary and the spread boundary, the best point, spot checks (o inside, x outside)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 5))
    VD, VA = np.meshgrid(window.vd_V, window.va_V, indexing="ij")
    S = window.worst_S_m_per_rad_s * 1e9
    if np.isfinite(S).any():
        pcm = ax.pcolormesh(VD, VA, np.ma.masked_invalid(S), shading="nearest", cmap="viridis", alpha=0.85)
        fig.colorbar(pcm, ax=ax, label="worst-case S (nm per rad/s)")
    for field, color, label in (("nominal_feasible", "C1", "nominal chip, 300 K"),
                                ("feasible", "w", "every chip, every T")):
        F = getattr(window, field).astype(float)
        if 0 < F.sum() < F.size:
            ax.contour(VD, VA, F, levels=[0.5], colors=[color], linewidths=2)
            ax.plot([], [], color=color, lw=2, label=f"A∪B boundary: {label}")
    ax.plot(VD[~window.feasible], VA[~window.feasible], "s", color="0.6", ms=4, label="outside (C/D)")
    if window.best_vd_V is not None:
        ax.plot(window.best_vd_V, window.best_va_V, "*", color="r", ms=14, label="max worst-case S")
    if check is not None:
        for p in check.inside:
            ax.plot(p["vd_V"], p["va_V"], "o", mfc="none", mec="lime" if p["passed"] else "r", ms=7)
        for p in check.outside:
            ax.plot(p["vd_V"], p["va_V"], "x", color="k" if p["passed"] else "r", ms=8)
        ax.plot([], [], "o", mfc="none", mec="lime", label="spot check inside (A/B)")
        ax.plot([], [], "x", color="k", label="spot check outside (fails)")
    th = window.theta_deg
    ax.set_title(f"θ = {window.theta_nominal_deg:g}° (samples {th.min():g}…{th.max():g}°), "
                 f"T = {window.temperatures_K.min():g}…{window.temperatures_K.max():g} K, {window.surrogate}",
                 fontsize=8)
    ax.set_xlabel("V_D (V)")
    ax.set_ylabel("V_A (V)")
    ax.legend(fontsize=6, loc="upper right", framealpha=0.8)
    fig.tight_layout()
    return fig
