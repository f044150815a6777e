"""Signed distributions (skew, rake): the not-a-knot cubic spline of ``radial.py`` against
scipy, its linearity in the data, and exact gradients at an all-zero column (DTMB 4119)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from diffprop._pytree import replace
from diffprop.geometry import radial
from diffprop.io.propeller import load_propeller

pytestmark = pytest.mark.filterwarnings("ignore:.*ignored columns:UserWarning")


def _data(n, seed):
    rng = np.random.default_rng(seed)
    x = np.sort(rng.uniform(0.15, 1.0, n))
    return x, rng.normal(size=n)


@pytest.mark.parametrize("n", [2, 3, 4, 5, 10, 17])
def test_spline_matches_scipy_not_a_knot(n):
    """Values and slopes equal ``scipy.interpolate.CubicSpline(bc_type="not-a-knot")`` on a
    fine grid inside the table (n = 2: line, n = 3: parabola, as scipy). Tolerances: values
    1e-12 absolute (data O(1); the dense solve's rounding is ~1e-14 cond(A), measured 1.5e-13
    for n = 17 with clustered random stations), slopes 1e-10 (one more power of 1/h)."""
    x, y = _data(n, 100 + n)
    xq = np.linspace(x[0], x[-1], 1001)
    ref = CubicSpline(x, y, bc_type="not-a-knot")
    val, der = radial.spline_interpolate(x, y, xq, derivative=True)
    np.testing.assert_allclose(np.asarray(val), ref(xq), rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(der), ref(xq, 1), rtol=0.0, atol=1e-10)


def test_spline_is_c2_and_continued_linearly_outside():
    """C2 at interior stations (one-sided second differences of the slope agree), and outside
    the table the C1 line ``y_e + s_e (r - r_e)`` with scipy's end slope ``s_e``."""
    x, y = _data(9, 7)
    ref = CubicSpline(x, y, bc_type="not-a-knot")
    eps = 1e-6
    _, left = radial.spline_interpolate(x, y, x[1:-1] - eps, derivative=True)
    _, right = radial.spline_interpolate(x, y, x[1:-1] + eps, derivative=True)
    _, mid = radial.spline_interpolate(x, y, x[1:-1], derivative=True)
    curv_l, curv_r = (np.asarray(mid) - np.asarray(left)) / eps, (np.asarray(right)
                                                                 - np.asarray(mid)) / eps
    scale = np.max(np.abs(ref(x, 2)))
    np.testing.assert_allclose(curv_l, curv_r, atol=1e-4 * scale)   # O(eps y''') difference
    below = x[0] - np.array([0.01, 0.05])
    above = x[-1] + np.array([0.01, 0.05])
    np.testing.assert_allclose(np.asarray(radial.spline_interpolate(x, y, below)),
                               y[0] + ref(x[0], 1) * (below - x[0]), atol=1e-12)
    np.testing.assert_allclose(np.asarray(radial.spline_interpolate(x, y, above)),
                               y[-1] + ref(x[-1], 1) * (above - x[-1]), atol=1e-12)


def test_spline_is_linear_in_the_data():
    """``S(a y1 + b y2) = a S(y1) + b S(y2)`` (the matrix depends on the stations only), so the
    interpolant's derivative w.r.t. the data is the same everywhere, flat data included."""
    x, y1 = _data(10, 3)
    _, y2 = _data(10, 4)
    xq = np.linspace(0.1, 1.05, 97)
    s = lambda y: np.asarray(radial.spline_interpolate(x, y, xq))
    np.testing.assert_allclose(s(2.5 * y1 - 0.7 * y2), 2.5 * s(y1) - 0.7 * s(y2), atol=1e-13)
    np.testing.assert_array_equal(s(np.zeros(10)), 0.0)


