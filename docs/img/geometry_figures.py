"""Regenerate the figures of docs/geometry.md from the code:

    python docs/img/geometry_figures.py

writes docs/img/geometry_conventions.png, geometry_hub_root.png, geometry_dtmb4119_3d.png,
geometry_hsp5_3d.png, geometry_hsp5_wake.png, geometry_hsp5_outline.png.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import jax
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from diffprop.geometry import mesh as M  # noqa: E402
from diffprop.geometry import radial  # noqa: E402
from diffprop.io.case import load_case  # noqa: E402
from diffprop.io.propeller import load_propeller  # noqa: E402
from diffprop.plots import geometry as plots  # noqa: E402

HERE = Path(__file__).resolve().parent


def _load(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = load_propeller(load_case(name))
    opts = M.MeshOptions(zero_tip_chord=radial.has_zero_tip_chord(p.table))
    return p, opts, jax.jit(M.build_mesh, static_argnums=1)(p, opts)


def conventions(prop, mesh):
    b = np.asarray(mesh.blade_nodes)
    nc = mesh.chordwise_panels
    r = np.asarray(mesh.node_r_m)
    j = int(np.argmin(np.abs(r / float(mesh.radius_m) - 0.7)))
    th = np.arctan2(b[:, j, 2], b[:, j, 1])
    x, w = b[:, j, 0], r[j] * th
    fig, axes = plt.subplots(1, 2, figsize=(12.5, 5.6))
    ax = axes[0]
    ax.fill(w, x, color="#e8d48b", zorder=1)
    ax.plot(w[: nc + 1], x[: nc + 1], "r-", lw=1.5, label="face (pressure side), i = 0..NC")
    ax.plot(w[nc:], x[nc:], "b-", lw=1.5, label="back (suction side), i = NC..2NC")
    ax.plot([w[nc], w[0]], [x[nc], x[0]], "k--", lw=0.8, label="nose-tail line (pitch P)")
    ax.plot(w[nc], x[nc], "ko")
    c = np.hypot(w[0] - w[nc], x[0] - x[nc])
    phi = math.atan2(x[0] - x[nc], w[0] - w[nc])
    u = np.array([math.cos(phi), math.sin(phi)])          # chord direction LE -> TE (w, x)
    nb = np.array([math.sin(phi), -math.cos(phi)])        # eta > 0: toward the back
    le, te = np.array([w[nc], x[nc]]), np.array([w[0], x[0]])
    mid = 0.5 * (le + te)
    ax.annotate("LE (i = NC)", le, xytext=(-70, 8), textcoords="offset points")
    ax.annotate("TE (i = 0 = 2NC)", te, xytext=(-40, 10), textcoords="offset points")
    arrow = dict(arrowstyle="->", lw=1.3)
    ax.annotate("", xy=mid + 0.3 * c * nb, xytext=mid, arrowprops=dict(arrow, color="b"))
    ax.text(*(mid + 0.34 * c * nb), "eta > 0: back\n(faces upstream, -x)", color="b",
            fontsize=8, ha="left", va="top")
    ax.annotate("", xy=mid - 0.25 * c * nb, xytext=mid, arrowprops=dict(arrow, color="r"))
    ax.text(*(mid - 0.3 * c * nb), "face (faces downstream, +x)", color="r", fontsize=8,
            ha="right", va="bottom")
    inflow = le - 0.08 * c * u
    ax.annotate("", xy=inflow, xytext=inflow - 0.35 * c * u, arrowprops=dict(arrow, color="g"))
    ax.text(*(inflow - 0.2 * c * u + 0.05 * c * nb), "relative inflow\nV_A e_x + 2 pi n r e_theta",
            color="g", fontsize=8, ha="left", va="top")
    top = np.array([mid[0], te[1] + 0.2 * c])
    ax.annotate("", xy=top - np.array([0.3 * c, 0.0]), xytext=top,
                arrowprops=dict(arrow, color="m"))
    ax.text(top[0], top[1], "  blade motion (right-handed: -theta)", color="m", fontsize=8,
            va="center")
    pts = np.array([le - 0.45 * c * u - 0.2 * c * nb, te + 0.3 * c, mid + 0.6 * c * nb,
                    mid - 0.4 * c * nb, top + np.array([0.6 * c, 0.05 * c])])
    ax.set_xlim(pts[:, 0].min(), pts[:, 0].max())
    ax.set_ylim(pts[:, 1].min(), pts[:, 1].max())
    ax.set_xlabel("r theta [m]  (theta from +y toward +z)")
    ax.set_ylabel("x [m]  (downstream, shaft axis)")
    ax.set_title(f"{prop.name}: section at r/R = {r[j] / float(mesh.radius_m):.2f} on its "
                 f"cylinder, unrolled\nphi = atan(P / 2 pi r) = {math.degrees(phi):.1f} deg")
    ax.set_aspect("equal")
    ax.legend(loc="upper left", fontsize=7)
    ax = axes[1]
    for k in range(mesh.blades):
        g = np.asarray(M.rotate_nodes(mesh.blade_nodes, k, mesh.blades, mesh.rotation))
        ax.fill(np.r_[g[nc, :, 1], g[0, ::-1, 1]], np.r_[g[nc, :, 2], g[0, ::-1, 2]],
                color="#e8d48b", ec="k", lw=0.6)
    R = float(mesh.radius_m)
    ax.plot([0, R], [0, 0], "k-", lw=0.8)
    ax.text(R * 1.02, 0, "+y: generator line of blade 0", va="center", fontsize=8)
    t = np.linspace(0.15, 1.2, 50)
    ax.plot(0.5 * R * np.cos(t), 0.5 * R * np.sin(t), "g-", lw=1)
    ax.annotate("", xy=(0.5 * R * math.cos(1.25), 0.5 * R * math.sin(1.25)),
                xytext=(0.5 * R * math.cos(1.2), 0.5 * R * math.sin(1.2)),
                arrowprops=dict(arrowstyle="->", color="g"))
    ax.text(0.25 * R, 0.5 * R, "+theta = +skew\n(against rotation)", color="g", fontsize=8)
    t = np.linspace(-0.2, -1.2, 50)
    ax.plot(0.8 * R * np.cos(t), 0.8 * R * np.sin(t), "m-", lw=1)
    ax.annotate("", xy=(0.8 * R * math.cos(-1.25), 0.8 * R * math.sin(-1.25)),
                xytext=(0.8 * R * math.cos(-1.2), 0.8 * R * math.sin(-1.2)),
                arrowprops=dict(arrowstyle="->", color="m"))
    ax.text(0.55 * R, -0.85 * R, "rotation (right-handed:\nclockwise seen from aft)",
            color="m", fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlim(-1.2 * R, 1.6 * R)
    ax.set_xlabel("y [m]")
    ax.set_ylabel("z [m]")
    ax.set_title("seen from aft (+x toward the viewer): blade outlines LE/TE")
    fig.tight_layout()
    fig.savefig(HERE / "geometry_conventions.png", dpi=120)
    plt.close(fig)


def hub_root(prop, mesh, name):
    hub = np.asarray(mesh.hub_nodes)
    r_h = float(mesh.hub_radius_m)
    fig, ax = plt.subplots(figsize=(9.5, 6.5))
    th = np.unwrap(np.arctan2(hub[..., 2], hub[..., 1]), axis=1)
    i0, i1 = mesh.hub_blade_rows
    sl = slice(max(i0 - 4, 0), min(i1 + 4, hub.shape[0]))
    for i in range(sl.start, sl.stop):
        ax.plot(r_h * th[i], hub[i, :, 0], "-", color="0.4", lw=0.6)
    for j in range(hub.shape[1]):
        ax.plot(r_h * th[sl, j], hub[sl, j, 0], "-", color="0.4", lw=0.6)
    for k in (0, 1):
        g = np.asarray(M.rotate_nodes(mesh.blade_nodes, k, mesh.blades, mesh.rotation))[:, 0]
        tg = np.arctan2(g[:, 2], g[:, 1])
        if k == 1:
            tg = np.where(tg < 0, tg + 2 * math.pi, tg)
        ax.fill(r_h * tg, g[:, 0], color="#e8d48b", ec="k", lw=1.0,
                label="blade root sections (blade 0, blade 1)" if k == 0 else None)
    ax.set_xlabel("r_hub theta [m]")
    ax.set_ylabel("x [m]")
    ax.set_aspect("equal")
    ax.set_title(f"{name}: key hub sector around the blade root, unrolled (rows bent upstream "
                 "at the LE)")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(HERE / f"geometry_{name}_hub_root.png", dpi=120)
    plt.close(fig)


def main():
    prop, opts, mesh = _load("dtmb4119")
    conventions(prop, mesh)
    hub_root(prop, mesh, "dtmb4119")
    fig = plots.plot_panels_3d(mesh, prop.name)
    fig.savefig(HERE / "geometry_dtmb4119_3d.png", dpi=110)
    plt.close(fig)
    prop, opts, mesh = _load("hsp5")
    hub_root(prop, mesh, "hsp5")
    for fname, fig in (("geometry_hsp5_3d.png", plots.plot_panels_3d(mesh, prop.name)),
                       ("geometry_hsp5_wake.png", plots.plot_wake_3d(mesh, prop.name)),
                       ("geometry_hsp5_outline.png",
                        plots.plot_expanded_outline(prop, prop.name))):
        fig.savefig(HERE / fname, dpi=110)
        plt.close(fig)


if __name__ == "__main__":
    main()
