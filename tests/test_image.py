"""Free-surface image (diffprop.bem.image; issue 28 item 4, paper eq. 2, ERRATA 14): its signs
against exact answers."""

import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _shapes import sphere_nodes

import diffprop  # noqa: F401  (float64)
from diffprop.bem import all_blades as ab
from diffprop.bem import image as im
from diffprop.bem import influence, solver
from diffprop.bem import openwater as ow
from diffprop.geometry.mesh import MeshOptions
from diffprop.io.case import load_case
from diffprop.io.propeller import load_propeller

# a warped quadrilateral near the plane, and plane points around it
PANEL = jnp.array([[[0.10, 0.62, -0.05], [0.35, 0.70, 0.02], [0.31, 0.66, 0.33],
                    [0.02, 0.55, 0.28]]])
UP = im.up_direction(0.7)
DEPTH = 1.3


def _plane_points():
    """Points on the plane x . e_up = h: a grid over +-2 in its two in-plane directions."""
    e1 = jnp.array([1.0, 0.0, 0.0])
    e2 = jnp.cross(UP, e1)
    s = jnp.linspace(-2.0, 2.0, 9)
    a, b = jnp.meshgrid(s, s, indexing="ij")
    return DEPTH * UP + a.reshape(-1, 1) * e1 + b.reshape(-1, 1) * e2


def _kernels(points, sign):
    """(S + eps S', D + eps D') of the panel and its image at points (exact forms)."""
    s, d = influence.source_doublet_exact(points[:, None, :], PANEL[None])
    si, di = influence.source_doublet_exact(points[:, None, :],
                                            im.image_corners(PANEL, UP, DEPTH)[None])
    return (s + sign * si)[:, 0], (d + sign * di)[:, 0]


def test_mirror_is_a_reflection_and_the_image_normal_is_mirrored():
    """M M x = x, M fixes the plane, and the image panel's normal (reversed corners) is the
    mirror image of the panel's normal (module docstring)."""
    pts = _plane_points()
    np.testing.assert_allclose(im.mirror_points(pts, UP, DEPTH), pts, atol=1e-14)
    x = PANEL[0]
    np.testing.assert_allclose(im.mirror_points(im.mirror_points(x, UP, DEPTH), UP, DEPTH), x,
                               atol=1e-14)
    n = influence.panel_geometry(PANEL).normal[0]
    n_img = influence.panel_geometry(im.image_corners(PANEL, UP, DEPTH)).normal[0]
    np.testing.assert_allclose(n_img, n - 2.0 * jnp.dot(n, UP) * UP, atol=1e-14)


def test_negative_image_gives_zero_potential_on_the_plane():
    """G = 1/R - 1/R' (eps = -1): a source panel and a doublet panel with their images give
    phi = 0 at plane points, to rounding (1e-12 relative to the free-space value); the rigid
    image doubles it there instead (a check that the test can fail)."""
    pts = _plane_points()
    s0, d0 = _kernels(pts, 0.0)
    s, d = _kernels(pts, -1.0)
    assert float(jnp.min(jnp.abs(s0))) > 1e-3 and float(jnp.max(jnp.abs(d0))) > 1e-3
    np.testing.assert_allclose(s, 0.0, atol=1e-12 * float(jnp.max(jnp.abs(s0))))
    np.testing.assert_allclose(d, 0.0, atol=1e-12 * float(jnp.max(jnp.abs(d0))))
    s_r, d_r = _kernels(pts, 1.0)
    np.testing.assert_allclose(s_r, 2.0 * s0, rtol=1e-12)


def test_rigid_image_gives_zero_normal_velocity_on_the_plane():
    """G = 1/R + 1/R' (eps = +1): the normal velocity e_up . grad phi of a source panel and of
    a doublet panel with their images vanishes at plane points, to rounding (1e-12 relative to
    the free-space normal velocity; gradients by AD of the exact kernels); the negative image
    doubles it instead."""
    pts = _plane_points()

    def normal_velocity(sign, which):
        f = lambda p: _kernels(p[None], sign)[which][0]
        return jax.vmap(lambda p: jnp.dot(jax.grad(f)(p), UP))(pts)

    for which in (0, 1):
        w0 = normal_velocity(0.0, which)
        scale = float(jnp.max(jnp.abs(w0)))
        assert scale > 1e-3
        np.testing.assert_allclose(normal_velocity(1.0, which), 0.0, atol=1e-12 * scale)
        np.testing.assert_allclose(normal_velocity(-1.0, which), 2.0 * w0, rtol=1e-10,
                                   atol=1e-12 * scale)


