"""Key-blade steady solve in the circumferential-mean effective wake (issue 28, item 2).

    model = openwater.prepare(propeller, mesh_options)          # the same model as open water
    inflow = radial_inflow(r_m, vx_m_s, vt_m_s)                  # circumferential means
    point = solve_in_wake(model, inflow, shaft_speed_rps=8.0, conditions=..., settings=...)
    point.forces.thrust_N, point.forces.thrust_coefficient, point.wake_converged

The open-water solver (``diffprop.bem.openwater``) with the uniform V_A replaced by an
axisymmetric inflow v_x(r), v_t(r) (:class:`~diffprop.bem.kinematics.RadialInflow`; the
tangential sign convention, the wake table's "positive clockwise seen from aft", and its
mapping to the solver frame are in ``diffprop.bem.kinematics``). Every use of V_A becomes the
local inflow:

* body boundary condition: d phi / d n = -V_in . n with V_in = v_x(r) e_x - v_t(r) e_theta
  - Omega x x at each panel centroid (``kinematics.radial_inflow_velocity``);
* pressure: the standard quasi-steady BEM treatment of an effective wake that varies with
  radius, p - p_inf = rho/2 (|V_in|^2 - |V|^2) with the LOCAL V_in at each panel (Hsin 1990,
  MIT PhD thesis, ch. 2: the perturbation potential in the effective inflow, Bernoulli's
  equation in the blade-fixed frame; Kerwin & Lee 1978, SNAME Trans. 86, for the effective
  wake as the inflow). The inflow is rotational only in that it varies with r: Bernoulli is
  applied along each stream tube of the undisturbed inflow, whose total head differs between
  radii but drops out of p - p_inf at a panel, where p_inf is the undisturbed static pressure
  at that radius (hydrostatics is added by the cavitation number, ``cavitation.sigma_local``);
* section speed for friction and Reynolds number: V_R(r)^2 = v_x(r)^2 + V_T(r)^2,
  V_T = omega r - rotation v_t(r) (``openwater.section_speed``);
* wake pitch: the undisturbed sheet's 2 pi r v_x / V_T and the aligned sheet's lifting-line
  relations with v_x(r), V_T(r) in place of V_A, omega r (``openwater.aligned_wake_pitch``).

Coefficients (the behind-hull values, written out):

    V_A  = int_{r_h}^{R} v_x r dr / int_{r_h}^{R} r dr      (volumetric mean over hub..tip)
    J    = V_A / (n D),   KT = T / (rho n^2 D^4),   KQ = Q / (rho n^2 D^5),
    eta_B = J KT / (2 pi KQ)                               (the behind efficiency)

With a uniform inflow the path reproduces open water (tests/test_behind_solve.py, 1e-10);
open water itself (``inflow`` None) is unchanged.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from diffprop._pytree import pytree_dataclass
from diffprop.bem import openwater as ow
from diffprop.bem import solver
from diffprop.bem.forces import PropellerForces
from diffprop.bem.kinematics import (  # noqa: F401  (re-exported: the behind-hull inflow API)
    RadialInflow,
    check_inflow_covers,
    mean_axial_speed,
    radial_inflow,
    relative_tangential_speed,
    uniform_inflow,
)


@pytree_dataclass
class BehindConditions(ow.OpenWaterConditions):
    """Open-water conditions (every field of ``OpenWaterConditions``: shaft speed n, density,
    viscosity, friction line, ...) plus the radial ``inflow`` that replaces V_A = J n D.
    ``inflow`` None is open water."""

    inflow: RadialInflow | None = None


def behind_conditions(inflow: RadialInflow, shaft_speed_rps,
                      conditions: ow.OpenWaterConditions | None = None) -> BehindConditions:
    """:class:`BehindConditions` from open-water ``conditions`` (default
    ``OpenWaterConditions()``), with their shaft speed replaced by ``shaft_speed_rps``
    (traceable) and the ``inflow`` added."""
    conditions = conditions or ow.OpenWaterConditions()
    fields = {f: getattr(conditions, f) for f in conditions.__dataclass_fields__}
    fields.pop("inflow", None)
    fields["shaft_speed_rps"] = shaft_speed_rps
    return BehindConditions(**fields, inflow=inflow)


def hub_tip_radii(propeller):
    """(r_h, R) of the blade, m: the range of the volumetric mean."""
    return propeller.hub_radius_ratio * propeller.radius_m, propeller.radius_m


def behind_advance_ratio(propeller, inflow: RadialInflow, shaft_speed_rps):
    """J = V_A / (n D) with V_A the volumetric mean of v_x over hub..tip
    (``kinematics.mean_axial_speed``); traceable."""
    va = mean_axial_speed(inflow, *hub_tip_radii(propeller))
    return va / (shaft_speed_rps * propeller.diameter_m)


@pytree_dataclass
class BehindPoint:
    """One operating point behind the hull (key blade, circumferential-mean wake).

    advance_ratio               J = V_A / (n D), V_A the volumetric mean of v_x (hub..tip)
    mean_axial_speed_m_s        V_A
    shaft_speed_rps             n
    forces                      thrust_N, torque_Nm, KT, KQ, efficiency = eta_B (behind),
                                their inviscid parts, hub KT (``forces.PropellerForces``)
    flow                        the flow solution; ``flow.pressure`` is p - p_inf (Pa) with
                                the local inflow, ``flow.kutta_converged`` its flag
    wake_pitch_m                (2, MC+1) near / ultimate pitch at the trailing-edge nodes
    circulation                 Gamma / (2 pi R V_A) per strip
    strip_radius_m              strip centre radii (MC,)
    section_speed_m_s           V_R per strip, V_R^2 = v_x^2 + (omega r - rotation v_t)^2
    pressure_coefficient_local  (2NC, MC) Cp = (p - p_inf) / (0.5 rho V_R(r)^2) on the key
                                blade (rows as the blade panels: face TE -> LE -> back TE)
    wake_converged, wake_iterations, wake_nodes   the alignment's flag, count and sheet
    """

    advance_ratio: jnp.ndarray
    mean_axial_speed_m_s: jnp.ndarray
    shaft_speed_rps: jnp.ndarray
    forces: PropellerForces
    flow: solver.FlowSolution
    wake_pitch_m: jnp.ndarray
    circulation: jnp.ndarray
    strip_radius_m: jnp.ndarray
    section_speed_m_s: jnp.ndarray
    pressure_coefficient_local: jnp.ndarray
    wake_converged: jnp.ndarray
    wake_iterations: jnp.ndarray
    wake_nodes: jnp.ndarray


def local_pressure_coefficient(model: ow.OpenWaterModel, flow: solver.FlowSolution,
                               conditions: BehindConditions):
    """(Cp (2NC, MC), V_R (MC,)): Cp = (p - p_inf) / (0.5 rho V_R(r)^2) on the key blade's
    panels with each strip's section speed V_R (``openwater.section_speed``, local inflow)."""
    mesh = model.mesh
    nc, mc = mesh.chordwise_panels, mesh.radial_panels
    vr = ow.section_speed(model, None, conditions)
    cp = flow.pressure[: 2 * nc * mc].reshape(2 * nc, mc) / (
        0.5 * conditions.density_kg_m3 * vr**2)[None, :]
    return cp, vr


