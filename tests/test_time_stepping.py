"""Time stepping with wake shedding (diffprop.bem.time_stepping; issue 28 item 3): a wing in a
convected sinusoidal gust against the Sears function, and a propeller started from rest
settling to the steady solution."""

import dataclasses
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import special

import diffprop  # noqa: F401  (float64)
from diffprop.bem import openwater as ow
from diffprop.bem import solver
from diffprop.bem import time_stepping as ts
from diffprop.bem.kinematics import inflow_velocity
from diffprop.geometry.mesh import MeshOptions
from diffprop.io.case import load_case
from diffprop.io.propeller import load_propeller

ASPECT_RATIO = 40.0
STEPS_PER_PERIOD = 32
WAKE_PERIODS = 3           # sheet length: 3 periods of shed wake
PERIODS = 5                # steps run: the last period is analysed
GUST = 0.01                # w0 / U


def sears(k):
    """Sears function, gust referred to the mid-chord, e^(i omega t) convention:
    S(k) = 2 / (pi k [H0^(2)(k) - i H1^(2)(k)]) (Sears 1941; equal to
    [J0 - i J1] C(k) + i J1 with Theodorsen's C = H1^(2) / (H1^(2) + i H0^(2))),
    k = omega c / (2 U); S -> 1 as k -> 0."""
    return 2.0 / (np.pi * k * (special.hankel2(0, k) - 1j * special.hankel2(1, k)))


def rectangular_wing(n_chord, n_span, aspect_ratio, thickness_ratio=0.08, tip_chords=1.0):
    """Rectangular wing of chord 1, mid-chord on x = 0, NACA 00xx section, the chord closing
    elliptically over the outer ``tip_chords`` of each tip (a closed surface), cosine
    spanwise spacing; blade mesh convention (i: TE lower -> LE -> TE upper, j: span).
    Returns (nodes, planform area)."""
    span = aspect_ratio
    y = -0.5 * span * np.cos(np.linspace(0.0, np.pi, n_span + 1))
    edge = 1.0 - 2.0 * tip_chords / span
    u = np.clip((np.abs(2.0 * y / span) - edge) / (1.0 - edge), 0.0, 1.0)
    chord = np.sqrt(1.0 - u**2)
    xc = 0.5 * (1.0 - np.cos(np.pi * np.arange(n_chord + 1) / n_chord))
    half = 5.0 * thickness_ratio * (0.2969 * np.sqrt(xc) - 0.1260 * xc - 0.3516 * xc**2
                                    + 0.2843 * xc**3 - 0.1036 * xc**4)
    xs = np.concatenate([xc[::-1], xc[1:]])
    zs = np.concatenate([-half[::-1], half[1:]])
    x = (xs[:, None] - 0.5) * chord[None]
    nodes = np.stack([x, np.broadcast_to(y, x.shape), zs[:, None] * chord[None]], -1)
    return jnp.asarray(nodes), float(np.sum(np.diff(y) * 0.5 * (chord[1:] + chord[:-1])))


@pytest.fixture(scope="module")
def wing():
    nodes, area = rectangular_wing(16, 24, ASPECT_RATIO)
    base = solver.BemBody((nodes,), None, 1)
    panels = solver.body_panels(base)
    mats = solver.assemble_body(base, solver.NearLists(solver.body_near_pairs(base), None),
                                panels)
    factors = solver.factorise(mats.dipole)
    # quasi-steady lift of the same wing in a uniform upwash w0 (a 100-chord steady sheet)
    body = solver.BemBody((nodes,), ts.stepped_flat_wake(nodes[0], 1.0, 100.0 / 60, 60), 1)
    inflow = jnp.broadcast_to(jnp.array([1.0, 0.0, GUST]), panels.centroids.shape)
    flow = solver.solve_flow(body, mats, factors, inflow,
                             solver.assemble_wake(body, solver.near_lists(body), panels),
                             density=1.0, kutta="linear", panels=panels)
    lift_qs = float(solver.integrate_forces(panels, flow.pressure)[0][2])
    return nodes, area, panels, mats, factors, lift_qs


