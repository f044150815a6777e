"""Design: parameterisation of the blade (B-spline offsets on a base propeller), differentiable
evaluation and sensitivities (``diffprop.design.evaluate``, imported on demand)."""

from diffprop.design.parameterisation import (
    DEFAULT_BOUNDS,
    DEFAULT_FAMILIES,
    FAMILIES,
    FAMILY_COLUMN,
    FAMILY_UNIT,
    DesignSpace,
    bounds,
    check_design,
    design_vector,
    flatten,
    make_design_space,
    offsets_at,
    station_offsets,
    to_propeller,
    unflatten,
    variable_labels,
)

__all__ = [
    "DEFAULT_BOUNDS",
    "DEFAULT_FAMILIES",
    "FAMILIES",
    "FAMILY_COLUMN",
    "FAMILY_UNIT",
    "DesignSpace",
    "bounds",
    "check_design",
    "design_vector",
    "flatten",
    "make_design_space",
    "offsets_at",
    "station_offsets",
    "to_propeller",
    "unflatten",
    "variable_labels",
]
