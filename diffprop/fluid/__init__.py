"""Water properties (ITTC 2011 correlations), physical constants and skin-friction lines
(ITTC-1957; ITTC-1978 smooth and rough blade, propeller section drag)."""

from diffprop.fluid.constants import GRAVITY_M_S2, KNOT_M_S, STANDARD_ATMOSPHERE_PA
from diffprop.fluid.friction_lines import (
    ITTC78_STANDARD_ROUGHNESS_M,
    ittc57_friction_coefficient,
    ittc78_friction_coefficient,
    ittc78_rough_friction_coefficient,
    ittc78_smooth_friction_coefficient,
    propeller_section_drag,
)
from diffprop.fluid.water import Water, water_properties

__all__ = ["GRAVITY_M_S2", "ITTC78_STANDARD_ROUGHNESS_M", "KNOT_M_S", "STANDARD_ATMOSPHERE_PA",
           "Water", "ittc57_friction_coefficient", "ittc78_friction_coefficient",
           "ittc78_rough_friction_coefficient", "ittc78_smooth_friction_coefficient",
           "propeller_section_drag", "water_properties"]
