"""The quasi-steady revolution with the free-surface image (all_blades.quasi_steady_revolution
``image=ImageOptions(...)``; diffprop.bem.image eq. 3, the blade-relabelling symmetry)."""

import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import diffprop  # noqa: F401  (float64)
from diffprop.bem import all_blades as ab
from diffprop.bem import image as im
from diffprop.bem import openwater as ow
from diffprop.geometry.mesh import MeshOptions
from diffprop.io.case import load_case
from diffprop.io.propeller import load_propeller

TINY = MeshOptions(chordwise_panels=6, radial_panels=6, wake_panels=12,
                   hub_upstream_panels=3, hub_downstream_panels=3,
                   hub_circumferential_panels=4)
LINEAR = ow.SolverSettings(kutta="linear", wake_pitch="undisturbed")
J = 0.833
SHIP_SPEED = 2.0


@pytest.fixture(scope="module")
def setup():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prop = load_propeller(load_case("dtmb4119"))          # 3 blades
    model = ow.prepare(prop, TINY)
    conditions = ow.OpenWaterConditions()
    wake_nodes, _ = ab.frozen_wake_nodes(model, J, conditions, LINEAR)
    abm = ab.prepare_all_blades(model, wake_nodes)
    axial = J * conditions.shaft_speed_rps * float(prop.diameter_m) / SHIP_SPEED
    # a 1P + 3P-free wake that varies around the disc: the blades see different inflows
    sampler = ab.harmonic_sampler(axial, 0.3, 1, 0.4)
    return abm, im.image_geometry(abm), conditions, sampler


