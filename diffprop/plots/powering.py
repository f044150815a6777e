"""Figure: the powering curves vs speed for every condition (the paper's Fig. 11 layout).

Four panels: thrust T and torque Q; shaft speed; efficiencies eta_O, eta_B, eta_D (and
eta_R); powers PE, PD, PB. One colour per condition, one line style per quantity. A bare
:class:`matplotlib.figure.Figure` (Agg, no pyplot state).
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from diffprop.io.output import atomic_savefig


def plot_powering(rows: list[dict], path: str | Path, title: str = "") -> Path:
    """``rows``: dicts with the ``power.csv`` columns (condition, V_kn, T_kN, Q_kNm, rpm,
    eta_O, eta_R, eta_B, eta_D, PE_kW, PD_kW, PB_kW)."""
    fig = Figure(figsize=(11.0, 7.5), layout="constrained")
    (ax_tq, ax_n), (ax_eta, ax_p) = fig.subplots(2, 2)
    ax_q = ax_tq.twinx()
    conditions = list(dict.fromkeys(r["condition"] for r in rows))
    for i, cond in enumerate(conditions):
        pts = sorted((r for r in rows if r["condition"] == cond), key=lambda r: r["V_kn"])
        v = [r["V_kn"] for r in pts]
        c = f"C{i}"
        mark = dict(marker="o", markersize=3)
        ax_tq.plot(v, [r["T_kN"] for r in pts], color=c, label=f"{cond}: T", **mark)
        ax_q.plot(v, [r["Q_kNm"] for r in pts], color=c, linestyle="--",
                  label=f"{cond}: Q", **mark)
        ax_n.plot(v, [r["rpm"] for r in pts], color=c, label=cond, **mark)
        for key, style in (("eta_O", ":"), ("eta_B", "-"), ("eta_D", "--"), ("eta_R", "-.")):
            ax_eta.plot(v, [r[key] for r in pts], color=c, linestyle=style,
                        label=f"{cond}: {key}", **mark)
        for key, style in (("PE_kW", ":"), ("PD_kW", "-"), ("PB_kW", "--")):
            ax_p.plot(v, [r[key] for r in pts], color=c, linestyle=style,
                      label=f"{cond}: {key[:2]}", **mark)
    ax_tq.set_ylabel("thrust T (kN), solid")
    ax_q.set_ylabel("torque Q (kN m), dashed")
    ax_n.set_ylabel("shaft speed (rpm)")
    ax_eta.set_ylabel("efficiency")
    ax_p.set_ylabel("power (kW)")
    lines, labels = ax_tq.get_legend_handles_labels()
    lines2, labels2 = ax_q.get_legend_handles_labels()
    ax_tq.legend(lines + lines2, labels + labels2, fontsize=7)
    for ax in (ax_tq, ax_n, ax_eta, ax_p):
        ax.set_xlabel("speed V (kn)")
        ax.grid(True, alpha=0.3)
    for ax in (ax_n, ax_eta, ax_p):
        ax.legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return atomic_savefig(fig, path, dpi=120)


__all__ = ["plot_powering"]
