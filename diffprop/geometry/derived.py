"""Derived quantities of a propeller: area ratios, mean pitch, blade volume, section properties.

All integrals run over the **interpolated** distributions of :func:`radial.interpolate_table`
(the same ones the mesh uses), by composite Gauss-Legendre quadrature with one panel per table
interval (plus the hub gap and the tip gap where the table does not reach them), in the variable
``s = sqrt(1 - r/R)`` (``r = 1 - s^2``, ``dr = 2 s ds``). On each interval the pchip cubic times
the tip factor ``sqrt(1 - r/R)`` is then a polynomial in s, so the quadrature is exact for the
chord and volume integrals (to round-off) also with a zero tip chord. Pure JAX: ``jax.grad``
works w.r.t. every table value, diameter and hub ratio.

Definitions (Carlton, *Marine Propellers and Propulsion*, ch. 3), R = D/2, Z blades:

* expanded area ratio  ``EAR = Z / (pi R^2) int_{r_h}^{R} c dr = (2 Z / pi) int c_D d(r/R)``;
* developed area ratio: the helical chord arcs laid out at their radius; with cylindrical
  sections the arc length equals the expanded chord, so ``DAR = EAR`` exactly in this model;
* projected area ratio: the outline seen along the shaft. The nose-tail line of the section at r
  spans the angles ``theta_s -+ c cos(phi) / (2 r)`` (skew shifts both edges alike), so
  ``PAR = Z / (pi R^2) int r (theta_TE - theta_LE) dr = (2 Z / pi) int c_D cos(phi) d(r/R)``,
  ``cos phi = pi (r/R) / sqrt((pi r/R)^2 + (P/D)^2)``;
* mean pitch: **blade-area (chord) weighted**, ``P_mean = int P c dr / int c dr``;
* blade volume ``V = int A_sec dr``, ``A_sec = A_T c t_max`` (A_T from
  :func:`sections.thickness_area_factor`; camber changes A_sec only at second order), i.e.
  ``V = A_T D^3 / 2 int c_D t_D d(r/R)`` per blade;
* section modulus (symmetric section about the chord line, camber neglected):
  ``Z_s = (1/6) int T^3 dx * c t_max^2``.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from diffprop.geometry import radial, sections
from diffprop.geometry.propeller import Propeller

__all__ = [
    "radial_quadrature",
    "expanded_area_ratio",
    "developed_area_ratio",
    "projected_area_ratio",
    "mean_pitch_ratio",
    "blade_volume_m3",
    "derived_quantities",
]

_GL_POINTS = 10


def _zero_tip(propeller: Propeller, zero_tip_chord):
    if zero_tip_chord is None:
        return radial.has_zero_tip_chord(propeller.table)
    return bool(zero_tip_chord)


def radial_quadrature(propeller: Propeller, *, r_from=None, n: int = _GL_POINTS):
    """Nodes ``r/R`` and weights (in d(r/R)) covering ``[r_from, 1]`` (default from the hub).

    Break points: r_from, the table stations (those below r_from moved to it), 1; ``n``
    Gauss-Legendre points per interval in ``s = sqrt(1 - r/R)``. Zero-length intervals get
    zero weight, so the node count is static.
    """
    r = jnp.asarray(propeller.table.r_R, dtype=float)
    lo = propeller.hub_radius_ratio if r_from is None else r_from
    lo = jnp.asarray(lo, dtype=float)
    breaks = jnp.concatenate([lo[None], jnp.maximum(r, lo), jnp.ones(1)])
    s_breaks = radial._safe_sqrt(1.0 - breaks)             # decreasing
    g, w = np.polynomial.legendre.leggauss(n)
    s_a, s_b = s_breaks[1:], s_breaks[:-1]                  # s_a <= s_b
    half = 0.5 * (s_b - s_a)
    s = half[:, None] * g[None, :] + 0.5 * (s_a + s_b)[:, None]
    weights = half[:, None] * w[None, :] * 2.0 * s          # d(r/R) = 2 s ds
    return (1.0 - s * s).ravel(), weights.ravel()


class _Values:
    def __init__(self, r_R, values):
        self.r_R = r_R
        self.__dict__.update(values)


def _distributions(propeller, zero_tip_chord, r_from=None, fields=("c_D",)):
    zero_tip = _zero_tip(propeller, zero_tip_chord)
    r_q, w = radial_quadrature(propeller, r_from=r_from)
    values = radial.interpolate_fields(propeller.table, r_q, tuple(fields),
                                       zero_tip_chord=zero_tip)
    return _Values(r_q, values), w


def expanded_area_ratio(propeller: Propeller, *, zero_tip_chord: bool | None = None,
                        r_from=None):
    """``EAR = (2 Z / pi) int_{r_from}^{1} c_D d(r/R)`` (r_from defaults to the hub ratio).

    ``zero_tip_chord`` must be given under jit/grad (None: detected on the concrete table).
    """
    t, w = _distributions(propeller, zero_tip_chord, r_from)
    return 2.0 * propeller.blades / jnp.pi * jnp.sum(w * t.c_D)


def developed_area_ratio(propeller: Propeller, *, zero_tip_chord: bool | None = None):
    """Developed area ratio; equals the expanded one for cylindrical sections (module doc)."""
    return expanded_area_ratio(propeller, zero_tip_chord=zero_tip_chord)


def projected_area_ratio(propeller: Propeller, *, zero_tip_chord: bool | None = None):
    """``PAR = Z / (pi R^2) int r (theta_TE - theta_LE) dr`` with the nose-tail-line edges
    ``theta_{LE,TE} = theta_s -+ c cos(phi) / (2 r)``, ``tan phi = P / (2 pi r)``."""
    t, w = _distributions(propeller, zero_tip_chord, fields=("c_D", "P_D", "skew_deg"))
    cos_phi = jnp.pi * t.r_R / jnp.sqrt((jnp.pi * t.r_R) ** 2 + t.P_D**2)
    skew = jnp.deg2rad(t.skew_deg)
    half_span = t.c_D * cos_phi / t.r_R                     # (c/D) cos(phi) / (r/R) = c cos / 2r
    theta_le, theta_te = skew - half_span, skew + half_span
    return 2.0 * propeller.blades / jnp.pi * jnp.sum(w * 0.5 * t.r_R * (theta_te - theta_le))


def mean_pitch_ratio(propeller: Propeller, *, zero_tip_chord: bool | None = None):
    """Blade-area weighted mean pitch ratio ``int P_D c_D dr / int c_D dr``."""
    t, w = _distributions(propeller, zero_tip_chord, fields=("c_D", "P_D"))
    return jnp.sum(w * t.P_D * t.c_D) / jnp.sum(w * t.c_D)


def blade_volume_m3(propeller: Propeller, *, zero_tip_chord: bool | None = None,
                    trailing_edge: str = "close"):
    """Volume of one blade, ``A_T D^3 / 2 int c_D t_D d(r/R)`` (m^3)."""
    t, w = _distributions(propeller, zero_tip_chord, fields=("c_D", "t_D"))
    a_t = sections.thickness_area_factor(propeller.thickness_form, trailing_edge)
    return a_t * propeller.diameter_m**3 / 2.0 * jnp.sum(w * t.c_D * t.t_D)


def derived_quantities(propeller: Propeller, *, trailing_edge: str = "close") -> dict:
    """Derived quantities as plain floats (for printing and tests); concrete propeller only.

    Keys: expanded_area_ratio (hub..tip), expanded_area_ratio_table_range (first station..tip),
    developed_area_ratio, projected_area_ratio, mean_pitch_ratio (chord weighted),
    pitch_ratio_0.7R, max_chord_ratio, max_chord_r_R, blade_area_m2 (expanded, one blade),
    blade_volume_m3 (one blade), section_area_coefficient, section_modulus_coefficient,
    root_section_modulus_m3 (at the hub), zero_tip_chord (1.0 / 0.0).
    """
    zero_tip = radial.has_zero_tip_chord(propeller.table)
    hub = propeller.hub_radius_ratio
    ear = float(expanded_area_ratio(propeller, zero_tip_chord=zero_tip))
    ear_table = float(expanded_area_ratio(propeller, zero_tip_chord=zero_tip,
                                          r_from=propeller.table.r_R[0]))
    fine = jnp.linspace(hub, 1.0, 2001)
    t = radial.interpolate_table(propeller.table, fine, hub_radius_ratio=hub,
                                 zero_tip_chord=zero_tip)
    at07 = radial.interpolate_table(propeller.table, jnp.array([0.7]), hub_radius_ratio=hub,
                                    zero_tip_chord=zero_tip)
    root = radial.interpolate_table(propeller.table, jnp.asarray(hub)[None],
                                    hub_radius_ratio=hub, zero_tip_chord=zero_tip)
    props = sections.section_properties(propeller.thickness_form, trailing_edge)
    d = float(propeller.diameter_m)
    k = int(np.argmax(np.asarray(t.c_D)))
    return {
        "expanded_area_ratio": ear,
        "expanded_area_ratio_table_range": ear_table,
        "developed_area_ratio": float(developed_area_ratio(propeller, zero_tip_chord=zero_tip)),
        "projected_area_ratio": float(projected_area_ratio(propeller, zero_tip_chord=zero_tip)),
        "mean_pitch_ratio": float(mean_pitch_ratio(propeller, zero_tip_chord=zero_tip)),
        "pitch_ratio_0.7R": float(at07.P_D[0]),
        "max_chord_ratio": float(t.c_D[k]),
        "max_chord_r_R": float(t.r_R[k]),
        "blade_area_m2": ear * np.pi * d * d / 4.0 / propeller.blades,
        "blade_volume_m3": float(blade_volume_m3(propeller, zero_tip_chord=zero_tip,
                                                 trailing_edge=trailing_edge)),
        "section_area_coefficient": props["area_coefficient"],
        "section_modulus_coefficient": props["modulus_coefficient"],
        "root_section_modulus_m3": props["modulus_coefficient"] * float(root.c_D[0])
        * float(root.t_D[0]) ** 2 * d**3,
        "zero_tip_chord": 1.0 if zero_tip else 0.0,
    }