def _aligned_pitch(model, flow, conditions, floor):
    return ow.aligned_wake_pitch(model, flow, None, conditions.shaft_speed_rps, floor,
                                 inflow=conditions.inflow)


def _fixed_pitch(model, conditions, settings):
    """The sheet's pitch where it is not aligned (and the alignment's start): the local
    inflow's undisturbed pitch with its floor, or the blade's ("geometric")."""
    return ow.fixed_wake_pitch(model, None, settings, inflow=conditions.inflow,
                               shaft_speed_rps=conditions.shaft_speed_rps)


_aligned_pitch_jit = jax.jit(_aligned_pitch, static_argnames=("floor",))
_fixed_pitch_jit = jax.jit(_fixed_pitch, static_argnames=("settings",))
_local_cp_jit = jax.jit(local_pressure_coefficient)
_advance_ratio_jit = jax.jit(behind_advance_ratio)


def solve_in_wake(model: ow.OpenWaterModel, inflow: RadialInflow, shaft_speed_rps: float,
                  conditions: ow.OpenWaterConditions | None = None,
                  settings: ow.SolverSettings | None = None,
                  initial_wake_pitch=None) -> BehindPoint:
    """Solve the key blade in the radial ``inflow`` at ``shaft_speed_rps`` (concrete driver).

    ``model`` is the open-water model (``openwater.prepare``): the body matrices and their LU
    do not depend on the inflow. ``conditions``: water and friction (their shaft speed is
    replaced by ``shaft_speed_rps``). The wake alignment is the open-water fixed point
    (Anderson-accelerated, ``settings.alignment_*``) in the local inflow; its convergence flag
    is ``point.wake_converged``, the Kutta iteration's ``point.flow.kutta_converged``.
    ``ValueError`` (one line) where the inflow's radii do not cover the blade's hub..tip or
    the shaft speed is not positive.
    """
    settings = settings or ow.SolverSettings()
    n = float(shaft_speed_rps)
    if not n > 0.0:
        raise ValueError(f"shaft_speed_rps must be > 0, got {shaft_speed_rps!r}")
    prop = model.propeller
    check_inflow_covers(inflow, *hub_tip_radii(prop))
    cond = behind_conditions(inflow, jnp.asarray(n), conditions)
    j = _advance_ratio_jit(prop, inflow, cond.shaft_speed_rps)
    floor = settings.wake_pitch_floor
    pitch = (initial_wake_pitch if initial_wake_pitch is not None
             else _fixed_pitch_jit(model, cond, settings=settings))
    kw = dict(kutta=settings.kutta, tolerance=settings.kutta_tolerance,
              max_iterations=settings.kutta_max_iterations, friction=settings.friction)
    converged, it = True, 0
    mixer = ow.AndersonMixing(settings.alignment_relaxation, settings.alignment_memory)
    near_w, listed_nodes = None, None
    while True:
        wake_nodes = ow._wake_nodes_jit(model, pitch)
        if near_w is None or not ow.wake_list_covers(listed_nodes, wake_nodes):
            near_w, listed_nodes = ow._wake_near(model, wake_nodes), wake_nodes
        flow, forces = ow._solve_with_wake(model, wake_nodes, near_w, j, cond, **kw)
        if settings.wake_pitch != "aligned":
            break
        new = _aligned_pitch_jit(model, flow, cond, floor=floor)
        change = float(jnp.max(jnp.abs(new - pitch)) / jnp.max(jnp.abs(pitch)))
        it += 1
        if change < settings.alignment_tolerance:
            break
        if it >= settings.alignment_max_iterations:
            converged = False
            break
        pitch = jnp.asarray(mixer.step(pitch, new))
    va = j * n * prop.diameter_m
    circ = flow.wake_jump / (2.0 * jnp.pi * prop.radius_m * va)
    cp, vr = _local_cp_jit(model, flow, cond)
    return BehindPoint(j, va, jnp.asarray(n), forces, flow, pitch, circ,
                       model.strips.radius_m, vr, cp, jnp.asarray(converged),
                       jnp.asarray(it), wake_nodes)


__all__ = ["BehindConditions", "BehindPoint", "RadialInflow", "behind_advance_ratio",
           "behind_conditions", "check_inflow_covers", "local_pressure_coefficient",
           "mean_axial_speed", "radial_inflow", "solve_in_wake", "uniform_inflow"]
