"""Unsteady Morino panel method with wake shedding (time stepping on a frozen wake sheet).

Method (Hsin 1990, ch. 3; Katz & Plotkin 2001, sec. 13.8-13.10). The body moves rigidly
(a wing in translation, a propeller turning at constant speed); in the body-fixed frame
the geometry and the frozen wake sheet stand still, only the inflow ``V_in(x, t)`` (a gust,
a wake field sampled at the turning blade) and the wake's doublet strengths change. At step
n (t_n = n dt) Green's third identity (solver.py, eq. 5) reads

    A phi^n = - S sigma^n + W_0 g^n + sum_{k=1}^{NW-1} W_k g^(n-k)                     (1)

    sigma^n = -V_in(x, t_n) . n                     (kinematic condition)
    A = 2 pi I - D, S                               (solver.assemble_body: constant in time)
    W_k (N, MC)                                     (doublet influence of wake row k)

The sheet's node rows are spaced by the distance a fluid particle travels along the sheet
in one step (U dt for a wing; the helical arc of an angle 2 pi n dt for a propeller:
:func:`stepped_helical_wake`), so shedding is exact row shifting: row 0, between the
trailing edge and the first node row, carries the doublet g^n shed in the current step;
row k carries g^(n-k), shed k steps earlier and convected unchanged (Kelvin: the shed
vorticity moves with the flow; the sheet is frozen, its strength per row is not). What
leaves the last row is dropped (the sheet's length is the memory of the wake). With no
image the body matrix is constant, so one LU of A (solver.factorise) serves every step, and
the Kutta condition is an MC x MC problem:

* linear (Morino) Kutta at every step, g^n = phi^n_back - phi^n_face on the trailing-edge
  panels: with phi^n = phi_p^n + M_0 g^n, phi_p^n = A^-1 (-S sigma^n + sum_k W_k g^(n-k)),
  M_0 = A^-1 W_0, it is (I - K M_0) g^n = K phi_p^n, with K the back-minus-face selection;
  I - K M_0 is factorised once too.

Unsteady Bernoulli in the body frame (Hsin 1990 eq. 3.7; Katz & Plotkin eq. 13.28):

    p - p_0 = -rho (d phi / dt + 1/2 |V|^2 - 1/2 |V_in|^2)                              (2)

with V = V_in + grad phi the total surface velocity (solver's surface_velocity) and
d phi / dt at a fixed body point by the second-order backward difference
(3 phi^n - 4 phi^(n-1) + phi^(n-2)) / (2 dt) (first order at step 1, zero at step 0: the
state before the first step is not known, so the first step's pressure has no
acceleration term).

The steps run in one ``jax.lax.scan`` (the wake history is a rolling (NW-1, MC) array);
every linear solve goes through ``solver.linear_solve`` (implicitly differentiated), so the
whole history is differentiable in the inflow and the geometry.

* pressure Kutta (``kutta="pressure"``): p_back = p_face on the trailing-edge panels with
  the unsteady term of (2) included, Newton on the MC jumps per step from the linear value.
  The linear form leaves a trailing-edge load rho d(Delta phi)/dt, and in a gust it
  overestimates the lift amplitude by 30 % at k = 1 (AR 40 wing, tests/test_time_stepping.py);
  the pressure form brings it to the Sears function within the 3-D and thickness effects.

In steady inflow every row's strength tends to one value per strip and (1) becomes the
steady equation with W = sum_k W_k (the strip matrix of the same sheet), so a run from rest
settles to ``solver.solve_flow`` on that sheet (tests/test_time_stepping.py).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from diffprop._pytree import pytree_dataclass, static_field
from diffprop.bem import influence, solver
from diffprop.bem.kinematics import blade_rotations
from diffprop.geometry.panels import panels_from_grid

__all__ = ["TimeSteppingSystem", "UnsteadyHistory", "stepped_helical_wake",
           "stepped_flat_wake", "row_wake_corners", "row_near_pairs", "row_wake_matrix",
           "time_stepping_system", "time_step", "first_harmonic"]


# ----------------------------------------------------------------------------------------
# Sheets whose rows are one time step apart
# ----------------------------------------------------------------------------------------
def _row_positions(rows: int, first_row: float):
    """Node-row positions in steps, (rows + 1,): 0, first_row, first_row + 1, ..."""
    k = np.arange(rows + 1, dtype=float)
    return jnp.asarray(np.where(k > 0, k - 1.0 + first_row, 0.0))


def stepped_flat_wake(te_nodes, speed_m_s: float, time_step_s: float, rows: int,
                      direction=(1.0, 0.0, 0.0), first_row: float = 0.5):
    """Flat wake of a translating wing (rows + 1, MC + 1, 3): node row k >= 1 is the trailing
    edge moved by (k - 1 + first_row) U dt along ``direction`` (the free stream in the body
    frame). ``first_row`` = 1/2 (default) puts the vorticity shed during a step at its
    centroid, which makes the shedding second order in dt (module doc)."""
    te = jnp.asarray(te_nodes, float)
    step = speed_m_s * time_step_s * jnp.asarray(direction, float)
    k = _row_positions(rows, first_row)
    return te[None, :, :] + k[:, None, None] * step[None, None, :]


def stepped_helical_wake(te_nodes, wake_pitch_m, step_angle_rad: float, rows: int,
                         rotation: int = 1, first_row: float = 0.5):
    """Helical wake of a turning propeller (rows + 1, MC + 1, 3) whose node row k is the
    trailing edge carried k steps along the helix of pitch ``wake_pitch_m`` (MC + 1,):
    theta_k = theta_TE + rotation k d_theta, x_k = x_TE + P_w k d_theta / (2 pi) (the
    convention of ``diffprop.geometry.wake.helical_wake``), d_theta = 2 pi n dt the blade's
    turn in one step. A particle on the sheet covers one row per step at every radius; the
    first row is ``first_row`` of a step long (as in :func:`stepped_flat_wake`)."""
    te = jnp.asarray(te_nodes, float)
    pitch = jnp.broadcast_to(jnp.asarray(wake_pitch_m, float), te.shape[:1])
    k = _row_positions(rows, first_row)[:, None]
    r0 = jnp.sqrt(te[:, 1] ** 2 + te[:, 2] ** 2)
    theta = jnp.arctan2(te[:, 2], te[:, 1])[None, :] + rotation * step_angle_rad * k
    x = te[None, :, 0] + pitch[None, :] * k * step_angle_rad / (2.0 * math.pi)
    nodes = jnp.stack([x, r0[None, :] * jnp.cos(theta), r0[None, :] * jnp.sin(theta)], -1)
    return nodes.at[0].set(te)


def row_wake_corners(body: solver.BemBody):
    """Wake panel corners of all Z copies, (Z, NW * MC, 4, 3), panels row-major over
    (row k, strip l): the influence routine sums the copies only, so each wake panel keeps
    its own column."""
    corners = panels_from_grid(body.wake_nodes, flip=body.wake_flip).corners
    return jnp.einsum("kab,nib->knia", blade_rotations(body.blades), corners)


def row_near_pairs(body: solver.BemBody, panels=None):
    """Near-pair list for :func:`row_wake_matrix` (concrete geometry, outside jit)."""
    panels = solver.body_panels(body) if panels is None else panels
    return influence.find_near_pairs(panels.centroids, row_wake_corners(body))


def row_wake_matrix(body: solver.BemBody, near, panels=None):
    """W (NW, N, MC): W[k] the doublet influence of wake row k (all Z copies) on the key
    body's collocation points; sum_k W[k] = solver.assemble_wake of the same sheet."""
    panels = solver.body_panels(body) if panels is None else panels
    nw, mc = body.wake_nodes.shape[0] - 1, body.wake_nodes.shape[1] - 1
    w = influence.doublet_matrix(panels.centroids, row_wake_corners(body), near=near)
    return jnp.moveaxis(w.reshape(-1, nw, mc), 1, 0)


