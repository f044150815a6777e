"""Hub sector: conforming to the blade root, exact sector sides, caps, outward normals."""

import math

import jax
import numpy as np
import pytest

from diffprop.geometry import mesh as M
from diffprop.io.case import load_case
from diffprop.io.propeller import load_propeller

build = jax.jit(M.build_mesh, static_argnums=1)


@pytest.fixture(scope="module", params=["dtmb4119", "hsp5"])
def case_mesh(request):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prop = load_propeller(load_case(request.param))
    opts = M.MeshOptions(chordwise_panels=12, radial_panels=8, wake_panels=40,
                         zero_tip_chord=request.param == "dtmb4119")
    return prop, opts, build(prop, opts)


def test_hub_conforms_to_blade_root(case_mesh):
    """Blade-region hub rows start at the key blade's back root nodes and end at the next
    blade's face root nodes, bit for bit (no gaps, shared edges)."""
    prop, opts, mesh = case_mesh
    nc = opts.chordwise_panels
    i0, i1 = mesh.hub_blade_rows
    assert (i0, i1) == (opts.hub_upstream_panels, opts.hub_upstream_panels + nc)
    hub = np.asarray(mesh.hub_nodes)
    blade = np.asarray(mesh.blade_nodes)
    nxt = np.asarray(M.rotate_nodes(mesh.blade_nodes, 1, mesh.blades, mesh.rotation))
    tol = 1e-15 * float(prop.diameter_m)
    np.testing.assert_array_equal(hub[i0:i1 + 1, 0], blade[nc:, 0])            # back LE -> TE
    np.testing.assert_allclose(hub[i0:i1 + 1, -1], nxt[nc::-1, 0], atol=tol)  # face LE -> TE


def test_sector_sides_are_rotations(case_mesh):
    """Side j = NHT is side j = 0 rotated by one blade pitch (so Z sectors close)."""
    prop, opts, mesh = case_mesh
    hub = mesh.hub_nodes
    side = np.asarray(M.rotate_nodes(hub[:, 0], 1, mesh.blades, mesh.rotation))
    i0, i1 = mesh.hub_blade_rows
    rows = np.r_[0:i0, i1 + 1:hub.shape[0]]
    np.testing.assert_allclose(np.asarray(hub)[rows, -1], side[rows],
                               atol=1e-15 * float(prop.diameter_m))


def test_caps_lengths_and_radius(case_mesh):
    """Ends collapse to one point on the axis at x_LE - 0.6 D and x_TE + 1.0 D; no node lies
    outside r_hub; the cylinder part is at r_hub."""
    prop, opts, mesh = case_mesh
    hub = np.asarray(mesh.hub_nodes)
    d = float(prop.diameter_m)
    blade = np.asarray(mesh.blade_nodes)
    nc = opts.chordwise_panels
    np.testing.assert_allclose(hub[0], np.broadcast_to([blade[nc, 0, 0] - 0.6 * d, 0, 0],
                                                      hub[0].shape), atol=1e-15)
    np.testing.assert_allclose(hub[-1], np.broadcast_to([blade[0, 0, 0] + 1.0 * d, 0, 0],
                                                       hub[-1].shape), atol=1e-15)
    r = np.hypot(hub[..., 1], hub[..., 2])
    r_h = float(mesh.hub_radius_m)
    assert np.all(r <= r_h * (1 + 1e-13))
    i0, i1 = mesh.hub_blade_rows
    np.testing.assert_allclose(r[i0:i1 + 1], r_h, rtol=1e-13)


def test_hub_normals_point_away_from_axis(case_mesh):
    """Every hub panel's normal has a positive radial component (into the fluid), also in the
    bent rows at the root leading edge; areas > 0."""
    prop, opts, mesh = case_mesh
    p = M.hub_panels(mesh)
    c = np.asarray(p.centroids)
    n = np.asarray(p.normals)
    e_r = c[:, 1:] / np.linalg.norm(c[:, 1:], axis=1, keepdims=True)
    n_r = np.einsum("ik,ik->i", n[:, 1:], e_r)
    assert np.all(n_r > 0.0)
    assert np.all(np.asarray(p.areas) > 0.0)
    nose = n[: opts.hub_circumferential_panels]
    assert np.all(nose[:, 0] < 0.0)          # the nose cap faces upstream


def test_closure_left_handed_hsp5():
    """Left-handed HSP-5 (mirror): still closed and outward (volume > 0)."""
    import dataclasses
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prop = load_propeller(load_case("hsp5"))
    prop = dataclasses.replace(prop, rotation=-1)
    opts = M.MeshOptions(chordwise_panels=12, radial_panels=8, wake_panels=40,
                         zero_tip_chord=False)
    mesh = build(prop, opts)
    stats = M.mesh_stats(mesh)
    assert stats["closure"] < 1e-10 and stats["enclosed_volume_m3"] > 0.0
    M.check_mesh(mesh)
    assert math.isfinite(stats["body_area_m2"])


def test_hub_nodes_gradient_matches_central_differences():
    """The hub (incl. the LE row correction: arctan2, tan, max) is differentiable: d(hub . w)
    w.r.t. a pitch scale and a skew shift, AD (jacfwd) = central differences (h = 1e-6)."""
    import dataclasses

    import jax.numpy as jnp

    from diffprop.geometry.propeller import BladeTable, Propeller

    r = np.linspace(0.2, 1.0, 6)
    table = BladeTable(r_R=jnp.asarray(r), c_D=jnp.asarray(0.3 + 0.1 * r),
                       P_D=jnp.asarray(1.1 - 0.1 * r), skew_deg=jnp.asarray(5 + 10 * r),
                       rake_D=jnp.asarray(0.02 * r), t_D=jnp.asarray(0.05 - 0.04 * r),
                       f_c=jnp.asarray(0.02 + 0.005 * r))
    prop = Propeller(table=table, diameter_m=jnp.asarray(1.0), hub_radius_ratio=jnp.asarray(0.2),
                     blades=4, rotation=1)
    opts = M.MeshOptions(chordwise_panels=8, radial_panels=4, hub_upstream_panels=4,
                         hub_downstream_panels=4, hub_circumferential_panels=4, wake_panels=4,
                         zero_tip_chord=False)
    w = jnp.asarray(np.random.default_rng(3).normal(size=(4 + 8 + 4 + 1, 5, 3)))

    @jax.jit
    def f(e):
        t = dataclasses.replace(table, P_D=table.P_D * (1 + e[0]), skew_deg=table.skew_deg + e[1])
        return jnp.sum(w * M.build_mesh(dataclasses.replace(prop, table=t), opts).hub_nodes)

    ad = np.asarray(jax.jacfwd(f)(jnp.zeros(2)))
    fd = np.array([(float(f(1e-6 * e)) - float(f(-1e-6 * e))) / 2e-6 for e in np.eye(2)])
    np.testing.assert_allclose(ad, fd, rtol=1e-6, atol=1e-10)
