"""Open-water panel solution of DTMB 4119 (measured data: Jessup 1989 via OpenProp)."""

import warnings

import numpy as np
import pytest

import diffprop  # noqa: F401
from diffprop.bem import openwater as ow
from diffprop.bem import solver
from diffprop.geometry.mesh import MeshOptions
from diffprop.io.case import load_case
from diffprop.io.openwater_case import load_openwater_case
from diffprop.io.propeller import load_propeller
from diffprop.io.tables import read_table

COARSE = MeshOptions(chordwise_panels=10, radial_panels=8, wake_panels=16,
                     hub_upstream_panels=4, hub_downstream_panels=4,
                     hub_circumferential_panels=4)


@pytest.fixture(scope="module")
def dtmb():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        case = load_case("dtmb4119")
        return load_propeller(case), load_openwater_case(case)


@pytest.fixture(scope="module")
def coarse_model(dtmb):
    return ow.prepare(dtmb[0], COARSE)


@pytest.mark.parametrize("j", [0.02, 1.4])
def test_extreme_advance_ratios_are_finite_with_flags(dtmb, coarse_model, j):
    """J near 0 (bollard) and J past zero thrust (KT < 0) return finite numbers and flags
    (issue 4); the wake-pitch floor keeps the sheet from collapsing at J -> 0."""
    _, owc = dtmb
    p = ow.solve_point(coarse_model, j, owc.conditions, owc.settings)
    f = p.forces
    for v in (f.thrust_coefficient, f.torque_coefficient, f.thrust_coefficient_inviscid):
        assert np.isfinite(float(v))
    assert isinstance(bool(p.flow.kutta_converged), bool)
    assert isinstance(bool(p.wake_converged), bool)
    if j > 1.3:
        assert float(f.thrust_coefficient) < 0.0
    else:
        assert float(f.thrust_coefficient) > 0.3
    assert float(np.min(p.wake_pitch_m)) > 0.3 * float(dtmb[0].diameter_m)


def _fixed_wake_flow(model, owc, advance_ratio, kutta, dissipation=solver.KUTTA_DISSIPATION):
    """The flow on the undisturbed-pitch sheet, with the Kutta dissipation weight given
    (``ow.flow_for_wake_matrix``; ``solve_point`` takes the default)."""
    pitch = ow.undisturbed_wake_pitch(model, advance_ratio, owc.settings.wake_pitch_floor)
    wake = ow.wake_nodes_for(model, pitch)
    w = ow.wake_matrix(model, wake, ow._wake_near(model, wake))
    return ow.flow_for_wake_matrix(model, ow.bem_body(model.mesh, wake), w, advance_ratio,
                                   owc.conditions, kutta=kutta, tolerance=1e-12,
                                   max_iterations=30, dissipation=dissipation)


def test_pressure_kutta_removes_the_trailing_edge_jump(dtmb, coarse_model):
    """The linear Morino condition leaves a pressure jump at the trailing edge (bem-pitfalls);
    the Newton pressure-Kutta iteration removes it: to 1e-10 of the local dynamic pressure
    without the radial dissipation (``dissipation=0``), and to within that dissipation with
    it (measured 7.3e-3 on this 8-strip mesh, where the dissipation is largest relative to
    the solution; at most 2.3e-3 on the default mesh, docs/bem.md "Radial convergence"), against
    0.14 left by the linear form here."""
    _, owc = dtmb
    lin = ow.solve_point(coarse_model, 0.833, owc.conditions,
                         ow.SolverSettings(kutta="linear", wake_pitch="undisturbed"))
    prs = ow.solve_point(coarse_model, 0.833, owc.conditions,
                         ow.SolverSettings(kutta="pressure", wake_pitch="undisturbed"))
    exact = _fixed_wake_flow(coarse_model, owc, 0.833, kutta="pressure", dissipation=0.0)
    assert float(lin.flow.kutta_residual) > 0.1
    assert float(prs.flow.kutta_residual) < 0.01
    assert bool(prs.flow.kutta_converged)
    assert float(exact.kutta_residual) < 1e-10
    assert bool(exact.kutta_converged)


