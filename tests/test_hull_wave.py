"""Havelock wave resistance: sphere closed form, decay with depth, validity limit."""

import math

import jax
import numpy as np
import pytest

from diffprop.errors import CaseError
from diffprop.hull.body import myring_body
from diffprop.hull.wave import (
    body_wave_resistance,
    check_wave_depth,
    havelock_sphere_closed_form,
    source_line_wave_resistance,
    sphere_wave_resistance,
)

RHO = 1025.0


@pytest.mark.parametrize("froude_depth", [0.3, 0.5, 0.7, 1.0, 1.5, 2.5])
@pytest.mark.parametrize("depth_radii", [1.5, 2.0, 4.0])
def test_sphere_dipole_matches_havelock_closed_form(froude_depth, depth_radii):
    """Numerical theta-integral with the exact dipole M = a^3 U / 2 vs Havelock's Bessel form.
    Required by the issue: 1 %. Measured: ~1e-14 (the quadrature is converged), so the test
    also asserts 1e-8."""
    a = 1.3
    f = depth_radii * a
    u = froude_depth * math.sqrt(9.80665 * f)
    numeric = float(sphere_wave_resistance(a, RHO, u, f))
    closed = havelock_sphere_closed_form(a, RHO, u, f)
    assert closed > 0.0
    assert numeric == pytest.approx(closed, rel=1e-2)
    assert numeric == pytest.approx(closed, rel=1e-8)


def test_point_source_line_reduces_to_single_source():
    """A lone source of flux Q has R = 16 pi rho kappa^2 (Q/4pi)^2 int sec^3 exp(-2 k f sec^2)."""
    q, u, f = 2.0, 3.0, 4.0
    r = float(source_line_wave_resistance(np.array([0.0]), np.array([q]), RHO, u, f))
    kappa = 9.80665 / u**2
    th = np.linspace(0.0, math.pi / 2, 200001)[:-1]
    integrand = np.exp(-2 * kappa * f / np.cos(th) ** 2) / np.cos(th) ** 3
    integral = np.trapezoid(integrand, th)
    expect = 16 * math.pi * RHO * kappa**2 * (q / (4 * math.pi)) ** 2 * integral
    assert r == pytest.approx(expect, rel=1e-6)


def test_body_wave_resistance_tends_to_zero_with_depth():
    body = myring_body(21.5, 3.5)
    u = 8.0 * 1852 / 3600
    depths = [5.25, 7.0, 10.0, 15.0, 25.0, 50.0]
    r = [float(body_wave_resistance(body, RHO, u, h)) for h in depths]
    assert all(x > 0.0 for x in r[:-1])
    assert all(a > b for a, b in zip(r, r[1:], strict=False))
    assert r[-1] < 1e-9 * r[0]


def test_wave_gradient_wrt_depth_and_speed():
    body = myring_body(21.5, 3.5)

    def f(h, u):
        return body_wave_resistance(body, RHO, u, h)

    gh, gu = jax.grad(f, argnums=(0, 1))(7.0, 4.5)
    fd_h = (float(f(7.0 + 1e-4, 4.5)) - float(f(7.0 - 1e-4, 4.5))) / 2e-4
    fd_u = (float(f(7.0, 4.5 + 1e-5)) - float(f(7.0, 4.5 - 1e-5))) / 2e-5
    assert float(gh) < 0.0
    assert float(gh) == pytest.approx(fd_h, rel=1e-6)
    assert float(gu) == pytest.approx(fd_u, rel=1e-6)


def test_validity_limit_refuses_shallow_and_above_surface():
    check_wave_depth(3.5, 5.25)                 # crown exactly one diameter deep: allowed
    for depth in (5.0, 2.0):
        with pytest.raises(CaseError, match="give a curve") as exc:
            check_wave_depth(3.5, depth)
        assert "\n" not in str(exc.value)
    for depth in (0.0, -1.0, float("nan")):
        with pytest.raises(CaseError, match="above the free surface"):
            check_wave_depth(3.5, depth)


def _slender_spheroid(length, diameter, u, h, nodes=256):
    """Slender-body source line of a spheroid: Q dx = U A'(x) dx, A = pi b^2 (1 - x^2/a^2)."""
    a, b = length / 2, diameter / 2
    t, w = np.polynomial.legendre.leggauss(nodes)
    x = a * t
    return float(source_line_wave_resistance(x, u * (-2 * math.pi * b * b * x / a**2) * a * w,
                                             RHO, u, h))


def test_havelock_spheroid_tends_to_the_sphere():
    """As L/D -> 1 the spheroid's focal source line collapses to the sphere's dipole. Against
    the closed form for the sphere of equal volume the ratio is 0.80, 0.953, 0.995 at
    L/D = 1.1, 1.02, 1.002: asserted monotone and within 1 % at 1.002."""
    from diffprop.hull.wave import spheroid_wave_resistance
    ratios = []
    for ld in (1.1, 1.02, 1.002):
        d = 2.0
        length = ld * d
        u = 0.5 * math.sqrt(9.80665 * length)
        radius = (length / 2 * (d / 2) ** 2) ** (1 / 3)
        ratios.append(float(spheroid_wave_resistance(length, d, RHO, u, 2 * d))
                      / havelock_sphere_closed_form(radius, RHO, u, 2 * d))
    assert ratios[0] < ratios[1] < ratios[2]
    assert ratios[2] == pytest.approx(1.0, abs=1e-2)


@pytest.mark.parametrize("froude, depth_diameters", [(0.2, 1.5), (0.3, 1.5), (0.4, 2.0),
                                                     (0.5, 2.0), (0.7, 3.0)])
def test_slender_source_line_vs_exact_spheroid_at_L_D_6(froude, depth_diameters):
    """The slender-body line (the body method) against Havelock's exact spheroid, L/D = 6.
    Measured ratio 0.83-0.92: the slender line misses the added-mass part of the far-field
    dipole, (1 + k11)^-2 = 0.915, and places the singularities on [-a, a] instead of the focal
    segment. Asserted band: 0.80-1.0 (documented in docs/resistance.md)."""
    from diffprop.hull.wave import spheroid_wave_resistance
    length, diameter = 10.0, 10.0 / 6.0
    u = froude * math.sqrt(9.80665 * length)
    h = depth_diameters * diameter
    exact = float(spheroid_wave_resistance(length, diameter, RHO, u, h))
    ratio = _slender_spheroid(length, diameter, u, h) / exact
    assert 0.80 < ratio < 1.0
