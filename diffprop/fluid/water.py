"""Fresh- and sea-water properties vs temperature (and salinity), pure JAX.

The correlations are the ones behind ITTC Recommended Procedure 7.5-02-01-03 (2011),
"Fresh Water and Seawater Properties", whose tables they reproduce to about 0.02 %
(see ``tests/test_water.py`` and ``docs/resistance.md``):

* density of pure water: the SMOW polynomial (Bigg 1967) used by the UNESCO 1981
  one-atmosphere equation of state of sea water (EOS-80, Millero & Poisson 1981); density of
  sea water: EOS-80 at atmospheric pressure, salinity S in g/kg (practical salinity);
* dynamic viscosity: Sharqawy, Lienhard & Zubair (2010), eqs. (22)-(23), a fit to the IAPWS 2008
  pure-water release with the salinity correction of Isdale et al. (1972);
* vapour pressure of pure water: Hyland & Wexler (1983) (ASHRAE); of sea water: Raoult's law
  with the osmotic coefficient, Sharqawy et al. (2010) eq. (29).

Valid (and validated by :mod:`diffprop.io.hull_case`) for 0 <= t <= 40 C and 0 <= S <= 42 g/kg.
Everything is differentiable in temperature and salinity.
"""

from __future__ import annotations

import jax.numpy as jnp

from diffprop._pytree import pytree_dataclass, static_field

WATER_KINDS = ("sea", "fresh")
DEFAULT_SEA_SALINITY_G_KG = 35.0
TEMPERATURE_RANGE_C = (0.0, 40.0)
SALINITY_RANGE_G_KG = (0.0, 42.0)


@pytree_dataclass
class Water:
    """Water properties at one temperature (all leaves, SI units)."""

    density_kg_m3: jnp.ndarray
    kinematic_viscosity_m2_s: jnp.ndarray
    vapour_pressure_Pa: jnp.ndarray
    temperature_C: jnp.ndarray
    salinity_g_kg: jnp.ndarray
    kind: str = static_field(default="sea")

    @property
    def dynamic_viscosity_Pa_s(self):
        return self.density_kg_m3 * self.kinematic_viscosity_m2_s


def pure_water_density(temperature_C):
    """SMOW density, kg/m3 (Bigg 1967; UNESCO 1981 eq. 14):
    rho_w = 999.842594 + 6.793952e-2 t - 9.095290e-3 t^2 + 1.001685e-4 t^3
            - 1.120083e-6 t^4 + 6.536332e-9 t^5."""
    t = jnp.asarray(temperature_C, dtype=float)
    return (999.842594 + t * (6.793952e-2 + t * (-9.095290e-3 + t * (1.001685e-4
            + t * (-1.120083e-6 + t * 6.536332e-9)))))


def sea_water_density(temperature_C, salinity_g_kg=DEFAULT_SEA_SALINITY_G_KG):
    """EOS-80 at one atmosphere (Millero & Poisson 1981; UNESCO 1981 eq. 13), kg/m3:
    rho = rho_w + A S + B S^1.5 + C S^2 with
    A = 8.24493e-1 - 4.0899e-3 t + 7.6438e-5 t^2 - 8.2467e-7 t^3 + 5.3875e-9 t^4,
    B = -5.72466e-3 + 1.0227e-4 t - 1.6546e-6 t^2, C = 4.8314e-4.
    S^1.5 is written as S*sqrt(S) with a safe square root so d/dS stays finite at S = 0."""
    t = jnp.asarray(temperature_C, dtype=float)
    s = jnp.asarray(salinity_g_kg, dtype=float)
    a = 8.24493e-1 + t * (-4.0899e-3 + t * (7.6438e-5 + t * (-8.2467e-7 + t * 5.3875e-9)))
    b = -5.72466e-3 + t * (1.0227e-4 - t * 1.6546e-6)
    c = 4.8314e-4
    s_pos = jnp.where(s > 0.0, s, 1.0)
    s15 = jnp.where(s > 0.0, s_pos * jnp.sqrt(s_pos), 0.0)
    return pure_water_density(t) + a * s + b * s15 + c * s * s


