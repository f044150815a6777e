"""The propeller definition as pytrees: main dimensions and the radial blade table.

These are what a case file's ``[propeller]`` section and its ``blade_table`` CSV become
(:mod:`diffprop.io.propeller` does the parsing and validation). All arrays are leaves, so
``jax.grad`` can differentiate anything built from them with respect to the table values.
"""

from __future__ import annotations

import jax.numpy as jnp

from diffprop._pytree import pytree_dataclass, static_field


@pytree_dataclass
class BladeTable:
    """Radial distributions at stations ``r_R`` (hub .. 1), all non-dimensional.

    r_R       radius / tip radius R, strictly increasing
    c_D       chord / D (expanded chord length of the cylindrical section)
    P_D       pitch / D of the nose-tail line
    skew_deg  projected skew angle of the mid-chord from the generator line, deg,
              positive against the direction of rotation (ITTC)
    rake_D    generator-line rake / D, positive aft (downstream), without skew-induced rake
    t_D       maximum thickness / D
    f_c       maximum camber / chord (of the mean line, normal to the nose-tail line)
    """

    r_R: jnp.ndarray
    c_D: jnp.ndarray
    P_D: jnp.ndarray
    skew_deg: jnp.ndarray
    rake_D: jnp.ndarray
    t_D: jnp.ndarray
    f_c: jnp.ndarray


@pytree_dataclass
class Propeller:
    """A propeller: main dimensions (leaves) plus discrete choices (static).

    blade_roughness_m   equivalent sand roughness k_p of the blade surface, m; 0 (default) is
                        a smooth (model) blade. The ITTC-1978 strip friction uses its rough-
                        blade line C_F = (1.89 + 1.62 log10(c / k_p))^(-2.5) where k_p > 0
                        (:mod:`diffprop.bem.forces`); 30e-6 m is the ITTC standard for a
                        full-scale propeller.
    """

    table: BladeTable
    diameter_m: jnp.ndarray
    hub_radius_ratio: jnp.ndarray
    blade_roughness_m: jnp.ndarray = 0.0
    blades: int = static_field(default=3)
    rotation: int = static_field(default=1)          # +1 right-handed, -1 left-handed
    thickness_form: str = static_field(default="naca66mod")
    meanline: str = static_field(default="a=0.8")
    name: str = static_field(default="propeller")

    @property
    def radius_m(self):
        return 0.5 * self.diameter_m
