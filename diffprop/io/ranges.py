"""Parsing of value lists on the command line: ``start:stop:step`` (stop included) or ``a,b,c``."""

from __future__ import annotations

import math

from diffprop.errors import DiffpropError


def parse_values(text: str, option: str = "value") -> list[float]:
    """``"1:10:0.5"`` -> 1, 1.5, ..., 10 (the stop is included); ``"4,6,8"`` -> [4, 6, 8]."""
    text = text.strip()
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            start, stop, step = parts
            if step <= 0 or stop < start:
                raise DiffpropError(
                    f"{option} {text}: need start <= stop and step > 0 (start:stop:step)"
                )
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            values = [round(start + i * step, 12) for i in range(n)]
            if abs(values[-1] - stop) > 1e-9 * max(1.0, abs(stop)):
                values.append(stop)
        else:
            values = [float(p) for p in text.split(",") if p.strip()]
    except ValueError:
        raise DiffpropError(
            f"{option} {text!r}: expected start:stop:step or a comma-separated list"
        ) from None
    if not values or any(not math.isfinite(v) for v in values):
        raise DiffpropError(f"{option} {text!r}: no finite values")
    return values
