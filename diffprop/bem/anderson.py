"""Anderson acceleration of a fixed point x = G(x), one pure step (jit-able, fixed shapes).

Type II (Walker & Ni 2011, SIAM J. Numer. Anal. 49): with the residuals f_k = G(x_k) - x_k and
the differences dX, dF of the last ``memory`` iterates and residuals,

    gamma = argmin |f_k - dF gamma|   (least squares),
    x_{k+1} = x_k + beta f_k - (dX + beta dF) gamma,

``memory = 0`` being the relaxed iteration x + beta (G(x) - x). Safeguards: the history
restarts when the residual more than doubles, and a step that makes any component
non-positive (the unknowns here are wake pitches) falls back to the relaxed step.

The history is a fixed-size ring (``memory + 1`` rows, the valid ones counted), so the same
step serves the concrete alignment loop of ``bem.openwater.solve_point`` (jitted once per
shape) and the ``lax.while_loop`` of the differentiable fixed point in ``design.evaluate``
(differentiated implicitly, so the iteration itself may accelerate freely).
scipy.optimize.anderson was not taken: it owns the loop, and the driver needs each iterate's
flow, the pair lists rebuilt per wake and its own convergence flag.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp

from diffprop._pytree import pytree_dataclass

__all__ = ["AndersonState", "anderson_start", "anderson_step"]


@pytree_dataclass
class AndersonState:
    iterates: jax.Array     # (memory + 1, n) last iterates, newest last
    residuals: jax.Array    # (memory + 1, n) their residuals
    count: jax.Array        # how many rows are valid (0 .. memory + 1)
    residual_norm: jax.Array  # |f| of the newest row (inf before the first step)


def anderson_start(size: int, memory: int) -> AndersonState:
    rows = jnp.zeros((memory + 1, size))
    return AndersonState(rows, rows, jnp.asarray(0), jnp.asarray(jnp.inf))


@partial(jax.jit, static_argnames=("memory",))
def anderson_step(state: AndersonState, x, g, relaxation, memory: int):
    """``(x_next, state)`` from the iterate ``x`` and ``g = G(x)`` (any shape, same for both)."""
    f = (g - x).ravel()
    f_norm = jnp.linalg.norm(f)
    count = jnp.where(f_norm > 2.0 * state.residual_norm, 1,
                      jnp.minimum(state.count + 1, memory + 1))
    xs = jnp.roll(state.iterates, -1, axis=0).at[-1].set(x.ravel())
    fs = jnp.roll(state.residuals, -1, axis=0).at[-1].set(f)
    relaxed = x.ravel() + relaxation * f
    if memory > 0:
        valid = (jnp.arange(memory) >= memory + 1 - count)[:, None]
        d_x = jnp.where(valid, xs[1:] - xs[:-1], 0.0)
        d_f = jnp.where(valid, fs[1:] - fs[:-1], 0.0)
        # zero columns (no history yet) get a zero coefficient: the minimum-norm solution
        gamma = jnp.linalg.lstsq(d_f.T, f)[0]
        mixed = relaxed - (d_x + relaxation * d_f).T @ gamma
        new = jnp.where(jnp.all(mixed > 0), mixed, relaxed)
    else:
        new = relaxed
    return new.reshape(x.shape), AndersonState(xs, fs, count, f_norm)
