"""Gradient-based design of a propeller in several powering conditions at once (issue 29).

**Variables**: the B-spline control offsets of the design space
(:mod:`diffprop.design.parameterisation`: pitch, skew, chord, camber, thickness families, at most
8 control points each), scaled to O(1) for the optimiser: z = x / s with s the half-width of
each variable's bounds (so every z lies in a box of width 2 around its start).

**Objective**: sum_c w_c PD_c(x) / PD_c(x0), the baseline PD_c(x0) computed by the same model
(the key-blade steady solve in the condition's circumferential-mean effective wake,
:func:`diffprop.design.evaluate.behind_function`, inside
:func:`diffprop.powering.function.powering_function`).

**Thrust**: not a constraint of the optimiser. Each condition's shaft speed is the root
n*(x) of T(x, n) = R_T / (1 - t) found inside ``powering_function`` to |T/T_req - 1| < 1e-10 and
differentiated implicitly; every iterate, accepted or trial, therefore delivers the required
thrust to 1e-10 (an equality constraint would hold only at the optimum, to the optimiser's
tolerance, and would add one variable and one multiplier per condition).

**Constraints** g_i(x) >= 0, all dimensionless (N = number of strips):

* cavitation, per condition: the sheet-inception criterion -Cp_min(r) <= sigma_l(r, theta) /
  (1 + margin) written as m(r, theta) = 1 + (1 + margin) Cp_min,local(r) / sigma_l(r, theta)
  >= 0 (Cp_min,local: KS soft minimum over the section of Cp on 0.5 rho V_R(r)^2, sharpness
  200, from ``behind_function``; sigma_l: the local cavitation number at the blade angle,
  static head h - r cos theta, ``diffprop.bem.cavitation.sigma_local``). The worst angle is an
  exact minimum over the 72 angles (in the mean-wake model it is always theta = 0, 12 o'clock,
  so the minimum is smooth); over the strips it is the Kreisselmeier-Steinhauser soft minimum
  KS_rho(m) = m_min - (1/rho) log sum_r exp(-rho (m_r - m_min)) with rho = ``ks_rho`` (default
  100). KS is conservative: 0 <= min - KS <= log(N) / rho (0.032 for N = 24 strips at
  rho = 100); the actual bias is reported in result.json. Tip-vortex and hub-vortex
  cavitation are outside a panel model and not constrained.
* thickness: t/D(r_k) / t_min,k - 1 >= 0 at the case's radii (default 0.25R, 0.6R and the tip,
  t/D >= 0.003 at the tip);
* skew extent: 1 - (max skew - min skew) / skew_extent_max_deg >= 0 (default 50 deg);
* blade overlap at the root (first table station r_0): 1 - (c cos(phi) / r_0) / (2 pi / Z - gap)
  >= 0, phi = atan(P / (2 pi r_0)), gap = ``root_gap_deg``. HSP-5 violates it (its chords give
  EAR 0.99, ERRATA 7): the baseline is infeasible there;
* second differences of the control offsets of every family:
  1 -+ (a_{i-1} - 2 a_i + a_{i+1}) / kappa_f >= 0.

Reported, not constrained: the Taylor cantilever root stress (:func:`taylor_root_stress`) and
Keller's minimum expanded area ratio (:func:`keller_area_ratio`).

**Optimiser**: :mod:`diffprop.design.optimize_al` (augmented Lagrangian, L-BFGS inner steps,
projection on the bounds). Admissibility of every trial: ``check_design`` (bounds, positive
pitch, chord, thickness), the built mesh passes ``geometry.mesh.check_mesh`` (no folds), every
output finite, the shaft-speed root, the wake alignment and the Kutta condition converged; a
trial that fails is an :class:`~diffprop.design.optimize_al.Inadmissible` step (halved).

The panel model's pair lists and reference wake are fixed at the start x0 (rebuilt only by a
new run): the same functions serve a resumed run, so a resume is bit-identical to an
uninterrupted run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from diffprop.bem import openwater as ow
from diffprop.bem.cavitation import CavitationConditions
from diffprop.design import optimize_al as al
from diffprop.design.evaluate import behind_function
from diffprop.design.parameterisation import (
    bounds as space_bounds,
)
from diffprop.design.parameterisation import (
    check_design,
    make_design_space,
    to_propeller,
    unflatten,
)
from diffprop.errors import CaseError
from diffprop.geometry.mesh import build_mesh, check_mesh
from diffprop.geometry.radial import has_zero_tip_chord, interpolate_fields
from diffprop.powering.function import powering_function, slope_from_history

#: Taylor cantilever defaults (Carlton 2012, *Marine Propellers and Propulsion*, ch. 19): the
#: loading centroids of thrust and torque at 0.7 R and 0.66 R, the root section at 0.25 R
TAYLOR_THRUST_CENTROID_R = 0.70
TAYLOR_TORQUE_CENTROID_R = 0.66
TAYLOR_ROOT_R = 0.25
#: section modulus of a NACA 66-type section about its chord line, W = 0.095 c t^2
SECTION_MODULUS_FACTOR = 0.095
GRAVITY_M_S2 = 9.80665


@dataclass(frozen=True)
class OptimizeSettings:
    """The ``[optimize]`` section (:mod:`diffprop.io.optimize_case` parses and checks it)."""

    families: tuple = ("pitch", "skew", "chord", "camber", "thickness")
    control_points: int = 5
    bounds: dict = field(default_factory=dict)          # family -> (lower, upper)
    max_iter: int = 20
    margin: float = 0.15
    weights: dict = field(default_factory=dict)         # condition -> weight (sum 1)
    ks_rho: float = 100.0
    thickness_r_R: tuple = (0.25, 0.6, 1.0)
    thickness_min_t_D: tuple = (0.0347, 0.0187, 0.003)
    skew_extent_max_deg: float = 50.0
    root_gap_deg: float = 2.0
    second_difference_max: dict = field(default_factory=dict)   # family -> kappa
    kkt_tol: float = 1e-4
    step_tol: float = 1e-6
    max_step: float = 0.25
    seed: int = 0
    allowable_stress_MPa: float = 40.0
    safety_factor: float = 1.5

    def al_settings(self, max_iter: int | None = None) -> al.ALSettings:
        return al.ALSettings(max_iter=self.max_iter if max_iter is None else int(max_iter),
                             kkt_tol=self.kkt_tol, step_tol=self.step_tol,
                             max_step=self.max_step)


DEFAULT_SECOND_DIFFERENCE = {"pitch": 0.05, "skew": 6.0, "chord": 0.1, "camber": 0.01,
                             "rake": 0.02, "thickness": 0.1}


# ---- geometric constraints (traced) ----------------------------------------------------------

def ks_min(v, rho):
    """Kreisselmeier-Steinhauser soft minimum, 0 <= min(v) - KS <= log(v.size) / rho."""
    v = jnp.ravel(v)
    shift = jax.lax.stop_gradient(jnp.min(v))
    return shift - jnp.log(jnp.sum(jnp.exp(-rho * (v - shift)))) / rho


def cavitation_constraint(out: dict, margin, rho):
    """(KS over strips, hard minimum) of m(r) = min_theta [1 + (1 + margin) Cp_min(r) / sigma_l]
    from ``behind_function``'s (prefixed ``behind/``) outputs."""
    sigma = out["behind/sigma_local"]                     # (MC, N)
    cp = out["behind/Cp_min_local_soft"]                  # (MC,)
    m = 1.0 + (1.0 + margin) * cp[:, None] / sigma
    per_strip = jnp.min(m, axis=1)
    return ks_min(per_strip, rho), jnp.min(per_strip)


