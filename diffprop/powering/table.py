"""The concrete powering driver: one condition at one speed -> a :class:`PoweringRow`.

For each row (issue 28 item 6):

1. T_req = R_T / (1 - t) from the resistance the caller evaluated (the given curve or the
   estimate: ``diffprop.io.behind_case.powering_resistance``);
2. the inflow: the circumferential mean of the condition's effective wake field times V_S
   (``diffprop.hull.wake_field.circumferential_mean``), a ``RadialInflow``;
3. the shaft speed n with T_behind(n) = T_req: :func:`diffprop.powering.root.bracketed_root`
   on T(n) / T_req - 1 to 1e-10, each evaluation a key-blade solve in the mean wake
   (``diffprop.bem.behind.solve_in_wake``) at that n, warm-started from the last wake pitch;
   the water is the case's full-scale ``[water]``, so the section Reynolds number follows from
   the row's own inflow and n;
4. the thrust identity J_T: the open-water solve at the same n and water
   (``openwater.solve_point``), root-found on KT_ow(J) / KT_behind - 1 to 1e-10;
5. the bookkeeping (:func:`diffprop.powering.bookkeeping.powering_point`);
6. the cavitation margin sigma_local(r, theta) + Cp_min(r) over the key blade's strips and 72
   blade angles at the condition's shaft depth (``diffprop.bem.cavitation``): the key blade's
   steady Cp in the mean wake, on its local V_R, against the local cavitation number of the
   same mean inflow at every angle (only the static head h - r cos theta varies with the
   angle, so the top position decides). The per-angle wake and all blades are the
   ``behind`` command's.

Iterations are concrete here; :mod:`diffprop.powering.function` is the differentiable form.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from diffprop.bem import behind as bh
from diffprop.bem import openwater as ow
from diffprop.bem.cavitation import CavitationConditions, cavitation_margin, sigma_local
from diffprop.hull.wake_field import WakeField, circumferential_mean
from diffprop.powering.bookkeeping import (
    PoweringPoint,
    advance_speed,
    powering_point,
    required_thrust,
)
from diffprop.powering.root import ROOT_RTOL, RootResult, bracketed_root

#: the wake-alignment tolerance of the powering solves (relative pitch change): T(n) must be
#: smooth to well below the root's 1e-10, so the fixed point is converged as the design
#: gradients' (``diffprop.design.evaluate.ALIGNMENT_TOLERANCE``)
ALIGNMENT_TOLERANCE = 1e-12
#: blade angles of the cavitation margin (every 5 deg)
MARGIN_ANGLES = 72


def powering_settings(settings: ow.SolverSettings | None = None) -> ow.SolverSettings:
    """The case's solver settings with the alignment converged to :data:`ALIGNMENT_TOLERANCE`
    (60 iterations at most)."""
    settings = settings or ow.SolverSettings()
    return dataclasses.replace(settings, alignment_tolerance=ALIGNMENT_TOLERANCE,
                               alignment_max_iterations=max(60, settings.alignment_max_iterations))


@dataclass(frozen=True)
class RowInputs:
    """What one powering row needs besides the propeller model.

    condition        name ([conditions.NAME])
    speed_m_s        V_S
    resistance_N     R_T at V_S (from ``source``)
    source           "given" or "estimate" (the resistance source, for the table)
    thrust_deduction t;  wake_fraction w (the wake field's volumetric mean is 1 - w)
    eta_M            eta_shaft eta_gearbox eta_other
    wake             the condition's effective wake field (velocities / V_S)
    cavitation       shaft depth, atmospheric and vapour pressure (None: no margin)
    """

    condition: str
    speed_m_s: float
    resistance_N: float
    source: str
    thrust_deduction: float
    wake_fraction: float
    eta_M: float
    wake: WakeField
    cavitation: CavitationConditions | None = None


@dataclass
class PoweringRow:
    """One solved row: inputs, the bookkeeping (floats), both roots and the solutions."""

    inputs: RowInputs
    point: PoweringPoint
    shaft: RootResult               # n: x = n (rps); residual T / T_req - 1
    identity: RootResult            # J_T: x = J_T; residual KT_ow / KT - 1
    behind: bh.BehindPoint
    open_water: ow.OpenWaterPoint
    margin: float                   # min over strips and angles of sigma_l + Cp_min (NaN: none)
    margin_radius_ratio: float      # where it is: r / R
    margin_angle_deg: float         # blade angle (0 = 12 o'clock, clockwise seen from aft)

    @property
    def converged(self) -> bool:
        return bool(self.shaft.converged and self.identity.converged
                    and bool(self.behind.wake_converged)
                    and bool(self.behind.flow.kutta_converged)
                    and bool(self.open_water.wake_converged)
                    and bool(self.open_water.flow.kutta_converged))


def mean_wake_inflow(field: WakeField, radius_m: float, speed_m_s: float) -> bh.RadialInflow:
    """The circumferential mean of ``field`` (velocities / V_S) times V_S on the field's own
    radii: the axisymmetric inflow of the key-blade solve (``bem.behind``)."""
    r_R = np.asarray(field.radius_ratio, float)
    vx, vt, _ = circumferential_mean(field, r_R)
    return bh.radial_inflow(r_R * float(radius_m), np.asarray(vx) * speed_m_s,
                            np.asarray(vt) * speed_m_s, name=f"wake ({field.source})")


def water_conditions(density_kg_m3: float, kinematic_viscosity_m2_s: float,
                     friction_line: str = "ittc57") -> ow.OpenWaterConditions:
    """Full-scale water: the Reynolds number from each solve's own inflow and n."""
    return ow.OpenWaterConditions(shaft_speed_rps=1.0, density_kg_m3=float(density_kg_m3),
                                  kinematic_viscosity=float(kinematic_viscosity_m2_s),
                                  reynolds_07R=None, friction_line=friction_line)


def _first_guess_rps(propeller, speed_m_s, wake_fraction) -> float:
    """n0 = V_A / (J0 D) with J0 = 0.7 P/D at 0.7 R (a working point of most propellers)."""
    table = propeller.table
    p_d = float(np.interp(0.7, np.asarray(table.r_R), np.asarray(table.P_D)))
    va = advance_speed(speed_m_s, wake_fraction)
    return va / (0.7 * p_d * float(propeller.diameter_m))


def cavitation_margin_grid(behind: bh.BehindPoint, inflow: bh.RadialInflow, rotation: int,
                           cavitation: CavitationConditions, density_kg_m3: float,
                           angles: int = MARGIN_ANGLES):
    """(margin (MC, angles), r (MC,), theta (angles,)): sigma_l(r, theta) + Cp_min(r) with the
    key blade's Cp_min per strip on its local V_R (``behind.pressure_coefficient_local``)."""
    r = behind.strip_radius_m
    theta = jnp.arange(angles) * (2.0 * jnp.pi / angles)
    vx, vt = inflow.at(r)
    sigma = sigma_local(r[:, None], theta[None, :], vx[:, None], vt[:, None],
                        behind.shaft_speed_rps, rotation, cavitation, density_kg_m3)
    cp_min = jnp.min(behind.pressure_coefficient_local, axis=0)
    return cavitation_margin(cp_min[:, None], sigma), r, theta


def solve_row(model: ow.OpenWaterModel, inputs: RowInputs, water: ow.OpenWaterConditions, *,
              settings: ow.SolverSettings | None = None, shaft_speed_guess: float | None = None,
              wake_pitch_guess=None, rtol: float = ROOT_RTOL, stage=None) -> PoweringRow:
    """Solve one powering row (module docstring). ``stage(text)``, if given, is called before
    each expensive step (for a progress display).

    Every behind-hull solve of the shaft-speed root starts its wake alignment from the same
    sheet (``wake_pitch_guess``, e.g. the previous speed's, else the undisturbed inflow's), and
    every open-water solve of the thrust identity from the behind-hull root's sheet: each
    root's residual is then a function of its unknown alone, not of the order of the
    evaluations. (The aligned wake can have more than one fixed point: on an 8 x 8 HSP-5 mesh
    at J = 0.403 open water converges to KT = 0.1358 from the undisturbed sheet and to 0.1425
    from a behind-hull sheet; chaining the starts made J_T depend on the root's path.)"""
    settings = powering_settings(settings)
    say = stage or (lambda text: None)
    prop = model.propeller
    d = float(prop.diameter_m)
    rho = float(water.density_kg_m3)
    t_req = float(required_thrust(inputs.resistance_N, inputs.thrust_deduction))
    if not (math.isfinite(t_req) and t_req > 0.0):
        raise ValueError(f"[conditions.{inputs.condition}] at {inputs.speed_m_s:g} m/s: the "
                         f"required thrust {t_req:g} N is not positive")
    inflow = mean_wake_inflow(inputs.wake, float(prop.radius_m), inputs.speed_m_s)
    def thrust_residual(n):
        say(f"shaft speed: {60.0 * n:.4f} rpm")
        p = bh.solve_in_wake(model, inflow, n, water, settings,
                             initial_wake_pitch=wake_pitch_guess)
        return float(p.forces.thrust_N) / t_req - 1.0, p

    n0 = shaft_speed_guess or _first_guess_rps(prop, inputs.speed_m_s, inputs.wake_fraction)
    # second point: a Newton step with T ~ n^2.5 (KT rises as J falls)
    shaft = bracketed_root(thrust_residual, n0,
                           lambda x0, f0: x0 * (1.0 - f0 / (2.5 * (1.0 + f0))), rtol=rtol)
    behind = shaft.value
    n = shaft.x
    kt_b = float(behind.forces.thrust_coefficient)
    j_b = float(behind.advance_ratio)
    # dKT/dJ from the shaft-speed evaluations' spread (KT, J at each n), else a typical slope
    slope = -0.4
    if len(shaft.history) >= 2:
        (na, fa), (nb, fb) = shaft.history[-2:]
        kta = (fa + 1.0) * t_req / (rho * na**2 * d**4)
        ktb = (fb + 1.0) * t_req / (rho * nb**2 * d**4)
        va = j_b * n * d
        ja, jb = va / (na * d), va / (nb * d)
        if ja != jb and (ktb - kta) / (jb - ja) < 0.0:
            slope = (ktb - kta) / (jb - ja)
    ow_cond = dataclasses.replace(water, shaft_speed_rps=n)
    behind_sheet = behind.wake_pitch_m      # open water at the same n and a nearby J

    def identity_residual(j):
        say(f"thrust identity: J = {j:.5f}")
        p = ow.solve_point(model, j, ow_cond, settings, initial_wake_pitch=behind_sheet)
        return float(p.forces.thrust_coefficient) / kt_b - 1.0, p

    identity = bracketed_root(identity_residual, j_b,
                              lambda x0, f0: x0 - f0 * kt_b / slope, rtol=rtol)
    owp = identity.value
    pt = powering_point(
        speed_m_s=inputs.speed_m_s, resistance_N=inputs.resistance_N,
        thrust_deduction=inputs.thrust_deduction, wake_fraction=inputs.wake_fraction,
        eta_M=inputs.eta_M, diameter_m=d, density_kg_m3=rho, shaft_speed_rps=n,
        thrust_N=float(behind.forces.thrust_N), torque_Nm=float(behind.forces.torque_Nm),
        thrust_identity_advance_ratio=identity.x,
        open_water_efficiency=float(owp.forces.efficiency),
        open_water_torque_coefficient=float(owp.forces.torque_coefficient))
    pt = PoweringPoint(**{f.name: float(getattr(pt, f.name))
                          for f in dataclasses.fields(PoweringPoint)})
    margin, where_r, where_theta = math.nan, math.nan, math.nan
    if inputs.cavitation is not None:
        grid, r, theta = cavitation_margin_grid(behind, inflow, model.mesh.rotation,
                                                inputs.cavitation, rho)
        grid = np.asarray(grid)
        k = np.unravel_index(int(np.argmin(grid)), grid.shape)
        margin = float(grid[k])
        where_r = float(np.asarray(r)[k[0]]) / float(prop.radius_m)
        where_theta = float(np.degrees(np.asarray(theta)[k[1]]))
    return PoweringRow(inputs, pt, shaft, identity, behind, owp, margin, where_r, where_theta)


__all__ = ["ALIGNMENT_TOLERANCE", "MARGIN_ANGLES", "PoweringRow", "RowInputs",
           "cavitation_margin_grid", "mean_wake_inflow", "powering_settings", "solve_row",
           "water_conditions"]