def pure_water_dynamic_viscosity(temperature_C):
    """Pa s; Sharqawy et al. (2010) eq. (23), fit to IAPWS 2008 (+-0.05 %, 0-180 C):
    mu_w = 4.2844e-5 + 1 / (0.157 (t + 64.993)^2 - 91.296)."""
    t = jnp.asarray(temperature_C, dtype=float)
    return 4.2844e-5 + 1.0 / (0.157 * (t + 64.993) ** 2 - 91.296)


def sea_water_dynamic_viscosity(temperature_C, salinity_g_kg=DEFAULT_SEA_SALINITY_G_KG):
    """Pa s; Sharqawy et al. (2010) eq. (22) (Isdale et al. 1972), S in kg/kg:
    mu_sw = mu_w (1 + A S + B S^2), A = 1.541 + 1.998e-2 t - 9.52e-5 t^2,
    B = 7.974 - 7.561e-2 t + 4.724e-4 t^2."""
    t = jnp.asarray(temperature_C, dtype=float)
    s = jnp.asarray(salinity_g_kg, dtype=float) * 1e-3
    a = 1.541 + 1.998e-2 * t - 9.52e-5 * t * t
    b = 7.974 - 7.561e-2 * t + 4.724e-4 * t * t
    return pure_water_dynamic_viscosity(t) * (1.0 + a * s + b * s * s)


def pure_water_vapour_pressure(temperature_C):
    """Pa; Hyland & Wexler (1983) (ASHRAE Fundamentals), T in kelvin:
    ln p = -5.8002206e3/T + 1.3914993 - 4.8640239e-2 T + 4.1764768e-5 T^2
           - 1.4452093e-8 T^3 + 6.5459673 ln T."""
    tk = jnp.asarray(temperature_C, dtype=float) + 273.15
    ln_p = (-5.8002206e3 / tk + 1.3914993 - 4.8640239e-2 * tk + 4.1764768e-5 * tk**2
            - 1.4452093e-8 * tk**3 + 6.5459673 * jnp.log(tk))
    return jnp.exp(ln_p)


def sea_water_vapour_pressure(temperature_C, salinity_g_kg=DEFAULT_SEA_SALINITY_G_KG):
    """Pa; Sharqawy et al. (2010) eq. (29): p_sw = p_w / (1 + 0.57357 S / (1000 - S)), S in g/kg."""
    s = jnp.asarray(salinity_g_kg, dtype=float)
    return pure_water_vapour_pressure(temperature_C) / (1.0 + 0.57357 * s / (1000.0 - s))


def water_properties(kind: str = "sea", temperature_C=15.0, salinity_g_kg=None) -> Water:
    """Water at ``temperature_C``: ``kind`` is ``"sea"`` (salinity default 35 g/kg) or
    ``"fresh"`` (salinity 0). Differentiable in temperature and salinity."""
    if kind not in WATER_KINDS:
        raise ValueError(f"water kind {kind!r} must be one of {WATER_KINDS}")
    t = jnp.asarray(temperature_C, dtype=float)
    if kind == "fresh":
        if salinity_g_kg is not None:
            raise ValueError("fresh water has no salinity; use kind='sea' with a salinity")
        s = jnp.zeros_like(t)
        rho = pure_water_density(t)
        mu = pure_water_dynamic_viscosity(t)
        pv = pure_water_vapour_pressure(t)
    else:
        s = jnp.asarray(DEFAULT_SEA_SALINITY_G_KG if salinity_g_kg is None else salinity_g_kg,
                        dtype=float)
        rho = sea_water_density(t, s)
        mu = sea_water_dynamic_viscosity(t, s)
        pv = sea_water_vapour_pressure(t, s)
    return Water(density_kg_m3=rho, kinematic_viscosity_m2_s=mu / rho, vapour_pressure_Pa=pv,
                 temperature_C=t, salinity_g_kg=s, kind=kind)
