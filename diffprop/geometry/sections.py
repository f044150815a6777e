"""Blade-section library: thickness forms, mean lines and section coordinates (pure JAX).

Conventions (Abbott & von Doenhoff 1959, ch. 6; Carlton, *Marine Propellers and Propulsion*,
ch. 3):

* Chord units: x from the leading edge (0) to the trailing edge (1) along the **nose-tail
  line**; pitch refers to this line. y is normal to it, **positive toward the back** (suction
  side, which faces upstream on the propeller).
* Camber (mean line ``y_c = f_c * y_shape(x)``) is measured normal to the nose-tail line.
* Thickness is laid off **normal to the mean line**:
  ``back = (x - t/2 sin th, y_c + t/2 cos th)``, ``face = (x + t/2 sin th, y_c - t/2 cos th)``,
  ``tan th = dy_c/dx``, ``t = t_c * t_shape(x)`` (A&vD eq. 6.1).

Thickness forms ``t / t_max`` (:func:`thickness_shape`):

* ``"naca66mod"``: NACA 66 (DTMB modified), the 18 ordinates of Brockett (1966) as stored in
  ``shared/reference/data/naca66mod_thickness.csv`` (max at x = 0.45, t/t_max = 0.0666 at the
  trailing edge). **Leading edge:** the ordinates are interpolated by pchip in the coordinate
  ``s = sqrt(x)``: a round nose has t ~ sqrt(x), which is linear in s, so the interpolant keeps
  the square-root behaviour (and a finite nose radius) instead of the wiggles a cubic in x
  shows there. **Trailing edge** (``trailing_edge=``): ``"keep"`` leaves the finite edge
  (t/t_max = 0.0666 at x = 1); ``"close"`` (default, used by the 3-D mesh and the solver's
  Kutta edge) subtracts ``0.0666 * w(x)``, ``w = ((x - 0.9) / 0.1)^2`` for x > 0.9 (0 before):
  the ordinates for x <= 0.9 are unchanged, the blend is C1 at x = 0.9, the edge closes to zero
  thickness at x = 1 with a finite wedge angle, and face and back meet in one point.
* ``"naca4"``: NACA 4-digit symmetric thickness, A&vD eq. 6.2 with the **closed trailing-edge
  coefficient -0.1036** (instead of the original -0.1015):
  ``y_t/t = 5 (0.2969 sqrt x - 0.1260 x - 0.3516 x^2 + 0.2843 x^3 - 0.1036 x^4)``, normalised by
  its maximum (1.000118 at x = 0.29953 with the closed-TE coefficient), so max t_shape = 1.
* ``"elliptic"``: ``t/t_max = 2 sqrt(x (1 - x))``.

Mean lines ``y / y_max`` and slope (:func:`meanline_shape`):

* ``"a=0.8"``: the closed-form NACA a-series mean line (A&vD ch. 4.3, eq. 4.26-4.27) with a = 0.8,
  normalised by its maximum 0.067943 (at x = 0.5153) for CLi = 1. Reproduces the PDAS table to
  4.5e-7 c and A&vD's 3-decimal table to 5e-6 c. The LE slope (log-singular) is evaluated at
  ``max(x, 1e-9)``.
* ``"a=0.8mod"``: NACA a=0.8 (modified), from the A&vD/PDAS table: for x <= 0.85 it is the
  closed-form a=0.8 line scaled by k = 0.979480 (least squares on the table's y, residual
  < 1e-6 c, slopes within 1e-4); for x >= 0.9 it is the table's straight segment,
  ``y = 0.24521 (1 - x)`` (CLi = 1); in between a cubic Hermite matching value and slope at both
  ends (C1 overall). Normalised by its true maximum 0.066549 at x = 0.5153 (CLi = 1; A&vD
  quote 0.06651, the value at the station x = 0.50).
* ``"naca4"``: NACA 4-digit mean line with max-camber position p (default 0.4), A&vD eq. 6.4.
* ``"parabolic"``: ``4 x (1 - x)`` (circular-arc camber in the thin-aerofoil limit).
* ``"none"``: zero.

Everything is differentiable with respect to the amplitudes ``t_c`` and ``f_c`` (the chordwise
grid ``x_c`` is treated as fixed), finite with finite gradients at f_c = 0 and at x = 0, 1.
"""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

