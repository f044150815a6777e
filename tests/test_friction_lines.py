"""Friction lines (diffprop.fluid.friction_lines) and the strip section drag of the viscous
correction (diffprop.bem.forces.section_friction), with their case keys."""

import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import diffprop  # noqa: F401  (float64)
from diffprop._pytree import replace
from diffprop.bem import openwater as ow
from diffprop.bem.forces import FRICTION_LINES, section_friction
from diffprop.errors import CaseError
from diffprop.fluid import friction_lines as fl
from diffprop.geometry.mesh import MeshOptions
from diffprop.io.case import case_from_dict, load_case
from diffprop.io.openwater_case import load_openwater_case
from diffprop.io.propeller import load_propeller

COARSE = MeshOptions(chordwise_panels=8, radial_panels=8, wake_panels=16,
                     hub_upstream_panels=4, hub_downstream_panels=4,
                     hub_circumferential_panels=4)


def _central(f, x, h):
    return (f(x + h) - f(x - h)) / (2.0 * h)


# ---- the lines ---------------------------------------------------------------------------

def test_ittc78_smooth_line_values():
    """ITTC-1978 smooth-blade C_F = 0.044 Re^-1/6 - 5 Re^-2/3: at Re = 1e6 it is
    0.044/10 - 5/1e4 = 0.0039 exactly, 17 % below the ITTC-57 line's 0.075/16 = 0.0046875; it
    stays below ITTC-57 over the model-test range 1e5 .. 1e7 (9 points: a sign slip in either
    exponent would break this). The section drag is 2 (1 + 2 t/c) C_F, the per-side strip
    coefficient half of it."""
    assert float(fl.ittc78_smooth_friction_coefficient(1e6)) == pytest.approx(0.0039, rel=1e-12)
    tc = 0.05
    assert float(fl.propeller_section_drag(0.0039, tc)) == pytest.approx(2 * 1.1 * 0.0039,
                                                                          rel=1e-12)
    assert float(section_friction(1e6, tc, "ittc78")) == pytest.approx(0.0039 * 1.1, rel=1e-12)
    assert float(section_friction(1e6, tc)) == pytest.approx(0.0039 * 1.1, rel=1e-12)
    assert float(section_friction(1e6, tc, "ittc57")) == pytest.approx(
        0.075 / 16 * (1 + 2 * tc + 60 * tc**4), rel=1e-12)
    re = np.logspace(5, 7, 9)
    assert np.all(np.asarray(section_friction(re, tc, "ittc78"))
                  < np.asarray(section_friction(re, tc, "ittc57")))
    with pytest.raises(ValueError, match="friction line"):
        section_friction(1e6, tc, "blasius")


def test_ittc57_line_values():
    """ITTC-1957 C_F = 0.075 / (log10 Re - 2)^2: 0.003 at Re = 1e7, 0.075/36 at 1e8 (hand
    values); the hull module re-exports the same function (one definition)."""
    from diffprop.hull import friction as hull_friction

    assert hull_friction.ittc57_friction_coefficient is fl.ittc57_friction_coefficient
    assert float(fl.ittc57_friction_coefficient(1e7)) == pytest.approx(0.003, rel=1e-14)
    assert float(fl.ittc57_friction_coefficient(1e8)) == pytest.approx(0.075 / 36, rel=1e-14)


