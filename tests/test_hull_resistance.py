"""resistance(): composition, given vs estimate, and gradients vs central differences."""

import jax
import numpy as np
import pytest

from diffprop.errors import CaseError
from diffprop.fluid import KNOT_M_S, water_properties
from diffprop.hull import Condition, explicit_hull, given_curve, resistance
from diffprop.hull.friction import ittc57_friction_coefficient
from diffprop.hull.hull import hull_wetted_area

WATER = water_properties("sea", 15.0)
V8 = 8.0 * KNOT_M_S


def test_estimate_composition_by_hand():
    """Given S and k: RT = (CF (1+k) + CA) 1/2 rho V^2 S with CF at Rn = V L / nu."""
    hull = explicit_hull(21.5, 3.5, wetted_area_m2=200.0, form_factor=0.1,
                         correlation_allowance=4e-4)
    r = resistance(hull, WATER, V8)
    rn = V8 * 21.5 / float(WATER.kinematic_viscosity_m2_s)
    ct = float(ittc57_friction_coefficient(rn)) * 1.1 + 4e-4
    rt = ct * 0.5 * float(WATER.density_kg_m3) * V8**2 * 200.0
    assert float(r.reynolds_number) == pytest.approx(rn, rel=1e-14)
    assert float(r.total_resistance_N) == pytest.approx(rt, rel=1e-12)
    assert float(r.effective_power_W) == pytest.approx(rt * V8, rel=1e-12)
    assert r.source == "estimate"


def test_near_surface_adds_a_positive_wave_term_that_vanishes_deep():
    hull = explicit_hull(21.5, 3.5, correlation_allowance=4e-4)
    deep = resistance(hull, WATER, V8, Condition(name="submerged"))
    near = resistance(hull, WATER, V8, Condition(axis_depth_m=5.5, name="surface"))
    far = resistance(hull, WATER, V8, Condition(axis_depth_m=60.0, name="far"))
    assert float(near.wave_coefficient) > 0.0
    assert float(near.total_resistance_N) > float(deep.total_resistance_N)
    assert float(far.total_resistance_N) == pytest.approx(float(deep.total_resistance_N),
                                                          rel=1e-12)


def test_given_curve_replaces_the_estimate_and_is_exact_at_points():
    v_kn = np.array([2.0, 4.0, 6.0, 8.0, 10.0])
    rt_n = np.array([700.0, 2400.0, 5100.0, 8800.0, 13300.0])
    cond = Condition(given_resistance=given_curve(v_kn * KNOT_M_S, rt_n, x_label="V_kn",
                                                  x_scale=KNOT_M_S), name="c")
    hull = explicit_hull(21.5, 3.5)
    r = resistance(hull, WATER, v_kn * KNOT_M_S, cond)
    assert r.source == "given"
    assert np.array_equal(np.asarray(r.total_resistance_N), rt_n)
    assert np.all(np.isnan(np.asarray(r.friction_coefficient)))
    q_s = 0.5 * float(WATER.density_kg_m3) * (v_kn * KNOT_M_S) ** 2 * float(hull_wetted_area(hull))
    assert np.allclose(np.asarray(r.total_coefficient), rt_n / q_s, rtol=1e-14)
    est = resistance(hull, WATER, V8, cond, source="estimate")
    assert est.source == "estimate" and float(est.total_resistance_N) < 8800.0
    with pytest.raises(CaseError, match="outside the given curve"):
        resistance(hull, WATER, 11.0 * KNOT_M_S, cond)


@pytest.mark.parametrize("speed", [-1.0, 0.0, float("nan")])
def test_bad_speed_is_a_case_error(speed):
    with pytest.raises(CaseError, match="speed") as exc:
        resistance(explicit_hull(21.5, 3.5), WATER, speed)
    assert "\n" not in str(exc.value)


def test_shallow_condition_refused_by_the_estimate():
    with pytest.raises(CaseError, match="give a curve"):
        resistance(explicit_hull(21.5, 3.5), WATER, V8, Condition(axis_depth_m=4.0, name="s"))


def _rt(length, diameter, speed, depth):
    cond = Condition(axis_depth_m=depth, name="c") if depth is not None else None
    hull = explicit_hull(length, diameter, correlation_allowance=4e-4)
    return resistance(hull, WATER, speed, cond).total_resistance_N


def _check_grad(x, depth):
    """AD vs central differences, relative step 1e-4 (truncation ~1e-8 of the curvature,
    round-off ~1e-12): required agreement 1e-6 relative."""
    grads = jax.grad(lambda *a: _rt(*a, depth), argnums=(0, 1, 2))(*x)
    for i, g in enumerate(grads):
        h = 1e-4 * x[i]
        xp, xm = list(x), list(x)
        xp[i] += h
        xm[i] -= h
        fd = (float(_rt(*xp, depth)) - float(_rt(*xm, depth))) / (2 * h)
        assert float(g) == pytest.approx(fd, rel=1e-6), (i, x, depth)


@pytest.mark.parametrize("depth", [None, 7.0])
def test_grad_of_rt_at_8_kn_wrt_length_diameter_speed(depth):
    _check_grad((21.5, 3.5, V8), depth)


def test_grad_at_random_admissible_hulls():
    rng = np.random.default_rng(2026)
    for _ in range(2):
        length = rng.uniform(10.0, 60.0)
        diameter = length / rng.uniform(5.0, 10.0)
        speed = rng.uniform(2.0, 12.0) * KNOT_M_S
        depth = rng.uniform(1.6, 3.0) * diameter
        _check_grad((length, diameter, speed), depth)
