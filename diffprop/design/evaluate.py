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
  the wake pitch (2 (MC + 1) unknowns) is found by Anderson iteration to 1e-12 and
  differentiated implicitly at the converged point: in reverse mode by a custom VJP (one
  dense solve with the exact Jacobian G_p, which ``pitch_jacobian`` gets from six coloured
  JVPs of the wake matrix, then one reverse pass of G); in forward mode by
  ``jax.lax.custom_root``;
* the cavitation indicator: the KS soft minimum of Cp per section (a plain min is not
  differentiable).

Behind the hull (issue 28): ``behind_function(space, inflow, n, ...)`` is the same evaluation
in a radial inflow (``bem.behind``), a function of the design vector AND the shaft speed,
``f(x, shaft_speed_rps=n)``, for the powering root find on thrust (dT/dn, dT/dx) and the
cavitation margins against the local cavitation number.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from diffprop._pytree import pytree_dataclass, static_field
from diffprop.bem import behind as bh
from diffprop.bem import influence
from diffprop.bem import openwater as ow
from diffprop.bem.anderson import anderson_start, anderson_step
from diffprop.bem.cavitation import (
    cavitation_margin,
    margin_aggregate,
    sigma_local,
    smooth_minimum,
)
from diffprop.design.parameterisation import DesignSpace, design_vector, to_propeller


def _flow_options(settings):
    """The flow solve's options (the Kutta form and its Newton iteration) from the settings."""
    return dict(kutta=settings.kutta, tolerance=settings.kutta_tolerance,
                max_iterations=settings.kutta_max_iterations)


#: the wake alignment's fixed point is iterated to this relative change of the pitch, so that
#: the implicit derivative is that of the converged point (issue 5: about 1e-12)
ALIGNMENT_TOLERANCE = 1e-12


def _flow_pitch(model, body, w, advance_ratio, conditions, settings):
    """Pi(Phi(W)): the aligned pitch of the flow solved with the wake matrix w."""
    flow = ow.flow_for_wake_matrix(model, body, w, advance_ratio, conditions,
                                   **_flow_options(settings))
    return ow.aligned_wake_pitch(model, flow, advance_ratio, conditions.shaft_speed_rps,
                                 settings.wake_pitch_floor,
                                 inflow=ow.radial_inflow_of(conditions))


def _wake_and_pitch(model, near_wake, advance_ratio, conditions, settings, p):
    """(W(p), G(p)): the wake matrix of the sheet of pitch p and the aligned pitch of the
    flow solved with it. The body is built from ``model``, so under differentiation its
    panels move with the design."""
    wake_nodes = ow.wake_nodes_for(model, p)
    w = ow.wake_matrix(model, wake_nodes, near_wake)
    return w, _flow_pitch(model, ow.bem_body(model.mesh, wake_nodes), w, advance_ratio,
                          conditions, settings)


def pitch_update(model, near_wake, advance_ratio, conditions, settings, p):
    """G(p): the aligned wake pitch (2, MC+1) of the flow solved with the sheet of pitch p
    (the map whose fixed point the wake alignment finds)."""
    return _wake_and_pitch(model, near_wake, advance_ratio, conditions, settings, p)[1]


def _iterate_fixed_point(update, p0, settings):
    """p = G(p) by Anderson acceleration (diffprop.bem.anderson, as in the concrete driver) to
    ALIGNMENT_TOLERANCE; only the converged point matters (it is differentiated implicitly).
    Returns (p, iterations, last relative change)."""
    relax, memory = settings.alignment_relaxation, settings.alignment_memory

    def cond(state):
        _, k, change, _ = state
        return (k < 60) & (change > ALIGNMENT_TOLERANCE)

    def body(state):
        p, k, _, mixing = state
        g = update(p)
        change = jnp.max(jnp.abs(g - p)) / jnp.max(jnp.abs(p))
        p_next, mixing = anderson_step(mixing, p, g, relax, memory=memory)
        return p_next, k + 1, change, mixing

    init = (p0, jnp.asarray(0), jnp.asarray(1.0), anderson_start(p0.size, memory))
    p, k, change, _ = jax.lax.while_loop(cond, body, init)
    return p, k.astype(float), change


