"""All-blade (block-circulant) panel solution and the quasi-steady revolution
(diffprop.bem.all_blades; issue 28 item 3)."""

import dataclasses
import warnings
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import diffprop  # noqa: F401
from diffprop.bem import all_blades as ab
from diffprop.bem import openwater as ow
from diffprop.geometry.mesh import MeshOptions
from diffprop.io.case import load_case
from diffprop.io.propeller import load_propeller

SMALL = MeshOptions(chordwise_panels=8, radial_panels=8, wake_panels=16,
                    hub_upstream_panels=4, hub_downstream_panels=4,
                    hub_circumferential_panels=4)
# the frozen sheet: undisturbed pitch (one solve; an aligned sheet changes nothing here)
LINEAR = ow.SolverSettings(kutta="linear", wake_pitch="undisturbed")
J = 0.833
SHIP_SPEED = 2.0          # m/s; V_A = J n D, the wake ratio vx = V_A / V_S


@pytest.fixture(scope="module")
def dtmb():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_propeller(load_case("dtmb4119"))


@pytest.fixture(scope="module")
def setup(dtmb):
    """DTMB 4119 (3 blades) on the small mesh: the open-water point at J with the linear
    Kutta, and the all-blade model on its frozen sheet."""
    model = ow.prepare(dtmb, SMALL)
    conditions = ow.OpenWaterConditions()
    wake_nodes, point = ab.frozen_wake_nodes(model, J, conditions, LINEAR)
    return model, point, ab.prepare_all_blades(model, wake_nodes), conditions


def _axial_ratio(model, conditions):
    return J * conditions.shaft_speed_rps * float(model.propeller.diameter_m) / SHIP_SPEED


def test_copy_blocks_sum_to_the_symmetric_matrices(setup):
    """sum_k A_k, S_k, W_k equal solver.assemble_body's A, S and the open-water wake matrix:
    the same far form and near-pair corrections, only not summed over the copies, so they
    agree to rounding (1e-12 absolute on entries of size 1-10)."""
    model, point, abm, _ = setup
    blocks = abm.system.blocks
    assert blocks.dipole.shape[0] == model.propeller.blades
    np.testing.assert_allclose(blocks.dipole.sum(0), model.matrices.dipole, rtol=0, atol=1e-12)
    np.testing.assert_allclose(blocks.source.sum(0), model.matrices.source, rtol=0, atol=1e-12)
    w_sym = ow.wake_matrix(model, point.wake_nodes, ow._wake_near(model, point.wake_nodes))
    np.testing.assert_allclose(blocks.wake.sum(0), w_sym, rtol=0, atol=1e-12)
    # the copies differ: the blocks are not the symmetric matrix split evenly
    assert float(jnp.max(jnp.abs(blocks.dipole[1] - blocks.dipole[2]))) > 1e-3


def test_uniform_wake_reproduces_key_blade_open_water(setup):
    """A uniform wake through the all-blade path equals key-blade open water (same linear
    Kutta, same frozen sheet): mode 0 of the blade DFT is the symmetric problem, so every
    blade carries KT/Z and the jumps equal the open-water ones to rounding. The issue's
    target is 0.5 %; the tolerance here (1e-9) is rounding of the FFT and the LU."""
    model, point, abm, conditions = setup
    res = ab.quasi_steady_revolution(abm, ab.uniform_sampler(_axial_ratio(model, conditions)),
                                     conditions.shaft_speed_rps, SHIP_SPEED, angles=6,
                                     conditions=conditions)
    assert res.label == "quasi-steady"
    kt, kq = float(point.forces.thrust_coefficient), float(point.forces.torque_coefficient)
    np.testing.assert_allclose(res.total_thrust_coefficient, kt, rtol=1e-9)
    np.testing.assert_allclose(res.total_torque_coefficient, kq, rtol=1e-9)
    np.testing.assert_allclose(res.thrust_coefficient, kt / 3, rtol=1e-9)
    np.testing.assert_allclose(res.wake_jump, np.broadcast_to(point.flow.wake_jump,
                                                              res.wake_jump.shape),
                               rtol=0, atol=1e-10 * float(jnp.max(jnp.abs(point.flow.wake_jump))))
    np.testing.assert_allclose(float(res.advance_ratio), J, rtol=1e-12)
    # -Cp_min on the local dynamic pressure equals open water's on V_R(r)
    vr2 = ((J * conditions.shaft_speed_rps * float(model.propeller.diameter_m)) ** 2
           + (2 * np.pi * conditions.shaft_speed_rps * np.asarray(model.strips.radius_m)) ** 2)
    nc2, mc = model.mesh.blade_nodes.shape[0] - 1, model.mesh.blade_nodes.shape[1] - 1
    p = np.asarray(point.flow.pressure[: nc2 * mc]).reshape(nc2, mc)
    cp_ow = -p.min(0) / (0.5 * conditions.density_kg_m3 * vr2)
    np.testing.assert_allclose(res.key_blade_cp_min, np.broadcast_to(cp_ow, (6, mc)),
                               rtol=1e-8)


