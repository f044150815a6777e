"""Bound-constrained augmented-Lagrangian optimiser with L-BFGS inner steps (concrete driver).

Problem: minimise f(z) subject to g_i(z) >= 0 (i = 1..m) and lower <= z <= upper.

**Augmented Lagrangian** (Powell-Hestenes-Rockafellar form for inequalities, Nocedal & Wright
2006, *Numerical Optimization*, eq. 17.65):

    L_A(z; lam, mu) = f(z) + sum_i psi(g_i(z); lam_i, mu),
    psi(g; lam, mu) = -lam g + (mu / 2) g^2      if g <= lam / mu,
                      -lam^2 / (2 mu)             otherwise,
    grad L_A = grad f - sum_i max(0, lam_i - mu g_i) grad g_i        (C^1 in z).

The inner problem min L_A over the box is solved by projected L-BFGS; after it (projected
gradient below omega, or ``inner_max`` iterations) the multipliers are updated,
lam <- max(0, lam - mu g), and the penalty raised mu <- 10 mu when the worst violation did not
fall below a quarter of the previous one (N&W Algorithm 17.4, the "bound-constrained
Lagrangian" method, with LANCELOT's update rules).

**L-BFGS direction**: ``optax.scale_by_lbfgs`` (the two-loop recursion, Nocedal 1980, with its
memory in an optax state pytree, which is what makes a checkpoint of the optimiser exact). The
line search is **not** optax's: optax's zoom line search runs inside a traced loop and cannot
reject a trial design by a concrete check (a folding mesh, a non-converged panel solve), and a
trial's function value here is a full panel solve, so the search must be interruptible at
concrete boundaries. Here: projected backtracking (Armijo, c1 = 1e-4, halving, at most
``max_backtracks`` trials) along z(a) = P(z - a d), with the step capped at ``max_step`` in the
inf-norm. A trial the problem declares inadmissible (``Inadmissible`` raised, or any non-finite
value) is treated as a failed Armijo test: the step is halved, never accepted.

**Bounds**: active-set projection. Components at a bound whose gradient points outward are
frozen for the direction; the trial point is clipped to the box.

**Stopping** (scaled KKT residual, the variables scaled to O(1) by the caller):

    kkt = max( ||z - P(z - grad_z L)||_inf,           stationarity with lam~ = max(0, lam - mu g)
               max_i max(0, -g_i),                     feasibility
               max_i |lam~_i min(g_i, 1)| )            complementarity
    / max(1, |f|)

``converged`` when kkt < ``kkt_tol``; the run also stops (not converged) when an accepted step is
below ``step_tol`` in the inf-norm twice in a row, when the line search fails after a memory
reset, or at ``max_iter`` accepted steps (one step = one *iteration*, the checkpoint boundary).

Everything here is deterministic; the state (:class:`ALState`) is plain numpy plus the optax
state and round-trips through :func:`state_to_arrays` / :func:`state_from_arrays` bit for bit.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np
import optax


class Inadmissible(Exception):
    """Raised by a problem's ``evaluate`` for a trial point that must not be accepted (a folding
    mesh, a panel solve that did not converge, a non-finite value)."""


@dataclass
class Evaluation:
    """What the problem returns at z for the current (lam, mu).

    f         objective
    g         (m,) constraint values, g >= 0 feasible
    merit     L_A(z; lam, mu)
    grad      (n,) gradient of L_A (= gradient of the Lagrangian with lam~)
    info      anything else the caller wants in the history (floats)
    """

    f: float
    g: np.ndarray
    merit: float
    grad: np.ndarray
    info: dict = field(default_factory=dict)


@dataclass(frozen=True)
class ALSettings:
    """Settings of :func:`run`. ``memory``: L-BFGS pairs; ``mu0``: first penalty;
    ``omega0``: first inner tolerance on the projected gradient of L_A."""

    max_iter: int = 50
    kkt_tol: float = 1e-4
    step_tol: float = 1e-6
    memory: int = 10
    mu0: float = 10.0
    mu_max: float = 1e8
    omega0: float = 1e-2
    inner_max: int = 25
    max_step: float = 0.25
    max_backtracks: int = 12
    armijo_c1: float = 1e-4


@dataclass
class ALState:
    """Everything the next iteration needs (the checkpoint)."""

    z: np.ndarray
    lam: np.ndarray
    mu: float
    omega: float
    iteration: int
    inner_iteration: int
    previous_violation: float
    small_steps: int
    lbfgs: object                        # optax ScaleByLBFGSState
    evaluation: Evaluation | None = None
    last_step: float = float("inf")
    status: str = "running"              # running | converged | max_iter | stalled | line_search
    evaluations: int = 0


def psi(g, lam, mu):
    """PHR term of one inequality (module docstring), numpy or jax."""
    xp = jnp if isinstance(g, jax.Array) else np
    return xp.where(g <= lam / mu, -lam * g + 0.5 * mu * g**2, -lam**2 / (2.0 * mu))


def multipliers(g, lam, mu):
    """lam~ = max(0, lam - mu g): the first-order multiplier estimate."""
    return np.maximum(0.0, np.asarray(lam) - mu * np.asarray(g))


def projected_gradient(z, grad, lower, upper):
    """z - P(z - grad) (zero at a bound where the gradient points out of the box)."""
    return z - np.clip(z - grad, lower, upper)


def kkt_residual(ev: Evaluation, state: ALState, lower, upper) -> dict:
    """The scaled KKT residual and its parts (module docstring)."""
    lam_t = multipliers(ev.g, state.lam, state.mu)
    stat = float(np.max(np.abs(projected_gradient(state.z, ev.grad, lower, upper)), initial=0.0))
    feas = float(np.max(np.maximum(0.0, -ev.g), initial=0.0))
    comp = float(np.max(np.abs(lam_t * np.minimum(ev.g, 1.0)), initial=0.0))
    scale = max(1.0, abs(ev.f))
    return dict(kkt=max(stat, feas, comp) / scale, stationarity=stat / scale,
                feasibility=feas, complementarity=comp / scale)


def _lbfgs(settings: ALSettings):
    return optax.scale_by_lbfgs(memory_size=settings.memory)


def initial_state(z0, n_constraints: int, settings: ALSettings) -> ALState:
    z0 = np.asarray(z0, float)
    return ALState(z=z0.copy(), lam=np.zeros(n_constraints), mu=float(settings.mu0),
                   omega=float(settings.omega0), iteration=0, inner_iteration=0,
                   previous_violation=float("inf"), small_steps=0,
                   lbfgs=_lbfgs(settings).init(jnp.asarray(z0)))


def _finite(ev: Evaluation) -> bool:
    return (np.isfinite(ev.f) and np.isfinite(ev.merit) and bool(np.all(np.isfinite(ev.g)))
            and bool(np.all(np.isfinite(ev.grad))))


def _evaluate(problem, z, state: ALState):
    try:
        ev = problem.evaluate(z, state.lam, state.mu)
    except Inadmissible:
        return None
    finally:
        state.evaluations += 1
    return ev if _finite(ev) else None


def _direction(state: ALState, ev: Evaluation, lower, upper, settings):
    """(d, new optax state): d = H g on the free variables (descent: z - a d)."""
    z, g = state.z, ev.grad
    active = ((z <= lower) & (g > 0.0)) | ((z >= upper) & (g < 0.0))
    g_free = np.where(active, 0.0, g)
    d, lb = _lbfgs(settings).update(jnp.asarray(g_free), state.lbfgs, jnp.asarray(z))
    d = np.where(active, 0.0, np.asarray(d))
    if not np.all(np.isfinite(d)) or float(d @ g_free) <= 0.0:
        lb = _lbfgs(settings).init(jnp.asarray(z))
        d, lb = _lbfgs(settings).update(jnp.asarray(g_free), lb, jnp.asarray(z))
        d = np.where(active, 0.0, np.asarray(d))
    return d, lb


def step(problem, state: ALState, lower, upper, settings: ALSettings) -> ALState:
    """One iteration: (evaluate at the start if needed), an L-BFGS step with the line search,
    then the outer update when the inner problem is solved. Mutates and returns ``state``."""
    if state.evaluation is None:
        ev = _evaluate(problem, state.z, state)
        if ev is None:
            raise Inadmissible("the starting design is not admissible")
        state.evaluation = ev
    ev = state.evaluation
    d, lb = _direction(state, ev, lower, upper, settings)
    scale = float(np.max(np.abs(d), initial=0.0))
    alpha = 1.0 if scale <= settings.max_step else settings.max_step / scale
    accepted = None
    for reset in (False, True):
        if reset:                           # steepest descent once more from an empty memory
            lb = _lbfgs(settings).init(jnp.asarray(state.z))
            d, lb = _direction(dataclasses.replace(state, lbfgs=lb), ev, lower, upper, settings)
            scale = float(np.max(np.abs(d), initial=0.0))
            alpha = 1.0 if scale <= settings.max_step else settings.max_step / scale
        for _ in range(settings.max_backtracks):
            z_new = np.clip(state.z - alpha * d, lower, upper)
            ev_new = _evaluate(problem, z_new, state)
            if ev_new is not None and ev_new.merit <= ev.merit + settings.armijo_c1 * float(
                    ev.grad @ (z_new - state.z)):
                accepted = (z_new, ev_new)
                break
            alpha *= 0.5
        if accepted is not None:
            break
    if accepted is None:
        state.status = "line_search"
        return state
    z_new, ev_new = accepted
    state.last_step = float(np.max(np.abs(z_new - state.z), initial=0.0))
    state.z, state.evaluation, state.lbfgs = z_new, ev_new, lb
    state.iteration += 1
    state.inner_iteration += 1
    state.small_steps = state.small_steps + 1 if state.last_step < settings.step_tol else 0
    res = kkt_residual(ev_new, state, lower, upper)
    if res["kkt"] < settings.kkt_tol:
        state.status = "converged"
        return state
    pg = float(np.max(np.abs(projected_gradient(state.z, ev_new.grad, lower, upper)),
                      initial=0.0))
    if pg <= state.omega or state.inner_iteration >= settings.inner_max:
        _outer_update(problem, state, settings)
    if state.small_steps >= 2:
        state.status = "stalled"
    elif state.iteration >= settings.max_iter:
        state.status = "max_iter"
    return state


def _outer_update(problem, state: ALState, settings: ALSettings) -> None:
    ev = state.evaluation
    violation = float(np.max(np.maximum(0.0, -ev.g), initial=0.0))
    state.lam = multipliers(ev.g, state.lam, state.mu)
    if violation > 0.25 * state.previous_violation:
        state.mu = min(10.0 * state.mu, settings.mu_max)
    state.previous_violation = violation
    state.omega = max(0.1 * state.omega, 0.1 * settings.kkt_tol)
    state.inner_iteration = 0
    state.lbfgs = _lbfgs(settings).init(jnp.asarray(state.z))
    state.evaluation = None                 # L_A changed: re-evaluate at z
    ev = _evaluate(problem, state.z, state)
    if ev is None:
        raise Inadmissible("an accepted design became inadmissible on re-evaluation")
    state.evaluation = ev


def run(problem, z0, lower, upper, settings: ALSettings, *, state: ALState | None = None,
        callback=None, should_stop=None) -> ALState:
    """Iterate from ``z0`` (or resume ``state``) until a stopping rule holds. ``callback(state)``
    after every iteration (progress, checkpoint); ``should_stop()`` -> True ends the run at
    the next iteration boundary (Ctrl-C), status "interrupted"."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    if state is None:
        z0 = np.asarray(z0, float)
        if np.any(z0 < lower) or np.any(z0 > upper):
            raise ValueError("the start lies outside the bounds")
        state = initial_state(z0, problem.n_constraints, settings)
    if state.status in ("max_iter", "interrupted"):
        state.status = "running"
    while state.status == "running":
        if state.iteration >= settings.max_iter:
            state.status = "max_iter"
            break
        step(problem, state, lower, upper, settings)
        if callback is not None:
            callback(state)
        if state.status == "running" and should_stop is not None and should_stop():
            state.status = "interrupted"
    return state


