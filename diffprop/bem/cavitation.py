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


# ----------------------------------------------------------------------------------------
# Behind the hull (issue 28, item 5): the local cavitation number at every radius and blade
# angle in a wake, and the margins against the section pressure minima.

#: KS sharpness of :func:`margin_aggregate` (as :func:`smooth_minimum`'s for Cp): the soft
#: minimum lies below the true minimum by at most log(count) / sharpness (0.034 for 24 strips
#: x 72 angles) and by log(m) / sharpness when m values tie at the minimum; the outputs of
#: ``design.evaluate.behind_function`` carry the hard minimum beside it, so the bias is seen.
MARGIN_SHARPNESS = 200.0


def sigma_local(radius_m, theta_rad, axial_m_s, tangential_m_s, shaft_speed_rps,
                rotation: int, conditions: CavitationConditions, density):
    """Local cavitation number at radius r and blade angle theta (broadcasting arrays):

        sigma_l(r, theta) = (p_atm + rho g (h - r cos theta) - p_v)
                            / (0.5 rho [v_x^2 + (omega r - rotation v_t)^2])

    (issue 28 item 5; Carlton 2007 ch. 9). theta is the WAKE-TABLE angle: 0 at 12 o'clock
    (the blade pointing up, toward the free surface: depth h - r, the least static head),
    positive clockwise seen from aft; h = ``conditions.shaft_depth_m`` the shaft depth, so
    r cos theta is the height of the section above the shaft. v_x, v_t are the wake's axial
    and tangential velocities at (r, theta), m/s, v_t positive clockwise seen from aft: the
    relative tangential speed is omega r - rotation v_t (``kinematics``; the issue's
    "omega r + vt" with vt counted against the rotation), omega = 2 pi n.
    """
    r = jnp.asarray(radius_m, float)
    static = (conditions.atmospheric_pressure_Pa
              + density * GRAVITY_M_S2 * (conditions.shaft_depth_m - r * jnp.cos(theta_rad))
              - conditions.vapour_pressure_Pa)
    vt_rel = 2.0 * jnp.pi * shaft_speed_rps * r - rotation * tangential_m_s
    return static / (0.5 * density * (axial_m_s**2 + vt_rel**2))


def cavitation_margin(cp_min_local, sigma):
    """Margin against inception, m = sigma_l - (-Cp_min) = sigma_l + Cp_min (broadcasting).

    Both on the same dynamic pressure 0.5 rho V_R^2 (Cp_min = (p_min - p_inf) / (0.5 rho
    V_R^2) of the section in the same inflow): inception where -Cp_min >= sigma_l, i.e.
    m <= 0; m > 0 is the head left before the section's minimum pressure reaches p_v, in units
    of the section's dynamic pressure (an absolute margin; m / sigma_l is the relative one).
    """
    return sigma + cp_min_local


def margin_aggregate(margin, sharpness: float = MARGIN_SHARPNESS):
    """KS soft minimum of every margin (all axes): differentiable, and below the true minimum
    by at most log(margin.size) / sharpness (:data:`MARGIN_SHARPNESS`)."""
    return smooth_minimum(jnp.ravel(margin), axis=0, sharpness=sharpness)
