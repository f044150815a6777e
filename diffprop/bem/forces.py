"""Blade forces: pressure integration, section friction, KT, KQ, efficiency.

Pressure (paper eq. 8, with the sign convention of docs/architecture.md):
    F_p = - sum_i p_i n_i dS_i   over the key blade, times Z (the hub's force is reported
    separately: open-water KT, KQ are blade values after the dummy-hub correction).
Viscous correction (ITTC-style strip friction, Carlton 2007 ch. 6; the approach of PSF-2 and
PROPAN): each blade panel carries a wall shear stress along the local surface flow

    tau_i = 0.5 rho V_R(r)^2 (C_D(r) / 2) V_i / |V_i|

with C_D the section drag of the strip (both sides; each side carries half), V_R^2 =
V_A^2 + (2 pi n r)^2 the section inflow speed (the paper's eq. 7) and Re_s = V_R(r) c(r) / nu
the strip's Reynolds number. The section drag comes from the friction line
(``OpenWaterConditions.friction_line``; the lines are in :mod:`diffprop.fluid.friction_lines`):

* ``"ittc78"`` (default): the ITTC-1978 propeller method (ITTC 7.5-02-03-01.4),
  C_D = 2 (1 + 2 t/c) C_F with the smooth-blade C_F = 0.044 Re_s^(-1/6) - 5 Re_s^(-2/3),
  or, where the blade has a roughness k_p > 0 (``Propeller.blade_roughness_m``), the
  rough-blade C_F = (1.89 + 1.62 log10(c / k_p))^(-2.5);
* ``"ittc57"``: C_D = 2 (1 + k_s) C_F with the ITTC-1957 line C_F = 0.075 / (log10 Re_s - 2)^2
  and Hoerner's section form factor k_s = 2 (t/c) + 60 (t/c)^4 (a smooth, fully turbulent
  line; the roughness is not used);
* ``"constant"``: a given C_D (``OpenWaterConditions.section_drag``) at every radius, as
  PROPAN's strip drag (e.g. 0.008).

The magnitude uses the section's inflow speed V_R, not the local surface speed |V_i|: the form
factor is the ratio of a section's profile drag to the flat-plate friction at the SAME
free-stream speed, so it already contains the supervelocities (scaling by |V_i|^2 as well
counted them twice: +6 % in the friction torque of DTMB 4119 at J = 0.833). The hub carries no
friction (in open water its drag is not part of the blade thrust and behind the hull it
belongs to the hull).
Thrust toward -x (forward), torque the shaft torque (positive for a working propeller):
    T = -F_x,   Q = rotation * M_x,
    KT = T / (rho n^2 D^4),  KQ = Q / (rho n^2 D^5),  eta = J KT / (2 pi KQ)     (eq. 9)
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from diffprop._pytree import pytree_dataclass
from diffprop.fluid.friction_lines import (
    ittc57_friction_coefficient,
    ittc78_friction_coefficient,
    ittc78_smooth_friction_coefficient,
    propeller_section_drag,
)


def _safe_norm(v, eps=1e-30):
    s = jnp.sum(v * v, axis=-1)
    ok = s > eps
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, s, 1.0)), 0.0)


def section_form_factor(thickness_chord_ratio):
    """Hoerner's form factor of a foil section, 1 + k = 1 + 2 t/c + 60 (t/c)^4."""
    tc = jnp.asarray(thickness_chord_ratio)
    return 1.0 + 2.0 * tc + 60.0 * tc**4


def friction_traction(velocity, density, friction_factor, reference_speed):
    """Wall shear stress vector on each panel (Pa): 0.5 rho V_R^2 (C_D / 2) along the
    local flow direction V / |V| (``friction_factor`` C_D / 2 per panel, from
    :func:`section_friction`; ``reference_speed`` V_R per panel, m/s)."""
    speed = _safe_norm(velocity)
    unit = velocity / jnp.where(speed > 0, speed, 1.0)[..., None]
    magnitude = 0.5 * density * reference_speed**2 * friction_factor
    return magnitude[..., None] * unit


#: friction lines of ``OpenWaterConditions.friction_line``; the first is the default
FRICTION_LINES = ("ittc78", "ittc57", "constant")


def _is_zero(value) -> bool:
    """True where ``value`` is a concrete zero (False for a tracer or anything else)."""
    try:
        return float(value) == 0.0
    except (TypeError, jax.errors.ConcretizationTypeError):
        return False


def section_friction(section_reynolds, thickness_chord_ratio, line: str = "ittc78", *,
                     chord_m=None, roughness_m=0.0, section_drag=None):
    """The strips' per-side coefficient C_D / 2, for the shear stress 0.5 rho V_R^2 C_D / 2
    on each side (module docstring).

    ``line``: "ittc78" (default): (1 + 2 t/c) C_F with the ITTC-1978 smooth line, or the rough
    line where ``roughness_m`` k_p > 0 (which needs the strips' ``chord_m``);
    "ittc57": C_F (1 + k_s) with the ITTC-1957 line and Hoerner's form factor (roughness not
    used); "constant": ``section_drag`` / 2 at every strip (``section_drag`` is the total C_D
    of both sides). ``roughness_m`` may be traced (a leaf of the propeller): both ITTC-78
    branches are finite, so the selection has finite gradients.
    """
    if line == "ittc78":
        if chord_m is None:
            if not _is_zero(roughness_m):
                raise ValueError("the ITTC-78 rough-blade line needs chord_m")
            cf = ittc78_smooth_friction_coefficient(section_reynolds)
        else:
            cf = ittc78_friction_coefficient(section_reynolds, chord_m, roughness_m)
        return 0.5 * propeller_section_drag(cf, thickness_chord_ratio)
    if line == "ittc57":
        return (ittc57_friction_coefficient(section_reynolds)
                * section_form_factor(thickness_chord_ratio))
    if line == "constant":
        if section_drag is None:
            raise ValueError('friction line "constant" needs section_drag (the section C_D)')
        shape = jnp.broadcast_shapes(jnp.shape(section_reynolds), jnp.shape(thickness_chord_ratio))
        return jnp.full(shape, 0.5) * jnp.asarray(section_drag, dtype=float)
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