def geometric_constraint_names(space, opt: OptimizeSettings) -> list[str]:
    names = [f"thickness_t_D_{r:g}R" for r in opt.thickness_r_R]
    names += ["skew_extent", "root_overlap"]
    for f, n in zip(space.families, space.sizes, strict=True):
        for i in range(1, n - 1):
            names += [f"second_difference_{f}_{i}_upper", f"second_difference_{f}_{i}_lower"]
    return names


def geometric_constraints(space, x, opt_arrays: dict, zero_tip: bool):
    """g >= 0 of thickness, skew extent, root overlap and second differences (traced)."""
    prop = to_propeller(space, x)
    tab = prop.table
    t = interpolate_fields(tab, opt_arrays["thickness_r_R"], ("t_D",),
                           zero_tip_chord=zero_tip)["t_D"]
    g = [t / opt_arrays["thickness_min_t_D"] - 1.0]
    extent = jnp.max(tab.skew_deg) - jnp.min(tab.skew_deg)
    g.append(jnp.atleast_1d(1.0 - extent / opt_arrays["skew_extent_max_deg"]))
    g.append(jnp.atleast_1d(1.0 - root_angular_extent(prop) / opt_arrays["root_allowed_rad"]))
    offs = unflatten(space, x)
    for f in space.families:
        a = offs[f]
        if a.shape[0] >= 3:
            d2 = (a[:-2] - 2.0 * a[1:-1] + a[2:]) / opt_arrays["kappa"][f]
            g.append(jnp.stack([1.0 - d2, 1.0 + d2], axis=1).ravel())
    return jnp.concatenate(g)


