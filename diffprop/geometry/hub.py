"""Key hub sector conforming to the blade root (pure JAX, differentiable).

The hub is the cylinder r = r_h, from a nose at ``x_LE,root - upstream`` to a tail at
``x_TE,root + downstream``, closed at both ends by ellipsoidal caps (semi-axes ``cap_length``
along x and r_h; a hemisphere for ``cap_length = r_h``) whose end ring collapses to a point on
the axis. The blade root section lies on the hub cylinder (the root row is at r = r_h exactly),
so the hub can share the blade's root nodes.

Sector topology (structured grid ``(NHX + 1, NHT + 1, 3)``, i axial from nose to tail,
j circumferential). Work in the right-handed frame (a left-handed hub is mirrored z -> -z):

* i = 0: the nose point; i = 1 .. n_cap: cap rings; then cylinder rows to just before the root
  leading edge; ``n_up`` panels upstream of the LE in all. Constant-theta sector sides:
  j = 0 at theta_LE of the key blade, j = NHT at theta_LE + 2 pi / Z (the next blade's LE).
* i = n_up + k, k = 0 .. NC (blade region): row k runs from the key blade's **back** root node k
  (LE -> TE) to the **face** root node k of the next blade in +theta (blade 1, rotated by
  +2 pi / Z: the back of blade 0 faces +theta, the face of blade 1 faces -theta), NHT panels
  linear in (x, theta) between them, plus the leading-edge correction below.
* then ``n_down`` panels downstream of the trailing edge, constant-theta sides at theta_TE and
  theta_TE + 2 pi / Z, ending with the tail cap and its collapsed ring.

The sector's side nodes at j = NHT are the exact rotations of the j = 0 side nodes (and of the
blade's root nodes), so the Z rotated sectors and the Z blades form a closed, watertight body.

Leading-edge correction. The root section is pitched (phi ~ 60 deg on DTMB 4119) and has a round
nose, so its back surface runs slightly upstream of the leading-edge point before turning
downstream. A straight row from LE_0 to LE_1 (pure theta) would leave LE_0 inside the blade's
angle and fold the first hub panels. Rows are therefore bent upstream near the key blade's back:
``x -> x - A_k g(t)``, ``g(t) = t (1 - t)^2`` (g(0) = g(1) = 0, g'(0) = 1), with ``A_0`` chosen so
that row 0 leaves LE_0 along the bisector of the angle between the back root edge (LE_0 -> back
node 1) and the upstream sector side, ``A_k = A_0 (1 - x_c,k / x_d)^2`` decaying to 0 at
``x_d = 0.25`` of the chord, and the upstream rows bent by ``A_0 w(x)``, w linear from 0 at the cap
to 1 at the LE row. The correction is differentiable and vanishes on both sector sides, so
conformity and closure are untouched; :func:`diffprop.geometry.mesh.check_mesh` verifies that no
hub panel is folded.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

__all__ = ["rotate_about_x", "hub_axial_counts", "hub_sector_nodes"]

_LE_DECAY_X_C = 0.25
_LE_SAFETY = 2.0


def rotate_about_x(nodes, angle):
    """Rotate points (..., 3) by ``angle`` (rad) about the x axis (y toward z)."""
    c, s = jnp.cos(angle), jnp.sin(angle)
    x, y, z = nodes[..., 0], nodes[..., 1], nodes[..., 2]
    return jnp.stack([x, c * y - s * z, s * y + c * z], axis=-1)


def hub_axial_counts(n_up: int, n_down: int) -> tuple[int, int, int, int]:
    """(nose cap, upstream cylinder, downstream cylinder, tail cap) panel counts."""
    cap_up = max(2, n_up // 3)
    cap_down = max(2, n_down // 3)
    if n_up - cap_up < 1 or n_down - cap_down < 1:
        raise ValueError("hub needs at least 3 axial panels upstream and downstream")
    return cap_up, n_up - cap_up, n_down - cap_down, cap_down


def _to_xyz(x, r, theta):
    return jnp.stack(jnp.broadcast_arrays(x, r * jnp.cos(theta), r * jnp.sin(theta)), axis=-1)


def hub_sector_nodes(blade_nodes, *, blades: int, hub_radius_m, upstream_m, downstream_m,
                     cap_length_m, n_up: int = 10, n_down: int = 12, n_circ: int = 8,
                     rotation: int = 1, x_c=None):
    """Key hub sector node grid ``(n_up + NC + n_down + 1, n_circ + 1, 3)`` (module docstring).

    ``blade_nodes`` (2 NC + 1, MC + 1, 3): the key blade (its row j = 0 on r = hub_radius_m).
    ``upstream_m`` / ``downstream_m``: nose tip to root LE / root TE to tail tip, along x.
    ``x_c``: chordwise stations of the root nodes (static), default from the node positions.
    """
    nodes = jnp.asarray(blade_nodes, dtype=float)
    mirror = jnp.array([1.0, 1.0, float(rotation)])
    root = nodes[:, 0, :] * mirror                      # right-handed frame
    n2 = root.shape[0] - 1
    nc = n2 // 2
    if x_c is None:
        x_c = 0.5 * (1.0 - np.cos(np.pi * np.arange(nc + 1) / nc))
    x_c = np.asarray(x_c, dtype=float)
    pitch_angle = 2.0 * math.pi / blades
    r_h = jnp.asarray(hub_radius_m, dtype=float)

    back = root[nc:]                                    # LE -> TE, (NC+1, 3)
    face = root[nc::-1]                                 # LE -> TE
    face_next = rotate_about_x(face, pitch_angle)       # exact nodes of blade 1
    th_b = jnp.arctan2(back[:, 2], back[:, 1])
    th_f = jnp.arctan2(face[:, 2], face[:, 1]) + pitch_angle
    x_b, x_f = back[:, 0], face[:, 0]

    t = jnp.asarray(np.arange(n_circ + 1) / n_circ)     # (NHT+1,)
    g = t * (1.0 - t) ** 2

    # leading-edge correction: row 0 leaves LE_0 along the bisector of the free angle
    le = back[0]
    d1 = back[1] - le
    d1_x, d1_w = d1[0], r_h * (th_b[1] - th_b[0])
    ang1 = jnp.arctan2(d1_w, d1_x)                      # direction of LE_0 -> back node 1
    ang_dep = 0.5 * (ang1 + math.pi)                    # bisector with the upstream side (pi)
    width = r_h * pitch_angle
    amp0 = width * jnp.tan(ang_dep - 0.5 * math.pi)
    amp0 = jnp.maximum(amp0, 0.0)
    # amplitudes per row: a smooth decay A_0 w_k (w = (1 - x_c / x_d)^2) plus the steps that
    # keep consecutive rows ordered downstream at every interior column t_j where the root
    # contour runs upstream near the nose (rows k-1, k: (1-t) dx_b + t dx_f + (A_k-1 - A_k) g > 0)
    decay = jnp.asarray(np.clip(1.0 - x_c / _LE_DECAY_X_C, 0.0, None) ** 2)
    dx_b = x_b[1:] - x_b[:-1]
    dx_f = x_f[1:] - x_f[:-1]
    t_in, g_in = t[1:-1], g[1:-1]
    gap = (1.0 - t_in)[None, :] * dx_b[:, None] + t_in[None, :] * dx_f[:, None]
    need = jnp.max(jnp.maximum(-gap, 0.0) / g_in[None, :], axis=1)      # (NC,) row k-1 -> k
    steps = _LE_SAFETY * need + amp0 * (decay[:-1] - decay[1:])
    amp = jnp.concatenate([jnp.cumsum(steps[::-1])[::-1], jnp.zeros(1)])  # A_NC = 0
    amp0 = amp[0]

    # blade region rows
    xs = x_b[:, None] * (1.0 - t) + x_f[:, None] * t - amp[:, None] * g
    ths = th_b[:, None] * (1.0 - t) + th_f[:, None] * t
    blade_rows = _to_xyz(xs, r_h, ths)
    blade_rows = blade_rows.at[:, 0].set(back).at[:, -1].set(face_next)

    cap_up, cyl_up, cyl_down, cap_down = hub_axial_counts(n_up, n_down)
    x_le, x_te = back[0, 0], back[-1, 0]
    th_le, th_te = th_b[0], th_b[-1]
    cap = jnp.asarray(cap_length_m, dtype=float)

    # upstream: nose point, cap rings, cylinder rows (excluding the LE row)
    x_nose = x_le - upstream_m
    x_junction_up = x_nose + cap
    alpha_up = np.linspace(0.0, 0.5 * np.pi, cap_up + 1)                  # 0 = nose point
    u_cyl = np.arange(cyl_up) / cyl_up                                     # 0 = junction
    # cylinder rows clustered toward the LE: fraction of the way from the junction to the LE
    frac_up = np.sin(0.5 * np.pi * u_cyl)
    x_cap_up = x_junction_up - cap * jnp.asarray(np.cos(alpha_up))
    r_cap_up = r_h * jnp.asarray(np.sin(alpha_up))
    x_cyl_up = x_junction_up + (x_le - x_junction_up) * jnp.asarray(frac_up[1:])
    x_up = jnp.concatenate([x_cap_up, x_cyl_up])                          # (n_up,)
    r_up = jnp.concatenate([r_cap_up, jnp.full(cyl_up - 1, 1.0) * r_h])
    w_up = jnp.concatenate([jnp.zeros(cap_up + 1), jnp.asarray(frac_up[1:])])
    th_up = th_le + pitch_angle * t
    x_up_rows = x_up[:, None] - (amp0 * w_up)[:, None] * g[None, :] * (r_up[:, None] / r_h)
    up_rows = _to_xyz(x_up_rows, r_up[:, None], th_up[None, :])
    up_side = _to_xyz(x_up, r_up, th_le)
    up_rows = up_rows.at[:, 0].set(up_side).at[:, -1].set(rotate_about_x(up_side, pitch_angle))

    # downstream: cylinder rows (excluding the TE row), cap rings, tail point
    x_tail = x_te + downstream_m
    x_junction_down = x_tail - cap
    u_cyl_d = np.arange(1, cyl_down + 1) / cyl_down                       # 1 = junction
    frac_down = 1.0 - np.cos(0.5 * np.pi * u_cyl_d)
    x_cyl_down = x_te + (x_junction_down - x_te) * jnp.asarray(frac_down)
    alpha_down = np.linspace(0.5 * np.pi, 0.0, cap_down + 1)[1:]          # last = tail point
    x_cap_down = x_junction_down + cap * jnp.asarray(np.cos(alpha_down))
    r_cap_down = r_h * jnp.asarray(np.sin(alpha_down))
    x_down = jnp.concatenate([x_cyl_down, x_cap_down])
    r_down = jnp.concatenate([jnp.full(cyl_down, 1.0) * r_h, r_cap_down])
    th_down = th_te + pitch_angle * t
    down_rows = _to_xyz(x_down[:, None], r_down[:, None], th_down[None, :])
    down_side = _to_xyz(x_down, r_down, th_te)
    down_rows = down_rows.at[:, 0].set(down_side).at[:, -1].set(
        rotate_about_x(down_side, pitch_angle))

    hub = jnp.concatenate([up_rows, blade_rows, down_rows], axis=0)
    # collapsed end rings: exactly one point on the axis
    hub = hub.at[0].set(jnp.stack([x_nose, 0.0 * x_nose, 0.0 * x_nose]))
    hub = hub.at[-1].set(jnp.stack([x_tail, 0.0 * x_tail, 0.0 * x_tail]))
    return hub * mirror
