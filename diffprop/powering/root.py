"""Scalar root finds of the powering stage: the shaft speed that gives the required thrust, and
the thrust-identity advance ratio.

Two forms of the same root:

* :func:`bracketed_root` (concrete driver): each residual evaluation is a full panel solve
  (wake alignment included), so evaluations are what counts. SciPy's TOMS 748
  (``scipy.optimize.toms748``; Alefeld, Potra & Shi 1995, ACM TOMS 21: inverse cubic
  interpolation inside a bracket, asymptotic efficiency 1.65 per evaluation, never worse
  than bisection) on a bracket found by secant steps from a guess. SciPy's bracketing
  methods stop on the width of the bracket, not on the residual; the wrapper hands them an
  exact 0 once the relative residual is below ``rtol`` / 10 (they return at once on
  f == 0), so the stopping rule is the residual one asked for, |f| < rtol, checked again on
  the returned point (``RootResult.converged``).
* :func:`implicit_root` (traced, differentiable): the root x*(theta) of F(theta, x) = 0 by a
  secant iteration inside ``jax.lax.while_loop`` (derivative-free: the influence kernels
  have hand-written VJPs and no JVP), differentiated by the implicit function theorem,
  dx*/dtheta = -(dF/dtheta) / (dF/dx) at the converged point, never by unrolling: a custom
  VJP whose backward pass is ONE reverse pass of F at (theta, x*) with cotangent 1, which
  gives dF/dx and dF/dtheta together. ``jax.lax.custom_root`` was not taken: its derivative
  rule is a JVP of F (forward mode), which the influence kernels' custom VJPs do not
  support (``diffprop.design.evaluate`` uses it only under ``forward_mode_kernels``).
  optimistix is not a dependency.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import partial

import jax
import jax.numpy as jnp

#: the relative residual the powering root finds meet (issue 28: |T - RT/(1 - t)| / T < 1e-10)
ROOT_RTOL = 1e-10


@dataclass
class RootResult:
    """The outcome of :func:`bracketed_root`.

    x            the root (the evaluated point with the smallest |f|)
    residual     f(x), the relative residual the caller defined
    converged    |residual| < rtol
    evaluations  number of (distinct) evaluations of the expensive function
    value        the auxiliary object the function returned at x (e.g. the flow solution)
    history      [(x, f)] in evaluation order
    """

    x: float
    residual: float
    converged: bool
    evaluations: int
    value: object = None
    history: list = field(default_factory=list)


def bracketed_root(func, x0: float, x1, *, rtol: float = ROOT_RTOL,
                   max_evaluations: int = 40, lower: float = 0.0,
                   max_step: float = 0.2) -> RootResult:
    """Root of ``func`` (concrete) near ``x0``; ``x1`` is the second point of the first secant,
    a number or ``x1(x0, f0)`` (e.g. a Newton step with a guessed slope).

    ``func(x) -> (f, aux)``: f the relative residual (dimensionless, e.g. T / T_req - 1), aux
    anything to keep for the point (returned for the root). Steps: evaluate x0 and x1; while
    f has one sign, take a secant step 1.5 times as long (past the root), or double the step
    where the secant points the wrong way, keeping x > ``lower``; then TOMS 748 on the
    bracket (the endpoints are not re-evaluated: every evaluation is cached by x). Returns
    as soon as some |f| < rtol / 10; converged = |f| < rtol at the returned point. The
    bracket search moves by at most ``max_step`` |x| per step (the solves are trusted near
    the guess, not far from it).
    """
    from scipy.optimize import toms748

    cache: dict[float, tuple[float, object]] = {}
    history: list[tuple[float, float]] = []
    stop = rtol / 10.0

    class _Done(Exception):
        pass

    def evaluate(x):
        x = float(x)
        if x not in cache:
            if len(cache) >= max_evaluations:
                raise _Done
            f, aux = func(x)
            f = float(f)
            cache[x] = (f, aux)
            history.append((x, f))
        return cache[x][0]

    def best() -> RootResult:
        x = min(cache, key=lambda k: abs(cache[k][0]))
        f, aux = cache[x]
        return RootResult(x, f, bool(abs(f) < rtol and math.isfinite(f)), len(cache), aux,
                          history)

    def g(x):
        f = evaluate(x)
        return 0.0 if abs(f) < stop else f

    try:
        a = float(x0)
        fa = g(a)
        if fa == 0.0:
            return best()
        b = float(x1(a, cache[a][0]) if callable(x1) else x1)
        if not (math.isfinite(b) and b > lower) or b == a:
            b = a * (1.0 + 1e-3) if a != 0.0 else 1e-3
        b = max(a - max_step * abs(a), min(a + max_step * abs(a), b))
        fb = g(b)
        while fa != 0.0 and fb != 0.0 and (fa > 0) == (fb > 0):
            if not (math.isfinite(fa) and math.isfinite(fb)):
                break
            slope = (fb - fa) / (b - a)
            step = -fb / slope if slope != 0.0 else 0.0
            if not math.isfinite(step) or step * (b - a) * (1 if abs(fb) < abs(fa) else -1) <= 0:
                step = 2.0 * (b - a) if abs(fb) < abs(fa) else -2.0 * (b - a)
            else:
                step *= 1.5
            limit = max_step * abs(b)
            step = max(-limit, min(limit, step))
            c = b + step
            if c <= lower:
                c = 0.5 * (b + lower)
            a, fa, b, fb = b, fb, c, g(c)
        if fa != 0.0 and fb != 0.0 and math.isfinite(fa) and math.isfinite(fb):
            lo, hi = (a, b) if a < b else (b, a)
            toms748(g, lo, hi, xtol=1e-15 * abs(hi), rtol=1e-15, maxiter=max_evaluations)
    except (_Done, RuntimeError, ValueError):
        pass
    return best()


# ---- the traced root, differentiated implicitly -----------------------------------------------
@dataclass(frozen=True)
class SecantSettings:
    """Settings of :func:`implicit_root`'s iteration (hashable: a static argument)."""

    rtol: float = ROOT_RTOL
    max_iterations: int = 25