def root_angular_extent(prop):
    """c cos(phi) / r at the first table station (rad): the blade's angular extent there."""
    tab = prop.table
    r = tab.r_R[0] * prop.radius_m
    c = tab.c_D[0] * prop.diameter_m
    phi = jnp.arctan(tab.P_D[0] * prop.diameter_m / (2.0 * jnp.pi * r))
    return c * jnp.cos(phi) / r


def keller_area_ratio(thrust_N, shaft_depth_m, blades, diameter_m, *, density_kg_m3,
                      atmospheric_pressure_Pa, vapour_pressure_Pa, k=0.2):
    """Keller's minimum expanded area ratio (Carlton 2012, ch. 9):
    A_E/A_0 = (1.3 + 0.3 Z) T / ((p_0 + rho g h - p_v) D^2) + K, K = 0.2 for a single screw."""
    p = atmospheric_pressure_Pa + density_kg_m3 * GRAVITY_M_S2 * shaft_depth_m - vapour_pressure_Pa
    return (1.3 + 0.3 * blades) * thrust_N / (p * diameter_m**2) + k


def taylor_root_stress(prop, thrust_N, torque_Nm) -> float:
    """Taylor's cantilever estimate of the root bending stress (Pa), Carlton 2012 ch. 19:
    sigma = (M_T cos phi + M_Q sin phi) / W at r_0 = 0.25 R with
    M_T = (T / Z)(r_T - r_0), M_Q = (Q / Z)(r_Q - r_0) / r_Q, r_T = 0.7 R, r_Q = 0.66 R,
    phi the pitch angle at r_0 and W = 0.095 c t^2 (NACA 66-type section modulus). Concrete."""
    R = float(prop.radius_m)
    z = prop.blades
    zero_tip = has_zero_tip_chord(prop.table)
    vals = interpolate_fields(prop.table, jnp.array([TAYLOR_ROOT_R]), ("c_D", "t_D", "P_D"),
                              zero_tip_chord=zero_tip)
    d = float(prop.diameter_m)
    c, t, p = (float(vals[k][0]) * d for k in ("c_D", "t_D", "P_D"))
    r0, rt, rq = TAYLOR_ROOT_R * R, TAYLOR_THRUST_CENTROID_R * R, TAYLOR_TORQUE_CENTROID_R * R
    phi = math.atan(p / (2.0 * math.pi * r0))
    m_t = thrust_N / z * (rt - r0)
    m_q = torque_Nm / z * (rq - r0) / rq
    return (m_t * math.cos(phi) + m_q * math.sin(phi)) / (SECTION_MODULUS_FACTOR * c * t * t)


# ---- per-condition merit (traced) ------------------------------------------------------------

@partial(jax.jit, static_argnames=())
def _condition_value_and_grad(g, x, lam, mu, weight, pd_ref, margin, rho):
    def merit(x):
        out = g(x)
        f = weight * out["PD_W"] / pd_ref
        cav, cav_min = cavitation_constraint(out, margin, rho)
        aux = dict(f=f, cavitation=cav, cavitation_min=cav_min, PD_W=out["PD_W"],
                   eta_B=out["eta_B"], rpm=out["rpm"], KT=out["KT"], KQ=out["KQ"], J=out["J"],
                   thrust_N=out["thrust_N"], torque_Nm=out["torque_Nm"],
                   thrust_residual=out["thrust_residual"],
                   root_converged=out["root_converged"],
                   wake_converged=out["behind/wake_converged"],
                   kutta_converged=out["behind/kutta_converged"],
                   shaft_speed_rps=out["shaft_speed_rps"], eta_D=out["eta_D"],
                   eta_H=out["eta_H"], cp_min_local=out["behind/Cp_min_local_soft"],
                   sigma_top=jnp.min(out["behind/sigma_local"], axis=1))
        return f + al.psi(cav, lam, mu), aux

    return jax.value_and_grad(merit, has_aux=True)(x)


