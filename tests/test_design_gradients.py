"""Design gradients through the whole BEM: reverse-mode AD against central differences.

Step choice: the direction is a unit random vector in the scaled space u (x = lo + (hi - lo) u,
so every family moves in proportion to its bound width) and the step is h = 1e-3 in u. The
evaluation carries noise of ~1e-10 in eta from the iterative solves (pressure Kutta and wake
alignment converged to 1e-12 in their own units), so the difference quotient's noise is
~1e-10 / (2 h |d eta|) ~ 1e-6 relative, and its truncation error (h^2 times the third
derivative over 6) is of the same order; measured per variable: AD vs FD within 3e-6 at
h = 1e-3, while h = 1e-5 gives up to 2e-4 from the noise alone (docs/performance.md).
The checks use a coarse mesh (10 x 8 per blade) to stay inside the CI budget; a per-variable
check on the default mesh is ``benchmarks/gradients.py``.
"""

import dataclasses
import math
import re
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import diffprop  # noqa: F401
from diffprop.bem import influence
from diffprop.bem import openwater as ow
from diffprop.design import bounds, make_design_space
from diffprop.design.evaluate import open_water_function, pitch_jacobian, pitch_update
from diffprop.design.parameterisation import to_propeller
from diffprop.geometry.mesh import MeshOptions
from diffprop.io.case import load_case
from diffprop.io.propeller import load_propeller

MESH = MeshOptions(chordwise_panels=10, radial_panels=8, wake_panels=16,
                   hub_upstream_panels=4, hub_downstream_panels=4, hub_circumferential_panels=4)


#: pair-list lengths shared by every evaluation here (57 344 body and 73 728-77 824 wake pairs
#: at the designs below), so the tests share compiled programs instead of compiling their own
PAIR_LIST_LENGTHS = (61440, 81920)


def _space(flat=False):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prop = load_propeller(load_case("dtmb4119"))
    if flat:     # uncambered sections at a constant pitch: flat f/c and P/D columns
        prop = dataclasses.replace(prop, table=dataclasses.replace(
            prop.table, f_c=jnp.zeros_like(prop.table.f_c),
            P_D=jnp.full_like(prop.table.P_D, 1.08)))
    return make_design_space(prop, ("pitch", "skew", "chord", "camber"), control_points=3)


def _directional_check(settings, j, seed, rtol, base=False, flat=False):
    space = _space(flat)
    lo, hi = bounds(space)
    rng = np.random.default_rng(seed)
    x = jnp.asarray(lo + (hi - lo) * rng.uniform(0.3, 0.7, lo.size))   # random admissible
    if base:
        x = jnp.zeros_like(x)               # the base design: DTMB 4119's zero skew and rake
    f = open_water_function(space, j, mesh_options=MESH, settings=settings, x_ref=x,
                            conditions=ow.OpenWaterConditions(reynolds_07R=1e6),
                            pair_list_lengths=PAIR_LIST_LENGTHS)
    u = rng.normal(size=lo.size)
    v = jnp.asarray(u / np.linalg.norm(u) * (hi - lo))

    def eta(x):
        return f(x)["eta"]

    grad = jax.grad(eta)(x)
    assert np.all(np.isfinite(np.asarray(grad)))
    h = 1e-3
    fd = (eta(x + h * v) - eta(x - h * v)) / (2 * h)
    ad = jnp.dot(grad, v)
    assert abs(float(ad) / float(fd) - 1.0) < rtol, (float(ad), float(fd))
    return f, x, grad


def test_gradient_pressure_kutta_random_design():
    """Pressure Kutta (Newton, implicit function theorem), undisturbed wake pitch, off-design
    J = 0.7 at a random admissible design: d eta along a random direction, AD vs central FD,
    within 1e-5 relative (measured ~1e-7)."""
    _directional_check(ow.SolverSettings(kutta="pressure", wake_pitch="undisturbed"), 0.7,
                       seed=7, rtol=1e-5)


def test_gradient_trailing_edge_pressure_kutta_random_design():
    """Pressure Kutta at the trailing edge itself ("pressure-te": each side's pressure
    extrapolated from its last two panels, with weights that move with the geometry), J = 0.6,
    another random design: AD vs central FD along a random direction within 1e-5 (the same
    noise and truncation budget as the centroid form above)."""
    _directional_check(ow.SolverSettings(kutta="pressure-te", wake_pitch="undisturbed"), 0.6,
                       seed=11, rtol=1e-5)


def test_gradient_at_the_base_design():
    """The unmodified DTMB 4119 (x = 0: zero skew and rake columns, which the radial spline
    interpolates linearly in the data) at the design J = 0.833: AD vs central FD along a random
    direction within 1e-5 (under pchip the skew part was off by ~5e-2 here)."""
    _directional_check(ow.SolverSettings(kutta="pressure", wake_pitch="undisturbed"), 0.833,
                       seed=5, rtol=1e-5, base=True)


def test_gradient_at_zero_camber_and_constant_pitch_near_bollard():
    """Uncambered sections at a constant P/D = 1.08 (DTMB 4119's table otherwise: zero skew
    and rake, zero tip chord) at J = 0.05, near bollard: d eta along a random direction, AD
    vs central FD within 1e-5. The camber and pitch columns are flat here. Under pchip their
    slopes froze at 0 and AD was 1.4 % off FD here (0.9 % with only the camber flat; 1-3 %
    per camber variable in KT at J = 0.7); the not-a-knot spline now used for camber and
    pitch is linear in the data (docs/performance.md)."""
    _directional_check(ow.SolverSettings(kutta="pressure", wake_pitch="undisturbed"), 0.05,
                       seed=2, rtol=1e-5, base=True, flat=True)


