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
    the solution; at most 2.3e-3 on the default mesh, docs/theory.md "Kutta conditions"), against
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
    same mode stalls the default 20 chordwise panels at 80 and 96 strips (docs/validation.md
    "DTMB 4119 mesh convergence"); this mesh shows it at CI cost. The odd-even content is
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


#: measured sets (diffprop/cases/dtmb4119_openwater.csv): at J = 0.833 the OpenProp set's
#: KT 0.150 (eta 0.7102) and the ITTC/Jessup design point's 0.146 (eta 0.691), 10KQ 0.280 in both
DESIGN_POINT_KT = (0.150, 0.146)
DESIGN_POINT_10KQ = 0.280
DESIGN_POINT_ETA = (0.7102, 0.691)


def test_dtmb4119_design_point_against_experiment(design_point):
    """DTMB 4119 at J = 0.833 with the defaults: the built-in case (Re(0.7R) = 1e6, ITTC-1978
    smooth-blade section drag C_D = 2 (1 + 2 t/c)(0.044 Re^-1/6 - 5 Re^-2/3)), the design mesh
    (20 x 24, half-cosine radial), pressure Kutta, aligned wake.

    Tolerances are issue 27's ruling 1: KT within 3 % and eta within 3 % of either measured
    set (OpenProp's tabulated Jessup curve, 0.150 / 0.7102, is rounded to 0.005; the quoted
    ITTC design point is 0.146 / 0.691, so the two differ by 2.7 % themselves), 10KQ within
    5 % (the ruling's 0.7 <= J <= 0.9 band). The section drag is the ITTC's own propeller
    method for a smooth model blade, not a tuning choice. Achieved: KT 0.1524 (+1.6 % of
    0.150), 10KQ 0.2905 (+3.7 %), eta 0.695 (-2.1 % of 0.7102, +0.6 % of 0.691)."""
    _, p = design_point
    f = p.forces
    kt, kq, eta = float(f.thrust_coefficient), float(f.torque_coefficient), float(f.efficiency)
    assert min(abs(kt / m - 1) for m in DESIGN_POINT_KT) < 0.03, kt
    assert abs(10 * kq / DESIGN_POINT_10KQ - 1) < 0.05, kq
    assert min(abs(eta / m - 1) for m in DESIGN_POINT_ETA) < 0.03, eta
    assert bool(p.flow.kutta_converged) and bool(p.wake_converged)


def _measured_circulation():
    path = load_case("dtmb4119").resolve("dtmb4119_circulation.csv")
    cols, _ = read_table(path, required=("r_R", "G"))
    return cols["r_R"], cols["G"]


def test_dtmb4119_circulation_shape_against_experiment(design_point):
    """Radial circulation G = Gamma / (2 pi R V_A) at J = 0.833 against Jessup's LDV values
    ("viscous corrected"), compared in SHAPE, G(r) / max G, within 10 % of the measured shape
    at each measured radius over 0.35 <= r/R <= 0.875 (issue 27, ruling 2).

    Why the shape: Jessup's measured G integrates to about 11 % less thrust than his own KT,
    so its absolute level is not consistent with the measured KT that the solver matches
    (+1.6 %); outside the band the measured points scatter (the one at r/R = 0.90 lies above
    the one at 0.875; inboard of 0.35 the hub boundary layer). The band's outer point is
    Jessup's r/R = 0.87571 (the ruling's "0.875"). Achieved (default case and mesh): shape
    within -2.9 .. +4.9 % (largest at r/R = 0.70).

    The absolute ratio G / G_measured is held to 1.0 .. 1.2 in the same band: the solution
    lies above the measurement everywhere there, by about the 11 % that the measured G falls
    short of the measured thrust. Achieved: 1.05 .. 1.14 (peak G 0.0366 against 0.0337,
    ratio 1.08)."""
    model, p = design_point
    r_m, g_m = _measured_circulation()
    r = np.asarray(p.strip_radius_m) / float(model.mesh.radius_m)
    g = np.asarray(p.circulation)
    sel = (r_m >= 0.35) & (r_m <= 0.876)
    assert sel.sum() == 11, r_m[sel]
    ours = np.interp(r_m[sel], r, g)
    shape_error = (ours / g.max()) / (g_m[sel] / g_m.max()) - 1.0
    assert np.abs(shape_error).max() < 0.10, shape_error
    ratio = ours / g_m[sel]
    assert np.all((ratio > 1.0) & (ratio < 1.2)), ratio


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


#: issue 27, ruling 1: tolerance on KT and on 10KQ (fractions of the measured value) per J
CURVE_KT_TOLERANCE = {0.5: 0.04, 0.7: 0.04, 0.833: 0.03, 0.9: 0.04}
CURVE_10KQ_TOLERANCE = {0.5: 0.06, 0.7: 0.05, 0.833: 0.05, 0.9: 0.05}


@pytest.mark.slow
def test_dtmb4119_open_water_curve(dtmb):
    """The measured curve 0.5 <= J <= 0.9 with the defaults (built-in case: Re(0.7R) = 1e6,
    ITTC-1978 smooth-blade section drag; design mesh 20 x 24; aligned wake), the command
    ``diffprop openwater --case dtmb4119 --J 0.5,0.7,0.833,0.9``.

    Tolerances are issue 27's ruling 1: KT within 4 % (3 % at the design point J = 0.833, of
    either measured set), 10KQ within 5 % for 0.7 <= J <= 0.9 and 6 % at J = 0.5 (the heavily
    loaded point, where the strip friction line is least like the test's partly laminar blade
    and the aligned wake's lifting-line relations are least accurate), against OpenProp's
    tabulation of Jessup's curve (rounded to 0.005). Achieved: KT +3.3 / +1.9 / +1.6 / -1.4 %,
    10KQ -5.7 / -0.2 / +3.7 / +4.0 % at J = 0.5 / 0.7 / 0.833 / 0.9. Past J = 0.9 the
    relative errors grow as KT and KQ go to zero (J = 1.0: KT +5 %; 1.1: +11 %) and are not
    held here."""
    prop, owc = dtmb
    path = load_case("dtmb4119").resolve("dtmb4119_openwater.csv")
    cols, _ = read_table(path, required=("J", "KT", "10KQ"))
    js = list(CURVE_KT_TOLERANCE)
    curve = ow.open_water(prop, js, conditions=owc.conditions, settings=owc.settings)
    assert curve.kutta_converged.all() and curve.wake_converged.all()
    for j, kt, kq in zip(js, curve.thrust_coefficient, curve.torque_coefficient, strict=True):
        rows = np.flatnonzero(np.abs(cols["J"] - j) < 1e-9)
        kt_error = min(abs(kt / cols["KT"][k] - 1) for k in rows)
        kq_error = min(abs(10 * kq / cols["10KQ"][k] - 1) for k in rows)
        assert kt_error < CURVE_KT_TOLERANCE[j], (j, kt)
        assert kq_error < CURVE_10KQ_TOLERANCE[j], (j, kq)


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
