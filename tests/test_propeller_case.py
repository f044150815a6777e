"""The [propeller] section and blade-table CSV: built-in cases and one-line errors."""

import math
import warnings

import numpy as np
import pytest

from diffprop.errors import CaseError
from diffprop.io.case import builtin_case_names, case_from_dict, load_case
from diffprop.io.propeller import PROPELLER_KEYS, load_propeller, measured_openwater_path

GOOD_ROWS = [
    "r_R,c_D,P_D,skew_deg,t_D",
    "0.2,0.30,1.0,0.0,0.040",
    "0.5,0.40,1.0,5.0,0.025",
    "0.8,0.35,0.9,10.0,0.012",
    "1.0,0.00,0.8,15.0,0.000",
]


def _case(tmp_path, rows, **overrides):
    csv = tmp_path / "blade.csv"
    csv.write_text("# test table\n" + "\n".join(rows) + "\n")
    prop = {"name": "test", "blades": 4, "diameter_m": 2.0, "hub_radius_ratio": 0.2,
            "rotation": "right", "thickness_form": "naca66mod", "meanline": "a=0.8",
            "blade_table": "blade.csv"}
    prop.update(overrides)
    return case_from_dict({"propeller": prop}, tmp_path / "case.toml")


def _error(tmp_path, rows, **overrides) -> str:
    with pytest.raises(CaseError) as info:
        load_propeller(_case(tmp_path, rows, **overrides))
    msg = str(info.value)
    assert "\n" not in msg
    return msg


def test_builtin_dtmb4119():
    """DTMB 4119: Z = 3, D = 0.3048 m, hub 0.2, right-handed, NACA 66 mod + a=0.8, t_D and t_c
    both given and consistent."""
    prop = load_propeller("dtmb4119")
    assert (prop.blades, prop.rotation, prop.thickness_form, prop.meanline) == (
        3, 1, "naca66mod", "a=0.8")
    assert float(prop.diameter_m) == 0.3048 and float(prop.hub_radius_ratio) == 0.2
    assert float(prop.table.c_D[-1]) == 0.0 and float(prop.table.f_c[1]) == 0.02318
    path = measured_openwater_path("dtmb4119")
    assert path.name == "dtmb4119_openwater.csv" and path.is_file()
    assert (path.parent / "dtmb4119_circulation.csv").is_file()
    text = (path.parent / "dtmb4119.csv").read_text()
    assert text.startswith("# DTMB")


def test_builtin_hsp5():
    """HSP-5: Table 4-5 values, rake 5 deg added as (r_R - 0.15) tan(5 deg) / 2 (0.03718 at the
    tip), camber column (assumption) present and positive."""
    prop = load_propeller("hsp5")
    assert (prop.blades, prop.name, float(prop.diameter_m)) == (5, "HSP-5", 1.455)
    assert float(prop.hub_radius_ratio) == 0.15
    assert float(prop.table.rake_D[-1]) == pytest.approx(0.85 * math.tan(math.radians(5)) / 2,
                                                         rel=1e-12)
    assert float(prop.table.c_D[0]) == 0.3183 and float(prop.table.skew_deg[-1]) == 46.9725
    assert np.all(np.asarray(prop.table.f_c) > 0)
    case = load_case("hsp5")
    assert "propeller" in case.data


@pytest.mark.parametrize("name", builtin_case_names())
def test_builtin_cases_load_without_warnings(name):
    """A built-in case runs without warnings (issue 27): its blade table has no column the
    parser ignores. Cases without a [propeller] (uv120) have nothing to load."""
    case = load_case(name)
    if not case.has("propeller"):
        pytest.skip(f"{name} has no [propeller]")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_propeller(case)


def test_user_table_with_unknown_columns_warns_once(tmp_path):
    """A user table keeps the warning: extra columns are named once, in file order, and the
    table loads as without them."""
    rows = [GOOD_ROWS[0] + ",pitch_angle_deg,note"] + [r + ",45.0,1" for r in GOOD_ROWS[1:]]
    with pytest.warns(UserWarning, match=r"blade.csv: ignored columns: pitch_angle_deg, note$"
                      ) as record:
        prop = load_propeller(_case(tmp_path, rows))
    assert len([w for w in record if "ignored columns" in str(w.message)]) == 1
    np.testing.assert_allclose(np.asarray(prop.table.t_D), [0.04, 0.025, 0.012, 0.0])


def test_keys_are_the_parsed_and_documented_ones(tmp_path):
    """PROPELLER_KEYS is the set the parser reads (its 'known' list for an unknown key) and
    each key is in the module docstring's key list."""
    import diffprop.io.propeller as module

    with pytest.raises(CaseError) as info:
        load_propeller(_case(tmp_path, GOOD_ROWS, colour="red"))
    msg = str(info.value)
    assert "unknown key 'colour'" in msg
    known = msg.split("(known: ", 1)[1].rstrip(")").split(", ")
    assert sorted(known) == sorted(PROPELLER_KEYS)
    for key in PROPELLER_KEYS:
        assert f"    {key} " in module.__doc__, key


def test_good_table_and_options(tmp_path):
    """t_c instead of t_D gives t_D = t_c c_D; f_D gives f_c = f_D / c_D (previous station's
    value at a zero-chord tip); left rotation -> -1."""
    rows = ["r_R,c_D,P_D,skew_deg,t_c,f_D", "0.2,0.30,1.0,0,0.2,0.006",
            "0.6,0.40,1.0,0,0.1,0.008", "1.0,0.0,1.0,0,0.05,0.0"]
    prop = load_propeller(_case(tmp_path, rows, rotation="left"))
    np.testing.assert_allclose(np.asarray(prop.table.t_D), [0.06, 0.04, 0.0])
    np.testing.assert_allclose(np.asarray(prop.table.f_c), [0.02, 0.02, 0.02])
    assert prop.rotation == -1
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_propeller(_case(tmp_path, GOOD_ROWS))          # no ignored columns, no warning