@partial(jax.jit, static_argnames=("zero_tip",))
def _geometry_value_and_grad(space, x, lam, mu, arrays, zero_tip):
    def merit(x):
        g = geometric_constraints(space, x, arrays, zero_tip)
        return jnp.sum(al.psi(g, lam, mu)), g

    return jax.value_and_grad(merit, has_aux=True)(x)


@partial(jax.jit, static_argnames=("zero_tip",))
def _geometry(space, x, arrays, zero_tip):
    return geometric_constraints(space, x, arrays, zero_tip)


def condition_outputs(c, x, opt: OptimizeSettings) -> dict:
    """The model outputs of condition ``c`` at x (through the value-and-gradient function, so
    no second compile; concrete numpy)."""
    (_, aux), _ = _condition_value_and_grad(
        c.powering, jnp.asarray(x), jnp.asarray(0.0), jnp.asarray(1.0), jnp.asarray(c.weight),
        jnp.asarray(c.pd_ref_W), jnp.asarray(opt.margin), jnp.asarray(opt.ks_rho))
    return {k: np.asarray(v) for k, v in aux.items()}


# ---- the problem -----------------------------------------------------------------------------

@dataclass
class ConditionModel:
    """One powering condition of the design problem."""

    name: str
    weight: float
    powering: object                 # PoweringFunction
    pd_ref_W: float
    cavitation: CavitationConditions
    speed_m_s: float
    wake_fraction: float
    thrust_deduction: float
    eta_M: float
    resistance_N: float
    required_thrust_N: float
    baseline_row: object = None      # the concrete powering row of the start (PoweringRow)
    case_condition: object = None    # the case's PoweringCondition


