"""Reference values of the panel integrals by tensor Gauss-Legendre quadrature (numpy).

Used to validate the closed forms of :mod:`diffprop.bem.influence` (tests, docs). The panel is
the same flat projected quadrilateral as there (corners projected on the plane through the
corner mean with normal ``(c2 - c0) x (c3 - c1)``), parametrised bilinearly over [0, 1]^2,
split into ``subdivisions^2`` cells with ``order^2`` Gauss-Legendre points each. The
integrands are smooth for field points off the panel, so the error decays like
``(h / (2 dist))^(2 order)`` with ``h`` the cell size and ``dist`` the distance to the panel.
"""

from __future__ import annotations

import numpy as np


def projected_corners(corners):
    """Corners ``(4, 3)`` projected on the panel's mean plane, and the unit normal."""
    c = np.asarray(corners, np.float64)
    centre = c.mean(axis=0)
    normal = np.cross(c[2] - c[0], c[3] - c[1])
    normal /= np.linalg.norm(normal)
    return c - np.outer((c - centre) @ normal, normal), normal


def quadrature_nodes(corners, *, subdivisions=16, order=10, surface="projected"):
    """Nodes ``(K, 3)``, weights ``(K,)`` (area elements) and normal of the projected panel;
    ``surface="bilinear"``: nodes on the true bilinear (hyperboloidal) surface through the
    corners, and the normal ``(K, 3)`` of each node."""
    if surface == "bilinear":
        p = np.asarray(corners, np.float64)
    else:
        p, normal = projected_corners(corners)
    g, w = np.polynomial.legendre.leggauss(order)
    g = 0.5 * (g + 1.0)
    w = 0.5 * w
    edges = np.arange(subdivisions) / subdivisions
    s = (edges[:, None] + g[None, :] / subdivisions).reshape(-1)
    ws = np.tile(w / subdivisions, subdivisions)
    ss, tt = np.meshgrid(s, s, indexing="ij")
    wst = np.outer(ws, ws)
    ss, tt, wst = ss.ravel(), tt.ravel(), wst.ravel()
    shape = np.stack([(1 - ss) * (1 - tt), ss * (1 - tt), ss * tt, (1 - ss) * tt], axis=1)
    nodes = shape @ p
    dq_ds = (1 - tt)[:, None] * (p[1] - p[0]) + tt[:, None] * (p[2] - p[3])
    dq_dt = (1 - ss)[:, None] * (p[3] - p[0]) + ss[:, None] * (p[2] - p[1])
    area_vec = np.cross(dq_ds, dq_dt)
    jac = np.linalg.norm(area_vec, axis=1)
    if surface == "bilinear":
        normal = area_vec / jac[:, None]
    return nodes, wst * jac, normal


def quadrature_influence(points, corners, *, subdivisions=16, order=10, surface="projected"):
    """``(S, D)`` at ``points (M, 3)`` of the projected panel ``corners (4, 3)`` by quadrature.

    ``S = int 1/|x - q| dS``, ``D = int n.(x - q)/|x - q|^3 dS`` (same definitions as
    :mod:`diffprop.bem.influence`). Not valid for points on or very near the panel.
    ``surface="bilinear"`` integrates over the true bilinear surface through the corners
    (whose doublet integral, a solid angle, depends on the contour only).
    """
    nodes, weights, normal = quadrature_nodes(corners, subdivisions=subdivisions, order=order,
                                              surface=surface)
    pts = np.atleast_2d(np.asarray(points, np.float64))
    source = np.empty(len(pts))
    doublet = np.empty(len(pts))
    for start in range(0, len(pts), 64):
        x = pts[start : start + 64]
        rel = x[:, None, :] - nodes[None, :, :]
        r = np.sqrt(np.sum(rel * rel, axis=-1))
        source[start : start + 64] = (weights / r).sum(axis=1)
        rel_n = rel @ normal if normal.ndim == 1 else np.sum(rel * normal[None], axis=-1)
        doublet[start : start + 64] = (weights * rel_n / r**3).sum(axis=1)
    return source, doublet