def test_ittc78_rough_line_values():
    """ITTC-1978 rough-blade C_F = (1.89 + 1.62 log10(c/k_p))^-2.5, hand values: c/k_p = 1e4
    gives (1.89 + 6.48)^-2.5 = 8.37^-2.5 = 0.004937; c = 0.5 m with the standard 30e-6 m gives
    0.004442. It falls with c/k_p (smoother relative to the chord) and does not depend on Re;
    ittc78_friction_coefficient takes it where k_p > 0 and the smooth line where k_p = 0."""
    assert float(fl.ittc78_rough_friction_coefficient(0.3, 30e-6)) == pytest.approx(
        8.37**-2.5, rel=1e-12)
    assert float(fl.ittc78_rough_friction_coefficient(0.5, fl.ITTC78_STANDARD_ROUGHNESS_M)
                 ) == pytest.approx(0.0044416, rel=1e-4)
    c = np.linspace(0.05, 2.0, 7)
    assert np.all(np.diff(np.asarray(fl.ittc78_rough_friction_coefficient(c, 30e-6))) < 0)
    sel = fl.ittc78_friction_coefficient(np.array([1e6, 1e6]), 0.3, np.array([0.0, 30e-6]))
    np.testing.assert_allclose(np.asarray(sel), [0.0039, 8.37**-2.5], rtol=1e-12)
    # the per-side strip coefficient with roughness: (1 + 2 t/c) C_F,rough
    assert float(section_friction(1e6, 0.05, "ittc78", chord_m=0.3, roughness_m=30e-6)
                 ) == pytest.approx(1.1 * 8.37**-2.5, rel=1e-12)
    with pytest.raises(ValueError, match="chord_m"):
        section_friction(1e6, 0.05, "ittc78", roughness_m=30e-6)


def test_constant_line():
    """friction_line "constant": the per-side coefficient is section_drag / 2 at every strip
    (section_drag is the total C_D of the section, both sides), whatever Re and t/c; without
    section_drag it is a ValueError."""
    v = section_friction(np.array([1e5, 1e6, 1e7]), np.array([0.02, 0.1, 0.2]), "constant",
                         section_drag=0.008)
    np.testing.assert_allclose(np.asarray(v), 0.004, rtol=0, atol=0)
    with pytest.raises(ValueError, match="section_drag"):
        section_friction(1e6, 0.05, "constant")
    assert FRICTION_LINES[0] == "ittc78" and set(FRICTION_LINES) == {"ittc78", "ittc57",
                                                                      "constant"}


# ---- finite values and gradients ---------------------------------------------------------

def test_lines_finite_with_finite_gradients_at_degenerate_inputs():
    """A zero-chord tip strip has Re = 0 and c = 0 (c/k_p = 0, below the rough line's pole at
    0.068), and a smooth blade has k_p = 0: every line and the ITTC-78 selection stay
    positive and finite there, and so do their derivatives with respect to Re, c and k_p
    (the arguments are held inside the lines' ranges before the formula: no NaN from the
    unselected branch either)."""
    for re in (0.0, 1e2, 1.5e4):
        for line in ("ittc78", "ittc57"):
            v, g = jax.value_and_grad(lambda r, line=line: section_friction(r, 0.0, line))(
                jnp.asarray(re))
            assert np.isfinite(float(v)) and float(v) > 0 and np.isfinite(float(g)), (line, re)

    def per_side(args):
        re, c, k, tc = args
        return section_friction(re, tc, "ittc78", chord_m=c, roughness_m=k)

    for args in ((0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 30e-6, 0.0), (1e6, 0.0, 30e-6, 0.0),
                 (1e6, 1e-6, 30e-6, 0.1), (1e6, 0.3, 0.0, 0.1), (1e6, 0.3, 1e-3, 0.1)):
        x = tuple(jnp.asarray(a) for a in args)
        v, g = jax.value_and_grad(per_side)(x)
        assert np.isfinite(float(v)) and float(v) > 0, args
        assert all(np.isfinite(float(gi)) for gi in g), (args, g)


def test_line_gradients_match_central_differences_at_random_admissible_inputs():
    """AD against central finite differences (relative step 1e-6) for each line and its
    every argument, at 20 random admissible inputs each: Re in 1e5 .. 1e9, c in 1 mm .. 3 m,
    k_p in 1 um .. 1 mm (c/k_p >= 1.5), t/c in 0.01 .. 0.25. The lines are smooth there, so the
    central difference's truncation (h^2 ~ 1e-12 relative) and rounding (1e-16 / 1e-6) both
    stay below the bound 1e-7 relative."""
    rng = np.random.default_rng(27)
    for _ in range(20):
        re = 10.0 ** rng.uniform(5, 9)
        k = 10.0 ** rng.uniform(-6, -3)
        c = max(10.0 ** rng.uniform(-3, np.log10(3.0)), 1.5 * k)
        tc = rng.uniform(0.01, 0.25)
        for f, x in _line_checks(re, c, k, tc):
            ad = float(jax.grad(f)(jnp.asarray(x)))
            fd = float(_central(f, x, 1e-6 * x))
            assert ad == pytest.approx(fd, rel=1e-7, abs=1e-14 * abs(float(f(x)))), (f, x)


