"""Key blade grid, sign conventions, closure of the whole body, folds and gradients.

Tolerances: closure and mirror tests are round-off tests (float64, 1e-10 relative is the issue's
criterion; we see ~1e-16). Gradient tests compare jax.grad (forward-mode jacfwd here) with
central differences of step 1e-6 in a scalar direction; the truncation error is ~h^2 times the
third derivative (~1e-12 relative), round-off ~1e-16/h = 1e-10 relative, so the issue's mixed
tolerance (1e-6 relative or 1e-10 absolute) has a wide margin.
"""

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from diffprop.errors import CaseError
from diffprop.geometry import mesh as M
from diffprop.geometry.propeller import BladeTable, Propeller
from diffprop.io.case import load_case
from diffprop.io.propeller import load_propeller

# cosine radial spacing (the default before 2026-12-13): the central-difference checks below
# need h = 1e-6, and the half-cosine default's narrower zero-chord tip strip puts round-off of
# ~3e-7 into the FD derivative of the normal sum there (AD is not affected; checked)
SMALL = M.MeshOptions(chordwise_panels=8, radial_panels=6, hub_upstream_panels=4,
                      hub_downstream_panels=4, hub_circumferential_panels=4, wake_panels=8,
                      zero_tip_chord=True, radial_spacing="cosine")


def synthetic(skew_tip_deg=30.0, rake_tip_D=0.05, camber=0.02, rotation=1, zero_tip=True,
              blades=4):
    r = np.linspace(0.2, 1.0, 9)
    s = (r - 0.2) / 0.8          # skew with a non-zero root slope: pchip's end rule has a kink
    c = 0.25 + 0.2 * np.sin(np.pi * (r - 0.2) / 0.8 * 0.75)
    if zero_tip:
        c[-1] = 0.0
    table = BladeTable(
        r_R=jnp.asarray(r), c_D=jnp.asarray(c), P_D=jnp.asarray(1.0 - 0.1 * (r - 0.2)),
        skew_deg=jnp.asarray(skew_tip_deg * s * (0.3 + 0.7 * s)),
        rake_D=jnp.asarray(rake_tip_D * (r - 0.2) / 0.8),
        t_D=jnp.asarray(np.where(c > 0, 0.04 - 0.035 * r, 0.0)),
        f_c=jnp.asarray(camber * (1.0 + 0.3 * s)))
    return Propeller(table=table, diameter_m=jnp.asarray(0.5), hub_radius_ratio=jnp.asarray(0.2),
                     blades=blades, rotation=rotation)


build = jax.jit(M.build_mesh, static_argnums=1)


@pytest.fixture(scope="module")
def cases():
    out = {}
    for name in ("dtmb4119", "hsp5"):
        prop = load_propeller(load_case(name))
        out[name] = (prop, build(prop, M.MeshOptions(zero_tip_chord=name == "dtmb4119")))
    return out


def _theta(p):
    return np.arctan2(p[..., 2], p[..., 1])


@pytest.mark.parametrize("name", ["dtmb4119", "hsp5"])
def test_closed_body_and_positive_areas(cases, name):
    """Blades + hub sectors close: |sum n dS| / sum dS < 1e-10; all areas > 0; volume > 0."""
    prop, mesh = cases[name]
    stats = M.mesh_stats(mesh)
    assert stats["closure"] < 1e-10
    assert stats["min_panel_area_m2"] > 0.0
    assert stats["enclosed_volume_m3"] > 0.0
    wake = M.all_wake_panels(mesh)
    assert float(np.min(np.asarray(wake.areas))) > 0.0
    M.check_mesh(mesh, f"{name}.toml")


