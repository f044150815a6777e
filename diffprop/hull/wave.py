"""Wave-making resistance of a deeply-but-not-infinitely submerged body (linear theory).

Havelock (1932), "The theory of wave resistance", Proc. R. Soc. A 138, 339-348: a distribution of
sources of strength m (potential m / r, outflux 4 pi m) moving at speed U in deep water, all at
depth h below the undisturbed free surface, has the wave resistance

    R_w = 16 pi rho kappa0^2 int_0^{pi/2} |H|^2 exp(-2 kappa0 h sec^2 theta) sec^3 theta dtheta

with ``kappa0 = g / U^2`` and the Kochin function
``H(theta) = int m(x) exp(i kappa0 x sec theta) dx``
(for sources on the axis; the integrand is even in theta so the half range carries a factor 2).

* **Body of revolution** (Havelock 1932, slender-body source line on the axis): the axial
  source density is ``m(x) = U A'(x) / (4 pi)`` where A(x) is the sectional area (the flux of a
  slender body, Lighthill / Newman 1977 ch. 7). A'(x) comes from :mod:`diffprop.hull.body`.
* **Sphere** (Havelock 1928, "Wave resistance", Proc. R. Soc. A 118): the exact singularity of a
  sphere of radius a in a uniform stream is a dipole of moment ``M = a^3 U / 2`` at its centre,
  so ``|H|^2 = kappa0^2 sec^2(theta) M^2`` and

      R_w = 4 pi rho g kappa0^3 a^6 int_0^{pi/2} sec^5 theta exp(-2 kappa0 f sec^2 theta) dtheta
          = pi rho g kappa0^3 a^6 exp(-kappa0 f) [K0(kappa0 f) + (1 + 1/(2 kappa0 f)) K1(kappa0 f)]

  (the closed form follows with sec^2 theta = cosh^2(u/2); :func:`havelock_sphere_closed_form`).

The theta integral is taken in ``t = tan(theta)`` (``sec^3 theta dtheta = sqrt(1 + t^2) dt``) by
Gauss-Legendre on ``0 <= t <= t_max`` with ``2 kappa0 h t_max^2 = 2 * 23`` (the neglected tail is
below exp(-46) of the integrand at t = 0). The result decays like exp(-2 kappa0 h) with depth.

Validity: linear theory with the body's own (unbounded-fluid) singularities; it is used only while
the crown is at least ``MIN_CROWN_DEPTH_DIAMETERS`` diameters below the free surface
(:func:`check_wave_depth`). Closer to the surface the body's image and the nonlinear waves matter
and a given CW(Fn) or RT(V) curve is required.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from diffprop.errors import CaseError
from diffprop.fluid.constants import GRAVITY_M_S2
from diffprop.hull.body import Body, sectional_area_increments

MIN_CROWN_DEPTH_DIAMETERS = 1.0
THETA_NODES = 128
_GL_T = np.polynomial.legendre.leggauss(THETA_NODES)
_TAIL_EXPONENT = 23.0


def _t_nodes(kappa_h):
    """Nodes and weights in t = tan(theta) on [0, t_max], t_max^2 = 23 / (kappa0 h)."""
    t_max = jnp.sqrt(_TAIL_EXPONENT / kappa_h)
    x, w = _GL_T
    t = 0.5 * t_max * (jnp.asarray(x) + 1.0)
    return t, 0.5 * t_max * jnp.asarray(w)


def source_line_wave_resistance(x_m, source_flux_m3_s, density_kg_m3, speed_m_s, depth_m,
                                gravity_m_s2=GRAVITY_M_S2):
    """Wave resistance (N) of point sources on a horizontal line at ``depth_m``.

    ``x_m`` are the source positions along the motion and ``source_flux_m3_s`` their outfluxes
    Q_i (Havelock strength m_i = Q_i / (4 pi)). Havelock (1932), see the module docstring.
    """
    speed = jnp.asarray(speed_m_s, dtype=float)
    kappa = gravity_m_s2 / speed**2
    t, w = _t_nodes(kappa * depth_m)
    sec = jnp.sqrt(1.0 + t * t)                                 # sec(theta)
    phase = kappa * sec[:, None] * jnp.asarray(x_m)[None, :]
    m = jnp.asarray(source_flux_m3_s) / (4.0 * jnp.pi)
    p = jnp.cos(phase) @ m
    q = jnp.sin(phase) @ m
    integrand = (p * p + q * q) * jnp.exp(-2.0 * kappa * depth_m * sec * sec) * sec
    return 16.0 * jnp.pi * density_kg_m3 * kappa**2 * jnp.sum(w * integrand)


def body_wave_resistance(body: Body, density_kg_m3, speed_m_s, axis_depth_m,
                         gravity_m_s2=GRAVITY_M_S2):
    """Wave resistance (N) of the body of revolution with its axis at ``axis_depth_m``
    (slender-body source line ``Q(x) dx = U dA``)."""
    x, d_area = sectional_area_increments(body)
    return source_line_wave_resistance(x, speed_m_s * d_area, density_kg_m3, speed_m_s,
                                       axis_depth_m, gravity_m_s2)


def sphere_wave_resistance(radius_m, density_kg_m3, speed_m_s, depth_m,
                           gravity_m_s2=GRAVITY_M_S2):
    """Wave resistance (N) of a sphere from its exact dipole ``M = a^3 U / 2`` (Havelock 1928),
    integrated numerically like :func:`source_line_wave_resistance`."""
    speed = jnp.asarray(speed_m_s, dtype=float)
    kappa = gravity_m_s2 / speed**2
    t, w = _t_nodes(kappa * depth_m)
    sec2 = 1.0 + t * t
    moment = 0.5 * radius_m**3 * speed
    decay = jnp.exp(-2.0 * kappa * depth_m * sec2)
    integrand = kappa**2 * sec2 * moment**2 * decay * jnp.sqrt(sec2)
    return 16.0 * jnp.pi * density_kg_m3 * kappa**2 * jnp.sum(w * integrand)


def prolate_spheroid_added_mass(length_m, diameter_m):
    """Longitudinal added-mass coefficient k11 of a prolate spheroid (Lamb 1932, sec. 373):
    ``alpha0 = 2 (1 - e^2) / e^3 (artanh(e) - e)``, ``k11 = alpha0 / (2 - alpha0)``."""
    e = jnp.sqrt(1.0 - (jnp.asarray(diameter_m) / jnp.asarray(length_m)) ** 2)
    alpha0 = 2.0 * (1.0 - e * e) / e**3 * (jnp.arctanh(e) - e)
    return alpha0 / (2.0 - alpha0)


def spheroid_wave_resistance(length_m, diameter_m, density_kg_m3, speed_m_s, depth_m,
                             gravity_m_s2=GRAVITY_M_S2, nodes=128):
    """Wave resistance (N) of a prolate spheroid moving along its axis (Havelock 1931, "The wave
    resistance of a spheroid", Proc. R. Soc. A 131): its exact singularity is a line of sources
    between the foci (``|x| < c``, ``c = a e``) of density proportional to x, ``m(x) = -K x``, whose
    dipole ``2 K c^3 / 3`` equals the far-field dipole ``U a b^2 (1 + k11) / 3``. Used to check
    the slender-body source line; tends to the sphere's dipole as L/D -> 1."""
    a = 0.5 * jnp.asarray(length_m, dtype=float)
    b = 0.5 * jnp.asarray(diameter_m, dtype=float)
    c = a * jnp.sqrt(1.0 - (b / a) ** 2)
    k11 = prolate_spheroid_added_mass(length_m, diameter_m)
    strength = speed_m_s * a * b * b * (1.0 + k11) / (2.0 * c**3)
    t, w = np.polynomial.legendre.leggauss(nodes)
    x = c * jnp.asarray(t)
    flux = -4.0 * jnp.pi * strength * x * c * jnp.asarray(w)
    return source_line_wave_resistance(x, flux, density_kg_m3, speed_m_s, depth_m, gravity_m_s2)


def havelock_sphere_closed_form(radius_m, density_kg_m3, speed_m_s, depth_m,
                                gravity_m_s2=GRAVITY_M_S2) -> float:
    """Havelock's submerged-sphere result in Bessel functions (float, SciPy; for validation):
    ``R = pi rho g kappa0^3 a^6 exp(-p) [K0(p) + (1 + 1/(2p)) K1(p)]``, ``p = kappa0 f``."""
    from scipy.special import k0e, k1e

    kappa = gravity_m_s2 / speed_m_s**2
    p = kappa * depth_m
    # k0e(p) = exp(p) K0(p): exp(-p) K0(p) = exp(-2p) k0e(p)
    bracket = k0e(p) + (1.0 + 1.0 / (2.0 * p)) * k1e(p)
    return float(math.pi * density_kg_m3 * gravity_m_s2 * kappa**3 * radius_m**6
                 * math.exp(-2.0 * p) * bracket)


def minimum_axis_depth(diameter_m) -> float:
    """Smallest axis depth for the wave estimate: crown ``MIN_CROWN_DEPTH_DIAMETERS`` D deep."""
    return (0.5 + MIN_CROWN_DEPTH_DIAMETERS) * float(diameter_m)


def wave_estimate_note(diameter_m: float, axis_depth_m: float) -> str:
    """Why the wave estimate is not valid at this axis depth ("" where it is): one comma-free
    phrase, written into ``resistance.csv``'s ``source`` column beside the given curve that then
    carries the condition (e.g. uv120 surfaced, axis 2 m, D 3.5 m: the crown 0.25 m deep, within
    the hull's radius of the surface)."""
    d, h = float(diameter_m), float(axis_depth_m)
    if h >= minimum_axis_depth(d):
        return ""
    crown = h - 0.5 * d
    need = f"needs axis depth >= {minimum_axis_depth(d):.4g} m"
    if crown <= 0.0:
        where = f"crown {-crown:.3g} m above the surface" if crown < 0.0 else "crown at the surface"
        return f"wave estimate not valid: {where} ({need})"
    limit = (f"< R = {0.5 * d:.3g} m" if crown < 0.5 * d
             else f"< {MIN_CROWN_DEPTH_DIAMETERS:g} D = {MIN_CROWN_DEPTH_DIAMETERS * d:.3g} m")
    return f"wave estimate not valid: crown {crown:.3g} m below the surface ({limit}; {need})"


def check_wave_depth(diameter_m: float, axis_depth_m: float, where: str = "axis_depth_m") -> None:
    """Raise a one-line :class:`CaseError` where the wave estimate is not valid."""
    d, h = float(diameter_m), float(axis_depth_m)
    if not math.isfinite(h) or h <= 0.0:
        raise CaseError(f"{where} = {h:g} puts the hull axis at or above the free surface "
                        "(allowed: > 0, the depth below the surface)")
    h_min = minimum_axis_depth(d)
    if h < h_min:
        raise CaseError(
            f"{where} = {h:g} m: the crown is {h - 0.5 * d:.3g} m below the surface, closer than "
            f"{MIN_CROWN_DEPTH_DIAMETERS:g} diameter ({d:g} m), where the linear wave estimate is "
            f"not valid (needs axis depth >= {h_min:.4g} m); give a curve instead: "
            "[conditions.NAME.resistance] table = RT(V) csv (V_kn, RT_kN) "
            "or wave_table = CW(Fn) csv (Fn, CW)"
        )
