"""Key-blade steady solve in a radial (circumferential-mean) inflow (issue 28, item 2).

DTMB 4119 on a coarse mesh (8 x 8 per blade, wake 16 panels, small hub) at n = 10 rps with
a mean inflow of J = 0.833: every check compares two solves on the same mesh, so the mesh's
discretisation error cancels and the checks see the inflow's effect alone. All inflows use
the same 9 radial nodes, so the solves share one compiled program.
"""

import dataclasses
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import diffprop  # noqa: F401
from diffprop.bem import behind
from diffprop.bem import openwater as ow
from diffprop.bem.cavitation import CavitationConditions
from diffprop.bem.kinematics import mean_axial_speed, radial_inflow_velocity
from diffprop.design import bounds, make_design_space
from diffprop.design.evaluate import behind_function
from diffprop.geometry.mesh import MeshOptions
from diffprop.io.case import load_case
from diffprop.io.propeller import load_propeller

MESH = MeshOptions(chordwise_panels=8, radial_panels=8, wake_panels=16,
                   hub_upstream_panels=4, hub_downstream_panels=4, hub_circumferential_panels=4)
N_RPS = 10.0
J = 0.833
CONDITIONS = ow.OpenWaterConditions(shaft_speed_rps=N_RPS, reynolds_07R=None,
                                    kinematic_viscosity=1.14e-6)


def _propeller(rotation=1):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prop = load_propeller(load_case("dtmb4119"))
    return dataclasses.replace(prop, rotation=rotation)


@pytest.fixture(scope="module")
def setup():
    prop = _propeller()
    model = ow.prepare(prop, MESH)
    va = J * N_RPS * prop.diameter_m
    nodes = np.linspace(prop.hub_radius_ratio * prop.radius_m, prop.radius_m, 9)
    return prop, model, va, nodes


def _solve(model, inflow, settings=None):
    return behind.solve_in_wake(model, inflow, N_RPS, CONDITIONS, settings)


def test_uniform_inflow_reproduces_open_water(setup):
    """A uniform v_x = V_A, v_t = 0 through the behind path (local inflow at every panel,
    local section speed, local wake pitch, J from the volumetric mean) gives the open-water
    KT, KQ, eta at J = V_A / (n D) to 1e-10 (the two paths differ only in rounding: measured
    ~3e-16), with the aligned wake converged in both."""
    prop, model, va, nodes = setup
    ref = ow.solve_point(model, J, CONDITIONS)
    point = _solve(model, behind.radial_inflow(nodes, np.full(9, va)))
    assert bool(point.wake_converged) and bool(ref.wake_converged)
    assert abs(float(point.advance_ratio) - J) < 1e-12
    for name in ("thrust_coefficient", "torque_coefficient", "efficiency",
                 "thrust_coefficient_inviscid"):
        a, b = float(getattr(point.forces, name)), float(getattr(ref.forces, name))
        assert abs(a - b) < 1e-10 * abs(b), (name, a, b)
    # the local Cp's dynamic pressure is the open-water section speed
    np.testing.assert_allclose(np.asarray(point.section_speed_m_s),
                               np.asarray(ow.section_speed(model, J, CONDITIONS)), rtol=1e-13)


def test_volumetric_mean_is_exact_for_the_interpolant(setup):
    """mean_axial_speed integrates v_x r dr exactly: a linear profile v_x = a + b r (pchip
    reproduces linear data) has the closed-form mean a + b (2/3)(R^3 - r_h^3)/(R^2 - r_h^2);
    agreement to 1e-14."""
    prop, _, _, nodes = setup
    rh, rt = prop.hub_radius_ratio * prop.radius_m, prop.radius_m
    a, b = 1.5, 4.0
    inflow = behind.radial_inflow(nodes, a + b * nodes)
    exact = a + b * (2.0 / 3.0) * (rt**3 - rh**3) / (rt**2 - rh**2)
    assert abs(float(mean_axial_speed(inflow, rh, rt)) - exact) < 1e-14 * exact


def test_inflow_velocity_signs():
    """The wake-table tangential component (positive clockwise seen from aft) in the solver
    frame: at the point (0, r, 0) on +y, clockwise seen from aft (x toward the viewer, y to
    the right, z up) is toward -z; and a right-handed blade's relative flow there is +z
    (-Omega x x, Omega = -2 pi n e_x). So v_t > 0 (swirl with the rotation) lowers the
    relative tangential speed by exactly v_t."""
    r, vt = 0.1, 0.7
    inflow = behind.radial_inflow([0.05, 0.2], [2.0, 2.0], [vt, vt])
    v = radial_inflow_velocity(jnp.array([[0.0, r, 0.0]]), inflow, N_RPS, 1)[0]
    np.testing.assert_allclose(np.asarray(v), [2.0, 0.0, 2 * np.pi * N_RPS * r - vt],
                               rtol=1e-14)
    v_left = radial_inflow_velocity(jnp.array([[0.0, r, 0.0]]), inflow, N_RPS, -1)[0]
    np.testing.assert_allclose(np.asarray(v_left), [2.0, 0.0, -2 * np.pi * N_RPS * r - vt],
                               rtol=1e-14)


