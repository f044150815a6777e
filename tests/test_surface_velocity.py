"""Surface gradient of the potential on a structured grid (diffprop/bem/surface_velocity.py).

Tolerances: a linear field is differentiated exactly by the three-point formulas (interior and
one-sided), so its gradient is recovered to round-off (1e-12 relative) on any non-orthogonal
grid; the tip freeze is a copy and a projection (round-off).
"""

import jax
import jax.numpy as jnp
import numpy as np

import diffprop  # noqa: F401
from diffprop.bem import surface_velocity as sv


def _sheared_plane(ni=7, nj=6, shear=0.6, seed=0):
    """Centroids of a planar grid with sheared, non-uniform lines (z = 0), unit normals +z."""
    rng = np.random.default_rng(seed)
    u = np.cumsum(rng.uniform(0.5, 1.5, ni))
    v = np.cumsum(rng.uniform(0.5, 1.5, nj))
    uu, vv = np.meshgrid(u, v, indexing="ij")
    pts = np.stack([uu + shear * vv, vv, np.zeros_like(uu)], axis=-1)
    normals = np.broadcast_to([0.0, 0.0, 1.0], pts.shape).copy()
    return jnp.asarray(pts), jnp.asarray(normals)


def test_linear_field_gradient_is_exact_on_a_sheared_grid():
    """phi = a . x on a grid whose lines meet at about 30 deg: the metric (non-orthogonal)
    correction must return the tangential part of a exactly, edges included."""
    pts, normals = _sheared_plane(shear=1.7)
    a = jnp.array([0.3, -1.2, 0.8])
    phi = jnp.sum(pts * a, axis=-1)
    g = sv.tangential_gradient(phi, pts, normals)
    np.testing.assert_allclose(np.asarray(g), np.broadcast_to([0.3, -1.2, 0.0], g.shape),
                               atol=1e-12)


def test_frozen_tip_rows_copy_the_inner_row_on_their_own_tangent_plane():
    """The last k rows take the gradient of row -k-1 minus its normal part on each tip panel;
    every other row is untouched, and k = 0 is the identity."""
    rng = np.random.default_rng(1)
    g = jnp.asarray(rng.normal(size=(5, 6, 3)))
    n = rng.normal(size=(5, 6, 3))
    n = jnp.asarray(n / np.linalg.norm(n, axis=-1, keepdims=True))
    out = np.asarray(sv.freeze_tip_rows(g, n, 2))
    np.testing.assert_array_equal(out[:, :4], np.asarray(g)[:, :4])
    for j in (4, 5):
        anchor = np.asarray(g)[:, 3]
        nj = np.asarray(n)[:, j]
        expect = anchor - np.sum(anchor * nj, -1, keepdims=True) * nj
        np.testing.assert_allclose(out[:, j], expect, atol=1e-15)
        np.testing.assert_allclose(np.sum(out[:, j] * nj, -1), 0.0, atol=1e-15)
    np.testing.assert_array_equal(np.asarray(sv.freeze_tip_rows(g, n, 0)), np.asarray(g))


def test_surface_velocity_with_frozen_rows_is_differentiable():
    """The freeze sits on the differentiated path (forces under jax.grad): AD of a scalar of
    the frozen velocity matches a central difference (1e-7 relative; h = 1e-6, smooth)."""
    pts, normals = _sheared_plane(ni=6, nj=5)
    phi0 = jnp.sin(pts[..., 0]) * jnp.cos(0.5 * pts[..., 1])
    vin = jnp.broadcast_to(jnp.array([1.0, 0.2, 0.1]), pts.shape)

    def energy(scale):
        (v,) = sv.surface_velocity([scale * phi0], [pts], [normals], [vin], frozen_tip_rows=(2,))
        return jnp.sum(v**2)

    ad = float(jax.grad(energy)(1.0))
    h = 1e-6
    fd = (float(energy(1.0 + h)) - float(energy(1.0 - h))) / (2 * h)
    assert np.isfinite(ad) and abs(ad - fd) <= 1e-7 * abs(fd)