from diffprop.geometry.radial import pchip_interpolate

__all__ = [
    "THICKNESS_FORMS",
    "MEANLINES",
    "TRAILING_EDGE_RULES",
    "TE_CLOSE_START",
    "thickness_shape",
    "meanline_shape",
    "section_coordinates",
    "ideal_angle_deg",
    "design_lift_coefficient",
    "thickness_area_factor",
    "section_properties",
    "thin_aerofoil_ideal",
]

THICKNESS_FORMS = ("naca66mod", "naca4", "elliptic")
MEANLINES = ("a=0.8", "a=0.8mod", "naca4", "parabolic", "none")
TRAILING_EDGE_RULES = ("close", "keep")
TE_CLOSE_START = 0.9

# NACA 66 (DTMB mod) thickness, t/t_max (Brockett 1966 via OpenProp; reference CSV).
_NACA66MOD_X = np.array([0.0, 0.0125, 0.025, 0.05, 0.075, 0.1, 0.15, 0.2, 0.3, 0.4, 0.45, 0.5,
                         0.6, 0.7, 0.8, 0.9, 0.95, 1.0])
_NACA66MOD_T = np.array([0.0, 0.2088, 0.2932, 0.4132, 0.5050, 0.5814, 0.7042, 0.8000, 0.9274,
                         0.9904, 1.0000, 0.9924, 0.9306, 0.8070, 0.6220, 0.3754, 0.2286, 0.0666])
NACA66MOD_TE_THICKNESS = float(_NACA66MOD_T[-1])

_NACA4_COEF = (0.2969, -0.1260, -0.3516, 0.2843, -0.1036)

# a-series constants (A&vD eq. 4.27) for a = 0.8
_A = 0.8
_G = -1.0 / (1.0 - _A) * (_A * _A * (0.5 * math.log(_A) - 0.25) + 0.25)
_H = 1.0 / (1.0 - _A) * (0.5 * (1.0 - _A) ** 2 * math.log(1.0 - _A) - 0.25 * (1.0 - _A) ** 2) + _G
_K = 1.0 / (2.0 * math.pi * (_A + 1.0))
_X_MIN_SLOPE = 1e-9

# a=0.8 (modified) construction (see module docstring)
_A08MOD_SCALE = 0.97948
_A08MOD_LINE_SLOPE = 0.24521
_A08MOD_BLEND = (0.85, 0.90)
_A08MOD_YMAX = _A08MOD_SCALE * 0.06794342387923517   # true max of the CLi = 1 line: 0.066549

# Mean-line design constants at CLi = 1 (naca_meanline_constants.csv)
_A08_ALPHA_DEG = None  # filled lazily from the closed form (1.5396 deg)


def _xlogx(u):
    """u ln u with the limit 0 at u = 0 (finite gradient there via double where)."""
    ok = u > 0.0
    return jnp.where(ok, u * jnp.log(jnp.where(ok, u, 1.0)), 0.0)


def _x2logx(u):
    """u^2 ln|u| with the limit 0 at u = 0."""
    a = jnp.abs(u)
    ok = a > 0.0
    return jnp.where(ok, a * a * jnp.log(jnp.where(ok, a, 1.0)), 0.0)


def _safe_sqrt(u):
    ok = u > 0.0
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, u, 1.0)), 0.0)


# ---- thickness -------------------------------------------------------------------------------

def _naca66mod_keep(x):
    s = _safe_sqrt(x)
    return pchip_interpolate(np.sqrt(_NACA66MOD_X), _NACA66MOD_T, s)


def _naca4_raw(x):
    a0, a1, a2, a3, a4 = _NACA4_COEF
    return 10.0 * (a0 * _safe_sqrt(x) + x * (a1 + x * (a2 + x * (a3 + x * a4))))