def test_pitch_jacobian_by_colouring_equals_the_dense_jacobian():
    """The wake-alignment adjoint's Jacobian dG/dp from six coloured JVPs of the wake matrix
    (``pitch_jacobian``: column l of W depends only on the pitches of node rows l, l + 1)
    against ``jax.jacfwd`` of the whole map G, at a random design's converged reference pitch
    on the coarse mesh. Both are exact derivatives of the same function, so they agree to
    rounding: bound 1e-10 of the largest entry (measured 2.5e-12). A colouring that mixed two
    parameters' columns would be off by O(1)."""
    space = _space()
    lo, hi = bounds(space)
    x = jnp.asarray(lo + (hi - lo) * np.random.default_rng(3).uniform(0.3, 0.7, lo.size))
    settings = ow.SolverSettings(kutta="pressure", wake_pitch="aligned")
    conditions = ow.OpenWaterConditions(reynolds_07R=1e6)
    f = open_water_function(space, 0.833, mesh_options=MESH, settings=settings, x_ref=x,
                            conditions=conditions, pair_list_lengths=PAIR_LIST_LENGTHS)
    model = ow.build_model(to_propeller(space, x), f.options, f.near_body)
    p = f.wake_pitch_ref
    coloured = jax.jit(lambda m, nw, p: pitch_jacobian(m, nw, f.advance_ratio, conditions,
                                                      settings, p))(model, f.near_wake, p)
    with influence.forward_mode_kernels():
        dense = jax.jit(jax.jacfwd(lambda p: pitch_update(
            model, f.near_wake, f.advance_ratio, conditions, settings, p).ravel()))(p)
    dense = np.asarray(dense).reshape(p.size, p.size)
    assert np.abs(dense).max() > 1e-3          # a real coupling, not an empty Jacobian
    np.testing.assert_allclose(np.asarray(coloured), dense, rtol=0,
                               atol=1e-10 * np.abs(dense).max())


@pytest.mark.slow
def test_gradient_aligned_wake_and_forward_mode():
    """Wake-aligned fixed point at the design J = 0.833: reverse mode (the adjoint custom VJP
    of ``_adjoint_fixed_point``) against FD within 1e-5 (measured 6.2e-6), and forward mode
    (jvp, ``custom_root``'s implicit JVP) equals reverse mode (grad . v) to 1e-9 (measured
    1.2e-12): the two implicit rules agree."""
    f, x, grad = _directional_check(ow.SolverSettings(kutta="pressure", wake_pitch="aligned"),
                                    0.833, seed=11, rtol=1e-5)
    v = jnp.ones_like(x) / np.sqrt(x.size)
    _, tangent = jax.jvp(lambda x: f(x, forward_mode=True)["eta"], (x,), (v,))
    np.testing.assert_allclose(float(tangent), float(jnp.dot(grad, v)), rtol=1e-9)


_CONSTANT = re.compile(r"stablehlo\.constant dense<[^>]*> : tensor<((?:\d+x)+)[a-z]+\d*>")


def _largest_constant(stablehlo_text):
    """Element count of the largest array constant in a lowered program's StableHLO text."""
    sizes = [math.prod(int(d) for d in m.group(1).split("x")[:-1])
             for m in _CONSTANT.finditer(stablehlo_text)]
    return max(sizes, default=1)


def test_an_outer_jit_takes_the_evaluation_as_an_argument():
    """``open_water_function`` returns a pytree (its pair lists, base propeller, reference
    pitch and conditions are leaves), so ``jax.jit(lambda f, x: ...)(f, x)`` passes the pair
    lists as arguments. Checked on the lowered programs: with ``f`` as an argument the largest
    embedded constant is far smaller than the body pair list, while a closure over ``f``
    embeds that list (the failure mode the pytree avoids, so the check can fail). Lowering
    only, no XLA compile; the value of the flattened-and-rebuilt function equals ``f``'s."""
    space = _space()
    settings = ow.SolverSettings(kutta="pressure", wake_pitch="undisturbed")
    f = open_water_function(space, 0.833, mesh_options=MESH, settings=settings,
                            conditions=ow.OpenWaterConditions(reynolds_07R=1e6),
                            pair_list_lengths=PAIR_LIST_LENGTHS)
    x = jnp.zeros(bounds(space)[0].size)
    leaves, tree = jax.tree_util.tree_flatten(f)
    assert any(leaf is f.near_body.field_index for leaf in leaves)
    assert any(leaf is f.near_wake.valid for leaf in leaves)
    pairs = f.near_body.field_index.size
    as_argument = jax.jit(lambda f, x: f(x)["eta"]).lower(f, x).as_text()
    closure = jax.jit(lambda x: f(x)["eta"]).lower(x).as_text()
    assert _largest_constant(as_argument) < pairs // 8, _largest_constant(as_argument)
    assert _largest_constant(closure) >= pairs
    rebuilt = jax.tree_util.tree_unflatten(tree, leaves)
    assert float(rebuilt(x)["eta"]) == float(f(x)["eta"])
