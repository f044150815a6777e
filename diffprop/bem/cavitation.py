"""Cavitation indicators from the steady pressure field.

Per radial strip of the key blade:
* minimum pressure coefficient on the section, Cp_min(r) = min over the section of
  (p - p_0) / (0.5 rho V_R^2),  V_R^2 = V_A^2 + (2 pi n r)^2  (paper eq. 7);
* local cavitation number with the blade at the top of the disc (the shallowest, worst
  position): sigma(r) = (p_atm + rho g (h - r) - p_v) / (0.5 rho V_R^2), h the shaft depth;
* inception where -Cp_min(r) > sigma(r) (Carlton 2007 ch. 9: the cavitation bucket criterion).

``smooth_minimum`` is the Kreisselmeier-Steinhauser soft minimum used by the optimiser (a
plain min is not differentiable): KS(x) = -1/rho log(sum exp(-rho x)) + const, which lies below
the true minimum by at most log(n) / rho.
"""

from __future__ import annotations

import jax.numpy as jnp
from jax.scipy.special import logsumexp

from diffprop._pytree import pytree_dataclass
from diffprop.bem.kinematics import section_speed_squared
from diffprop.fluid.constants import GRAVITY_M_S2


@pytree_dataclass
class CavitationConditions:
    shaft_depth_m: float
    atmospheric_pressure_Pa: float
    vapour_pressure_Pa: float


def smooth_minimum(values, axis=-1, sharpness: float = 200.0):
    """KS soft minimum along ``axis`` (within log(n)/sharpness below the minimum)."""
    return -logsumexp(-sharpness * values, axis=axis) / sharpness



def section_pressure_coefficient(pressure_grid, strip_radius_m, axial_speed, shaft_speed_rps,
                                 density):
    """Cp = (p - p0) / (0.5 rho V_R^2) on a (2NC, MC) blade grid."""
    vr2 = section_speed_squared(strip_radius_m, axial_speed, shaft_speed_rps)
    return pressure_grid / (0.5 * density * vr2)[None, :]


def local_cavitation_number(conditions: CavitationConditions, strip_radius_m, axial_speed,
                            shaft_speed_rps, density):
    vr2 = section_speed_squared(strip_radius_m, axial_speed, shaft_speed_rps)
    static = (conditions.atmospheric_pressure_Pa
              + density * GRAVITY_M_S2 * (conditions.shaft_depth_m - strip_radius_m)
              - conditions.vapour_pressure_Pa)
    return static / (0.5 * density * vr2)


def cavitation_summary(cp_grid, sigma):
    """(-Cp_min per strip, sigma per strip, inception flag, margin = min(sigma + Cp_min))."""
    cp_min = jnp.min(cp_grid, axis=0)
    margin = sigma + cp_min
    return -cp_min, sigma, jnp.any(margin < 0.0), jnp.min(margin)