def _naca4_argmax():
    """x of the maximum of the closed-TE 4-digit thickness (bisection on the slope)."""
    lo, hi = 0.2, 0.4
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        e = 1e-7
        if float(_naca4_raw(np.array(mid + e))) > float(_naca4_raw(np.array(mid - e))):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


_NACA4_X_MAX = _naca4_argmax()                        # 0.29953
_NACA4_MAX = float(_naca4_raw(np.array(_NACA4_X_MAX)))  # 1.000118 (2 y_t / t)


def te_blend(x):
    """The closing weight ``w(x) = ((x - 0.9) / 0.1)^2`` for x > 0.9, else 0 (C1 at 0.9)."""
    u = jnp.clip((x - TE_CLOSE_START) / (1.0 - TE_CLOSE_START), 0.0, None)
    return u * u


def thickness_shape(x_c, form: str = "naca66mod", *, trailing_edge: str = "close"):
    """Thickness distribution ``t(x) / t_max`` at chord fractions ``x_c`` (module docstring).

    ``trailing_edge`` ("close" | "keep") matters only for ``naca66mod``; the other forms have a
    closed trailing edge.
    """
    x = jnp.clip(jnp.asarray(x_c, dtype=float), 0.0, 1.0)
    if trailing_edge not in TRAILING_EDGE_RULES:
        raise ValueError(f"trailing_edge={trailing_edge!r} must be one of {TRAILING_EDGE_RULES}")
    if form == "naca66mod":
        t = _naca66mod_keep(x)
        if trailing_edge == "close":
            t = t - NACA66MOD_TE_THICKNESS * te_blend(x)
        return t
    if form == "naca4":
        return _naca4_raw(x) / _NACA4_MAX
    if form == "elliptic":
        return 2.0 * _safe_sqrt(x * (1.0 - x))
    raise ValueError(f"thickness form {form!r} must be one of {THICKNESS_FORMS}")


# ---- mean lines ------------------------------------------------------------------------------

def _a08_raw(x):
    """a = 0.8 mean line at CLi = 1: (y/c, dy/dx), A&vD eq. 4.27."""
    a = _A
    y = _K * ((0.5 * _x2logx(a - x) - 0.5 * _x2logx(1.0 - x) + 0.25 * (1.0 - x) ** 2
               - 0.25 * (a - x) ** 2) / (1.0 - a) - _xlogx(x) + _G - _H * x)
    xs = jnp.maximum(x, _X_MIN_SLOPE)
    dy = _K * ((_xlogx(1.0 - x) - jnp.sign(a - x) * _xlogx(jnp.abs(a - x))) / (1.0 - a)
               - jnp.log(xs) - 1.0 - _H)
    return y, dy


@functools.cache
def _a08_max():
    """Max of the a=0.8 line at CLi = 1 (bisection on the slope): (x_max, y_max)."""
    with jax.ensure_compile_time_eval():
        lo, hi = 0.3, 0.7
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            if float(_a08_raw(np.array(mid))[1]) > 0.0:
                lo = mid
            else:
                hi = mid
        x = 0.5 * (lo + hi)
        return x, float(_a08_raw(np.array(x))[0])


def _a08mod_raw(x):
    """a = 0.8 (modified) mean line at CLi = 1: (y/c, dy/dx) (module docstring)."""
    y8, d8 = _a08_raw(x)
    y_front, d_front = _A08MOD_SCALE * y8, _A08MOD_SCALE * d8
    y_line = _A08MOD_LINE_SLOPE * (1.0 - x)
    d_line = -_A08MOD_LINE_SLOPE * jnp.ones_like(x)
    x0, x1 = _A08MOD_BLEND
    y0, d0 = _A08MOD_BLEND_START
    y1, d1 = _A08MOD_LINE_SLOPE * (1.0 - x1), -_A08MOD_LINE_SLOPE
    h = x1 - x0
    t = jnp.clip((x - x0) / h, 0.0, 1.0)
    h00 = (1.0 + 2.0 * t) * (1.0 - t) ** 2
    h10 = t * (1.0 - t) ** 2
    h01 = t * t * (3.0 - 2.0 * t)
    h11 = t * t * (t - 1.0)
    y_mid = h00 * y0 + h * h10 * d0 + h01 * y1 + h * h11 * d1
    d_mid = ((6.0 * t * (t - 1.0)) * (y0 - y1) / h + (1.0 - t) * (1.0 - 3.0 * t) * d0
             + t * (3.0 * t - 2.0) * d1)
    y = jnp.where(x <= x0, y_front, jnp.where(x >= x1, y_line, y_mid))
    d = jnp.where(x <= x0, d_front, jnp.where(x >= x1, d_line, d_mid))
    return y, d


