"""Powering (issue 28 item 6): the root finds, the efficiency bookkeeping, and the implicit
derivative of the shaft speed through the root find.

The CLI (exact columns, --force, the uniform-inflow identities on a real row) is in
tests/test_cli_power.py.
"""

from __future__ import annotations

import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from diffprop._pytree import pytree_dataclass, replace
from diffprop.bem import openwater as ow
from diffprop.design import bounds, make_design_space
from diffprop.design.evaluate import open_water_function
from diffprop.geometry.mesh import MeshOptions
from diffprop.io.case import load_case
from diffprop.io.propeller import load_propeller
from diffprop.powering.bookkeeping import powering_point, required_thrust
from diffprop.powering.function import powering_function
from diffprop.powering.root import ROOT_RTOL, SecantSettings, bracketed_root, implicit_root


# ---- the concrete root find --------------------------------------------------------------------
@pytest.mark.parametrize("guess", [0.5, 0.97, 1.3, 3.0])
def test_bracketed_root_meets_the_residual_tolerance(guess):
    """T ~ n^2.5 (KT rising as J falls) from guesses on both sides, near and far: the returned
    point's relative residual is below 1e-10 (the issue's criterion), flagged converged."""
    calls = []

    def f(n):
        calls.append(n)
        return (n / 1.7) ** 2.5 * (1.0 + 0.1 * np.sin(n)) / (1.0 + 0.1 * np.sin(1.7)) - 1.0, n

    res = bracketed_root(f, guess * 1.7, lambda x0, f0: x0 * (1.0 - f0 / (2.5 * (1.0 + f0))))
    assert res.converged
    assert abs(res.residual) < ROOT_RTOL
    assert abs(res.x - 1.7) < 1e-9
    assert res.evaluations == len(calls) < 25
    assert res.value == res.x


def test_bracketed_root_reports_failure():
    """A residual with no root (always positive) is not converged, and says so."""
    res = bracketed_root(lambda x: (1.0 + x * x, None), 1.0, 1.1, max_evaluations=12)
    assert not res.converged
    assert res.evaluations <= 12


def test_implicit_root_derivative_analytic():
    """x*(a, b) of F = x^3 / a - b = 0 is (a b)^(1/3): the traced secant meets 1e-10 and the
    implicit derivative matches the closed form to 1e-9 (both are exact up to the root's
    1e-10 residual)."""
    def residual(theta, data, x):
        a, b = theta
        return x**3 / (a * data["scale"]) - b

    data = {"scale": jnp.asarray(1.0), "ints": jnp.arange(3)}     # not differentiated

    def root(theta):
        x, f, k = implicit_root(residual, theta, data, 1.0, 3.0, SecantSettings())
        return x, (f, k)

    a, b = 2.0, 3.5
    (x, (f, k)) = root((a, b))
    assert abs(float(f)) < 1e-10
    assert abs(float(x) - (a * b) ** (1 / 3)) < 1e-9
    grad = jax.grad(lambda th: root(th)[0])((a, b))
    exact = (a * b) ** (1 / 3) / 3.0
    assert abs(float(grad[0]) - exact / a) < 1e-9
    assert abs(float(grad[1]) - exact / b) < 1e-9
    # jit with the data as an argument
    g2 = jax.jit(jax.grad(lambda th, d: implicit_root(residual, th, d, 1.0, 3.0)[0]))((a, b), data)
    assert abs(float(g2[0]) - exact / a) < 1e-9


# ---- bookkeeping -------------------------------------------------------------------------------
def test_bookkeeping_identities_hold():
    """At a root (T = R_T / (1 - t)) with J_T != J: eta_B = eta_O eta_R, eta_D = eta_H eta_B,
    PD = PE / eta_D, PB = PD / eta_M, PD = 2 pi n Q, to rounding (1e-12), and the ITTC KQ
    ratio differs from eta_R by exactly J / J_T (eta_O consistent with KT_ow(J_T) = KT)."""
    rt, t, w, vs, n, d, rho = 8770.0, 0.15, 0.35, 4.1156, 3.9, 1.455, 1026.0
    thrust = float(required_thrust(rt, t))
    q, j_t, kq_ow = 1900.0, 0.41, 0.0142
    # the open-water point of the thrust identity: KT_ow(J_T) = KT behind
    eta_o = j_t * thrust / (rho * n**2 * d**4) / (2 * np.pi * kq_ow)
    p = powering_point(speed_m_s=vs, resistance_N=rt, thrust_deduction=t, wake_fraction=w,
                       eta_M=0.885, diameter_m=d, density_kg_m3=rho, shaft_speed_rps=n,
                       thrust_N=thrust, torque_Nm=q, thrust_identity_advance_ratio=j_t,
                       open_water_efficiency=eta_o, open_water_torque_coefficient=kq_ow)
    f = {k: float(v) for k, v in p.__dict__.items()}
    close = lambda a, b: abs(a / b - 1.0) < 1e-12
    assert close(f["eta_B"], f["eta_O"] * f["eta_R"])
    assert close(f["eta_D"], f["eta_H"] * f["eta_B"])
    assert close(f["delivered_power_W"], f["effective_power_W"] / f["eta_D"])
    assert close(f["brake_power_W"], f["delivered_power_W"] / 0.885)
    assert close(f["delivered_power_W"], 2 * np.pi * n * q)
    assert close(f["eta_H"], 0.85 / 0.65)
    j = vs * (1 - w) / (n * d)
    assert close(f["advance_ratio"], j)
    assert close(f["eta_R"], f["torque_ratio"] * j / j_t)
    assert close(1.0 - f["taylor_wake_fraction"], j_t * n * d / vs)
    assert close(f["thrust_coefficient"], thrust / (rho * n**2 * d**4))


