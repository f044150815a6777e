"""Myring body: integrated wetted area and volume against closed forms."""

import math

import jax
import pytest

from diffprop.hull.body import myring_body, prismatic_coefficient, volume, wetted_area


def test_elliptic_nose_of_length_R_is_a_hemisphere_and_cubic_tail_volume():
    """L = 3, D = 2, nose 1 (n = 2: hemisphere), parallel 1, tail 1 with theta = 0.
    Tail volume: pi R^2 c * int_0^1 (1 - 3s^2 + 2s^3)^2 ds = pi * 26/70.
    64-point Gauss-Legendre is exact to ~1e-13 for these polynomial integrands."""
    b = myring_body(3.0, 2.0, 1.0, 1.0, 2.0, 0.0)
    expect_v = 2.0 / 3.0 * math.pi + math.pi * 1.0 + math.pi * 26.0 / 70.0
    assert float(volume(b)) == pytest.approx(expect_v, rel=1e-12)
    # tail area: 2 pi int r sqrt(1 + r'^2) ds, r = 1 - 3s^2 + 2s^3 (scipy-free reference: 512 pts)
    import numpy as np
    s, w = np.polynomial.legendre.leggauss(512)
    s = 0.5 * (s + 1.0)
    r = 1 - 3 * s**2 + 2 * s**3
    dr = -6 * s + 6 * s**2
    tail_area = float(np.sum(0.5 * w * 2 * math.pi * r * np.sqrt(1 + dr**2)))
    assert float(wetted_area(b)) == pytest.approx(2 * math.pi + 2 * math.pi + tail_area, rel=1e-10)


def test_area_and_volume_lie_below_the_cylinder_and_scale():
    b = myring_body(21.5, 3.5)
    assert 0.5 < float(prismatic_coefficient(b)) < 1.0
    assert float(wetted_area(b)) < math.pi * 3.5 * 21.5
    b2 = myring_body(43.0, 7.0)
    assert float(wetted_area(b2)) == pytest.approx(4 * float(wetted_area(b)), rel=1e-12)
    assert float(volume(b2)) == pytest.approx(8 * float(volume(b)), rel=1e-12)


def test_area_gradient_matches_central_differences():
    """d S / d (L, D, n, theta) by AD vs central differences (relative step 1e-5)."""
    args = (21.5, 3.5, 4.3, 6.45, 2.5, 15.0)

    def area(*a):
        return wetted_area(myring_body(*a))

    grads = jax.grad(area, argnums=range(6))(*args)
    for i, g in enumerate(grads):
        h = 1e-5 * args[i]
        ap, am = list(args), list(args)
        ap[i] += h
        am[i] -= h
        fd = (float(area(*ap)) - float(area(*am))) / (2 * h)
        assert float(g) == pytest.approx(fd, rel=1e-6, abs=1e-9)