def _fixed_point_pitch(model, near_wake, advance_ratio, conditions, settings, initial):
    """Aligned wake pitch p = G(p; x) as a differentiable fixed point, and the wake matrix
    there: (p, W(p), converged, change).

    Reverse mode (the default kernels): a custom VJP, ``_adjoint_fixed_point``. Forward mode
    (under ``influence.forward_mode_kernels``, ``f(x, forward_mode=True)``):
    ``jax.lax.custom_root``, whose implicit JVP builds the dense Jacobian of p - G(p) from
    2 (MC + 1) linearised evaluations (the plain kernels, since the rule is a JVP).
    """
    if influence.custom_vjp_kernels_active():
        p, w, _, change = _adjoint_fixed_point(settings)(model, near_wake, advance_ratio,
                                                         conditions, initial)
        return p, w, change <= 1e-10, change

    def update(p):
        return pitch_update(model, near_wake, advance_ratio, conditions, settings, p)

    def solve(_, p0):
        p, k, change = _iterate_fixed_point(update, p0, settings)
        return p, (k, change)

    def tangent_solve(g, y):
        shape = y.shape
        basis = jnp.eye(y.size).reshape((y.size,) + shape)
        jac = jax.vmap(lambda z: g(z).ravel())(basis).T
        return jnp.linalg.solve(jac, y.ravel()).reshape(shape)

    p, (k, change) = jax.lax.custom_root(lambda p: p - update(p), initial, solve,
                                         tangent_solve, has_aux=True)
    w = ow.wake_matrix(model, ow.wake_nodes_for(model, p), near_wake)
    return p, w, change <= 1e-10, change


def _pitch_jacobian_parts(model, near_wake, advance_ratio, conditions, settings, p):
    """(dW/dp (2, MC+1, N, MC), dG/dp (n, n)); see ``pitch_jacobian``."""
    halves, rows = p.shape
    strips = rows - 1
    k = jnp.arange(rows)
    colours = [(h, c) for h in range(halves) for c in range(3)]
    directions = jnp.stack([jnp.zeros_like(p).at[h].set((k % 3 == c).astype(p.dtype))
                            for h, c in colours])
    with influence.forward_mode_kernels():
        def w_of(q):
            return ow.wake_matrix(model, ow.wake_nodes_for(model, q), near_wake)

        w0, dw_colour = jax.vmap(lambda d: jax.jvp(w_of, (p,), (d,)),
                                 out_axes=(None, 0))(directions)
    # parameter (h, k) owns the columns k - 1 and k of its colour's dW
    owns = ((jnp.arange(strips)[None, :] == k[:, None] - 1)
            | (jnp.arange(strips)[None, :] == k[:, None])).astype(p.dtype)      # (rows, MC)
    colour_of = jnp.arange(halves)[:, None] * 3 + k[None, :] % 3                 # (2, rows)
    dw = dw_colour[colour_of] * owns[None, :, None, :]                  # (2, rows, N, MC)
    body = ow.bem_body(model.mesh, ow.wake_nodes_for(model, p))
    columns = jax.vmap(lambda d: jax.jvp(
        lambda w: _flow_pitch(model, body, w, advance_ratio, conditions, settings),
        (w0,), (d,))[1])(dw.reshape((-1,) + w0.shape))                  # (n, 2, rows)
    return dw, columns.reshape(p.size, p.size).T


