"""The ``[propeller]`` section of a case file and its radial blade table (CSV).

Keys (``[propeller]``; unknown keys are errors)::

    name             = "DTMB 4119"       # optional, default: the case file's stem
    blades           = 3                 # integer >= 2
    diameter_m       = 0.3048            # > 0
    hub_radius_ratio = 0.2               # 0 < . < 1
    rotation         = "right"           # "right" (clockwise seen from aft) | "left"
    thickness_form   = "naca66mod"       # "naca66mod" | "naca4" | "elliptic"
    meanline         = "a=0.8"           # "a=0.8" | "a=0.8mod" | "naca4" | "parabolic" | "none"
    blade_table      = "dtmb4119.csv"    # relative to the case file
    rake_deg         = 0.0               # optional linear rake angle, -45 .. 45 deg
    measured_openwater = "x.csv"         # optional: measured open-water data (used later)
    blade_roughness_m = 0.0              # optional: blade roughness k_p, m, 0 .. 1e-3; 0 (default)
                                         # = smooth; > 0 selects the ITTC-1978 rough-blade
                                         # friction line (30e-6 is the ITTC full-scale value)

CSV columns: ``r_R, c_D, P_D, skew_deg`` required; ``rake_D`` (default 0); thickness as ``t_D``
or ``t_c`` (one required; if both, they must agree to ``|t_D - t_c c_D| <= 1e-5 + 1e-3 |t_D|``,
i.e. to the rounding of a printed table); camber as ``f_c`` or ``f_D`` (default 0; same
agreement rule if both). Other columns are ignored and listed once (``warnings.warn``).

The linear rake angle adds to the table's generator-line rake:
``rake_D += (r_R - hub_radius_ratio) * tan(rake_deg) / 2`` (positive aft).

Every problem is a one-line :class:`CaseError` naming the file, the column and the 1-based data
row (or the key) and the allowed range.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from diffprop.errors import CaseError
from diffprop.geometry.propeller import BladeTable, Propeller
from diffprop.io.case import Case, load_case
from diffprop.io.tables import read_table

__all__ = ["PROPELLER_KEYS", "load_propeller", "read_blade_table", "validate_blade_columns"]

THICKNESS_FORMS = ("naca66mod", "naca4", "elliptic")
MEANLINES = ("a=0.8", "a=0.8mod", "naca4", "parabolic", "none")
PROPELLER_KEYS = ("name", "blades", "diameter_m", "hub_radius_ratio", "rotation",
                  "thickness_form", "meanline", "blade_table", "rake_deg", "measured_openwater",
                  "blade_roughness_m")

REQUIRED_COLUMNS = ("r_R", "c_D", "P_D", "skew_deg")
OPTIONAL_COLUMNS = ("rake_D", "t_D", "t_c", "f_c", "f_D")
MIN_STATIONS = 3
#: upper end of ``blade_roughness_m`` (1 mm: a heavily fouled blade; the ITTC standard is 30e-6)
MAX_BLADE_ROUGHNESS_M = 1e-3
_AGREE_ABS = 1e-5
_AGREE_REL = 1e-3


def _row_error(file: str, column: str, row: int, value: float, message: str) -> CaseError:
    return CaseError(f"{file}: column '{column}' row {row} = {value:g} {message}")


def _agree(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b) <= _AGREE_ABS + _AGREE_REL * np.abs(a)


def validate_blade_columns(cols: dict[str, np.ndarray], file: str, hub_radius_ratio: float
                           ) -> dict[str, np.ndarray]:
    """Check the raw CSV columns and return ``r_R, c_D, P_D, skew_deg, rake_D, t_D, f_c``.

    Rules (each violation -> one-line CaseError with file, column, 1-based row, allowed range):
    at least 3 stations; no empty cells; r_R strictly increasing, first >= hub_radius_ratio,
    last <= 1; c_D >= 0 and > 0 except at r_R = 1; P_D > 0; thickness >= 0 and 0 where the
    chord is 0; t_D/t_c (and f_c/f_D) agree when both are given.
    """
    r = cols["r_R"]
    n = len(r)
    if n < MIN_STATIONS:
        raise CaseError(f"{file}: blade table has {n} rows; needs at least {MIN_STATIONS}")
    for name, values in cols.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise CaseError(f"{file}: column '{name}' row {bad[0] + 1} is empty or not a number")

    for i in range(1, n):
        if not r[i] > r[i - 1]:
            raise _row_error(file, "r_R", i + 1, r[i],
                             f"must be greater than row {i} ({r[i - 1]:g}): r_R must increase")
    if r[0] < hub_radius_ratio:
        raise _row_error(file, "r_R", 1, r[0],
                         f"is inside the hub (allowed: hub_radius_ratio {hub_radius_ratio:g} .. 1)")
    if r[-1] > 1.0:
        raise _row_error(file, "r_R", n, r[-1],
                         f"is beyond the tip (allowed: hub_radius_ratio {hub_radius_ratio:g} .. 1)")

    c = cols["c_D"]
    for i in range(n):
        if c[i] < 0.0:
            raise _row_error(file, "c_D", i + 1, c[i],
                             "is negative (allowed: > 0; 0 only at r_R = 1)")
        if c[i] == 0.0 and r[i] != 1.0:
            raise _row_error(file, "c_D", i + 1, c[i], "must be > 0 (0 is allowed only at r_R = 1)")
    p = cols["P_D"]
    for i in np.flatnonzero(~(p > 0.0)):
        raise _row_error(file, "P_D", i + 1, p[i], "must be > 0")

    if "t_D" not in cols and "t_c" not in cols:
        raise CaseError(f"{file}: missing thickness column: give 't_D' or 't_c' (or both)")
    for name in ("t_D", "t_c"):
        if name in cols:
            for i in np.flatnonzero(cols[name] < 0.0):
                raise _row_error(file, name, i + 1, cols[name][i], "is negative (allowed: >= 0)")
    if "t_D" in cols:
        t_D = cols["t_D"]
        if "t_c" in cols:
            implied = cols["t_c"] * c
            for i in np.flatnonzero(~_agree(t_D, implied)):
                raise _row_error(
                    file, "t_D", i + 1, t_D[i],
                    f"disagrees with t_c * c_D = {implied[i]:.6g} (allowed difference "
                    f"{_AGREE_ABS:g} + {_AGREE_REL:g} |t_D|)")
    else:
        t_D = cols["t_c"] * c
    for i in np.flatnonzero((c == 0.0) & (t_D != 0.0)):
        raise _row_error(file, "t_D", i + 1, t_D[i], "must be 0 where c_D = 0 (the tip)")

    positive_c = c > 0.0
    safe_c = np.where(positive_c, c, 1.0)
    if "f_c" in cols:
        f_c = cols["f_c"]
        if "f_D" in cols:
            implied = np.where(positive_c, cols["f_D"] / safe_c, f_c)
            for i in np.flatnonzero(~_agree(f_c, implied)):
                raise _row_error(
                    file, "f_c", i + 1, f_c[i],
                    f"disagrees with f_D / c_D = {implied[i]:.6g} (allowed difference "
                    f"{_AGREE_ABS:g} + {_AGREE_REL:g} |f_c|)")
    elif "f_D" in cols:
        f_D = cols["f_D"]
        for i in np.flatnonzero((c == 0.0) & (f_D != 0.0)):
            raise _row_error(file, "f_D", i + 1, f_D[i], "must be 0 where c_D = 0 (the tip)")
        f_c = np.where(positive_c, f_D / safe_c, 0.0)
        if not positive_c[-1]:          # camber ratio at a zero-chord tip: previous station's
            f_c[-1] = f_c[-2]
    else:
        f_c = np.zeros(n)
    rake = cols.get("rake_D", np.zeros(n))
    return {"r_R": r, "c_D": c, "P_D": p, "skew_deg": cols["skew_deg"], "rake_D": rake,
            "t_D": t_D, "f_c": f_c}


def read_blade_table(path: str | Path, hub_radius_ratio: float, *, rake_deg: float = 0.0
                     ) -> tuple[BladeTable, list[str]]:
    """Read and validate a blade-table CSV; returns ``(BladeTable, ignored column names)``."""
    path = Path(path)
    cols, ignored = read_table(path, required=REQUIRED_COLUMNS, optional=OPTIONAL_COLUMNS)
    v = validate_blade_columns(cols, path.name, hub_radius_ratio)
    rake = v["rake_D"] + (v["r_R"] - hub_radius_ratio) * math.tan(math.radians(rake_deg)) / 2.0
    table = BladeTable(
        r_R=jnp.asarray(v["r_R"]), c_D=jnp.asarray(v["c_D"]), P_D=jnp.asarray(v["P_D"]),
        skew_deg=jnp.asarray(v["skew_deg"]), rake_D=jnp.asarray(rake),
        t_D=jnp.asarray(v["t_D"]), f_c=jnp.asarray(v["f_c"]),
    )
    return table, ignored


def load_propeller(case: Case | str | Path) -> Propeller:
    """The :class:`Propeller` of a case's ``[propeller]`` section (keys in the module docstring).

    ``case`` is a :class:`Case` or anything :func:`load_case` accepts (built-in name or path).
    Ignored CSV columns are reported once with ``warnings.warn``.
    """
    if not isinstance(case, Case):
        case = load_case(case)
    sec = case.section("propeller")
    name = sec.string("name", default=case.name)
    blades = sec.integer("blades", ge=2, le=20)
    diameter = sec.number("diameter_m", gt=0.0, le=50.0)
    hub = sec.number("hub_radius_ratio", gt=0.0, lt=1.0)
    rotation = sec.choice("rotation", ("right", "left"))
    thickness_form = sec.choice("thickness_form", THICKNESS_FORMS)
    meanline = sec.choice("meanline", MEANLINES)
    rake_deg = sec.number("rake_deg", default=0.0, ge=-45.0, le=45.0)
    roughness = sec.number("blade_roughness_m", default=0.0, ge=0.0, le=MAX_BLADE_ROUGHNESS_M)
    table_path = sec.path("blade_table")
    sec.path("measured_openwater", default=None)
    sec.finish()
    table, ignored = read_blade_table(table_path, hub, rake_deg=rake_deg)
    if ignored:
        warnings.warn(f"{table_path.name}: ignored columns: {', '.join(ignored)}", stacklevel=2)
    return Propeller(
        table=table,
        diameter_m=jnp.asarray(diameter),
        hub_radius_ratio=jnp.asarray(hub),
        blade_roughness_m=jnp.asarray(roughness),
        blades=blades,
        rotation=1 if rotation == "right" else -1,
        thickness_form=thickness_form,
        meanline=meanline,
        name=name,
    )


def measured_openwater_path(case: Case | str | Path) -> Path | None:
    """Path of the case's ``measured_openwater`` CSV (checked to exist), or None."""
    if not isinstance(case, Case):
        case = load_case(case)
    return case.section("propeller").path("measured_openwater", default=None)
