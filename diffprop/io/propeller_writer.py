"""Write a :class:`Propeller` back as a case file: blade-table CSV + ``[propeller]`` TOML.

The inverse of :mod:`diffprop.io.propeller`, exact to the bit: every float is written with
``repr`` (the shortest decimal string that parses back to the same double, Python >= 3.1), so
``read_blade_table(write_blade_table(p))`` and ``load_propeller(write_case(p))`` give back the
same numbers. Columns: ``r_R, c_D, P_D, skew_deg, rake_D, t_D, f_c`` (thickness as ``t_D``,
camber as ``f_c``, the columns the reader takes directly). The table's rake already contains
any linear rake, so the TOML says ``rake_deg = 0.0``.

Every file is written atomically (:mod:`diffprop.io.output`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from diffprop.geometry.propeller import Propeller
from diffprop.io.output import atomic_write_text

__all__ = ["BLADE_COLUMNS", "write_blade_table", "write_case", "format_float", "toml_text"]

BLADE_COLUMNS = ("r_R", "c_D", "P_D", "skew_deg", "rake_D", "t_D", "f_c")


def format_float(value) -> str:
    """Shortest round-trip decimal of a double (``repr``); finite values only."""
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"cannot write the non-finite value {v}")
    return repr(v)


def blade_table_text(propeller: Propeller, comment: str | None = None) -> str:
    table = propeller.table
    cols = [np.asarray(getattr(table, c), dtype=float) for c in BLADE_COLUMNS]
    n = len(cols[0])
    lines = []
    if comment:
        lines += [f"# {line}" for line in comment.splitlines()]
    lines.append(",".join(BLADE_COLUMNS))
    for k in range(n):
        lines.append(",".join(format_float(c[k]) for c in cols))
    return "\n".join(lines) + "\n"


def write_blade_table(propeller: Propeller, path: str | Path, *,
                      comment: str | None = None) -> Path:
    """Write the blade table as CSV (columns :data:`BLADE_COLUMNS`, ``repr`` floats)."""
    return atomic_write_text(Path(path), blade_table_text(propeller, comment))


# ---- a small TOML writer (tables of strings, numbers, booleans, lists) -----------------------

def _toml_key(key: str) -> str:
    if key and all(ch.isalnum() or ch in "_-" for ch in key):
        return key
    return _toml_string(key)


def _toml_string(s: str) -> str:
    out = s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\t", "\\t")
    return f'"{out}"'


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return format_float(v)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(e) for e in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} {v!r} as a TOML value")


def toml_text(data: Mapping[str, Mapping]) -> str:
    """TOML for ``{section: {key: value | {subkey: ...}}}`` (nested dicts -> [a.b] tables)."""
    lines: list[str] = []

    def table(name: str, body: Mapping) -> None:
        scalars = {k: v for k, v in body.items() if not isinstance(v, Mapping)}
        subs = {k: v for k, v in body.items() if isinstance(v, Mapping)}
        if scalars or not subs:
            if lines:
                lines.append("")
            lines.append(f"[{name}]")
            lines.extend(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in scalars.items())
        for k, v in subs.items():
            table(f"{name}.{_toml_key(k)}", v)

    for name, body in data.items():
        if not isinstance(body, Mapping):
            raise TypeError(f"top-level TOML entry {name!r} must be a table")
        table(_toml_key(name), body)
    return "\n".join(lines) + "\n"


def propeller_section(propeller: Propeller, table_name: str) -> dict:
    """The ``[propeller]`` keys that :func:`diffprop.io.propeller.load_propeller` reads back."""
    return {
        "name": propeller.name,
        "blades": int(propeller.blades),
        "diameter_m": float(np.asarray(propeller.diameter_m)),
        "hub_radius_ratio": float(np.asarray(propeller.hub_radius_ratio)),
        "rotation": "right" if propeller.rotation == 1 else "left",
        "thickness_form": propeller.thickness_form,
        "meanline": propeller.meanline,
        "blade_table": str(table_name),
        "rake_deg": 0.0,
        "blade_roughness_m": float(np.asarray(propeller.blade_roughness_m)),
    }


def write_case(propeller: Propeller, path: str | Path, table_name: str | None = None, *,
               other_sections: Mapping[str, Mapping] | None = None,
               comment: str | None = None) -> Path:
    """Write ``path`` (TOML with a ``[propeller]`` section) and its blade table.

    The table goes to ``path.parent / table_name`` (default ``<stem>.csv``); ``blade_table``
    in the TOML is that name, relative to the case file. ``other_sections`` (e.g. the
    original case's ``[conditions]``, ``[bem]``, ``[mesh]`` as plain dicts) are written after
    ``[propeller]``. Returns the TOML path.
    """
    path = Path(path)
    table_name = table_name or f"{path.stem}.csv"
    if Path(table_name).is_absolute() or Path(table_name).name != table_name:
        raise ValueError(f"table_name {table_name!r} must be a plain file name")
    data = {"propeller": propeller_section(propeller, table_name)}
    for name, body in (other_sections or {}).items():
        if name == "propeller":
            raise ValueError("other_sections must not contain [propeller]")
        data[name] = body
    write_blade_table(propeller, path.parent / table_name, comment=comment)
    head = "".join(f"# {line}\n" for line in comment.splitlines()) + "\n" if comment else ""
    return atomic_write_text(path, head + toml_text(data))
