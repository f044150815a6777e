"""[water]/[hull]/[conditions] parsing: the uv120 case and one-line errors for bad input."""

import copy
import math

import pytest

from diffprop.errors import CaseError
from diffprop.io.case import case_from_dict, load_case
from diffprop.io.hull_case import load_hull_case

BASE = {
    "water": {"kind": "sea", "temperature_C": 15.0},
    "hull": {"length_m": 21.5, "diameter_m": 3.5, "correlation_allowance": 0.0004},
    "conditions": {"submerged": {"speed_kn": 8.0}},
}


def _case(tmp_path, changes=None, tables=None):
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
    for name, text in (tables or {}).items():
        (tmp_path / name).write_text(text)
    return case_from_dict(data, tmp_path / "test.toml")


_DELETE = object()


def _error(tmp_path, changes=None, tables=None, match=None, file="test.toml"):
    """The error is one line and starts with the file it is about."""
    with pytest.raises(CaseError, match=match) as exc:
        load_hull_case(_case(tmp_path, changes, tables))
    message = str(exc.value)
    assert "\n" not in message and message.startswith(file)
    return message


def test_uv120_case():
    hc = load_hull_case("uv120")
    d = hc.derived
    assert d["length_m"] == 21.5 and d["diameter_m"] == 3.5
    assert d["prismatic_coefficient"] == pytest.approx(0.566, abs=1e-9)
    assert d["displacement_t"] == pytest.approx(120.0, rel=2e-3)       # ERRATA 12
    assert set(hc.conditions) == {"submerged", "surface"}
    assert hc.conditions["surface"].near_surface
    assert not hc.conditions["submerged"].near_surface
    assert hc.conditions["surface"].given_resistance is not None
    assert hc.hull.appendages.names == ("hydroplanes",)
    assert float(hc.hull.appendages.thickness_chord_ratio[0]) == pytest.approx(0.10)
    assert float(hc.hull.appendages.planform_area_m2[0]) == pytest.approx(1.125)


def test_minimal_case_and_other_stage_conditions_are_skipped(tmp_path):
    hc = load_hull_case(_case(tmp_path, {
        "conditions.openwater": {"shaft_speed_rps": 10.0, "reynolds_07R": 1e6}}))
    assert list(hc.conditions) == ["submerged"]


def test_case_without_water_section_is_sea_water_at_15C(tmp_path):
    hc = load_hull_case(_case(tmp_path, {"water": _DELETE}))
    assert hc.water.kind == "sea" and float(hc.water.temperature_C) == 15.0


def test_displacement_mode(tmp_path):
    hc = load_hull_case(_case(tmp_path, {
        "hull": {"displacement_t": 120.0, "length_diameter_ratio": 6.14,
                 "prismatic_coefficient": 0.566, "tail_angle_deg": 10.0}}))
    d = hc.derived
    assert d["displacement_t"] == pytest.approx(120.0, rel=1e-9)
    assert d["length_m"] / d["diameter_m"] == pytest.approx(6.14, rel=1e-12)
    assert d["length_m"] == pytest.approx(21.5, abs=0.02)                 # ERRATA 12


@pytest.mark.parametrize("changes, match", [
    ({"conditions.submerged.speed_kn": -2.0}, "speed_kn"),
    ({"conditions.submerged.speed_kn": math.nan}, "finite"),
    ({"water.temperature_C": math.nan}, "temperature_C"),
    ({"water.temperature_C": 60.0}, "allowed"),
    ({"hull.length_m": 3.0}, "L/D > 1"),
    ({"hull.length_m": _DELETE}, "exactly two"),
    ({"water.kind": _DELETE}, "missing key 'kind'"),
    ({"conditions": _DELETE}, r"missing section \[conditions\]"),
    ({"hull.colour": "grey"}, "unknown key 'colour'"),
    ({"water.salinity": 35.0}, "unknown key 'salinity'"),
    ({"conditions.submerged.sped_kn": 8.0}, "unknown key 'sped_kn'"),
    ({"conditions.typo": {"sped_kn": 8.0}}, "unknown key 'sped_kn'"),
    ({"conditions.submerged.axis_depth_m": -3.0}, "above"),
    ({"conditions.submerged.axis_depth_m": 0.0}, "above"),
    ({"conditions.submerged.axis_depth_m": 3.0}, "give a curve"),
    ({"hull.form_factor": "huge"}, "hoerner"),
    ({"hull.nose_length_m": 15.0, "hull.tail_length_m": 10.0}, "exceeds the length"),
    ({"hull.prismatic_coefficient": 0.4}, "cannot be met"),
    ({"water.kind": "fresh", "water.salinity_g_kg": 5.0}, "only allowed"),
    ({"conditions.submerged.resistance": {"table": "missing.csv"}}, "file not found"),
    ({"hull.appendages": [{"chord_m": 1.0, "span_m": 1.0, "section": "NACA10"}]}, "4-digit"),
])
def test_bad_input_is_one_line_case_error(tmp_path, changes, match):
    _error(tmp_path, changes, match=match)


def test_shallow_condition_allowed_with_a_given_curve(tmp_path):
    table = "V_kn,RT_kN\n1,0.2\n5,3.9\n10,17.3\n"
    hc = load_hull_case(_case(tmp_path, {
        "conditions.surfaced": {"axis_depth_m": 1.0, "resistance": {"table": "rt.csv"}}},
        tables={"rt.csv": table}))
    assert "surfaced" in hc.estimate_blocked
    assert hc.conditions["surfaced"].given_resistance is not None


def test_bad_tables(tmp_path):
    _error(tmp_path, {"conditions.submerged.resistance": {"table": "rt.csv"}},
           tables={"rt.csv": "V_kn,RT\n1,2\n"}, match="missing column 'RT_kN'", file="rt.csv")
    with pytest.raises(CaseError, match="row 2") as exc:
        load_hull_case(_case(tmp_path, {"conditions.submerged.resistance": {"table": "rt.csv"}},
                             tables={"rt.csv": "V_kn,RT_kN\n1,2\n2,nan\n"}))
    assert "\n" not in str(exc.value)
    with pytest.raises(CaseError, match="increase strictly"):
        load_hull_case(_case(tmp_path, {"conditions.submerged.resistance": {"table": "rt.csv"}},
                             tables={"rt.csv": "V_kn,RT_kN\n2,2\n1,3\n"}))
    _error(tmp_path, {"conditions.submerged.resistance": {"wave_table": "cw.csv"}},
           tables={"cw.csv": "Fn,CW\n0.1,0\n0.5,0.001\n"}, match="needs axis_depth_m")


def test_given_wave_coefficient_allows_shallow_estimate(tmp_path):
    hc = load_hull_case(_case(tmp_path, {
        "conditions.surface": {"speed_kn": 8.0, "axis_depth_m": 2.0,
                               "resistance": {"wave_table": "cw.csv"}}},
        tables={"cw.csv": "Fn,CW\n0.0,0.0\n0.5,0.001\n"}))
    assert "surface" not in hc.estimate_blocked


def test_uv120_file_round_trip():
    case = load_case("uv120")
    assert case.data["hull"]["diameter_m"] == 3.5            # ERRATA 6
