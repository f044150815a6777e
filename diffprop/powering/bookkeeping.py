"""Powering bookkeeping: efficiencies and powers of one condition at one speed (pure JAX).

Inputs: ship speed V_S, total resistance R_T, thrust deduction t, wake fraction w (the
volumetric mean of the effective wake, the case's ``wake_fraction``), mechanical efficiency
eta_M = eta_shaft eta_gearbox eta_other, and the propeller behind the hull at its shaft speed
n (thrust T, torque Q) with the open-water point of the thrust identity (J_T, eta_O).
Definitions (ITTC Recommended Procedure 7.5-02-03-01.4, "1978 ITTC Performance Prediction
Method"; Carlton 2007 ch. 6; the paper's Table 8):

    T     = R_T / (1 - t)                              required thrust
    V_A   = V_S (1 - w)                                mean advance speed
    J     = V_A / (n D),  KT = T / (rho n^2 D^4),  KQ = Q / (rho n^2 D^5)   (behind)
    J_T   : KT_ow(J_T) = KT                             thrust identity (open water, same n)
    eta_O = J_T KT_ow(J_T) / (2 pi KQ_ow(J_T))          open-water efficiency at J_T
    eta_B = T V_A / (2 pi n Q) = J KT / (2 pi KQ)       behind efficiency
    eta_R = eta_B / eta_O = (J / J_T) KQ_ow(J_T) / KQ   relative rotative efficiency
    eta_H = (1 - t) / (1 - w)                           hull efficiency
    eta_D = eta_H eta_B = PE / PD                       quasi-propulsive efficiency
    PE = R_T V_S,  PD = 2 pi n Q,  PB = PD / eta_M

so that eta_B = eta_O eta_R, eta_D = eta_H eta_B, PD = PE / eta_D and PB = PD / eta_M hold
exactly. The ITTC procedure writes eta_R = KQ_ow(J_T) / KQ and eta_H = (1 - t)/(1 - w_T) with
the thrust-identity (Taylor) wake 1 - w_T = J_T n D / V_S; here w is the case's volumetric
mean (issue 28: eta_H = (1 - t)/(1 - w), the paper's 1.307), and the factor J / J_T =
(1 - w)/(1 - w_T) moves into eta_R so that the chain stays consistent: eta_H eta_O eta_R is
the same product either way. In a uniform inflow J_T = J, w_T = w, and both forms agree
(eta_R = 1). :class:`PoweringPoint` carries KQ_ow / KQ and w_T as well.
"""

from __future__ import annotations

import jax.numpy as jnp

from diffprop._pytree import pytree_dataclass


@pytree_dataclass
class PoweringPoint:
    """One condition at one speed (SI units; every field a leaf)."""

    speed_m_s: jnp.ndarray
    resistance_N: jnp.ndarray
    thrust_N: jnp.ndarray                 # behind-hull thrust at n (= R_T / (1 - t) at the root)
    torque_Nm: jnp.ndarray
    shaft_speed_rps: jnp.ndarray
    advance_ratio: jnp.ndarray            # J = V_A / (n D), V_A = V_S (1 - w)
    thrust_coefficient: jnp.ndarray       # KT behind
    torque_coefficient: jnp.ndarray       # KQ behind
    thrust_identity_advance_ratio: jnp.ndarray   # J_T
    open_water_torque_coefficient: jnp.ndarray   # KQ_ow(J_T)
    eta_O: jnp.ndarray
    eta_R: jnp.ndarray
    eta_B: jnp.ndarray
    eta_H: jnp.ndarray
    eta_D: jnp.ndarray
    eta_M: jnp.ndarray
    effective_power_W: jnp.ndarray        # PE
    delivered_power_W: jnp.ndarray        # PD
    brake_power_W: jnp.ndarray            # PB
    torque_ratio: jnp.ndarray             # ITTC eta_R = KQ_ow(J_T) / KQ
    taylor_wake_fraction: jnp.ndarray     # w_T = 1 - J_T n D / V_S


def required_thrust(resistance_N, thrust_deduction):
    """T = R_T / (1 - t), N."""
    return resistance_N / (1.0 - thrust_deduction)


def advance_speed(speed_m_s, wake_fraction):
    """V_A = V_S (1 - w), m/s."""
    return speed_m_s * (1.0 - wake_fraction)


def powering_point(*, speed_m_s, resistance_N, thrust_deduction, wake_fraction, eta_M,
                   diameter_m, density_kg_m3, shaft_speed_rps, thrust_N, torque_Nm,
                   thrust_identity_advance_ratio, open_water_efficiency,
                   open_water_torque_coefficient) -> PoweringPoint:
    """The bookkeeping of the module docstring from the behind-hull T, Q at n and the
    open-water point (J_T, eta_O = eta_ow(J_T), KQ_ow(J_T)); traceable."""
    n, d, rho = shaft_speed_rps, diameter_m, density_kg_m3
    va = advance_speed(speed_m_s, wake_fraction)
    j = va / (n * d)
    kt = thrust_N / (rho * n**2 * d**4)
    kq = torque_Nm / (rho * n**2 * d**5)
    pd = 2.0 * jnp.pi * n * torque_Nm
    pe = resistance_N * speed_m_s
    eta_b = thrust_N * va / pd
    eta_h = (1.0 - thrust_deduction) / (1.0 - wake_fraction)
    eta_o = open_water_efficiency
    j_t = thrust_identity_advance_ratio
    return PoweringPoint(
        speed_m_s=speed_m_s, resistance_N=resistance_N, thrust_N=thrust_N,
        torque_Nm=torque_Nm, shaft_speed_rps=n, advance_ratio=j, thrust_coefficient=kt,
        torque_coefficient=kq, thrust_identity_advance_ratio=j_t,
        open_water_torque_coefficient=open_water_torque_coefficient,
        eta_O=eta_o, eta_R=eta_b / eta_o, eta_B=eta_b, eta_H=eta_h, eta_D=eta_h * eta_b,
        eta_M=eta_M, effective_power_W=pe, delivered_power_W=pd, brake_power_W=pd / eta_M,
        torque_ratio=open_water_torque_coefficient / kq,
        taylor_wake_fraction=1.0 - j_t * n * d / speed_m_s)


__all__ = ["PoweringPoint", "advance_speed", "powering_point", "required_thrust"]