def test_friction_settings_reach_the_all_blade_forces(setup):
    """The all-blade forces use the case's whole friction model, as open water does: with the
    constant section drag (C_D = 0.008) and with a rough blade (k_p = 30e-6 m, the ITTC-78
    rough line), a uniform wake's total KQ equals open water's forces on the same flow
    (``openwater.point_forces``) to rounding (1e-9). The all-blade friction once left out the
    roughness and the section drag (smooth ITTC-78 on every blade), 8 % of HSP-5's torque."""
    from diffprop._pytree import replace

    model, point, abm, conditions = setup
    rough = replace(model.propeller, blade_roughness_m=jnp.asarray(30e-6))
    variants = (
        (abm, model, dataclasses.replace(conditions, friction_line="constant",
                                         section_drag=0.008)),
        (replace(abm, model=replace(model, propeller=rough)),
         replace(model, propeller=rough), conditions),
    )
    for system, ref_model, cond in variants:
        res = ab.quasi_steady_revolution(system, ab.uniform_sampler(_axial_ratio(model, cond)),
                                         cond.shaft_speed_rps, SHIP_SPEED, angles=3,
                                         conditions=cond)
        ref = ow.point_forces(ref_model, point.flow, model.panels, J, cond, friction=True)
        assert abs(float(ref.torque_coefficient) / float(point.forces.torque_coefficient)
                   - 1) > 1e-3      # the variant's friction differs from the default's
        np.testing.assert_allclose(res.total_torque_coefficient,
                                   float(ref.torque_coefficient), rtol=1e-9)


def test_harmonic_wake_mean_thrust_matches_open_water(setup):
    """A radially uniform wake vx = (1 - w)(1 + a cos(theta - phi)) of mean 1 - w gives a mean
    KT within 1 % of open water at that J (issue 28), with a = 0.1 (a 1P wake of DC = 0.2) at a
    random phase. Quasi-steady with the linear Kutta the solve is linear in a and the pressure
    quadratic, so the means move exactly as a^2: measured KT -0.04 %, KQ -2.5 % (-2.8 a^2
    inviscid, a physical second-order effect: the section lift falls where sin(phi), the
    torque's share of it, rises; a blade-element estimate gives about -3.6 a^2). KT is held to
    the issue's 1 %; KQ to 4 % (the a^2 law with room for the mesh)."""
    model, point, abm, conditions = setup
    phase = float(np.random.default_rng(28).uniform(0, 2 * np.pi))
    sampler = ab.harmonic_sampler(_axial_ratio(model, conditions), 0.1, 1, phase)
    res = ab.quasi_steady_revolution(abm, sampler, conditions.shaft_speed_rps, SHIP_SPEED,
                                     angles=24, conditions=conditions)
    kt, kq = float(point.forces.thrust_coefficient), float(point.forces.torque_coefficient)
    assert abs(float(res.mean_thrust_coefficient) / kt - 1) < 0.01
    assert -0.04 < float(res.mean_torque_coefficient) / kq - 1 < 0.0
    np.testing.assert_allclose(float(res.advance_ratio), J, rtol=1e-6)
    # the 1P wake loads each blade at 1P: blade 0's thrust peaks where its inflow is slowest
    # (theta_w = phase + pi), and the three-blade total has no 1P or 2P content
    amp = np.asarray(res.blade_thrust_harmonics)
    assert amp[1] > 0.1 * amp[0]
    assert np.all(np.asarray(res.thrust_harmonics)[1:3] < 1e-12 * amp[0])
    k_max = int(np.argmax(np.asarray(res.thrust_coefficient[:, 0])))
    theta_peak = float(res.blade_angle_rad[k_max])
    gap = np.angle(np.exp(1j * (theta_peak - phase - np.pi)))
    assert abs(gap) <= 2 * np.pi / 24 + 0.35