def pitch_jacobian(model, near_wake, advance_ratio, conditions, settings, p):
    """dG/dp (n, n), n = 2 (MC + 1), of the wake-alignment map at the pitch p (2, MC+1).

    G(p) = Pi(Phi(W(p))): the sheet of pitch p gives the wake matrix W (N, MC), the flow
    solved with W gives the jumps, and they give the new pitch (``ow.aligned_wake_pitch``).
    Only W needs the influence kernels, and W's column l depends on the pitches of node rows
    l and l + 1 alone (strip l's panels; ``ow.wake_matrix``). So the pitches of rows k, k + 3,
    k + 6, ... (one half, near or ultimate) touch disjoint columns: a JVP along their sum
    gives each one's dW/dp_k in its own columns k - 1, k. Six JVPs of W (two halves x three
    colours, batched, the plain kernels) give all of dW/dp, instead of the n = 50 linearised
    evaluations of the dense Jacobian; the n directions are then pushed through Phi and Pi
    (solves with the factored body matrix; no kernels). Curtis, Powell & Reid (1974, IMA J.
    Appl. Math. 13) for the colouring of a banded Jacobian.
    """
    return _pitch_jacobian_parts(model, near_wake, advance_ratio, conditions, settings, p)[1]


def _adjoint_fixed_point(settings):
    """The fixed point p* = G(p*; theta) and W* = W(p*; theta) (theta: the model, J, the
    conditions) with a custom VJP by the implicit function theorem. With
    dp* = (I - G_p)^-1 G_theta dtheta and dW* = W_p dp* + W_theta dtheta, the cotangents
    (p_bar, W_bar) give
        (I - G_p)^T lambda = p_bar + W_p^T W_bar,
        theta_bar = W_theta^T W_bar + G_theta^T lambda,
    one small dense solve with the exact Jacobian G_p (``pitch_jacobian``, which also gives
    W_p) and ONE reverse pass of theta -> (W(p*), Pi(Phi(W(p*)))) through the kernels'
    hand-written VJPs: the final flow's W cotangent and the fixed point's share the wake
    assembly's reverse pass. The iteration's own steps are never differentiated."""

    @jax.custom_vjp
    def fixed_point(model, near_wake, advance_ratio, conditions, initial):
        p, k, change = _iterate_fixed_point(
            partial(pitch_update, model, near_wake, advance_ratio, conditions, settings),
            initial, settings)
        w = ow.wake_matrix(model, ow.wake_nodes_for(model, p), near_wake)
        return p, w, k, change

    def fwd(model, near_wake, advance_ratio, conditions, initial):
        out = fixed_point(model, near_wake, advance_ratio, conditions, initial)
        return out, (model, near_wake, advance_ratio, conditions, out[0])

    def bwd(residuals, cotangents):
        model, near_wake, advance_ratio, conditions, p = residuals
        p_bar, w_bar = cotangents[0], cotangents[1]
        dw, jac = _pitch_jacobian_parts(model, near_wake, advance_ratio, conditions,
                                        settings, p)
        rhs = p_bar + jnp.einsum("hkil,il->hk", dw, w_bar)
        lam = jnp.linalg.solve(jnp.eye(p.size) - jac.T, rhs.ravel()).reshape(p.shape)
        _, vjp = jax.vjp(lambda m, nw, j, c: _wake_and_pitch(m, nw, j, c, settings, p),
                         model, near_wake, advance_ratio, conditions)
        return (*vjp((w_bar, lam)), jnp.zeros_like(p))

    fixed_point.defvjp(fwd, bwd)
    return fixed_point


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

    The concrete reference at ``x_ref`` (default: the base design) fixes the pair lists and
    the starting wake pitch: a solve with the aligned wake; with the undisturbed one, the
    inflow's sheet alone. Cp_min_soft is the KS soft minimum per radial strip of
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
    aligned = settings.wake_pitch == "aligned"
    # the undisturbed wake needs no reference solve, so no body matrices either
    model_ref = ow.prepare(prop_ref, options, assemble=aligned)
    if aligned:
        point_ref = ow.solve_point(model_ref, advance_ratio, conditions, settings)
        wake_pitch_ref, wake_nodes_ref = point_ref.wake_pitch_m, point_ref.wake_nodes
    else:
        # the undisturbed sheet needs no solve: its pitch is the inflow's (what solve_point
        # would use), and skipping the solve skips compiling it (most of a coarse setup)
        wake_pitch_ref = ow.fixed_wake_pitch(
            model_ref, jnp.asarray(float(advance_ratio)), settings)
        wake_nodes_ref = ow._wake_nodes_jit(model_ref, wake_pitch_ref)
    near_body, near_wake = fixed_pair_lists(model_ref, wake_nodes_ref)
    if pair_list_lengths is not None:
        body_length, wake_length = pair_list_lengths
        near_body = influence.pad_to_length(near_body, body_length,
                                            name="pair_list_lengths[0] (body)")
        near_wake = influence.pad_to_length(near_wake, wake_length,
                                            name="pair_list_lengths[1] (wake)")
    return OpenWaterFunction(
        space=space, near_body=near_body, near_wake=near_wake,
        wake_pitch_ref=jax.lax.stop_gradient(wake_pitch_ref),
        advance_ratio=jnp.asarray(float(advance_ratio)), conditions=conditions,
        settings=settings, options=options)