# ----------------------------------------------------------------------------------------
# The constant part and the step
# ----------------------------------------------------------------------------------------
@pytree_dataclass
class TimeSteppingSystem:
    """What every step shares (eq. 1): the body matrices and their one LU, the row wake
    matrices, M_0 = A^-1 W_0 and the LU of the Kutta matrix I - K M_0."""

    matrices: solver.BodyMatrices
    factors: solver.Factorisation
    wake_rows: jnp.ndarray          # (NW, N, MC)
    first_row_response: jnp.ndarray  # M_0 = A^-1 W_0 (N, MC)
    kutta_matrix: jnp.ndarray       # I - K M_0 (MC, MC)
    kutta_factors: solver.Factorisation


def time_stepping_system(body: solver.BemBody, matrices: solver.BodyMatrices,
                         factors: solver.Factorisation, wake_rows) -> TimeSteppingSystem:
    """Assemble the step-independent part (one LU of A is ``factors``, made by the caller:
    ``solver.factorise(matrices.dipole)``)."""
    face, back = solver.trailing_edge_panels(body)
    m0 = solver.linear_solve(matrices.dipole, factors, wake_rows[0])
    kutta_matrix = jnp.eye(body.n_strips) - (m0[back] - m0[face])
    return TimeSteppingSystem(matrices, factors, wake_rows, m0, kutta_matrix,
                              solver.factorise(kutta_matrix))


@pytree_dataclass
class UnsteadyHistory:
    """Per step n = 0 .. T-1: potential (T, N), total surface velocity (T, N, 3),
    pressure p - p_0 (T, N) by eq. (2), the shed doublet g^n (T, MC), the final wake
    strengths per row (NW, MC) (row 0 the newest), the pressure Kutta's residual per step
    (T,) (max |p_back - p_face| / (0.5 rho |V_in|^2); zeros for the linear form) and whether
    every step's Newton iteration converged (to 10 x its tolerance)."""

    potential: jnp.ndarray
    velocity: jnp.ndarray
    pressure: jnp.ndarray
    wake_jump: jnp.ndarray
    final_wake: jnp.ndarray
    kutta_residual: jnp.ndarray
    kutta_converged: jnp.ndarray
    time_step_s: float = static_field(default=0.0)