# ---- the implicit derivative through the panel solve --------------------------------------------
MESH = MeshOptions(chordwise_panels=8, radial_panels=8, wake_panels=16, wake_length_D=2.0,
                   hub_upstream_panels=4,
                   hub_downstream_panels=4, hub_circumferential_panels=4)


@pytree_dataclass
class UniformBehind:
    """Stand-in behind-hull model: open water in the uniform inflow V_A (the differentiable
    open-water function at J = V_A / (n D), its friction at n)."""

    f: object
    advance_speed_m_s: jax.Array
    diameter_m: jax.Array

    def __call__(self, x, shaft_speed_rps):
        n, d = shaft_speed_rps, self.diameter_m
        g = replace(self.f, advance_ratio=self.advance_speed_m_s / (n * d),
                    conditions=replace(self.f.conditions, shaft_speed_rps=n))
        out = g(x)
        rho = self.f.conditions.density_kg_m3
        return dict(thrust_N=out["KT"] * rho * n**2 * d**4,
                    torque_Nm=out["KQ"] * rho * n**2 * d**5, eta=out["eta"])


@pytest.mark.slow
def test_shaft_speed_and_delivered_power_gradients_match_finite_differences():
    """(slow: about 4.5 min of CPU, nearly all compiling the reverse pass through the secant
    and the panel solve; the implicit-derivative mechanics are checked cheaply by
    test_implicit_root_derivative_analytic.) dn*/dx and dPD/dx through the shaft-speed root
    (implicit function theorem, one reverse pass of the thrust residual) against central
    differences of the re-solved root, along a random direction at a random admissible
    design of HSP-5 (8 x 8 panels, undisturbed wake pitch, full-scale friction at n: the
    Reynolds number moves with n).

    Tolerance 1e-4 relative: the FD step h = 1e-3 (of the bounds' span) gives an O(h^2)
    truncation error of about 1e-6 of the derivative, and each re-solved root carries at most
    its 1e-10 thrust residual, i.e. n to ~4e-11 relative, 4e-8 after dividing by 2h."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prop = load_propeller(load_case("hsp5"))
    space = make_design_space(prop, ("pitch", "chord"), control_points=2)
    lo, hi = bounds(space)
    rng = np.random.default_rng(28)
    x = jnp.asarray(lo + (hi - lo) * rng.uniform(0.4, 0.6, lo.size))
    cond = ow.OpenWaterConditions(shaft_speed_rps=4.0, density_kg_m3=1026.0,
                                  kinematic_viscosity=1.19e-6)
    settings = ow.SolverSettings(wake_pitch="undisturbed")
    d, va, n_ref = float(prop.diameter_m), 2.675, 4.0
    f = open_water_function(space, va / (n_ref * d), mesh_options=MESH, conditions=cond,
                            settings=settings, x_ref=x)
    behind = UniformBehind(f, jnp.asarray(va), jnp.asarray(d))
    # the required thrust of the reference design at 4 rps, so the root is near n_ref
    t_req = float(behind(x, jnp.asarray(n_ref))["thrust_N"]) * 1.02
    g = powering_function(behind, speed_m_s=va / 0.65, resistance_N=t_req * 0.85,
                          thrust_deduction=0.15, wake_fraction=0.35, eta_M=0.885,
                          diameter_m=d, density_kg_m3=1026.0, shaft_speed_ref=n_ref)
    out = g(x)
    assert bool(out["root_converged"])
    assert abs(float(out["thrust_residual"])) < 1e-10
    assert abs(float(out["thrust_N"]) / t_req - 1.0) < 1e-10
    assert abs(float(out["PD_W"]) / (float(out["PE_W"]) / float(out["eta_D"])) - 1) < 1e-9

    def both(x):
        o = g(x)
        return jnp.stack([o["shaft_speed_rps"], o["PD_W"]])

    jac = np.asarray(jax.jacrev(both)(x))
    assert np.all(np.isfinite(jac))
    u = rng.normal(size=lo.size)
    v = jnp.asarray(u / np.linalg.norm(u) * (hi - lo))
    h = 1e-3
    fd = (np.asarray(both(x + h * v)) - np.asarray(both(x - h * v))) / (2 * h)
    ad = jac @ np.asarray(v)
    assert np.all(np.abs(ad / fd - 1.0) < 1e-4), (ad, fd)