def fixed_pair_lists(model: ow.OpenWaterModel, wake_nodes):
    """The body and wake pair lists of the reference model and its wake sheet ``wake_nodes``
    (a reference solve's ``point.wake_nodes``), held fixed while the design moves: without
    their padding (size buckets, head room for the wake alignment's rebuilds), which would
    only cost gathers and scatters here."""
    return (influence.trim_padding(model.near.body),
            influence.trim_padding(ow._wake_near(model, wake_nodes)))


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


def _solve_body(prop, near_body, near_wake, pitch_ref, j, conditions, settings, options):
    """(model, flow, forces, wake_ok, wake_change) of the propeller ``prop``: the traced
    solve shared by the open-water and the behind-hull functions (``conditions.inflow``,
    ``openwater.radial_inflow_of``)."""
    model = ow.build_model(prop, options, near_body)
    if settings.wake_pitch == "aligned":
        pitch, w, wake_ok, wake_change = _fixed_point_pitch(model, near_wake, j, conditions,
                                                            settings, pitch_ref)
        wake_nodes = ow.wake_nodes_for(model, pitch)
    else:
        pitch = ow.fixed_wake_pitch(model, j, settings,
                                    inflow=ow.radial_inflow_of(conditions),
                                    shaft_speed_rps=conditions.shaft_speed_rps)
        wake_nodes = ow.wake_nodes_for(model, pitch)     # one sheet for W and the body
        w = ow.wake_matrix(model, wake_nodes, near_wake)
        wake_ok = jnp.asarray(True)
        wake_change = jnp.asarray(0.0)
    # the body's wake nodes are not read by the flow (W carries the wake); its patches are
    body = ow.bem_body(model.mesh, wake_nodes)
    flow, forces = ow.flow_and_forces(model, body, w, j, conditions, **_flow_options(settings),
                                      friction=settings.friction)
    return model, flow, forces, wake_ok, wake_change


def _evaluate_body(space, x, near_body, near_wake, pitch_ref, j, conditions, settings, options):
    prop = to_propeller(space, x)
    model, flow, forces, wake_ok, wake_change = _solve_body(
        prop, near_body, near_wake, pitch_ref, j, conditions, settings, options)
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


# ----------------------------------------------------------------------------------------
# Behind the hull (issue 28, item 2): the key blade in the circumferential-mean wake