def time_step(body: solver.BemBody, system: TimeSteppingSystem, inflow, time_step_s: float, *,
              density: float = 1000.0, panels=None, initial_wake=None,
              keep_velocity: bool = True, kutta: str = "linear", tolerance: float = 1e-10,
              max_iterations: int = 20) -> UnsteadyHistory:
    """Run eq. (1)-(2) over the inflow history ``inflow`` (T, N, 3) (V_in at the key
    centroids at t_n = n dt), linear Kutta at every step, from the wake ``initial_wake``
    (NW, MC) (default zeros: the body started impulsively at t_0 from rest). One
    ``lax.scan`` over the steps; every solve reuses ``system``'s factors.

    ``kutta``: "linear" (Morino, g^n = phi_back - phi_face) or "pressure": equal pressure
    (2), unsteady term included, on the two trailing-edge panels of every strip, by Newton on
    the MC jumps from the linear value (``solver._pressure_kutta``: exact Jacobian, implicitly
    differentiated); the residual is normalised by 0.5 rho |V_in|^2 at the back TE panel.
    The linear form leaves a trailing-edge load rho d(Delta phi)/dt, which grows with the
    reduced frequency (Kinnas & Hsin 1992); no tip closure or radial dissipation here."""
    if kutta not in ("linear", "pressure"):
        raise ValueError(f"kutta must be 'linear' or 'pressure', got {kutta!r}")
    panels = solver.body_panels(body) if panels is None else panels
    face, back = solver.trailing_edge_panels(body)
    nw, n, mc = system.wake_rows.shape
    a, s = system.matrices.dipole, system.matrices.source
    older = system.wake_rows[1:].transpose(1, 0, 2).reshape(n, (nw - 1) * mc)
    m0 = system.first_row_response
    dt = float(time_step_s)
    wake0 = jnp.zeros((nw, mc)) if initial_wake is None else jnp.asarray(initial_wake, float)

    def kutta_solve(rhs):
        return solver.linear_solve(system.kutta_matrix, system.kutta_factors, rhs)

    def step(carry, xs):
        wake, phi1, phi2 = carry            # wake (NW, MC): rows of the previous step
        v_in, index = xs
        history = wake[:-1]                 # after the shift: rows 1..NW-1 hold these
        sigma = -jnp.sum(v_in * panels.normals, axis=-1)
        rhs = -s @ sigma + older @ history.reshape(-1)
        phi_p = solver.linear_solve(a, system.factors, rhs)
        g = kutta_solve(phi_p[back] - phi_p[face])

        def flow(jump):
            phi = phi_p + m0 @ jump
            vel, p_quasi = solver._surface_flow(body, panels, phi, v_in, density)
            dphi_dt = jnp.where(index >= 2, (3.0 * phi - 4.0 * phi1 + phi2) / (2.0 * dt),
                                jnp.where(index == 1, (phi - phi1) / dt, 0.0))
            return phi, vel, p_quasi - density * dphi_dt

        if kutta == "pressure":
            scale = 0.5 * density * jnp.sum(v_in[back] ** 2, -1)

            def residual(jump):
                p_jump = flow(jump)[2]
                return (p_jump[back] - p_jump[face]) / scale

            g, (_, res) = solver._pressure_kutta(residual, g, tolerance, max_iterations)
        else:
            res = jnp.zeros(())
        phi, vel, p = flow(g)
        new_wake = jnp.concatenate([g[None], history], axis=0)
        out = (phi, vel if keep_velocity else jnp.zeros((0,)), p, g, res)
        return (new_wake, phi, phi1), out

    zeros = jnp.zeros(n)
    steps = jnp.arange(inflow.shape[0])
    (wake, _, _), (phi, vel, p, g, res) = jax.lax.scan(step, (wake0, zeros, zeros),
                                                       (jnp.asarray(inflow, float), steps))
    converged = jnp.all(res <= 10.0 * tolerance) if kutta == "pressure" else jnp.asarray(True)
    return UnsteadyHistory(phi, vel, p, g, wake, res, converged, dt)


def first_harmonic(values, steps_per_period: int, axis: int = 0):
    """Complex amplitude c of the first harmonic over the last full period of ``values``
    sampled at steps_per_period points per period: values ~ mean + Re(c e^(i omega t)), i.e.
    |c| the amplitude and arg c the phase of a cosine (a sine's phase is arg c + pi/2)."""
    v = jnp.moveaxis(jnp.asarray(values), axis, 0)
    total = v.shape[0]
    start = total - steps_per_period
    x1 = jnp.fft.fft(v[start:], axis=0)[1]
    shift = jnp.exp(-2j * jnp.pi * start / steps_per_period)
    return 2.0 * x1 * shift / steps_per_period
