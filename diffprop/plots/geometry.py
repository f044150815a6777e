"""Geometry figures (matplotlib, Agg): 3-D panels, wake sheet, expanded outline, distributions.

* :func:`plot_panels_3d` -- blades and hub with their panels (cf. the paper's Fig. 5);
* :func:`plot_wake_3d` -- blades, hub and the helical wake sheets (Fig. 6);
* :func:`plot_expanded_outline` -- expanded blade outline (chord laid out at each radius,
  shifted by the skew along the pitch helix) and the projected outline (seen along the shaft);
* :func:`plot_radial_distributions` -- c/D, P/D, skew, rake, t/D, f/c over r/R: the table
  stations and the interpolated curves the mesh uses.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from diffprop.geometry import mesh as M  # noqa: E402
from diffprop.geometry import radial  # noqa: E402
from diffprop.geometry.propeller import Propeller  # noqa: E402

__all__ = ["plot_panels_3d", "plot_wake_3d", "plot_expanded_outline",
           "plot_radial_distributions"]


def _quads(grid: np.ndarray) -> np.ndarray:
    a, b, c, d = grid[:-1, :-1], grid[1:, :-1], grid[1:, 1:], grid[:-1, 1:]
    return np.stack([a, b, c, d], axis=-2).reshape(-1, 4, 3)


def _set_equal(ax, pts: np.ndarray):
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    mid, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    try:
        ax.set_box_aspect((1, 1, 1))
    except AttributeError:  # pragma: no cover - old matplotlib
        pass


def _body_collections(mesh: M.PropellerMesh, edge_width=0.25):
    z = mesh.blades
    blades = [_quads(np.asarray(M.rotate_nodes(mesh.blade_nodes, k, z, mesh.rotation)))
              for k in range(z)]
    hubs = [_quads(np.asarray(M.rotate_nodes(mesh.hub_nodes, k, z, mesh.rotation)))
            for k in range(z)]
    b = Poly3DCollection(np.concatenate(blades), facecolor="#c9a227", edgecolor="#4a3b00",
                         linewidth=edge_width, alpha=1.0)
    h = Poly3DCollection(np.concatenate(hubs), facecolor="#9aa5b1", edgecolor="#39424d",
                         linewidth=edge_width, alpha=1.0)
    pts = np.concatenate([np.concatenate(blades).reshape(-1, 3),
                          np.concatenate(hubs).reshape(-1, 3)])
    return [h, b], pts


def plot_panels_3d(mesh: M.PropellerMesh, title: str = ""):
    """Blades and hub with panel edges, seen from upstream-above (x along the shaft)."""
    fig = plt.figure(figsize=(7.5, 7.0))
    ax = fig.add_subplot(projection="3d")
    cols, pts = _body_collections(mesh)
    for c in cols:
        ax.add_collection3d(c)
    _set_equal(ax, pts)
    ax.view_init(elev=20, azim=-130)
    ax.set_xlabel("x [m] (downstream)")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    nb = 2 * mesh.chordwise_panels * mesh.radial_panels
    nh = (mesh.hub_nodes.shape[0] - 1) * (mesh.hub_nodes.shape[1] - 1)
    ax.set_title(f"{title}: {mesh.blades} x ({nb} blade + {nh} hub) panels".strip(": "))
    fig.tight_layout()
    return fig


def plot_wake_3d(mesh: M.PropellerMesh, title: str = ""):
    """Blades, hub and the trailing wake sheets of all blades."""
    fig = plt.figure(figsize=(10.0, 6.0))
    ax = fig.add_subplot(projection="3d")
    cols, pts = _body_collections(mesh, edge_width=0.1)
    for c in cols:
        ax.add_collection3d(c)
    colors = plt.cm.viridis(np.linspace(0.15, 0.85, mesh.blades))
    wake_pts = []
    for k in range(mesh.blades):
        w = _quads(np.asarray(M.rotate_nodes(mesh.wake_nodes, k, mesh.blades, mesh.rotation)))
        ax.add_collection3d(Poly3DCollection(w, facecolor=colors[k], edgecolor="k",
                                             linewidth=0.05, alpha=0.55))
        wake_pts.append(w.reshape(-1, 3))
    allp = np.concatenate([pts] + wake_pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    try:
        ax.set_box_aspect(tuple(hi - lo))
    except AttributeError:  # pragma: no cover
        pass
    ax.view_init(elev=25, azim=-60)
    ax.set_xlabel("x [m] (downstream)")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(f"{title}: wake sheets, {mesh.wake_panel_count} x {mesh.radial_panels} panels "
                 "per blade".strip(": "))
    fig.tight_layout()
    return fig


def _interpolated(propeller: Propeller, n: int = 201):
    hub = float(propeller.hub_radius_ratio)
    r = np.linspace(hub, 1.0, n)
    zero_tip = radial.has_zero_tip_chord(propeller.table)
    tab = radial.interpolate_table(propeller.table, r, hub_radius_ratio=hub,
                                   zero_tip_chord=zero_tip)
    return r, tab


def plot_expanded_outline(propeller: Propeller, title: str = ""):
    """Expanded outline: at each r the chord laid flat, its mid-chord displaced along the pitch
    helix by the skew arc ``r theta_s / cos(phi)``; and the projected outline (LE/TE angles
    ``theta_s -+ c cos(phi) / (2 r)`` seen along the shaft), both in units of R."""
    r, tab = _interpolated(propeller)
    c_R = 2.0 * np.asarray(tab.c_D)
    skew = np.radians(np.asarray(tab.skew_deg))
    phi = np.arctan2(np.asarray(tab.P_D), math.pi * r)
    mid = r * skew / np.cos(phi)
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 5.0))
    ax = axes[0]
    ax.plot(mid - 0.5 * c_R, r, "b-", label="leading edge")
    ax.plot(mid + 0.5 * c_R, r, "r-", label="trailing edge")
    ax.plot(mid, r, "k--", lw=0.8, label="mid-chord (skew)")
    ax.axvline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel("chordwise position along the helix / R (from the generator line)")
    ax.set_ylabel("r / R")
    ax.set_title("expanded outline")
    ax.set_aspect("equal")
    ax.legend(loc="lower left", fontsize=8)
    ax = axes[1]
    half = 0.5 * c_R * np.cos(phi) / np.maximum(r, 1e-12)
    sign = propeller.rotation
    for z in range(propeller.blades):
        base = 2.0 * math.pi * z / propeller.blades
        for th, style in ((skew - half, "b-"), (skew + half, "r-")):
            ang = base + sign * th
            ax.plot(r * np.cos(ang), r * np.sin(ang), style, lw=1.0)
        tip_le = base + sign * (skew[-1] - half[-1])
        tip_te = base + sign * (skew[-1] + half[-1])
        ax.plot([np.cos(tip_le), np.cos(tip_te)], [np.sin(tip_le), np.sin(tip_te)], "k-",
                lw=0.8)
    t = np.linspace(0, 2 * math.pi, 200)
    hub = float(propeller.hub_radius_ratio)
    ax.plot(hub * np.cos(t), hub * np.sin(t), "k-", lw=0.8)
    ax.plot(np.cos(t), np.sin(t), color="0.7", lw=0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("y / R")
    ax.set_ylabel("z / R")
    ax.set_title("projected outline seen from aft, +x toward the viewer\n(blue LE, red TE)")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_radial_distributions(propeller: Propeller, title: str = ""):
    """The six radial distributions: table stations (markers) and interpolants (lines)."""
    r, tab = _interpolated(propeller)
    t = propeller.table
    fig, axes = plt.subplots(2, 3, figsize=(12.0, 6.5), sharex=True)
    items = [("c_D", "c / D"), ("P_D", "P / D"), ("skew_deg", "skew [deg]"),
             ("rake_D", "rake / D"), ("t_D", "t / D"), ("f_c", "f / c")]
    for ax, (key, label) in zip(axes.flat, items, strict=True):
        ax.plot(r, np.asarray(getattr(tab, key)), "b-", lw=1.2, label="interpolated")
        ax.plot(np.asarray(t.r_R), np.asarray(getattr(t, key)), "ko", ms=3.5, label="table")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("r / R")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return fig