with jax.ensure_compile_time_eval():
    _A08MOD_BLEND_START = tuple(_A08MOD_SCALE * float(v)
                                for v in _a08_raw(np.array(_A08MOD_BLEND[0])))
    _a08_max()


def meanline_shape(x_c, form: str = "a=0.8", *, naca4_camber_position: float = 0.4):
    """Mean line normalised by its maximum: ``(y / y_max, d(y / y_max)/dx)`` at ``x_c``.

    Multiply both by the camber ratio f/c to get the mean line in chord units. Forms and sources
    in the module docstring.
    """
    x = jnp.clip(jnp.asarray(x_c, dtype=float), 0.0, 1.0)
    if form == "a=0.8":
        y, d = _a08_raw(x)
        ymax = _a08_max()[1]
        return y / ymax, d / ymax
    if form == "a=0.8mod":
        y, d = _a08mod_raw(x)
        return y / _A08MOD_YMAX, d / _A08MOD_YMAX
    if form == "naca4":
        p = float(naca4_camber_position)
        if not 0.0 < p < 1.0:
            raise ValueError(f"naca4_camber_position={p} must be in (0, 1)")
        fwd = x < p
        y = jnp.where(fwd, (2.0 * p * x - x * x) / p**2,
                      ((1.0 - 2.0 * p) + 2.0 * p * x - x * x) / (1.0 - p) ** 2)
        d = jnp.where(fwd, 2.0 * (p - x) / p**2, 2.0 * (p - x) / (1.0 - p) ** 2)
        return y, d
    if form == "parabolic":
        return 4.0 * x * (1.0 - x), 4.0 * (1.0 - 2.0 * x)
    if form == "none":
        z = jnp.zeros_like(x)
        return z, z
    raise ValueError(f"mean line {form!r} must be one of {MEANLINES}")


# ---- section coordinates ---------------------------------------------------------------------

def section_coordinates(x_c, t_c, f_c, thickness_form: str = "naca66mod",
                        meanline: str = "a=0.8", *, trailing_edge: str = "close",
                        naca4_camber_position: float = 0.4):
    """Face and back points of a section in chord units (conventions in the module docstring).

    ``x_c``: chordwise grid, shape (N,), 0 = leading edge, 1 = trailing edge.
    ``t_c``: max thickness / chord, ``f_c``: max camber / chord, any broadcastable shapes S.
    Returns ``(face, back)``, each of shape S + (N, 2): ``[..., 0]`` along the nose-tail line
    from the LE, ``[..., 1]`` normal to it, positive toward the back (suction side).

        y_c = f_c Y(x),  tan th = f_c Y'(x),  t = t_c T(x)
        back = (x - t/2 sin th, y_c + t/2 cos th),  face = (x + t/2 sin th, y_c - t/2 cos th)

    ``cos th = 1 / sqrt(1 + tan^2 th)``, ``sin th = tan th cos th`` keep it smooth at f_c = 0.
    """
    x = jnp.asarray(x_c, dtype=float)
    t_c = jnp.asarray(t_c, dtype=float)[..., None]
    f_c = jnp.asarray(f_c, dtype=float)[..., None]
    t_shape = thickness_shape(x, thickness_form, trailing_edge=trailing_edge)
    y_shape, slope_shape = meanline_shape(x, meanline,
                                          naca4_camber_position=naca4_camber_position)
    y_c = f_c * y_shape
    tan_th = f_c * slope_shape
    cos_th = 1.0 / jnp.sqrt(1.0 + tan_th * tan_th)
    sin_th = tan_th * cos_th
    half = 0.5 * t_c * t_shape
    x_b = x - half * sin_th
    x_f = x + half * sin_th
    y_b = y_c + half * cos_th
    y_f = y_c - half * cos_th
    shape = jnp.broadcast_shapes(x_b.shape, y_b.shape)
    back = jnp.stack([jnp.broadcast_to(x_b, shape), jnp.broadcast_to(y_b, shape)], axis=-1)
    face = jnp.stack([jnp.broadcast_to(x_f, shape), jnp.broadcast_to(y_f, shape)], axis=-1)
    return face, back