def test_circulant_solve_transpose_and_gmres_correction(setup):
    """The Fourier-mode solve inverts the block-circulant operator (residual 1e-12 relative),
    the transposed solve satisfies <L^-1 x, y> = <x, L^-T y>, and the GMRES hook with a small
    dense, non-circulant addition E matches a dense solve of (L + E) to 1e-9 (GMRES at
    tolerance 1e-12 with the circulant preconditioner)."""
    _, _, abm, _ = setup
    system = abm.system
    z, n = system.blocks.dipole.shape[:2]
    mc = len(system.face)
    keys = jax.random.split(jax.random.PRNGKey(8), 5)
    x, y = jax.random.normal(keys[0], (z, n)), jax.random.normal(keys[1], (z, mc))
    a, c = jax.random.normal(keys[2], (z, n)), jax.random.normal(keys[3], (z, mc))
    phi, jump = ab.solve_circulant(system, x, y)
    rx, ry = ab.circulant_matvec(system, phi, jump)
    scale = float(jnp.max(jnp.abs(x)))
    assert float(jnp.max(jnp.abs(rx - x))) < 1e-12 * scale * n
    assert float(jnp.max(jnp.abs(ry - y))) < 1e-12 * scale * n
    u, v = ab.solve_circulant_transpose(system, a, c)
    lhs = float(jnp.sum(phi * a) + jnp.sum(jump * c))
    rhs = float(jnp.sum(x * u) + jnp.sum(y * v))
    assert abs(lhs - rhs) < 1e-10 * abs(lhs)

    e = 0.05 * jax.random.normal(keys[4], (z * n, z * n)) / np.sqrt(z * n)

    def correction(p, j):
        return (e @ p.reshape(-1)).reshape(z, n)

    phi_g, jump_g, ok, rel = ab.solve_with_correction(system, correction, x, y, tolerance=1e-12)
    assert bool(ok) and float(rel) < 1e-11

    def dense_apply(vec):
        p, j = vec[: z * n].reshape(z, n), vec[z * n:].reshape(z, mc)
        bx, by = ab.circulant_matvec(system, p, j)
        return jnp.concatenate([(bx + correction(p, j)).reshape(-1), by.reshape(-1)])

    dense = jax.vmap(dense_apply)(jnp.eye(z * (n + mc))).T
    sol = jnp.linalg.solve(dense, jnp.concatenate([x.reshape(-1), y.reshape(-1)]))
    np.testing.assert_allclose(phi_g.reshape(-1), sol[: z * n], rtol=0,
                               atol=1e-9 * float(jnp.max(jnp.abs(sol))))
    # and the correction mattered
    assert float(jnp.max(jnp.abs(phi_g - phi))) > 1e-4 * float(jnp.max(jnp.abs(phi)))


def test_all_blade_solve_gradient_through_the_matrix(setup):
    """Implicit differentiation of the all-blade solve (custom_linear_solve: tangent = a
    circulant solve, reverse mode = the transposed solve) w.r.t. a perturbation of the copy
    blocks matches central finite differences (step 1e-5: truncation ~1e-10, rounding
    ~1e-11 relative). The factors are refactorised at each FD point."""
    _, _, abm, _ = setup
    system = abm.system
    z, n = system.blocks.dipole.shape[:2]
    keys = jax.random.split(jax.random.PRNGKey(28), 4)
    d_dipole = 0.1 * jax.random.normal(keys[0], system.blocks.dipole.shape) / n
    d_wake = 0.1 * jax.random.normal(keys[1], system.blocks.wake.shape) / n
    rhs = jax.random.normal(keys[2], (z, n))
    weight = jax.random.normal(keys[3], (z, n))
    s0 = float(jax.random.uniform(jax.random.PRNGKey(5), minval=-0.5, maxval=0.5))

    def f(s):
        blocks = dataclasses.replace(system.blocks, dipole=system.blocks.dipole + s * d_dipole,
                                     wake=system.blocks.wake + s * d_wake)
        sys_s = ab.circulant_system(blocks, abm.body)
        phi, jump = ab.solve_all_blades(sys_s, rhs)
        return jnp.sum(weight * phi) + jnp.sum(jump**2)

    grad = float(jax.grad(f)(s0))
    h = 1e-5
    fd = (float(f(s0 + h)) - float(f(s0 - h))) / (2 * h)
    assert abs(grad - fd) < 1e-6 * max(abs(fd), 1.0)
    assert abs(fd) > 1e-3


