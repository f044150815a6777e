"""The case-file reference (docs/user-guide.md) names every key the parsers accept.

The accepted keys are collected from the parsers' own key lists: every module-level
``*_KEYS`` tuple (or dict, by its keys) of a ``diffprop.io`` module, e.g. ``PROPELLER_KEYS``,
``MESH_KEYS``, ``HULL_KEYS``, ``OPENWATER_CONDITION_KEYS``. A stage that adds a case key adds
it to its module's list, and this test then asks the guide for it. Excluded:
``hull_case.OTHER_STAGE_CONDITION_KEYS`` (keys the resistance parser lets through for other
stages without reading them; each stage that reads one lists it itself).

A key counts as documented where the guide has it in backticks (```key``` or
```key = ...```) or as ``key =`` at the start of a line (a TOML example block).

The second half checks that the lists are the parsers' keys: for the sections whose parser
reads every key (``[propeller]``, ``[mesh]``, ``[water]``, ``[bem]``,
``[conditions.openwater]``) the keys read equal the list; for ``[hull]`` and its appendages,
whose reads depend on the branch, the keys read on the built-in ``uv120`` and on a size given
by length and diameter lie in the list.
"""

import importlib
import pkgutil
import re
from pathlib import Path

import pytest

import diffprop.io
from diffprop.io import case as case_module
from diffprop.io.case import case_from_dict, load_case

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "user-guide.md"
EXCLUDED = {("diffprop.io.hull_case", "OTHER_STAGE_CONDITION_KEYS")}


def accepted_keys() -> dict[str, list[str]]:
    """``{key: ["module.LIST", ...]}`` over every ``*_KEYS`` list of the diffprop.io modules."""
    keys: dict[str, list[str]] = {}
    for info in pkgutil.iter_modules(diffprop.io.__path__):
        module = importlib.import_module(f"diffprop.io.{info.name}")
        for attr, value in vars(module).items():
            if not attr.endswith("_KEYS") or (module.__name__, attr) in EXCLUDED:
                continue
            if not isinstance(value, (tuple, list, dict, frozenset, set)):
                continue
            names = list(value)
            if not names or not all(isinstance(k, str) for k in names):
                continue
            for key in names:
                keys.setdefault(key, []).append(f"{info.name}.{attr}")
    return keys


def documented(key: str, text: str) -> bool:
    k = re.escape(key)
    return bool(re.search(rf"`{k}(`|\s*=)", text) or re.search(rf"(?m)^\s*{k}\s*=", text))


def test_the_key_lists_are_found():
    """The collection sees the lists it is meant to (so the next test cannot pass empty)."""
    keys = accepted_keys()
    for key, where in (("preset", "mesh_case.MESH_KEYS"),
                       ("blade_table", "propeller.PROPELLER_KEYS"),
                       ("temperature_C", "hull_case.WATER_KEYS"),
                       ("correlation_allowance", "hull_case.HULL_KEYS"),
                       ("chord_m", "hull_case.APPENDAGE_KEYS"),
                       ("speed_kn", "hull_case.CONDITION_KEYS"),
                       ("wave_table", "hull_case.RESISTANCE_KEYS"),
                       ("friction_line", "openwater_case.OPENWATER_CONDITION_KEYS"),
                       ("wake_pitch_floor", "openwater_case.BEM_KEYS")):
        assert where in keys.get(key, []), (key, where)
    assert not any("OTHER_STAGE_CONDITION_KEYS" in w for ws in keys.values() for w in ws)


def test_user_guide_names_every_accepted_key():
    assert GUIDE.is_file(), f"{GUIDE} is missing: it holds the case-file reference"
    text = GUIDE.read_text(encoding="utf-8")
    missing = {k: v for k, v in sorted(accepted_keys().items()) if not documented(k, text)}
    assert not missing, ("docs/user-guide.md does not name these case keys (as `key` or "
                         f"'key =' in a TOML block): {missing}")


@pytest.mark.parametrize("text, key, expected", [
    ("the `tip_r_R` key", "tip_r_R", True),
    ("`tip_r_R = 1.0`", "tip_r_R", True),
    ("```toml\n[mesh]\ntip_r_R = 1.0\n```", "tip_r_R", True),
    ("tip_r_R is mentioned in prose only", "tip_r_R", False),
    ("`tip_r_R_max`", "tip_r_R", False),
    ("`kind`", "kind", True),
])
def test_documented_matcher(text, key, expected):
    assert documented(key, text) is expected


# ---- the lists are the parsers' keys ------------------------------------------------------

@pytest.fixture
def reads(monkeypatch):
    """Records (section name, key) for every key a parser looks up in a Section."""
    seen: set[tuple[str, str]] = set()
    get, has = case_module.Section._get, case_module.Section.has

    def spy_get(self, key, default):
        seen.add((self.name, key))
        return get(self, key, default)

    def spy_has(self, key):
        seen.add((self.name, key))
        return has(self, key)

    monkeypatch.setattr(case_module.Section, "_get", spy_get)
    monkeypatch.setattr(case_module.Section, "has", spy_has)
    return seen


def _keys_of(seen, section):
    return {k for s, k in seen if s == section}


def test_sections_read_exactly_their_listed_keys(reads):
    from diffprop.io.hull_case import WATER_KEYS, load_water
    from diffprop.io.mesh_case import MESH_KEYS, mesh_options
    from diffprop.io.openwater_case import BEM_KEYS, OPENWATER_CONDITION_KEYS, load_openwater_case
    from diffprop.io.propeller import PROPELLER_KEYS, load_propeller

    case = load_case("dtmb4119")
    data = dict(case.data, bem={}, water={"kind": "sea", "temperature_C": 15.0})
    full = case_from_dict(data, case.path)
    load_propeller(full)
    mesh_options(case_from_dict({"mesh": {}}, "c.toml"))
    load_openwater_case(full)
    load_water(full)
    assert _keys_of(reads, "propeller") == set(PROPELLER_KEYS)
    assert _keys_of(reads, "mesh") == set(MESH_KEYS)
    assert _keys_of(reads, "bem") == set(BEM_KEYS)
    assert _keys_of(reads, "conditions.openwater") == set(OPENWATER_CONDITION_KEYS)
    assert _keys_of(reads, "water") == set(WATER_KEYS)


def test_hull_reads_only_listed_keys(reads):
    from diffprop.io.hull_case import APPENDAGE_KEYS, HULL_KEYS, load_hull_case

    load_hull_case("uv120")
    by_size = load_case("uv120")
    hull = {k: v for k, v in by_size.data["hull"].items()
            if k not in ("displacement_t", "prismatic_coefficient", "length_diameter_ratio",
                          "nose_share")}
    hull.update(length_m=20.0, diameter_m=3.0, nose_length_m=4.0, tail_length_m=6.0)
    load_hull_case(case_from_dict(dict(by_size.data, hull=hull), by_size.path))
    hull_read = _keys_of(reads, "hull")
    assert {"length_m", "displacement_t", "appendages"} <= hull_read <= set(HULL_KEYS)
    appendage_read = {k for s, k in reads if s.startswith("hull.appendages")}
    assert appendage_read and appendage_read <= set(APPENDAGE_KEYS)
