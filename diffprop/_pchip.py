"""Monotone C1 piecewise-cubic interpolation (pchip) in JAX, shared by the stages that
interpolate tables (the hull's given resistance curves, the blade's radial distributions).

Fritsch & Carlson (1980) with the slope rule of Fritsch & Butland (1984), the "pchip" of
Moler (2004), *Numerical Computing with MATLAB*, ch. 3, and of
``scipy.interpolate.PchipInterpolator``: weighted harmonic-mean interior slopes (0 where the
secants vanish or change sign, written with the double-``where`` trick so gradients stay
finite), non-centred three-point end slopes with Moler's ``pchipend`` limiter. Monotone data
give a monotone interpolant; local extrema lie only at the stations.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp


def _safe_div(num, den, ok):
    """``num / den`` where ``ok``, else 0, with finite gradients (double where)."""
    safe = jnp.where(ok, den, 1.0)
    return jnp.where(ok, num / safe, 0.0)


def _safe_sqrt(u):
    """sqrt(u) for u > 0, 0 otherwise; the gradient at u <= 0 is 0 (not inf/NaN)."""
    ok = u > 0.0
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, u, 1.0)), 0.0)


def secants(x, y):
    """``(x, y, h, delta)``: float arrays, interval widths and secant slopes (batched over the
    leading axes of ``y``); the common start of every slope rule."""
    x = jnp.asarray(x, dtype=float)
    y = jnp.asarray(y, dtype=float)
    h = jnp.diff(x)
    return x, y, h, jnp.diff(y, axis=-1) / h


def pchip_slopes(x, y):
    """Fritsch-Carlson/Butland slopes ``d_k`` at the stations (see module docstring).

    ``x`` strictly increasing, shape (n,), n >= 2; ``y`` shape (n,) or (..., n) (batched over
    leading axes). Returns slopes of the same shape as ``y``.
    """
    x, y, h, delta = secants(x, y)
    n = x.shape[-1]
    if n == 2:
        return jnp.concatenate([delta, delta], axis=-1)
    d_prev, d_next = delta[..., :-1], delta[..., 1:]
    h_prev, h_next = h[:-1], h[1:]
    w1 = 2.0 * h_next + h_prev
    w2 = h_next + 2.0 * h_prev
    same_sign = d_prev * d_next > 0.0
    interior = _safe_div((w1 + w2) * d_prev * d_next, w1 * d_next + w2 * d_prev, same_sign)

    def end(h0, h1, m0, m1):
        d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
        d = jnp.where(jnp.sign(d) != jnp.sign(m0), 0.0, d)
        limit = (jnp.sign(m0) != jnp.sign(m1)) & (jnp.abs(d) > 3.0 * jnp.abs(m0))
        return jnp.where(limit, 3.0 * m0, d)

    d_first = end(h[0], h[1], delta[..., 0], delta[..., 1])
    d_last = end(h[-1], h[-2], delta[..., -1], delta[..., -2])
    return jnp.concatenate([d_first[..., None], interior, d_last[..., None]], axis=-1)


def pchip_evaluate(x, y, d, xq, *, derivative: bool = False):
    """Evaluate the cubic Hermite with values ``y`` and slopes ``d`` at ``xq``.

    Inside [x_0, x_{n-1}]: ``y_k H00(t) + h d_k H10(t) + y_{k+1} H01(t) + h d_{k+1} H11(t)``,
    ``t = (xq - x_k) / h``. Outside: linear continuation with the end slope (C1).
    ``y``, ``d`` of shape (n,); ``xq`` any shape. With ``derivative=True`` returns
    ``(value, d value / d xq)``.
    """
    x = jnp.asarray(x, dtype=float)
    xq = jnp.asarray(xq, dtype=float)
    n = x.shape[0]
    k = jnp.clip(jnp.searchsorted(x, xq, side="right") - 1, 0, n - 2)
    x0, x1 = x[k], x[k + 1]
    h = x1 - x0
    t = jnp.clip((xq - x0) / h, 0.0, 1.0)
    y0, y1, d0, d1 = y[k], y[k + 1], d[k], d[k + 1]
    h00 = (1.0 + 2.0 * t) * (1.0 - t) ** 2
    h10 = t * (1.0 - t) ** 2
    h01 = t * t * (3.0 - 2.0 * t)
    h11 = t * t * (t - 1.0)
    inside = h00 * y0 + h * h10 * d0 + h01 * y1 + h * h11 * d1
    below = xq < x[0]
    above = xq > x[-1]
    value = jnp.where(below, y[0] + d[0] * (xq - x[0]),
                      jnp.where(above, y[-1] + d[-1] * (xq - x[-1]), inside))
    if not derivative:
        return value
    dh00 = 6.0 * t * (t - 1.0)
    dh10 = (1.0 - t) * (1.0 - 3.0 * t)
    dh01 = -dh00
    dh11 = t * (3.0 * t - 2.0)
    slope_inside = (dh00 * y0 + dh01 * y1) / h + dh10 * d0 + dh11 * d1
    slope = jnp.where(below, d[0], jnp.where(above, d[-1], slope_inside))
    return value, slope


@functools.partial(jax.jit, static_argnames=("derivative",))
def pchip_interpolate(x, y, xq, *, derivative: bool = False):
    """Monotone C1 interpolation of (x, y) at ``xq`` (pchip; linear C1 extrapolation)."""
    y = jnp.asarray(y, dtype=float)
    return pchip_evaluate(x, y, pchip_slopes(x, y), xq, derivative=derivative)