@pytest.mark.parametrize("column", ["skew_deg", "rake_D"])
def test_gradient_at_all_zero_column_matches_fd(column):
    """DTMB 4119 has skew = rake = 0 at every station. ``jax.grad`` of
    ``sum_q w_q y(r_q)`` (30 radii 0.2 .. 1, fixed weights) w.r.t. the tabulated column at that
    all-zero column equals central differences to 1e-8 relative (pchip missed by 5e-2 there:
    its slopes froze at 0). The scalar is linear in the column, so FD is exact up to rounding
    (~eps |f| / h ~ 1e-10 at h = 1e-6); the gradient is also the same at a non-zero column."""
    prop = load_propeller("dtmb4119")
    zero_tip = radial.has_zero_tip_chord(prop.table)
    rq = jnp.linspace(0.2, 1.0, 30)
    w = jnp.cos(1.7 * jnp.arange(30.0)) + 0.3
    base = np.asarray(getattr(prop.table, column))
    assert np.all(base == 0.0)

    def f(col):
        t = radial.interpolate_table(replace(prop.table, **{column: col}), rq,
                                     hub_radius_ratio=prop.hub_radius_ratio,
                                     zero_tip_chord=zero_tip)
        return jnp.sum(w * getattr(t, column))

    f = jax.jit(f)
    g = np.asarray(jax.jit(jax.grad(f))(jnp.asarray(base)))
    h = 1e-6
    fd = np.array([(float(f(base + h * e)) - float(f(base - h * e))) / (2 * h)
                   for e in np.eye(base.size)])
    scale = np.max(np.abs(fd))
    assert scale > 0.1
    np.testing.assert_allclose(g, fd, rtol=0.0, atol=1e-8 * scale)
    other = np.asarray(jax.grad(f)(jnp.asarray(np.random.default_rng(0).normal(size=base.size))))
    np.testing.assert_allclose(other, g, rtol=0.0, atol=1e-12 * scale)


def test_gradient_wrt_stations_and_radii_finite():
    """Through the dense solve: gradients w.r.t. the station radii and the query radii are
    finite and equal central differences (h = 1e-7; tolerance 1e-6 relative, FD truncation)."""
    x, y = _data(8, 11)
    xq = jnp.linspace(0.1, 1.02, 13)

    def f(xs, q):
        return jnp.sum(jnp.sin(3.0 * q) * radial.spline_interpolate(xs, y, q))

    gx, gq = jax.grad(f, argnums=(0, 1))(jnp.asarray(x), xq)
    assert np.all(np.isfinite(np.asarray(gx))) and np.all(np.isfinite(np.asarray(gq)))
    h = 1e-7
    fd = np.array([(float(f(x + h * e, xq)) - float(f(x - h * e, xq))) / (2 * h)
                   for e in np.eye(x.size)])
    np.testing.assert_allclose(np.asarray(gx), fd, rtol=0.0, atol=1e-6 * np.max(np.abs(fd)))


def test_hsp5_skew_close_to_pchip():
    """HSP-5 skew (17 stations, 0.2 .. 1) at 200 radii 0.15 .. 1: the spline stays within
    0.07 deg of the former pchip inside the table (measured 0.062 deg, 0.13 % of the 48.4 deg
    range) and 0.3 deg at the hub (measured 0.26 deg; the end slope over the 0.05 hub gap),
    and it interpolates the stations exactly."""
    prop = load_propeller("hsp5")
    rq = np.linspace(0.15, 1.0, 200)
    t = radial.interpolate_table(prop.table, rq, hub_radius_ratio=0.15, zero_tip_chord=False)
    old = radial.pchip_interpolate(prop.table.r_R, prop.table.skew_deg, rq)
    diff = np.abs(np.asarray(t.skew_deg) - np.asarray(old))
    assert np.max(diff[rq >= 0.2]) < 0.07 and np.max(diff) < 0.3
    at = radial.interpolate_table(prop.table, prop.table.r_R, hub_radius_ratio=0.15,
                                  zero_tip_chord=False)
    np.testing.assert_allclose(np.asarray(at.skew_deg), np.asarray(prop.table.skew_deg),
                               atol=1e-12)
