"""The hull as a pytree: body of revolution, wetted area, form factor, allowance, appendages."""

from __future__ import annotations

import jax.numpy as jnp

from diffprop._pytree import pytree_dataclass, static_field
from diffprop.hull.appendages import Appendages
from diffprop.hull.body import Body, myring_body, wetted_area
from diffprop.hull.form_factor import hoerner_body_form_factor


@pytree_dataclass
class Hull:
    """A hull for resistance estimates.

    body                   Myring body of revolution (:mod:`diffprop.hull.body`)
    correlation_allowance  CA, added to CT
    wetted_area_m2         given wetted area, or None to integrate it from ``body``
    form_factor            given k, or None for Hoerner's k from the body's D/L
    appendages             :class:`Appendages` or None
    """

    body: Body
    correlation_allowance: jnp.ndarray
    wetted_area_m2: jnp.ndarray | None = None
    form_factor: jnp.ndarray | None = None
    appendages: Appendages | None = None
    name: str = static_field(default="hull")

    @property
    def length_m(self):
        return self.body.length_m

    @property
    def diameter_m(self):
        return self.body.diameter_m


def hull_wetted_area(hull: Hull):
    """The given wetted area, else the body's integrated one (m^2)."""
    return wetted_area(hull.body) if hull.wetted_area_m2 is None else hull.wetted_area_m2


def hull_form_factor(hull: Hull):
    """The given k, else Hoerner's ``1.5 (D/L)^1.5 + 7 (D/L)^3``."""
    if hull.form_factor is None:
        return hoerner_body_form_factor(hull.body.length_m, hull.body.diameter_m)
    return hull.form_factor


def explicit_hull(length_m, diameter_m, *, wetted_area_m2=None, form_factor=None,
                  correlation_allowance=0.0, appendages=None, name="hull", **profile) -> Hull:
    """A hull from explicit dimensions; ``profile`` goes to :func:`myring_body`
    (nose_length_m, tail_length_m, nose_index, tail_angle_deg)."""
    def opt(v):
        return None if v is None else jnp.asarray(v, dtype=float)

    return Hull(body=myring_body(length_m, diameter_m, **profile),
                correlation_allowance=jnp.asarray(correlation_allowance, dtype=float),
                wetted_area_m2=opt(wetted_area_m2), form_factor=opt(form_factor),
                appendages=appendages, name=name)