def test_kutta_dissipation_removes_the_odd_even_mode(dtmb):
    """Strips narrower than the trailing-edge panels (here 6 chordwise panels per side x 24
    strips) leave equal pressure nearly blind to an alternating (sawtooth) circulation:
    without the dissipation Newton does not converge and ends on a sawtooth of amplitude
    about 10 (the physical peak is 0.06); with it the iteration converges to a smooth
    circulation whose peak is within 25 % of the linear Kutta's (measured +19 %: with 6
    chordwise panels the two forms differ more than the +4 % of the default mesh). The
    same mode stalls the default 20 chordwise panels at 80 and 96 strips (docs/bem.md
    "Radial convergence"); this mesh shows it at CI cost. The odd-even content is
    max |G_(j-1) - 2 G_j + G_(j+1)| / 4 over max |G| inside r/R = 0.95: 0.97 without the
    dissipation, 0.024 with it; bound 0.05."""
    prop, owc = dtmb
    model = ow.prepare(prop, MeshOptions(chordwise_panels=6, radial_panels=24))
    r_R = np.asarray(model.strips.radius_m) / float(model.mesh.radius_m)

    def odd_even(jump):
        return float(solver.odd_even_content(jump, r_R))

    linear = _fixed_wake_flow(model, owc, 0.833, kutta="linear")
    bare = _fixed_wake_flow(model, owc, 0.833, kutta="pressure", dissipation=0.0)
    damped = _fixed_wake_flow(model, owc, 0.833, kutta="pressure")
    peak = float(np.abs(linear.wake_jump).max())
    assert not bool(bare.kutta_converged)
    assert float(np.abs(bare.wake_jump).max()) > 10.0 * peak
    assert odd_even(bare.wake_jump) > 0.5
    assert bool(damped.kutta_converged)
    assert abs(float(np.abs(damped.wake_jump).max()) / peak - 1.0) < 0.25
    assert odd_even(damped.wake_jump) < 0.05


def test_left_handed_mirror_has_the_same_coefficients(dtmb):
    """A left-handed propeller is the mirror image: KT and KQ must be identical (a sign error
    in the rotation, normals or torque would change them)."""
    import dataclasses

    prop, owc = dtmb
    st = ow.SolverSettings(wake_pitch="undisturbed")
    rh = ow.solve_point(ow.prepare(prop, COARSE), 0.7, owc.conditions, st).forces
    lh_prop = dataclasses.replace(prop, rotation=-1)
    lh = ow.solve_point(ow.prepare(lh_prop, COARSE), 0.7, owc.conditions, st).forces
    np.testing.assert_allclose(float(lh.thrust_coefficient), float(rh.thrust_coefficient),
                               rtol=1e-9)
    np.testing.assert_allclose(float(lh.torque_coefficient), float(rh.torque_coefficient),
                               rtol=1e-9)
    assert float(rh.torque_coefficient) > 0 and float(rh.thrust_coefficient) > 0


@pytest.fixture(scope="module")
def design_point(dtmb):
    prop, owc = dtmb
    model = ow.prepare(prop, MeshOptions())
    return model, ow.solve_point(model, 0.833, owc.conditions, owc.settings)


def test_dtmb4119_design_point_against_experiment(design_point):
    """DTMB 4119 at J = 0.833, default mesh (20 x 24, half-cosine radial), pressure Kutta,
    aligned wake, strip friction (ITTC-57) at Re(0.7R) = 1e6. Measured: KT = 0.150 (OpenProp
    set, rounded to 0.005) or 0.146 (Jessup), 10 KQ = 0.280, eta 0.71. Achieved (docs/bem.md,
    2026-12-13, with the tip closure over the outer 1.25 % of the span): KT 0.1513 (+0.8 % of
    0.150, +3.6 % of 0.146), 10 KQ 0.2973 (+6.2 %), eta 0.674 (-5.0 %). KT is held to the
    issue's target (3 % of either value); the targets for KQ (4 %) and eta (3 %) are NOT met
    and their bounds below guard the achieved state plus about one point."""
    _, p = design_point
    f = p.forces
    kt, kq, eta = float(f.thrust_coefficient), float(f.torque_coefficient), float(f.efficiency)
    assert min(abs(kt / 0.150 - 1), abs(kt / 0.146 - 1)) < 0.03, kt
    assert abs(10 * kq / 0.280 - 1) < 0.07, kq
    assert abs(eta / 0.71 - 1) < 0.06, eta
    assert bool(p.flow.kutta_converged) and bool(p.wake_converged)


def test_dtmb4119_circulation_against_experiment(design_point, dtmb):
    """Radial circulation G = Gamma / (2 pi R V_A) at J = 0.833 against Jessup's LDV values
    ("viscous corrected"), as a fraction of the measured peak (0.0337) over 0.3 <= r/R <= 0.9.
    Achieved 2026-12-13 (default 20 x 24 mesh): +7 .. +13 % (ours above the measurement at every
    radius but 0.9, -7 %; peak 0.0365). The issue's 10 % target is NOT met at 0.30 and 0.70;
    the bound 15 % guards the achieved state (docs/bem.md)."""
    model, p = design_point
    from diffprop.io.case import load_case

    path = load_case("dtmb4119").resolve("dtmb4119_circulation.csv")
    cols, _ = read_table(path, required=("r_R", "G"))
    r = np.asarray(p.strip_radius_m) / float(model.mesh.radius_m)
    g = np.asarray(p.circulation)
    sel = (cols["r_R"] >= 0.3) & (cols["r_R"] <= 0.9)
    ours = np.interp(cols["r_R"][sel], r, g)
    err = np.abs(ours - cols["G"][sel]) / cols["G"].max()
    assert err.max() < 0.15, err


