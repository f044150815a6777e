"""Exports: watertight STL, VTU with fields, section offsets CSV (read back with meshio)."""

import jax
import meshio
import numpy as np
import pytest

from diffprop.geometry import mesh as M
from diffprop.io import export as E
from diffprop.io.case import load_case
from diffprop.io.propeller import load_propeller


@pytest.fixture(scope="module", params=["dtmb4119", "hsp5"])
def small_mesh(request):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prop = load_propeller(load_case(request.param))
    # cosine radial spacing, as when the 2 % volume bound below was set: on this 8 x 6 mesh
    # half-cosine's wide root strip twists HSP-5's quads more (triangles vs quads 2.1 %)
    opts = M.MeshOptions(chordwise_panels=8, radial_panels=6, hub_upstream_panels=4,
                         hub_downstream_panels=4, hub_circumferential_panels=4, wake_panels=30,
                         zero_tip_chord=request.param == "dtmb4119", radial_spacing="cosine")
    return jax.jit(M.build_mesh, static_argnums=1)(prop, opts)


def test_stl_is_watertight(small_mesh, tmp_path):
    """Every edge of the STL (read back, points merged) is shared by exactly two triangles, each
    direction once (closed, consistently oriented), and V - E + F = 2 (a sphere's topology)."""
    path = E.write_stl(tmp_path / "p.stl", small_mesh)
    back = meshio.read(path)
    tri_pts = back.points[back.cells_dict["triangle"]].reshape(-1, 3)
    pts, index = E._merge_points(tri_pts, 1e-9)
    tri = index.reshape(-1, 3)
    rep = E.edge_report(tri)
    assert rep["boundary_edges"] == 0 and rep["non_manifold_edges"] == 0
    assert rep["repeated_directed_edges"] == 0
    assert len(pts) - rep["edges"] + len(tri) == 2
    # outward: the float32 STL encloses the same positive volume as the float64 triangles
    # (to 1e-5: single precision), and that is the panel volume to 2 % (non-planar quads)
    def volume(p, t):
        a, b, c = (p[t[:, k]] for k in range(3))
        return np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0

    v64 = volume(*E.body_triangles(small_mesh))
    assert v64 > 0.0
    np.testing.assert_allclose(volume(pts.astype(float), tri), v64, rtol=1e-5)
    np.testing.assert_allclose(v64, M.mesh_stats(small_mesh)["enclosed_volume_m3"], rtol=2e-2)


def test_vtu_cells_and_fields(small_mesh, tmp_path):
    """VTU holds all body + wake quads, area/normal/part fields and a key-panel field repeated
    on every blade; wake cells get NaN for body fields."""
    key = M.key_panels(small_mesh)
    cp = np.linspace(-1.0, 1.0, key.count)
    path = E.write_vtu(tmp_path / "p.vtu", small_mesh, {"Cp": cp})
    back = meshio.read(path)
    n_body = M.all_body_panels(small_mesh).count
    n_wake = M.all_wake_panels(small_mesh).count
    assert sum(len(c.data) for c in back.cells) == n_body + n_wake
    data = {k: np.concatenate([np.asarray(v) for v in vals]) for k, vals in
            back.cell_data.items()}
    assert set(data) >= {"area", "normal", "part", "copy", "Cp"}
    body_areas = np.asarray(M.all_body_panels(small_mesh).areas)
    np.testing.assert_allclose(data["area"][:n_body], body_areas)
    nb = 2 * small_mesh.chordwise_panels * small_mesh.radial_panels
    np.testing.assert_allclose(data["Cp"][nb:2 * nb], cp[:nb])       # blade 1 = key blade
    assert np.all(np.isnan(data["Cp"][n_body:]))
    assert set(np.unique(data["part"])) == {0, 1, 2}


def test_offsets_csv_round_trip(small_mesh, tmp_path):
    """One row per section node and side; coordinates equal the mesh nodes to 9 digits."""
    path = E.write_offsets_csv(tmp_path / "o.csv", small_mesh)
    lines = path.read_text().splitlines()
    assert lines[0] == "r_R,side,k,x_c,x_m,y_m,z_m"
    nc, mc = small_mesh.chordwise_panels, small_mesh.radial_panels
    assert len(lines) - 1 == (mc + 1) * 2 * (nc + 1)
    rows = [ln.split(",") for ln in lines[1:]]
    nodes = np.asarray(small_mesh.blade_nodes)
    for r in rows[: 2 * (nc + 1)]:
        k = int(r[2])
        i = nc - k if r[1] == "face" else nc + k
        np.testing.assert_allclose([float(v) for v in r[4:]], nodes[i, 0], rtol=1e-8, atol=1e-12)
