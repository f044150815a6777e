"""Blade forces: pressure integration, section friction, KT, KQ, efficiency.

Pressure (paper eq. 8, with the sign convention of docs/architecture.md):
    F_p = - sum_i p_i n_i dS_i   over the key blade, times Z (the hub's force is reported
    separately: open-water KT, KQ are blade values after the dummy-hub correction).
Viscous correction (ITTC-style strip friction, Carlton 2007 ch. 6; the approach of PSF-2 and
PROPAN): each blade panel carries a wall shear stress along the local surface flow

    tau_i = 0.5 rho V_R(r)^2 C_F(Re_s) (1 + k_s) V_i / |V_i|,
    C_F = 0.075 / (log10 Re_s - 2)^2                      (ITTC-1957 line)
    k_s = 2 (t/c) + 60 (t/c)^4                           (Hoerner's section form factor)

(or, with ``friction_line = "ittc78"``, the ITTC-1978 model-propeller section drag,
:func:`ittc78_section_friction`) with Re_s = V_R(r) c(r) / nu the section Reynolds number (V_R^2
= V_A^2 + (2 pi n r)^2, the paper's eq. 7) of the strip. The magnitude uses the section's inflow
speed V_R, not the local surface speed |V_i|: Hoerner's form factor is the ratio of a section's
profile drag to the flat-plate friction at the SAME free-stream speed, so it already contains
the supervelocities (scaling by |V_i|^2 as well counted them twice: +6 % in the friction torque
of DTMB 4119 at J = 0.833). The hub carries no friction (in open water its drag is not part of
the blade thrust and behind the hull it belongs to the hull).
Thrust toward -x (forward), torque the shaft torque (positive for a working propeller):
    T = -F_x,   Q = rotation * M_x,
    KT = T / (rho n^2 D^4),  KQ = Q / (rho n^2 D^5),  eta = J KT / (2 pi KQ)     (eq. 9)
"""

from __future__ import annotations

import jax.numpy as jnp

from diffprop._pytree import pytree_dataclass
from diffprop.hull.friction import ittc57_friction_coefficient


def _safe_norm(v, eps=1e-30):
    s = jnp.sum(v * v, axis=-1)
    ok = s > eps
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, s, 1.0)), 0.0)


def section_form_factor(thickness_chord_ratio):
    """Hoerner's form factor of a foil section, 1 + k = 1 + 2 t/c + 60 (t/c)^4."""
    tc = jnp.asarray(thickness_chord_ratio)
    return 1.0 + 2.0 * tc + 60.0 * tc**4


def friction_traction(velocity, density, friction_factor, reference_speed):
    """Wall shear stress vector on each panel (Pa): 0.5 rho V_R^2 C_F (1 + k) along the
    local flow direction V / |V| (``friction_factor`` C_F (1 + k) per panel, from
    :func:`section_friction`; ``reference_speed`` V_R per panel, m/s)."""
    speed = _safe_norm(velocity)
    unit = velocity / jnp.where(speed > 0, speed, 1.0)[..., None]
    magnitude = 0.5 * density * reference_speed**2 * friction_factor
    return magnitude[..., None] * unit


FRICTION_LINES = ("ittc57", "ittc78")


def strip_friction_coefficient(section_reynolds):
    """ITTC-1957 C_F at the strip Reynolds numbers."""
    return ittc57_friction_coefficient(section_reynolds)


def ittc78_section_friction(section_reynolds):
    """Per-side friction coefficient of the ITTC-1978 model-propeller section drag.

    The ITTC-78 performance prediction method (ITTC Recommended Procedure 7.5-02-03-01.4)
    gives a model blade section the drag C_D = 2 (1 + 2 t/c) [0.044 / Re^(1/6) - 5 / Re^(2/3)],
    a line for the partly laminar boundary layers of model propellers at Re ~ 1e5 .. 1e7
    (at Re = 1e6 it is 0.0039 per side, 17 % below ITTC-57's 0.0047). This returns the
    bracket (one side); the form factor is 1 + 2 t/c (:func:`section_friction`). The bracket
    is positive for Re > 1.3e4; below 2e4 (only the last strip of a zero-chord tip can get
    there) the argument is held at 2e4 to keep values and gradients finite.
    """
    rn = jnp.asarray(section_reynolds, dtype=float)
    rn_safe = jnp.where(rn > 2e4, rn, 2e4)
    return 0.044 * rn_safe ** (-1.0 / 6.0) - 5.0 * rn_safe ** (-2.0 / 3.0)


