"""Radial interpolation of the blade table: pchip for chord and thickness, a linear-in-the-data
cubic spline for pitch, camber, skew and rake.

**pchip** (chord, thickness; pitch and camber until 2026-12-17). The C1 monotone piecewise
cubic Hermite of Fritsch & Carlson (1980) with the slope rule of Fritsch & Butland (1984) --
the "pchip" of Moler (2004), *Numerical Computing with MATLAB*, ch. 3, and of
``scipy.interpolate.PchipInterpolator`` (the tests compare with it):

* interior slope at station k: weighted harmonic mean of the neighbouring secants
  ``d_k = (w1 + w2) / (w1 / delta_{k-1} + w2 / delta_k)`` with ``w1 = 2 h_k + h_{k-1}``,
  ``w2 = h_k + 2 h_{k-1}``, and ``d_k = 0`` where the secants vanish or change sign;
* end slopes: the non-centred three-point formula, set to 0 if its sign differs from the first
  secant's, and limited to 3 times the first secant where the data turn (Moler's ``pchipend``).

Data that are monotone on an interval give a monotone cubic there; local extrema lie only at
stations, so positive data (chord, thickness) give a positive interpolant.

Gradients with respect to the tabulated values are finite everywhere: the harmonic mean is
written as ``(w1 + w2) delta_{k-1} delta_k / (w1 delta_k + w2 delta_{k-1})`` and evaluated with
the double-``where`` trick (the denominator is replaced by 1 wherever the branch is not taken),
so zero or sign-changing secants yield slope 0 with gradient 0, never NaN. pchip is, however,
not *linear* in the data: at a flat column (all secants 0) it is only positively homogeneous,
and AD returns the frozen-slope branch (5e-2 off a central difference, docs/sections.md).

**Not-a-knot cubic spline** (pitch, camber, skew, rake: :func:`spline_slopes`,
:func:`spline_interpolate`).
The C2 interpolating cubic spline with the not-a-knot end conditions (de Boor, *A Practical
Guide to Splines*, ch. IV; ``scipy.interpolate.CubicSpline(bc_type="not-a-knot")``, the tests
compare with it). Its station slopes ``s`` solve the (n x n) tridiagonal system

* interior rows: ``h_k s_{k-1} + 2 (h_{k-1} + h_k) s_k + h_{k-1} s_{k+1}
  = 3 (h_k delta_{k-1} + h_{k-1} delta_k)`` (continuity of the second derivative);
* first row (third derivative continuous at x_1): ``h_1 s_0 + (h_0 + h_1) s_1
  = ((h_0 + 2 (h_0 + h_1)) h_1 delta_0 + h_0^2 delta_1) / (h_0 + h_1)``, last row mirrored;
* n = 3: the parabola through the three points; n = 2: the line;

and the curve is the cubic Hermite with values y and slopes s. The matrix depends on the radii
only, so the interpolant is linear in the tabulated values: derivatives with respect to them
are exact and smooth everywhere, also at DTMB 4119's identically zero skew and rake, at a
constant pitch and at zero camber (flat columns, where pchip's slopes freeze). It is not
shape-preserving (it may overshoot between stations: on DTMB 4119's camber by 5e-4 in f/c near
r/R = 0.34), which is harmless for these distributions; pitch keeps a positive exponential
continuation outside the table. They are typically smooth near-polynomial curves, which
not-a-knot reproduces exactly up to cubics.

Why not ``interpax``: its monotonic mode is the same Fritsch-Carlson construction, but we need
the end-slope limiter identical to scipy's (for the reference test), the double-``where``
guarantee at zero/opposite secants on the gradient path, C1 linear/exponential extrapolation
outside the table (hub gap), and the ``c / sqrt(1 - r/R)`` tip transform. Its
``CubicSpline`` (scipy-like, not-a-knot) extrapolates with the end cubic or NaN, not with the
C1 linear continuation below; the spline here is one ``jnp.linalg.solve`` on the Hermite
evaluator we already have.

Blade-table rules (:func:`interpolate_table`):

* **Zero tip chord** (``zero_tip_chord=True``, see :func:`has_zero_tip_chord`): chord and
  thickness are interpolated as ``g = y / sqrt(1 - r/R)`` over the whole span (Carlton ch. 3:
  an elliptic-like tip, chord ~ sqrt(1 - r/R)). The tip value of ``g`` (0/0 in the table) is the
  log-linear extrapolation of the two previous stations,
  ``g_n = g_{n-1} (g_{n-1} / g_{n-2})^((1 - r_{n-1}) / (r_{n-1} - r_{n-2}))`` (positive), and
  ``y = g sqrt(1 - r/R)`` is exactly 0 at r/R = 1. The thickness/chord ratio at the tip is then
  the finite ``g_t / g_c`` (:func:`thickness_chord_ratio`).
* **Outside the tabulated range** (e.g. HSP-5, whose table starts at r/R = 0.2 above its hub at
  0.15, ERRATA 5): each distribution is continued C1 from the end station with the
  interpolant's end slope ``d``: positive quantities (chord, thickness, pitch) as
  ``y_0 exp(d (r - r_0) / y_0)`` (linear in log y, so they stay positive), signed ones (skew,
  rake, camber) linearly ``y_0 + d (r - r_0)``, with ``d`` the pchip end slope for chord and
  thickness and the spline's end slope for pitch, camber, skew and rake. For HSP-5 this gives
  at the hub r/R = 0.15: c/D = 0.2891, t/D = 0.0450, P/D = 0.5112, skew = -1.711 deg (pchip
  gave -1.451), f/c = 0.0066 (see docs/sections.md).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from diffprop._pchip import (  # noqa: F401  (re-exported: radial.pchip_*)
    _safe_div,
    _safe_sqrt,
    pchip_evaluate,
    pchip_interpolate,
    pchip_slopes,
    secants,
)
from diffprop.geometry.propeller import BladeTable

__all__ = [
    "pchip_slopes",
    "pchip_evaluate",
    "pchip_interpolate",
    "spline_slopes",
    "spline_interpolate",
    "interpolate_table",
    "interpolate_fields",
    "thickness_chord_ratio",
    "has_zero_tip_chord",
]


# ---- linear-in-data cubic spline (signed distributions) -----------------------------------

def spline_slopes(x, y):
    """Station slopes of the not-a-knot C2 cubic spline through (x, y) (module docstring).

    ``x`` strictly increasing, shape (n,), n >= 2; ``y`` shape (n,) or (..., n) (batched over
    leading axes). Linear in ``y``: ``s = A(x)^{-1} b(x) y``, solved densely (n ~ 10-20).
    n = 3 gives the interpolating parabola, n = 2 the line (as scipy's ``CubicSpline``).
    """
    x, y, h, delta = secants(x, y)
    n = x.shape[-1]
    if n == 2:
        return jnp.concatenate([delta, delta], axis=-1)
    if n == 3:
        curv = (delta[..., 1] - delta[..., 0]) / (h[0] + h[1])        # p'' / 2
        d0 = delta[..., 0]
        return jnp.stack([d0 - curv * h[0], d0 + curv * h[0], d0 + curv * (h[0] + 2.0 * h[1])],
                         axis=-1)
    h_prev, h_next = h[:-1], h[1:]
    inner = jnp.arange(1, n - 1)
    a = jnp.zeros((n, n))
    a = a.at[inner, inner - 1].set(h_next)
    a = a.at[inner, inner].set(2.0 * (h_prev + h_next))
    a = a.at[inner, inner + 1].set(h_prev)
    span0, span1 = h[0] + h[1], h[-1] + h[-2]
    a = a.at[0, 0].set(h[1]).at[0, 1].set(span0)
    a = a.at[-1, -1].set(h[-2]).at[-1, -2].set(span1)
    rhs_inner = 3.0 * (h_next * delta[..., :-1] + h_prev * delta[..., 1:])
    rhs_first = ((h[0] + 2.0 * span0) * h[1] * delta[..., 0] + h[0] ** 2 * delta[..., 1]) / span0
    rhs_last = (h[-1] ** 2 * delta[..., -2]
                + (2.0 * span1 + h[-1]) * h[-2] * delta[..., -1]) / span1
    rhs = jnp.concatenate([rhs_first[..., None], rhs_inner, rhs_last[..., None]], axis=-1)
    slopes = jnp.linalg.solve(a, jnp.moveaxis(rhs, -1, 0).reshape(n, -1))
    return jnp.moveaxis(slopes.reshape((n,) + rhs.shape[:-1]), 0, -1)


@functools.partial(jax.jit, static_argnames=("derivative",))
def spline_interpolate(x, y, xq, *, derivative: bool = False):
    """Not-a-knot cubic spline through (x, y) at ``xq``; outside ``[x_0, x_{n-1}]`` the C1
    linear continuation ``y_e + s_e (xq - x_e)`` with the spline's end slope ``s_e``.
    With ``derivative=True`` returns ``(value, d value / d xq)``. Linear in ``y``."""
    y = jnp.asarray(y, dtype=float)
    return pchip_evaluate(x, y, spline_slopes(x, y), xq, derivative=derivative)


# ---- blade-table rules ----------------------------------------------------------------------

def _positive_extrapolated(x, y, xq, slopes=pchip_slopes):
    """The cubic Hermite with station ``slopes`` (pchip's by default) inside; outside
    ``y_e exp(d_e (xq - x_e) / y_e)`` (positive, C1) where y_e > 0."""
    d = slopes(x, y)
    inside = pchip_evaluate(x, y, d, xq)

    def tail(ye, de, xe):
        ok = ye > 0.0
        rate = _safe_div(de, ye, ok)
        expo = ye * jnp.exp(jnp.where(ok, rate * (xq - xe), 0.0))
        return jnp.where(ok, expo, ye + de * (xq - xe))

    return jnp.where(xq < x[0], tail(y[0], d[0], x[0]),
                     jnp.where(xq > x[-1], tail(y[-1], d[-1], x[-1]), inside))


def _tip_scaled_values(r, y):
    """``g = y / sqrt(1 - r)`` at the stations, tip value log-linearly extrapolated (> 0)."""
    interior = _safe_div(y[:-1], _safe_sqrt(1.0 - r[:-1]), r[:-1] < 1.0)
    g1, g2 = interior[-2], interior[-1]
    r1, r2 = r[-3], r[-2]
    ok = (g1 > 0.0) & (g2 > 0.0)
    log_ratio = jnp.log(jnp.where(ok, g2, 1.0)) - jnp.log(jnp.where(ok, g1, 1.0))
    g_tip = jnp.where(ok, g2 * jnp.exp(log_ratio * (1.0 - r2) / (r2 - r1)), g2)
    return jnp.concatenate([interior, g_tip[None]])


def _tip_scaled(r, y, rq):
    """Interpolate ``y / sqrt(1 - r)``; returns (g(rq), sqrt(1 - rq))."""
    g = _tip_scaled_values(r, y)
    return _positive_extrapolated(r, g, rq), _safe_sqrt(1.0 - rq)


# linear in the data (exact AD at flat columns: constant pitch, zero camber, skew or rake)
_POSITIVE_SPLINE = ("P_D",)
_SIGNED_SPLINE = ("skew_deg", "rake_D", "f_c")
FIELDS = ("c_D", "P_D", "skew_deg", "rake_D", "t_D", "f_c")


@functools.partial(jax.jit, static_argnames=("fields", "zero_tip_chord"))
def interpolate_fields(table: BladeTable, r_R, fields: tuple[str, ...], *,
                       zero_tip_chord: bool) -> dict:
    """Only the named distributions (``FIELDS``) at ``r_R``, by the rules of
    :func:`interpolate_table` (cheaper to trace and differentiate when few are needed)."""
    r = jnp.asarray(table.r_R, dtype=float)
    rq = jnp.asarray(r_R, dtype=float)
    out = {}
    for name in fields:
        y = getattr(table, name)
        if name in ("c_D", "t_D"):
            if zero_tip_chord:
                g, root = _tip_scaled(r, y, rq)
                out[name] = g * root
            else:
                out[name] = _positive_extrapolated(r, y, rq)
        elif name in _POSITIVE_SPLINE:
            out[name] = _positive_extrapolated(r, y, rq, slopes=spline_slopes)
        elif name in _SIGNED_SPLINE:
            out[name] = spline_interpolate(r, y, rq)
        else:
            raise ValueError(f"unknown blade-table field {name!r} (known: {', '.join(FIELDS)})")
    return out


@functools.partial(jax.jit, static_argnames=("zero_tip_chord",))
def interpolate_table(table: BladeTable, r_R, *, hub_radius_ratio, zero_tip_chord: bool
                      ) -> BladeTable:
    """The blade table evaluated at query radii ``r_R`` (array), as a new :class:`BladeTable`.

    Pure JAX (jitted; ``zero_tip_chord`` static), differentiable w.r.t. every table value and
    the query radii. Rules (module docstring): pchip for chord and thickness, the not-a-knot
    cubic spline (linear in the data) for pitch, camber, skew and rake; chord and
    thickness as ``y / sqrt(1 - r/R)`` when ``zero_tip_chord`` (static bool; use
    :func:`has_zero_tip_chord` on a concrete table); C1 continuation outside the table -- used
    only between the hub (``hub_radius_ratio``) and the first station, or between the last
    station and 1 -- exponential for chord, thickness and pitch (stays positive), linear for
    skew, rake and camber.

    The returned ``t_D`` is 0 at a zero-chord tip; the section thickness ratio there is finite
    and comes from :func:`thickness_chord_ratio`.
    """
    del hub_radius_ratio  # the gap rule is the same continuation for any hub (see docstring)
    values = interpolate_fields(table, r_R, FIELDS, zero_tip_chord=zero_tip_chord)
    return BladeTable(r_R=jnp.asarray(r_R, dtype=float), **values)


@functools.partial(jax.jit, static_argnames=("zero_tip_chord",))
def thickness_chord_ratio(table: BladeTable, r_R, *, hub_radius_ratio, zero_tip_chord: bool):
    """Section max-thickness / chord at ``r_R``, finite also at a zero-chord tip.

    With ``zero_tip_chord`` it is ``g_t / g_c`` of the ``y / sqrt(1 - r/R)`` interpolants (the
    sqrt factors cancel); otherwise ``t_D / c_D`` of :func:`interpolate_table` (0 where the
    chord is 0).
    """
    del hub_radius_ratio
    r = jnp.asarray(table.r_R, dtype=float)
    rq = jnp.asarray(r_R, dtype=float)
    if zero_tip_chord:
        g_c, _ = _tip_scaled(r, table.c_D, rq)
        g_t, _ = _tip_scaled(r, table.t_D, rq)
        return _safe_div(g_t, g_c, g_c > 0.0)
    c_D = _positive_extrapolated(r, table.c_D, rq)
    t_D = _positive_extrapolated(r, table.t_D, rq)
    return _safe_div(t_D, c_D, c_D > 0.0)


def has_zero_tip_chord(table: BladeTable) -> bool:
    """True when the (concrete) table ends at r/R = 1 with chord exactly 0."""
    try:
        r_last = float(np.asarray(table.r_R)[-1])
        c_last = float(np.asarray(table.c_D)[-1])
    except (TypeError, jax.errors.TracerArrayConversionError) as exc:
        raise TypeError(
            "has_zero_tip_chord needs a concrete table; decide zero_tip_chord outside jit/grad"
        ) from exc
    return r_last == 1.0 and c_last == 0.0
