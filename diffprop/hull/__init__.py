"""Hull resistance, submerged and near the surface.

    from diffprop.hull import resistance, Hull, Condition, explicit_hull
    from diffprop.fluid import water_properties
    hull = explicit_hull(21.5, 3.5, correlation_allowance=4e-4)
    r = resistance(hull, water_properties("sea", 15.0), 8 * KNOT_M_S, Condition(name="submerged"))
    r.RT_kN, r.PE_kW

Modules: ``friction`` (ITTC-57), ``form_factor`` (Hoerner), ``appendages``, ``body`` (Myring
body of revolution: wetted area, volume, sectional areas), ``wave`` (Havelock), ``given``
(monotone interpolation of given curves), ``hull`` (the Hull pytree), ``resistance`` (the entry).
"""

from diffprop.hull.appendages import Appendages, appendages
from diffprop.hull.body import Body, myring_body, prismatic_coefficient, volume, wetted_area
from diffprop.hull.given import GivenCurve, given_curve
from diffprop.hull.hull import Hull, explicit_hull, hull_form_factor, hull_wetted_area
from diffprop.hull.resistance import Condition, ResistanceResult, check_condition, resistance

__all__ = [
    "Appendages", "Body", "Condition", "GivenCurve", "Hull", "ResistanceResult", "appendages",
    "check_condition", "explicit_hull", "given_curve", "hull_form_factor", "hull_wetted_area",
    "myring_body", "prismatic_coefficient", "resistance", "volume", "wetted_area",
]
