"""Powering-case keys (diffprop/io/behind_case.py): uv120, defaults, overrides, the wake section
and one-line errors for bad values."""

import copy
import warnings

import numpy as np
import pytest

from diffprop.errors import CaseError
from diffprop.hull.wake_field import volumetric_mean_axial
from diffprop.io.behind_case import load_powering_case, powering_resistance, write_wake_table
from diffprop.io.case import builtin_case_path, case_from_dict, load_case

HSP5 = load_case("hsp5").data["propeller"]
BASE = {
    "water": {"kind": "sea", "temperature_C": 15.0},
    "hull": {"length_m": 21.5, "diameter_m": 3.5},
    "propeller": {**HSP5, "blade_table": str(builtin_case_path("hsp5").parent / "hsp5.csv")},
    "conditions": {
        "deep": {"speed_kn": 8.0, "shaft_depth_m": 20.0},
        "surface": {"speed_kn": 8.0, "axis_depth_m": 2.0, "resistance": {"table": "rt.csv"}},
        "openwater": {"shaft_speed_rps": 3.783, "shaft_depth_m": 7.0},
    },
    "powering": {"thrust_deduction": 0.15, "wake_fraction": 0.35},
    "wake": {"model": "cruciform"},
}
_DELETE = object()
RT_TABLE = "V_kn,RT_kN\n1,0.2\n5,3.9\n10,17.3\n"


def _case(tmp_path, changes=None):
    data = copy.deepcopy(BASE)
    for path, value in (changes or {}).items():
        *parents, key = path.split(".")
        node = data
        for p in parents:
            node = node.setdefault(p, {})
        if value is _DELETE:
            node.pop(key)
        else:
            node[key] = value
    (tmp_path / "rt.csv").write_text(RT_TABLE)
    return case_from_dict(data, tmp_path / "test.toml")


def test_uv120_powering_case():
    pc = load_powering_case("uv120")
    assert [c.name for c in pc.conditions] == ["submerged", "surface"]
    sub, surf = pc.conditions
    for c in pc.conditions:
        assert c.speed_kn == 8.0 and c.thrust_deduction == 0.15 and c.wake_fraction == 0.35
        assert (c.eta_shaft, c.eta_gearbox, c.eta_other) == (0.97, 0.95, 0.96)
        assert c.eta_M == pytest.approx(0.88464, rel=1e-12)          # ERRATA 3 (printed 0.89)
        assert c.atmospheric_pressure_Pa == 101325.0
        assert c.resistance_source == "given"
        assert c.wake.source == "cruciform model"
    assert (sub.shaft_depth_m, sub.image, sub.axis_depth_m) == (20.0, "none", None)
    assert (surf.shaft_depth_m, surf.image, surf.axis_depth_m) == (2.0, "negative", 2.0)
    assert sub.resistance_note == ""
    assert surf.source_label.startswith("given (wave estimate not valid: crown 0.25 m below")
    assert abs(float(volumetric_mean_axial(pc.wake)) - 0.65) < 1e-12
    assert float(pc.propeller.diameter_m) == 1.455 and pc.propeller.blades == 5
    assert float(pc.propeller.blade_roughness_m) == 30e-6
    # the given curves (paper Tables 2-3) carry powering at 8 kn
    assert float(powering_resistance(pc, sub, 8.0).RT_kN[0]) == 8.770136
    assert float(powering_resistance(pc, surf, [8.0]).RT_kN[0]) == 10.3026
    assert pc.condition("surface") is surf
    with pytest.raises(CaseError, match="no powering condition 'typo'"):
        pc.condition("typo")


def test_defaults_and_openwater_is_not_a_powering_condition(tmp_path):
    pc = load_powering_case(_case(tmp_path))
    assert [c.name for c in pc.conditions] == ["deep", "surface"]
    deep, surf = pc.conditions
    assert deep.image == "none"                       # 20 m > 6 D = 8.73 m
    assert surf.shaft_depth_m == 2.0 and surf.image == "negative"     # default: axis depth
    assert deep.resistance_source == "estimate" and surf.resistance_source == "given"
    assert (deep.eta_shaft, deep.eta_gearbox, deep.eta_other, deep.eta_M) == (1.0, 1.0, 1.0, 1.0)
    assert deep.atmospheric_pressure_Pa == 101325.0
    shallow = load_powering_case(_case(tmp_path, {"conditions.deep.shaft_depth_m": 8.0}))
    assert shallow.conditions[0].image == "negative"   # 8 m < 6 D: the image matters
    ow = load_powering_case(_case(tmp_path, {"conditions.surface.image": "rigid"}))
    assert ow.conditions[1].image == "rigid"


def test_per_condition_overrides_and_wake_per_condition(tmp_path):
    pc = load_powering_case(_case(tmp_path, {
        "conditions.surface.powering": {"wake_fraction": 0.3, "eta_gearbox": 0.9},
        "powering.eta_shaft": 0.98}))
    deep, surf = pc.conditions
    assert deep.wake_fraction == 0.35 and surf.wake_fraction == 0.3
    assert surf.eta_shaft == 0.98 and surf.eta_gearbox == 0.9 and deep.eta_gearbox == 1.0
    assert surf.thrust_deduction == 0.15
    assert abs(float(volumetric_mean_axial(surf.wake)) - 0.7) < 1e-12
    assert abs(float(volumetric_mean_axial(deep.wake)) - 0.65) < 1e-12
    assert pc.wake is deep.wake
    # powering keys only per condition: no [powering] at all
    only = load_powering_case(_case(tmp_path, {
        "powering": _DELETE,
        "conditions.deep.powering": {"thrust_deduction": 0.1, "wake_fraction": 0.2},
        "conditions.surface.powering": {"thrust_deduction": 0.1, "wake_fraction": 0.25}}))
    assert [c.wake_fraction for c in only.conditions] == [0.2, 0.25]


