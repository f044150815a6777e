"""Figures of the wake field (:mod:`diffprop.hull.wake_field`): the disc contour (paper Fig. 7
counterpart), circumferential distributions at a few radii, DC(r) and the harmonic amplitudes.

All views are **seen from aft** (looking forward), theta = 0 at 12 o'clock (toward the free
surface) and increasing clockwise, as in the wake-table convention. Bare
:class:`matplotlib.figure.Figure` objects (Agg, no pyplot state).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from diffprop.hull.wake_field import (
    WakeField,
    circumferential_mean,
    distortion_coefficient,
    harmonics,
    sample,
)
from diffprop.io.output import atomic_savefig

DEFAULT_RADII = (0.3, 0.5, 0.7, 0.9, 1.0)
DEFAULT_ORDERS = (1, 2, 3, 4, 5, 8, 12)
FILES = ("wake_field.png", "wake_circumferential.png", "wake_distortion.png")


def _closed(field: WakeField):
    theta = np.append(np.asarray(field.theta_rad), 2.0 * np.pi)
    vx = np.asarray(field.axial)
    return theta, np.concatenate([vx, vx[:, :1]], axis=1)


def plot_wake_field(field: WakeField, path: str | Path, title: str = "",
                    levels: int = 21) -> Path:
    """Filled contours of vx / V_S over the disc from the hub to the field's outer radius."""
    fig = Figure(figsize=(6.4, 5.6), layout="constrained")
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("N")         # 0 deg at 12 o'clock
    ax.set_theta_direction(-1)              # clockwise seen from aft
    theta, vx = _closed(field)
    r = np.asarray(field.radius_ratio)
    cs = ax.contourf(theta, r, vx, levels=levels, cmap="viridis")
    ax.contour(theta, r, vx, levels=cs.levels[::2], colors="k", linewidths=0.3)
    hub = float(field.hub_radius_ratio)
    ring = np.linspace(0.0, 2.0 * np.pi, 181)
    ax.plot(ring, np.full_like(ring, hub), "k-", lw=0.8)
    ax.plot(ring, np.ones_like(ring), "k--", lw=0.8)
    ax.set_rlim(0.0, max(1.0, float(r[-1])))
    ax.set_rticks([0.25, 0.5, 0.75, 1.0])
    fig.colorbar(cs, ax=ax, shrink=0.8, label="vx / V_S")
    ax.set_title(title or f"effective wake ({field.source}), seen from aft; "
                 "0 deg = 12 o'clock, clockwise", fontsize=9)
    return atomic_savefig(fig, path, dpi=120)


def plot_wake_circumferential(field: WakeField, path: str | Path, radii=DEFAULT_RADII,
                              title: str = "") -> Path:
    """vx / V_S (and vt / V_S where the field has swirl) against theta at ``radii`` (r/R), with
    each radius's circumferential mean dotted."""
    theta = np.linspace(0.0, 2.0 * np.pi, 721)
    radii = [r for r in radii if float(field.radius_ratio[0]) <= r <= float(field.radius_ratio[-1])]
    has_swirl = bool(np.any(np.asarray(field.tangential) != 0.0))
    fig = Figure(figsize=(8.0, 6.0 if has_swirl else 4.2), layout="constrained")
    axes = fig.subplots(2 if has_swirl else 1, 1, sharex=True, squeeze=False)[:, 0]
    means = circumferential_mean(field, np.asarray(radii))
    for i, r in enumerate(radii):
        vx, vt, _ = (np.asarray(a) for a in sample(field, np.full_like(theta, r), theta))
        axes[0].plot(np.rad2deg(theta), vx, f"C{i}-", label=f"r/R = {r:g}")
        axes[0].axhline(float(means[0][i]), color=f"C{i}", ls=":", lw=0.8)
        if has_swirl:
            axes[1].plot(np.rad2deg(theta), vt, f"C{i}-")
    axes[0].set_ylabel("vx / V_S")
    if has_swirl:
        axes[1].set_ylabel("vt / V_S (+ clockwise from aft)")
    axes[-1].set_xlabel("theta (deg, 0 = 12 o'clock, clockwise seen from aft)")
    axes[-1].set_xticks(np.arange(0, 361, 45))
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, ncol=len(radii))
    axes[0].set_title(title or f"circumferential distribution ({field.source}); dotted: mean",
                      fontsize=9)
    return atomic_savefig(fig, path, dpi=120)


def plot_wake_distortion(field: WakeField, path: str | Path, orders=DEFAULT_ORDERS,
                         title: str = "") -> Path:
    """DC(r) = (vx_max - vx_min) / vx_mean and the harmonic amplitudes of vx against r/R."""
    r = np.asarray(field.radius_ratio)
    fig = Figure(figsize=(9.0, 4.0), layout="constrained")
    ax_dc, ax_h = fig.subplots(1, 2)
    ax_dc.plot(r, np.asarray(distortion_coefficient(field)), "C0-o", ms=2)
    ax_dc.set_ylabel("DC = (vx_max - vx_min) / vx_mean")
    amp, _ = harmonics(field, np.asarray(orders))
    amp = np.asarray(amp)
    for j, k in enumerate(orders):
        ax_h.semilogy(r, np.maximum(amp[:, j], 1e-16), f"C{j % 10}-", label=f"k = {k}")
    ax_h.set_ylim(1e-6, None)
    ax_h.set_ylabel("amplitude of the k-th harmonic of vx / V_S")
    ax_h.legend(fontsize=8, ncol=2)
    for ax in (ax_dc, ax_h):
        ax.set_xlabel("r / R")
        ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    return atomic_savefig(fig, path, dpi=120)


def plot_wake(field: WakeField, folder: str | Path, title: str = "") -> list[Path]:
    """All three wake figures into ``folder`` (created if missing; names :data:`FILES`)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return [plot_wake_field(field, folder / FILES[0], title=title),
            plot_wake_circumferential(field, folder / FILES[1]),
            plot_wake_distortion(field, folder / FILES[2])]
