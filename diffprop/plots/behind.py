"""Figures of ``diffprop behind`` (one operating point, every blade over a revolution,
quasi-steady): forces vs blade angle, -Cp_min against the local cavitation number (paper
Fig. 10 counterpart) and the Cp map on the key blade. Blade angle: the key blade's wake-table
angle, 0 at 12 o'clock, clockwise seen from aft. Bare :class:`matplotlib.figure.Figure`
objects (Agg, no pyplot state), saved atomically.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from diffprop.io.output import atomic_savefig


def _order(angle_deg):
    """Sort by angle and close the period (the revolution plotted over 0..360 deg)."""
    k = np.argsort(angle_deg)
    return k, np.append(np.asarray(angle_deg)[k], np.asarray(angle_deg)[k[0]] + 360.0)


def _closed(values, k):
    v = np.asarray(values)[k]
    return np.concatenate([v, v[:1]], axis=0)


def plot_forces(angle_deg, kt, kq, path: str | Path, title: str = "", image=None) -> Path:
    """KT and 10 KQ of every blade (thin) and of the propeller (thick) vs the key blade's
    angle; ``kt``, ``kq`` (A, Z); ``image``: (KT_total, KQ_total, name) of the revolution
    with the free-surface image (dashed), or None."""
    k, x = _order(angle_deg)
    fig = Figure(figsize=(8.0, 6.4), layout="constrained")
    ax_t, ax_q = fig.subplots(2, 1, sharex=True)
    z = kt.shape[1]
    for ax, c, scale, name in ((ax_t, kt, 1.0, "KT"), (ax_q, kq, 10.0, "10 KQ")):
        for b in range(z):
            ax.plot(x, scale * _closed(c[:, b], k), lw=1.0,
                    label="key blade" if b == 0 else (f"blade {b}" if z <= 6 else None))
        tot = scale * _closed(c.sum(axis=1), k)
        ax2 = ax.twinx()
        ax2.plot(x, tot, "k", lw=2.0, label="propeller (right axis)")
        if image is not None:
            tot_i = (image[0] if name == "KT" else image[1]) * scale
            ax2.plot(x, _closed(tot_i, k), "k--", lw=1.5,
                     label=f"propeller, {image[2]} image, linear Kutta (right axis)")
        ax.set_ylabel(f"{name} per blade")
        ax2.set_ylabel(f"{name} propeller")
        ax.grid(True, alpha=0.3)
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, fontsize=7, ncol=2, loc="upper right")
    ax_q.set_xlabel("key blade angle (deg; 0 = 12 o'clock, clockwise from aft)")
    ax_q.set_xlim(0.0, 360.0)
    fig.suptitle((title + "\n" if title else "") + "forces per blade and total, quasi-steady")
    return atomic_savefig(fig, path, dpi=120)


def plot_cavitation(angle_deg, r_R: float, minus_cp_min, sigma, cp_chord, path: str | Path,
                    title: str = "", image=None) -> Path:
    """Left: -Cp_min and sigma_local of the key blade's section at ``r_R`` over the revolution
    (inception where -Cp_min >= sigma_l). Right: the Cp history at two points of that section,
    the face and back panels where -Cp is largest over the revolution; ``cp_chord`` (A, 2 NC)
    around the section, index 0 the face trailing edge, NC the leading edge (docs/
    architecture.md mesh contract). ``image``: (-Cp_min at ``r_R`` with the free-surface
    image, its name), dashed, or None."""
    k, x = _order(angle_deg)
    fig = Figure(figsize=(10.0, 4.4), layout="constrained")
    ax_s, ax_p = fig.subplots(1, 2)
    ax_s.plot(x, _closed(minus_cp_min, k), "C3", lw=1.8, label="-Cp_min")
    ax_s.plot(x, _closed(sigma, k), "C0", lw=1.8, label="sigma_local")
    if image is not None:
        ax_s.plot(x, _closed(image[0], k), "C3--", lw=1.2,
                  label=f"-Cp_min, {image[1]} image (linear Kutta)")
    ax_s.fill_between(x, _closed(minus_cp_min, k), _closed(sigma, k),
                      where=_closed(minus_cp_min, k) >= _closed(sigma, k), color="C3",
                      alpha=0.25, label="inception")
    ax_s.set_title(f"key blade at r/R = {r_R:.3f} (worst margin)", fontsize=9)
    nc = cp_chord.shape[1] // 2
    face = int(np.argmax(np.max(-cp_chord[:, :nc], axis=0)))
    back = nc + int(np.argmax(np.max(-cp_chord[:, nc:], axis=0)))
    ax_p.plot(x, _closed(-cp_chord[:, face], k), "C2", lw=1.5,
              label=f"face panel {face} (0 = TE, {nc} = LE)")
    ax_p.plot(x, _closed(-cp_chord[:, back], k), "C1", lw=1.5,
              label=f"back panel {back} ({nc} = LE, {2 * nc} = TE)")
    ax_p.set_title("pressure history, -Cp on the local 0.5 rho V_R^2", fontsize=9)
    for ax in (ax_s, ax_p):
        ax.set_xlabel("key blade angle (deg; 0 = 12 o'clock, clockwise from aft)")
        ax.set_xlim(0.0, 360.0)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle((title + "\n" if title else "") + "quasi-steady (Fig. 10 counterpart)")
    return atomic_savefig(fig, path, dpi=120)


def plot_cp_map(blade_nodes, cp_grid, radius_m: float, path: str | Path,
                title: str = "") -> Path:
    """-Cp (on each section's local dynamic pressure) on the key blade's face and back,
    ``cp_grid`` (2 NC, MC), over the chordwise position (0 = leading edge, 1 = trailing edge,
    along the section's node polyline) and r/R of the mesh ``blade_nodes``
    (2 NC + 1, MC + 1, 3)."""
    nodes = np.asarray(blade_nodes)
    nc = (nodes.shape[0] - 1) // 2
    mid = 0.5 * (nodes[:, 1:] + nodes[:, :-1])                 # (2NC+1, MC, 3) strip middles
    r_R = np.hypot(mid[..., 1], mid[..., 2]).mean(axis=0) / radius_m
    seg = np.linalg.norm(np.diff(mid, axis=0), axis=-1)        # (2NC, MC)
    fig = Figure(figsize=(10.0, 4.6), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    # colour range: the 2nd..98th percentiles, the colour bar's arrows marking values beyond
    # (a leading-edge suction peak would otherwise wash the map out)
    vmin, vmax = (float(v) for v in np.percentile(-cp_grid, [2.0, 98.0]))
    lo, hi = float(np.min(-cp_grid)), float(np.max(-cp_grid))
    extend = {(False, False): "neither", (True, False): "min", (False, True): "max",
              (True, True): "both"}[(lo < vmin, hi > vmax)]
    for ax, side in zip(axes, ("face", "back"), strict=True):
        if side == "face":      # i = NC-1 .. 0: LE -> TE
            s = seg[:nc][::-1]
            c = -cp_grid[:nc][::-1]
        else:                   # i = NC .. 2NC-1: LE -> TE
            s = seg[nc:]
            c = -cp_grid[nc:]
        edges = np.concatenate([np.zeros((1, s.shape[1])), np.cumsum(s, axis=0)])
        edges = edges / edges[-1]
        r_edges = np.concatenate([[1.5 * r_R[0] - 0.5 * r_R[1]],
                                  0.5 * (r_R[1:] + r_R[:-1]), [1.5 * r_R[-1] - 0.5 * r_R[-2]]])
        xx = np.concatenate([edges, edges[:, -1:]], axis=1)
        yy = np.broadcast_to(r_edges, xx.shape)
        im = ax.pcolormesh(xx, yy, c, vmin=vmin, vmax=vmax, cmap="viridis", shading="flat")
        ax.set_title(side, fontsize=10)
        ax.set_xlabel("chordwise position (0 = LE, 1 = TE)")
    axes[0].set_ylabel("r / R")
    fig.colorbar(im, ax=axes, extend=extend,
                 label=f"-Cp (local 0.5 rho V_R^2; range {lo:.3g} .. {hi:.3g})")
    fig.suptitle((title + "\n" if title else "") + "quasi-steady")
    return atomic_savefig(fig, path, dpi=120)