def test_radial_deficit_shifts_loading_to_the_slow_radii(setup):
    """Lower axial inflow inboard and higher outboard, same volumetric mean (so the same J):
    the inner sections see a larger angle of attack and carry more circulation, the outer
    ones less (the wake-adapted loading shift, Kerwin & Lee 1978). Checked per strip: the
    circulation rises at the two innermost strips (r/R 0.28, 0.43; measured +63 %, +38 %)
    and falls at the two strips at r/R 0.82, 0.90 (-13 %, -22 %) against the uniform inflow
    of the same mean, by more than 1 % of the peak (the profile v_x = V_A (0.7 + 0.5 (r -
    r_h) / (R - r_h)), rescaled to the mean, changes the angle of attack by several degrees).
    The two tip strips (r/R > 0.95) are left out: on this 8-strip mesh their circulation
    follows the aligned sheet's pitch against the blade's at the tip rather than the local
    angle of attack (in open water, G(0.96 R) / G(0.90 R) goes from 0.27 at J = 0.833 to
    0.89 at J = 1.05, where the undisturbed sheet gives a smooth fall), and the wake's tip
    inflow of 1.19 V_A is a local J of 0.99, where that ratio is high."""
    prop, model, va, nodes = setup
    rh, rt = nodes[0], nodes[-1]
    profile = 0.7 + 0.5 * (nodes - rh) / (rt - rh)
    shaped = behind.radial_inflow(nodes, profile)
    profile = profile * va / float(mean_axial_speed(shaped, rh, rt))
    uniform = _solve(model, behind.radial_inflow(nodes, np.full(9, va)))
    wake = _solve(model, behind.radial_inflow(nodes, profile))
    assert abs(float(wake.advance_ratio) - J) < 1e-12
    assert bool(wake.wake_converged)
    g_u, g_w = np.asarray(uniform.circulation), np.asarray(wake.circulation)
    peak = np.abs(g_u).max()
    assert np.all(g_w[:2] - g_u[:2] > 0.01 * peak), (g_w, g_u)
    assert np.all(g_u[4:6] - g_w[4:6] > 0.01 * peak), (g_w, g_u)
    # and a uniform deficit (lower v_x everywhere, lower mean) raises the thrust at fixed n
    slow = _solve(model, behind.radial_inflow(nodes, np.full(9, 0.9 * va)))
    assert float(slow.forces.thrust_N) > 1.02 * float(uniform.forces.thrust_N)


def test_swirl_against_the_rotation_raises_thrust(setup):
    """A pure tangential inflow against the rotation (v_t < 0 for a right-handed propeller:
    counter-clockwise seen from aft) raises the relative tangential speed, the angle of
    attack and the thrust at fixed n; one with the rotation lowers them. |v_t| = 0.1 V_A
    changes KT by several per cent; required: beyond 1 % either way."""
    prop, model, va, nodes = setup
    base = _solve(model, behind.radial_inflow(nodes, np.full(9, va)))
    against = _solve(model, behind.radial_inflow(nodes, np.full(9, va), np.full(9, -0.1 * va)))
    along = _solve(model, behind.radial_inflow(nodes, np.full(9, va), np.full(9, 0.1 * va)))
    kt0 = float(base.forces.thrust_coefficient)
    assert float(against.forces.thrust_coefficient) > 1.01 * kt0
    assert float(along.forces.thrust_coefficient) < 0.99 * kt0
    assert bool(against.wake_converged) and bool(along.wake_converged)


def test_left_handed_mirror_sees_the_swirl_reversed(setup):
    """The sign convention end to end: the wake's v_t is fixed to the vehicle (clockwise seen
    from aft), so a left-handed propeller (the mirror z -> -z of the right-handed one) in v_t
    meets the same relative flow as the right-handed one in -v_t. Mirror images have equal
    KT and KQ up to rounding (bound 1e-9 relative; the two meshes are exact mirrors)."""
    prop, model, va, nodes = setup
    left = ow.prepare(_propeller(rotation=-1), MESH)
    swirl = 0.1 * va
    right_point = _solve(model, behind.radial_inflow(nodes, np.full(9, va), np.full(9, -swirl)))
    left_point = _solve(left, behind.radial_inflow(nodes, np.full(9, va), np.full(9, swirl)))
    for name in ("thrust_coefficient", "torque_coefficient"):
        a = float(getattr(left_point.forces, name))
        b = float(getattr(right_point.forces, name))
        assert abs(a - b) < 1e-9 * abs(b), (name, a, b)


