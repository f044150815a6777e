"""Differentiable open-water evaluation of a design vector (issue 5, item 2).

    f = open_water_function(space, 0.833, mesh_options=..., conditions=..., settings=...)
    out = f(x)                    # dict of KT, KQ, eta, Cp_min_soft (per strip), traced
    jax.grad(lambda x: f(x)["eta"])(x)
    jax.jit(jax.grad(lambda f, x: f(x)["eta"], argnums=1))(f, x)   # f is a pytree

What is differentiated, and how:
* geometry: ``to_propeller`` -> ``build_mesh`` -> panels, all pure JAX;
* influence matrices: exact near-field integrals on a pair list fixed at the reference design
  (built once from the concrete geometry, outside the differentiated path) with a smooth
  blend to the far-field form, so values and derivatives are continuous as the blade moves;
  the chunked kernels are checkpointed (``jax.checkpoint``), so reverse mode recomputes
  them instead of storing per-pair intermediates;
* the linear solve: ``jax.lax.custom_linear_solve`` with the LU factors -> one transposed
  (adjoint) solve in reverse mode;
* the pressure Kutta condition: Newton to 1e-12, differentiated by the implicit function
  theorem (``jax.lax.custom_root``);
* the wake alignment (``settings.wake_pitch == "aligned"``): the fixed point p = G(p, x) of
  the wake pitch is found by iteration (to ``alignment_tolerance``) and differentiated by
  ``jax.lax.custom_root`` with the exact Jacobian of p - G(p, x) in p (2 (MC + 1) unknowns);
* the cavitation indicator: the KS soft minimum of Cp per section (a plain min is not
  differentiable).
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from diffprop._pytree import pytree_dataclass, static_field
from diffprop.bem import influence
from diffprop.bem import openwater as ow
from diffprop.bem.anderson import anderson_start, anderson_step
from diffprop.bem.cavitation import smooth_minimum
from diffprop.design.parameterisation import DesignSpace, design_vector, to_propeller


def _fixed_point_pitch(model, near_wake, advance_ratio, conditions, settings, initial):
    """Aligned wake pitch as a differentiable fixed point (custom_root)."""
    kw = dict(kutta=settings.kutta, tolerance=settings.kutta_tolerance,
              max_iterations=settings.kutta_max_iterations, friction=settings.friction)

    def update(p):
        # custom_root differentiates its residual in forward mode (implicit JVP rule), which
        # cannot pass the kernels' custom VJPs: trace this part with the plain kernels
        with influence.forward_mode_kernels():
            return _update(p)

    def _update(p):
        flow, _ = ow.solve_with_wake(model, ow.wake_nodes_for(model, p), near_wake,
                                      advance_ratio, conditions, **kw)
        return ow.aligned_wake_pitch(model, flow, advance_ratio, conditions.shaft_speed_rps,
                                     settings.wake_pitch_floor)

    def residual(p):
        return p - update(p)

    tol = 1e-12

    relax, memory = settings.alignment_relaxation, settings.alignment_memory

    def solve(_, p0):
        # Anderson acceleration (diffprop.bem.anderson, as in the concrete driver); only the
        # converged point matters (custom_root differentiates it implicitly)
        def cond(state):
            _, k, change, _ = state
            return (k < 60) & (change > tol)

        def body(state):
            p, k, _, mixing = state
            g = update(p)
            change = jnp.max(jnp.abs(g - p)) / jnp.max(jnp.abs(p))
            p_next, mixing = anderson_step(mixing, p, g, relax, memory=memory)
            return p_next, k + 1, change, mixing

        init = (p0, jnp.asarray(0), jnp.asarray(1.0), anderson_start(p0.size, memory))
        p, k, change, _ = jax.lax.while_loop(cond, body, init)
        return p, (k.astype(float), change)

    def tangent_solve(g, y):
        shape = y.shape
        basis = jnp.eye(y.size).reshape((y.size,) + shape)
        jac = jax.vmap(lambda z: g(z).ravel())(basis).T
        return jnp.linalg.solve(jac, y.ravel()).reshape(shape)

    p, (k, change) = jax.lax.custom_root(residual, initial, solve, tangent_solve, has_aux=True)
    return p, change <= 1e-10, change


@pytree_dataclass
class OpenWaterFunction:
    """The pure function ``x -> dict`` that :func:`open_water_function` returns, as a pytree.

    Its arrays (the base propeller, the fixed pair lists, the reference wake pitch, J and the
    conditions) are leaves, so an outer ``jax.jit`` can take the function as an argument:

        grad_eta = jax.jit(jax.grad(lambda f, x: f(x)["eta"], argnums=1))
        grad_eta(f, x)

    A closure ``jax.jit(jax.grad(lambda x: f(x)["eta"]))`` works too, but it captures those
    arrays as constants of the compiled program: XLA then embeds the pair lists (about
    10^6 indices at the default mesh) and constant-folds what is computed from them alone
    at compile time. Calling ``f(x)`` or ``jax.grad`` without an outer ``jit`` passes them
    as arguments either way.
    """

    space: DesignSpace
    near_body: influence.NearPairs
    near_wake: influence.NearPairs
    wake_pitch_ref: jax.Array
    advance_ratio: jax.Array
    conditions: ow.OpenWaterConditions
    settings: ow.SolverSettings = static_field()
    options: object = static_field()        # the resolved MeshOptions

    def __call__(self, x, *, forward_mode: bool = False):
        """KT, KQ, eta, KT_inviscid, KQ_inviscid, Cp_min_soft (per strip), kutta_converged,
        wake_converged, wake_change at the design vector ``x``. ``forward_mode=True`` traces
        the influence kernels without their custom VJPs, so ``jax.jvp``/``jax.jacfwd`` work
        (reverse mode is faster with the default)."""
        return _evaluate(self.space, jnp.asarray(x, float), self.near_body, self.near_wake,
                         self.wake_pitch_ref, self.advance_ratio, self.conditions,
                         settings=self.settings, options=self.options,
                         forward_mode=forward_mode)


def open_water_function(space: DesignSpace, advance_ratio: float, *, mesh_options=None,
                        conditions: ow.OpenWaterConditions | None = None,
                        settings: ow.SolverSettings | None = None,
                        x_ref=None, pair_list_lengths=None) -> OpenWaterFunction:
    """A pure function x -> dict(KT, KQ, eta, KT_inviscid, KQ_inviscid, Cp_min_soft,
    kutta_converged, wake_converged) at one advance ratio (an :class:`OpenWaterFunction`).

    The concrete reference solve at ``x_ref`` (default: the base design) fixes the pair lists
    and the starting wake pitch. Cp_min_soft is the KS soft minimum per radial strip of
    Cp = (p - p0) / (0.5 rho n^2 D^2).

    ``pair_list_lengths = (body, wake)`` pads the two fixed pair lists to those lengths
    (default: cut to the next multiple of 4 096 pairs), so that functions built at different
    ``x_ref`` (an optimisation that rebuilds its lists as the design moves, or a test suite)
    have equal shapes and share one compiled program; a length below a list's pairs is a
    ``ValueError``.
    """
    conditions = conditions or ow.OpenWaterConditions()
    settings = settings or ow.SolverSettings()
    x_ref = design_vector(space) if x_ref is None else jnp.asarray(x_ref, float)
    prop_ref = to_propeller(space, x_ref)
    options = ow.resolve_options(prop_ref, mesh_options)
    model_ref = ow.prepare(prop_ref, options)
    point_ref = ow.solve_point(model_ref, advance_ratio, conditions, settings)
    near_body, near_wake = fixed_pair_lists(model_ref, point_ref)
    if pair_list_lengths is not None:
        body_length, wake_length = pair_list_lengths
        near_body = influence.pad_to_length(near_body, body_length,
                                            name="pair_list_lengths[0] (body)")
        near_wake = influence.pad_to_length(near_wake, wake_length,
                                            name="pair_list_lengths[1] (wake)")
    return OpenWaterFunction(
        space=space, near_body=near_body, near_wake=near_wake,
        wake_pitch_ref=jax.lax.stop_gradient(point_ref.wake_pitch_m),
        advance_ratio=jnp.asarray(float(advance_ratio)), conditions=conditions,
        settings=settings, options=options)


def fixed_pair_lists(model: ow.OpenWaterModel, point):
    """The body and wake pair lists of the reference solve ``point``, held fixed while the
    design moves: without their padding (size buckets, head room for the wake alignment's
    rebuilds), which would only cost gathers and scatters here."""
    return (influence.trim_padding(model.near.body),
            influence.trim_padding(ow._wake_near(model, point.wake_nodes)))


@partial(jax.jit, static_argnames=("settings", "options", "forward_mode"))
def _evaluate(space, x, near_body, near_wake, pitch_ref, j, conditions, *, settings, options,
              forward_mode=False):
    """The traced evaluation; pair lists are arguments (not constants) so XLA does not fold
    the index arrays into the program."""
    if forward_mode:
        with influence.forward_mode_kernels():
            return _evaluate_body(space, x, near_body, near_wake, pitch_ref, j, conditions,
                                  settings, options)
    return _evaluate_body(space, x, near_body, near_wake, pitch_ref, j, conditions, settings,
                          options)


def _evaluate_body(space, x, near_body, near_wake, pitch_ref, j, conditions, settings, options):
    kw = dict(kutta=settings.kutta, tolerance=settings.kutta_tolerance,
              max_iterations=settings.kutta_max_iterations, friction=settings.friction)
    prop = to_propeller(space, x)
    model = ow.build_model(prop, options, near_body)
    if settings.wake_pitch == "aligned":
        pitch, wake_ok, wake_change = _fixed_point_pitch(model, near_wake, j, conditions,
                                                         settings, pitch_ref)
    else:
        pitch = ow.undisturbed_wake_pitch(model, j, settings.wake_pitch_floor)
        wake_ok = jnp.asarray(True)
        wake_change = jnp.asarray(0.0)
    flow, forces = ow.solve_with_wake(model, ow.wake_nodes_for(model, pitch), near_wake,
                                       j, conditions, **kw)
    mesh = model.mesh
    nc, mc = mesh.chordwise_panels, mesh.radial_panels
    d, n = prop.diameter_m, conditions.shaft_speed_rps
    cp = flow.pressure[: 2 * nc * mc].reshape(2 * nc, mc) / (
        0.5 * conditions.density_kg_m3 * n**2 * d**2)
    return dict(KT=forces.thrust_coefficient, KQ=forces.torque_coefficient,
                eta=forces.efficiency, KT_inviscid=forces.thrust_coefficient_inviscid,
                KQ_inviscid=forces.torque_coefficient_inviscid,
                Cp_min_soft=smooth_minimum(cp, axis=0),
                kutta_converged=flow.kutta_converged, wake_converged=wake_ok,
                wake_change=wake_change)


def open_water_sensitivities(space: DesignSpace, x, advance_ratio, *, mesh_options=None,
                             conditions=None, settings=None) -> dict:
    """KT, KQ, eta at ``x`` and their gradients w.r.t. every design variable (reverse mode:
    one adjoint pass per output)."""
    x = jnp.asarray(x, float)
    f = open_water_function(space, advance_ratio, mesh_options=mesh_options,
                            conditions=conditions, settings=settings, x_ref=x)

    def scalars(x):
        out = f(x)
        return jnp.stack([out["KT"], out["KQ"], out["eta"]]), out

    jac, out = jax.jacrev(scalars, has_aux=True)(x)
    jac = np.asarray(jac)
    return {
        "KT": float(out["KT"]), "KQ": float(out["KQ"]), "eta": float(out["eta"]),
        "dKT": jac[0], "dKQ": jac[1], "deta": jac[2],
        "kutta_converged": bool(out["kutta_converged"]),
        "wake_converged": bool(out["wake_converged"]),
    }


__all__ = ["OpenWaterFunction", "open_water_function", "open_water_sensitivities"]
