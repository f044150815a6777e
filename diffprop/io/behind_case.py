"""Case keys of the behind-hull and powering stages (issue 28): powering conditions and the wake.

Read on top of :mod:`diffprop.io.hull_case` (``[water]``, ``[hull]``, ``[conditions]``) and
:mod:`diffprop.io.propeller` (``[propeller]``). A **powering condition** is a
``[conditions.NAME]`` with ``speed_kn`` and a resistance source (the estimate, or a given RT(V)
curve where the estimate is not valid); ``[conditions.openwater]`` is not one.

``[conditions.NAME]`` keys of this stage (besides the resistance keys speed_kn, axis_depth_m,
resistance):

* ``shaft_depth_m``: propeller shaft depth below the free surface, m (> 0; default
  ``axis_depth_m``; required where the condition has none). Sets the cavitation pressure and
  the image plane.
* ``image``: "negative" (phi = 0 on the surface, the high-Froude limit), "rigid" (the paper's
  eq. 2, d phi / dz = 0) or "none". Default: "none" when the shaft is deeper than
  :data:`DEEP_IMAGE_DIAMETERS` propeller diameters, else "negative" (ERRATA 14).
* ``atmospheric_pressure_Pa``: 0..1e7, default 101325 (as in ``[conditions.openwater]``).
* ``[conditions.NAME.powering]``: any key of ``[powering]``, overriding it for this condition.

``[powering]`` (:data:`POWERING_KEYS`): ``thrust_deduction`` t (0 <= t < 0.6) and
``wake_fraction`` w (0 <= w < 0.8, the volumetric mean of the effective wake), required here or
in every condition; ``eta_shaft``, ``eta_gearbox``, ``eta_other`` (0 < eta <= 1, default 1);
eta_M is their product.

``[wake]``: exactly one of ``model = "cruciform"`` (the built-in model wake,
:func:`diffprop.hull.wake_field.cruciform_wake`; ``"uniform"`` gives a uniform inflow 1 - w) or
``table = "wake.csv"`` (columns r_R, theta_deg, vx_VS, vt_VS, vr_VS, velocity / ship speed;
theta = 0 at 12 o'clock, positive clockwise seen from aft). A table gives the shape: its vx is
rescaled so that the volumetric mean over hub..tip is 1 - w of each condition (vt, vr kept).
A case without ``[wake]`` gets the uniform wake.

Ventilation guard: a warning where the tip immersion (h - R) / D < 0.5, an error below 0.25.
Every bad value is a one-line :class:`~diffprop.errors.CaseError` naming the file, the key and
the allowed range.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from diffprop.errors import CaseError
from diffprop.fluid.constants import KNOT_M_S
from diffprop.geometry.propeller import Propeller
from diffprop.hull.resistance import Condition, ResistanceResult, resistance
from diffprop.hull.wake_field import (
    WakeField,
    check_wake_fraction,
    cruciform_wake,
    scale_to_wake_fraction,
    table_columns,
    uniform_wake,
    wake_from_columns,
)
from diffprop.io.case import Case, Section, load_case
from diffprop.io.hull_case import HullCase, load_hull_case
from diffprop.io.output import write_csv
from diffprop.io.propeller import load_propeller
from diffprop.io.tables import read_table

IMAGE_CHOICES = ("negative", "rigid", "none")
#: the image defaults to "none" where the shaft is deeper than this many propeller diameters
DEEP_IMAGE_DIAMETERS = 6.0
#: tip immersion (h - R) / D: warning below the first, error below the second
VENTILATION_WARNING_IMMERSION = 0.5
VENTILATION_ERROR_IMMERSION = 0.25
DEFAULT_ATMOSPHERIC_PRESSURE_PA = 101325.0
#: keys of [powering] and [conditions.NAME.powering] with their allowed ranges and defaults
POWERING_KEYS = {
    "thrust_deduction": dict(ge=0.0, lt=0.6, default=None, allowed="0 <= t < 0.6"),
    "wake_fraction": dict(ge=0.0, lt=0.8, default=None, allowed="0 <= w < 0.8"),
    "eta_shaft": dict(gt=0.0, le=1.0, default=1.0, allowed="0 < eta <= 1"),
    "eta_gearbox": dict(gt=0.0, le=1.0, default=1.0, allowed="0 < eta <= 1"),
    "eta_other": dict(gt=0.0, le=1.0, default=1.0, allowed="0 < eta <= 1"),
}
WAKE_MODELS = ("cruciform", "uniform")
#: keys of [conditions.NAME] read here
CONDITION_KEYS = ("shaft_depth_m", "image", "atmospheric_pressure_Pa", "powering")


@dataclass(frozen=True)
class PoweringCondition:
    """One powering condition (SI units; speeds also in knots).

    resistance_source  "given" (the condition's RT(V) curve carries powering) or "estimate"
    resistance_note    "" or why the estimate is not valid there (crown near the surface)
    hull_condition     the resistance :class:`Condition` (for :func:`powering_resistance`)
    wake               the effective wake scaled to this condition's wake_fraction
    axis_depth_m       hull-axis depth (None: deeply submerged)
    """

    name: str
    speed_kn: float
    shaft_depth_m: float
    image: str
    atmospheric_pressure_Pa: float
    thrust_deduction: float
    wake_fraction: float
    eta_shaft: float
    eta_gearbox: float
    eta_other: float
    resistance_source: str
    resistance_note: str
    hull_condition: Condition
    wake: WakeField
    axis_depth_m: float | None = None

    @property
    def speed_m_s(self) -> float:
        return self.speed_kn * KNOT_M_S

    @property
    def eta_M(self) -> float:
        """Transmission efficiency eta_M = eta_shaft * eta_gearbox * eta_other (paper Table 7)."""
        return self.eta_shaft * self.eta_gearbox * self.eta_other

    @property
    def source_label(self) -> str:
        """The resistance source as ``resistance.csv`` writes it (e.g. "given (wave estimate
        not valid: ...)")."""
        if self.resistance_note:
            return f"{self.resistance_source} ({self.resistance_note})"
        return self.resistance_source


@dataclass(frozen=True)
class PoweringCase:
    """Everything the powering stage reads: the hull case, the propeller, the conditions (file
    order) and the case-wide wake (scaled to ``[powering]`` wake_fraction, or to the first
    condition's where ``[powering]`` has none)."""

    case: Case
    hull_case: HullCase
    propeller: Propeller
    conditions: tuple[PoweringCondition, ...]
    wake: WakeField

    def condition(self, name: str) -> PoweringCondition:
        for c in self.conditions:
            if c.name == name:
                return c
        raise CaseError(f"{self.case.file}: no powering condition '{name}' (has: "
                        f"{', '.join(c.name for c in self.conditions)})")


# ---- wake tables --------------------------------------------------------------------------------
def read_wake_table(path: str | Path, hub_radius_ratio) -> WakeField:
    """The wake table at ``path`` as it is (not scaled); validation in
    :func:`diffprop.hull.wake_field.wake_from_columns`."""
    path = Path(path)
    cols, _ = read_table(path, required=("r_R", "theta_deg", "vx_VS", "vt_VS", "vr_VS"))
    return wake_from_columns(cols, hub_radius_ratio, file=path.name)


def wake_from_table(path: str | Path, wake_fraction, hub_radius_ratio, *,
                    rescale: bool = True) -> WakeField:
    """The wake table as the effective wake of volumetric mean ``1 - wake_fraction``.

    ``rescale=True`` (what a case does): vx is multiplied by ``(1 - w) / mean`` (the table gives
    the shape, the case's wake_fraction the level); vt and vr are kept. ``rescale=False``: the
    table must already have that mean (to 1e-3), else a one-line error."""
    field = read_wake_table(path, hub_radius_ratio)
    if rescale:
        return scale_to_wake_fraction(field, float(wake_fraction))
    check_wake_fraction(field, wake_fraction, file=Path(path).name)
    return field


def write_wake_table(field: WakeField, path: str | Path) -> Path:
    """Write ``field`` as a wake table (r-major rows, 17 significant digits), atomically."""
    cols = table_columns(field)
    names = list(cols)
    rows = ([format(float(cols[c][i]), ".17g") for c in names]
            for i in range(cols["r_R"].size))
    return write_csv(Path(path), names, rows)


# ---- parsing ------------------------------------------------------------------------------------
def _powering_values(sec: Section | None) -> dict[str, float]:
    if sec is None:
        return {}
    out = {}
    for key, spec in POWERING_KEYS.items():
        if sec.has(key):
            bounds = {k: v for k, v in spec.items() if k in ("gt", "ge", "lt", "le")}
            out[key] = sec.number(key, **bounds)
    sec.finish()
    return out


def _wake_builder(case: Case, propeller: Propeller):
    """A function w -> WakeField for the case's [wake] section."""
    hub = float(propeller.hub_radius_ratio)
    if not case.has("wake"):
        return lambda w: uniform_wake(w, hub)
    sec = case.section("wake")
    given = [k for k in ("model", "table") if sec.has(k)]
    if len(given) != 1:
        raise CaseError(f"{case.file}: [wake] needs exactly one of model = "
                        f"{' | '.join(map(repr, WAKE_MODELS))} or table = \"wake.csv\" "
                        f"(has: {', '.join(given) or 'none'})")
    if given[0] == "model":
        model = sec.choice("model", WAKE_MODELS)
        sec.finish()
        build = cruciform_wake if model == "cruciform" else uniform_wake
        return lambda w: build(w, hub)
    path = sec.path("table")
    sec.finish()
    shape = read_wake_table(path, hub)
    return lambda w: scale_to_wake_fraction(shape, w)


def _check_immersion(where: str, depth: float, diameter: float) -> None:
    immersion = (depth - 0.5 * diameter) / diameter
    if immersion < VENTILATION_ERROR_IMMERSION:
        raise CaseError(f"{where} = {depth:g} m: tip immersion (h - R) / D = {immersion:.3g} "
                        f"(allowed: >= {VENTILATION_ERROR_IMMERSION:g}; the blades would "
                        "ventilate)")
    if immersion < VENTILATION_WARNING_IMMERSION:
        warnings.warn(f"{where} = {depth:g} m: tip immersion (h - R) / D = {immersion:.3g} < "
                      f"{VENTILATION_WARNING_IMMERSION:g}: ventilation is likely", stacklevel=3)


def load_powering_case(spec: str | Path | Case) -> PoweringCase:
    """Read the powering conditions and the wake of a case (name, path or :class:`Case`)."""
    case = spec if isinstance(spec, Case) else load_case(spec)
    hc = load_hull_case(case)
    if not case.has("propeller"):
        raise CaseError(f"{case.file}: missing section [propeller] (powering needs the "
                        "propeller)")
    propeller = load_propeller(case)
    diameter = float(propeller.diameter_m)
    base = _powering_values(case.section("powering") if case.has("powering") else None)
    build = _wake_builder(case, propeller)
    wakes: dict[float, WakeField] = {}

    def wake_for(w: float) -> WakeField:
        if w not in wakes:
            wakes[w] = build(w)
        return wakes[w]

    csecs = case.section("conditions").subsections()
    conditions = []
    for name, cond in hc.conditions.items():
        if cond.speed_m_s is None:
            continue                                   # a resistance table without a speed
        csec = csecs[name]
        values = dict(base)
        values.update(_powering_values(csec.sub("powering", required=False)))
        for key in ("thrust_deduction", "wake_fraction"):
            if key not in values:
                raise CaseError(f"{case.file}: [conditions.{name}] needs {key} in [powering] or "
                                f"[conditions.{name}.powering] (allowed: "
                                f"{POWERING_KEYS[key]['allowed']})")
        for key, spec_ in POWERING_KEYS.items():
            values.setdefault(key, spec_["default"])
        axis = None if cond.axis_depth_m is None else float(cond.axis_depth_m)
        depth = csec.number("shaft_depth_m", default=axis, gt=0.0, le=1e4)
        if depth is None:
            raise CaseError(f"{case.file}: [conditions.{name}] missing key 'shaft_depth_m' "
                            "(propeller shaft depth below the free surface, m, > 0; needed where "
                            "there is no axis_depth_m)")
        _check_immersion(f"{case.file}: conditions.{name}.shaft_depth_m", depth, diameter)
        default_image = "none" if depth > DEEP_IMAGE_DIAMETERS * diameter else "negative"
        image = csec.choice("image", IMAGE_CHOICES, default=default_image)
        patm = csec.number("atmospheric_pressure_Pa", default=DEFAULT_ATMOSPHERIC_PRESSURE_PA,
                           ge=0.0, le=1e7)
        w = values["wake_fraction"]
        conditions.append(PoweringCondition(
            name=name, speed_kn=float(cond.speed_m_s) / KNOT_M_S, shaft_depth_m=depth,
            image=image, atmospheric_pressure_Pa=patm,
            thrust_deduction=values["thrust_deduction"], wake_fraction=w,
            eta_shaft=values["eta_shaft"], eta_gearbox=values["eta_gearbox"],
            eta_other=values["eta_other"],
            resistance_source="given" if cond.given_resistance is not None else "estimate",
            resistance_note=hc.estimate_blocked.get(name, ""),
            hull_condition=cond, wake=wake_for(w), axis_depth_m=axis))
    if not conditions:
        raise CaseError(f"{case.file}: [conditions] has no powering condition (a "
                        "[conditions.NAME] with speed_kn and a resistance source)")
    w_case = base.get("wake_fraction", conditions[0].wake_fraction)
    return PoweringCase(case=case, hull_case=hc, propeller=propeller,
                        conditions=tuple(conditions), wake=wake_for(w_case))


def powering_resistance(pc: PoweringCase, cond: PoweringCondition, speeds_kn) -> ResistanceResult:
    """RT(V) of a powering condition from its resistance source (the given curve where the case
    has one, else the estimate), at ``speeds_kn``."""
    speeds = np.atleast_1d(np.asarray(speeds_kn, dtype=float))
    if not np.all(np.isfinite(speeds)) or np.any(speeds <= 0.0):
        raise CaseError(f"speeds {speeds.tolist()} kn out of range (allowed: > 0)")
    return resistance(pc.hull_case.hull, pc.hull_case.water, speeds * KNOT_M_S,
                      cond.hull_condition, source=cond.resistance_source)


__all__ = [
    "IMAGE_CHOICES", "DEEP_IMAGE_DIAMETERS", "POWERING_KEYS", "PoweringCondition",
    "PoweringCase", "load_powering_case", "powering_resistance", "read_wake_table",
    "wake_from_table", "write_wake_table",
]
