"""Case-file parsing for the open-water stage: ``[conditions.openwater]`` and ``[bem]``.

``[conditions.openwater]`` (all optional):

    shaft_speed_rps = 10.0          # n; with [water] it sets the Reynolds number
    reynolds_07R = 1.0e6            # or: section Reynolds number at 0.7R, held at every J
    advance_ratios = [0.5, 0.7]     # default J list for `diffprop openwater`
    shaft_depth_m = 0.5             # shaft-axis depth below the free surface (cavitation)
    atmospheric_pressure_Pa = 101325.0
    friction_line = "ittc78"        # strip section drag (bem/forces.py):
                                    #   "ittc78" (default): ITTC-1978 propeller method,
                                    #     C_D = 2 (1 + 2 t/c) C_F; smooth-blade C_F, or the
                                    #     rough-blade one where [propeller] blade_roughness_m > 0
                                    #   "ittc57": ITTC-1957 line with Hoerner's form factor
                                    #     (smooth; needs blade_roughness_m = 0)
                                    #   "constant": C_D = section_drag at every radius
    section_drag = 0.008            # total section C_D (both sides), 0 .. 0.05; only with
                                    # (and required by) friction_line = "constant"

``[bem]`` (all optional): ``kutta = "pressure" | "linear"``, ``wake_pitch = "aligned" |
"undisturbed" | "geometric"`` (the blade's pitch P(r) at every J: a rigid wake),
``wake_pitch_floor`` (fraction of the blade pitch, 0.05 .. 1).
"""

from __future__ import annotations

from dataclasses import dataclass

from diffprop.bem.cavitation import CavitationConditions
from diffprop.bem.forces import FRICTION_LINES
from diffprop.bem.openwater import WAKE_PITCH_MODELS, OpenWaterConditions, SolverSettings
from diffprop.bem.solver import KUTTA_CONDITIONS
from diffprop.errors import CaseError
from diffprop.fluid.water import water_properties
from diffprop.io.case import Case
from diffprop.io.hull_case import load_water

DEFAULT_ADVANCE_RATIOS = (0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
DEFAULT_FRICTION_LINE = FRICTION_LINES[0]          # "ittc78"
MAX_SECTION_DRAG = 0.05
#: keys of ``[conditions.openwater]``
OPENWATER_CONDITION_KEYS = ("shaft_speed_rps", "reynolds_07R", "advance_ratios",
                            "shaft_depth_m", "atmospheric_pressure_Pa", "friction_line",
                            "section_drag")
#: keys of ``[bem]``
BEM_KEYS = ("kutta", "wake_pitch", "wake_pitch_floor")


@dataclass(frozen=True)
class OpenWaterCase:
    conditions: OpenWaterConditions
    settings: SolverSettings
    cavitation: CavitationConditions | None
    advance_ratios: tuple[float, ...]


def load_openwater_case(case: Case) -> OpenWaterCase:
    water = load_water(case) if case.has("water") else water_properties("fresh", 15.0)
    shaft, re07, js, cav = 10.0, None, DEFAULT_ADVANCE_RATIOS, None
    line, drag = DEFAULT_FRICTION_LINE, None
    cond = case.data.get("conditions", {}).get("openwater")
    if cond is not None:
        sec = case.section("conditions").sub("openwater")
        shaft = sec.number("shaft_speed_rps", default=None, gt=0.0, le=1000.0)
        re07 = sec.number("reynolds_07R", default=None, ge=1e4, le=1e10)
        if shaft is None:
            shaft = 10.0
        if sec.has("advance_ratios"):
            values = sec.table["advance_ratios"]
            sec._used.add("advance_ratios")
            if (not isinstance(values, list) or not values
                    or not all(isinstance(v, (int, float)) for v in values)):
                raise sec.error("advance_ratios", "must be a non-empty list of numbers")
            if any(not (0.0 <= v <= 3.0) for v in values):
                raise sec.error("advance_ratios", "values must lie in 0 .. 3")
            js = tuple(float(v) for v in values)
        depth = sec.number("shaft_depth_m", default=None, gt=0.0, le=1e4)
        patm = sec.number("atmospheric_pressure_Pa", default=101325.0, ge=0.0, le=1e7)
        line = sec.choice("friction_line", FRICTION_LINES, default=DEFAULT_FRICTION_LINE)
        drag = sec.number("section_drag", default=None, ge=0.0, le=MAX_SECTION_DRAG)
        if drag is not None and line != "constant":
            raise sec.error("section_drag", f"is used only with friction_line = 'constant' "
                                            f"(got friction_line = {line!r})")
        if drag is None and line == "constant":
            raise sec.error("section_drag", f"is required by friction_line = 'constant' "
                                            f"(allowed: 0 .. {MAX_SECTION_DRAG:g})")
        if depth is not None:
            cav = CavitationConditions(shaft_depth_m=depth, atmospheric_pressure_Pa=patm,
                                       vapour_pressure_Pa=float(water.vapour_pressure_Pa))
        for key in list(sec.table):
            if key not in sec._used and key not in _IGNORED_HERE:
                raise CaseError(f"{case.file}: [conditions.openwater] unknown key '{key}'")
    conditions = OpenWaterConditions(
        shaft_speed_rps=shaft, density_kg_m3=float(water.density_kg_m3),
        kinematic_viscosity=float(water.kinematic_viscosity_m2_s), reynolds_07R=re07,
        friction_line=line, section_drag=drag)
    _check_roughness_line(case, line)
    settings = SolverSettings()
    if case.has("bem"):
        b = case.section("bem")
        settings = SolverSettings(
            kutta=b.choice("kutta", KUTTA_CONDITIONS, default="pressure"),
            wake_pitch=b.choice("wake_pitch", WAKE_PITCH_MODELS, default="aligned"),
            wake_pitch_floor=b.number("wake_pitch_floor", default=0.5, ge=0.05, le=1.0),
        )
        b.finish()
    return OpenWaterCase(conditions, settings, cav, js)


def _check_roughness_line(case: Case, line: str) -> None:
    """A rough blade ([propeller] blade_roughness_m > 0) needs the ITTC-78 line: the other
    lines have no roughness term, and silently ignoring it would hide the choice. (The key's
    own range is checked by :func:`diffprop.io.propeller.load_propeller`.)"""
    roughness = case.data.get("propeller", {}).get("blade_roughness_m", 0.0)
    if (isinstance(roughness, (int, float)) and not isinstance(roughness, bool)
            and roughness > 0.0 and line != "ittc78"):
        raise CaseError(
            f"{case.file}: [propeller] blade_roughness_m = {roughness:g} is used only by "
            f"friction_line = 'ittc78' ([conditions.openwater] friction_line = {line!r}); "
            f"set blade_roughness_m = 0 or friction_line = 'ittc78'")


# keys of [conditions.openwater] read by other stages (none yet)
_IGNORED_HERE: tuple[str, ...] = ()