def test_contract_shapes_and_edges(cases):
    """Grid shapes; i = 0 and i = 2NC are one TE node; root row on the hub cylinder; zero tip
    chord collapses the last row to one point; knife-edge tip on HSP-5 (finite tip chord)."""
    prop, mesh = cases["dtmb4119"]
    nc, mc = 20, 24
    b = np.asarray(mesh.blade_nodes)
    assert b.shape == (2 * nc + 1, mc + 1, 3)
    assert mesh.hub_nodes.shape == (10 + nc + 12 + 1, 9, 3)
    assert mesh.wake_nodes.shape == (81, mc + 1, 3)
    np.testing.assert_array_equal(b[0], b[-1])
    r_root = np.hypot(b[:, 0, 1], b[:, 0, 2])
    np.testing.assert_allclose(r_root, float(mesh.hub_radius_m), rtol=1e-14)
    np.testing.assert_allclose(b[:, -1], np.broadcast_to(b[0, -1], b[:, -1].shape), atol=1e-15)
    # every row on its cylinder
    r = np.hypot(b[..., 1], b[..., 2])
    np.testing.assert_allclose(r, np.broadcast_to(np.asarray(mesh.node_r_m), r.shape), rtol=1e-13)
    _, hsp = cases["hsp5"]
    h = np.asarray(hsp.blade_nodes)
    np.testing.assert_allclose(h[:, -1], h[::-1, -1], atol=1e-15)   # face row = back row
    chord_tip = np.linalg.norm(h[nc, -1] - h[0, -1])
    assert chord_tip > 0.01                                           # knife edge, not a point


def test_nose_tail_line_on_the_pitch_helix():
    """LE and TE lie on the helix of the local pitch: dx / dtheta = P / (2 pi)."""
    prop = synthetic(skew_tip_deg=25.0, camber=0.03)
    mesh = build(prop, SMALL)
    b = np.asarray(mesh.blade_nodes)
    nc = SMALL.chordwise_panels
    from diffprop.geometry import radial
    r_R = np.asarray(mesh.node_r_m) / 0.25
    tab = radial.interpolate_table(prop.table, r_R, hub_radius_ratio=0.2, zero_tip_chord=True)
    for j in range(SMALL.radial_panels):
        le, te = b[nc, j], b[0, j]
        ratio = (te[0] - le[0]) / (_theta(te) - _theta(le))
        np.testing.assert_allclose(ratio, float(tab.P_D[j]) * 0.5 / (2 * math.pi), rtol=1e-12)


def test_positive_skew_moves_tip_against_rotation():
    """Projected view: the tip mid-chord is at theta_s > 0 (against the rotation) for a
    right-handed propeller, at theta < 0 for left-handed; skew 0 keeps it on the generator line."""
    for rotation in (1, -1):
        b = np.asarray(build(synthetic(skew_tip_deg=30.0, rotation=rotation), SMALL).blade_nodes)
        np.testing.assert_allclose(_theta(b[0, -1]), rotation * math.radians(30.0), rtol=1e-12)
        nc = SMALL.chordwise_panels
        mid = 0.5 * (_theta(b[nc, -2]) + _theta(b[0, -2]))
        assert rotation * mid > 0.15
    b0 = np.asarray(build(synthetic(skew_tip_deg=0.0), SMALL).blade_nodes)
    assert abs(_theta(b0[0, -1])) < 1e-14


def test_face_faces_downstream_and_leading_edge_leads():
    """Face panels (i < NC) have n_x > 0 (face toward +x), back panels n_x < 0; the LE is at
    smaller theta than the TE for a right-handed propeller (it leads in the rotation)."""
    mesh = build(synthetic(), SMALL)
    nc, mc = SMALL.chordwise_panels, SMALL.radial_panels
    n = np.asarray(M.blade_panels(mesh).normals).reshape(2 * nc, mc, 3)
    # panels between 10 % and 90 % of the chord (not the round LE, not the closing TE wedge)
    x_c = np.asarray(mesh.chordwise_x_c)
    mid = 0.5 * (x_c[1:] + x_c[:-1])                      # LE -> TE, per chordwise panel
    inner = (mid > 0.1) & (mid < 0.9)
    face = n[:nc][::-1][inner]                            # face panels ordered LE -> TE
    back = n[nc:][inner]
    assert inner.sum() >= 3
    assert np.all(face[:, :-1, 0] > 0.2) and np.all(back[:, :-1, 0] < -0.2)
    b = np.asarray(mesh.blade_nodes)
    assert np.all(_theta(b[nc, :-1]) < _theta(b[0, :-1]))