def test_revolution_gradient_wrt_wake_amplitude_and_ship_speed(setup):
    """d(mean KT)/d(harmonic amplitude) and d(blade-0 KT at one angle)/d(V_S) through the whole
    quasi-steady revolution (sampling, all-blade solve, pressure, friction) against central
    finite differences at random admissible inputs (amplitude in [0.05, 0.2], V_S within
    10 % of the reference; steps 1e-4 / 1e-5 relative: truncation below 1e-7 relative)."""
    model, _, abm, conditions = setup
    rng = np.random.default_rng(7)
    amp0 = float(rng.uniform(0.05, 0.2))
    vs0 = SHIP_SPEED * float(rng.uniform(0.9, 1.1))
    ratio = _axial_ratio(model, conditions)
    n = conditions.shaft_speed_rps

    def f(amplitude, ship_speed):          # V_S moves V_A (and J) with the wake ratio fixed
        sampler = ab.harmonic_sampler(ratio, 0.0, 2)

        def sample(r, t):
            vx, vt, vr = sampler(r, t)
            return vx * (1.0 + amplitude * jnp.cos(2 * t)), vt, vr

        res = ab.quasi_steady_revolution(abm, sample, n, ship_speed, angles=8,
                                         conditions=conditions)
        return res.mean_thrust_coefficient + res.thrust_coefficient[3, 0]

    ga, gv = (float(g) for g in jax.grad(f, argnums=(0, 1))(amp0, vs0))
    ha, hv = 1e-4, 1e-5 * vs0
    fda = (float(f(amp0 + ha, vs0)) - float(f(amp0 - ha, vs0))) / (2 * ha)
    fdv = (float(f(amp0, vs0 + hv)) - float(f(amp0, vs0 - hv))) / (2 * hv)
    np.testing.assert_allclose(ga, fda, rtol=1e-6)
    np.testing.assert_allclose(gv, fdv, rtol=1e-6)
    assert abs(fda) > 1e-4 and abs(fdv) > 1e-3


@pytest.mark.slow
def test_blade_number_in_the_cruciform_wake(dtmb):
    """Issue 28 (paper section 4.1): in the cruciform model wake (harmonics 4, 8, 12, ...) a
    4-blade propeller has a large 4P total-thrust harmonic (all four blades load in phase) and a
    5-blade one a small 5P harmonic (its blades meet the deficits one at a time: a total
    harmonic at 5P needs wake harmonics 5, 10, 15: none). Measured on this coarse mesh:
    4P / mean 6.8e-2, 5P / mean 8e-16 (rounding); the bounds (> 1e-2, < 1e-6 and 100x apart)
    leave room for the mesh. Blade pitch and wake: DTMB 4119 with 4 or 5 blades,
    undisturbed sheet (the test is of the blade phasing, not of the loading)."""
    from diffprop.hull import wake_field

    mesh = MeshOptions(chordwise_panels=6, radial_panels=6, wake_panels=12,
                       hub_upstream_panels=3, hub_downstream_panels=3,
                       hub_circumferential_panels=3)
    field = wake_field.cruciform_wake(0.2, float(dtmb.hub_radius_ratio))
    sampler = partial(wake_field.sample, field)
    conditions = ow.OpenWaterConditions()
    n, d = conditions.shaft_speed_rps, float(dtmb.diameter_m)
    ship_speed = J * n * d / 0.8
    harm = {}
    for z in (4, 5):
        model = ow.prepare(dataclasses.replace(dtmb, blades=z), mesh)
        pitch = ow.undisturbed_wake_pitch(model, jnp.asarray(J), 0.5)
        abm = ab.prepare_all_blades(model, ow.wake_nodes_for(model, pitch))
        res = ab.quasi_steady_revolution(abm, sampler, n, ship_speed, angles=24,
                                         conditions=conditions)
        amp = np.asarray(res.thrust_harmonics)
        harm[z] = amp[z] / amp[0]
        assert np.asarray(res.blade_thrust_harmonics)[4] > 1e-2 * amp[0] / z
    assert harm[4] > 1e-2
    assert harm[5] < 1e-6
    assert harm[4] > 100 * harm[5]


