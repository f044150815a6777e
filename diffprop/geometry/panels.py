"""Flat quadrilateral panels from corner points (pure JAX, gradient-safe).

A panel is the quadrilateral ``c0 c1 c2 c3``. Its geometry (Hess & Smith 1967; Katz & Plotkin,
*Low-Speed Aerodynamics*, 2nd ed., sec. 12.2) is taken from the two diagonals:

* vector area  ``A n = 1/2 (c2 - c0) x (c3 - c1)``. For any (also non-planar) quadrilateral this
  equals ``1/2 sum_k c_k x c_{k+1}``, so the vector areas of a closed, conforming panel surface sum
  to zero exactly (up to round-off): the closed-body test ``sum n dS = 0`` relies on this;
* unit normal ``n = (c2 - c0) x (c3 - c1) / |..|``: the corner order decides the side; the mesh
  builders (:mod:`diffprop.geometry.mesh`) order corners so that ``n`` points into the fluid;
* area ``A = 1/2 |(c2 - c0) x (c3 - c1)|`` (the area projected on the mean plane);
* centroid: area-weighted mean of the centroids of the triangles ``c0 c1 c2`` and ``c0 c2 c3``,
  with the triangle areas measured along ``n`` (signed), so a collapsed quadrilateral
  (two equal corners: a triangle, as at a zero-chord tip or at the hub's axis) gets the
  triangle's centroid, not the corner mean;
* tangent frame: ``tangent_u`` along the first grid index (mid-point of edge c1 c2 minus mid-point
  of edge c0 c3 for grid panels), made orthogonal to ``n`` and normalised;
  ``tangent_v = n x tangent_u``.

Every square root and division uses the double-``where`` trick, so a degenerate panel (zero
diagonal cross product or zero edge) yields finite values and finite gradients, never NaN.
"""

from __future__ import annotations

import jax.numpy as jnp

from diffprop._pytree import pytree_dataclass

__all__ = [
    "Panels",
    "panels_from_corners",
    "panels_from_grid",
    "grid_corners",
    "concatenate_panels",
    "safe_norm",
    "safe_normalize",
]


@pytree_dataclass
class Panels:
    """N flat panels: corners (N, 4, 3); centroids, normals, tangents (N, 3); areas (N,)."""

    corners: jnp.ndarray
    centroids: jnp.ndarray
    normals: jnp.ndarray
    areas: jnp.ndarray
    tangent_u: jnp.ndarray
    tangent_v: jnp.ndarray

    @property
    def count(self) -> int:
        return self.areas.shape[0]

    def vector_areas(self):
        """``n dS`` per panel, (N, 3)."""
        return self.normals * self.areas[:, None]


def safe_norm(v, axis=-1, keepdims=False):
    """Euclidean norm with a finite (zero) gradient where the vector is zero (double where)."""
    s = jnp.sum(v * v, axis=axis, keepdims=keepdims)
    ok = s > 0.0
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, s, 1.0)), 0.0)


def safe_normalize(v, fallback=None):
    """``v / |v|`` along the last axis; where ``|v| = 0`` returns ``fallback`` (default 0)."""
    s = jnp.sum(v * v, axis=-1, keepdims=True)
    ok = s > 0.0
    unit = v / jnp.sqrt(jnp.where(ok, s, 1.0))
    if fallback is None:
        fallback = jnp.zeros_like(v)
    return jnp.where(ok, unit, fallback)


def panels_from_corners(corners, u_direction=None) -> Panels:
    """Panels from corners ``(..., 4, 3)`` (flattened to (N, 4, 3)); see the module docstring.

    ``u_direction`` (N, 3), optional: the direction of the first grid index; default the
    mid-edge vector ``(c1 + c2 - c0 - c3) / 2``.
    """
    corners = jnp.asarray(corners, dtype=float).reshape(-1, 4, 3)
    c0, c1, c2, c3 = (corners[:, k, :] for k in range(4))
    cross = jnp.cross(c2 - c0, c3 - c1)
    double_area = safe_norm(cross)
    normals = safe_normalize(cross)
    areas = 0.5 * double_area

    # centroid: two triangles, areas measured along n (signed, so a folded panel is not hidden)
    t1 = 0.5 * jnp.sum(jnp.cross(c1 - c0, c2 - c0) * normals, axis=-1)
    t2 = 0.5 * jnp.sum(jnp.cross(c2 - c0, c3 - c0) * normals, axis=-1)
    g1 = (c0 + c1 + c2) / 3.0
    g2 = (c0 + c2 + c3) / 3.0
    tot = t1 + t2
    ok = jnp.abs(tot) > 0.0
    w1 = jnp.where(ok, t1 / jnp.where(ok, tot, 1.0), 0.5)
    centroids = w1[:, None] * g1 + (1.0 - w1)[:, None] * g2

    if u_direction is None:
        u_direction = 0.5 * (c1 + c2 - c0 - c3)
    u = u_direction - jnp.sum(u_direction * normals, axis=-1, keepdims=True) * normals
    tangent_u = safe_normalize(u)
    tangent_v = jnp.cross(normals, tangent_u)
    return Panels(corners=corners, centroids=centroids, normals=normals, areas=areas,
                  tangent_u=tangent_u, tangent_v=tangent_v)


def grid_corners(nodes, *, flip: bool = False):
    """Corners (I*J, 4, 3) of the panels of a node grid (I+1, J+1, 3), row-major over (i, j).

    Default order ``n[i,j], n[i+1,j], n[i+1,j+1], n[i,j+1]``; ``flip=True`` reverses the
    orientation (``n[i,j], n[i,j+1], n[i+1,j+1], n[i+1,j]``) so the normal points the other way.
    """
    nodes = jnp.asarray(nodes, dtype=float)
    a = nodes[:-1, :-1]
    b = nodes[1:, :-1]
    c = nodes[1:, 1:]
    d = nodes[:-1, 1:]
    quad = (a, d, c, b) if flip else (a, b, c, d)
    return jnp.stack(quad, axis=-2).reshape(-1, 4, 3)


def panels_from_grid(nodes, *, flip: bool = False) -> Panels:
    """Panels of a structured node grid ``(I+1, J+1, 3)``, flattened row-major over (i, j).

    ``tangent_u`` follows the first grid index i whatever ``flip`` is.
    """
    nodes = jnp.asarray(nodes, dtype=float)
    a = nodes[:-1, :-1]
    b = nodes[1:, :-1]
    c = nodes[1:, 1:]
    d = nodes[:-1, 1:]
    u_dir = (0.5 * (b + c - a - d)).reshape(-1, 3)
    return panels_from_corners(grid_corners(nodes, flip=flip), u_direction=u_dir)


def concatenate_panels(*parts: Panels) -> Panels:
    """Panels of several sets, concatenated in order."""
    return Panels(**{
        name: jnp.concatenate([getattr(p, name) for p in parts], axis=0)
        for name in ("corners", "centroids", "normals", "areas", "tangent_u", "tangent_v")
    })
