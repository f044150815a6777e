"""Appendage drag (hydroplanes, sail, rudders, fins): area + section + form factor.

For each appendage kind i (``count_i`` identical items of chord c_i, planform area A_i,
thickness ratio t/c):

* wetted area of one item ``S_i = A_i (1.977 + 0.52 t/c)`` (both sides of a foil of moderate
  thickness; Raymer, *Aircraft Design: A Conceptual Approach*, ch. 7, the exposed-planform
  rule for wings and tails, t/c > 0.05);
* friction ``CF_i`` from the ITTC-1957 line at the chord Reynolds number ``V c_i / nu``;
* form factor ``k_i`` (Hoerner 1965, 2-D section: ``2 t/c + 60 (t/c)^4``) or a given value;
* ``R_app = 1/2 rho V^2 sum_i count_i S_i CF_i (1 + k_i)``.
"""

from __future__ import annotations

import jax.numpy as jnp

from diffprop._pytree import pytree_dataclass, static_field
from diffprop.hull.form_factor import hoerner_foil_form_factor
from diffprop.hull.friction import ittc57_friction_coefficient, reynolds_number

APPENDAGE_KINDS = ("hydroplane", "sail", "rudder", "fin", "other")


@pytree_dataclass
class Appendages:
    """All appendages as stacked arrays of shape (n,). ``form_factor`` is used where
    ``hoerner`` is False; where True, k comes from the thickness ratio."""

    planform_area_m2: jnp.ndarray
    chord_m: jnp.ndarray
    thickness_chord_ratio: jnp.ndarray
    count: jnp.ndarray
    form_factor: jnp.ndarray
    hoerner: tuple = static_field(default=())
    names: tuple = static_field(default=())
    kinds: tuple = static_field(default=())


def appendages(items: list[dict]) -> Appendages:
    """Build :class:`Appendages` from dicts with keys name, kind, count, chord_m,
    planform_area_m2, thickness_chord_ratio, form_factor (a number or ``"hoerner"``)."""
    def col(key):
        return jnp.asarray([float(it[key]) for it in items], dtype=float)

    hoerner = tuple(it.get("form_factor", "hoerner") == "hoerner" for it in items)
    k = jnp.asarray([0.0 if h else float(it["form_factor"])
                     for h, it in zip(hoerner, items, strict=True)], dtype=float)
    return Appendages(planform_area_m2=col("planform_area_m2"), chord_m=col("chord_m"),
                      thickness_chord_ratio=col("thickness_chord_ratio"), count=col("count"),
                      form_factor=k, hoerner=hoerner,
                      names=tuple(str(it.get("name", f"appendage{i}")) for i, it in
                                  enumerate(items)),
                      kinds=tuple(str(it.get("kind", "other")) for it in items))


def appendage_wetted_area(app: Appendages):
    """Wetted area of each item, ``A (1.977 + 0.52 t/c)`` (Raymer, ch. 7), m^2, shape (n,)."""
    return app.planform_area_m2 * (1.977 + 0.52 * app.thickness_chord_ratio)


def appendage_form_factor(app: Appendages):
    """k of each item (Hoerner's section form factor or the given number)."""
    use = jnp.asarray(app.hoerner, dtype=bool)
    return jnp.where(use, hoerner_foil_form_factor(app.thickness_chord_ratio), app.form_factor)


def appendage_drag_area(app: Appendages | None, speed_m_s, kinematic_viscosity_m2_s):
    """``sum count S CF (1 + k)`` (m^2): multiply by 1/2 rho V^2 for the drag in N."""
    if app is None or len(app.names) == 0:
        return jnp.zeros_like(jnp.asarray(speed_m_s, dtype=float))
    speed = jnp.asarray(speed_m_s, dtype=float)
    rn = reynolds_number(speed[..., None], app.chord_m, kinematic_viscosity_m2_s)
    cf = ittc57_friction_coefficient(rn)
    terms = app.count * appendage_wetted_area(app) * cf * (1.0 + appendage_form_factor(app))
    return jnp.sum(terms, axis=-1)
