"""Figure: total resistance RT and effective power PE vs speed for every condition.

Estimates are solid lines, given curves (e.g. the paper's Tables 2-3) dashed with markers.
Uses a bare :class:`matplotlib.figure.Figure` (Agg rendering, no pyplot state, no display).
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from diffprop.io.output import atomic_savefig


def plot_resistance(rows: list[dict], path: str | Path, title: str = "") -> Path:
    """``rows``: dicts with condition, V_kn, RT_kN, PE_kW, source (as in resistance.csv)."""
    fig = Figure(figsize=(10.0, 4.2), layout="constrained")
    ax_rt, ax_pe = fig.subplots(1, 2)
    series: dict[tuple[str, str], list[dict]] = {}
    for row in rows:
        series.setdefault((row["condition"], row["source"]), []).append(row)
    conditions = sorted({c for c, _ in series})
    colours = {c: f"C{i}" for i, c in enumerate(conditions)}
    for (condition, source), pts in sorted(series.items()):
        pts = sorted(pts, key=lambda r: r["V_kn"])
        v = [r["V_kn"] for r in pts]
        kind = source.split(" (")[0]      # "given (wave estimate not valid: ...)" -> "given"
        style = dict(color=colours[condition], label=f"{condition} ({kind})")
        if kind == "given":
            style.update(linestyle="--", marker="o", markersize=3)
        for ax, key in ((ax_rt, "RT_kN"), (ax_pe, "PE_kW")):
            ax.plot(v, [r[key] for r in pts], **style)
    ax_rt.set_ylabel("total resistance RT (kN)")
    ax_pe.set_ylabel("effective power PE (kW)")
    for ax in (ax_rt, ax_pe):
        ax.set_xlabel("speed V (kn)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return atomic_savefig(fig, path, dpi=120)
