"""Skin-friction lines and the ITTC-1978 propeller section drag.

One home for the flat-plate friction correlations used by the hull resistance
(:mod:`diffprop.hull`) and the blade strip friction (:mod:`diffprop.bem.forces`), so that
neither imports the other.

* ITTC-1957 model-ship correlation line (8th ITTC, Madrid 1957)::

      C_F = 0.075 / (log10 Re - 2)^2

* ITTC-1978 propeller method, smooth blade (ITTC Recommended Procedure 7.5-02-03-01.4,
  "1978 ITTC Performance Prediction Method", the model propeller's section drag)::

      C_F = 0.044 Re^(-1/6) - 5 Re^(-2/3)

* ITTC-1978 propeller method, rough blade (same procedure, the full-scale propeller; the
  standard blade roughness is k_p = 30e-6 m)::

      C_F = (1.89 + 1.62 log10(c / k_p))^(-2.5)

* the propeller section drag of that method (both sides, form factor 1 + 2 t/c)::

      C_D = 2 (1 + 2 t/c) C_F

Re is the section (or body) Reynolds number V c / nu, c the chord, k_p the roughness height,
t/c the thickness-chord ratio. All functions are pure JAX and broadcast; their arguments are
held inside the range where the formulas are finite (below), so values and gradients stay
finite for any input, including a zero-chord tip strip (Re = 0, c = 0).
"""

from __future__ import annotations

import jax.numpy as jnp

#: Standard ITTC-1978 blade roughness of a full-scale propeller, m (7.5-02-03-01.4).
ITTC78_STANDARD_ROUGHNESS_M = 30e-6

# Floors below which each line is held constant (value and zero slope): ITTC-57 has its pole
# at Re = 100; the ITTC-78 smooth bracket turns negative below Re = 1.3e4; the rough line has
# its pole at c/k = 10^(-1.89/1.62) = 0.068 and is meant for c/k >> 1.
_ITTC57_MIN_RE = 1e3
_ITTC78_MIN_RE = 2e4
_ROUGH_MIN_CHORD_RATIO = 1.0


def ittc57_friction_coefficient(reynolds_number):
    """ITTC-1957 line ``C_F = 0.075 / (log10 Re - 2)^2`` (meaningful for Re > ~1e5).

    Re = 1e7 gives exactly 0.075 / 25 = 0.003. Below Re = 1e3 the argument is held at 1e3
    (log10 Re = 2 is a pole) only to keep values and gradients finite in unused branches;
    callers validate Re themselves.
    """
    rn = jnp.asarray(reynolds_number, dtype=float)
    rn_safe = jnp.where(rn > _ITTC57_MIN_RE, rn, _ITTC57_MIN_RE)
    return 0.075 / (jnp.log10(rn_safe) - 2.0) ** 2


def ittc78_smooth_friction_coefficient(reynolds_number):
    """ITTC-1978 smooth-blade line ``C_F = 0.044 Re^(-1/6) - 5 Re^(-2/3)`` (per side).

    The line of the model propeller's partly laminar boundary layer at Re ~ 1e5 .. 1e7: at
    Re = 1e6 it is 0.044/10 - 5/1e4 = 0.0039, 17 % below ITTC-57's 0.0047. The bracket is
    positive for Re > 1.3e4; below Re = 2e4 (only the last strip of a zero-chord tip gets
    there) the argument is held at 2e4, keeping values positive and gradients finite.
    """
    rn = jnp.asarray(reynolds_number, dtype=float)
    rn_safe = jnp.where(rn > _ITTC78_MIN_RE, rn, _ITTC78_MIN_RE)
    return 0.044 * rn_safe ** (-1.0 / 6.0) - 5.0 * rn_safe ** (-2.0 / 3.0)


def ittc78_rough_friction_coefficient(chord_m, roughness_m):
    """ITTC-1978 rough-blade line ``C_F = (1.89 + 1.62 log10(c / k_p))^(-2.5)`` (per side).

    ``chord_m`` c and ``roughness_m`` k_p in metres (k_p = 30e-6 m is the ITTC standard,
    :data:`ITTC78_STANDARD_ROUGHNESS_M`); c = 0.5 m with the standard k_p gives 0.00444. It
    does not depend on the Reynolds number (fully rough flow). Where c / k_p < 1 (a vanishing
    tip chord) the ratio is held at 1, and a roughness <= 0 is read as 1 m: the line has its
    pole at c/k_p = 0.068 and no meaning for k_p <= 0, so these holds only keep values and
    gradients finite where a caller selects the smooth line instead
    (:func:`ittc78_friction_coefficient`).
    """
    c = jnp.asarray(chord_m, dtype=float)
    k = jnp.asarray(roughness_m, dtype=float)
    k_safe = jnp.where(k > 0.0, k, 1.0)
    ratio = c / k_safe
    ratio_safe = jnp.where(ratio > _ROUGH_MIN_CHORD_RATIO, ratio, _ROUGH_MIN_CHORD_RATIO)
    return (1.89 + 1.62 * jnp.log10(ratio_safe)) ** -2.5


def ittc78_friction_coefficient(reynolds_number, chord_m, roughness_m):
    """The ITTC-1978 blade C_F: the rough line where ``roughness_m`` > 0, else the smooth one.

    :func:`ittc78_rough_friction_coefficient` (c / k_p) where k_p > 0,
    :func:`ittc78_smooth_friction_coefficient` (Re) where k_p = 0; both branches are finite
    for every input, so the selection (a ``jnp.where``) has finite gradients.
    """
    k = jnp.asarray(roughness_m, dtype=float)
    return jnp.where(k > 0.0, ittc78_rough_friction_coefficient(chord_m, k),
                     ittc78_smooth_friction_coefficient(reynolds_number))


def propeller_section_drag(friction_coefficient, thickness_chord_ratio):
    """ITTC-1978 propeller section drag ``C_D = 2 (1 + 2 t/c) C_F`` (both sides of the section).

    Based on the chord and the section inflow speed: the section drag per unit span is
    0.5 rho V_R^2 c C_D.
    """
    return 2.0 * (1.0 + 2.0 * jnp.asarray(thickness_chord_ratio)) * jnp.asarray(
        friction_coefficient)