# ----------------------------------------------------------------------------------------
# A sphere moving parallel to the plane
# ----------------------------------------------------------------------------------------
SPHERE = (16, 32)


@pytest.fixture(scope="module")
def sphere():
    body = solver.BemBody((sphere_nodes(*SPHERE),), None, 1)
    panels = solver.body_panels(body)
    mats = solver.assemble_body(body, solver.near_lists(body))
    return body, panels, mats


def _added_mass(sphere, depth, image):
    """m = -rho / U int phi n_x dS (rho = 1, U = 1 along x, parallel to the plane; kinetic
    energy T = -rho/2 int phi d phi / dn dS, the plane term vanishes for either image) from
    the non-lifting solve with the image matrices added (module eq. 1)."""
    body, panels, mats = sphere
    sign = im.image_sign(image)
    matrices = mats
    if sign and np.isfinite(depth):
        s_i, d_i = im.image_influence(panels.centroids, panels.corners, im.up_direction(0.4),
                                      depth, sign, near="exact")
        matrices = solver.BodyMatrices(dipole=mats.dipole - d_i, source=mats.source + s_i)
    inflow = jnp.broadcast_to(jnp.array([-1.0, 0.0, 0.0]), panels.centroids.shape)
    sol = solver.solve_flow(body, matrices, solver.factorise(matrices.dipole), inflow,
                            density=1.0)
    return -float(jnp.sum(sol.potential * panels.normals[:, 0] * panels.areas))


def test_sphere_added_mass_parallel_to_the_plane(sphere):
    """Added mass of a sphere (a = 1) moving parallel to the plane at depth h, over the free
    sphere's on the same mesh: m / m_inf = 1 + eps (3/16)(a/h)^3 + (3/256)(a/h)^6 + O((a/h)^8)
    (``image.sphere_added_mass_ratio``; rigid wall eps = +1 raises it, phi = 0 lowers it).

    Tolerance: the correction's discretisation error, bounded by 5 times the free sphere's
    mesh error |m_inf / m_0 - 1| (measured here at h = infinity: 0.45 % on 16 x 32 panels)
    times the correction, plus the O((a/h)^8) remainder bounded by (a/h)^8 / 16. Measured:
    the correction comes out 1.5-1.9 % low on 16 x 32 and 0.6-1.0 % low on 24 x 48 (mesh
    error 0.19 %), about 4 times the mesh error on both, so it is the discretisation and it
    converges with it. A wrong image sign is an error of twice the correction and fails.
    """
    m0 = 2.0 / 3.0 * np.pi
    m_inf = _added_mass(sphere, np.inf, "none")
    mesh_error = abs(m_inf / m0 - 1.0)
    assert mesh_error < 0.02, mesh_error
    # the image doublets of a closed body: each row subtends 0 at an exterior point
    body, panels, _ = sphere
    _, d_img = im.image_influence(panels.centroids, panels.corners, im.up_direction(0.4), 2.0,
                                  1.0, near="exact")
    np.testing.assert_allclose(d_img.sum(axis=1), 0.0, atol=1e-12)
    for depth in (2.0, 4.0):
        for image in ("rigid", "negative"):
            sign = im.image_sign(image)
            ratio = _added_mass(sphere, depth, image) / m_inf
            exact = im.sphere_added_mass_ratio(1.0 / depth, sign)
            tol = 5.0 * mesh_error * abs(exact - 1.0) + depth ** -8 / 16.0
            assert abs(ratio - exact) <= tol, (depth, image, ratio, exact, tol)
            assert np.sign(ratio - 1.0) == sign


# ----------------------------------------------------------------------------------------
# All blades: DTMB 4119 (3 blades) on a small mesh, uniform inflow
# ----------------------------------------------------------------------------------------
SMALL = MeshOptions(chordwise_panels=8, radial_panels=8, wake_panels=16,
                    hub_upstream_panels=4, hub_downstream_panels=4,
                    hub_circumferential_panels=4)
LINEAR = ow.SolverSettings(kutta="linear", wake_pitch="undisturbed")
J = 0.833
SHIP_SPEED = 2.0          # m/s; uniform vx = V_A / V_S
ANGLES = 6


