"""Every exported STL is a closed 2-manifold: built-in cases and random high-skew user tables.

The checker reads the binary STL back with meshio (float32 vertices), welds vertices closer than
a tolerance relative to the diameter D, as a reader does, and then asks: every edge in exactly
two triangles, each direction once (closed, consistently oriented), V - E + F = 2 (the body,
blades and hub, has a sphere's topology), no triangle with a repeated vertex and none thinner
than 5e-7 D (its smallest altitude). Tolerances: float32 rounds a coordinate of size ~D to
6e-8 D, so a vertex distance to ~2e-7 D; 5e-7 D is above that rounding and below every real
feature of these meshes (the thinnest triangle left is 2e-6 D). Readers are checked at
exact equality, 1e-6 D and 5e-6 D, all below the exporter's weld tolerance
(``export.WELD_TOL_D`` = 1e-5 D).

Before the fix, HSP-5's knife-edge tip (tip chord 0.0238 D, NC = 20 cosine-le) had tip-row nodes
3.7e-7 D apart at the leading edge: a weld at 1e-6 D turned the two triangles on that edge into
zero-area ones, and the edges from the tip-row leading edge to the next row (r/R = 0.998) lay
in four triangles.
"""

import warnings

import jax
import jax.numpy as jnp
import meshio
import numpy as np
import pytest
from scipy.spatial import cKDTree

from diffprop.errors import CaseError
from diffprop.geometry import mesh as M
from diffprop.geometry import radial
from diffprop.geometry.propeller import BladeTable, Propeller
from diffprop.io import export as E
from diffprop.io.case import builtin_case_names, load_case
from diffprop.io.mesh_case import mesh_options
from diffprop.io.propeller import load_propeller

READER_TOLS_D = (0.0, 1e-6, 5e-6)
MIN_ALTITUDE_D = 5e-7

build = jax.jit(M.build_mesh, static_argnums=1)


def _weld(points: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    if tol == 0.0:
        uniq, index = np.unique(points, axis=0, return_inverse=True)
        return uniq, index.ravel()
    return E._merge_points(points, tol)


def watertight_report(path, diameter_m: float, tol_D: float) -> dict:
    """Read an STL, weld its vertices within ``tol_D * D`` and describe the triangle set."""
    back = meshio.read(path)
    corners = back.points[back.cells_dict["triangle"]].reshape(-1, 3).astype(float)
    points, index = _weld(corners, tol_D * diameter_m)
    tri = index.reshape(-1, 3)
    repeated = (tri[:, 0] == tri[:, 1]) | (tri[:, 1] == tri[:, 2]) | (tri[:, 0] == tri[:, 2])
    a, b, c = (points[tri[:, k]] for k in range(3))
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    longest = np.max([np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1),
                      np.linalg.norm(a - c, axis=1)], axis=0)
    rep = E.edge_report(tri)
    rep.update(points=len(points), triangles=len(tri), repeated_vertex=int(repeated.sum()),
               euler=len(points) - rep["edges"] + len(tri),
               min_altitude_D=float(np.min(2.0 * area / longest)) / diameter_m)
    return rep


def assert_watertight(path, diameter_m: float):
    for tol_D in READER_TOLS_D:
        rep = watertight_report(path, diameter_m, tol_D)
        msg = f"reader weld {tol_D:g} D: {rep}"
        assert rep["boundary_edges"] == 0 and rep["non_manifold_edges"] == 0, msg
        assert rep["repeated_directed_edges"] == 0, msg
        assert rep["repeated_vertex"] == 0 and rep["min_altitude_D"] > MIN_ALTITUDE_D, msg
        assert rep["euler"] == 2, msg


def _builtin_propellers():
    names = []
    for name in builtin_case_names():
        if load_case(name).has("propeller"):
            names.append(name)
    return names


def test_builtin_cases_with_a_propeller():
    """Every built-in case with a [propeller] is checked below (uv120 carries HSP-5 for the
    behind-hull stage), the two propellers of the paper among them."""
    assert {"dtmb4119", "hsp5"} <= set(_builtin_propellers())


