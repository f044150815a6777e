"""Mesh export: STL (watertight blades + hub), VTU (panels + wake with fields), offsets CSV.

Library: meshio (already a dependency; maintained, pure Python, writes STL and VTK XML
unstructured grids and many other formats with one API), so no STL/VTK writer of our own.
STEP/IGES are not written: the only well-kept writers are OpenCASCADE bindings (pythonocc-core,
cadquery), large compiled dependencies that install reliably only from conda; a CAD system
can loft a B-spline surface through the section offsets CSV instead (docs/geometry.md).

The STL's closed surface (:func:`body_triangles`): nodes are welded with scipy (cKDTree pairs,
connected components of ``scipy.sparse.csgraph``); edges shorter than :data:`WELD_TOL_D` are
contracted here under the link condition (a few lines of numpy). Mesh libraries were looked at:
trimesh's ``merge_vertices`` welds by position alone (the way a knife-edge tip sliver becomes
edges in four triangles), and pymeshlab / open3d are large compiled dependencies for one call.

Every file is written atomically (:mod:`diffprop.io.output`).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import meshio
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from diffprop.errors import DiffpropError
from diffprop.geometry import mesh as M
from diffprop.io.output import atomic_write_text, atomic_write_with

__all__ = [
    "WELD_TOL_D",
    "ExportError",
    "body_triangles",
    "edge_report",
    "write_stl",
    "write_vtu",
    "section_offsets",
    "write_offsets_csv",
]


#: Vertices of an exported STL closer than this (times D) are one vertex. A binary STL stores
#: float32 coordinates (about 1.2e-7 relative, so 2e-7 D of rounding in a vertex distance on
#: the default hub lengths), and readers weld vertices by a tolerance of that order or above:
#: a closed triangulation whose distinct vertices are closer than the reader's tolerance comes
#: back with zero-area triangles and edges in four triangles. 1e-5 D (15 um on HSP-5,
#: 3 um on DTMB 4119) is 50 times the float32 rounding and far below any modelled feature.
WELD_TOL_D = 1e-5

#: Tolerance (times D) of the topological weld: nodes that are one node by construction
#: (shared trailing edge, collapsed tip, knife-edge tip row, blade/hub junction, sector sides,
#: hub axis points) agree to round-off.
COINCIDENT_TOL_D = 1e-9


class ExportError(DiffpropError, ValueError):
    """The panel mesh cannot be written as a closed 2-manifold (the message says where)."""


def _merge_points(points: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Merge points closer than ``tol``, transitively (the connected components of the graph
    of close pairs, scipy.sparse.csgraph): (unique points, index of each input point).
    Each unique point is the first input point of its group."""
    pairs = cKDTree(points).query_pairs(tol, output_type="ndarray")
    n = len(points)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    _, first = np.unique(labels, return_index=True)
    return points[first], labels