@pytest.fixture(scope="module")
def prop_setup():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prop = load_propeller(load_case("dtmb4119"))
    model = ow.prepare(prop, SMALL)
    conditions = ow.OpenWaterConditions()
    wake_nodes, _ = ab.frozen_wake_nodes(model, J, conditions, LINEAR)
    abm = ab.prepare_all_blades(model, wake_nodes)
    axial = J * conditions.shaft_speed_rps * float(prop.diameter_m) / SHIP_SPEED
    return abm, im.image_geometry(abm), conditions, ab.uniform_sampler(axial)


def test_gmres_with_the_image_matches_a_dense_solve(prop_setup):
    """Module eq. (2) at one blade angle and a small tip immersion ((h - R)/D = 0.3): the GMRES
    solve preconditioned by the circulant solve equals a dense LU solve of the assembled
    operator to 1e-8 (measured ~3e-15: the image is a small, smooth correction, so GMRES
    converges in a couple of iterations), for both images. The image blocks with their
    near-pair lists equal the all-pairs exact integrals to 1e-4 (source) and 5e-3 (doublet)
    of the largest entry: measured 2.4e-5 and 1.9e-3; the doublet's is larger because the
    exact form is the solid angle of the true warped contour and the far form that of the
    flat projected panel (the solver's own matrices blend the same way, docs/influence.md).
    The image doublet rows of the closed blades + hub sum to ~0 (a closed surface subtends
    0 outside it)."""
    abm, geom, _, _ = prop_setup
    depth = 0.8 * float(abm.model.propeller.diameter_m)
    z, n = abm.system.blocks.dipole.shape[:2]
    rhs = jax.random.normal(jax.random.PRNGKey(0), (z, n))
    pairs = im.image_near_pairs(geom, depth, np.array([0.3]))
    one = jax.tree.map(lambda x: x[0], pairs)
    for image in ("negative", "rigid"):
        sign = im.image_sign(image)
        img = im.image_blocks(geom, 0.3, depth, sign, one)
        x_dense = jnp.linalg.solve(im.dense_operator(abm.system, img),
                                   rhs.reshape(-1)).reshape(z, n)
        x, jump, rel = im.solve_with_image(abm.system, img, rhs)
        scale = float(jnp.max(jnp.abs(x_dense)))
        np.testing.assert_allclose(x, x_dense, rtol=0, atol=1e-8 * scale)
        assert float(rel) < 1e-10
        # and the image changes the solution (the test can fail)
        x0 = ab.solve_circulant(abm.system, rhs)[0]
        assert float(jnp.max(jnp.abs(x - x0))) > 1e-4 * scale
    up = im.up_direction(0.3)
    s_ex, d_ex = im.image_influence(geom.points, geom.body_corners, up, depth, 1.0,
                                    near="exact")
    img = im.image_blocks(geom, 0.3, depth, 1.0, one)
    np.testing.assert_allclose(img.source, s_ex, atol=1e-4 * float(jnp.max(jnp.abs(s_ex))))
    np.testing.assert_allclose(img.dipole, d_ex, atol=5e-3 * float(jnp.max(jnp.abs(d_ex))))
    assert float(jnp.max(jnp.abs(d_ex.sum(axis=1)))) < 1e-3 * float(jnp.max(jnp.abs(d_ex)))


def test_no_image_reproduces_the_all_blade_revolution(prop_setup):
    """image = "none" (eps = 0) through ``image_revolution`` equals
    ``all_blades.quasi_steady_revolution`` (same linear Kutta, same frozen sheet) to rounding
    (1e-12 on KT of order 0.05 per blade)."""
    abm, geom, conditions, sampler = prop_setup
    n = conditions.shaft_speed_rps
    ref = ab.quasi_steady_revolution(abm, sampler, n, SHIP_SPEED, angles=ANGLES,
                                     conditions=conditions)
    d = float(abm.model.propeller.diameter_m)
    res = im.image_revolution(abm, sampler, n, SHIP_SPEED, ANGLES, depth_m=3.0 * d,
                              image="none", conditions=conditions, geometry=geom)
    np.testing.assert_allclose(res.thrust_coefficient, ref.thrust_coefficient, rtol=0,
                               atol=1e-12)
    np.testing.assert_allclose(res.torque_coefficient, ref.torque_coefficient, rtol=0,
                               atol=1e-12)
    assert res.label == "quasi-steady" and bool(np.all(res.converged))
    with pytest.raises(ValueError, match="allowed"):
        im.image_revolution(abm, sampler, n, SHIP_SPEED, ANGLES, depth_m=0.4 * d,
                            conditions=conditions, geometry=geom)
    with pytest.raises(ValueError, match="allowed"):
        im.image_sign("mirror")