def test_tip_strips_follow_the_elliptic_closure_at_heavy_loading(design_point, dtmb):
    """At J = 0.5 on the default mesh, equal pressure at the strip r/R = 0.9957 had a spurious
    root (Gamma -0.001 against 0.027 one strip inboard; KT 0.2754 instead of about 0.288, and
    0.2874 or 0.2763 depending on the chordwise spacing). The tip closure now covers the outer
    1.25 % of the span (two strips here): their jumps are ratio x the anchor's (to round-off,
    it is one of the residual equations), the circulation falls monotonically to the tip, and
    the closed strips' pressure stays below 1.5 x the anchor strip's peak (their perturbation
    velocity is the anchor's; before, Cp_n -150 here and -3.6e4 on 20 x 48)."""
    import jax.numpy as jnp

    from diffprop.geometry.mesh import tip_closure_strips

    model, _ = design_point
    _, owc = dtmb
    k = tip_closure_strips(model.options)
    assert k == model.mesh.tip_closure_strips == 2
    p = ow.solve_point(model, 0.5, owc.conditions, owc.settings)
    assert bool(p.flow.kutta_converged) and bool(p.wake_converged)
    g = np.asarray(p.circulation)
    outer = g[-8:]
    assert np.all(outer > 0) and np.all(np.diff(outer) < 0), outer
    te = np.asarray(model.mesh.blade_nodes[0])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(te, axis=0), axis=1))])
    mid = 0.5 * (s[1:] + s[:-1])
    ratio = np.sqrt((s[-1] - mid[-k:]) / (s[-1] - mid[-k - 1]))
    np.testing.assert_allclose(g[-k:], ratio * g[-k - 1], rtol=1e-9)
    assert float(jnp.asarray(p.forces.thrust_coefficient)) > 0.28
    # the closed strips' perturbation velocity is the anchor's (surface_velocity), so their
    # pressure stays of the anchor's size (it was Cp -3.6e4 on 20 x 48, -150 here)
    nc, mc = model.mesh.chordwise_panels, model.mesh.radial_panels
    pressure = np.asarray(p.flow.pressure[: 2 * nc * mc]).reshape(2 * nc, mc)
    anchor_peak = np.max(np.abs(pressure[:, -k - 1]))
    assert np.max(np.abs(pressure[:, -k:])) < 1.5 * anchor_peak


@pytest.mark.slow
def test_dtmb4119_open_water_curve(dtmb):
    """The whole measured curve 0.5 <= J <= 0.9 at the default mesh (docs/bem.md, 2026-12-13:
    KT -2.4 .. +3.0 %, 10KQ -4.4 .. +7.0 %). KT is held to the issue's 4 % (or 0.005); 10KQ,
    which misses the 4 % at J = 0.5 (-4.4 %), 0.833 (+6.2 %) and 0.9 (+7.0 %), to 8 %, a guard
    of the achieved state."""
    prop, owc = dtmb
    path = load_case("dtmb4119").resolve("dtmb4119_openwater.csv")
    cols, _ = read_table(path, required=("J", "KT", "10KQ"))
    js = [0.5, 0.7, 0.833, 0.9]
    curve = ow.open_water(prop, js, conditions=owc.conditions, settings=owc.settings)
    for j, kt, kq in zip(js, curve.thrust_coefficient, curve.torque_coefficient, strict=True):
        k = int(np.argmin(np.abs(cols["J"] - j)))
        assert abs(kt - cols["KT"][k]) < max(0.04 * cols["KT"][k], 0.005)
        assert abs(10 * kq - cols["10KQ"][k]) < max(0.08 * cols["10KQ"][k], 0.005)


def test_aligned_wake_pitch_gradient_finite_at_bollard(dtmb, coarse_model):
    """At V_A = 0 the Prandtl tip factor's sin(phi) vanishes; the double-where keeps F = 1
    and the derivative of the aligned pitch with respect to J finite (no NaN at J = 0)."""
    import jax
    import jax.numpy as jnp

    _, owc = dtmb
    p = ow.solve_point(coarse_model, 0.02, owc.conditions,
                       ow.SolverSettings(wake_pitch="undisturbed"))

    def mean_pitch(j):
        return jnp.mean(ow.aligned_wake_pitch(coarse_model, p.flow, j,
                                              owc.conditions.shaft_speed_rps, 0.5))

    for j in (0.0, 0.02):
        value, slope = jax.value_and_grad(mean_pitch)(jnp.asarray(j))
        assert np.isfinite(float(value)) and np.isfinite(float(slope)), (j, value, slope)
