"""Surface velocity from the potential on a structured panel grid.

The perturbation potential phi is known at the panel centroids. Its tangential gradient is
found from second-order, non-uniform finite differences along the two grid directions
(arc length between neighbouring centroids; one-sided three-point formulas at the grid
edges: the trailing edge, the root and the tip). Each arc direction is the centroid-line
direction projected on the panel's tangent plane. The two grid directions t_1, t_2 are not
orthogonal on a skewed blade, so the gradient g is the solution of the metric system

    g . t_1 = d phi / d s_1,   g . t_2 = d phi / d s_2,   g . n = 0

(the "non-orthogonal correction" of the paper, section 3; Hsin 1990 sec. 2.4). The total
surface velocity in the blade frame is the tangential part of the inflow plus g
(its normal part vanishes by the boundary condition):  V = V_in - (V_in . n) n + g.
"""

from __future__ import annotations

import jax.numpy as jnp


def _norm(v):
    return jnp.sqrt(jnp.sum(v * v, axis=-1))


def _derivative_along(values, points, axis: int):
    """d(values)/ds along grid ``axis`` and the unit direction of s, both (I, J[, 3])."""
    v = jnp.moveaxis(values, axis, 0)
    p = jnp.moveaxis(points, axis, 0)
    h = _norm(p[1:] - p[:-1])                      # (I-1, J) spacings
    h1, h2 = h[:-1], h[1:]
    vm, v0, vp = v[:-2], v[1:-1], v[2:]
    interior = (-h2 / (h1 * (h1 + h2)) * vm + (h2 - h1) / (h1 * h2) * v0
                + h1 / (h2 * (h1 + h2)) * vp)
    a, b = h[0], h[1]
    first = (-(2 * a + b) / (a * (a + b)) * v[0] + (a + b) / (a * b) * v[1]
             - a / (b * (a + b)) * v[2])
    a, b = h[-2], h[-1]
    last = (b / (a * (a + b)) * v[-3] - (a + b) / (a * b) * v[-2]
            + (a + 2 * b) / (b * (a + b)) * v[-1])
    deriv = jnp.concatenate([first[None], interior, last[None]], axis=0)
    direction = jnp.concatenate([(p[1] - p[0])[None], p[2:] - p[:-2], (p[-1] - p[-2])[None]])
    direction = direction / _norm(direction)[..., None]
    return jnp.moveaxis(deriv, 0, axis), jnp.moveaxis(direction, 0, axis)


def _tangent_unit(t, n):
    t = t - jnp.sum(t * n, axis=-1, keepdims=True) * n
    return t / _norm(t)[..., None]


def tangential_gradient(values, centroids, normals):
    """Surface gradient of a centroid field on one structured patch.

    values (I, J), centroids (I, J, 3), normals (I, J, 3) -> gradient (I, J, 3).
    Needs I >= 3 and J >= 3.
    """
    d1, t1 = _derivative_along(values, centroids, 0)
    d2, t2 = _derivative_along(values, centroids, 1)
    # d/ds is an arc-length derivative: its direction is the tangent of the arc at the panel,
    # i.e. the centroid-line direction projected on the panel's tangent plane (without the
    # projection a curved surface, e.g. a leading edge, inflates the velocity by 1/cos).
    t1 = _tangent_unit(t1, normals)
    t2 = _tangent_unit(t2, normals)
    # The gradient g solves t1.g = d1, t2.g = d2, n.g = 0 (the non-orthogonal metric
    # correction). Cramer's rule for the rows (t1, t2, n): the inverse's columns are
    # (t2 x n, n x t1, t1 x t2) / det with det = t1 . (t2 x n). Written out rather than a
    # batched jnp.linalg.solve: one LAPACK call per panel batch deadlocked XLA's 2-thread
    # CPU pool when two such solves ran concurrently (jaxlib's ParallelBatchMap inside a
    # pool worker, seen at 40 x 48 panels), and the closed form is cheaper.
    t2_x_n = jnp.cross(t2, normals)
    n_x_t1 = jnp.cross(normals, t1)
    det = jnp.sum(t1 * t2_x_n, axis=-1, keepdims=True)
    return (d1[..., None] * t2_x_n + d2[..., None] * n_x_t1) / det


def freeze_tip_rows(gradient, normals, rows: int):
    """Replace the gradient on the last ``rows`` grid rows (axis 1) by that of the row just
    inside them, projected on each panel's tangent plane (see :func:`surface_velocity`)."""
    if rows <= 0:
        return gradient
    anchor = gradient[:, -rows - 1:-rows]                          # (I, 1, 3)
    n = normals[:, -rows:]
    tip = anchor - jnp.sum(anchor * n, axis=-1, keepdims=True) * n
    return jnp.concatenate([gradient[:, :-rows], tip], axis=1)


def surface_velocity(potential_patches, centroid_patches, normal_patches, inflow_patches,
                     frozen_tip_rows=()):
    """Total velocity V = V_in,t + grad_s phi on each patch (lists of per-patch arrays).

    ``frozen_tip_rows``: per patch, the number of outer grid rows (axis 1, the blade's tip
    strips under the pressure-Kutta tip closure) whose perturbation velocity is taken from the
    row just inside them instead of their own finite differences. Toward a tip of vanishing
    chord the chordwise and spanwise grid lines become parallel near the leading and trailing
    edges (metric determinant 0.02), the spanwise difference there is one-sided, and potential
    flow round the sharp tip edge is singular: the last strip's Cp reached -3.6e4 (n^2 D^2
    scale) on DTMB 4119 20 x 48 at J = 0.5, and its panels alone moved KT by -0.010 .. +0.021
    on meshes that differ only in the radial count. The real flow separates there into the tip
    vortex and does not carry that suction.
    """
    out = []
    rows = tuple(frozen_tip_rows) + (0,) * (len(potential_patches) - len(frozen_tip_rows))
    for phi, c, n, vin, k in zip(potential_patches, centroid_patches, normal_patches,
                                 inflow_patches, rows, strict=True):
        g = freeze_tip_rows(tangential_gradient(phi, c, n), n, int(k))
        vin_t = vin - jnp.sum(vin * n, axis=-1, keepdims=True) * n
        out.append(vin_t + g)
    return out
