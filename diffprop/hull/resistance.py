"""Total resistance of the hull in one condition: one entry point, :func:`resistance`.

Estimate (ITTC 1978 form-factor method for the viscous part, paper eq. 1 ``CT = CW + CF (1+k)``):

    CT = CF (1 + k) + CA + C_app + CW,     RT = CT * 1/2 rho V^2 S,     PE = RT V

* CF: ITTC-1957 line at the physical ``Rn = V L / nu`` (:mod:`diffprop.hull.friction`);
* k: Hoerner's body-of-revolution form factor or a given number
  (:mod:`diffprop.hull.form_factor`);
* CA: correlation allowance; C_app: appendage drag on the hull's S
  (:mod:`diffprop.hull.appendages`);
* CW: 0 deeply submerged; near the surface (a condition with an axis depth) Havelock's
  source-line wave resistance (:mod:`diffprop.hull.wave`), or a given CW(Fn) curve.

Given: a tabulated RT(V) (:mod:`diffprop.hull.given`) replaces the estimate; CT and PE follow
from it, CF and Rn are NaN (they are not known for a given curve).

Everything is pure JAX: ``jax.grad`` of ``total_resistance_N`` with respect to length,
diameter, speed, temperature or any other leaf works. The concrete-value checks (speed > 0,
depth within the validity of the wave estimate, speed inside a given table) raise
:class:`~diffprop.errors.CaseError`; under ``jit``/``grad`` tracing they are skipped, so check
your inputs once outside the traced function (:func:`check_condition`).
"""

from __future__ import annotations

import math
from functools import partial

import jax
import jax.numpy as jnp

from diffprop._pytree import pytree_dataclass, static_field
from diffprop.errors import CaseError
from diffprop.fluid.constants import GRAVITY_M_S2, KNOT_M_S
from diffprop.fluid.water import Water
from diffprop.hull.appendages import appendage_drag_area
from diffprop.hull.friction import froude_number, ittc57_friction_coefficient, reynolds_number
from diffprop.hull.given import GivenCurve, check_within, evaluate
from diffprop.hull.hull import Hull, hull_form_factor, hull_wetted_area
from diffprop.hull.wave import body_wave_resistance, check_wave_depth

SOURCES = ("auto", "estimate", "given")


@pytree_dataclass
class Condition:
    """An operating condition for resistance.

    speed_m_s               design speed (or None)
    axis_depth_m            hull-axis depth below the free surface; None = deeply submerged
    given_resistance        RT(V) curve, x = speed in m/s, y = RT in N (or None)
    given_wave_coefficient  CW(Fn) curve used instead of the Havelock estimate (or None)
    """

    speed_m_s: jnp.ndarray | None = None
    axis_depth_m: jnp.ndarray | None = None
    given_resistance: GivenCurve | None = None
    given_wave_coefficient: GivenCurve | None = None
    name: str = static_field(default="submerged")

    @property
    def near_surface(self) -> bool:
        return self.axis_depth_m is not None


@pytree_dataclass
class ResistanceResult:
    """Resistance at the speeds asked for (all leaves have the speed's shape).
    For ``source == "given"`` the Rn, CF, k and CW leaves are NaN."""

    speed_m_s: jnp.ndarray
    froude_number: jnp.ndarray
    reynolds_number: jnp.ndarray
    friction_coefficient: jnp.ndarray
    form_factor: jnp.ndarray
    correlation_allowance: jnp.ndarray
    appendage_coefficient: jnp.ndarray
    wave_coefficient: jnp.ndarray
    total_coefficient: jnp.ndarray
    wetted_area_m2: jnp.ndarray
    total_resistance_N: jnp.ndarray
    effective_power_W: jnp.ndarray
    source: str = static_field(default="estimate")
    condition: str = static_field(default="submerged")

    @property
    def speed_kn(self):
        return self.speed_m_s / KNOT_M_S

    @property
    def RT_kN(self):
        return self.total_resistance_N * 1e-3

    @property
    def PE_kW(self):
        return self.effective_power_W * 1e-3


def _concrete(x) -> float | None:
    """A float if ``x`` is concrete, None under tracing."""
    if x is None or isinstance(x, jax.core.Tracer):
        return None
    try:
        return x
    except Exception:  # pragma: no cover
        return None