def gust_response(wing, k, kutta="pressure"):
    """Our S(k): the lift's first harmonic over the quasi-steady lift, for the gust
    w = w0 sin(omega (t - x / U)) (mid-chord at x = 0), and the periodicity of the last two
    periods and the Kutta convergence flag."""
    nodes, _, panels, mats, factors, lift_qs = wing
    omega = 2.0 * k                       # U = 1, c = 1
    dt = 2.0 * np.pi / omega / STEPS_PER_PERIOD
    body = solver.BemBody(
        (nodes,), ts.stepped_flat_wake(nodes[0], 1.0, dt, WAKE_PERIODS * STEPS_PER_PERIOD), 1)
    rows = ts.row_wake_matrix(body, ts.row_near_pairs(body, panels), panels)
    system = ts.time_stepping_system(body, mats, factors, rows)
    t = np.arange(PERIODS * STEPS_PER_PERIOD) * dt
    x = np.asarray(panels.centroids[:, 0])
    inflow = np.zeros((t.size, x.size, 3))
    inflow[..., 0] = 1.0
    inflow[..., 2] = GUST * np.sin(omega * (t[:, None] - x[None]))
    hist = ts.time_step(body, system, jnp.asarray(inflow), dt, density=1.0, panels=panels,
                        keep_velocity=False, kutta=kutta)
    lift = np.asarray(jax.vmap(lambda p: solver.integrate_forces(panels, p)[0][2])(hist.pressure))
    c = complex(ts.first_harmonic(lift, STEPS_PER_PERIOD))
    c_before = complex(ts.first_harmonic(lift[:-STEPS_PER_PERIOD], STEPS_PER_PERIOD))
    # lift = Re(c e^(i w t)) = Im(i c e^(i w t)): as a sine like the gust, amplitude i c
    return 1j * c / lift_qs, abs(c - c_before) / abs(c), bool(hist.kutta_converged)


def _check(wing, k):
    ours, periodic, converged = gust_response(wing, k)
    ratio = abs(ours) / abs(sears(k))
    phase_deg = np.degrees(np.angle(ours / sears(k)))
    assert converged
    assert periodic < 5e-3, periodic
    assert abs(ratio - 1.0) < 0.15, (k, ratio)
    assert abs(phase_deg) < 10.0, (k, phase_deg)
    return ratio, phase_deg


@pytest.mark.parametrize("k", [0.3, 1.0])
def test_gust_lift_follows_sears(wing, k):
    """AR 40 rectangular wing, NACA 0008, 32 x 24 panels, 32 steps per period, pressure Kutta:
    |S_ours| / |S_Sears| within 15 % and the phase within 10 deg. S_ours is the lift's first
    harmonic over the quasi-steady lift of the same wing, so the 3-D lift slope (6.36 here
    against 2 pi) cancels at k -> 0. What remains: (a) the 3-D effect that grows with k: as k
    grows the shed wake near the wing dominates and the response tends to the 2-D one on the
    2-D quasi-steady lift, so the ratio tends to a_2D / a_3D ~ (AR + 2) / AR (about 1.05) times
    the section's thickness effect on the lift slope (about 1.05 at 8 %); (b) time and
    chordwise discretisation (32 steps per period; 32 -> 64 steps moved the linear-Kutta
    amplitude at k = 1 by 4 %). Measured (ratio, phase ours - Sears; python
    benchmarks/studies/sears.py): k = 0.1: 1.053, +3.2 deg; 0.3: 1.062, +1.9; 0.5: 1.054,
    +1.1; 1: 1.037, +1.5; 2: 1.125, +2.0; 3: 1.119, -6.4. With the linear Morino Kutta the
    ratio is 1.32 at k = 1 and 0.80 at k = 3 (phase -14.6 deg at k = 2): the Kutta form
    matters, the test runs the pressure form."""
    _check(wing, k)


@pytest.mark.slow
@pytest.mark.parametrize("k", [0.1, 0.5, 2.0, 3.0])
def test_gust_lift_follows_sears_sweep(wing, k):
    """The same comparison over the rest of k = 0.1..3 (tolerances as above)."""
    _check(wing, k)


SMALL = MeshOptions(chordwise_panels=8, radial_panels=8, wake_panels=16,
                    hub_upstream_panels=4, hub_downstream_panels=4,
                    hub_circumferential_panels=4)