@pytree_dataclass
class BehindFunction:
    """The pure function ``(x, n) -> dict`` that :func:`behind_function` returns (a pytree,
    as :class:`OpenWaterFunction`): the key-blade solve in the radial inflow
    ``conditions.inflow`` at the design vector x and shaft speed n.

        f = behind_function(space, inflow, 8.0, ...)
        f(x)["thrust_N"]                                  # at the reference shaft speed
        jax.grad(lambda x, n: f(x, shaft_speed_rps=n)["thrust_N"], argnums=(0, 1))(x, 8.0)

    The pair lists and the starting wake pitch are fixed at the reference (x_ref, n_ref);
    values and derivatives stay exact as long as the sheet stays within their margin
    (rebuild ``f`` when x or n move far, as an optimiser rebuilds open-water functions).
    """

    space: DesignSpace
    near_body: influence.NearPairs
    near_wake: influence.NearPairs
    wake_pitch_ref: jax.Array
    shaft_speed_rps: jax.Array
    conditions: object                      # bem.behind.BehindConditions (with the inflow)
    cavitation: object                      # bem.cavitation.CavitationConditions or None
    settings: ow.SolverSettings = static_field()
    options: object = static_field()        # the resolved MeshOptions
    blade_angles: int = static_field(default=72)

    def __call__(self, x, shaft_speed_rps=None, *, forward_mode: bool = False):
        """The outputs at design ``x`` and shaft speed ``shaft_speed_rps`` (rps; default the
        reference), see :func:`behind_function`. ``forward_mode`` as for
        :class:`OpenWaterFunction`."""
        n = self.shaft_speed_rps if shaft_speed_rps is None else shaft_speed_rps
        return _evaluate_behind(self.space, jnp.asarray(x, float), jnp.asarray(n, float),
                                self.near_body, self.near_wake, self.wake_pitch_ref,
                                self.conditions, self.cavitation, settings=self.settings,
                                options=self.options, blade_angles=self.blade_angles,
                                forward_mode=forward_mode)


def behind_function(space: DesignSpace, inflow, shaft_speed_rps: float, *, mesh_options=None,
                    conditions: ow.OpenWaterConditions | None = None,
                    settings: ow.SolverSettings | None = None, cavitation=None,
                    blade_angles: int = 72, x_ref=None,
                    pair_list_lengths=None) -> BehindFunction:
    """A pure function (x, n) -> dict behind the hull (a :class:`BehindFunction`).

    ``inflow``: a ``bem.kinematics.RadialInflow`` (circumferential means of the effective
    wake, v_t positive clockwise seen from aft); ``shaft_speed_rps``: the reference n (the
    reference solve, ``bem.behind.solve_in_wake``, fixes the pair lists and the starting
    pitch); ``conditions``: water and friction (their shaft speed is replaced by n).
    ``cavitation`` (``bem.cavitation.CavitationConditions``, optional) adds the margins at
    ``blade_angles`` key-blade angles theta_k = 2 pi k / N (wake-table theta, 0 at 12 o'clock).

    Outputs (scalars unless said): thrust_N, torque_Nm, KT = T / (rho n^2 D^4),
    KQ = Q / (rho n^2 D^5), eta = eta_B = J KT / (2 pi KQ), J = V_A / (n D) (V_A the
    volumetric mean of v_x over hub..tip), KT_inviscid, KQ_inviscid, Cp_min_soft (MC,) (KS
    per strip of (p - p_inf) / (0.5 rho n^2 D^2), as open water), Cp_min_local_soft (MC,)
    (KS per strip on 0.5 rho V_R(r)^2), kutta_converged, wake_converged, wake_change; with
    ``cavitation``: sigma_local (MC, N), cavitation_margin (MC, N) =
    sigma_local + Cp_min_local_soft, cavitation_margin_soft (KS over all,
    ``cavitation.margin_aggregate``) and cavitation_margin_min (the hard minimum; the KS
    bias is their difference). Gradients w.r.t. x and n: ``jax.grad``/``jax.jacrev``; the
    wake alignment is the open-water implicit fixed point (module docstring).
    """
    conditions = conditions or ow.OpenWaterConditions()
    settings = settings or ow.SolverSettings()
    x_ref = design_vector(space) if x_ref is None else jnp.asarray(x_ref, float)
    prop_ref = to_propeller(space, x_ref)
    bh.check_inflow_covers(inflow, *bh.hub_tip_radii(prop_ref))
    options = ow.resolve_options(prop_ref, mesh_options)
    aligned = settings.wake_pitch == "aligned"
    model_ref = ow.prepare(prop_ref, options, assemble=aligned)
    cond = bh.behind_conditions(inflow, jnp.asarray(float(shaft_speed_rps)), conditions)
    if aligned:
        point_ref = bh.solve_in_wake(model_ref, inflow, shaft_speed_rps, conditions, settings)
        wake_pitch_ref, wake_nodes_ref = point_ref.wake_pitch_m, point_ref.wake_nodes
    else:
        wake_pitch_ref = bh._fixed_pitch_jit(model_ref, cond, settings=settings)
        wake_nodes_ref = ow._wake_nodes_jit(model_ref, wake_pitch_ref)
    near_body, near_wake = fixed_pair_lists(model_ref, wake_nodes_ref)
    if pair_list_lengths is not None:
        body_length, wake_length = pair_list_lengths
        near_body = influence.pad_to_length(near_body, body_length,
                                            name="pair_list_lengths[0] (body)")
        near_wake = influence.pad_to_length(near_wake, wake_length,
                                            name="pair_list_lengths[1] (wake)")
    return BehindFunction(
        space=space, near_body=near_body, near_wake=near_wake,
        wake_pitch_ref=jax.lax.stop_gradient(wake_pitch_ref),
        shaft_speed_rps=jnp.asarray(float(shaft_speed_rps)), conditions=cond,
        cavitation=cavitation, settings=settings, options=options,
        blade_angles=int(blade_angles))


