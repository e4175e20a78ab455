"""Figures of the averaging analysis: frequency responses (Figs. 11, 14, 16–18) and transition sets
(Figs. 12, 13, 15). Drawing only; the data come from :mod:`dynamics.continuation` and
:mod:`dynamics.transition`. matplotlib is imported lazily so ``import dynamics`` stays light."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

__all__ = ["response_plot", "save_figure", "transition_sets_by_theta_plot", "transition_sets_plot"]


def save_figure(fig: Any, path: str | Path) -> Path:
    """Save a matplotlib figure (PNG by suffix) and close it; returns the path."""
    import matplotlib.pyplot as plt

    path = Path(path)
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path


def response_plot(response: Any, sweeps: Sequence[Any] = (), title: str | None = None) -> Any:
    """Drive and sense amplitude (µm) versus Ω: stable branches solid, unstable dashed, folds as
    circles, the pull-in amplitude as a dotted line, RK sweep stations as markers."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    with_sense = all(b.z.shape[1] == 4 for b in response.branches)
    fig, axes = plt.subplots(1, 2 if with_sense else 1, figsize=(10, 4) if with_sense else (5.5, 4),
                             sharex=True, squeeze=False)
    axes = list(axes[0]) + ([] if with_sense else [None])
    x0_um = response.x0_m * 1e6
    for k, b in enumerate(response.branches):
        for ax, A in zip(axes, (b.A_d, b.A_s)):
            if ax is None:
                continue
            y = A * x0_um
            for mask, style in ((b.stable, "-"), (~b.stable, "--")):
                grown = mask.copy()              # one point of overlap joins stable and unstable runs
                grown[1:] |= mask[:-1]
                grown[:-1] |= mask[1:]
                yy = np.where(grown, y, np.nan)
                ax.plot(b.Omega, yy, style, color=f"C{k}", lw=1.5,
                        label=f"branch {k} ({'stable' if style == '-' else 'unstable'})")
    for f in response.folds:
        axes[0].plot(f.Omega, np.hypot(*f.z[:2]) * x0_um, "ko", ms=4)
        if with_sense:
            axes[1].plot(f.Omega, np.hypot(*f.z[2:]) * x0_um, "ko", ms=4)
    markers = {"up": ">", "down": "<"}
    for s in sweeps:
        axes[0].plot(s.Omega, s.A_d_m * 1e6, markers.get(s.direction, "x"), ms=3, color="0.3",
                     label=f"RK sweep {s.direction}")
        if with_sense:
            axes[1].plot(s.Omega, s.A_s_m * 1e6, markers.get(s.direction, "x"), ms=3, color="0.3")
    axes[0].axhline(response.amplitude_limit * x0_um, ls=":", color="r", label="pull-in X_p")
    axes[0].set_ylabel("drive amplitude A_d (µm)")
    if with_sense:
        axes[1].set_ylabel("sense amplitude A_s (µm)")
    for ax in axes[:2 if with_sense else 1]:
        ax.set_xlabel("Ω = ω/ω_x")
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    axes[0].legend(uniq.values(), uniq.keys(), fontsize=7)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def transition_sets_plot(sets: Any, title: str | None = None, points: Sequence[tuple[float, float, str]] = ()
                         ) -> Any:
    """Transition sets B, H, DL in the V_D–V_A plane (V), with optional labelled points."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    styles = {"H": ("C0", "-"), "B": ("C1", "--"), "DL": ("C2", "-.")}
    for curve in sets.curves:
        color, ls = styles.get(curve.kind, ("k", ":"))
        ax.plot(curve.vd_V, curve.va_V, ls, color=color, label=curve.kind)
    for vd, va, label in points:
        ax.plot(vd, va, "k.", ms=6)
        ax.annotate(label, (vd, va), textcoords="offset points", xytext=(4, 4))
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    ax.legend(uniq.values(), uniq.keys())
    ax.set_xlabel("V_D (V)")
    ax.set_ylabel("V_A (V)")
    ax.grid(alpha=0.3)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    return fig


def transition_sets_by_theta_plot(sets_list: Sequence[Any], title: str | None = None) -> Any:
    """Fig. 15: the sets H, B, DL of several inclinations in one V_D–V_A panel per set."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    kinds = ("H", "B", "DL")
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharex=True, sharey=True)
    for k, sets in enumerate(sorted(sets_list, key=lambda s: s.theta_deg)):
        for ax, kind in zip(axes, kinds):
            for curve in sets.curves:
                if curve.kind == kind:
                    ax.plot(curve.vd_V, curve.va_V, color=f"C{k}", label=f"θ = {sets.theta_deg:+g}°")
    for ax, kind in zip(axes, kinds):
        ax.set_title(f"set {kind}")
        ax.set_xlabel("V_D (V)")
        ax.grid(alpha=0.3)
        handles, labels = ax.get_legend_handles_labels()
        uniq = dict(zip(labels, handles))
        ax.legend(uniq.values(), uniq.keys(), fontsize=8)
    axes[0].set_ylabel("V_A (V)")
    axes[0].set_ylim(0, 60)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
