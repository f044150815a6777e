"""CSV tables with '#' comment lines (the format of ``shared/reference/data``)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from diffprop.errors import CaseError


def read_table(path: str | Path, required: tuple[str, ...] = (),
               optional: tuple[str, ...] = ()) -> tuple[dict[str, np.ndarray], list[str]]:
    """Read a numeric CSV whose header is the first non-'#' line.

    Returns ``(columns, ignored)``: a dict of float arrays for the required and optional
    columns present, and the names of the other columns (ignored). Empty cells are NaN
    only in optional columns; a NaN, an empty cell in a required column, or a non-number
    raises a one-line :class:`CaseError` naming the file, the column and the row (1-based
    data row).
    """
    path = Path(path)
    if not path.is_file():
        raise CaseError(f"{path.name}: table not found ({path})")
    with open(path, newline="") as fh:
        lines = [ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
    rows = list(csv.reader(lines))
    if not rows:
        raise CaseError(f"{path.name}: empty table")
    header = [h.strip() for h in rows[0]]
    for col in required:
        if col not in header:
            raise CaseError(f"{path.name}: missing column '{col}' (has: {', '.join(header)})")
    wanted = [c for c in (*required, *optional) if c in header]
    ignored = [c for c in header if c not in wanted]
    out: dict[str, list[float]] = {c: [] for c in wanted}
    for r, row in enumerate(rows[1:], start=1):
        for c in wanted:
            i = header.index(c)
            cell = row[i].strip() if i < len(row) else ""
            if cell == "":
                if c in required:
                    raise CaseError(f"{path.name}: column '{c}' row {r} is empty")
                out[c].append(math.nan)
                continue
            try:
                v = float(cell)
            except ValueError:
                raise CaseError(f"{path.name}: column '{c}' row {r} = {cell!r} is not a number") \
                    from None
            if not math.isfinite(v):
                raise CaseError(f"{path.name}: column '{c}' row {r} = {cell} must be finite")
            out[c].append(v)
    if len(rows) < 2:
        raise CaseError(f"{path.name}: table has no data rows")
    return {c: np.asarray(v, dtype=float) for c, v in out.items()}, ignored