def check_condition(hull: Hull, condition: Condition | None, speed_m_s, source: str) -> None:
    """The checks :func:`resistance` makes on concrete inputs (one-line CaseError)."""
    if source not in SOURCES:
        raise CaseError(f"resistance source {source!r} must be one of {', '.join(SOURCES)}")
    name = condition.name if condition is not None else "condition"
    speed = _concrete(speed_m_s)
    if speed is not None:
        import numpy as np

        for v in np.atleast_1d(np.asarray(speed, dtype=float)):
            if not math.isfinite(v) or v <= 0.0:
                raise CaseError(f"[conditions.{name}] speed = {v / KNOT_M_S:g} kn "
                                "(allowed: a finite speed > 0)")
    given = _use_given(condition, source)
    if given:
        if speed is not None:
            check_within(condition.given_resistance, speed)
        return
    if condition is not None and condition.near_surface \
            and condition.given_wave_coefficient is None:
        depth = _concrete(condition.axis_depth_m)
        diameter = _concrete(hull.body.diameter_m)
        if depth is not None and diameter is not None:
            check_wave_depth(diameter, depth, where=f"[conditions.{name}] axis_depth_m")


def _use_given(condition: Condition | None, source: str) -> bool:
    has = condition is not None and condition.given_resistance is not None
    if source == "given" and not has:
        name = condition.name if condition is not None else "condition"
        raise CaseError(f"[conditions.{name}] has no given resistance curve "
                        "([conditions.NAME.resistance] table = ...)")
    return source == "given" or (source == "auto" and has)


def resistance(hull: Hull, water: Water, speed_m_s, condition: Condition | None = None, *,
               source: str = "auto", gravity_m_s2: float = GRAVITY_M_S2) -> ResistanceResult:
    """Resistance of ``hull`` in ``water`` at ``speed_m_s`` (scalar or array) in ``condition``.

    ``source``: ``"estimate"`` (always the estimate), ``"given"`` (the condition's RT(V) curve)
    or ``"auto"`` (the given curve where the condition has one, else the estimate).
    """
    check_condition(hull, condition, speed_m_s, source)
    name = condition.name if condition is not None else "submerged"
    speed = jnp.asarray(speed_m_s, dtype=float)
    rho = water.density_kg_m3
    length = hull.body.length_m
    area = hull_wetted_area(hull)
    dynamic_pressure = 0.5 * rho * speed**2
    fn = froude_number(speed, length, gravity_m_s2)
    nan = jnp.full_like(speed, jnp.nan)

    if _use_given(condition, source):
        rt = evaluate(condition.given_resistance, speed)
        ct = rt / (dynamic_pressure * area)
        return ResistanceResult(
            speed_m_s=speed, froude_number=fn, reynolds_number=nan, friction_coefficient=nan,
            form_factor=nan, correlation_allowance=nan, appendage_coefficient=nan,
            wave_coefficient=nan, total_coefficient=ct, wetted_area_m2=area + 0.0 * speed,
            total_resistance_N=rt, effective_power_W=rt * speed, source="given", condition=name)

    return _estimate(hull, water, speed, condition, name, gravity_m_s2)


@partial(jax.jit, static_argnames=("name", "gravity_m_s2"))
def _estimate(hull: Hull, water: Water, speed, condition: Condition | None, name: str,
              gravity_m_s2: float) -> ResistanceResult:
    """The estimate (jit-compiled once per pytree structure and speed shape)."""
    rho, nu = water.density_kg_m3, water.kinematic_viscosity_m2_s
    length = hull.body.length_m
    area = hull_wetted_area(hull)
    dynamic_pressure = 0.5 * rho * speed**2
    fn = froude_number(speed, length, gravity_m_s2)
    rn = reynolds_number(speed, length, nu)
    cf = ittc57_friction_coefficient(rn)
    k = hull_form_factor(hull)
    ca = hull.correlation_allowance
    c_app = appendage_drag_area(hull.appendages, speed, nu) / area
    if condition is None or not condition.near_surface:
        cw = jnp.zeros_like(speed)
    elif condition.given_wave_coefficient is not None:
        cw = evaluate(condition.given_wave_coefficient, fn)
    else:
        depth = condition.axis_depth_m

        def one(v):
            return body_wave_resistance(hull.body, rho, v, depth, gravity_m_s2)

        rw = jax.vmap(one)(speed.reshape(-1)).reshape(speed.shape)
        cw = rw / (dynamic_pressure * area)
    ct = cf * (1.0 + k) + ca + c_app + cw
    rt = ct * dynamic_pressure * area
    return ResistanceResult(
        speed_m_s=speed, froude_number=fn, reynolds_number=rn, friction_coefficient=cf,
        form_factor=k + 0.0 * speed, correlation_allowance=ca + 0.0 * speed,
        appendage_coefficient=c_app, wave_coefficient=cw, total_coefficient=ct,
        wetted_area_m2=area + 0.0 * speed, total_resistance_N=rt,
        effective_power_W=rt * speed, source="estimate", condition=name)