@pytest.mark.parametrize("name", _builtin_propellers())
def test_builtin_stl_is_closed_manifold(name, tmp_path):
    """The STL of ``diffprop geometry --case NAME``: the case's own [mesh] (20 x 24 on both;
    the sliver is set by NC and the tip chord), built and exported as the command does."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # dtmb4119.csv's ignored column (another issue)
        case = load_case(name)
        prop = load_propeller(case)
    opts = mesh_options(case, zero_tip_chord=radial.has_zero_tip_chord(prop.table))
    mesh = M.build_mesh_compiled(prop, opts)
    M.check_mesh(mesh, case.file)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        path = E.write_stl(tmp_path / "propeller.stl", mesh)
    assert not [w for w in caught if "STL export" in str(w.message)]   # nothing too thin
    assert_watertight(path, float(prop.diameter_m))
    # the welded surface encloses the panels' volume (the quads are not planar: 0.5 %)
    points, tri = E.body_triangles(mesh)
    a, b, c = (points[tri[:, k]] for k in range(3))
    volume = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0
    np.testing.assert_allclose(volume, M.mesh_stats(mesh)["enclosed_volume_m3"], rtol=5e-3)


def test_hsp5_tip_sliver_is_contracted():
    """HSP-5's knife-edge tip row has nodes 3.7e-7 D from the leading-edge point; the export
    contracts exactly those edges (one per blade) and the second chordwise station's
    (5.6e-6 D), and keeps every other node: 10 vertices fewer, 20 triangles fewer."""
    case = load_case("hsp5")
    prop = load_propeller(case)
    mesh = M.build_mesh_compiled(prop, mesh_options(case, zero_tip_chord=False))
    diameter = float(prop.diameter_m)
    corners = np.asarray(M._jit_all_body_panels(mesh).corners).reshape(-1, 3)
    raw, _ = E._merge_points(corners, E.COINCIDENT_TOL_D * diameter)
    d, _ = cKDTree(raw).query(raw, k=2)
    assert d[:, 1].min() < 4e-7 * diameter                      # the sliver is there
    points, tri = E.body_triangles(mesh)
    d, _ = cKDTree(points).query(points, k=2)
    assert d[:, 1].min() >= E.WELD_TOL_D * diameter
    assert len(raw) - len(points) == 2 * prop.blades
    assert len(tri) == 2 * len(points) - 4                      # closed, genus 0


def _random_table(rng, *, zero_tip: bool, tip_chord_D: tuple, blades: int, rotation: int):
    """A high-skew blade table on 8 stations: tip skew 30-60 deg, rake -0.05 .. 0.08 D at the
    tip, chord 0.2-0.45 D with a mid-span bulge, thickness 0.03-0.05 D at the root to
    0.002-0.006 D at the tip, and a zero tip chord or a finite one drawn log-uniformly from
    ``tip_chord_D`` (HSP-5 has 0.0238 D)."""
    n = 8
    hub = float(rng.uniform(0.15, 0.25))
    r = np.r_[hub + rng.uniform(0.0, 0.03), np.sort(rng.uniform(hub + 0.05, 0.97, n - 2)), 1.0]
    s = (r - r[0]) / (1.0 - r[0])
    c = rng.uniform(0.2, 0.45) * (1 + 0.5 * np.sin(np.pi * s)) * rng.uniform(0.9, 1.1, n)
    t = rng.uniform(0.03, 0.05) * (1 - s) + rng.uniform(0.002, 0.006) * s
    if zero_tip:
        c[-1], t[-1] = 0.0, 0.0
    else:
        c[-1] = float(np.exp(rng.uniform(*np.log(tip_chord_D))))
    skew = rng.uniform(30, 60) * s ** rng.uniform(1.3, 2.0) - rng.uniform(0, 5) * s * (1 - s)
    table = BladeTable(r_R=jnp.asarray(r), c_D=jnp.asarray(c),
                       P_D=jnp.asarray(rng.uniform(0.6, 1.3) + rng.uniform(-0.1, 0.1) * s),
                       skew_deg=jnp.asarray(skew), rake_D=jnp.asarray(rng.uniform(-0.05, 0.08) * s),
                       t_D=jnp.asarray(t), f_c=jnp.asarray(rng.uniform(0.0, 0.03, n)))
    return Propeller(table=table, diameter_m=jnp.asarray(rng.uniform(0.2, 6.0)),
                     hub_radius_ratio=jnp.asarray(hub), blades=blades, rotation=rotation)


#: (zero tip chord, finite tip chord range / D, tip_r_R, Z, rotation): two knife-edge tips of
#: a finite chord (a wide one, and one like HSP-5's or smaller), a zero-chord table cut at
#: 0.97 R (a knife edge of small chord); both hands. The point tip of a zero chord at R is
#: DTMB 4119's, above. Two static structures: two compilations.
RANDOM_KINDS = ((False, (0.05, 0.2), 1.0, 5, -1), (False, (0.002, 0.03), 1.0, 5, -1),
                (True, None, 0.97, 3, 1))


def _admissible_random_mesh(rng, zero_tip, tip_chord_D, tip_r_R, blades, rotation):
    """Seeded draws until :func:`check_mesh` accepts the mesh (what the CLI exports); NC = 20
    cosine-le (the default: its first station, 1.5e-5 c, makes the tip slivers) on a small
    radial, hub and wake grid."""
    opts = M.MeshOptions(chordwise_panels=20, radial_panels=6, hub_upstream_panels=4,
                         hub_downstream_panels=4, hub_circumferential_panels=4,
                         wake_panels=40, zero_tip_chord=zero_tip, tip_r_R=tip_r_R)
    for _ in range(20):
        prop = _random_table(rng, zero_tip=zero_tip, tip_chord_D=tip_chord_D, blades=blades,
                             rotation=rotation)
        mesh = build(prop, opts)
        try:
            M.check_mesh(mesh)
        except CaseError:
            continue
        return prop, mesh
    raise AssertionError("the random table generator gives too few admissible meshes")


def test_random_high_skew_tables_export_closed_manifolds(tmp_path):
    """Seeded admissible high-skew tables of each kind in ``RANDOM_KINDS`` (D 0.2-6 m): every
    STL passes the checker, and one of them has raw nodes closer than the readers' 1e-6 D (it
    failed the checker before the fix)."""
    rng = np.random.default_rng(27)
    sliver = False
    for k, kind in enumerate(RANDOM_KINDS):
        prop, mesh = _admissible_random_mesh(rng, *kind)
        diameter = float(prop.diameter_m)
        corners = np.asarray(M._jit_all_body_panels(mesh).corners).reshape(-1, 3)
        raw, _ = E._merge_points(corners, E.COINCIDENT_TOL_D * diameter)
        d, _ = cKDTree(raw).query(raw, k=2)
        sliver |= bool(d[:, 1].min() < 1e-6 * diameter)
        assert_watertight(E.write_stl(tmp_path / f"p{k}.stl", mesh), diameter)
    assert sliver


def test_short_edge_that_would_pinch_raises():
    """Contracting an edge whose end points share a third neighbour besides the edge's two
    apexes (link condition) would leave edges in four triangles: the exporter refuses with an
    ExportError. A triangular bipyramid with a short equator edge p-q has that neighbour (r)."""
    points = np.array([[0.0, 0.0, 0.0], [1e-7, 0.0, 0.0], [0.5, 1.0, 0.0],   # p, q, r
                       [0.2, 0.3, 1.0], [0.2, 0.3, -1.0]])                     # n, s
    p, q, r, n, s = range(5)
    tri = np.array([[n, p, q], [n, q, r], [n, r, p], [s, q, p], [s, r, q], [s, p, r]])
    assert E.edge_report(tri)["non_manifold_edges"] == 0
    with pytest.raises(E.ExportError, match="pinch"):
        E._collapse_short_edges(points, tri, 1e-6, lambda x: "here")
    # the same surface with a long edge is left alone
    points[1, 0] = 1.0
    np.testing.assert_array_equal(E._collapse_short_edges(points, tri, 1e-6, lambda x: "here"),
                                  tri)


def test_collapse_keeps_a_closed_manifold():
    """A short edge of an octahedron (no extra common neighbour) is contracted: 5 vertices, 6
    triangles, still closed and consistently oriented."""
    points = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                      dtype=float)
    points[2] = points[0] + [-1e-8, 1e-8, 0.0]        # +y next to +x: edge 0-2 short
    tri = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
                    [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    out = E._collapse_short_edges(points, tri, 1e-6, lambda x: "here")
    assert len(out) == 6 and len(np.unique(out)) == 5
    rep = E.edge_report(out)
    assert rep["boundary_edges"] == rep["non_manifold_edges"] == 0
    assert rep["repeated_directed_edges"] == 0
