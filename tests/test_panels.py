"""Panels from corners and grids: areas, normals, centroids, tangents, degenerate panels."""

import jax
import jax.numpy as jnp
import numpy as np

from diffprop.geometry.panels import (
    concatenate_panels,
    panels_from_corners,
    panels_from_grid,
)


def _unit_square():
    return jnp.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]])


def test_unit_square_geometry():
    """A unit square in z = 0 with counter-clockwise corners: n = +z, area 1, centroid middle."""
    p = panels_from_corners(_unit_square())
    np.testing.assert_allclose(p.normals[0], [0.0, 0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(p.areas[0], 1.0, rtol=1e-15)
    np.testing.assert_allclose(p.centroids[0], [0.5, 0.5, 0.0], atol=1e-15)
    np.testing.assert_allclose(p.tangent_u[0], [1.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(p.tangent_v[0], [0.0, 1.0, 0.0], atol=1e-15)


def test_collapsed_panel_is_a_triangle():
    """Corners c2 = c3 (a tip panel): area and centroid are the triangle's, not the corner mean."""
    c = jnp.array([[[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 3.0, 0.0]]])
    p = panels_from_corners(c)
    np.testing.assert_allclose(p.areas[0], 3.0, rtol=1e-14)
    np.testing.assert_allclose(p.centroids[0], [2.0 / 3.0, 1.0, 0.0], atol=1e-14)
    np.testing.assert_allclose(p.normals[0], [0.0, 0.0, 1.0], atol=1e-15)


def test_trapezoid_centroid_area_weighted():
    """Trapezoid (0,0),(4,0),(3,1),(1,1): area 3, centroid y = (1/3)(b1 + 2 b2)/(b1 + b2) h."""
    c = jnp.array([[[0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [3.0, 1.0, 0.0], [1.0, 1.0, 0.0]]])
    p = panels_from_corners(c)
    np.testing.assert_allclose(p.areas[0], 3.0, rtol=1e-14)
    np.testing.assert_allclose(p.centroids[0], [2.0, (4.0 + 4.0) / (3.0 * 6.0), 0.0], atol=1e-14)


def test_grid_flip_reverses_normals_and_keeps_tangent_u():
    """flip=True reverses n; tangent_u stays along the first index; tangent_v = n x u."""
    x, y = np.meshgrid(np.linspace(0, 1, 4), np.linspace(0, 2, 3), indexing="ij")
    nodes = jnp.stack([x, y, 0.1 * x * y], axis=-1)
    a = panels_from_grid(nodes)
    b = panels_from_grid(nodes, flip=True)
    assert a.areas.shape == (6,)
    np.testing.assert_allclose(a.normals, -b.normals, atol=1e-15)
    np.testing.assert_allclose(a.areas, b.areas, rtol=1e-14)
    np.testing.assert_allclose(a.tangent_u, b.tangent_u, atol=1e-15)
    assert np.all(np.asarray(a.tangent_u)[:, 0] > 0.9)
    np.testing.assert_allclose(b.tangent_v, np.cross(b.normals, b.tangent_u), atol=1e-15)
    # row-major: panel (i, j) = i * J + j has its first corner at nodes[i, j]
    np.testing.assert_allclose(a.corners[1 * 2 + 1, 0], nodes[1, 1])


def test_closed_cube_vector_area_sums_to_zero():
    """Six outward faces of a (distorted) cube: sum n dS = 0 and volume from div theorem."""
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                  [0, 0, 1], [1, 0, 1], [1.2, 1.1, 1.3], [0, 1, 1]], dtype=float)
    faces = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
    p = panels_from_corners(jnp.asarray(v[np.array(faces)]))
    total = np.asarray(p.vector_areas()).sum(axis=0)
    assert np.linalg.norm(total) < 1e-14
    volume = float(np.sum(np.asarray(p.centroids) * np.asarray(p.vector_areas())) / 3.0)
    assert volume > 0.9


def test_degenerate_panel_gradients_finite():
    """A panel collapsed to a point and a zero-length edge: values and gradients are finite."""
    def f(scale):
        c = jnp.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]])
        c = c * scale
        p = panels_from_corners(c)
        return jnp.sum(p.areas) + jnp.sum(p.normals) + jnp.sum(p.centroids) + jnp.sum(p.tangent_u)

    g0 = jax.grad(f)(0.0)
    g1 = jax.grad(f)(1.0)
    assert np.isfinite(g0) and np.isfinite(g1)
    # d(area)/d(scale) = 2 scale = 2 at scale 1, plus d(centroid sum)/d scale = 1
    np.testing.assert_allclose(g1, 2.0 + 1.0, rtol=1e-12)


def test_concatenate():
    a = panels_from_corners(_unit_square())
    b = panels_from_corners(_unit_square() + 1.0)
    c = concatenate_panels(a, b)
    assert c.count == 2
    np.testing.assert_allclose(c.centroids[1], [1.5, 1.5, 1.0], atol=1e-15)