def test_pressure_kutta_uniform_wake_reproduces_open_water(setup):
    """The all-blade pressure Kutta (Newton per angle on the Z MC jumps, exact Jacobian) in a
    uniform wake equals key-blade open water with the pressure Kutta on the same sheet: the
    same equations, the same start (the Morino jumps) and the same damped Newton steps, so
    the jumps agree to rounding (1e-9 of the peak) and the iteration counts are equal."""
    model, _, abm, conditions = setup
    settings = dataclasses.replace(LINEAR, kutta="pressure")
    point = ow.solve_point(model, J, conditions, settings)
    res = ab.quasi_steady_revolution(abm, ab.uniform_sampler(_axial_ratio(model, conditions)),
                                     conditions.shaft_speed_rps, SHIP_SPEED, angles=3,
                                     conditions=conditions, kutta="pressure")
    assert bool(point.flow.kutta_converged) and bool(np.all(res.kutta_converged))
    np.testing.assert_array_equal(res.kutta_iterations, float(point.flow.kutta_iterations))
    peak = float(jnp.max(jnp.abs(point.flow.wake_jump)))
    np.testing.assert_allclose(res.wake_jump, np.broadcast_to(point.flow.wake_jump,
                                                              res.wake_jump.shape),
                               rtol=0, atol=1e-9 * peak)
    np.testing.assert_allclose(res.total_thrust_coefficient,
                               float(point.forces.thrust_coefficient), rtol=1e-9)
    np.testing.assert_allclose(res.total_torque_coefficient,
                               float(point.forces.torque_coefficient), rtol=1e-9)
    np.testing.assert_allclose(res.kutta_residual, float(point.flow.kutta_residual), rtol=1e-6)
    # the pressure form moved the jumps away from the Morino ones it started from
    linear = ab.quasi_steady_revolution(abm, ab.uniform_sampler(_axial_ratio(model, conditions)),
                                        conditions.shaft_speed_rps, SHIP_SPEED, angles=3,
                                        conditions=conditions)
    assert float(jnp.max(jnp.abs(linear.wake_jump - res.wake_jump))) > 1e-3 * peak


def test_axisymmetric_swirling_wake_matches_the_mean_wake_solve(setup):
    """An axisymmetric wake with radial variation and swirl through the all-blade path equals
    the key-blade solve in that radial inflow (``bem.behind.solve_in_wake``, linear Kutta,
    its own sheet): the two paths map the wake-table tangential sign to the solver frame
    independently (V_T = omega r - rotation v_t), so a sign slip in either would show here.
    Tolerance 1e-9: rounding, both solve the same equations on the same sheet."""
    from diffprop.bem import behind

    model, _, _, conditions = setup
    prop = model.propeller
    radius, n = float(prop.radius_m), conditions.shaft_speed_rps
    r = np.linspace(float(prop.hub_radius_ratio), 1.0, 9) * radius
    va = J * n * float(prop.diameter_m)
    vx = va * (0.85 + 0.3 * (r / radius) ** 0.5)
    vt = 0.08 * va * np.sin(np.pi * r / radius)             # swirl with the rotation
    inflow = behind.radial_inflow(r, vx, vt)
    point = behind.solve_in_wake(model, inflow, n, conditions, LINEAR)

    def sampler(r_R, theta):
        ax, tan = inflow.at(r_R * radius)
        return ax / SHIP_SPEED, tan / SHIP_SPEED, jnp.zeros_like(ax)

    abm = ab.prepare_all_blades(model, point.wake_nodes)
    res = ab.quasi_steady_revolution(abm, sampler, n, SHIP_SPEED, angles=3,
                                     conditions=conditions,
                                     mean_axial_speed_m_s=point.mean_axial_speed_m_s)
    np.testing.assert_allclose(res.total_thrust_coefficient,
                               float(point.forces.thrust_coefficient), rtol=1e-9)
    np.testing.assert_allclose(res.total_torque_coefficient,
                               float(point.forces.torque_coefficient), rtol=1e-9)
    np.testing.assert_allclose(float(res.efficiency), float(point.forces.efficiency), rtol=1e-9)
    np.testing.assert_allclose(res.wake_jump[0, 0], point.flow.wake_jump, rtol=0,
                               atol=1e-9 * float(jnp.max(jnp.abs(point.flow.wake_jump))))
    np.testing.assert_allclose(res.section_tangential_m_s[0, 0],
                               2 * np.pi * n * np.asarray(model.strips.radius_m)
                               - prop.rotation * np.asarray(inflow.at(model.strips.radius_m)[1]),
                               rtol=1e-12)