class DesignProblem:
    """The design problem in the scaled variables z (the ``problem`` of ``optimize_al.run``)."""

    def __init__(self, space, conditions: list[ConditionModel], opt: OptimizeSettings,
                 mesh_options, density_kg_m3: float, vapour_pressure_Pa: float):
        self.space, self.conditions, self.opt = space, conditions, opt
        self.mesh_options = mesh_options
        self.density_kg_m3, self.vapour_pressure_Pa = density_kg_m3, vapour_pressure_Pa
        lo, hi = space_bounds(space)
        self.scale = 0.5 * (hi - lo)
        self.lower, self.upper = lo / self.scale, hi / self.scale
        self.zero_tip = has_zero_tip_chord(space.base.table)
        z_ = jnp.asarray
        self.arrays = dict(
            thickness_r_R=z_(np.asarray(opt.thickness_r_R, float)),
            thickness_min_t_D=z_(np.asarray(opt.thickness_min_t_D, float)),
            skew_extent_max_deg=z_(float(opt.skew_extent_max_deg)),
            root_allowed_rad=z_(2.0 * math.pi / space.base.blades
                                - math.radians(opt.root_gap_deg)),
            kappa={f: z_(float({**DEFAULT_SECOND_DIFFERENCE,
                                **opt.second_difference_max}[f])) for f in space.families})
        self.geometry_names = geometric_constraint_names(space, opt)
        self.constraint_names = [f"cavitation_{c.name}" for c in conditions] + self.geometry_names
        self.n_constraints = len(self.constraint_names)
        self.n_variables = space.size
        self.z0 = np.zeros(space.size)

    def x_of(self, z):
        return np.asarray(z, float) * self.scale

    def z_of(self, x):
        return np.asarray(x, float) / self.scale

    def admissible(self, x) -> None:
        """Raise Inadmissible unless x passes check_design and its mesh check_mesh."""
        try:
            check_design(self.space, x)
            prop = to_propeller(self.space, jnp.asarray(x))
            check_mesh(build_mesh(prop, ow.resolve_options(prop, self.mesh_options)),
                       "<design>")
        except CaseError as exc:
            raise al.Inadmissible(str(exc)) from exc

    def evaluate(self, z, lam, mu) -> al.Evaluation:
        x = self.x_of(z)
        self.admissible(x)
        xj = jnp.asarray(x)
        nc = len(self.conditions)
        f, merit = 0.0, 0.0
        grad = np.zeros_like(x)
        g = np.zeros(self.n_constraints)
        info = {}
        margin, rho = jnp.asarray(self.opt.margin), jnp.asarray(self.opt.ks_rho)
        for k, c in enumerate(self.conditions):
            (m, aux), gr = _condition_value_and_grad(
                c.powering, xj, jnp.asarray(lam[k]), jnp.asarray(mu), jnp.asarray(c.weight),
                jnp.asarray(c.pd_ref_W), margin, rho)
            aux = {kk: np.asarray(v) for kk, v in aux.items()}
            ok = bool(aux["root_converged"]) and bool(aux["wake_converged"]) and bool(
                aux["kutta_converged"])
            if not ok:
                raise al.Inadmissible(f"{c.name}: a panel solve or the shaft-speed root did "
                                      "not converge")
            f += float(aux["f"])
            merit += float(m)
            grad += np.asarray(gr)
            g[k] = float(aux["cavitation"])
            for key in ("PD_W", "eta_B", "rpm", "KT", "KQ", "cavitation_min",
                        "thrust_residual"):
                info[f"{c.name}/{key}"] = float(aux[key])
        (mg, gg), grg = _geometry_value_and_grad(self.space, xj, jnp.asarray(lam[nc:]),
                                                 jnp.asarray(mu), self.arrays, self.zero_tip)
        merit += float(mg)
        grad += np.asarray(grg)
        g[nc:] = np.asarray(gg)
        # chain rule to z: d/dz = s d/dx
        return al.Evaluation(f=f, g=g, merit=merit, grad=grad * self.scale, info=info)

    def geometry(self, x) -> np.ndarray:
        return np.asarray(_geometry(self.space, jnp.asarray(x), self.arrays, self.zero_tip))

    def details(self, x) -> dict:
        """Per condition every output (concrete), the constraint values and the reports."""
        xj = jnp.asarray(x)
        out = {"conditions": {}, "constraints": {}}
        nc = len(self.conditions)
        prop = to_propeller(self.space, xj)
        g = np.zeros(self.n_constraints)
        for k, c in enumerate(self.conditions):
            o = condition_outputs(c, xj, self.opt)
            cav, cav_min = o["cavitation"], o["cavitation_min"]
            g[k] = float(cav)
            thrust, torque = float(o["thrust_N"]), float(o["torque_Nm"])
            out["conditions"][c.name] = dict(
                weight=c.weight, PD_W=float(o["PD_W"]), PD_ratio=float(o["PD_W"]) / c.pd_ref_W,
                PD_ref_W=c.pd_ref_W, eta_B=float(o["eta_B"]), eta_D=float(o["eta_D"]),
                eta_H=float(o["eta_H"]), rpm=float(o["rpm"]), KT=float(o["KT"]),
                KQ=float(o["KQ"]), J=float(o["J"]), thrust_N=thrust, torque_Nm=torque,
                required_thrust_N=c.required_thrust_N,
                thrust_residual=float(o["thrust_residual"]),
                root_converged=bool(o["root_converged"]),
                wake_converged=bool(o["wake_converged"]),
                kutta_converged=bool(o["kutta_converged"]),
                cavitation_margin_ks=float(cav), cavitation_margin_min=float(cav_min),
                ks_bias=float(cav_min) - float(cav),
                keller_area_ratio=float(keller_area_ratio(
                    thrust, c.cavitation.shaft_depth_m, prop.blades, float(prop.diameter_m),
                    density_kg_m3=self.density_kg_m3,
                    atmospheric_pressure_Pa=c.cavitation.atmospheric_pressure_Pa,
                    vapour_pressure_Pa=self.vapour_pressure_Pa)),
                taylor_root_stress_MPa=taylor_root_stress(prop, thrust, torque) * 1e-6,
                cp_min_local=np.asarray(o["cp_min_local"]).tolist(),
                sigma_top=np.asarray(o["sigma_top"]).tolist())
        g[nc:] = self.geometry(x)
        for name, v in zip(self.constraint_names, g, strict=True):
            out["constraints"][name] = dict(margin=float(v), satisfied=bool(v >= 0.0))
        from diffprop.geometry.derived import expanded_area_ratio
        out["expanded_area_ratio"] = float(expanded_area_ratio(prop))
        out["objective"] = float(sum(d["weight"] * d["PD_ratio"]
                                     for d in out["conditions"].values()))
        out["root_angular_extent_rad"] = float(root_angular_extent(prop))
        out["root_allowed_rad"] = float(self.arrays["root_allowed_rad"])
        return out