def section_friction(section_reynolds, thickness_chord_ratio, line: str = "ittc57"):
    """The strips' C_F (1 + k) for the shear stress 0.5 rho V_R^2 C_F (1 + k) on each side.

    ``line``: "ittc57" (default): the ITTC-1957 line with Hoerner's form factor (module
    docstring); "ittc78": the ITTC-1978 model-propeller section drag,
    :func:`ittc78_section_friction` with 1 + k = 1 + 2 t/c.
    """
    if line == "ittc57":
        return (strip_friction_coefficient(section_reynolds)
                * section_form_factor(thickness_chord_ratio))
    if line == "ittc78":
        return (ittc78_section_friction(section_reynolds)
                * (1.0 + 2.0 * jnp.asarray(thickness_chord_ratio)))
    raise ValueError(f"friction line must be one of {FRICTION_LINES}, got {line!r}")


@pytree_dataclass
class PropellerForces:
    thrust_N: jnp.ndarray
    torque_Nm: jnp.ndarray
    thrust_coefficient: jnp.ndarray          # KT, viscous-corrected
    torque_coefficient: jnp.ndarray          # KQ, viscous-corrected
    efficiency: jnp.ndarray                  # eta_0
    thrust_coefficient_inviscid: jnp.ndarray
    torque_coefficient_inviscid: jnp.ndarray
    efficiency_inviscid: jnp.ndarray
    hub_thrust_coefficient: jnp.ndarray      # pressure force on the hub (not in KT)


def _thrust_torque(panels, traction_per_area, rotation, blades):
    f = traction_per_area * panels.areas[:, None]
    m = jnp.cross(panels.centroids, f)
    return -blades * f[:, 0].sum(), rotation * blades * m[:, 0].sum()


def propeller_forces(panels, pressure, friction, *, blade_mask, rotation, blades, density,
                     shaft_speed_rps, diameter_m, advance_ratio) -> PropellerForces:
    """Thrust, torque and coefficients from the panel pressures and friction tractions.

    ``friction`` (N, 3) is the shear stress vector, ``blade_mask`` (N,) is 1 on blade panels.
    KT and KQ are the blades' (pressure + friction), as an open-water test reports them after
    the dummy-hub correction (ITTC 7.5-02-03-02.1); the hub's pressure force is returned
    separately as ``hub_thrust_coefficient``.
    """
    pressure_traction = -pressure[:, None] * panels.normals
    t_p, q_p = _thrust_torque(panels, pressure_traction * blade_mask[:, None], rotation, blades)
    t_h, _ = _thrust_torque(panels, pressure_traction * (1.0 - blade_mask[:, None]), rotation,
                            blades)
    t_f, q_f = _thrust_torque(panels, friction * blade_mask[:, None], rotation, blades)
    n, d = shaft_speed_rps, diameter_m
    kt_i = t_p / (density * n**2 * d**4)
    kq_i = q_p / (density * n**2 * d**5)
    kt = (t_p + t_f) / (density * n**2 * d**4)
    kq = (q_p + q_f) / (density * n**2 * d**5)
    j = advance_ratio
    return PropellerForces(
        thrust_N=t_p + t_f, torque_Nm=q_p + q_f,
        thrust_coefficient=kt, torque_coefficient=kq,
        efficiency=j * kt / (2.0 * jnp.pi * kq),
        thrust_coefficient_inviscid=kt_i, torque_coefficient_inviscid=kq_i,
        efficiency_inviscid=j * kt_i / (2.0 * jnp.pi * kq_i),
        hub_thrust_coefficient=t_h / (density * n**2 * d**4),
    )
