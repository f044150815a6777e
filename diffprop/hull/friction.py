"""Skin friction and the similarity numbers.

* Froude number on length: ``Fn = V / sqrt(g L)``.
* Reynolds number on length: ``Rn = V L / nu`` (the physical kinematic viscosity of the water).
* ITTC-1957 model-ship correlation line (ITTC 1957, 8th ITTC, Madrid):
  ``CF = 0.075 / (log10 Rn - 2)^2``, defined in :mod:`diffprop.fluid.friction_lines` (shared
  with the blade strip friction) and re-exported here for the hull's callers.
"""

from __future__ import annotations

import jax.numpy as jnp

from diffprop.fluid.constants import GRAVITY_M_S2
from diffprop.fluid.friction_lines import ittc57_friction_coefficient

__all__ = ["froude_number", "ittc57_friction_coefficient", "reynolds_number"]


def froude_number(speed_m_s, length_m, gravity_m_s2=GRAVITY_M_S2):
    """``Fn = V / sqrt(g L)``."""
    return jnp.asarray(speed_m_s) / jnp.sqrt(gravity_m_s2 * jnp.asarray(length_m))


def reynolds_number(speed_m_s, length_m, kinematic_viscosity_m2_s):
    """``Rn = V L / nu``."""
    return jnp.asarray(speed_m_s) * jnp.asarray(length_m) / jnp.asarray(kinematic_viscosity_m2_s)
