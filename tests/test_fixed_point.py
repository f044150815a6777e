"""Anderson acceleration of the wake-alignment fixed point (diffprop.bem.openwater)."""

import numpy as np

from diffprop.bem.openwater import AndersonMixing


def _iterate(mixer, g, x0, tol=1e-10, max_iterations=500):
    x = x0
    for k in range(1, max_iterations + 1):
        gx = g(x)
        if np.max(np.abs(gx - x)) < tol:
            return x, k
        x = mixer.step(x, gx)
    return x, max_iterations


def test_anderson_converges_to_the_fixed_point_much_faster_than_relaxation():
    """A linear contraction G(x) = A x + b (12 unknowns, eigenvalues 0.3 .. 0.97, positive
    fixed point): relaxed iteration (beta = 0.5) contracts by 1 - 0.5 (1 - 0.97) per step and
    needs hundreds of steps for 1e-10; Anderson with memory 5 reaches the same fixed point
    (1e-8) in under a fifth of them. memory = 0 is exactly the relaxed step."""
    rng = np.random.default_rng(3)
    q, _ = np.linalg.qr(rng.normal(size=(12, 12)))
    a = q @ np.diag(np.linspace(0.3, 0.97, 12)) @ q.T
    x_star = 1.0 + rng.uniform(size=12)
    b = x_star - a @ x_star
    g = lambda x: a @ x + b
    x0 = np.full(12, 1.5)
    x_relaxed, k_relaxed = _iterate(AndersonMixing(0.5, 0), g, x0, max_iterations=5000)
    x_anderson, k_anderson = _iterate(AndersonMixing(0.5, 5), g, x0)
    np.testing.assert_allclose(x_relaxed, x_star, atol=1e-8)
    np.testing.assert_allclose(x_anderson, x_star, atol=1e-8)
    assert k_anderson * 5 < k_relaxed, (k_anderson, k_relaxed)
    np.testing.assert_array_equal(AndersonMixing(0.5, 0).step(x0, g(x0)), x0 + 0.5 * (g(x0) - x0))


def test_anderson_falls_back_to_relaxation_when_a_pitch_would_turn_negative():
    """An extrapolated step with a non-positive component is replaced by the relaxed step:
    residuals 0.5 then 0.55 over a step of 0.25 put the secant root at 1.25 - 0.55 / 0.2 < 0."""
    mixer = AndersonMixing(0.5, 5)
    mixer.step(np.array([1.0, 1.0]), np.array([1.5, 1.0]))
    x, gx = np.array([1.25, 1.0]), np.array([1.8, 1.0])
    out = mixer.step(x, gx)
    assert np.all(out > 0)
    np.testing.assert_allclose(out, x + 0.5 * (gx - x))


def test_wake_pair_list_reuse_rule_keeps_every_needed_pair():
    """``wake_list_covers``: on DTMB 4119 (coarse mesh) a sheet whose pitch moved by 1e-4 keeps
    the list (and the list then lacks none of the pairs within far_factor diameters of the
    moved sheet, counted by a fresh search); a 5 % pitch change, or a different shape,
    rebuilds it."""
    import dataclasses
    import warnings

    import jax.numpy as jnp

    from diffprop.bem import influence, solver
    from diffprop.bem import openwater as ow
    from diffprop.geometry.mesh import MeshOptions
    from diffprop.io.case import load_case
    from diffprop.io.propeller import load_propeller

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prop = load_propeller(load_case("dtmb4119"))
    model = ow.prepare(prop, MeshOptions(chordwise_panels=8, radial_panels=6, wake_panels=20))
    pitch = ow.undisturbed_wake_pitch(model, jnp.asarray(0.8), 0.5)
    nodes = ow.wake_nodes_for(model, pitch)
    near = ow._wake_near(model, nodes)
    moved = ow.wake_nodes_for(model, pitch * (1 + 1e-4))
    assert ow.wake_list_covers(nodes, moved)
    body = ow.bem_body(model.mesh, moved)
    points = solver.body_panels(body).centroids
    # the solver's lists drop their pair count from the static structure: put it back
    counted = dataclasses.replace(near, count=int(np.sum(np.asarray(near.valid))))
    assert influence.uncovered_pairs(counted, points, solver._grouped_wake(body)) == 0
    assert not ow.wake_list_covers(nodes, ow.wake_nodes_for(model, pitch * 1.05))
    assert not ow.wake_list_covers(nodes, np.asarray(nodes)[:-1])
