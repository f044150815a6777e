"""Radial interpolation: pchip vs scipy, shape preservation, C1, gradients, tip and hub rules."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from diffprop._pytree import replace
from diffprop.geometry import radial
from diffprop.geometry.propeller import BladeTable
from diffprop.io.propeller import load_propeller

pytestmark = pytest.mark.filterwarnings("ignore:.*ignored columns:UserWarning")


def _datasets():
    rng = np.random.default_rng(20261213)
    x = np.sort(rng.uniform(0.0, 1.0, 9))
    x[0], x[-1] = 0.0, 1.0
    yield x, rng.normal(size=9)                                  # random (turning) data
    yield x, np.cumsum(rng.uniform(0.0, 1.0, 9))                  # monotone increasing
    yield x, np.array([0, 0, 1, 1, 1, 0.5, 0.5, 2, -1.0])          # plateaus, sign changes
    yield np.array([0.2, 0.3, 0.5, 0.9]), np.array([1.0, 2.0, 2.0, 0.0])


@pytest.mark.parametrize("k", range(4))
def test_pchip_matches_scipy(k):
    """Values and first derivatives equal scipy's PchipInterpolator (same Fritsch-Carlson
    slopes and end rule) to 1e-12 on a fine grid."""
    x, y = list(_datasets())[k]
    xq = np.linspace(x[0], x[-1], 1001)
    ref = PchipInterpolator(x, y)
    val, der = radial.pchip_interpolate(x, y, xq, derivative=True)
    np.testing.assert_allclose(np.asarray(val), ref(xq), atol=1e-12)
    np.testing.assert_allclose(np.asarray(der), ref(xq, 1), atol=1e-10)


@pytest.mark.parametrize("k", range(4))
def test_no_overshoot_and_c1(k):
    """Between two stations the interpolant stays within their values (local extrema only at
    stations, hence positive data stay positive), and the slope is continuous at stations
    (one-sided slopes 2e-11 apart agree to 1e-6; curvature here is at most ~1e4)."""
    x, y = list(_datasets())[k]
    for lo, hi, ylo, yhi in zip(x[:-1], x[1:], y[:-1], y[1:], strict=True):
        v = np.asarray(radial.pchip_interpolate(x, y, np.linspace(lo, hi, 201)))
        assert v.min() >= min(ylo, yhi) - 1e-12 and v.max() <= max(ylo, yhi) + 1e-12
    eps = 1e-11
    _, left = radial.pchip_interpolate(x, y, x[1:-1] - eps, derivative=True)
    _, right = radial.pchip_interpolate(x, y, x[1:-1] + eps, derivative=True)
    np.testing.assert_allclose(np.asarray(left), np.asarray(right), atol=1e-6)


def test_monotone_data_monotone_interpolant():
    x, y = list(_datasets())[1]
    v = np.asarray(radial.pchip_interpolate(x, y, np.linspace(0, 1, 5001)))
    assert np.all(np.diff(v) >= -1e-14)


@pytest.mark.parametrize("k", range(4))
def test_pchip_gradient_finite_and_matches_fd(k):
    """d(sum w * interp)/dy is finite for plateaus, zero secants and sign changes (the
    double-where harmonic mean) and equals central differences (1e-6 rel or 1e-10 abs) where
    the interpolant is differentiable (random data: no exact ties)."""
    x, y = list(_datasets())[k]
    xq = jnp.linspace(x[0], x[-1], 37)
    w = jnp.cos(jnp.arange(37.0))
    f = jax.jit(lambda yy: jnp.sum(w * radial.pchip_interpolate(x, yy, xq)))
    g = np.asarray(jax.grad(f)(jnp.asarray(y)))
    assert np.all(np.isfinite(g))
    if k in (0, 1):
        h = 1e-6
        for i in range(len(y)):
            e = np.zeros_like(y)
            e[i] = h
            fd = (f(y + e) - f(y - e)) / (2 * h)
            assert abs(g[i] - fd) <= max(1e-6 * abs(fd), 1e-10) + 1e-8


def test_zero_tip_chord_dtmb4119():
    """DTMB 4119 ends with c = 0 at r/R = 1: the c/sqrt(1 - r/R) rule gives exactly 0 there,
    c >= 0 everywhere, c ~ sqrt(1 - r/R) near the tip (c / sqrt(1 - r) changes < 1 % between
    1 - 1e-6 and 1 - 1e-8), and a finite thickness ratio at the tip (t_c 0.0314, the table's
    0.0316 up to the extrapolated tip values)."""
    prop = load_propeller("dtmb4119")
    assert radial.has_zero_tip_chord(prop.table)
    r = np.r_[np.linspace(0.2, 1.0, 801), 1 - 1e-6, 1 - 1e-8]
    t = radial.interpolate_table(prop.table, r, hub_radius_ratio=prop.hub_radius_ratio,
                                 zero_tip_chord=True)
    c = np.asarray(t.c_D)
    assert c[800] == 0.0 and np.all(c >= 0.0) and np.all(np.asarray(t.t_D) >= 0.0)
    g = c[-2:] / np.sqrt(1 - r[-2:])
    assert abs(g[0] / g[1] - 1) < 0.01
    tc = radial.thickness_chord_ratio(prop.table, np.array([0.95, 1.0]),
                                      hub_radius_ratio=prop.hub_radius_ratio, zero_tip_chord=True)
    assert float(tc[0]) == pytest.approx(0.03228, abs=1e-5)
    assert float(tc[1]) == pytest.approx(0.0316, abs=5e-4)
    np.testing.assert_allclose(np.asarray(radial.interpolate_table(
        prop.table, prop.table.r_R, hub_radius_ratio=0.2, zero_tip_chord=True).c_D),
        np.asarray(prop.table.c_D), atol=1e-15)


def test_zero_tip_gradient_finite():
    """Gradients of chord near and at the tip w.r.t. the table (and the query radius) are
    finite and match central differences."""
    prop = load_propeller("dtmb4119")

    def f(c_D, rq):
        tab = replace(prop.table, c_D=c_D)
        t = radial.interpolate_table(tab, rq, hub_radius_ratio=0.2, zero_tip_chord=True)
        return jnp.sum(t.c_D * jnp.arange(1.0, 1.0 + rq.shape[0]))

    rq = jnp.array([0.9, 0.97, 0.999, 1.0])
    g_c, g_r = jax.jit(jax.grad(f, argnums=(0, 1)))(prop.table.c_D, rq)
    f = jax.jit(f)
    assert np.all(np.isfinite(np.asarray(g_c))) and np.all(np.isfinite(np.asarray(g_r)))
    h = 1e-7
    c0 = np.asarray(prop.table.c_D)
    for i in range(len(c0) - 1):
        e = np.zeros_like(c0)
        e[i] = h
        fd = (f(c0 + e, rq) - f(c0 - e, rq)) / (2 * h)
        assert abs(float(g_c[i]) - float(fd)) <= max(1e-6 * abs(float(fd)), 1e-10) + 1e-8


def test_no_negative_chord_adversarial():
    """A table with an abrupt chord drop and a thin spike in thickness: interpolated chord and
    thickness stay >= 0 with and without the tip rule (pchip has no overshoot)."""
    r = jnp.array([0.2, 0.4, 0.6, 0.8, 0.85, 0.9, 1.0])
    table = BladeTable(r_R=r, c_D=jnp.array([0.3, 0.5, 0.5, 0.45, 0.02, 0.015, 0.0]),
                       P_D=jnp.ones(7), skew_deg=jnp.zeros(7), rake_D=jnp.zeros(7),
                       t_D=jnp.array([0.05, 0.03, 0.0, 0.01, 0.0, 0.001, 0.0]), f_c=jnp.zeros(7))
    rq = jnp.linspace(0.2, 1.0, 4001)
    for zero_tip in (False, True):
        t = radial.interpolate_table(table, rq, hub_radius_ratio=0.2, zero_tip_chord=zero_tip)
        assert float(jnp.min(t.c_D)) >= 0.0 and float(jnp.min(t.t_D)) >= 0.0


def test_hsp5_hub_gap_fill():
    """HSP-5 (ERRATA 5): between the hub 0.15 and the first station 0.2 the distributions are
    continued C1 with the interpolant's end slope (exponential for c, t, P; linear for skew,
    rake, f; the skew end slope is the not-a-knot spline's): positive, equal to the documented
    hub values, and value and slope continuous at 0.2."""
    prop = load_propeller("hsp5")
    assert not radial.has_zero_tip_chord(prop.table)
    t = radial.interpolate_table(prop.table, jnp.array([0.15]), hub_radius_ratio=0.15,
                                 zero_tip_chord=False)
    assert float(t.c_D[0]) == pytest.approx(0.2891, abs=1e-4)
    assert float(t.t_D[0]) == pytest.approx(0.0450, abs=1e-4)
    assert float(t.P_D[0]) == pytest.approx(0.5112, abs=1e-4)
    assert float(t.skew_deg[0]) == pytest.approx(-1.711, abs=1e-3)
    rq = jnp.linspace(0.15, 1.0, 1701)
    full = radial.interpolate_table(prop.table, rq, hub_radius_ratio=0.15, zero_tip_chord=False)
    for name in ("c_D", "t_D", "P_D"):
        assert float(jnp.min(getattr(full, name))) > 0.0
    eps = 1e-7
    for name in ("c_D", "t_D", "P_D", "skew_deg", "rake_D", "f_c"):
        f = lambda r, name=name: getattr(radial.interpolate_table(
            prop.table, r, hub_radius_ratio=0.15, zero_tip_chord=False), name)
        v = np.asarray(f(jnp.array([0.2 - eps, 0.2, 0.2 + eps])))
        slope_l, slope_r = (v[1] - v[0]) / eps, (v[2] - v[1]) / eps
        assert abs(slope_l - slope_r) < 1e-4 * max(1.0, abs(slope_r)), name


def test_has_zero_tip_chord_needs_concrete_table():
    prop = load_propeller("dtmb4119")
    with pytest.raises(TypeError):
        jax.jit(lambda tab: radial.has_zero_tip_chord(tab))(prop.table)


@pytest.mark.parametrize("name, flat", [("P_D", 1.0), ("f_c", 0.0), ("skew_deg", 0.0)])
def test_flat_pitch_camber_skew_columns_are_differentiable(name, flat):
    """A constant-pitch (B-series-like), uncambered or unskewed column: the interpolant is
    linear in the tabulated values (not-a-knot spline), so its Jacobian w.r.t. the column
    equals a central difference along a random direction to rounding (bound 1e-9 of the
    largest change). Under pchip the harmonic-mean slopes froze at 0 on a flat column, and this
    test failed for the pitch and camber columns (pchip is only positively homogeneous there)."""
    prop = load_propeller("dtmb4119")
    table = replace(prop.table, **{name: jnp.full_like(prop.table.r_R, flat)})
    rq = jnp.linspace(0.2, 1.0, 41)

    def column(values):
        t = replace(table, **{name: values})
        return radial.interpolate_fields(t, rq, (name,), zero_tip_chord=True)[name]

    y0 = getattr(table, name)
    v = jnp.asarray(np.random.default_rng(4).normal(size=y0.shape)) * 0.01
    _, jv = jax.jvp(column, (y0,), (v,))
    h = 1e-3
    fd = (column(y0 + h * v) - column(y0 - h * v)) / (2 * h)
    scale = float(jnp.max(jnp.abs(fd)))
    assert scale > 1e-4
    np.testing.assert_allclose(np.asarray(jv), np.asarray(fd), rtol=0, atol=1e-9 * scale)
    g = jax.grad(lambda y: jnp.sum(column(y) * rq))(y0)          # reverse mode, the same map
    np.testing.assert_allclose(float(jnp.dot(g, v)), float(jnp.sum(jv * rq)), rtol=1e-12)