def test_left_handed_is_exact_mirror():
    """rotation = -1 gives exactly the mirror z -> -z of every node, mirrored normals, same areas,
    and the same positive enclosed volume (normals still out of the body)."""
    right = build(synthetic(rotation=1), SMALL)
    left = build(synthetic(rotation=-1), SMALL)
    mirror = np.array([1.0, 1.0, -1.0])
    for a, b in ((right.blade_nodes, left.blade_nodes), (right.hub_nodes, left.hub_nodes),
                 (right.wake_nodes, left.wake_nodes)):
        np.testing.assert_array_equal(np.asarray(a) * mirror, np.asarray(b))
    pr, pl = M.all_body_panels(right), M.all_body_panels(left)
    np.testing.assert_allclose(np.asarray(pr.areas), np.asarray(pl.areas), rtol=1e-13)
    sr, sl = M.mesh_stats(right), M.mesh_stats(left)
    np.testing.assert_allclose(sr["enclosed_volume_m3"], sl["enclosed_volume_m3"], rtol=1e-12)
    assert sl["closure"] < 1e-10 and sl["enclosed_volume_m3"] > 0.0
    # the key blade's normals are mirrors of each other
    np.testing.assert_allclose(np.asarray(M.blade_panels(right).normals) * mirror,
                               np.asarray(M.blade_panels(left).normals), atol=1e-13)
    M.check_mesh(left)


def test_tip_r_R_option_closes_by_knife_edge():
    """tip_r_R = 0.995: last row at 0.995 R, face row = back row there, still closed."""
    opts = SMALL.replace(tip_r_R=0.995)
    mesh = build(synthetic(), opts)
    b = np.asarray(mesh.blade_nodes)
    np.testing.assert_allclose(np.hypot(b[:, -1, 1], b[:, -1, 2]), 0.995 * 0.25, rtol=1e-13)
    np.testing.assert_allclose(b[:, -1], b[::-1, -1], atol=1e-15)
    assert M.mesh_stats(mesh)["closure"] < 1e-10
    M.check_mesh(mesh)


def test_folded_table_gives_one_line_case_error():
    """A skew that zig-zags by 60 deg between neighbouring stations folds the blade like an
    accordion: check_mesh raises one CaseError line naming the file and the radii."""
    prop = synthetic(skew_tip_deg=0.0)
    skew = np.zeros(9)
    skew[4], skew[5], skew[6] = 60.0, -60.0, 60.0
    prop = dataclasses.replace(prop, table=dataclasses.replace(prop.table,
                                                               skew_deg=jnp.asarray(skew)))
    mesh = build(prop, M.MeshOptions(chordwise_panels=8, radial_panels=24, zero_tip_chord=True))
    with pytest.raises(CaseError) as err:
        M.check_mesh(mesh, "bad.toml")
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith("bad.toml: ") and "r/R" in msg


def _perturbed(prop, eps, uniform=False):
    """Propeller with pitch, skew, rake and camber perturbed by the 4 amplitudes ``eps``.

    ``uniform=True`` shifts skew, rake and camber by a constant: at a flat (zero) distribution
    pchip's slopes are not differentiable along non-flat directions (the harmonic-mean slope is
    homogeneous of degree one in the secants), so the zero-input test perturbs along flat ones.
    """
    t = prop.table
    shape = jnp.ones_like(t.r_R) if uniform else t.r_R
    table = dataclasses.replace(
        t, P_D=t.P_D * (1.0 + eps[0]),
        skew_deg=t.skew_deg + eps[1] * 20.0 * shape ** 2,
        rake_D=t.rake_D + eps[2] * 0.05 * shape,
        f_c=t.f_c + eps[3] * 0.02 * (shape if uniform else 1.0 + t.r_R))
    return dataclasses.replace(prop, table=table)


def _functionals(prop, opts):
    mesh = M.build_mesh(prop, opts)
    bp = M.blade_panels(mesh)
    nc, mc = opts.chordwise_panels, opts.radial_panels
    w = jnp.asarray(np.random.default_rng(0).normal(size=bp.centroids.shape))
    face = (jnp.arange(2 * nc * mc) < nc * mc).astype(float)
    projected = jnp.sum(face * bp.areas * bp.normals[:, 0])
    return jnp.stack([jnp.sum(w * bp.centroids), jnp.sum(w * bp.normals), projected,
                      jnp.sum(w[:, 0] * bp.areas)])


