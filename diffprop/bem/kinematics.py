"""Inflow kinematics in the blade-fixed frame.

Frame (docs/architecture.md): x along the shaft, positive downstream. A right-handed
propeller (``rotation = +1``) turns with angular velocity Omega = -2 pi n e_x; a left-handed
one (``rotation = -1``) with +2 pi n e_x. In the blade-fixed frame a fluid particle far
upstream moves with

    V_in(x) = V_A e_x - Omega x x          (Hsin 1990, eq. 2.2; Katz & Plotkin sec. 13.11)

so the known normal velocity of the perturbation potential on the body is
d phi / d n = -V_in . n (the Neumann condition of paper eq. 5).
"""

from __future__ import annotations

import jax.numpy as jnp


def angular_velocity(shaft_speed_rps, rotation: int):
    """Omega vector (rad/s): -rotation * 2 pi n e_x."""
    n = jnp.asarray(shaft_speed_rps, dtype=float)
    return jnp.stack([-rotation * 2.0 * jnp.pi * n, 0.0 * n, 0.0 * n])


def inflow_velocity(points, axial_speed_m_s, shaft_speed_rps, rotation: int):
    """V_in = V_A e_x - Omega x r at ``points`` (..., 3), in m/s."""
    omega = angular_velocity(shaft_speed_rps, rotation)
    va = jnp.asarray(axial_speed_m_s, dtype=float)
    axial = jnp.zeros_like(points).at[..., 0].set(va)
    return axial - jnp.cross(jnp.broadcast_to(omega, points.shape), points)


def section_speed_squared(radius_m, axial_speed_m_s, shaft_speed_rps):
    """V_R^2 = V_A^2 + (2 pi n r)^2, the section inflow speed squared (paper eq. 7), m^2/s^2."""
    return axial_speed_m_s**2 + (2.0 * jnp.pi * shaft_speed_rps * radius_m) ** 2


def rotation_about_x(angle):
    """3x3 rotation matrix by ``angle`` (rad) about +x (y toward z)."""
    c, s = jnp.cos(angle), jnp.sin(angle)
    one, zero = jnp.ones_like(c), jnp.zeros_like(c)
    return jnp.stack([
        jnp.stack([one, zero, zero]),
        jnp.stack([zero, c, -s]),
        jnp.stack([zero, s, c]),
    ])


def blade_rotations(blades: int):
    """The Z rotation matrices that carry the key blade onto blade k (angle 2 pi k / Z)."""
    angles = 2.0 * jnp.pi * jnp.arange(blades) / blades
    return jnp.stack([rotation_about_x(a) for a in angles])