def _line_checks(re, c, k, tc):
    """(function of one argument, its value) for every line and argument at (re, c, k, tc)."""
    return [
        (fl.ittc57_friction_coefficient, re),
        (fl.ittc78_smooth_friction_coefficient, re),
        (lambda cc: fl.ittc78_rough_friction_coefficient(cc, k), c),
        (lambda kk: fl.ittc78_rough_friction_coefficient(c, kk), k),
        (lambda t: fl.propeller_section_drag(0.004, t), tc),
        (lambda t: section_friction(re, t, "ittc57"), tc),
        (lambda cc: section_friction(re, tc, "ittc78", chord_m=cc, roughness_m=k), c),
        (lambda kk: section_friction(re, tc, "ittc78", chord_m=c, roughness_m=kk), k),
        (lambda r: section_friction(r, tc, "ittc78", chord_m=c, roughness_m=0.0), re),
    ]


# ---- case keys ---------------------------------------------------------------------------

def _case(tmp_path, openwater, propeller=None):
    data = dict(load_case("dtmb4119").data)
    data["conditions"] = {"openwater": {"reynolds_07R": 1e6, **openwater}}
    if propeller:
        data["propeller"] = {**data["propeller"], **propeller}
    return case_from_dict(data, load_case("dtmb4119").resolve(".") / "test.toml")


def test_case_key_friction_line(tmp_path):
    """[conditions.openwater] friction_line reaches the conditions; the default is ITTC-78
    (issue 27, ruling 1) for the built-in cases and the conditions' own default; a bad value
    is a one-line CaseError naming the file and the key."""
    assert ow.OpenWaterConditions().friction_line == "ittc78"
    for name in ("dtmb4119", "hsp5"):
        assert load_openwater_case(load_case(name)).conditions.friction_line == "ittc78"
    assert load_openwater_case(_case(tmp_path, {"friction_line": "ittc57"})
                               ).conditions.friction_line == "ittc57"
    with pytest.raises(CaseError, match=r"test\.toml.*friction_line") as err:
        load_openwater_case(_case(tmp_path, {"friction_line": "laminar"}))
    assert "\n" not in str(err.value)


def test_case_key_section_drag(tmp_path):
    """friction_line = "constant" with section_drag reaches the conditions; section_drag
    without "constant", "constant" without section_drag and a value outside 0 .. 0.05 are
    one-line CaseErrors naming the file and the key."""
    cond = load_openwater_case(_case(tmp_path, {"friction_line": "constant",
                                                "section_drag": 0.008})).conditions
    assert cond.friction_line == "constant" and cond.section_drag == 0.008
    bad = [({"friction_line": "constant"}, "required"),
           ({"section_drag": 0.008}, "only with"),
           ({"friction_line": "ittc57", "section_drag": 0.008}, "only with"),
           ({"friction_line": "constant", "section_drag": 0.2}, "0.05"),
           ({"friction_line": "constant", "section_drag": -0.001}, "")]
    for openwater, message in bad:
        with pytest.raises(CaseError, match=rf"test\.toml.*section_drag.*{message}") as err:
            load_openwater_case(_case(tmp_path, openwater))
        assert "\n" not in str(err.value)


