"""Open-water analysis: one entry function from a propeller to KT, KQ, eta vs J.

    curve = open_water(propeller, [0.5, 0.7, 0.833], conditions=OpenWaterConditions(...))

Steps (paper Fig. 8; eqs. 2-9):
1. geometry -> key blade + hub sector panels (``diffprop.geometry.mesh.build_mesh``);
2. J-independent body matrices A = 2 pi I - D and S, one LU (``solver.assemble_body``);
3. for each J: wake sheet with its pitch (undisturbed inflow with a floor, or aligned with
   the mean induced velocity by a fixed point), wake matrix W (N x MC), solve with the Kutta
   condition (linear Morino or iterative pressure Kutta), surface velocity, pressure, forces
   with the strip friction correction.

Wake pitch (docs/theory.md):
* ``"undisturbed"``: P_w = max(J D, floor * P(r)) (smooth maximum), the hydrodynamic pitch of
  the undisturbed inflow with a floor at ``wake_pitch_floor`` times the blade pitch so that J
  near 0 does not collapse the sheet;
* ``"aligned"``: the sheet follows the mean induced velocity at the blade from the computed
  circulation Gamma(r) (lifting-line relations, Kerwin & Lee 1978; Breslin & Andersen 1994
  ch. 8): u_t = Z Gamma / (4 pi r), u_a (V_A + u_a) = u_t (omega r - u_t) (induced velocity
  normal to the resultant inflow), P_w = 2 pi r (V_A + u_a) / (omega r - u_t); iterated to a
  fixed point with its own convergence flag;
* ``"geometric"``: P_w = P(r), the blade's own geometric pitch at every radius and every J,
  near and ultimate wake alike (a rigid helix, no alignment and no floor): the wake of
  PROPAN's code-to-code runs (shared/reference/data/hsp5_propan_codetocode.csv; issue 30).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from diffprop._pytree import pytree_dataclass, static_field
from diffprop.bem import influence, solver
from diffprop.bem.anderson import anderson_start, anderson_step
from diffprop.bem.forces import (
    PropellerForces,
    friction_traction,
    propeller_forces,
    section_friction,
)
from diffprop.bem.kinematics import (
    inflow_velocity,
    radial_inflow_velocity,
    relative_tangential_speed,
    section_speed_squared,
)
from diffprop.geometry import mesh as mesh_mod
from diffprop.geometry import wake as wake_mod
from diffprop.geometry.panels import safe_norm
from diffprop.geometry.propeller import Propeller
from diffprop.geometry.radial import has_zero_tip_chord, interpolate_table


@pytree_dataclass
class OpenWaterConditions:
    """Operating conditions of an open-water test.

    shaft_speed_rps        n; sets V_A = J n D (KT, KQ do not depend on it inviscidly)
    density_kg_m3          rho
    kinematic_viscosity    nu, m^2/s (used when ``reynolds_07R`` is None)
    reynolds_07R           if given: the section Reynolds number at 0.7 R, V_R(0.7R) c(0.7R)/nu,
                           held at this value at every J (nu is set accordingly)
    friction_line          the strips' section drag C_D (``bem.forces.section_friction``):
                           "ittc78" (default): the ITTC-1978 propeller method
                           C_D = 2 (1 + 2 t/c) C_F, smooth-blade C_F = 0.044 Re^(-1/6)
                           - 5 Re^(-2/3), or the rough-blade C_F = (1.89 + 1.62 log10(c/k_p))
                           ^(-2.5) where ``Propeller.blade_roughness_m`` k_p > 0;
                           "ittc57": the ITTC-1957 line with Hoerner's form factor (smooth,
                           fully turbulent; the roughness is not used);
                           "constant": C_D = ``section_drag`` at every radius
    section_drag           the total section drag coefficient C_D (both sides) of the
                           "constant" line, e.g. 0.008 (PROPAN); None for the other lines
    """

    shaft_speed_rps: float = 10.0
    density_kg_m3: float = 1000.0
    kinematic_viscosity: float = 1.14e-6
    reynolds_07R: float | None = None
    friction_line: str = static_field(default="ittc78")
    section_drag: float | None = None


@dataclasses.dataclass(frozen=True)
class SolverSettings:
    kutta: str = "pressure"                 # "pressure", "linear" or "pressure-te"
    wake_pitch: str = "aligned"             # "aligned", "undisturbed" or "geometric"
    wake_pitch_floor: float = 0.5           # fraction of the blade pitch
    kutta_tolerance: float = 1e-12
    kutta_max_iterations: int = 30
    alignment_tolerance: float = 1e-6       # relative change of the wake pitch
    alignment_max_iterations: int = 30
    alignment_relaxation: float = 0.5       # p <- p + a (G(p) - p): damps the 2-cycle
    alignment_memory: int = 5               # Anderson acceleration depth (0: plain relaxation)
    friction: bool = True


@pytree_dataclass
class StripData:
    """Per radial strip of the key blade: centre radius, chord, t/c (from the blade nodes)."""

    radius_m: jnp.ndarray
    chord_m: jnp.ndarray
    thickness_ratio: jnp.ndarray


def strip_data(blade_nodes) -> StripData:
    """Chord = |LE - TE| of each node row, averaged over a strip; t/c = max |face - back|/c."""
    nc = (blade_nodes.shape[0] - 1) // 2
    le, te = blade_nodes[nc], 0.5 * (blade_nodes[0] + blade_nodes[-1])
    chord_nodes = safe_norm(le - te)            # 0 at a zero-chord tip: gradient-safe norm
    face = blade_nodes[: nc + 1]
    back = blade_nodes[::-1][: nc + 1]
    thick_nodes = jnp.max(safe_norm(face - back), axis=0)
    r_nodes = safe_norm(blade_nodes[nc, :, 1:])
    mid = lambda a: 0.5 * (a[1:] + a[:-1])
    chord = mid(chord_nodes)
    thick = mid(thick_nodes)
    return StripData(mid(r_nodes), chord, thick / jnp.where(chord > 0, chord, 1.0))


# ----------------------------------------------------------------------------------------
@pytree_dataclass
class OpenWaterPoint:
    """Everything computed at one advance ratio."""

    advance_ratio: jnp.ndarray
    forces: PropellerForces
    flow: solver.FlowSolution
    wake_pitch_m: jnp.ndarray            # (2, MC+1) near / ultimate, at the TE nodes
    circulation: jnp.ndarray             # G = Gamma / (2 pi R V_A) per strip
    strip_radius_m: jnp.ndarray
    wake_converged: jnp.ndarray
    wake_iterations: jnp.ndarray
    wake_nodes: jnp.ndarray


@pytree_dataclass
class OpenWaterModel:
    """The J-independent part: mesh, body matrices and their factorisation."""

    propeller: Propeller
    mesh: object
    matrices: solver.BodyMatrices
    factors: solver.Factorisation
    near: solver.NearLists
    strips: StripData
    blade_pitch_nodes_m: jnp.ndarray     # blade pitch at the TE node radii
    panels: object                       # the key body's panels (solver.body_panels), built once
    options: object = static_field(default=None)


def bem_body(mesh, wake_nodes):
    """The key body of the solver (blade and hub sector patches, Z blades, the tip-closure
    strips) with the wake sheet ``wake_nodes`` (None: non-lifting, for the body matrices)."""
    return solver.BemBody(
        (mesh.blade_nodes, mesh.hub_nodes), wake_nodes, mesh.blades,
        patch_flips=(mesh_mod.blade_flip(mesh.rotation), mesh_mod.hub_flip(mesh.rotation)),
        wake_flip=mesh_mod.wake_flip(mesh.rotation), tip_closure=mesh.tip_closure_strips)


def resolve_options(propeller: Propeller, options=None):
    """Mesh options with the zero-tip-chord choice made from the concrete table."""
    options = options if options is not None else mesh_mod.MeshOptions()
    if options.zero_tip_chord is None:
        options = options.replace(zero_tip_chord=has_zero_tip_chord(propeller.table))
    return options


def build_model(propeller: Propeller, options, near_body) -> OpenWaterModel:
    """The J-independent model, traceable (``jax.grad`` through mesh, matrices, strips).

    ``options`` must be resolved (:func:`resolve_options`) and ``near_body`` the body pair
    lists built from a concrete mesh (:func:`prepare` or ``solver.body_near_pairs``).
    """
    return model_for_mesh(propeller, mesh_mod.build_mesh(propeller, options), options,
                          near_body)


def model_for_mesh(propeller: Propeller, mesh, options, near_body, *,
                   assemble: bool = True) -> OpenWaterModel:
    """:func:`build_model` for a mesh already built from ``propeller`` and ``options``.

    ``assemble=False`` leaves the body matrices and their factors out (``None``): such a
    model gives the wake sheets, the undisturbed wake pitch and the pair lists, not flows.
    """
    near = solver.NearLists(near_body, None)
    # the key body's panels, built once: the body and wake matrices, the flow and the forces
    # all use them (each build is a trace of the panel geometry and, under jax.grad, its
    # reverse pass)
    body = bem_body(mesh, None)
    panels = solver.body_panels(body)
    if assemble:
        matrices = solver.assemble_body(body, near, panels)
        factors = solver.factorise(matrices.dipole)
    else:
        matrices = factors = None
    tab = interpolate_table(propeller.table, mesh.node_r_m / mesh.radius_m,
                            hub_radius_ratio=propeller.hub_radius_ratio,
                            zero_tip_chord=options.zero_tip_chord)
    pitch = tab.P_D * propeller.diameter_m
    return OpenWaterModel(propeller, mesh, matrices, factors, near,
                          strip_data(mesh.blade_nodes), pitch, panels, options)


def prepare(propeller: Propeller, options=None, *, assemble: bool = True) -> OpenWaterModel:
    """Mesh the propeller and assemble/factorise the J-independent body matrices (concrete).

    ``assemble=False``: the mesh, its checks and pair lists only (:func:`model_for_mesh`).
    """
    options = resolve_options(propeller, options)
    mesh = mesh_mod.build_mesh_compiled(propeller, options)
    mesh_mod.check_mesh(mesh, propeller.name)
    near_b = solver.body_near_pairs(bem_body(mesh, None))
    return _model_for_mesh_jit(propeller, mesh, options, near_b, assemble=assemble)


#: the model from the concrete mesh (not rebuilding it inside: one compile of the mesh build)
_model_for_mesh_jit = jax.jit(model_for_mesh, static_argnums=(2,), static_argnames=("assemble",))


def smooth_max(a, b, width):
    """max(a, b) smoothed over ``width`` (differentiable everywhere)."""
    return 0.5 * (a + b + jnp.sqrt((a - b) ** 2 + width**2))


def radial_inflow_of(conditions):
    """The :class:`~diffprop.bem.kinematics.RadialInflow` that behind-hull conditions carry
    (``diffprop.bem.behind.BehindConditions.inflow``), or None: the uniform V_A = J n D of
    open water, whose code path is then unchanged."""
    return getattr(conditions, "inflow", None)


def undisturbed_wake_pitch(model: OpenWaterModel, advance_ratio, floor: float, inflow=None,
                           shaft_speed_rps=None):
    """P_w = smooth max(J D, floor * P(r)) at the trailing-edge node radii, as a (near,
    ultimate) pair (2, MC+1) of equal rows. With a radial ``inflow`` (behind the hull) the
    hydrodynamic pitch of the local inflow, 2 pi r v_x(r) / V_T(r) (V_T = omega r - rotation
    v_t, ``kinematics.relative_tangential_speed``), which is J D for a uniform one."""
    d = model.propeller.diameter_m
    if inflow is None:
        hydro = advance_ratio * d + 0.0 * model.blade_pitch_nodes_m
    else:
        r = model.mesh.node_r_m
        vx, vt = inflow.at(r)
        hydro = 2.0 * jnp.pi * r * vx / relative_tangential_speed(
            r, vt, shaft_speed_rps, model.mesh.rotation)
    p = smooth_max(hydro, floor * model.blade_pitch_nodes_m, 0.02 * d)
    return jnp.stack([p, p])


#: the wake-pitch models of ``SolverSettings.wake_pitch`` (module docstring)
WAKE_PITCH_MODELS = ("aligned", "undisturbed", "geometric")


def geometric_wake_pitch(model: OpenWaterModel):
    """P_w = P(r), the blade's geometric pitch at the trailing-edge node radii, as a (near,
    ultimate) pair (2, MC+1) of equal rows: a rigid helix of the blade's pitch at every J
    (each strip keeps its own pitch downstream; no floor is needed, P(r) > 0)."""
    p = model.blade_pitch_nodes_m
    return jnp.stack([p, p])


def fixed_wake_pitch(model: OpenWaterModel, advance_ratio, settings, inflow=None,
                     shaft_speed_rps=None):
    """The (near, ultimate) pitch (2, MC+1) of a sheet that is not aligned: the blade's
    geometric pitch (``settings.wake_pitch == "geometric"``) or the undisturbed inflow's
    with its floor (:func:`undisturbed_wake_pitch`, also the start of the alignment)."""
    if settings.wake_pitch == "geometric":
        return geometric_wake_pitch(model)
    return undisturbed_wake_pitch(model, advance_ratio, settings.wake_pitch_floor,
                                  inflow=inflow, shaft_speed_rps=shaft_speed_rps)


def aligned_wake_pitch(model: OpenWaterModel, flow: solver.FlowSolution, advance_ratio,
                       shaft_speed_rps, floor: float, inflow=None):
    """Near- and ultimate-wake pitch (2, MC+1) from the mean induced velocity of the computed
    circulation (module docstring): at the blade u_t = Z Gamma / (4 pi r) and u_a from
    u_a (V_A + u_a) = u_t (omega r - u_t); in the ultimate wake both are doubled and, with the
    mesh option ``wake_ultimate_pitch = "mean"`` (default), replaced by their r dr-weighted
    mean (a radius-varying ultimate pitch shears and folds the far sheet).

    With a radial ``inflow`` (behind the hull) V_A and omega r become the strip's local v_x(r)
    and V_T(r) = omega r - rotation v_t(r) (``kinematics.relative_tangential_speed``): the
    same lifting-line relations in the local inflow (Kerwin & Lee 1978, the wake-adapted
    lifting line)."""
    prop = model.propeller
    n, d = shaft_speed_rps, prop.diameter_m
    r = model.strips.radius_m
    if inflow is None:
        va = advance_ratio * n * d
        omega_r = 2.0 * jnp.pi * n * r
    else:
        va, vt = inflow.at(r)
        omega_r = relative_tangential_speed(r, vt, n, model.mesh.rotation)
    # Prandtl's tip factor F (Glauert's form, undisturbed hydrodynamic pitch angle): the
    # sheet itself moves with the circumferential-mean induced velocity divided by F
    # (Goldstein), which stays finite where Gamma -> 0 at the tip (strip centres: r < R).
    # At V_A = 0 (bollard) sin phi = 0 and F = 1: double-where keeps the gradient finite.
    sin_phi = va / jnp.sqrt(va**2 + omega_r**2)
    moving = sin_phi > 0
    tip_f = prop.blades * (prop.radius_m - r) / (2.0 * r * jnp.where(moving, sin_phi, 1.0))
    tip_factor = jnp.where(moving, (2.0 / jnp.pi) * jnp.arccos(jnp.exp(-tip_f)), 1.0)
    ut_disc = prop.blades * flow.wake_jump / (4.0 * jnp.pi * r * tip_factor)

    def pitch_for(ut):
        disc = 0.25 * va**2 + ut * (omega_r - ut)
        ok = disc > 0
        ua = -0.5 * va + jnp.where(ok, jnp.sqrt(jnp.where(ok, disc, 1.0)), 0.0)
        strips = 2.0 * jnp.pi * r * (va + ua) / (omega_r - ut)
        nodes = jnp.concatenate([
            (1.5 * strips[0] - 0.5 * strips[1])[None],
            0.5 * (strips[1:] + strips[:-1]),
            (1.5 * strips[-1] - 0.5 * strips[-2])[None],
        ])
        return smooth_max(nodes, floor * model.blade_pitch_nodes_m, 0.02 * d)

    ultimate = mesh_mod.ultimate_wake_pitch(pitch_for(2.0 * ut_disc),
                                            model.mesh.node_r_m / model.mesh.radius_m,
                                            model.options.wake_ultimate_pitch)
    return jnp.stack([pitch_for(ut_disc), ultimate])


def wake_nodes_for(model: OpenWaterModel, wake_pitch_m):
    """The wake sheet for a (near, ultimate) pitch pair (2, MC+1) at the trailing-edge rows.

    The sheet blends from the near pitch to the ultimate pitch over the mesh options'
    transition region (``diffprop.geometry.wake.helical_wake``).
    """
    opts, mesh = model.options, model.mesh
    d = model.propeller.diameter_m
    s1, s2 = opts.wake_transition_D
    return wake_mod.helical_wake(
        mesh.trailing_edge_nodes, wake_pitch_m[0], rotation=mesh.rotation,
        n_panels=opts.wake_panels, length_m=opts.wake_length_D * d,
        stations=opts.wake_stations(), transition_m=(s1 * d, s2 * d),
        ultimate_pitch_m=wake_pitch_m[1], contraction=opts.wake_contraction)


def wake_matrix(model: OpenWaterModel, wake_nodes, near_wake):
    """W (N, MC): the doublet influence of each wake strip (all Z copies) on the key body's
    collocation points, for the sheet ``wake_nodes``. Column l depends only on the sheet's
    node rows l and l + 1 (strip l's panels)."""
    body = bem_body(model.mesh, wake_nodes)
    return solver.assemble_wake(body, solver.NearLists(model.near.body, near_wake),
                                model.panels)


def _flow(model, body, panels, w, advance_ratio, conditions, *, kutta, tolerance,
          max_iterations, dissipation=solver.KUTTA_DISSIPATION):
    prop = model.propeller
    n, d = conditions.shaft_speed_rps, prop.diameter_m
    radial = radial_inflow_of(conditions)
    if radial is None:
        inflow = inflow_velocity(panels.centroids, advance_ratio * n * d, n, model.mesh.rotation)
    else:
        inflow = radial_inflow_velocity(panels.centroids, radial, n, model.mesh.rotation)
    return solver.solve_flow(body, model.matrices, model.factors, inflow, w,
                             density=conditions.density_kg_m3, kutta=kutta,
                             tolerance=tolerance, max_iterations=max_iterations,
                             dissipation=dissipation, panels=panels)


def flow_for_wake_matrix(model: OpenWaterModel, body, w, advance_ratio,
                         conditions: OpenWaterConditions, *, kutta, tolerance, max_iterations,
                         dissipation=solver.KUTTA_DISSIPATION):
    """The flow (potential, wake jumps, velocity, pressure) for a given wake matrix ``w``. The
    wake enters the solve only through W (docs/theory.md, one factorisation for all J), so W is
    the whole dependence of the flow on the sheet's shape: ``body`` (``bem_body``) gives the
    blade and hub patches, whose panels carry the inflow and the pressures (so it must be
    built from the same mesh as ``model`` where the geometry is differentiated); its wake
    nodes are not read. ``dissipation``: the pressure Kutta's radial dissipation weight
    (``solver.kutta_dissipation``; 0 turns it off)."""
    return _flow(model, body, model.panels, w, advance_ratio, conditions,
                 kutta=kutta, tolerance=tolerance, max_iterations=max_iterations,
                 dissipation=dissipation)


def flow_and_forces(model: OpenWaterModel, body, w, advance_ratio,
                    conditions: OpenWaterConditions, *, kutta, tolerance, max_iterations,
                    friction):
    """:func:`flow_for_wake_matrix` and the forces on it (:func:`point_forces`), both on the
    model's panels."""
    flow = _flow(model, body, model.panels, w, advance_ratio, conditions, kutta=kutta,
                 tolerance=tolerance, max_iterations=max_iterations)
    return flow, point_forces(model, flow, model.panels, advance_ratio, conditions,
                              friction=friction)


def solve_with_wake(model: OpenWaterModel, wake_nodes, near_wake, advance_ratio,
                     conditions: OpenWaterConditions, *, kutta, tolerance, max_iterations,
                     friction):
    return flow_and_forces(model, bem_body(model.mesh, wake_nodes),
                           wake_matrix(model, wake_nodes, near_wake), advance_ratio,
                           conditions, kutta=kutta, tolerance=tolerance,
                           max_iterations=max_iterations, friction=friction)


_solve_with_wake = jax.jit(solve_with_wake,
                           static_argnames=("kutta", "tolerance", "max_iterations", "friction"))


def section_speed(model: OpenWaterModel, advance_ratio, conditions: OpenWaterConditions,
                  radius_m=None):
    """V_R(r) = sqrt(V_A^2 + (2 pi n r)^2) (paper eq. 7), m/s, per strip (default) or at
    ``radius_m``; behind the hull (``conditions.inflow``) V_R^2 = v_x(r)^2 + V_T(r)^2 with
    V_T = omega r - rotation v_t(r) (``kinematics.relative_tangential_speed``)."""
    n = conditions.shaft_speed_rps
    r = model.strips.radius_m if radius_m is None else radius_m
    radial = radial_inflow_of(conditions)
    if radial is not None:
        vx, vt = radial.at(r)
        return jnp.sqrt(vx**2 + relative_tangential_speed(r, vt, n, model.mesh.rotation)**2)
    va = advance_ratio * n * model.propeller.diameter_m
    return jnp.sqrt(section_speed_squared(r, va, n))


def section_reynolds(model: OpenWaterModel, advance_ratio, conditions: OpenWaterConditions,
                     speed=None):
    """Re_s = V_R(r) c(r) / nu per strip; with ``reynolds_07R`` nu is chosen so Re(0.7R) matches.
    ``speed``: the strips' V_R if already computed."""
    r, c = model.strips.radius_m, model.strips.chord_m
    vr = section_speed(model, advance_ratio, conditions) if speed is None else speed
    if conditions.reynolds_07R is None:
        nu = conditions.kinematic_viscosity
    else:
        r07 = 0.7 * model.propeller.radius_m
        vr07 = section_speed(model, advance_ratio, conditions, radius_m=r07)
        nu = vr07 * jnp.interp(r07, r, c) / conditions.reynolds_07R
    return vr * c / nu


def point_forces(model, flow, panels, advance_ratio, conditions, *, friction=True,
                 strip_friction=None):
    """KT, KQ, eta (``forces.propeller_forces``) of the flow on ``panels``: the pressure and,
    with ``friction``, the strips' shear stress 0.5 rho V_R^2 C_D / 2 along the local flow
    (C_D from ``conditions.friction_line`` with the strips' Re, t/c, chord and the propeller's
    ``blade_roughness_m``). ``strip_friction`` (MC,) replaces the line's C_D / 2 per strip
    (one side; e.g. a boundary-layer drag C_D / 2, benchmarks/studies/strip_boundary_layer.py)."""
    prop = model.propeller
    nb = model.mesh.blade_nodes
    n_blade = (nb.shape[0] - 1) * (nb.shape[1] - 1)
    n_total = panels.areas.shape[0]
    mask = (jnp.arange(n_total) < n_blade).astype(float)
    if friction:
        vr = section_speed(model, advance_ratio, conditions)
        cf_k = (section_friction(section_reynolds(model, advance_ratio, conditions, vr),
                                 model.strips.thickness_ratio, conditions.friction_line,
                                 chord_m=model.strips.chord_m,
                                 roughness_m=prop.blade_roughness_m,
                                 section_drag=conditions.section_drag)
                if strip_friction is None else jnp.asarray(strip_friction, float))
        cf_panel = jnp.concatenate([jnp.tile(cf_k, nb.shape[0] - 1),
                                    jnp.zeros(n_total - n_blade)])
        vr_panel = jnp.concatenate([jnp.tile(vr, nb.shape[0] - 1), jnp.zeros(n_total - n_blade)])
        tau = friction_traction(flow.velocity, conditions.density_kg_m3, cf_panel, vr_panel)
    else:
        tau = jnp.zeros_like(flow.velocity)
    return propeller_forces(
        panels, flow.pressure, tau, blade_mask=mask, rotation=model.mesh.rotation,
        blades=prop.blades, density=conditions.density_kg_m3,
        shaft_speed_rps=conditions.shaft_speed_rps, diameter_m=prop.diameter_m,
        advance_ratio=advance_ratio)


def solve_point(model: OpenWaterModel, advance_ratio: float,
                conditions: OpenWaterConditions | None = None,
                settings: SolverSettings | None = None,
                initial_wake_pitch=None) -> OpenWaterPoint:
    """Solve one advance ratio (concrete driver: near lists are rebuilt for each wake)."""
    conditions = conditions or OpenWaterConditions()
    settings = settings or SolverSettings()
    j = jnp.asarray(float(advance_ratio))
    pitch = (initial_wake_pitch if initial_wake_pitch is not None
             else fixed_wake_pitch(model, j, settings))
    kw = dict(kutta=settings.kutta, tolerance=settings.kutta_tolerance,
              max_iterations=settings.kutta_max_iterations, friction=settings.friction)
    converged, it = True, 0
    mixer = AndersonMixing(settings.alignment_relaxation, settings.alignment_memory)
    near_w, listed_nodes = None, None
    while True:
        wake_nodes = _wake_nodes_jit(model, pitch)
        if near_w is None or not wake_list_covers(listed_nodes, wake_nodes):
            near_w, listed_nodes = _wake_near(model, wake_nodes), wake_nodes
        flow, forces = _solve_with_wake(model, wake_nodes, near_w, j, conditions, **kw)
        if settings.wake_pitch != "aligned":
            break
        new = _aligned_wake_pitch_jit(model, flow, j, conditions.shaft_speed_rps,
                                      settings.wake_pitch_floor)
        change = float(jnp.max(jnp.abs(new - pitch)) / jnp.max(jnp.abs(pitch)))
        it += 1
        if change < settings.alignment_tolerance:
            break
        if it >= settings.alignment_max_iterations:
            converged = False
            break
        pitch = jnp.asarray(mixer.step(pitch, new))
    prop = model.propeller
    va = j * conditions.shaft_speed_rps * prop.diameter_m
    circ = flow.wake_jump / (2.0 * jnp.pi * prop.radius_m * jnp.where(va > 0, va, 1.0))
    return OpenWaterPoint(j, forces, flow, pitch, circ, model.strips.radius_m,
                          jnp.asarray(converged), jnp.asarray(it), wake_nodes)


class AndersonMixing:
    """Stateful wrapper of :func:`diffprop.bem.anderson.anderson_step` for concrete loops:
    ``x_next = mixer.step(x, G(x))`` (numpy in, numpy out)."""

    def __init__(self, relaxation: float = 0.5, memory: int = 5):
        self.relaxation, self.memory, self.state = float(relaxation), int(memory), None

    def step(self, x, g):
        x, g = jnp.asarray(x, float), jnp.asarray(g, float)
        if self.state is None:
            self.state = anderson_start(x.size, self.memory)
        out, self.state = anderson_step(self.state, x, g, self.relaxation, memory=self.memory)
        return np.asarray(out)


# the per-iteration helpers of the alignment loop, compiled once (op-by-op they cost about 9 ms
# of the ~80 ms of an iteration on the default mesh, where the numpy pair search dominates)
_wake_nodes_jit = jax.jit(wake_nodes_for)
_aligned_wake_pitch_jit = jax.jit(aligned_wake_pitch)

_WAKE_LIST_SIZES: dict = {}


def wake_list_covers(listed_nodes, wake_nodes, *, far_factor=influence.FAR_FACTOR,
                     margin=influence.NEAR_LIST_MARGIN) -> bool:
    """Whether the wake pair list built for the sheet ``listed_nodes`` still holds every pair
    the sheet ``wake_nodes`` needs (concrete numpy; both (NW + 1, MC + 1, 3), body fixed).

    The list holds the pairs with |x - c| < f (1 + m) d (f = far_factor, m = margin, d the
    panel diameter at build time). If no corner of a panel moved by more than delta, its
    centroid moved by about delta and its diameter by at most 2 delta, so a pair left out is
    still at |x - c'| >= f (1 + m) d - delta >= f d' as long as delta <= f m d / (1 + 2 f);
    the test asks for half of that. The alignment iterations' last steps move the sheet by
    far less, so their list is reused (the numpy pair search is about half an iteration).
    """
    a, b = np.asarray(listed_nodes), np.asarray(wake_nodes)
    if a.shape != b.shape:
        return False
    move = np.linalg.norm(b - a, axis=-1)
    corner_move = np.max([move[:-1, :-1], move[1:, :-1], move[1:, 1:], move[:-1, 1:]], axis=0)
    corners = np.stack([a[:-1, :-1], a[1:, :-1], a[1:, 1:], a[:-1, 1:]], axis=-2)
    diameter = influence.panel_diameters(corners.reshape(-1, 4, 3)).reshape(corner_move.shape)
    limit = 0.5 * far_factor * margin / (1.0 + 2.0 * far_factor) * diameter
    return bool(np.all(corner_move <= limit))


def _wake_near(model, wake_nodes):
    """Wake pair list padded to a size kept per mesh shape (one compiled program per mesh)."""
    body = bem_body(model.mesh, wake_nodes)
    key = (wake_nodes.shape, model.mesh.blade_nodes.shape, model.mesh.hub_nodes.shape)
    size = _WAKE_LIST_SIZES.get(key)
    try:
        pairs = solver.wake_near_pairs(body, size)
    except ValueError:          # more pairs than the kept size: grow it (one recompile)
        pairs, size = solver.wake_near_pairs(body, None), None
    if size is None:
        _WAKE_LIST_SIZES[key] = solver.pair_list_size(pairs)
        pairs = solver.wake_near_pairs(body, _WAKE_LIST_SIZES[key])
    return pairs


@pytree_dataclass
class OpenWaterCurve:
    advance_ratio: np.ndarray
    thrust_coefficient: np.ndarray
    torque_coefficient: np.ndarray
    efficiency: np.ndarray
    thrust_coefficient_inviscid: np.ndarray
    torque_coefficient_inviscid: np.ndarray
    kutta_converged: np.ndarray
    wake_converged: np.ndarray
    points: tuple


def open_water(propeller: Propeller, advance_ratios, *, conditions=None, settings=None,
               mesh_options=None, model: OpenWaterModel | None = None) -> OpenWaterCurve:
    """KT, KQ, eta (viscous-corrected and inviscid) at each advance ratio."""
    model = model or prepare(propeller, mesh_options)
    points, pitch = [], None
    for j in advance_ratios:
        p = solve_point(model, j, conditions, settings, initial_wake_pitch=pitch)
        pitch = p.wake_pitch_m if (settings or SolverSettings()).wake_pitch == "aligned" else None
        points.append(p)
    col = lambda f: np.array([float(f(p)) for p in points])
    return OpenWaterCurve(
        advance_ratio=np.asarray(advance_ratios, float),
        thrust_coefficient=col(lambda p: p.forces.thrust_coefficient),
        torque_coefficient=col(lambda p: p.forces.torque_coefficient),
        efficiency=col(lambda p: p.forces.efficiency),
        thrust_coefficient_inviscid=col(lambda p: p.forces.thrust_coefficient_inviscid),
        torque_coefficient_inviscid=col(lambda p: p.forces.torque_coefficient_inviscid),
        kutta_converged=np.array([bool(p.flow.kutta_converged) for p in points]),
        wake_converged=np.array([bool(p.wake_converged) for p in points]),
        points=tuple(points),
    )