@pytest.mark.parametrize(
    "rows, column, row",
    [
        (GOOD_ROWS[:2] + ["0.2,0.40,1.0,5.0,0.025"] + GOOD_ROWS[3:], "r_R", 2),   # not increasing
        (GOOD_ROWS[:2] + ["0.5,-0.40,1.0,5.0,0.025"] + GOOD_ROWS[3:], "c_D", 2),  # negative chord
        (["r_R,c_D,P_D,skew_deg,t_D", "0.1,0.3,1,0,0.04"] + GOOD_ROWS[2:], "r_R", 1),  # in hub
        (GOOD_ROWS[:4] + ["1.05,0.00,0.8,15.0,0.000"], "r_R", 4),               # beyond tip
        (GOOD_ROWS[:2] + ["0.5,,1.0,5.0,0.025"] + GOOD_ROWS[3:], "c_D", 2),       # empty cell
        (GOOD_ROWS[:2] + ["0.5,nan,1.0,5.0,0.025"] + GOOD_ROWS[3:], "c_D", 2),    # NaN
        (GOOD_ROWS[:2] + ["0.5,0.40,0.0,5.0,0.025"] + GOOD_ROWS[3:], "P_D", 2),   # P_D <= 0
        (GOOD_ROWS[:2] + ["0.5,0.40,1.0,5.0,-0.02"] + GOOD_ROWS[3:], "t_D", 2),   # t < 0
        (GOOD_ROWS[:2] + ["0.5,0.00,1.0,5.0,0.025"] + GOOD_ROWS[3:], "c_D", 2),   # zero chord
        (GOOD_ROWS[:4] + ["1.0,0.00,0.8,15.0,0.001"], "t_D", 4),                # t at zero chord
        ([GOOD_ROWS[0] + ",rake_D"] + [r + ",0" for r in GOOD_ROWS[1:2]]
         + [GOOD_ROWS[2] + ","] + [r + ",0" for r in GOOD_ROWS[3:]], "rake_D", 2),  # empty opt.
    ],
)
def test_bad_table_one_line_error(tmp_path, rows, column, row):
    """Each bad table gives one line naming the file, the column and the 1-based data row."""
    msg = _error(tmp_path, rows)
    assert "blade.csv" in msg and f"'{column}'" in msg and f"row {row}" in msg


def test_thickness_disagreement(tmp_path):
    rows = ["r_R,c_D,P_D,skew_deg,t_D,t_c", "0.2,0.30,1.0,0,0.060,0.2",
            "0.6,0.40,1.0,0,0.050,0.1", "1.0,0.0,1.0,0,0.0,0.05"]
    msg = _error(tmp_path, rows)
    assert "blade.csv" in msg and "'t_D'" in msg and "row 2" in msg and "t_c" in msg


def test_camber_disagreement(tmp_path):
    rows = ["r_R,c_D,P_D,skew_deg,t_D,f_c,f_D", "0.2,0.30,1.0,0,0.06,0.02,0.006",
            "0.6,0.40,1.0,0,0.04,0.02,0.010", "1.0,0.0,1.0,0,0.0,0.01,0.0"]
    msg = _error(tmp_path, rows)
    assert "'f_c'" in msg and "row 2" in msg


@pytest.mark.parametrize("missing", ["r_R", "c_D", "P_D", "skew_deg"])
def test_missing_required_column(tmp_path, missing):
    header = GOOD_ROWS[0].split(",")
    keep = [i for i, h in enumerate(header) if h != missing]
    rows = [",".join(r.split(",")[i] for i in keep) for r in GOOD_ROWS]
    msg = _error(tmp_path, rows)
    assert "blade.csv" in msg and f"'{missing}'" in msg


def test_missing_thickness_column(tmp_path):
    rows = [",".join(r.split(",")[:4]) for r in GOOD_ROWS]
    msg = _error(tmp_path, rows)
    assert "blade.csv" in msg and "t_D" in msg and "t_c" in msg


def test_too_few_stations(tmp_path):
    assert "at least 3" in _error(tmp_path, GOOD_ROWS[:3])


@pytest.mark.parametrize(
    "key, value, words",
    [
        ("blades", 1, ("propeller.blades", ">= 2")),
        ("blades", 2.5, ("propeller.blades", "integer")),
        ("diameter_m", 0.0, ("propeller.diameter_m", "> 0")),
        ("hub_radius_ratio", 1.0, ("propeller.hub_radius_ratio", "< 1")),
        ("rotation", "cw", ("propeller.rotation", "'right'")),
        ("thickness_form", "naca65", ("propeller.thickness_form", "'naca66mod'")),
        ("meanline", "a=1.0", ("propeller.meanline", "'a=0.8mod'")),
        ("blade_table", "nope.csv", ("propeller.blade_table", "not found")),
        ("rake_deg", 60.0, ("propeller.rake_deg", "<= 45")),
        ("measured_openwater", "nope.csv", ("propeller.measured_openwater", "not found")),
        ("colour", "red", ("unknown key 'colour'",)),
    ],
)
def test_bad_keys_one_line_error(tmp_path, key, value, words):
    msg = _error(tmp_path, GOOD_ROWS, **{key: value})
    assert "case.toml" in msg
    for w in words:
        assert w in msg


def test_hub_above_first_station(tmp_path):
    """The first station must not lie inside the hub (r_R >= hub_radius_ratio)."""
    msg = _error(tmp_path, GOOD_ROWS, hub_radius_ratio=0.25)
    assert "'r_R' row 1" in msg and "0.25" in msg