def test_wake_table_and_uniform_default(tmp_path):
    from diffprop.hull.wake_field import cruciform_wake

    shape = cruciform_wake(0.5, 0.15, radial_points=9, theta_points=72)
    write_wake_table(shape, tmp_path / "wake.csv")
    pc = load_powering_case(_case(tmp_path, {"wake": {"table": "wake.csv"}}))
    assert pc.wake.source == "wake.csv"
    assert abs(float(volumetric_mean_axial(pc.wake)) - 0.65) < 1e-12      # rescaled to 1 - w
    assert np.allclose(pc.wake.axial / shape.axial, 0.65 / 0.5, rtol=1e-12)
    uni = load_powering_case(_case(tmp_path, {"wake": _DELETE}))
    assert uni.wake.source == "uniform model"
    assert float(np.ptp(np.asarray(uni.wake.axial))) == 0.0
    assert load_powering_case(_case(tmp_path, {"wake": {"model": "uniform"}})).wake.source \
        == "uniform model"


@pytest.mark.parametrize("changes, match", [
    ({"powering.thrust_deduction": 0.6}, r"powering.thrust_deduction = 0.6 .*< 0.6"),
    ({"powering.thrust_deduction": -0.1}, r"thrust_deduction .*>= 0"),
    ({"powering.wake_fraction": 0.8}, r"powering.wake_fraction = 0.8"),
    ({"powering.eta_shaft": 0.0}, r"eta_shaft = 0 "),
    ({"powering.eta_other": 1.1}, r"eta_other = 1.1"),
    ({"conditions.surface.powering": {"eta_gearbox": 2.0}},
     r"conditions.surface.powering.eta_gearbox = 2"),
    ({"powering.thrust_deduction": _DELETE}, r"\[conditions.deep\] needs thrust_deduction"),
    ({"powering.colour": 1.0}, r"\[powering\] unknown key 'colour'"),
    ({"conditions.surface.powering": {"wake": 0.3}},
     r"\[conditions.surface.powering\] unknown key 'wake'"),
    ({"conditions.surface.image": "mirror"}, r"conditions.surface.image = 'mirror' must be one of"),
    ({"conditions.deep.shaft_depth_m": 0.0}, r"conditions.deep.shaft_depth_m = 0 .*> 0"),
    ({"conditions.deep.shaft_depth_m": -2.0}, r"shaft_depth_m = -2"),
    ({"conditions.deep.shaft_depth_m": _DELETE},
     r"\[conditions.deep\] missing key 'shaft_depth_m'"),
    ({"conditions.deep.shaft_depth_m": 0.9}, r"tip immersion .*0.119 \(allowed: >= 0.25"),
    ({"conditions.surface.atmospheric_pressure_Pa": -1.0}, r"atmospheric_pressure_Pa = -1"),
    ({"wake": {"model": "cruciform", "table": "w.csv"}}, r"\[wake\] needs exactly one"),
    ({"wake": {}}, r"\[wake\] needs exactly one"),
    ({"wake": {"model": "x"}}, r"wake.model = 'x' must be one of 'cruciform', 'uniform'"),
    ({"wake": {"table": "nope.csv"}}, r"wake.table = 'nope.csv': file not found"),
    ({"wake": {"model": "cruciform", "planes": 4}}, r"\[wake\] unknown key 'planes'"),
    ({"propeller": _DELETE}, r"missing section \[propeller\]"),
])
def test_bad_input_is_one_line_case_error(tmp_path, changes, match):
    with pytest.raises(CaseError, match=match) as exc:
        load_powering_case(_case(tmp_path, changes))
    message = str(exc.value)
    assert "\n" not in message and message.startswith("test.toml")


def test_no_powering_condition_is_an_error(tmp_path):
    case = _case(tmp_path, {"conditions.deep": _DELETE, "conditions.surface.speed_kn": _DELETE})
    with pytest.raises(CaseError, match="has no powering condition"):
        load_powering_case(case)


def test_shallow_shaft_warns_of_ventilation(tmp_path):
    with pytest.warns(UserWarning, match=r"tip immersion \(h - R\) / D = 0.393 < 0.5"):
        load_powering_case(_case(tmp_path, {"conditions.deep.shaft_depth_m": 1.3}))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_powering_case(_case(tmp_path))              # 2.0 m: (h - R)/D = 0.87, no warning


def test_wave_estimate_note_says_why_the_estimate_is_not_valid():
    """The phrase resistance.csv writes beside the given curve (no commas: a CSV cell)."""
    from diffprop.hull.wave import wave_estimate_note
    from diffprop.io.hull_case import load_hull_case

    assert wave_estimate_note(3.5, 2.0) == ("wave estimate not valid: crown 0.25 m below the "
                                            "surface (< R = 1.75 m; needs axis depth >= 5.25 m)")
    assert wave_estimate_note(3.5, 4.0).startswith("wave estimate not valid: crown 2.25 m below "
                                                   "the surface (< 1 D = 3.5 m")
    assert wave_estimate_note(3.5, 1.0).startswith("wave estimate not valid: crown 0.75 m above")
    assert wave_estimate_note(3.5, 5.25) == ""
    hc = load_hull_case("uv120")
    assert hc.estimate_blocked == {"surface": wave_estimate_note(3.5, 2.0)}
    assert all("," not in note for note in hc.estimate_blocked.values())