def test_bad_inflow_is_a_one_line_error(setup):
    """Inflows that do not cover the blade or are not physical are refused with one line
    naming the problem."""
    prop, model, va, nodes = setup
    with pytest.raises(ValueError, match="must cover the blade's hub..tip"):
        _solve(model, behind.radial_inflow(nodes[2:], np.full(7, va)))
    with pytest.raises(ValueError, match="strictly increasing"):
        behind.radial_inflow(nodes[::-1], np.full(9, va))
    with pytest.raises(ValueError, match="axial_m_s must be > 0"):
        behind.radial_inflow(nodes, np.zeros(9))
    with pytest.raises(ValueError, match="shaft_speed_rps must be > 0"):
        behind.solve_in_wake(model, behind.radial_inflow(nodes, np.full(9, va)), 0.0)


def _gradient_check(settings, seed, rtol):
    """AD (one reverse pass for each of KT, KQ, T w.r.t. (x, n)) against central FD along a
    random direction in the scaled design space (step 1e-3, as tests/test_design_gradients.py,
    whose docstring gives the noise and truncation budget) and in n (step 1e-5 n: the KS
    aggregates of the margin (sharpness 200) curve sharply where two strips' margins nearly
    tie, so the central difference's truncation error in the margin was 2e-5 at a step of
    1e-4 n and 2e-7 at 1e-5 n, converging to AD; the solves' noise, ~1e-12 in KT, stays
    below 1e-6 of the quotient at that step)."""
    prop = _propeller()
    space = make_design_space(prop, ("pitch", "skew", "chord", "camber"), control_points=3)
    lo, hi = bounds(space)
    rng = np.random.default_rng(seed)
    x = jnp.asarray(lo + (hi - lo) * rng.uniform(0.3, 0.7, lo.size))      # random admissible
    va = J * N_RPS * prop.diameter_m
    nodes = np.linspace(prop.hub_radius_ratio * prop.radius_m, prop.radius_m, 9)
    r_r = nodes / prop.radius_m
    inflow = behind.radial_inflow(nodes, va * (0.75 + 0.4 * r_r), -0.05 * va * (1.0 - r_r))
    n0 = N_RPS * rng.uniform(0.9, 1.1)                                   # random shaft speed
    f = behind_function(space, inflow, n0, mesh_options=MESH, conditions=CONDITIONS,
                        settings=settings, x_ref=x, blade_angles=8,
                        cavitation=CavitationConditions(shaft_depth_m=0.4,
                                                        atmospheric_pressure_Pa=101325.0,
                                                        vapour_pressure_Pa=2300.0))
    keys = ("KT", "KQ", "thrust_N", "cavitation_margin_soft")

    def scalars(x, n):
        out = f(x, shaft_speed_rps=n)
        return jnp.stack([out[k] for k in keys])

    jx, jn = jax.jacrev(scalars, argnums=(0, 1))(x, jnp.asarray(n0))
    jx, jn = np.asarray(jx), np.asarray(jn)
    assert np.all(np.isfinite(jx)) and np.all(np.isfinite(jn))
    u = rng.normal(size=lo.size)
    v = jnp.asarray(u / np.linalg.norm(u) * (hi - lo))
    h = 1e-3
    fd_x = (np.asarray(scalars(x + h * v, n0)) - np.asarray(scalars(x - h * v, n0))) / (2 * h)
    hn = 1e-5 * n0
    fd_n = (np.asarray(scalars(x, n0 + hn)) - np.asarray(scalars(x, n0 - hn))) / (2 * hn)
    ad_x = jx @ np.asarray(v)
    for k, name in enumerate(keys):
        assert abs(ad_x[k] / fd_x[k] - 1.0) < rtol, (name, "x", ad_x[k], fd_x[k])
        assert abs(jn[k] / fd_n[k] - 1.0) < rtol, (name, "n", jn[k], fd_n[k])
    out = f(x)
    assert bool(out["kutta_converged"]) and bool(out["wake_converged"])
    # the KS aggregate lies below the hard minimum, by at most log(count) / sharpness
    soft, hard = float(out["cavitation_margin_soft"]), float(out["cavitation_margin_min"])
    assert hard - np.log(out["cavitation_margin"].size) / 200.0 <= soft <= hard
    return f, x


def test_gradients_in_x_and_shaft_speed_undisturbed_wake():
    """KT, KQ, T and the aggregated cavitation margin behind the hull: AD vs central FD
    w.r.t. the design vector (random direction, random admissible design) and the shaft
    speed (random n near 10 rps), undisturbed wake pitch (which depends on n through
    2 pi r v_x / (omega r - v_t)), within 1e-5 relative (the budget of
    tests/test_design_gradients.py; measured ~1e-7)."""
    _gradient_check(ow.SolverSettings(kutta="pressure", wake_pitch="undisturbed"), seed=4,
                    rtol=1e-5)


@pytest.mark.slow
def test_gradients_in_x_and_shaft_speed_aligned_wake():
    """As above through the implicit fixed point of the wake alignment (custom VJP), the
    design model: within 1e-5 (measured: dT/dn 1e-10, d T along x 3e-8 relative)."""
    _gradient_check(ow.SolverSettings(kutta="pressure", wake_pitch="aligned"), seed=9,
                    rtol=1e-5)