def test_thrust_change_decays_like_the_inverse_cube_of_depth(prop_setup):
    """Mean KT change by the image over h/D = 1.5 .. 6 (6 blade angles, uniform inflow).

    Expected power -3: seen from the propeller, its image at distance 2h is a cluster of
    singularities whose lowest terms are a source (the end of the image's semi-infinite
    trailing wake: a semi-infinite line of axial dipoles is a point source at its end) and
    dipoles (the blades' doublets and thickness). The source's uniform part, a cross flow
    ~ h^-2 at the disc, only changes the mean thrust at second order (h^-4; at first order
    it is a 1P fluctuation), so the mean change comes from the source's gradient and the
    dipoles, both ~ h^-3. Measured on this mesh: slope -3.01 (negative and rigid alike),
    Delta KT / KT = -1.24e-3 at h/D = 1.5 for phi = 0 (a faster, lower-loaded propeller near
    a phi = 0 surface loses thrust) and +1.25e-3 for the rigid wall. Tolerance on the slope
    +-0.2 (the next term is O(h^-4): a 1.5^-1 share at most at the shallow end, measured
    curvature far smaller); the two images give opposite changes of equal size within 5 % at
    the shallowest depth (the change is linear in eps to leading order)."""
    abm, geom, conditions, sampler = prop_setup
    n = conditions.shaft_speed_rps
    d = float(abm.model.propeller.diameter_m)
    ref = ab.quasi_steady_revolution(abm, sampler, n, SHIP_SPEED, angles=ANGLES,
                                     conditions=conditions)
    kt0 = float(ref.mean_thrust_coefficient)
    theta0 = np.asarray(ab.blade_angles(ANGLES, abm.model.mesh.rotation))
    depths = np.array([1.5, 3.0, 6.0]) * d
    pairs = [im.image_near_pairs(geom, h, theta0) for h in depths]
    lengths = im.pair_lengths(*pairs)
    pairs = [im.image_near_pairs(geom, h, theta0, lengths) for h in depths]

    def change(h, p, image):
        res = im.image_revolution(abm, sampler, n, SHIP_SPEED, ANGLES, depth_m=h, image=image,
                                  conditions=conditions, geometry=geom, pairs=p)
        assert bool(np.all(res.converged))
        return float(res.mean_thrust_coefficient) / kt0 - 1.0

    neg = np.array([change(h, p, "negative") for h, p in zip(depths, pairs, strict=True)])
    assert np.all(neg < 0.0), neg
    slope = np.polyfit(np.log(depths), np.log(-neg), 1)[0]
    assert abs(slope + 3.0) <= 0.2, (slope, neg)
    rigid = change(depths[0], pairs[0], "rigid")
    assert rigid > 0.0 and abs(rigid / -neg[0] - 1.0) < 0.05, (rigid, neg[0])


@pytest.mark.slow
def test_mean_thrust_gradient_with_the_image_matches_finite_differences(prop_setup):
    """d KT_mean / d h through the image revolution (the image blocks depend on h; the solve
    is differentiated implicitly by custom_linear_solve with the transposed GMRES) against a
    central difference (step 1e-4 m; truncation ~ (1e-4/h)^2 KT'''/KT' ~ 1e-7 relative):
    relative agreement 1e-5 (scratch measurement: AD 9.270630775e-4, FD 9.270632285e-4 at
    h = 1.5 D, 4 angles, 2e-7). Slow: about 2 min of compilation."""
    abm, geom, conditions, sampler = prop_setup
    n = conditions.shaft_speed_rps
    d = float(abm.model.propeller.diameter_m)
    theta0 = np.asarray(ab.blade_angles(4, abm.model.mesh.rotation))
    h0 = 1.5 * d
    pairs = im.image_near_pairs(geom, h0, theta0)

    def kt(h):
        return im.image_revolution(abm, sampler, n, SHIP_SPEED, 4, depth_m=h,
                                   image="negative", conditions=conditions, geometry=geom,
                                   pairs=pairs, friction=False).mean_thrust_coefficient

    ad = float(jax.grad(kt)(h0))
    step = 1e-4
    fd = (float(kt(h0 + step)) - float(kt(h0 - step))) / (2.0 * step)
    assert ad > 0.0                       # deeper: less of the phi = 0 surface's thrust loss
    np.testing.assert_allclose(ad, fd, rtol=1e-5)
