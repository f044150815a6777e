"""Inflow kinematics in the blade-fixed frame.

Frame (docs/architecture.md): x along the shaft, positive downstream. A right-handed
propeller (``rotation = +1``) turns with angular velocity Omega = -2 pi n e_x; a left-handed
one (``rotation = -1``) with +2 pi n e_x. In the blade-fixed frame a fluid particle far
upstream moves with

    V_in(x) = V_A e_x - Omega x x          (Hsin 1990, eq. 2.2; Katz & Plotkin sec. 13.11)

so the known normal velocity of the perturbation potential on the body is
d phi / d n = -V_in . n (the Neumann condition of paper eq. 5).

Behind the hull (issue 28) the uniform V_A becomes a radially varying inflow, the
circumferential mean of the effective wake (:class:`RadialInflow`, :func:`radial_inflow_velocity`):

    V_in(x) = v_x(r) e_x + v_theta(r) e_theta - Omega x x,

with e_theta = (0, -sin theta, cos theta) the solver's tangential unit vector (theta from +y
toward +z, i.e. COUNTER-clockwise seen from aft). The wake table's tangential component v_t is
positive CLOCKWISE seen from aft (issue 28: "vt positive in the direction of theta", its theta
positive clockwise from aft), so v_theta = -v_t whatever the hand of the propeller. The blade
section then sees the relative tangential speed (:func:`relative_tangential_speed`)

    V_T(r) = omega r - rotation * v_t(r)       (omega = 2 pi n; rotation = +1 right-handed),

since -Omega x x = rotation omega r e_theta: a right-handed propeller turns clockwise seen from
aft, so a swirl WITH it (v_t > 0) lowers V_T and one against it (v_t < 0) raises it.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from diffprop._pchip import pchip_evaluate, pchip_slopes
from diffprop._pytree import pytree_dataclass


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


@pytree_dataclass
class RadialInflow:
    """A radially varying, axisymmetric inflow: the circumferential mean of an effective wake.

    radius_m        (K,) strictly increasing radii of the nodes, K >= 2, covering the blade's
                    hub..tip range (checked by :func:`check_inflow_covers`)
    axial_m_s       (K,) v_x(r), m/s, positive downstream (+x, the direction of V_A)
    tangential_m_s  (K,) v_t(r), m/s, positive CLOCKWISE seen from aft (the wake-table
                    convention of issue 28), whatever the hand of the propeller (module
                    docstring: v_theta = -v_t in the solver frame)

    Between the nodes the velocities are the monotone C1 pchip interpolant
    (``diffprop._pchip``, Fritsch & Carlson 1980); outside them they are held at the end
    values (the query radius is clamped: only hub panels reach there). The radial component
    of the wake is not represented.
    """

    radius_m: jnp.ndarray
    axial_m_s: jnp.ndarray
    tangential_m_s: jnp.ndarray

    def at(self, radius_m):
        """(v_x, v_t) at ``radius_m`` (any shape), m/s; pchip, held constant outside."""
        r = jnp.clip(jnp.asarray(radius_m, float), self.radius_m[0], self.radius_m[-1])
        ax = pchip_evaluate(self.radius_m, self.axial_m_s,
                            pchip_slopes(self.radius_m, self.axial_m_s), r)
        tg = pchip_evaluate(self.radius_m, self.tangential_m_s,
                            pchip_slopes(self.radius_m, self.tangential_m_s), r)
        return ax, tg


def radial_inflow(radius_m, axial_m_s, tangential_m_s=None, *, name: str = "inflow"
                  ) -> RadialInflow:
    """A checked :class:`RadialInflow` from concrete arrays (``tangential_m_s`` None: zero).

    One-line ``ValueError`` naming ``name`` for: fewer than 2 nodes, shapes that differ,
    radii not strictly increasing or not positive, non-finite values, v_x <= 0 anywhere.
    """
    r = np.asarray(radius_m, float)
    vx = np.asarray(axial_m_s, float)
    vt = np.zeros_like(r) if tangential_m_s is None else np.asarray(tangential_m_s, float)
    if r.ndim != 1 or r.size < 2:
        raise ValueError(f"{name}: radius_m must be a 1-D array of at least 2 radii, "
                         f"got shape {r.shape}")
    if vx.shape != r.shape or vt.shape != r.shape:
        raise ValueError(f"{name}: axial_m_s {vx.shape} and tangential_m_s {vt.shape} must "
                         f"have the shape of radius_m {r.shape}")
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(vx)) and np.all(np.isfinite(vt))):
        raise ValueError(f"{name}: radius_m, axial_m_s and tangential_m_s must be finite")
    if r[0] <= 0.0 or np.any(np.diff(r) <= 0.0):
        raise ValueError(f"{name}: radius_m must be positive and strictly increasing, got "
                         f"{r[0]:.6g} .. {r[-1]:.6g} m")
    if np.any(vx <= 0.0):
        raise ValueError(f"{name}: axial_m_s must be > 0 (an inflow toward +x), "
                         f"min {vx.min():.6g} m/s")
    return RadialInflow(jnp.asarray(r), jnp.asarray(vx), jnp.asarray(vt))


def uniform_inflow(axial_speed_m_s, radius_m) -> RadialInflow:
    """The uniform inflow v_x = V_A, v_t = 0 as a :class:`RadialInflow` on the nodes
    ``radius_m`` (e.g. ``(r_hub, R)``); traceable in ``axial_speed_m_s``."""
    r = jnp.asarray(radius_m, float)
    va = jnp.asarray(axial_speed_m_s, float)
    return RadialInflow(r, va + 0.0 * r, 0.0 * r)


def check_inflow_covers(inflow: RadialInflow, hub_radius_m, tip_radius_m, *,
                        name: str = "inflow", rtol: float = 1e-9) -> None:
    """One-line ``ValueError`` unless the inflow's nodes span the blade's [r_hub, R] (concrete;
    to ``rtol`` of R): the mean and the blade strips would otherwise use held end values."""
    r0, r1 = float(inflow.radius_m[0]), float(inflow.radius_m[-1])
    h, t = float(hub_radius_m), float(tip_radius_m)
    if r0 > h + rtol * t or r1 < t * (1.0 - rtol):
        raise ValueError(f"{name}: radius_m spans {r0:.6g} .. {r1:.6g} m; it must cover the "
                         f"blade's hub..tip {h:.6g} .. {t:.6g} m")


#: Gauss-Legendre nodes and weights on [0, 1] (3 points: exact to degree 5, so exact for the
#: pchip cubic times r on each node interval)
_GAUSS_T = 0.5 + 0.5 * np.array([-np.sqrt(0.6), 0.0, np.sqrt(0.6)])
_GAUSS_W = np.array([5.0, 8.0, 5.0]) / 18.0


def mean_axial_speed(inflow: RadialInflow, hub_radius_m, tip_radius_m):
    """The volumetric (disc-area) mean of the axial inflow over the blade's hub..tip,

        V_A = int_{r_h}^{R} v_x(r) r dr / int_{r_h}^{R} r dr,

    the mean that defines the effective wake fraction (1 - w = V_A / V_S, issue 28) and the
    behind-hull advance ratio J = V_A / (n D). Exact for the pchip interpolant (3-point Gauss
    on each node interval cut to [r_h, R]); traceable in every argument."""
    r = inflow.radius_m
    lo = jnp.clip(r[:-1], hub_radius_m, tip_radius_m)
    hi = jnp.clip(r[1:], hub_radius_m, tip_radius_m)
    pts = lo[:, None] + (hi - lo)[:, None] * _GAUSS_T[None, :]
    wts = (hi - lo)[:, None] * _GAUSS_W[None, :]
    vx, _ = inflow.at(pts)
    return jnp.sum(wts * vx * pts) / (0.5 * (tip_radius_m**2 - hub_radius_m**2))


def relative_tangential_speed(radius_m, tangential_m_s, shaft_speed_rps, rotation: int):
    """V_T = omega r - rotation * v_t (m/s; module docstring), the tangential speed of the
    flow relative to the blade section, positive against the blade's motion."""
    return 2.0 * jnp.pi * shaft_speed_rps * radius_m - rotation * tangential_m_s


def radial_inflow_velocity(points, inflow: RadialInflow, shaft_speed_rps, rotation: int):
    """V_in = v_x(r) e_x - v_t(r) e_theta - Omega x x at ``points`` (..., 3), m/s (module
    docstring), r = sqrt(y^2 + z^2) of each point (a gradient-safe norm)."""
    omega = angular_velocity(shaft_speed_rps, rotation)
    y, z = points[..., 1], points[..., 2]
    r2 = y * y + z * z
    ok = r2 > 1e-30
    r = jnp.where(ok, jnp.sqrt(jnp.where(ok, r2, 1.0)), 0.0)
    vx, vt = inflow.at(r)
    # v_theta e_theta with v_theta = -v_t, e_theta = (0, -z, y) / r
    per_r = jnp.where(ok, -vt / jnp.where(ok, r, 1.0), 0.0)
    swirl = jnp.stack([vx, -per_r * z, per_r * y], axis=-1)
    return swirl - jnp.cross(jnp.broadcast_to(omega, points.shape), points)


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
