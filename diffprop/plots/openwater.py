"""Figures of the open-water stage: the open-water diagram and chordwise Cp (paper Fig. 9)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from diffprop.io.output import atomic_savefig


def plot_open_water(curve, path: str | Path, measured: dict | None = None,
                    title: str = "") -> Path:
    """KT, 10 KQ and eta vs J (viscous-corrected solid, inviscid dotted; measured markers)."""
    fig = Figure(figsize=(7.0, 5.0), layout="constrained")
    ax = fig.subplots()
    j = np.asarray(curve.advance_ratio)
    ax.plot(j, curve.thrust_coefficient, "C0-o", ms=3, label="KT")
    ax.plot(j, 10 * np.asarray(curve.torque_coefficient), "C1-o", ms=3, label="10 KQ")
    ax.plot(j, curve.efficiency, "C2-o", ms=3, label="eta_0")
    ax.plot(j, curve.thrust_coefficient_inviscid, "C0:", label="KT inviscid")
    ax.plot(j, 10 * np.asarray(curve.torque_coefficient_inviscid), "C1:", label="10 KQ inviscid")
    if measured:
        mj = measured["J"]
        ax.plot(mj, measured["KT"], "C0s", mfc="none", label="KT measured")
        ax.plot(mj, measured["10KQ"], "C1s", mfc="none", label="10 KQ measured")
        if "eta" in measured:
            ax.plot(mj, measured["eta"], "C2s", mfc="none", label="eta measured")
    ax.set_xlabel("advance ratio J = V_A / (n D)")
    ax.set_ylabel("KT, 10 KQ, eta_0")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    if title:
        ax.set_title(title)
    return atomic_savefig(fig, path, dpi=130)


def plot_chordwise_cp(sections: list[dict], path: str | Path, title: str = "") -> Path:
    """-Cp vs x/c on face and back; ``sections``: dicts with J, x_c_face, cp_face, x_c_back,
    cp_back (Cp normalised by n^2 D^2, as in paper Fig. 9)."""
    fig = Figure(figsize=(7.0, 4.5), layout="constrained")
    ax = fig.subplots()
    for k, s in enumerate(sections):
        c = f"C{k % 10}"
        ax.plot(s["x_c_back"], -np.asarray(s["cp_back"]), c + "-", label=f"J = {s['J']:.3g} back")
        ax.plot(s["x_c_face"], -np.asarray(s["cp_face"]), c + "--", label=f"J = {s['J']:.3g} face")
    ax.set_xlabel("x / c (from the leading edge)")
    ax.set_ylabel("-Cp = -(p - p0) / (0.5 rho n^2 D^2)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title(title or "chordwise pressure at r/R = 0.7")
    return atomic_savefig(fig, path, dpi=130)
