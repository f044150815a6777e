"""Local cavitation number behind the hull, margins and their KS aggregate (issue 28, item 5).

Closed-form checks of ``diffprop.bem.cavitation.sigma_local`` (no solve): the static head at
each blade angle, the dynamic pressure with the tangential wake's sign, and the KS soft
minimum's bound.
"""

import jax
import jax.numpy as jnp
import numpy as np

import diffprop  # noqa: F401
from diffprop.bem.cavitation import (
    MARGIN_SHARPNESS,
    CavitationConditions,
    cavitation_margin,
    margin_aggregate,
    sigma_local,
)
from diffprop.fluid.constants import GRAVITY_M_S2

RHO = 1025.0
COND = CavitationConditions(shaft_depth_m=2.0, atmospheric_pressure_Pa=101325.0,
                            vapour_pressure_Pa=1700.0)


def test_sigma_local_by_hand():
    """At r = 0.1 m, n = 5 rps, v_x = 2 m/s, v_t = 0: 12 o'clock (theta = 0) is the
    shallowest point (depth h - r), 6 o'clock (theta = pi) the deepest (h + r), 3 and 9
    o'clock the shaft depth; each against the formula written out, to 1e-13."""
    r, n, vx = 0.1, 5.0, 2.0
    theta = np.array([0.0, 0.5 * np.pi, np.pi, 1.5 * np.pi])
    sigma = np.asarray(sigma_local(r, theta, vx, 0.0, n, 1, COND, RHO))
    q = 0.5 * RHO * (vx**2 + (2 * np.pi * n * r) ** 2)
    depth = np.array([2.0 - r, 2.0, 2.0 + r, 2.0])
    expected = (101325.0 + RHO * GRAVITY_M_S2 * depth - 1700.0) / q
    np.testing.assert_allclose(sigma, expected, rtol=1e-13)
    assert sigma[0] == sigma.min()


def test_tangential_wake_sign():
    """v_t is positive clockwise seen from aft (the wake table's convention): with a
    right-handed propeller (which turns clockwise from aft) it lowers the relative speed,
    omega r - v_t, so it raises sigma; with a left-handed one it adds, omega r + v_t."""
    r, n, vx, vt = 0.1, 5.0, 2.0, 0.5
    omega_r = 2 * np.pi * n * r
    static = 101325.0 + RHO * GRAVITY_M_S2 * 2.0 - 1700.0
    right = float(sigma_local(r, 0.5 * np.pi, vx, vt, n, 1, COND, RHO))
    left = float(sigma_local(r, 0.5 * np.pi, vx, vt, n, -1, COND, RHO))
    np.testing.assert_allclose(right, static / (0.5 * RHO * (vx**2 + (omega_r - vt) ** 2)),
                               rtol=1e-13)
    np.testing.assert_allclose(left, static / (0.5 * RHO * (vx**2 + (omega_r + vt) ** 2)),
                               rtol=1e-13)
    assert right > left


def test_broadcasting_over_radius_and_angle():
    """(MC, 1) radii with (1, N) angles and per-radius velocities give an (MC, N) map."""
    r = jnp.linspace(0.05, 0.15, 6)[:, None]
    theta = jnp.linspace(0.0, 2 * np.pi, 12, endpoint=False)[None, :]
    sigma = sigma_local(r, theta, 2.0 + 0.0 * r, 0.1 + 0.0 * r, 5.0, 1, COND, RHO)
    assert sigma.shape == (6, 12)
    # at each radius the minimum over the angles is at 12 o'clock
    assert np.all(np.argmin(np.asarray(sigma), axis=1) == 0)


def test_margin_and_inception():
    """m = sigma + Cp_min: inception (-Cp_min >= sigma) is exactly m <= 0."""
    sigma = np.array([1.0, 1.0, 2.0])
    cp_min = np.array([-0.5, -1.0, -2.5])
    m = np.asarray(cavitation_margin(cp_min, sigma))
    np.testing.assert_allclose(m, [0.5, 0.0, -0.5])
    assert list(m <= 0) == list(-cp_min >= sigma)


def test_ks_aggregate_bound_and_gradient():
    """The KS soft minimum lies in [min - log(count)/rho, min] (rho = MARGIN_SHARPNESS); with
    one clear minimum it is within 1e-12 of it; its gradient is finite, positive and sums to
    one (a convex weighting of the margins), so d(aggregate) follows the smallest margins."""
    rng = np.random.default_rng(0)
    m = jnp.asarray(rng.uniform(0.2, 3.0, size=(24, 72)))
    soft, hard = float(margin_aggregate(m)), float(m.min())
    assert hard - np.log(m.size) / MARGIN_SHARPNESS <= soft <= hard
    clear = m.at[3, 0].set(-1.0)
    assert abs(float(margin_aggregate(clear)) + 1.0) < 1e-12
    g = np.asarray(jax.grad(margin_aggregate)(m))
    assert np.all(np.isfinite(g)) and np.all(g >= 0)
    np.testing.assert_allclose(g.sum(), 1.0, rtol=1e-12)


def test_sigma_gradient_against_finite_differences():
    """d sigma / d n and d sigma / d v_t by AD against central differences (step 1e-6
    relative: sigma is a smooth rational function, so FD carries only ~1e-9 rounding), at
    random admissible inputs: agreement to 1e-7."""
    rng = np.random.default_rng(1)
    r, theta, vx, vt, n = rng.uniform(0.05, 0.15), rng.uniform(0, 2 * np.pi), \
        rng.uniform(1.0, 3.0), rng.uniform(-0.5, 0.5), rng.uniform(3.0, 8.0)

    def f(n, vt):
        return sigma_local(r, theta, vx, vt, n, 1, COND, RHO)

    dn, dvt = jax.grad(f, argnums=(0, 1))(n, vt)
    hn, ht = 1e-6 * n, 1e-6
    fd_n = (f(n + hn, vt) - f(n - hn, vt)) / (2 * hn)
    fd_t = (f(n, vt + ht) - f(n, vt - ht)) / (2 * ht)
    np.testing.assert_allclose(float(dn), float(fd_n), rtol=1e-7)
    np.testing.assert_allclose(float(dvt), float(fd_t), rtol=1e-7)
