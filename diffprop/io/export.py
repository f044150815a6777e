"""Mesh export: STL (watertight blades + hub), VTU (panels + wake with fields), offsets CSV.

Library: meshio (already a dependency; maintained, pure Python, writes STL and VTK XML
unstructured grids and many other formats with one API), so no STL/VTK writer of our own.
STEP/IGES are not written: the only well-kept writers are OpenCASCADE bindings (pythonocc-core,
cadquery), large compiled dependencies that install reliably only from conda; a CAD system
can loft a B-spline surface through the section offsets CSV instead (docs/geometry.md).

Every file is written atomically (:mod:`diffprop.io.output`).
"""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np
from scipy.spatial import cKDTree

from diffprop.geometry import mesh as M
from diffprop.io.output import atomic_write_text, atomic_write_with

__all__ = [
    "body_triangles",
    "edge_report",
    "write_stl",
    "write_vtu",
    "section_offsets",
    "write_offsets_csv",
]


def _merge_points(points: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Merge points closer than ``tol``: (unique points, index of each input point)."""
    tree = cKDTree(points)
    pairs = tree.query_pairs(tol, output_type="ndarray")
    parent = np.arange(len(points))

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for a, b in pairs:
        ra, rb = find(a), find(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    roots = np.array([find(a) for a in range(len(points))])
    uniq, index = np.unique(roots, return_inverse=True)
    return points[uniq], index


def body_triangles(mesh: M.PropellerMesh, tol_D: float = 1e-9):
    """Closed triangulated body (all blades + all hub sectors): (points (P, 3), tri (T, 3)).

    Each panel's quadrilateral (corner order with outward normal) is split into
    (c0 c1 c2) and (c0 c2 c3); coincident nodes (shared TE, collapsed tip, blade/hub junction,
    sector sides, axis points) are merged within ``tol_D * D``; triangles with a repeated vertex
    (collapsed panels) are dropped.
    """
    body = M._jit_all_body_panels(mesh)
    corners = np.asarray(body.corners)                      # (N, 4, 3)
    pts = corners.reshape(-1, 3)
    tol = tol_D * 2.0 * float(mesh.radius_m)
    unique, index = _merge_points(pts, tol)
    quad = index.reshape(-1, 4)
    tri = np.concatenate([quad[:, [0, 1, 2]], quad[:, [0, 2, 3]]], axis=0)
    keep = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])
    return unique, tri[keep]


def edge_report(triangles: np.ndarray) -> dict:
    """Edge statistics of a triangle set: a closed, consistently oriented 2-manifold has every
    undirected edge in exactly two triangles, traversed once in each direction."""
    e = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    undirected = np.sort(e, axis=1)
    _, counts = np.unique(undirected, axis=0, return_counts=True)
    _, directed_counts = np.unique(e, axis=0, return_counts=True)
    return {
        "edges": int(counts.size),
        "boundary_edges": int(np.sum(counts == 1)),
        "non_manifold_edges": int(np.sum(counts > 2)),
        "repeated_directed_edges": int(np.sum(directed_counts > 1)),
    }


def write_stl(path: str | Path, mesh: M.PropellerMesh, *, binary: bool = True) -> Path:
    """Watertight STL of blades + hub (metres), via meshio."""
    points, tri = body_triangles(mesh)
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