@partial(jax.jit, static_argnames=("settings", "options", "blade_angles", "forward_mode"))
def _evaluate_behind(space, x, n, near_body, near_wake, pitch_ref, conditions, cavitation, *,
                     settings, options, blade_angles, forward_mode=False):
    if forward_mode:
        with influence.forward_mode_kernels():
            return _evaluate_behind_body(space, x, n, near_body, near_wake, pitch_ref,
                                         conditions, cavitation, settings, options,
                                         blade_angles)
    return _evaluate_behind_body(space, x, n, near_body, near_wake, pitch_ref, conditions,
                                 cavitation, settings, options, blade_angles)


def _evaluate_behind_body(space, x, n, near_body, near_wake, pitch_ref, conditions, cavitation,
                          settings, options, blade_angles):
    prop = to_propeller(space, x)
    cond = bh.behind_conditions(conditions.inflow, n, conditions)
    j = bh.behind_advance_ratio(prop, cond.inflow, n)
    model, flow, forces, wake_ok, wake_change = _solve_body(
        prop, near_body, near_wake, pitch_ref, j, cond, settings, options)
    mesh = model.mesh
    nc, mc = mesh.chordwise_panels, mesh.radial_panels
    d, rho = prop.diameter_m, cond.density_kg_m3
    cp = flow.pressure[: 2 * nc * mc].reshape(2 * nc, mc) / (0.5 * rho * n**2 * d**2)
    cp_local, _ = bh.local_pressure_coefficient(model, flow, cond)
    cp_min_local = smooth_minimum(cp_local, axis=0)
    out = dict(thrust_N=forces.thrust_N, torque_Nm=forces.torque_Nm,
               KT=forces.thrust_coefficient, KQ=forces.torque_coefficient,
               eta=forces.efficiency, J=j, KT_inviscid=forces.thrust_coefficient_inviscid,
               KQ_inviscid=forces.torque_coefficient_inviscid,
               Cp_min_soft=smooth_minimum(cp, axis=0), Cp_min_local_soft=cp_min_local,
               kutta_converged=flow.kutta_converged, wake_converged=wake_ok,
               wake_change=wake_change)
    if cavitation is not None:
        r = model.strips.radius_m
        vx, vt = cond.inflow.at(r)
        theta = 2.0 * jnp.pi * jnp.arange(blade_angles) / blade_angles
        sigma = sigma_local(r[:, None], theta[None, :], vx[:, None], vt[:, None], n,
                            mesh.rotation, cavitation, rho)
        margin = cavitation_margin(cp_min_local[:, None], sigma)
        out.update(sigma_local=sigma, cavitation_margin=margin,
                   cavitation_margin_soft=margin_aggregate(margin),
                   cavitation_margin_min=jnp.min(margin))
    return out


__all__ = ["BehindFunction", "OpenWaterFunction", "behind_function", "open_water_function",
           "open_water_sensitivities"]