# ---- design constants: ideal angle and design lift ---------------------------------------------

def thin_aerofoil_ideal(meanline: str, *, n: int = 400, naca4_camber_position: float = 0.4):
    """Thin-aerofoil theory for the mean line at unit max camber: (alpha_i [rad], CL_i).

    Glauert: with ``x = (1 - cos th) / 2``, ``A0 = alpha - (1/pi) int_0^pi y' d th`` and
    ``A1 = (2/pi) int_0^pi y' cos th d th``; the ideal angle makes A0 = 0 and CL_i = pi A1
    (Abbott & von Doenhoff ch. 4.2). Gauss-Legendre in th (n points, split at x = 0.8 and 0.85,
    0.9 to respect the slope kinks). Used for "naca4" and as a cross-check of the a-series values.
    """
    breaks = np.array([0.0, 0.8, 0.85, 0.9, 1.0])
    if meanline == "naca4":
        breaks = np.unique(np.r_[breaks, naca4_camber_position])
    th_breaks = np.arccos(1.0 - 2.0 * breaks)
    g, w = np.polynomial.legendre.leggauss(n)
    alpha = 0.0
    a1 = 0.0
    for lo, hi in zip(th_breaks[:-1], th_breaks[1:], strict=True):
        th = 0.5 * (hi - lo) * g + 0.5 * (hi + lo)
        ww = 0.5 * (hi - lo) * w
        x = 0.5 * (1.0 - np.cos(th))
        _, slope = meanline_shape(x, meanline, naca4_camber_position=naca4_camber_position)
        slope = np.asarray(slope)
        alpha += np.sum(ww * slope) / np.pi
        a1 += 2.0 / np.pi * np.sum(ww * slope * np.cos(th))
    return float(alpha), float(np.pi * a1)


@functools.cache
def _per_unit_camber(meanline: str, naca4_camber_position: float = 0.4):
    """(ideal angle in deg, CL_i) per unit max camber f/c (evaluated eagerly, also under jit)."""
    with jax.ensure_compile_time_eval():
        return _per_unit_camber_eager(meanline, naca4_camber_position)


def _per_unit_camber_eager(meanline: str, naca4_camber_position: float):
    if meanline == "a=0.8":
        ymax = _a08_max()[1]
        alpha_deg = math.degrees(-_K * _H)          # A&vD: alpha_i = -CLi h / (2 pi (a + 1))
        return alpha_deg / ymax, 1.0 / ymax        # 1.5396 deg and 1 at f/c = 0.067943
    if meanline == "a=0.8mod":
        return 1.40 / _A08MOD_YMAX, 1.0 / _A08MOD_YMAX   # A&vD: 1.40 deg at CLi = 1
    if meanline in ("naca4", "parabolic"):
        a, cl = thin_aerofoil_ideal(meanline, naca4_camber_position=naca4_camber_position)
        return math.degrees(a), cl
    if meanline == "none":
        return 0.0, 0.0
    raise ValueError(f"mean line {meanline!r} must be one of {MEANLINES}")


def ideal_angle_deg(meanline: str, f_c, *, naca4_camber_position: float = 0.4):
    """Ideal angle of attack (deg) of a mean line with max camber ratio ``f_c``.

    a=0.8: closed form ``alpha_i = -CLi h / (2 pi (a + 1))`` (A&vD eq. 4.27) = 1.5396 deg at
    CLi = 1 (tabulated 1.54), i.e. 22.66 deg per unit f/c; a=0.8 (mod): A&vD's 1.40 deg at
    CLi = 1, i.e. at f/c = 0.066549 (the line's maximum); naca4 / parabolic: thin-aerofoil
    theory (0 for the parabolic arc).
    Linear in ``f_c`` (naca_meanline_constants.csv).
    """
    return _per_unit_camber(meanline, float(naca4_camber_position))[0] * jnp.asarray(
        f_c, dtype=float)