@pytest.mark.parametrize("zero_inputs", [False, True])
def test_gradients_match_central_differences(zero_inputs):
    """Jacobian of centroid, normal and projected-area functionals w.r.t. perturbations of
    pitch, skew, rake and camber: forward-mode AD vs central differences (h = 1e-6), at a
    random admissible point (seeded) and at zero skew, rake and camber (no NaN there; the
    reverse-mode gradient the optimiser uses is finite too)."""
    base = synthetic(skew_tip_deg=0.0 if zero_inputs else 30.0,
                     rake_tip_D=0.0 if zero_inputs else 0.05,
                     camber=0.0 if zero_inputs else 0.02)
    opts = SMALL.replace(zero_tip_chord=True)
    eps0 = np.zeros(4) if zero_inputs else np.random.default_rng(1).uniform(-0.2, 0.2, 4)
    if zero_inputs:
        eps0[0] = 0.1
    f = jax.jit(lambda e: _functionals(_perturbed(base, e, uniform=zero_inputs), opts))
    ad = np.asarray(jax.jacfwd(f)(jnp.asarray(eps0)))            # (4 functionals, 4 inputs)
    h = 1e-6
    fd = np.stack([(np.asarray(f(eps0 + h * e)) - np.asarray(f(eps0 - h * e))) / (2 * h)
                   for e in np.eye(4)], axis=1)
    assert np.all(np.isfinite(ad))
    # absolute floor: the 1e-10 plus the central-difference round-off of each functional,
    # ~ 10 eps |f| / h (the normal sum is O(10): 2e-9); where a derivative is exactly 0 (a
    # uniform rake shift only translates the blade) FD returns that noise
    f0 = np.abs(np.asarray(f(jnp.asarray(eps0))))[:, None]
    tol = 1e-10 + 10 * 2.2e-16 * f0 / h + 1e-6 * np.abs(fd)
    assert np.all(np.abs(ad - fd) <= tol), (ad, fd)
    if zero_inputs:
        g = jax.grad(lambda e: f(e)[2])(jnp.zeros(4))
        assert np.all(np.isfinite(np.asarray(g)))


@pytest.mark.parametrize("name", ["dtmb4119", "hsp5"])
def test_mesh_volume_and_projected_area_match_derived(cases, name):
    """The panelled blade's volume (divergence theorem, F = (0, y, z)/2, closed over the root
    section on the hub cylinder) and its face area projected on the shaft plane agree with
    derived.py's quadrature (blade_volume_m3, projected_area_ratio) within 1.5 %: the panel
    surface is a second-order approximation (measured: 0.5-1.0 % at 20 x 16, 0.07-0.2 % at
    40 x 32), so 1.5 % catches any placement error (a wrong pitch angle or a thickness laid on
    the wrong side changes these by far more)."""
    from diffprop.geometry.derived import derived_quantities

    prop, mesh = cases[name]
    d = derived_quantities(prop)
    bp = jax.jit(M.blade_panels)(mesh)
    c, n, a = (np.asarray(v) for v in (bp.centroids, bp.normals, bp.areas))
    flux = np.sum((c[:, 1] * n[:, 1] + c[:, 2] * n[:, 2]) / 2.0 * a)
    root = np.asarray(mesh.blade_nodes)[:, 0]
    r_h = float(mesh.hub_radius_m)
    w, x = r_h * np.arctan2(root[:, 2], root[:, 1]), root[:, 0]
    root_area = 0.5 * abs(np.dot(w, np.roll(x, -1)) - np.dot(x, np.roll(w, -1)))
    volume = flux - 0.5 * r_h * root_area
    np.testing.assert_allclose(volume, d["blade_volume_m3"], rtol=0.015)
    half = a.size // 2
    projected = np.sum(a[:half] * n[:half, 0])
    radius = 0.5 * float(prop.diameter_m)
    np.testing.assert_allclose(projected, d["projected_area_ratio"] * math.pi * radius ** 2
                               / prop.blades, rtol=0.015)


def test_tip_closure_strip_count_is_static_and_bounded():
    """The number of pressure-Kutta tip-closure strips follows the radial stations only
    (static under jit): strips whose centre is in the outer ``tip_closure_span`` of the span,
    at least one closed and one open; a span outside [0, 1) is rejected."""


    count = M.tip_closure_strips
    assert count(M.MeshOptions(radial_panels=24)) == 2          # half-cosine default
    assert count(M.MeshOptions(radial_panels=48)) == 5
    assert count(M.MeshOptions(radial_panels=24, radial_spacing="uniform")) == 1
    assert count(M.MeshOptions(radial_panels=2, tip_closure_span=0.9)) == 1
    assert count(M.MeshOptions(radial_panels=24, tip_closure_span=0.0)) == 1
    with pytest.raises(ValueError, match="tip_closure_span"):
        count(M.MeshOptions(tip_closure_span=1.5))
