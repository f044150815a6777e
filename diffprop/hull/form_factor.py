"""Form factors ``k`` (viscous pressure drag as a fraction of the flat-plate friction).

* Body of revolution, Hoerner (1965) *Fluid-Dynamic Drag*, ch. 6 (streamlined bodies of revolution,
  drag on wetted area): ``CD / CF = 1 + 1.5 (D/L)^1.5 + 7 (D/L)^3``, i.e.
  ``k = 1.5 (D/L)^1.5 + 7 (D/L)^3``. For L/D = 6.14: k = 0.1288.
* Two-dimensional foil section (hydroplanes, rudders, sail), Hoerner (1965) ch. 6 (section drag):
  ``CD / CF = 1 + 2 (t/c) + 60 (t/c)^4``, i.e. ``k = 2 t/c + 60 (t/c)^4``. For t/c = 0.10:
  k = 0.206.
"""

from __future__ import annotations

import jax.numpy as jnp


def hoerner_body_form_factor(length_m, diameter_m):
    """``k = 1.5 (D/L)^1.5 + 7 (D/L)^3`` (Hoerner 1965, ch. 6)."""
    d_l = jnp.asarray(diameter_m) / jnp.asarray(length_m)
    return 1.5 * d_l * jnp.sqrt(d_l) + 7.0 * d_l**3


def hoerner_foil_form_factor(thickness_chord_ratio):
    """``k = 2 t/c + 60 (t/c)^4`` (Hoerner 1965, ch. 6)."""
    tc = jnp.asarray(thickness_chord_ratio)
    return 2.0 * tc + 60.0 * tc**4
