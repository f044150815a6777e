"""The differentiable powering point: design vector x -> shaft speed, delivered power, eta_B, ...

    g = powering_function(behind, speed_m_s=..., resistance_N=..., thrust_deduction=0.15,
                          wake_fraction=0.35, eta_M=0.885, shaft_speed_ref=n_ref)
    out = g(x)                               # dict, traced
    jax.grad(lambda x: g(x)["PD_W"])(x)      # through the shaft-speed root, implicitly

``behind`` is a pytree callable ``behind(x, shaft_speed_rps=n) -> dict`` with at least
``thrust_N`` and ``torque_Nm`` (the key-blade solve in the circumferential-mean wake,
``diffprop.design.evaluate.behind_function``; any model of the same form, e.g. open water in a
uniform V_A, serves). The shaft speed is the root n*(x) of

    F(x, n) = T_behind(x, n) / T_req - 1 = 0,      T_req = R_T / (1 - t),

found by a traced secant iteration to |F| < 1e-10 and differentiated by the implicit function
theorem, dn*/dx = -(dF/dx) / (dF/dn) (``diffprop.powering.root.implicit_root``; never by
unrolling the iteration). The outputs are then evaluated at (x, n*(x)), so their gradients
carry both the direct dependence on x and the one through n*. Definitions of the
efficiencies: :mod:`diffprop.powering.bookkeeping` (eta_B = T V_A / (2 pi n Q) with
V_A = V_S (1 - w); PD = 2 pi n Q; eta_D = eta_H eta_B = PE / PD at the root). The thrust
identity (J_T, eta_O, eta_R) needs an open-water root and is left to the concrete driver.

J here is V_S (1 - w) / (n D), the case's w; ``behind/J`` is the behind model's own mean
(``bem.kinematics.mean_axial_speed`` of the pchip inflow), which differs from it by the
interpolation of the wake's circumferential mean (7e-5 relative for the cruciform wake).
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp

from diffprop._pytree import pytree_dataclass, static_field
from diffprop.powering.bookkeeping import advance_speed, required_thrust
from diffprop.powering.root import SecantSettings, implicit_root


def _thrust_residual(theta, behind, n):
    """F = T(x, n) / T_req - 1 with theta = (x, T_req)."""
    x, t_req = theta
    return behind(x, shaft_speed_rps=n)["thrust_N"] / t_req - 1.0


@pytree_dataclass
class PoweringFunction:
    """The pure function x -> dict of one powering condition at one speed (a pytree: pass it
    to an outer ``jax.jit`` as an argument, like ``design.evaluate.OpenWaterFunction``).

    behind              the behind-hull model, ``behind(x, shaft_speed_rps=n) -> dict``
    speed_m_s           V_S
    resistance_N        R_T at V_S
    thrust_deduction    t;  wake_fraction: w;  eta_M: eta_shaft eta_gearbox eta_other
    diameter_m          D;  density_kg_m3: rho (for KT, KQ)
    shaft_speed_ref     starting point of the secant (the concrete reference root)
    slope_ref           dF/dn there (per rps), the secant's first slope
    """

    behind: object
    speed_m_s: jax.Array
    resistance_N: jax.Array
    thrust_deduction: jax.Array
    wake_fraction: jax.Array
    eta_M: jax.Array
    diameter_m: jax.Array
    density_kg_m3: jax.Array
    shaft_speed_ref: jax.Array
    slope_ref: jax.Array
    secant: SecantSettings = static_field(default=SecantSettings())

    def __call__(self, x):
        """shaft_speed_rps, rpm, thrust_N, torque_Nm, KT, KQ, J, eta_B, eta_H, eta_D, PE_W,
        PD_W, PB_W, thrust_residual (F at the root), root_iterations, root_converged
        (|F| < 1e-10), and every output of ``behind`` at (x, n*) under ``behind/<key>``."""
        return _evaluate(self, jnp.asarray(x, float))


@partial(jax.jit)
def _evaluate(g: PoweringFunction, x):
    t_req = required_thrust(g.resistance_N, g.thrust_deduction)
    n, residual, iterations = implicit_root(_thrust_residual, (x, t_req), g.behind,
                                            jax.lax.stop_gradient(g.shaft_speed_ref),
                                            jax.lax.stop_gradient(g.slope_ref), g.secant)
    out = g.behind(x, shaft_speed_rps=n)
    thrust, torque = out["thrust_N"], out["torque_Nm"]
    d, rho = g.diameter_m, g.density_kg_m3
    va = advance_speed(g.speed_m_s, g.wake_fraction)
    pd = 2.0 * jnp.pi * n * torque
    eta_b = thrust * va / pd
    eta_h = (1.0 - g.thrust_deduction) / (1.0 - g.wake_fraction)
    result = dict(
        shaft_speed_rps=n, rpm=60.0 * n, thrust_N=thrust, torque_Nm=torque,
        KT=thrust / (rho * n**2 * d**4), KQ=torque / (rho * n**2 * d**5), J=va / (n * d),
        eta_B=eta_b, eta_H=eta_h, eta_D=eta_h * eta_b, PE_W=g.resistance_N * g.speed_m_s,
        PD_W=pd, PB_W=pd / g.eta_M, thrust_residual=residual, root_iterations=iterations,
        root_converged=jnp.abs(residual) < g.secant.rtol)
    result.update({f"behind/{k}": v for k, v in out.items()})
    return result


def powering_function(behind, *, speed_m_s, resistance_N, thrust_deduction, wake_fraction,
                      eta_M, diameter_m, density_kg_m3, shaft_speed_ref, slope_ref=None,
                      secant: SecantSettings | None = None) -> PoweringFunction:
    """A :class:`PoweringFunction`. ``shaft_speed_ref``: the root at the reference design (from
    the concrete driver, ``powering.table.solve_row``, or a guess); ``slope_ref``: dF/dn there
    (default 2.5 / n_ref, i.e. T ~ n^2.5)."""
    n_ref = float(shaft_speed_ref)
    slope = 2.5 / n_ref if slope_ref is None else float(slope_ref)
    f = lambda v: jnp.asarray(float(v))
    return PoweringFunction(
        behind=behind, speed_m_s=f(speed_m_s), resistance_N=f(resistance_N),
        thrust_deduction=f(thrust_deduction), wake_fraction=f(wake_fraction), eta_M=f(eta_M),
        diameter_m=f(diameter_m), density_kg_m3=f(density_kg_m3), shaft_speed_ref=f(n_ref),
        slope_ref=f(slope), secant=secant or SecantSettings())


def slope_from_history(history) -> float | None:
    """dF/dn from the last two evaluations (n, F) of a concrete shaft-speed root
    (``RootResult.history``), or None."""
    if len(history) < 2:
        return None
    (na, fa), (nb, fb) = history[-2:]
    if na == nb or fa == fb:
        return None
    return (fb - fa) / (nb - na)


__all__ = ["PoweringFunction", "powering_function", "slope_from_history"]
