"""Figure: design sensitivities along the radius, one panel per variable family.

Each panel shows dKT, 10 dKQ and deta against the control point's r/R (the derivative with
respect to that control-point offset, in the family's unit); with several advance ratios each
J gets its own line style. Bare :class:`matplotlib.figure.Figure` (Agg, no pyplot state).
"""

from __future__ import annotations

import math
from pathlib import Path

from matplotlib.figure import Figure

from diffprop.design.parameterisation import FAMILY_UNIT
from diffprop.io.output import atomic_savefig

CURVES = (("dKT", 1.0, "dKT", "C0"), ("dKQ", 10.0, "10 dKQ", "C3"), ("deta", 1.0, "deta", "C2"))
LINESTYLES = ("-", "--", ":", "-.")


def plot_sensitivity(rows: list[dict], path: str | Path, title: str = "") -> Path:
    """``rows``: dicts with family, r_R, dKT, dKQ, deta and optionally J (sensitivity.csv)."""
    families = list(dict.fromkeys(r["family"] for r in rows))
    js = list(dict.fromkeys(r.get("J") for r in rows))
    ncols = {1: 1, 2: 2, 4: 2}.get(len(families), 3)
    nrows = math.ceil(len(families) / ncols)
    fig = Figure(figsize=(4.2 * ncols, 3.4 * nrows + 0.4), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax, family in zip(axes, families, strict=False):
        for jk, j in enumerate(js):
            pts = sorted((r for r in rows if r["family"] == family and r.get("J") == j),
                         key=lambda r: r["r_R"])
            radius = [r["r_R"] for r in pts]
            for key, factor, label, colour in CURVES:
                ax.plot(radius, [factor * r[key] for r in pts], color=colour, marker="o",
                        markersize=3, linestyle=LINESTYLES[jk % len(LINESTYLES)],
                        label=label + (f" (J = {j:g})" if j is not None and len(js) > 1 else ""))
        ax.axhline(0.0, color="0.5", linewidth=0.6)
        ax.set_title(family)
        ax.set_xlabel("control point r/R")
        ax.set_ylabel(f"derivative per {FAMILY_UNIT.get(family, 'unit')}")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes[len(families):]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title)
    return atomic_savefig(fig, path, dpi=120)
