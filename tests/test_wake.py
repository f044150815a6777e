"""Helical wake: leaves the TE, has the input pitch, transition/ultimate wake, orientation."""

import math

import jax
import jax.numpy as jnp
import numpy as np

from diffprop.geometry import mesh as M
from diffprop.geometry.wake import helical_wake, wake_stations


def _te(rotation=1):
    r = np.linspace(0.05, 0.15, 6)
    th = 0.3 + 0.5 * (r - 0.05)
    return jnp.asarray(np.stack([0.01 + 0.1 * r, r * np.cos(th), rotation * r * np.sin(th)], -1))


def _angle(p):
    return np.unwrap(np.arctan2(p[..., 2], p[..., 1]), axis=0)


def test_wake_leaves_te_with_input_pitch():
    """Row 0 is the TE line bit for bit; in the near wake each strip is the helix
    x - x_TE = P_w (theta - theta_TE) / (2 pi) at constant radius."""
    te = _te()
    pitch = jnp.asarray(np.linspace(0.25, 0.35, 6))
    w = np.asarray(helical_wake(te, pitch, n_panels=40, length_m=1.0, first_panel_m=0.002,
                                transition_m=(0.5, 0.8), ultimate_pitch_m=0.6 * pitch,
                                contraction=0.1))
    np.testing.assert_array_equal(w[0], np.asarray(te))
    near = w[:, 0, 0] - w[0, 0, 0] <= 0.5
    dth = _angle(w) - _angle(w[:1])
    dx = w[..., 0] - w[:1, ..., 0]
    np.testing.assert_allclose(dx[near][1:], (np.asarray(pitch) * dth[near][1:] / (2 * math.pi)),
                               rtol=1e-12)
    r = np.hypot(w[..., 1], w[..., 2])
    np.testing.assert_allclose(r[near], np.broadcast_to(r[0], r[near].shape), rtol=1e-13)
    # ultimate wake: contracted radius, pitch 0.6 P_w
    far = w[:, 0, 0] - w[0, 0, 0] >= 0.8
    np.testing.assert_allclose(r[far], np.broadcast_to(0.9 * r[0], r[far].shape), rtol=1e-13)
    k = np.flatnonzero(far)
    p_far = 2 * math.pi * np.diff(w[k, :, 0], axis=0) / np.diff(_angle(w)[k], axis=0)
    np.testing.assert_allclose(p_far, np.broadcast_to(0.6 * np.asarray(pitch), p_far.shape),
                               rtol=1e-10)


def test_wake_turns_with_the_relative_flow():
    """Right-handed: theta increases downstream (relative flow toward +theta); left-handed:
    decreases, and it is the exact mirror."""
    pitch = jnp.full(6, 0.3)
    right = np.asarray(helical_wake(_te(1), pitch, rotation=1, n_panels=10, length_m=0.2))
    left = np.asarray(helical_wake(_te(-1), pitch, rotation=-1, n_panels=10, length_m=0.2))
    assert np.all(np.diff(_angle(right), axis=0) > 0)
    np.testing.assert_allclose(left, right * np.array([1.0, 1.0, -1.0]), atol=1e-15)


def test_stations_first_panel_and_growth():
    s = wake_stations(60, 0.001, 1.15)
    assert s[0] == 0.0 and abs(s[-1] - 1.0) < 1e-15
    steps = np.diff(s)
    np.testing.assert_allclose(steps[0], 0.001, rtol=1e-6)
    assert np.all(steps[1:] / steps[:-1] <= 1.15 + 1e-9) and np.all(steps > 0)


def _small_mesh(rotation):
    from diffprop.geometry.propeller import BladeTable, Propeller

    r = np.linspace(0.2, 1.0, 6)
    c = 0.3 + 0.1 * r
    table = BladeTable(r_R=jnp.asarray(r), c_D=jnp.asarray(c), P_D=jnp.full(6, 1.0),
                       skew_deg=jnp.asarray(10 * r), rake_D=jnp.zeros(6),
                       t_D=jnp.asarray(0.04 - 0.03 * r), f_c=jnp.full(6, 0.02))
    prop = Propeller(table=table, diameter_m=jnp.asarray(1.0), hub_radius_ratio=jnp.asarray(0.2),
                     blades=3, rotation=rotation)
    opts = M.MeshOptions(chordwise_panels=6, radial_panels=5, hub_upstream_panels=4,
                         hub_downstream_panels=4, hub_circumferential_panels=4, wake_panels=12,
                         zero_tip_chord=False)
    return prop, opts


def test_mesh_wake_normals_face_the_back():
    """First wake panels face the back side: n . (-cos(phi) e_x + rotation sin(phi) e_theta) > 0.9
    (the back of the blade faces upstream and +theta on a right-handed propeller), for both
    hands; the wake's first row is the blade's TE line."""
    for rotation in (1, -1):
        prop, opts = _small_mesh(rotation)
        mesh = jax.jit(M.build_mesh, static_argnums=1)(prop, opts)
        np.testing.assert_array_equal(np.asarray(mesh.wake_nodes[0]),
                                      np.asarray(mesh.blade_nodes[0]))
        wp = M.wake_panels(mesh)
        mc = opts.radial_panels
        n = np.asarray(wp.normals)[:mc]
        c = np.asarray(wp.centroids)[:mc]
        r = np.hypot(c[:, 1], c[:, 2])
        th = np.arctan2(c[:, 2], c[:, 1])
        e_th = np.stack([np.zeros_like(th), -np.sin(th), np.cos(th)], -1)
        phi = np.arctan2(1.0, 2 * np.pi * r)                # wake pitch = blade pitch = 1 m
        e_x = np.array([1.0, 0.0, 0.0])
        back = -np.cos(phi)[:, None] * e_x + rotation * np.sin(phi)[:, None] * e_th
        assert np.all(np.einsum("ik,ik->i", n, back) > 0.9)


def test_wake_gradient_wrt_pitch():
    """d(wake nodes . w)/d(pitch scale): AD = central differences (h = 1e-6, rel 1e-6)."""
    prop, opts = _small_mesh(1)
    w = jnp.asarray(np.random.default_rng(2).normal(size=(13, 6, 3)))

    @jax.jit
    def f(scale):
        mesh = M.build_mesh(prop, opts, wake_pitch_m=0.8 * scale * jnp.linspace(0.9, 1.1, 6))
        return jnp.sum(w * mesh.wake_nodes)

    ad = float(jax.grad(f)(1.0))
    fd = (float(f(1.0 + 1e-6)) - float(f(1.0 - 1e-6))) / 2e-6
    np.testing.assert_allclose(ad, fd, rtol=1e-6, atol=1e-10)