def test_propeller_from_rest_settles_to_the_steady_solution():
    """DTMB 4119, 8 x 8 mesh, J = 0.833, uniform inflow, linear Kutta: started impulsively
    from rest with 36 steps per revolution on a frozen helical sheet of the undisturbed pitch
    two revolutions long (rows one step apart), after 4 revolutions KT and KQ equal the
    steady solve on the same sheet (W = sum of the row matrices) to 0.1 % (issue 28).
    Measured: after 3 revolutions 5.6e-5 / 4.6e-5, after 4 2.6e-6 / 3.9e-6 (the starting
    vortex has left the two-revolution sheet); the mean of the last revolution's shed
    doublet equals the steady jumps likewise."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prop = load_propeller(load_case("dtmb4119"))
    model = ow.prepare(prop, SMALL)
    cond = ow.OpenWaterConditions()
    j, n, d = 0.833, cond.shaft_speed_rps, float(prop.diameter_m)
    pitch = ow.fixed_wake_pitch(model, j, ow.SolverSettings(kutta="linear",
                                                            wake_pitch="undisturbed"))[0]
    steps = 36
    sheet = ts.stepped_helical_wake(model.mesh.trailing_edge_nodes, pitch, 2 * np.pi / steps,
                                    2 * steps, rotation=model.mesh.rotation)
    body = ow.bem_body(model.mesh, sheet)
    panels = model.panels
    rows = ts.row_wake_matrix(body, ts.row_near_pairs(body, panels), panels)
    system = ts.time_stepping_system(body, model.matrices, model.factors, rows)
    v_in = inflow_velocity(panels.centroids, j * n * d, n, model.mesh.rotation)
    steady = solver.solve_flow(body, model.matrices, model.factors, v_in, rows.sum(0),
                               density=cond.density_kg_m3, kutta="linear", panels=panels)
    ref = ow.point_forces(model, steady, panels, j, cond, friction=False)
    hist = ts.time_step(body, system, jnp.broadcast_to(v_in, (4 * steps,) + v_in.shape),
                        1.0 / (n * steps), density=cond.density_kg_m3, panels=panels)
    last = dataclasses.replace(steady, pressure=hist.pressure[-1], velocity=hist.velocity[-1])
    got = ow.point_forces(model, last, panels, j, cond, friction=False)
    kt = float(got.thrust_coefficient) / float(ref.thrust_coefficient) - 1.0
    kq = float(got.torque_coefficient) / float(ref.torque_coefficient) - 1.0
    assert abs(kt) < 1e-3 and abs(kq) < 1e-3, (kt, kq)
    # the impulsive start does load the blade differently: the check can fail
    first = dataclasses.replace(steady, pressure=hist.pressure[steps // 4],
                                velocity=hist.velocity[steps // 4])
    early = ow.point_forces(model, first, panels, j, cond, friction=False)
    assert abs(float(early.thrust_coefficient) / float(ref.thrust_coefficient) - 1.0) > 1e-3
    np.testing.assert_allclose(hist.wake_jump[-1], steady.wake_jump, rtol=1e-3,
                               atol=1e-3 * float(jnp.max(jnp.abs(steady.wake_jump))))


def test_row_matrices_sum_to_the_strip_matrix_and_gradient_matches_fd():
    """(a) sum_k W_k equals solver.assemble_wake on the same sheet (the same kernels and
    near-field rule, only not summed over the rows: 1e-10 relative to the largest entry).
    (b) The time-stepped lift is differentiable through the scan, the LU solves and the
    per-step pressure-Kutta Newton (implicit): d(lift at the last step)/d(omega) for a
    strong gust (w0 = 0.2 U, so the quadratic pressure and the Kutta are nonlinear) on a
    small AR 8 wing at a random omega in [1, 3] (fixed dt and sheet), AD against a central
    difference with h = 1e-5 (truncation ~h^2 = 1e-10 of the O(1) derivative, rounding
    ~1e-16 / h of the lift): rtol 1e-5."""
    nodes, _ = rectangular_wing(8, 8, 8.0)
    dt, rows, steps = 0.1, 24, 30
    body = solver.BemBody((nodes,), ts.stepped_flat_wake(nodes[0], 1.0, dt, rows), 1)
    panels = solver.body_panels(body)
    near = solver.near_lists(body)
    mats = solver.assemble_body(body, near, panels)
    factors = solver.factorise(mats.dipole)
    w_rows = ts.row_wake_matrix(body, ts.row_near_pairs(body, panels), panels)
    strip = solver.assemble_wake(body, near, panels)
    np.testing.assert_allclose(w_rows.sum(0), strip, rtol=0,
                               atol=1e-10 * float(jnp.max(jnp.abs(strip))))
    system = ts.time_stepping_system(body, mats, factors, w_rows)
    t = jnp.arange(steps) * dt
    x = panels.centroids[:, 0]

    def last_lift(omega):
        wz = 0.2 * jnp.sin(omega * (t[:, None] - x[None]))
        inflow = jnp.stack([jnp.ones_like(wz), jnp.zeros_like(wz), wz], -1)
        hist = ts.time_step(body, system, inflow, dt, density=1.0, panels=panels,
                            keep_velocity=False, kutta="pressure")
        return solver.integrate_forces(panels, hist.pressure[-1])[0][2]

    omega = float(np.random.default_rng(13).uniform(1.0, 3.0))
    ad = float(jax.grad(last_lift)(omega))
    h = 1e-5
    fd = float((last_lift(omega + h) - last_lift(omega - h)) / (2 * h))
    assert abs(ad) > 1e-3
    np.testing.assert_allclose(ad, fd, rtol=1e-5)
