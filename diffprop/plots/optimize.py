"""Figures of ``diffprop optimize``: the radial distributions before and after, and the history
of the objective and the worst constraint. Bare :class:`matplotlib.figure.Figure` (Agg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from diffprop.io.output import atomic_savefig

_COLUMNS = (("P_D", "P/D"), ("c_D", "c/D"), ("skew_deg", "skew (deg)"), ("t_D", "t/D"),
            ("f_c", "f/c"))


def plot_distributions(before, after, path: str | Path, title: str = "") -> Path:
    """Pitch, chord, skew, thickness and camber vs r/R of two propellers (their tables)."""
    fig = Figure(figsize=(12.0, 6.5), layout="constrained")
    axes = fig.subplots(2, 3).ravel()
    for ax, (col, label) in zip(axes, _COLUMNS, strict=False):
        for prop, name, style in ((before, "start", "--"), (after, "optimised", "-")):
            t = prop.table
            ax.plot(np.asarray(t.r_R), np.asarray(getattr(t, col)), style, marker="o",
                    markersize=2.5, label=name)
        ax.set_xlabel("r/R")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend()
    axes[-1].set_visible(False)
    if title:
        fig.suptitle(title)
    return atomic_savefig(fig, path, dpi=110)


def plot_history(history: list[dict], path: str | Path, title: str = "") -> Path:
    """Objective and worst constraint value (g >= 0 feasible) vs iteration."""
    fig = Figure(figsize=(10.0, 4.0), layout="constrained")
    ax_f, ax_g = fig.subplots(1, 2)
    it = [h["iteration"] for h in history]
    ax_f.plot(it, [h["objective"] for h in history], marker="o")
    ax_f.set_xlabel("iteration")
    ax_f.set_ylabel("objective sum w PD / PD_start")
    ax_g.plot(it, [h["worst_constraint"] for h in history], marker="o", color="C3")
    ax_g.axhline(0.0, color="k", lw=0.8)
    ax_g.set_xlabel("iteration")
    ax_g.set_ylabel("worst constraint g (>= 0 feasible)")
    for ax in (ax_f, ax_g):
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    return atomic_savefig(fig, path, dpi=110)


__all__ = ["plot_distributions", "plot_history"]