def design_lift_coefficient(meanline: str, f_c, *, naca4_camber_position: float = 0.4):
    """Ideal (design) lift coefficient CL_i for max camber ratio ``f_c``.

    a=0.8: ``CLi = f_c / 0.067943``; a=0.8 (mod): ``f_c / 0.066549``; parabolic: ``4 pi f_c``;
    naca4: thin-aerofoil ``pi A1``.
    """
    return _per_unit_camber(meanline, float(naca4_camber_position))[1] * jnp.asarray(
        f_c, dtype=float)


# ---- integral properties ---------------------------------------------------------------------

def _shape_integrals(form: str, trailing_edge: str, n: int = 32):
    """(int T dx, int x T dx, int T^3 dx) by Gauss-Legendre in th, x = (1 - cos th) / 2.

    The cosine map removes the sqrt end behaviour (LE of every form, TE of "elliptic");
    piecewise over the pchip stations so each piece is smooth (exact to ~1e-14).
    """
    breaks_x = np.unique(np.r_[_NACA66MOD_X, TE_CLOSE_START]) if form == "naca66mod" else \
        np.array([0.0, 0.5, 1.0])
    breaks = np.arccos(1.0 - 2.0 * breaks_x)
    g, w = np.polynomial.legendre.leggauss(n)
    out = np.zeros(3)
    for lo, hi in zip(breaks[:-1], breaks[1:], strict=True):
        th = 0.5 * (hi - lo) * g + 0.5 * (hi + lo)
        ww = 0.5 * (hi - lo) * w * 0.5 * np.sin(th)   # dx = sin(th)/2 dth
        x = 0.5 * (1.0 - np.cos(th))
        t = np.asarray(thickness_shape(x, form, trailing_edge=trailing_edge))
        out += [np.sum(ww * t), np.sum(ww * x * t), np.sum(ww * t**3)]
    return out


@functools.cache
def _cached_integrals(form: str, trailing_edge: str):
    with jax.ensure_compile_time_eval():
        return tuple(float(v) for v in _shape_integrals(form, trailing_edge))


def thickness_area_factor(form: str = "naca66mod", trailing_edge: str = "close") -> float:
    """``A_T = int_0^1 t(x)/t_max dx``: section area = ``A_T c t_max`` (= A_T c^2 t_c).

    Exact for thickness laid off normal to a straight mean line; camber changes it only at
    second order in f_c. NACA 66 (mod): 0.72101 (keep; OpenProp quotes 0.7207 from a pchip in x),
    0.71879 (close: the blend removes 0.0666 * 0.1 / 3); NACA 4-digit 0.68080; elliptic pi/4.
    """
    return _cached_integrals(form, trailing_edge)[0]


def section_properties(form: str = "naca66mod", trailing_edge: str = "close") -> dict:
    """Non-dimensional properties of the symmetric section (camber neglected).

    area_coefficient      A / (c t_max) = int T dx
    centroid_x_c          x of the area centroid / c
    max_thickness_x_c     chordwise position of t_max / c
    inertia_coefficient   I / (c t_max^3) = (1/12) int T^3 dx (about the chord line)
    modulus_coefficient   Z / (c t_max^2) = I / (c t_max^2 t_max/2) = (1/6) int T^3 dx
    """
    area, first, cube = _cached_integrals(form, trailing_edge)
    x_max = {"naca66mod": 0.45, "naca4": _NACA4_X_MAX, "elliptic": 0.5}[form]
    return {
        "area_coefficient": float(area),
        "centroid_x_c": float(first / area),
        "max_thickness_x_c": x_max,
        "inertia_coefficient": float(cube / 12.0),
        "modulus_coefficient": float(cube / 6.0),
    }