def test_case_key_blade_roughness(tmp_path):
    """[propeller] blade_roughness_m: default 0 (smooth) on DTMB 4119, the ITTC standard 30e-6
    on the built-in full-scale HSP-5; outside 0 .. 1e-3 it is a CaseError naming the key; a
    rough blade with a line that has no roughness term (ittc57, constant) is a one-line
    CaseError naming both keys instead of a silently ignored roughness."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert float(load_propeller("dtmb4119").blade_roughness_m) == 0.0
        assert float(load_propeller("hsp5").blade_roughness_m) == 30e-6
        assert float(load_propeller(_case(tmp_path, {}, {"blade_roughness_m": 1e-4})
                                    ).blade_roughness_m) == 1e-4
        for value in (-1e-6, 2e-3, "rough"):
            with pytest.raises(CaseError, match=r"test\.toml.*blade_roughness_m"):
                load_propeller(_case(tmp_path, {}, {"blade_roughness_m": value}))
    for openwater in ({"friction_line": "ittc57"},
                      {"friction_line": "constant", "section_drag": 0.008}):
        with pytest.raises(CaseError, match=r"test\.toml.*blade_roughness_m.*friction_line"
                           ) as err:
            load_openwater_case(_case(tmp_path, openwater, {"blade_roughness_m": 30e-6}))
        assert "\n" not in str(err.value)


# ---- through the solver ------------------------------------------------------------------

@pytest.fixture(scope="module")
def coarse_point():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prop = load_propeller("dtmb4119")
    cond = ow.OpenWaterConditions(reynolds_07R=1e6)
    model = ow.prepare(prop, COARSE)
    point = ow.solve_point(model, 0.833, cond, ow.SolverSettings(wake_pitch="undisturbed"))
    return model, point, cond


def _kq(model, point, cond, roughness_m=None):
    if roughness_m is not None:
        model = replace(model, propeller=replace(model.propeller,
                                                 blade_roughness_m=roughness_m))
    return ow.point_forces(model, point.flow, model.panels, point.advance_ratio,
                           cond).torque_coefficient


def test_solver_friction_follows_the_line_and_roughness(coarse_point):
    """On a coarse DTMB 4119 (8 x 8, J = 0.833, fixed flow) the friction torque KQ - KQ_inv
    scales with the section drag: ITTC-57 (fully turbulent) above ITTC-78 smooth; a "constant"
    C_D = 0.008 gives twice the torque share of 0.004 (the friction is linear in C_D, to
    round-off); the ITTC standard roughness 30e-6 m on the 0.3 m model (c/k_p ~ 3000, C_F
    ~ 0.0065 against the smooth 0.0039) raises it above ITTC-57."""
    model, point, cond = coarse_point
    kq_inv = float(point.forces.torque_coefficient_inviscid)
    share = {}
    for name, c in (("78", cond), ("57", replace(cond, friction_line="ittc57")),
                    ("c4", replace(cond, friction_line="constant", section_drag=0.004)),
                    ("c8", replace(cond, friction_line="constant", section_drag=0.008))):
        share[name] = float(_kq(model, point, c)) - kq_inv
    share["rough"] = float(_kq(model, point, cond, jnp.asarray(30e-6))) - kq_inv
    assert 0 < share["78"] < share["57"] < share["rough"], share
    assert share["c8"] == pytest.approx(2 * share["c4"], rel=1e-12)


def test_solver_roughness_gradient(coarse_point):
    """d KQ / d k_p through the strip friction (flow held fixed) is finite at the smooth blade
    (k_p = 0, where the selection takes the smooth line) and matches a central difference at
    k_p = 30e-6 m (step 1e-9 m; rel. 1e-6: the rough line is smooth in k_p there)."""
    model, point, cond = coarse_point
    f = jax.jit(lambda k: _kq(model, point, cond, k))
    g0 = float(jax.grad(f)(jnp.asarray(0.0)))
    assert np.isfinite(g0)
    k, h = 30e-6, 1e-9
    g = float(jax.grad(f)(jnp.asarray(k)))
    fd = float((f(jnp.asarray(k + h)) - f(jnp.asarray(k - h))) / (2 * h))
    assert g > 0 and g == pytest.approx(fd, rel=1e-6)