# ---- checkpoint form ------------------------------------------------------------------------

_SCALARS = ("mu", "omega", "iteration", "inner_iteration", "previous_violation", "small_steps",
            "last_step", "evaluations")


def state_to_arrays(state: ALState) -> tuple[dict, dict]:
    """(arrays for np.savez, json-able scalars) of a state; exact (float64 bits kept)."""
    arrays = {"z": state.z, "lam": state.lam}
    for k, leaf in enumerate(jax.tree_util.tree_leaves(state.lbfgs)):
        arrays[f"lbfgs_{k}"] = np.asarray(leaf)
    ev = state.evaluation
    if ev is not None:
        arrays.update(ev_g=ev.g, ev_grad=ev.grad, ev_f=np.array(ev.f),
                      ev_merit=np.array(ev.merit))
    meta = {k: getattr(state, k) for k in _SCALARS}
    meta["status"] = state.status
    meta["has_evaluation"] = ev is not None
    meta["evaluation_info"] = {} if ev is None else {k: float(v) for k, v in ev.info.items()}
    return arrays, meta


def state_from_arrays(arrays, meta: dict, settings: ALSettings) -> ALState:
    """Inverse of :func:`state_to_arrays`."""
    z = np.asarray(arrays["z"], float)
    template = _lbfgs(settings).init(jnp.asarray(z))
    leaves, tree = jax.tree_util.tree_flatten(template)
    new_leaves = [jnp.asarray(np.asarray(arrays[f"lbfgs_{k}"]), dtype=leaf.dtype)
                  for k, leaf in enumerate(leaves)]
    ev = None
    if meta.get("has_evaluation"):
        ev = Evaluation(f=float(arrays["ev_f"]), g=np.asarray(arrays["ev_g"], float),
                        merit=float(arrays["ev_merit"]), grad=np.asarray(arrays["ev_grad"], float),
                        info=dict(meta.get("evaluation_info", {})))
    kw = {k: meta[k] for k in _SCALARS}
    for k in ("iteration", "inner_iteration", "small_steps", "evaluations"):
        kw[k] = int(kw[k])
    for k in ("mu", "omega", "previous_violation", "last_step"):
        kw[k] = float(kw[k])
    return ALState(z=z, lam=np.asarray(arrays["lam"], float),
                   lbfgs=jax.tree_util.tree_unflatten(tree, new_leaves), evaluation=ev,
                   status=meta["status"], **kw)


__all__ = ["ALSettings", "ALState", "Evaluation", "Inadmissible", "initial_state",
           "kkt_residual", "multipliers", "psi", "run", "state_from_arrays",
           "state_to_arrays", "step"]
