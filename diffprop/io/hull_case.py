"""Case sections ``[water]``, ``[hull]`` and ``[conditions]`` -> Water, Hull, Condition pytrees.

Used by ``diffprop resistance`` and by every later stage that needs the hull. Each key is
validated with a one-line :class:`~diffprop.errors.CaseError` naming the file, the key and the
allowed range; keys a table does not know are errors. The full key reference with units and
defaults is in ``docs/resistance.md``.

``[water]``: ``kind`` ("sea" | "fresh"), ``temperature_C`` (0..40), ``salinity_g_kg`` (sea only,
0..42, default 35). Without a ``[water]`` section: sea water at 15 C.

``[hull]``: the size from exactly one of

* two of ``length_m``, ``diameter_m``, ``length_diameter_ratio`` (> 1), or
* ``displacement_t`` + ``length_diameter_ratio`` + ``prismatic_coefficient`` (the volume is
  displacement / water density; the body is then the Myring body with that Cp);

the Myring profile from ``nose_length_m``/``tail_length_m`` (defaults 0.2 L and 0.3 L) or from
``prismatic_coefficient`` (+ ``nose_share`` = a / (a + c), default 0.4), plus ``nose_index``
(1..4, default 2) and ``tail_angle_deg`` (0..45, default 20); ``wetted_area_m2`` (optional,
else integrated), ``form_factor`` ("hoerner" or k in 0..1, default "hoerner"),
``correlation_allowance`` (-0.001..0.005, default 0), and ``[[hull.appendages]]`` (``name``,
``kind``, ``count``, ``chord_m``, one of ``span_m`` / ``span_chord_ratio`` /
``planform_area_m2``, one of ``thickness_chord_ratio`` / ``section = "NACA00tt"``,
``form_factor``).

``[conditions.NAME]`` (any NAME): the resistance keys are :data:`CONDITION_KEYS`:
``speed_kn`` (design speed, > 0), ``axis_depth_m`` (present = near the surface: hull-axis depth
below the free surface, > 0) and the sub-table ``[conditions.NAME.resistance]`` with ``table``
(RT(V) csv, columns V_kn, RT_kN) and/or ``wave_table`` (CW(Fn) csv, columns Fn, CW). A
condition table with none of these keys but only keys of other stages
(:data:`OTHER_STAGE_CONDITION_KEYS`, e.g. ``[conditions.openwater]``) is not a resistance
condition and is skipped; any other key is an error.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from diffprop.errors import CaseError
from diffprop.fluid.constants import KNOT_M_S
from diffprop.fluid.water import (
    SALINITY_RANGE_G_KG,
    TEMPERATURE_RANGE_C,
    WATER_KINDS,
    Water,
    water_properties,
)
from diffprop.hull.appendages import APPENDAGE_KINDS, appendages
from diffprop.hull.body import NOSE_INDEX_RANGE, Body, myring_body, prismatic_coefficient
from diffprop.hull.given import given_curve
from diffprop.hull.hull import Hull
from diffprop.hull.resistance import Condition
from diffprop.hull.wave import check_wave_depth, minimum_axis_depth, wave_estimate_note
from diffprop.io.case import Case, Section, load_case
from diffprop.io.tables import read_table

#: keys of ``[water]``
WATER_KEYS = ("kind", "temperature_C", "salinity_g_kg")
#: keys of ``[hull]`` (``appendages``: the array of tables ``[[hull.appendages]]``)
HULL_KEYS = ("length_m", "diameter_m", "length_diameter_ratio", "displacement_t",
             "prismatic_coefficient", "nose_length_m", "tail_length_m", "nose_share",
             "nose_index", "tail_angle_deg", "wetted_area_m2", "form_factor",
             "correlation_allowance", "appendages")
#: keys of each ``[[hull.appendages]]`` table
APPENDAGE_KEYS = ("name", "kind", "count", "chord_m", "span_m", "span_chord_ratio",
                  "planform_area_m2", "thickness_chord_ratio", "section", "form_factor")
#: keys of ``[conditions.NAME]`` that the resistance stage reads
CONDITION_KEYS = ("speed_kn", "axis_depth_m", "resistance")
#: keys of ``[conditions.NAME.resistance]``
RESISTANCE_KEYS = ("table", "wave_table")
#: keys of ``[conditions.NAME]`` that belong to later stages (propulsion, open water,
#: cavitation). The resistance parser accepts them without reading them; a stage that adds a
#: condition key appends it here (one documented list, so a typo is still an error).
OTHER_STAGE_CONDITION_KEYS = (
    "shaft_speed_rps", "shaft_speed_rpm", "reynolds_07R", "advance_ratio", "advance_ratios",
    "wake_fraction", "thrust_deduction", "relative_rotative_efficiency", "thrust_kN",
    "shaft_depth_m", "shaft_immersion_m", "immersion_m", "cavitation_number",
    "atmospheric_pressure_Pa", "inflow_speed_m_s", "wake", "propeller", "image", "powering",
)


@dataclass(frozen=True)
class HullCase:
    """Everything the resistance stage reads from a case.

    ``estimate_blocked`` maps a condition name to the reason its estimate cannot be made
    (near the surface, shallower than the wave method's limit, but with a given RT(V) curve).
    ``derived`` holds numbers worth reporting (wetted area, volume, displacement, Cp).
    """

    case: Case
    water: Water
    hull: Hull
    conditions: dict[str, Condition]
    estimate_blocked: dict[str, str] = field(default_factory=dict)
    derived: dict[str, float] = field(default_factory=dict)


# ---- water -------------------------------------------------------------------------------------
DEFAULT_WATER = ("sea", 15.0)


def load_water(case: Case) -> Water:
    """``[water]``; a case without the section gets sea water at 15 C (:data:`DEFAULT_WATER`).
    Where the section is written, ``kind`` and ``temperature_C`` are required."""
    if not case.has("water"):
        return water_properties(*DEFAULT_WATER)
    sec = case.section("water")
    kind = sec.choice("kind", WATER_KINDS)
    t_lo, t_hi = TEMPERATURE_RANGE_C
    temperature = sec.number("temperature_C", ge=t_lo, le=t_hi)
    salinity = None
    if sec.has("salinity_g_kg"):
        if kind == "fresh":
            raise sec.error("salinity_g_kg", "is only allowed with kind = \"sea\"")
        s_lo, s_hi = SALINITY_RANGE_G_KG
        salinity = sec.number("salinity_g_kg", ge=s_lo, le=s_hi)
    sec.finish()
    return water_properties(kind, temperature, salinity)


# ---- hull --------------------------------------------------------------------------------------
def _naca_thickness(sec: Section, key: str, name: str) -> float:
    value = sec.string(key)
    m = re.fullmatch(r"\s*NACA\s*-?\s*(\d{4})\s*", value, flags=re.IGNORECASE)
    if not m:
        raise sec.error(key, f"= {value!r} must be a 4-digit NACA section such as \"NACA0010\"")
    tc = int(m.group(1)[2:]) / 100.0
    if not 0.0 < tc <= 0.4:
        raise sec.error(key, f"= {value!r}: thickness {tc:g} out of range (allowed: > 0, <= 0.4)")
    return tc


def _load_appendages(hull_sec: Section) -> list[dict]:
    raw = hull_sec._get("appendages", [])
    if isinstance(raw, dict):
        raw = [raw]
    if not isinstance(raw, list) or not all(isinstance(it, dict) for it in raw):
        raise hull_sec.error("appendages", "must be an array of tables [[hull.appendages]]")
    items = []
    for i, table in enumerate(raw):
        sec = Section(hull_sec.case, f"hull.appendages[{i}]", table)
        name = sec.string("name", default=f"appendage{i + 1}")
        kind = sec.choice("kind", APPENDAGE_KINDS, default="other")
        count = sec.integer("count", default=1, ge=1, le=32)
        chord = sec.number("chord_m", gt=0.0, le=100.0)
        size_keys = [k for k in ("span_m", "span_chord_ratio", "planform_area_m2") if sec.has(k)]
        if len(size_keys) != 1:
            raise CaseError(f"{sec.case.file}: [{sec.name}] needs exactly one of span_m, "
                            f"span_chord_ratio, planform_area_m2 (has: {', '.join(size_keys)})")
        if size_keys[0] == "span_m":
            area = chord * sec.number("span_m", gt=0.0, le=100.0)
        elif size_keys[0] == "span_chord_ratio":
            area = chord**2 * sec.number("span_chord_ratio", gt=0.0, le=50.0)
        else:
            area = sec.number("planform_area_m2", gt=0.0, le=1e4)
        thick_keys = [k for k in ("thickness_chord_ratio", "section") if sec.has(k)]
        if len(thick_keys) != 1:
            raise CaseError(f"{sec.case.file}: [{sec.name}] needs exactly one of "
                            "thickness_chord_ratio, section")
        if thick_keys[0] == "section":
            tc = _naca_thickness(sec, "section", name)
        else:
            tc = sec.number("thickness_chord_ratio", gt=0.0, le=0.4)
        k = sec.number_or_choice("form_factor", ("hoerner",), default="hoerner", ge=0.0, le=2.0)
        sec.finish()
        items.append(dict(name=name, kind=kind, count=count, chord_m=chord,
                          planform_area_m2=area, thickness_chord_ratio=tc, form_factor=k))
    return items


def _body_for_prismatic(sec: Section, length: float, diameter: float, cp: float,
                        nose_share: float, nose_index: float, tail_angle_deg: float) -> Body:
    """The Myring body of the given Cp: solve the parallel length b (Cp increases with b)."""
    from scipy.optimize import brentq

    def body(b):
        ends = length - b
        return myring_body(length, diameter, nose_share * ends, (1.0 - nose_share) * ends,
                           nose_index, tail_angle_deg)

    cp_of_parallel_length = jax.jit(lambda b: prismatic_coefficient(body(b)))

    def residual(b):
        return float(cp_of_parallel_length(b)) - cp

    cp_min = residual(0.0) + cp
    if cp < cp_min or cp >= 1.0:
        raise sec.error("prismatic_coefficient",
                        f"= {cp:g} cannot be met by this profile (allowed: {cp_min:.4f} <= Cp < 1 "
                        f"for nose_index {nose_index:g}, tail_angle_deg {tail_angle_deg:g}, "
                        f"nose_share {nose_share:g})")
    if residual(0.0) == 0.0:
        return body(0.0)
    return body(brentq(residual, 0.0, length, xtol=1e-12, rtol=1e-14))


def load_hull(case: Case, water: Water) -> tuple[Hull, dict[str, float]]:
    """``[hull]`` -> (:class:`Hull`, derived numbers for the report)."""
    sec = case.section("hull")
    file = case.file
    lo_nose, hi_nose = NOSE_INDEX_RANGE
    nose_index = sec.number("nose_index", default=2.0, ge=lo_nose, le=hi_nose)
    tail_angle = sec.number("tail_angle_deg", default=20.0, ge=0.0, le=45.0)
    cp = sec.number("prismatic_coefficient", default=None, gt=0.3, lt=1.0)
    ratio = sec.number("length_diameter_ratio", default=None, gt=1.0, le=30.0)
    derived: dict[str, float] = {}

    if sec.has("displacement_t"):
        mass_t = sec.number("displacement_t", gt=0.0, le=1e6)
        for key in ("length_m", "diameter_m"):
            if sec.has(key):
                raise sec.error(key, "cannot be combined with displacement_t (give displacement_t, "
                                     "length_diameter_ratio, prismatic_coefficient)")
        if ratio is None or cp is None:
            raise CaseError(f"{file}: [hull] displacement_t needs length_diameter_ratio and "
                            "prismatic_coefficient")
        vol = mass_t * 1000.0 / float(water.density_kg_m3)
        diameter = (4.0 * vol / (math.pi * cp * ratio)) ** (1.0 / 3.0)
        length = ratio * diameter
    else:
        length = sec.number("length_m", default=None, gt=0.0, le=500.0)
        diameter = sec.number("diameter_m", default=None, gt=0.0, le=100.0)
        given = [k for k, v in (("length_m", length), ("diameter_m", diameter),
                                ("length_diameter_ratio", ratio)) if v is not None]
        if len(given) != 2:
            raise CaseError(f"{file}: [hull] needs exactly two of length_m, diameter_m, "
                            f"length_diameter_ratio, or displacement_t (has: "
                            f"{', '.join(given) or 'none'})")
        if length is None:
            length = ratio * diameter
        elif diameter is None:
            diameter = length / ratio
        if not length / diameter > 1.0:
            raise CaseError(f"{file}: [hull] length_m / diameter_m = {length / diameter:g} is out "
                            "of range (allowed: L/D > 1)")

    has_ends = sec.has("nose_length_m") or sec.has("tail_length_m")
    if cp is not None:
        if has_ends:
            raise CaseError(f"{file}: [hull] give either prismatic_coefficient or "
                            "nose_length_m/tail_length_m, not both")
        share = sec.number("nose_share", default=0.4, gt=0.0, lt=1.0)
        body = _body_for_prismatic(sec, length, diameter, cp, share, nose_index, tail_angle)
    else:
        nose = sec.number("nose_length_m", default=0.2 * length, gt=0.0, le=length)
        tail = sec.number("tail_length_m", default=0.3 * length, gt=0.0, le=length)
        if nose + tail > length * (1.0 + 1e-12):
            raise CaseError(f"{file}: [hull] nose_length_m + tail_length_m = {nose + tail:g} "
                            f"exceeds the length {length:g} m")
        body = myring_body(length, diameter, nose, tail, nose_index, tail_angle)
    tail_slope = float(body.tail_length_m) * math.tan(math.radians(tail_angle))
    if tail_slope > 1.5 * diameter:
        raise sec.error("tail_angle_deg", f"= {tail_angle:g}: tail_length * tan(angle) = "
                        f"{tail_slope:.3g} m exceeds 3 R = {1.5 * diameter:.3g} m (the tail "
                        "would bulge); use a smaller angle")

    area = sec.number("wetted_area_m2", default=None, gt=0.0, le=1e6)
    k = sec.number_or_choice("form_factor", ("hoerner",), default="hoerner", ge=0.0, le=1.0)
    ca = sec.number("correlation_allowance", default=0.0, ge=-0.001, le=0.005)
    items = _load_appendages(sec)
    sec.finish()
    from diffprop.hull.body import volume, wetted_area

    vol = float(volume(body))
    derived.update(length_m=float(body.length_m), diameter_m=float(body.diameter_m),
                   integrated_wetted_area_m2=float(wetted_area(body)), volume_m3=vol,
                   displacement_t=vol * float(water.density_kg_m3) / 1000.0,
                   prismatic_coefficient=float(prismatic_coefficient(body)),
                   nose_length_m=float(body.nose_length_m),
                   tail_length_m=float(body.tail_length_m))
    hull = Hull(body=body, correlation_allowance=jnp.asarray(ca),
                wetted_area_m2=None if area is None else jnp.asarray(area),
                form_factor=None if k == "hoerner" else jnp.asarray(float(k)),
                appendages=appendages(items) if items else None, name=case.name)
    return hull, derived


# ---- conditions --------------------------------------------------------------------------------
def _curve_rt(path: Path):
    cols, _ = read_table(path, required=("V_kn", "RT_kN"))
    v, rt = cols["V_kn"], cols["RT_kN"]
    for name, arr, lo in (("V_kn", v, 0.0), ("RT_kN", rt, 0.0)):
        bad = np.flatnonzero(arr <= lo) if name == "V_kn" else np.flatnonzero(arr < lo)
        if bad.size:
            raise CaseError(f"{path.name}: column '{name}' row {bad[0] + 1} = {arr[bad[0]]:g} is "
                            f"out of range (allowed: {'> 0' if name == 'V_kn' else '>= 0'})")
    return given_curve(v * KNOT_M_S, rt * 1e3, x_label="V_kn", y_label="RT_kN",
                       source=path.name, x_scale=KNOT_M_S)


def _curve_cw(path: Path):
    cols, _ = read_table(path, required=("Fn", "CW"))
    fn, cw = cols["Fn"], cols["CW"]
    if np.any(fn < 0.0) or np.any(cw < 0.0):
        raise CaseError(f"{path.name}: columns 'Fn' and 'CW' must be >= 0")
    return given_curve(fn, cw, x_label="Fn", y_label="CW", source=path.name)


def load_conditions(case: Case, hull: Hull) -> tuple[dict[str, Condition], dict[str, str]]:
    """The resistance conditions (see the module docstring) and the blocked estimates."""
    sec = case.section("conditions")
    for key, value in sec.table.items():
        if not isinstance(value, dict):
            raise sec.error(key, "must be a table [conditions.NAME]")
    conditions: dict[str, Condition] = {}
    blocked: dict[str, str] = {}
    diameter = float(hull.body.diameter_m)
    for name, csec in sec.subsections().items():
        keys = set(csec.keys())
        if not keys & set(CONDITION_KEYS):
            foreign = keys - set(OTHER_STAGE_CONDITION_KEYS)
            if keys and not foreign:
                continue                      # a condition of another stage (e.g. openwater)
            raise CaseError(
                f"{case.file}: [conditions.{name}] "
                + (f"unknown key '{sorted(foreign)[0]}' " if foreign else "is empty ")
                + f"(a resistance condition needs speed_kn or a [conditions.{name}.resistance] "
                "table)")
        for key in keys & set(OTHER_STAGE_CONDITION_KEYS):
            csec._used.add(key)
        speed = csec.number("speed_kn", default=None, gt=0.0, le=60.0)
        depth = None
        if csec.has("axis_depth_m"):
            value = csec.table["axis_depth_m"]
            if isinstance(value, (int, float)) and not isinstance(value, bool) \
                    and math.isfinite(value) and value <= 0.0:
                raise csec.error("axis_depth_m", f"= {value:g} puts the hull axis at or above "
                                 "the free surface (allowed: > 0, depth below the surface)")
            depth = csec.number("axis_depth_m", gt=0.0, le=1e4)
        rt_curve = cw_curve = None
        rsec = csec.sub("resistance", required=False)
        if rsec is not None:
            table = rsec.path("table", default=None)
            wave_table = rsec.path("wave_table", default=None)
            rsec.finish()
            if table is None and wave_table is None:
                raise CaseError(f"{case.file}: [conditions.{name}.resistance] needs table "
                                "(RT(V): V_kn, RT_kN) or wave_table (CW(Fn): Fn, CW)")
            rt_curve = _curve_rt(table) if table is not None else None
            cw_curve = _curve_cw(wave_table) if wave_table is not None else None
            if cw_curve is not None and depth is None:
                raise CaseError(f"{case.file}: [conditions.{name}.resistance] wave_table needs "
                                f"axis_depth_m in [conditions.{name}] (a deep condition has no "
                                "wave resistance)")
        csec.finish()
        if depth is not None and cw_curve is None:
            where = f"{case.file}: conditions.{name}.axis_depth_m"
            if depth < minimum_axis_depth(diameter):
                if rt_curve is None:
                    check_wave_depth(diameter, depth, where=where)   # raises
                blocked[name] = wave_estimate_note(diameter, depth)
        conditions[name] = Condition(
            speed_m_s=None if speed is None else jnp.asarray(speed * KNOT_M_S),
            axis_depth_m=None if depth is None else jnp.asarray(depth),
            given_resistance=rt_curve, given_wave_coefficient=cw_curve, name=name)
    if not conditions:
        raise CaseError(f"{case.file}: [conditions] has no resistance condition "
                        "(a [conditions.NAME] with speed_kn or a resistance table)")
    return conditions, blocked


def load_hull_case(spec: str | Path | Case) -> HullCase:
    """Load ``[water]``, ``[hull]`` and ``[conditions]`` of a case (name, path or Case)."""
    case = spec if isinstance(spec, Case) else load_case(spec)
    water = load_water(case)
    hull, derived = load_hull(case, water)
    conditions, blocked = load_conditions(case, hull)
    return HullCase(case=case, water=water, hull=hull, conditions=conditions,
                    estimate_blocked=blocked, derived=derived)