def _edge_keys(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Directed edges (3T, 2) of triangles and their undirected int64 keys min * n + max."""
    e = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    n = int(triangles.max()) + 1 if triangles.size else 1
    key = np.minimum(e[:, 0], e[:, 1]).astype(np.int64) * n + np.maximum(e[:, 0], e[:, 1])
    return e, key, n


def _triangle_normals(points: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Unnormalised normals (b - a) x (c - a), i.e. twice the vector areas."""
    a, b, c = (points[tri[:, k]] for k in range(3))
    return np.cross(b - a, c - a)


def _collapse_short_edges(points: np.ndarray, tri: np.ndarray, tol: float, where
                          ) -> np.ndarray:
    """Collapse every edge shorter than ``tol`` of a closed, oriented triangulation.

    An edge (a, b) is contracted to one of its end points only where that keeps a closed
    2-manifold (the link condition: the vertices adjacent to both a and b are exactly the
    two apexes of the edge's two triangles; Dey et al. 1999, "Topology preserving edge
    contraction") and flips no remaining triangle (each moved triangle keeps its normal's
    sense). The edge's two triangles vanish; nothing else is removed. Shortest edge first.
    Raises :class:`ExportError` (naming ``where(point)``) where neither end point can be kept.
    Returns the triangles with vertex indices into ``points`` (collapsed vertices unused).
    """
    tri = tri.copy()
    alive = np.ones(len(tri), dtype=bool)
    while True:                          # a contraction can make a neighbouring edge short
        _, key, n = _edge_keys(tri[alive])
        key = np.unique(key)
        edges = np.stack([key // n, key % n], axis=1)
        length = np.linalg.norm(points[edges[:, 0]] - points[edges[:, 1]], axis=1)
        short = np.flatnonzero(length < tol)
        if short.size == 0:
            break
        touched = np.zeros(len(points), dtype=bool)
        for e in short[np.argsort(length[short], kind="stable")]:
            a, b = (int(v) for v in edges[e])
            if touched[a] or touched[b]:
                continue                 # next pass, with the edges as they are then
            has_a = alive & np.any(tri == a, axis=1)
            has_b = alive & np.any(tri == b, axis=1)
            shared = has_a & has_b
            if shared.sum() != 2:
                raise ExportError(f"STL export: the edge at {where(points[a])} is in "
                                  f"{int(shared.sum())} triangles (expected 2)")
            apexes = set(tri[shared].ravel().tolist()) - {a, b}
            common = (set(tri[has_a].ravel().tolist())
                      & set(tri[has_b].ravel().tolist())) - {a, b}
            if common != apexes:
                raise ExportError(
                    f"STL export: an edge of {length[e]:.3g} m at {where(points[a])} is "
                    f"shorter than the weld tolerance {tol:.3g} m, but contracting it would "
                    "pinch the surface (two sheets of the body closer than that there)")
            for keep, drop, moved in ((a, b, has_b & ~shared), (b, a, has_a & ~shared)):
                before = _triangle_normals(points, tri[moved])
                after_tri = np.where(tri[moved] == drop, keep, tri[moved])
                after = _triangle_normals(points, after_tri)
                if np.all(np.einsum("ij,ij->i", before, after) > 0.0):
                    tri[moved] = after_tri
                    alive[shared] = False
                    touched[np.unique(tri[has_a | has_b])] = True
                    break
            else:
                raise ExportError(f"STL export: contracting the {length[e]:.3g} m edge at "
                                  f"{where(points[a])} would fold a triangle over")
    return tri[alive]


def body_triangles(mesh: M.PropellerMesh, weld_tol_D: float = WELD_TOL_D):
    """Closed triangulated body (all blades + all hub sectors): (points (P, 3), tri (T, 3)).

    Each panel's quadrilateral (corner order with outward normal) is split into
    (c0 c1 c2) and (c0 c2 c3). Nodes that are one node by construction are merged within
    ``COINCIDENT_TOL_D * D``, and triangles with a repeated vertex (collapsed panels at a
    zero-chord tip, on the knife-edge tip row and at the hub's axis points) dropped. Then every
    edge shorter than ``weld_tol_D * D`` is contracted in a topology-preserving way
    (:func:`_collapse_short_edges`): at HSP-5's knife-edge tip (tip chord 0.0238 D) the first
    chordwise station of the cosine-le spacing (1.5e-5 c at NC = 20) puts the tip row's nodes
    next to the leading edge 5.4e-7 m (3.7e-7 D) from the leading-edge point, which a reader
    that welds vertices by a tolerance above that turns into zero-area triangles and edges in
    four triangles. Nodes move by less than ``weld_tol_D * D``.

    The result is checked: a closed 2-manifold (every edge in two triangles, once in each
    direction), no triangle of zero area; else :class:`ExportError`, saying where. A warning is
    given where two vertices that share no edge remain closer than the weld tolerance (a section
    thinner than it: exact in the file, but a reader that welds by that tolerance will pinch it).
    """
    body = M._jit_all_body_panels(mesh)
    corners = np.asarray(body.corners)                      # (N, 4, 3)
    diameter = 2.0 * float(mesh.radius_m)
    r_tip = float(mesh.radius_m)

    def where(p):
        return (f"x = {p[0]:.6g} m, r/R = {np.hypot(p[1], p[2]) / r_tip:.4f}, "
                f"theta = {np.degrees(np.arctan2(p[2], p[1])):.2f} deg")

    unique, index = _merge_points(corners.reshape(-1, 3), COINCIDENT_TOL_D * diameter)
    quad = index.reshape(-1, 4)
    tri = np.concatenate([quad[:, [0, 1, 2]], quad[:, [0, 2, 3]]], axis=0)
    keep = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])
    tri = tri[keep]
    rep = edge_report(tri)
    if rep["boundary_edges"] or rep["non_manifold_edges"] or rep["repeated_directed_edges"]:
        raise ExportError(f"STL export: the panel mesh is not a closed oriented surface "
                          f"before welding ({rep}): two parts of the body touch (a blade on "
                          "the hub or on its neighbour, or a section of zero thickness)")
    tol = weld_tol_D * diameter
    tri = _collapse_short_edges(unique, tri, tol, where)
    used, tri = np.unique(tri, return_inverse=True)
    points, tri = unique[used], tri.reshape(-1, 3)
    rep = edge_report(tri)
    if rep["boundary_edges"] or rep["non_manifold_edges"] or rep["repeated_directed_edges"]:
        raise ExportError(f"STL export: welding at {tol:.3g} m left a surface that is not a "
                          f"closed oriented 2-manifold ({rep})")
    area = 0.5 * np.linalg.norm(_triangle_normals(points, tri), axis=1)
    if not np.all(area > 0.0):
        k = int(np.argmin(area))
        raise ExportError(f"STL export: a triangle of zero area at {where(points[tri[k, 0]])}")
    near = cKDTree(points).query_pairs(tol, output_type="ndarray")
    if len(near):
        d = np.linalg.norm(points[near[:, 0]] - points[near[:, 1]], axis=1)
        k = int(np.argmin(d))
        warnings.warn(f"STL export: {len(near)} vertex pair(s) not joined by an edge are closer "
                      f"than the weld tolerance {tol:.3g} m (closest {d[k]:.3g} m at "
                      f"{where(points[near[k, 0]])}): the body is thinner than that there; a "
                      "reader that welds vertices by that tolerance will pinch it",
                      stacklevel=2)
    return points, tri


def edge_report(triangles: np.ndarray) -> dict:
    """Edge statistics of a triangle set: a closed, consistently oriented 2-manifold has every
    undirected edge in exactly two triangles, traversed once in each direction."""
    e, key, n = _edge_keys(np.asarray(triangles))
    _, counts = np.unique(key, return_counts=True)
    _, directed_counts = np.unique(e[:, 0].astype(np.int64) * n + e[:, 1], return_counts=True)
    return {
        "edges": int(counts.size),
        "boundary_edges": int(np.sum(counts == 1)),
        "non_manifold_edges": int(np.sum(counts > 2)),
        "repeated_directed_edges": int(np.sum(directed_counts > 1)),
    }


def write_stl(path: str | Path, mesh: M.PropellerMesh, *, binary: bool = True,
              triangles: tuple[np.ndarray, np.ndarray] | None = None) -> Path:
    """Watertight STL of blades + hub (metres), via meshio.

    ``triangles``: the ``(points, tri)`` of :func:`body_triangles` when already computed (the
    CLI does so before it writes anything). The binary file's float32 vertices are checked
    to stay distinct and every triangle to keep a non-zero area (:class:`ExportError`).
    """
    points, tri = body_triangles(mesh) if triangles is None else triangles
    if binary:
        p32 = points.astype(np.float32).astype(float)
        area32 = 0.5 * np.linalg.norm(_triangle_normals(p32, tri), axis=1)
        if len(np.unique(p32, axis=0)) != len(p32) or not np.all(area32 > 0.0):
            raise ExportError("STL export: float32 coordinates do not resolve the welded "
                              "vertices (raise the weld tolerance)")
    m = meshio.Mesh(points, [("triangle", tri)])
    return atomic_write_with(path, lambda tmp: meshio.write(tmp, m, file_format="stl",
                                                            binary=binary))


def _grid_cells(shape_nodes: tuple[int, int], offset: int, flip: bool) -> np.ndarray:
    ni, nj = shape_nodes
    idx = np.arange(ni * nj).reshape(ni, nj) + offset
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    quad = (a, d, c, b) if flip else (a, b, c, d)
    return np.stack(quad, axis=-1).reshape(-1, 4)


def write_vtu(path: str | Path, mesh: M.PropellerMesh, fields: dict | None = None, *,
              wake: bool = True) -> Path:
    """VTU (VTK XML unstructured grid) of all panels for ParaView, via meshio.

    Cells: the body quadrilaterals (blade 0 .. Z-1, then hub sectors 0 .. Z-1) and, with
    ``wake``, the wake quadrilaterals. Cell fields: ``area``, ``normal`` (3), ``part``
    (0 blade, 1 hub, 2 wake), ``copy`` (blade index k). ``fields``: extra cell arrays by name,
    given for the key panels (``key_panels`` order: key blade then key hub sector; repeated on
    every copy, i.e. a symmetric solution) or for all body panels (``all_body_panels`` order);
    wake cells get NaN.
    """
    z = mesh.blades
    blade_grids = [np.asarray(M.rotate_nodes(mesh.blade_nodes, k, z, mesh.rotation))
                   for k in range(z)]
    hub_grids = [np.asarray(M.rotate_nodes(mesh.hub_nodes, k, z, mesh.rotation)) for k in range(z)]
    wake_grids = ([np.asarray(M.rotate_nodes(mesh.wake_nodes, k, z, mesh.rotation))
                   for k in range(z)] if wake else [])
    points, body_cells, wake_cells = [], [], []
    part, copy = [], []
    offset = 0
    for kind, grids, flip in ((0, blade_grids, M.blade_flip(mesh.rotation)),
                              (1, hub_grids, M.hub_flip(mesh.rotation)),
                              (2, wake_grids, M.wake_flip(mesh.rotation))):
        for k, g in enumerate(grids):
            cells = _grid_cells(g.shape[:2], offset, flip)
            (wake_cells if kind == 2 else body_cells).append(cells)
            part.append(np.full(len(cells), kind))
            copy.append(np.full(len(cells), k))
            points.append(g.reshape(-1, 3))
            offset += g.shape[0] * g.shape[1]
    points = np.concatenate(points)
    body_cells = np.concatenate(body_cells)
    blocks = [("quad", body_cells)]
    body = M._jit_all_body_panels(mesh)
    areas = [np.asarray(body.areas)]
    normals = [np.asarray(body.normals)]
    n_body = len(body_cells)
    n_wake = 0
    if wake:
        wake_cells = np.concatenate(wake_cells)
        blocks.append(("quad", wake_cells))
        wp = M._jit_all_wake_panels(mesh)
        areas.append(np.asarray(wp.areas))
        normals.append(np.asarray(wp.normals))
        n_wake = len(wake_cells)
    part = np.concatenate(part)
    copy = np.concatenate(copy)
    cell_data = {
        "area": areas,
        "normal": normals,
        "part": [part[:n_body], part[n_body:]] if wake else [part],
        "copy": [copy[:n_body], copy[n_body:]] if wake else [copy],
    }
    n_key = n_body // z
    nb = 2 * mesh.chordwise_panels * mesh.radial_panels
    for name, values in (fields or {}).items():
        v = np.asarray(values, dtype=float)
        if v.shape[0] == n_key:
            blade_v, hub_v = v[:nb], v[nb:]
            full = np.concatenate([np.tile(blade_v, (z,) + (1,) * (v.ndim - 1)),
                                   np.tile(hub_v, (z,) + (1,) * (v.ndim - 1))])
        elif v.shape[0] == n_body:
            full = v
        else:
            raise ValueError(f"field {name!r} has {v.shape[0]} values; expected {n_key} (key "
                             f"panels) or {n_body} (all body panels)")
        cell_data[name] = [full] + ([np.full((n_wake,) + v.shape[1:], np.nan)] if wake else [])
    m = meshio.Mesh(points, blocks, cell_data=cell_data)
    return atomic_write_with(path, lambda tmp: meshio.write(tmp, m, file_format="vtu"))


def section_offsets(mesh: M.PropellerMesh) -> tuple[list[str], list[tuple]]:
    """Rows ``r_R, side, k, x_c, x_m, y_m, z_m`` of every key-blade section node (for CAD).

    ``side`` is ``face`` or ``back``, ``k`` = 0 (LE) .. NC (TE), ``x_c`` the chord fraction of the
    node's chordwise station; one row per node, the LE and TE nodes listed on both sides.
    """
    nodes = np.asarray(mesh.blade_nodes)
    nc = mesh.chordwise_panels
    r_R = np.asarray(mesh.node_r_m) / float(mesh.radius_m)
    x_c = np.asarray(mesh.chordwise_x_c)
    rows = []
    for j in range(nodes.shape[1]):
        for side, idx in (("face", np.arange(nc, -1, -1)), ("back", np.arange(nc, 2 * nc + 1))):
            for k, i in enumerate(idx):
                x, y, z = nodes[i, j]
                rows.append((float(r_R[j]), side, k, float(x_c[k]), float(x), float(y), float(z)))
    return ["r_R", "side", "k", "x_c", "x_m", "y_m", "z_m"], rows


def write_offsets_csv(path: str | Path, mesh: M.PropellerMesh) -> Path:
    """Section offsets CSV (see :func:`section_offsets`), coordinates to 9 significant digits."""
    columns, rows = section_offsets(mesh)
    text = [",".join(columns)]
    for r_R, side, k, x_c, x, y, z in rows:
        text.append(f"{r_R:.9g},{side},{k},{x_c:.9g},{x:.9g},{y:.9g},{z:.9g}")
    return atomic_write_text(path, "\n".join(text) + "\n")