def test_relabelled_key_rows_equal_the_direct_image_blocks(setup):
    """Module eq. (3): at every angle of a 6-angle revolution (invariant under 2 pi / 3), the
    full D', S', W' rebuilt from the key rows of the orbit's base angles equal
    ``image_blocks`` computed directly at that angle to 1e-10 of the largest entry (both
    far form; the identity is exact, so rounding alone separates them). Checks the sense of
    the relabelling: the wrong sense (b -> -b) fails it."""
    abm, geom, _, _ = setup
    z = abm.body.blades
    depth = 0.9 * float(abm.model.propeller.diameter_m)
    theta0 = np.asarray(ab.blade_angles(6, abm.model.mesh.rotation))
    orbits = im.relabelling(theta0, z)
    assert orbits.symmetric and orbits.members.shape == (2, 3)
    for c in range(orbits.members.shape[0]):
        rows = im.key_row_blocks(geom, orbits.bases[c], depth, -1.0)
        for g, k in enumerate(orbits.members[c]):
            direct = im.image_blocks(geom, theta0[k], depth, -1.0)
            rebuilt = im.relabelled_dense(
                im.KeyRowBlocks(rows.dipole, rows.source, rows.wake,
                                jnp.asarray(orbits.base[c, g])))
            for name in ("dipole", "source", "wake"):
                ref = getattr(direct, name)
                scale = float(jnp.max(jnp.abs(ref)))
                np.testing.assert_allclose(getattr(rebuilt, name), ref, rtol=0,
                                           atol=1e-10 * scale, err_msg=name)
            wrong = im.relabelled_dense(
                im.KeyRowBlocks(rows.dipole, rows.source, rows.wake,
                                jnp.asarray(orbits.base[c, g][(-np.arange(z)) % z])))
            assert float(jnp.max(jnp.abs(wrong.dipole - direct.dipole))) > 1e-6 * float(
                jnp.max(jnp.abs(direct.dipole)))
    # the matrix-free product equals the dense one
    x = jax.random.normal(jax.random.PRNGKey(1), (z, geom.points.shape[0] // z))
    rows_a = im.KeyRowBlocks(rows.dipole, rows.source, rows.wake,
                             jnp.asarray(orbits.base[1, 2]))
    dense = im.relabelled_dense(rows_a)
    np.testing.assert_allclose(im.relabelled_apply(rows.dipole, rows_a.base, x).reshape(-1),
                               dense.dipole @ x.reshape(-1), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("angles", [6, 4])
def test_image_revolution_by_relabelling_equals_the_direct_solve(setup, angles):
    """KT, KQ per blade and angle and the jumps of ``quasi_steady_revolution(image=...)``
    (key rows, eq. 3; 6 angles: orbits of 3; 4 angles, not invariant under 2 pi / 3: the
    key rows at theta - 2 pi b / Z per angle) equal ``image.image_revolution`` (the dense
    blocks of every angle, the same GMRES) to 1e-10. At h = 0.9 D on this mesh
    ``far_only`` does not hold (asserted), so the near-pair lists of both paths
    (``image_near_pairs`` per angle, ``key_row_pairs`` per base angle) are exercised."""
    abm, geom, conditions, sampler = setup
    n = conditions.shaft_speed_rps
    depth = 0.9 * float(abm.model.propeller.diameter_m)
    assert not im.far_only(geom, depth)
    ref = im.image_revolution(abm, sampler, n, SHIP_SPEED, angles, depth_m=depth,
                              image="negative", conditions=conditions, geometry=geom)
    res = ab.quasi_steady_revolution(abm, sampler, n, SHIP_SPEED, angles,
                                     conditions=conditions, image_geometry=geom,
                                     image=ab.ImageOptions(jnp.asarray(depth), "negative"))
    assert res.image == "negative" and bool(np.all(res.kutta_converged))
    assert float(jnp.max(res.image_solve_residual)) < 1e-10
    np.testing.assert_allclose(res.thrust_coefficient, ref.thrust_coefficient, rtol=0,
                               atol=1e-10)
    np.testing.assert_allclose(res.torque_coefficient, ref.torque_coefficient, rtol=0,
                               atol=1e-10)
    np.testing.assert_allclose(res.wake_jump, ref.wake_jump, rtol=0,
                               atol=1e-10 * float(jnp.max(jnp.abs(ref.wake_jump))))


def test_image_none_is_bit_identical_and_image_outputs_are_complete(setup):
    """kind "none" gives the image-free revolution bit for bit (every array equal); with the
    negative image every output of the image-free revolution is there, finite, with the
    same shapes: -Cp_min (A, Z, MC) on the local dynamic pressure, q_local, strip radii and
    wake angles; -Cp_min changes with the image (it can fail) and the pressure Kutta with
    the image raises a one-line error."""
    abm, geom, conditions, sampler = setup
    n = conditions.shaft_speed_rps
    depth = 0.9 * float(abm.model.propeller.diameter_m)
    plain = ab.quasi_steady_revolution(abm, sampler, n, SHIP_SPEED, 6, conditions=conditions)
    none = ab.quasi_steady_revolution(abm, sampler, n, SHIP_SPEED, 6, conditions=conditions,
                                      image=ab.ImageOptions(jnp.asarray(depth), "none"))
    leaves_p, tree_p = jax.tree.flatten(plain)
    leaves_n, tree_n = jax.tree.flatten(none)
    assert tree_p == tree_n
    for a, b in zip(leaves_p, leaves_n, strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    img = ab.quasi_steady_revolution(abm, sampler, n, SHIP_SPEED, 6, conditions=conditions,
                                     image=ab.ImageOptions(jnp.asarray(depth), "negative"),
                                     image_geometry=geom)
    for name in ("cp_min", "dynamic_pressure_Pa", "strip_radius_m", "strip_wake_theta_rad",
                 "thrust_coefficient", "torque_coefficient", "section_axial_m_s",
                 "key_blade_cp_min"):
        a, b = np.asarray(getattr(img, name)), np.asarray(getattr(plain, name))
        assert a.shape == b.shape and np.all(np.isfinite(a)), name
    assert np.all(np.asarray(img.cp_min) > 0.0)
    assert float(np.max(np.abs(np.asarray(img.cp_min) - np.asarray(plain.cp_min)))) > 1e-6
    np.testing.assert_array_equal(img.dynamic_pressure_Pa, plain.dynamic_pressure_Pa)
    assert float(img.shaft_depth_m) == depth
    with pytest.raises(ValueError, match="allowed: linear"):
        ab.quasi_steady_revolution(abm, sampler, n, SHIP_SPEED, 6, conditions=conditions,
                                   kutta="pressure",
                                   image=ab.ImageOptions(jnp.asarray(depth), "rigid"))
    with pytest.raises(ValueError, match="allowed"):
        ab.quasi_steady_revolution(abm, sampler, n, SHIP_SPEED, 6, conditions=conditions,
                                   image=ab.ImageOptions(jnp.asarray(0.1), "negative"))


@pytest.mark.slow
def test_mean_thrust_gradient_by_relabelling_matches_finite_differences(setup):
    """d KT_mean / d h through ``quasi_steady_revolution(image=...)`` (key rows of eq. 3
    depend on h; GMRES differentiated implicitly by custom_linear_solve with the transposed
    GMRES) against a central difference, step 1e-4 m (truncation ~ (1e-4 / h)^2 ~ 1e-6 of
    the derivative at h = 1.5 D): relative agreement 1e-5. Slow: compilation of the
    reverse pass."""
    abm, geom, conditions, sampler = setup
    n = conditions.shaft_speed_rps
    h0 = 1.5 * float(abm.model.propeller.diameter_m)
    theta0 = np.asarray(ab.blade_angles(6, abm.model.mesh.rotation))
    pairs = im.key_row_pairs(geom, h0, im.relabelling(theta0, abm.body.blades).bases)

    def kt(h):
        return ab.quasi_steady_revolution(
            abm, sampler, n, SHIP_SPEED, 6, conditions=conditions, friction=False,
            image=ab.ImageOptions(h, "negative"), image_geometry=geom,
            image_pairs=pairs).mean_thrust_coefficient

    ad = float(jax.grad(kt)(jnp.asarray(h0)))
    step = 1e-4
    fd = (float(kt(jnp.asarray(h0 + step))) - float(kt(jnp.asarray(h0 - step)))) / (2 * step)
    assert ad != 0.0
    np.testing.assert_allclose(ad, fd, rtol=1e-5)
