"""Water properties (ITTC 2011 correlations) and physical constants."""

from diffprop.fluid.constants import GRAVITY_M_S2, KNOT_M_S, STANDARD_ATMOSPHERE_PA
from diffprop.fluid.water import Water, water_properties

__all__ = ["GRAVITY_M_S2", "KNOT_M_S", "STANDARD_ATMOSPHERE_PA", "Water", "water_properties"]
