"""Trailing wake sheet: helices leaving the trailing edge (pure JAX, differentiable).

Kinematics. In the blade-fixed frame the inflow is ``V = V_A e_x - Omega x r`` with
``Omega = -rotation 2 pi n e_x`` (docs/architecture.md), i.e. ``V = V_A e_x + rotation 2 pi n r
e_theta``: the relative flow runs downstream and toward +theta for a right-handed propeller
(toward -theta for a left-handed one). A fluid particle leaving the trailing edge at radius r
therefore follows the helix

    theta(x) = theta_TE + rotation * 2 pi (x - x_TE) / P_w,      r = r_TE

whose pitch ``P_w`` (the hydrodynamic wake pitch) is an input per radius (the solver sets it,
e.g. from the undisturbed or the induced inflow). Geometric sheet model (Kerwin & Lee 1978,
"Prediction of steady and unsteady marine propeller performance by numerical lifting-surface
theory", SNAME Trans. 86, in its simplest form):

* near wake: the helix above, with pitch ``P_w(r)``;
* transition region ``s in [s_1, s_2]`` (s = axial distance from the TE): pitch blends to the
  ultimate-wake pitch ``P_u(r)`` and the radius contracts to ``(1 - contraction) r_TE`` with the C1
  weight ``w = 3 u^2 - 2 u^3``, ``u = (s - s_1) / (s_2 - s_1)``;
* ultimate wake (s > s_2): helix with pitch P_u at the contracted radius.

The angle is ``theta(s) = theta_TE + rotation 2 pi int_0^s ds' / P(s')`` (trapezoidal rule on
the node distribution: exact where the pitch is constant). Defaults (``ultimate_pitch_m=None``,
``contraction=0``): one helix of pitch P_w all the way, the simplest consistent choice; the
solver may pass an ultimate pitch and a contraction.

Axial node distribution ``s_k = L sigma_k`` (static numpy, :func:`wake_stations`): the first
panel has length ``first_panel`` (about the blade's trailing-edge panel), lengths then grow
geometrically by ``growth`` until they reach the uniform length that fills L exactly.

Wake grid ``(NW + 1, MC + 1, 3)``: i = 0 is the trailing-edge node line itself (copied, so it
coincides bit for bit with the blade), i increases downstream; j follows the blade's radial
index. Panel corners ``w[i,j], w[i+1,j], w[i+1,j+1], w[i,j+1]`` (right-handed; reversed for
left-handed) give normals toward the back side (upstream/suction side), so the wake doublet
strength is ``phi_back - phi_face`` at the trailing edge.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

__all__ = ["wake_stations", "helical_wake"]


def wake_stations(n_panels: int, first_fraction: float, growth: float = 1.15) -> np.ndarray:
    """sigma_k in [0, 1], k = 0..NW: first step ``first_fraction``, geometric growth by
    ``growth`` capped at the uniform step that makes the steps sum to 1 (static numpy).

    If even pure geometric growth cannot reach 1, the growth rate is raised until it does.
    """
    n = int(n_panels)
    if n < 1:
        raise ValueError("wake panels must be >= 1")
    h0 = float(first_fraction)
    if not 0.0 < h0 < 1.0 or h0 * n >= 1.0:
        return np.linspace(0.0, 1.0, n + 1)
    q = float(growth)
    geo = h0 * q ** np.arange(n)
    if geo.sum() < 1.0:
        lo, hi = q, 10.0
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if (h0 * mid ** np.arange(n)).sum() < 1.0:
                lo = mid
            else:
                hi = mid
        steps = h0 * hi ** np.arange(n)
    else:
        lo, hi = h0, 1.0
        for _ in range(200):
            cap = 0.5 * (lo + hi)
            if np.minimum(geo, cap).sum() < 1.0:
                lo = cap
            else:
                hi = cap
        steps = np.minimum(geo, hi)
    sigma = np.concatenate([[0.0], np.cumsum(steps)])
    sigma /= sigma[-1]
    return sigma


def _smoothstep(s, s1, s2):
    u = jnp.clip((s - s1) / (s2 - s1), 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def helical_wake(te_nodes, wake_pitch_m, *, rotation: int = 1, n_panels: int = 60,
                 length_m=None, stations=None, first_panel_m=None, growth: float = 1.15,
                 transition_m=None, ultimate_pitch_m=None, contraction=0.0):
    """Wake node grid ``(NW + 1, MC + 1, 3)`` leaving ``te_nodes`` (MC + 1, 3) (module doc).

    ``wake_pitch_m`` (MC + 1,): near-wake pitch per TE node. ``length_m``: axial length of the
    sheet (required unless ``stations`` gives absolute distances). ``stations``: normalised node
    distances sigma (NW + 1,) in [0, 1] (static), default :func:`wake_stations` from
    ``first_panel_m / length_m`` (which must then be concrete). ``transition_m = (s_1, s_2)``:
    axial distances from the TE of the transition region (default ``(0.25 L, 0.5 L)``).
    ``ultimate_pitch_m`` (MC + 1,) or None (= ``wake_pitch_m``); ``contraction``: fractional
    radius reduction of the ultimate wake (0 = none).

    Differentiable w.r.t. ``te_nodes``, the pitches, the length and the contraction.
    """
    te = jnp.asarray(te_nodes, dtype=float)
    pitch = jnp.broadcast_to(jnp.asarray(wake_pitch_m, dtype=float), te.shape[:1])
    if length_m is None:
        raise ValueError("helical_wake needs length_m")
    length = jnp.asarray(length_m, dtype=float)
    if stations is None:
        if first_panel_m is None:
            sigma = np.linspace(0.0, 1.0, n_panels + 1)
        else:
            sigma = wake_stations(n_panels, float(first_panel_m) / float(length_m), growth)
    else:
        sigma = np.asarray(stations, dtype=float)
    s = length * jnp.asarray(sigma)[:, None]                              # (NW+1, 1)
    if transition_m is None:
        s1, s2 = 0.25 * length, 0.5 * length
    else:
        s1, s2 = transition_m
    w = _smoothstep(s, s1, s2)                                            # (NW+1, 1)
    p_ult = pitch if ultimate_pitch_m is None else jnp.broadcast_to(
        jnp.asarray(ultimate_pitch_m, dtype=float), pitch.shape)
    p = pitch[None, :] + w * (p_ult - pitch)[None, :]                     # (NW+1, MC+1)
    inv = 1.0 / p
    ds = s[1:] - s[:-1]
    increments = 0.5 * (inv[1:] + inv[:-1]) * ds
    turns = jnp.concatenate([jnp.zeros_like(inv[:1]), jnp.cumsum(increments, axis=0)], axis=0)

    x0, y0, z0 = te[:, 0], te[:, 1], te[:, 2]
    r0 = jnp.sqrt(y0 * y0 + z0 * z0)
    theta0 = jnp.arctan2(z0, y0)
    theta = theta0[None, :] + rotation * 2.0 * math.pi * turns
    r = r0[None, :] * (1.0 - contraction * w)
    x = x0[None, :] + s
    nodes = jnp.stack([x, r * jnp.cos(theta), r * jnp.sin(theta)], axis=-1)
    return nodes.at[0].set(te)
