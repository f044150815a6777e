"""The integral boundary layer of the strip-drag check (benchmarks/studies/strip_boundary_layer.py)
against closed forms and flat-plate laws; docs/validation.md's "Is it friction?" rests on
them."""

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks" / "studies"))
from strip_boundary_layer import (  # noqa: E402
    head_h,
    head_h1,
    head_turbulent,
    michel_transition,
    side_layer,
    squire_young,
    thwaites,
)


def _plate(length, n=4001, speed=1.0):
    s = np.linspace(0.0, length, n)
    ue = np.full_like(s, speed)
    ue[0] = 0.0             # the stagnation start the check's sides have
    return s, ue


def test_thwaites_flat_plate_and_stagnation_point():
    """Flat plate: Thwaites' theta = sqrt(0.45 nu x / U) is 1.0 % above Blasius'
    0.664 sqrt(nu x / U) (White eq. 4-135); tolerance 1.5 %, the quadrature's own error being
    below 1e-3 here. Hiemenz flow U = a s: Thwaites' form gives theta^2 = 0.075 nu / a at every
    s exactly; the trapezoid sum of s^5 on 4 000 steps is within 1e-3 of it."""
    nu = 1e-6
    s, ue = _plate(1.0)
    theta, lam = thwaites(s, ue, nu)
    np.testing.assert_allclose(theta[-1] / (0.664 * np.sqrt(nu * s[-1])), 1.0, atol=0.015)
    assert abs(theta[-1] / np.sqrt(0.45 * nu * s[-1]) - 1.0) < 1e-3
    assert np.all(np.abs(lam[2:-1]) < 1e-12)         # no gradient past the first station
    a = 3.0
    s = np.linspace(0.0, 0.2, 4001)
    theta, lam = thwaites(s, a * s, nu)
    np.testing.assert_allclose(theta[200:]**2 / (0.075 * nu / a), 1.0, atol=1e-3)
    np.testing.assert_allclose(lam[200:-1], 0.075, atol=1e-4)


def test_michel_transition_on_a_flat_plate():
    """With Thwaites' theta on a plate, Re_theta = sqrt(0.45 Re_x); Michel's criterion
    1.174 (1 + 22 400 / Re_x) Re_x^0.46 is met first at the root of the difference
    (brentq: Re_x = 1.67e6). The two sides cross at a shallow angle (their log slopes are 0.5
    and 0.46), so the trapezoid's 7.5e-5 deficit in theta moves the station by 0.2 %: the
    station found must lie within 0.3 % past the root."""
    nu = 1e-6
    s, ue = _plate(10.0, n=20001)
    theta, lam = thwaites(s, ue, nu)
    i = michel_transition(s, ue, theta, lam, nu)
    root = brentq(lambda x: np.sqrt(0.45 * x) - 1.174 * (1 + 22400 / x) * x**0.46, 1e5, 1e7)
    assert 1.5e6 < root < 1.8e6
    assert 0.0 <= s[i] / nu / root - 1.0 < 3e-3
    assert michel_transition(s[:1000], ue[:1000], theta[:1000], lam[:1000], nu) is None


@pytest.mark.parametrize("reynolds", [1e6, 1e7])
def test_turbulent_flat_plate_drag(reynolds):
    """Head's method (Ludwieg-Tillmann friction) from x/c = 1e-3 on a flat plate, with
    Squire-Young at the end (which on a plate, U_e = V, is C_D = 2 theta / c per side): within
    8 % of the Prandtl-Schlichting line 0.455 / (log10 Re)^2.58 and of ITTC-57 within 12 %
    (integral methods with these closures sit a few percent low, White sec. 6-8); the end
    shape factor of a zero-gradient turbulent layer, 1.3-1.45; no separation."""
    nu = 1.0 / reynolds
    s, ue = _plate(1.0)
    theta, h, sep = head_turbulent(s[1:], ue[1:], nu, 1e-3, 0.664 * np.sqrt(nu * 1e-3))
    cd = squire_young(theta, h, 1.0, 1.0, 1.0)
    assert abs(cd / (0.455 / np.log10(reynolds)**2.58) - 1.0) < 0.08
    assert abs(cd / (0.075 / (np.log10(reynolds) - 2)**2) - 1.0) < 0.12
    assert 1.3 < h < 1.45
    assert sep is None


def test_head_shape_factor_inverse_and_separation():
    """H1(H) and its inverse round-trip over 1.15 <= H <= 2.4 (both branches of the fit);
    a turbulent layer in a steep linear deceleration U = 1 - s/2 separates (H reaches 2.4)
    before U has halved, while the same layer in U = 1 + s stays attached."""
    h = np.linspace(1.15, 2.4, 40)
    np.testing.assert_allclose(head_h(head_h1(h)), h, rtol=1e-10)
    nu = 1e-6
    s = np.linspace(0.0, 1.0, 201)
    _, _, sep = head_turbulent(s, 1.0 - s / 2, nu, 0.0, 1e-4)
    assert sep is not None and sep < 1.0
    _, h_end, sep = head_turbulent(s, 1.0 + s, nu, 0.0, 1e-4)
    assert sep is None and h_end < 1.4


def test_side_layer_modes():
    """A plate at Re 1e7: Michel's mode goes turbulent at Re_x = 1.67e6 (x/s 0.167) and ends
    with more drag than a laminar layer but less than the fully turbulent mode; at Re 1e5 it
    stays laminar (transition fraction 1), with Blasius' drag 1.328 / sqrt(Re) per side
    within 2 % (Squire-Young with Thwaites' theta and H = 2.61)."""
    s, ue = _plate(1.0)
    th_m, h_m, x_m, _ = side_layer(s, ue, 1e-7, "michel")
    th_t, h_t, x_t, _ = side_layer(s, ue, 1e-7, "turbulent")
    assert 0.15 < x_m < 0.19 and x_t == 0.0
    cd_m, cd_t = squire_young(th_m, h_m, 1, 1, 1), squire_young(th_t, h_t, 1, 1, 1)
    assert 1.328 / np.sqrt(1e7) < cd_m < cd_t
    th_l, h_l, x_l, sep = side_layer(s, ue, 1e-5, "michel")
    assert x_l == 1.0 and sep is None and abs(h_l - 2.61) < 1e-9
    np.testing.assert_allclose(squire_young(th_l, h_l, 1, 1, 1) / (1.328 / np.sqrt(1e5)), 1.0,
                               atol=0.02)
