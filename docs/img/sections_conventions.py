"""Draw docs/img/sections_conventions.png: section conventions, TE closing, radial rules.

Run: ``python docs/img/sections_conventions.py`` (writes next to this script).
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import jax.numpy as jnp  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from diffprop.geometry import radial, sections  # noqa: E402
from diffprop.io.propeller import load_propeller  # noqa: E402


def main() -> Path:
    x = 0.5 * (1 - np.cos(np.linspace(0, np.pi, 201)))
    t_c, f_c = 0.12, 0.06
    face, back = (np.asarray(a) for a in sections.section_coordinates(x, t_c, f_c))
    y_c, _ = sections.meanline_shape(x, "a=0.8")
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), gridspec_kw={"width_ratios": [2.2, 1, 1.6]})

    ax = axes[0]
    ax.plot(back[:, 0], back[:, 1], "C3", label="back (suction side, y > 0)")
    ax.plot(face[:, 0], face[:, 1], "C0", label="face (pressure side)")
    ax.plot(x, f_c * np.asarray(y_c), "k--", lw=0.8, label="mean line y_c = f_c Y(x)")
    ax.plot([0, 1], [0, 0], "k:", lw=0.8, label="nose-tail line (pitch reference)")
    k = 90
    ax.plot([face[k, 0], back[k, 0]], [face[k, 1], back[k, 1]], "g-", lw=1.5,
            label="thickness, normal to the mean line")
    ax.annotate("LE (x=0)", (0, 0), (0.03, 0.05), arrowprops={"arrowstyle": "->"})
    ax.annotate("TE (x=1)", (1, 0), (0.85, 0.06), arrowprops={"arrowstyle": "->"})
    ax.set_ylim(-0.12, 0.2)
    ax.set_xlabel("x / c from the leading edge")
    ax.set_ylabel("y / c, positive toward the back (y exaggerated)")
    ax.set_title(f"NACA 66 (mod) + a=0.8, t/c = {t_c}, f/c = {f_c}")
    ax.legend(fontsize=7, loc="lower center", ncol=2)

    ax = axes[1]
    xt = np.linspace(0.8, 1.0, 201)
    for te, style in (("keep", "C1--"), ("close", "C2-")):
        ax.plot(xt, np.asarray(sections.thickness_shape(xt, "naca66mod", trailing_edge=te)),
                style, label=f"trailing_edge='{te}'")
    ax.axvline(sections.TE_CLOSE_START, color="0.6", lw=0.8)
    ax.set_xlabel("x / c")
    ax.set_ylabel("t / t_max")
    ax.set_title("TE rule: -0.0666 ((x-0.9)/0.1)^2")
    ax.legend(fontsize=7)

    ax = axes[2]
    for name, color in (("dtmb4119", "C0"), ("hsp5", "C3")):
        prop = load_propeller(name)
        hub = float(prop.hub_radius_ratio)
        zero_tip = radial.has_zero_tip_chord(prop.table)
        r = jnp.linspace(hub, 1.0, 801)
        t = radial.interpolate_table(prop.table, r, hub_radius_ratio=hub,
                                     zero_tip_chord=zero_tip)
        ax.plot(np.asarray(r), np.asarray(t.c_D), color, label=f"{prop.name} c/D")
        ax.plot(np.asarray(prop.table.r_R), np.asarray(prop.table.c_D), color + "o", ms=3)
        if hub < float(prop.table.r_R[0]):
            ax.axvspan(hub, float(prop.table.r_R[0]), color=color, alpha=0.12,
                       label=f"{prop.name} hub gap (continued C1)")
    ax.set_xlabel("r / R")
    ax.set_ylabel("c / D")
    ax.set_title("pchip; c/sqrt(1-r/R) at a zero tip chord")
    ax.legend(fontsize=7)
    fig.tight_layout()
    out = Path(__file__).with_suffix(".png")
    fig.savefig(out, dpi=110)
    return out


if __name__ == "__main__":
    print(main())
