"""Given curves (a resistance RT(V) from model tests or the paper, or a wave coefficient CW(Fn)).

Between tabulated points a curve is interpolated by the monotone piecewise-cubic Hermite
interpolant (PCHIP) of Fritsch & Carlson (1980), SIAM J. Numer. Anal. 17, with the slope rule of
Fritsch & Butland (1984) used by SciPy's ``PchipInterpolator``: at interior points the weighted
harmonic mean of the neighbouring secant slopes (0 where they differ in sign), at the ends the
shape-preserving three-point formula. It passes exactly through the table values, preserves
monotonicity, and is written in JAX (differentiable in the query and in the table values).
No library was added for this: ~40 lines, and interpax's "monotonic" method would have added a
dependency for the same formula.

Outside the table a curve is **never** extrapolated: :func:`check_within` raises a one-line
:class:`CaseError` for concrete queries; traced queries outside the range evaluate to NaN.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from diffprop._pchip import pchip_evaluate, pchip_slopes
from diffprop._pytree import pytree_dataclass, static_field
from diffprop.errors import CaseError


@pytree_dataclass
class GivenCurve:
    """A tabulated curve y(x), x strictly increasing. ``x_label``/``y_label`` and ``source``
    (the file it came from) are only for messages."""

    x: jnp.ndarray
    y: jnp.ndarray
    x_label: str = static_field(default="x")
    y_label: str = static_field(default="y")
    source: str = static_field(default="<table>")
    x_scale: float = static_field(default=1.0)   # x in the table's units = x / x_scale


def given_curve(x, y, *, x_label="x", y_label="y", source="<table>", x_scale=1.0) -> GivenCurve:
    """Validate (finite, >= 2 points, strictly increasing x) and build a :class:`GivenCurve`."""
    xa, ya = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if xa.ndim != 1 or xa.shape != ya.shape or xa.size < 2:
        raise CaseError(f"{source}: a curve needs at least 2 rows of ({x_label}, {y_label})")
    for name, arr in ((x_label, xa), (y_label, ya)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise CaseError(f"{source}: column '{name}' row {bad[0] + 1} is not finite")
    steps = np.diff(xa)
    if np.any(steps <= 0.0):
        row = int(np.flatnonzero(steps <= 0.0)[0]) + 2
        raise CaseError(f"{source}: column '{x_label}' must increase strictly (row {row})")
    return GivenCurve(x=jnp.asarray(xa), y=jnp.asarray(ya), x_label=x_label, y_label=y_label,
                      source=source, x_scale=float(x_scale))


def evaluate(curve: GivenCurve, xq):
    """Interpolated y at ``xq`` (same units as ``curve.x``); NaN outside [x0, xn]."""
    x, y = curve.x, curve.y
    xq = jnp.asarray(xq, dtype=float)
    value = pchip_evaluate(x, y, pchip_slopes(x, y), xq)
    inside = (xq >= x[0]) & (xq <= x[-1])
    return jnp.where(inside, value, jnp.nan)


def check_within(curve: GivenCurve, xq) -> None:
    """One-line :class:`CaseError` if any concrete query lies outside the table."""
    q = np.atleast_1d(np.asarray(xq, dtype=float))
    lo, hi = float(curve.x[0]), float(curve.x[-1])
    tol = 1e-12 * max(1.0, abs(hi))
    for v in q:
        if not math.isfinite(v) or v < lo - tol or v > hi + tol:
            s = curve.x_scale
            raise CaseError(
                f"{curve.source}: {curve.x_label} = {v / s:g} is outside the given curve "
                f"({lo / s:g} to {hi / s:g}); a given curve is never extrapolated"
            )