def _secant(residual, theta, data, x0, slope0, settings: SecantSettings):
    """x with |F(theta, data, x)| < rtol by secant steps from x0 with a first slope guess
    slope0 (F is dimensionless). Returns (x, F(x), iterations)."""

    def cond(state):
        _, f, _, k = state
        return (jnp.abs(f) >= settings.rtol) & (k < settings.max_iterations)

    def body(state):
        x, f, slope, k = state
        x_new = x - f / slope
        f_new = residual(theta, data, x_new)
        dx = x_new - x
        moved = (dx != 0.0) & (f_new != f)
        slope_new = jnp.where(moved, (f_new - f) / jnp.where(moved, dx, 1.0), slope)
        return x_new, f_new, slope_new, k + 1

    f0 = residual(theta, data, x0)
    x, f, _, k = jax.lax.while_loop(cond, body, (x0, f0, slope0, jnp.asarray(0)))
    return x, f, k


@partial(jax.custom_vjp, nondiff_argnums=(0, 5))
def _implicit_root(residual, theta, data, x0, slope0, settings):
    x, f, k = _secant(residual, theta, data, x0, slope0, settings)
    return x, f, k.astype(float)


def _implicit_root_fwd(residual, theta, data, x0, slope0, settings):
    out = _implicit_root(residual, theta, data, x0, slope0, settings)
    return out, (theta, data, out[0])


def _implicit_root_bwd(residual, settings, saved, cotangents):
    theta, data, x = saved
    x_bar = cotangents[0]
    # one reverse pass of F at the root: (dF/dtheta, dF/dx) for the cotangent 1
    _, vjp = jax.vjp(lambda th, xx: residual(th, data, xx), theta, x)
    f_theta, f_x = vjp(jnp.ones_like(x))
    scale = -x_bar / f_x
    theta_bar = jax.tree_util.tree_map(lambda g: scale * g, f_theta)
    return theta_bar, None, None, None


_implicit_root.defvjp(_implicit_root_fwd, _implicit_root_bwd)


def implicit_root(residual, theta, data, x0, slope0, settings: SecantSettings = SecantSettings()):
    """Root x*(theta) of ``residual(theta, data, x) = 0`` (traced).

    ``theta``: the pytree differentiated through (e.g. the design vector and the required
    thrust); ``data``: a pytree the residual reads but that is not differentiated (e.g. the
    behind-hull function with its pair lists; zero cotangent). Secant iteration from ``x0``
    with the first slope ``slope0`` (dF/dx near x0, a guess; the concrete reference solve
    gives a good one) to |F| < ``settings.rtol``; ``residual`` must be dimensionless (a
    relative residual). Returns ``(x*, F(x*), iterations)``; converged is |F(x*)| < rtol.
    Reverse-mode derivative by the implicit function theorem (module docstring):
    dx*/dtheta = -F_theta / F_x at x*; ``x0`` and ``slope0`` get zero cotangents (the root does
    not depend on the starting point). ``residual`` is a non-differentiable argument: pass the
    same (module-level) function for one compiled program.
    """
    x0 = jnp.asarray(x0, float)
    slope0 = jnp.asarray(slope0, float)
    return _implicit_root(residual, theta, data, x0, slope0, settings)


__all__ = ["ROOT_RTOL", "RootResult", "SecantSettings", "bracketed_root", "implicit_root"]