def build_conditions(space, powering_case, opt: OptimizeSettings, mesh_options, water, settings,
                     *, progress=None) -> list[ConditionModel]:
    """One :class:`ConditionModel` per condition with a weight: the concrete powering row of
    the base design (``powering.table.solve_row``: shaft speed, slope) fixes the reference of
    ``behind_function`` and the secant's start; PD_ref = the traced model's PD at x0."""
    from diffprop.io.behind_case import powering_resistance
    from diffprop.powering.bookkeeping import required_thrust
    from diffprop.powering.table import RowInputs, mean_wake_inflow, solve_row

    say = progress or (lambda text: None)
    prop = space.base
    pc = powering_case
    wp = pc.hull_case.water
    model = ow.prepare(prop, mesh_options)
    out = []
    for cond in pc.conditions:
        if cond.name not in opt.weights:
            continue
        rt = float(powering_resistance(pc, cond, [cond.speed_kn]).total_resistance_N[0])
        cav = CavitationConditions(shaft_depth_m=cond.shaft_depth_m,
                                   atmospheric_pressure_Pa=cond.atmospheric_pressure_Pa,
                                   vapour_pressure_Pa=float(wp.vapour_pressure_Pa))
        inp = RowInputs(condition=cond.name, speed_m_s=cond.speed_m_s, resistance_N=rt,
                        source=cond.resistance_source, thrust_deduction=cond.thrust_deduction,
                        wake_fraction=cond.wake_fraction, eta_M=cond.eta_M, wake=cond.wake,
                        cavitation=cav)
        say(f"{cond.name}: baseline shaft speed")
        row = solve_row(model, inp, water, settings=settings)
        n = row.point.shaft_speed_rps
        inflow = mean_wake_inflow(cond.wake, float(prop.radius_m), cond.speed_m_s)
        say(f"{cond.name}: reference solve")
        f = behind_function(space, inflow, n, mesh_options=mesh_options, conditions=water,
                            settings=settings, cavitation=cav)
        g = powering_function(f, speed_m_s=cond.speed_m_s, resistance_N=rt,
                              thrust_deduction=cond.thrust_deduction,
                              wake_fraction=cond.wake_fraction, eta_M=cond.eta_M,
                              diameter_m=float(prop.diameter_m),
                              density_kg_m3=float(wp.density_kg_m3), shaft_speed_ref=n,
                              slope_ref=slope_from_history(row.shaft.history))
        out.append((cond, rt, cav, row, g))
    # one compiled program for every condition: pad the pair lists to common lengths
    from diffprop._pytree import replace as _replace
    from diffprop.bem import influence

    lb = max(int(c[4].behind.near_body.valid.shape[0]) for c in out)
    lw = max(int(c[4].behind.near_wake.valid.shape[0]) for c in out)
    built, out = out, []
    for cond, rt, cav, row, g in built:
        f = g.behind
        f = _replace(f, near_body=influence.pad_to_length(f.near_body, lb),
                     near_wake=influence.pad_to_length(f.near_wake, lw))
        g = _replace(g, behind=f)
        say(f"{cond.name}: baseline PD (traced model, compiles the gradient once)")
        (_, aux), _ = _condition_value_and_grad(
            g, jnp.zeros(space.size), jnp.asarray(0.0), jnp.asarray(1.0), jnp.asarray(1.0),
            jnp.asarray(1.0), jnp.asarray(opt.margin), jnp.asarray(opt.ks_rho))
        pd_ref = float(aux["PD_W"])
        out.append(ConditionModel(
            name=cond.name, weight=float(opt.weights[cond.name]), powering=g, pd_ref_W=pd_ref,
            cavitation=cav, speed_m_s=cond.speed_m_s, wake_fraction=cond.wake_fraction,
            thrust_deduction=cond.thrust_deduction, eta_M=cond.eta_M, resistance_N=rt,
            required_thrust_N=float(required_thrust(rt, cond.thrust_deduction)),
            baseline_row=row, case_condition=cond))
    return out


def design_space_for(propeller, opt: OptimizeSettings):
    return make_design_space(propeller, opt.families, control_points=opt.control_points,
                             bounds=opt.bounds or None)


__all__ = ["ConditionModel", "DesignProblem", "OptimizeSettings", "build_conditions",
           "cavitation_constraint", "design_space_for", "geometric_constraints",
           "keller_area_ratio", "ks_min", "root_angular_extent", "taylor_root_stress"]
