"""Skin friction and the similarity numbers.

* Froude number on length: ``Fn = V / sqrt(g L)``.
* Reynolds number on length: ``Rn = V L / nu`` (the physical kinematic viscosity of the water).
* ITTC-1957 model-ship correlation line (ITTC 1957, 8th ITTC, Madrid):
  ``CF = 0.075 / (log10 Rn - 2)^2``.
"""

from __future__ import annotations

import jax.numpy as jnp

from diffprop.fluid.constants import GRAVITY_M_S2


def froude_number(speed_m_s, length_m, gravity_m_s2=GRAVITY_M_S2):
    """``Fn = V / sqrt(g L)``."""
    return jnp.asarray(speed_m_s) / jnp.sqrt(gravity_m_s2 * jnp.asarray(length_m))


def reynolds_number(speed_m_s, length_m, kinematic_viscosity_m2_s):
    """``Rn = V L / nu``."""
    return jnp.asarray(speed_m_s) * jnp.asarray(length_m) / jnp.asarray(kinematic_viscosity_m2_s)


def ittc57_friction_coefficient(reynolds_number):
    """ITTC-1957 line ``CF = 0.075 / (log10 Rn - 2)^2`` (meaningful for Rn > ~1e5).

    Rn = 1e7 gives exactly 0.075 / 25 = 0.003. The argument is clamped away from Rn <= 100
    (log10 Rn = 2, a pole) only to keep values and gradients finite in unused branches;
    callers validate Rn themselves.
    """
    rn = jnp.asarray(reynolds_number, dtype=float)
    rn_safe = jnp.where(rn > 1e3, rn, 1e3)
    return 0.075 / (jnp.log10(rn_safe) - 2.0) ** 2
