"""Hull geometry: a Myring-type body of revolution (forebody - parallel middle body - afterbody).

Profile (Myring 1976, "A theoretical study of body drag in subcritical axisymmetric flow",
Aeronautical Quarterly 27), x from the nose, nose length a, parallel length b = L - a - c,
tail length c, radius R = D/2, nose index n, tail semi-angle theta at the tail end:

* nose, 0 <= x <= a:        ``r = R [1 - ((x - a)/a)^2]^(1/n)``  (n = 2: an ellipse)
* parallel, a <= x <= a+b:  ``r = R``
* tail, s = (x - a - b)/c:  ``r = R - (3R - c tan(theta)) s^2 + (2R - c tan(theta)) s^3``
  (closed at the end with slope -tan(theta); monotone for c tan(theta) <= 3R).

Wetted area ``S = int 2 pi r sqrt(1 + r'^2) dx`` and volume ``V = int pi r^2 dx`` are integrated
by Gauss-Legendre quadrature, with the nose mapped by x = a (1 - cos(phi)) (so r = R sin(phi)^(2/n)
and the infinite slope at the nose tip becomes a smooth integrand). The same nodes carry the
sectional-area increments ``dA = 2 pi r dr`` used by the wave-resistance source line
(:mod:`diffprop.hull.wave`). All body parameters are pytree leaves: S, V and everything built on
them are differentiable in L, D, a, c, n, theta.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from diffprop._pytree import pytree_dataclass

NOSE_NODES = 64
TAIL_NODES = 64
_GL_NOSE = np.polynomial.legendre.leggauss(NOSE_NODES)
_GL_TAIL = np.polynomial.legendre.leggauss(TAIL_NODES)
NOSE_INDEX_RANGE = (1.0, 4.0)


@pytree_dataclass
class Body:
    """Myring body of revolution (see module docstring). Lengths in m, angle in rad."""

    length_m: jnp.ndarray
    diameter_m: jnp.ndarray
    nose_length_m: jnp.ndarray
    tail_length_m: jnp.ndarray
    nose_index: jnp.ndarray
    tail_angle_rad: jnp.ndarray

    @property
    def parallel_length_m(self):
        return self.length_m - self.nose_length_m - self.tail_length_m

    @property
    def length_diameter_ratio(self):
        return self.length_m / self.diameter_m


def myring_body(length_m, diameter_m, nose_length_m=None, tail_length_m=None, nose_index=2.0,
                tail_angle_deg=20.0) -> Body:
    """A :class:`Body`; nose and tail lengths default to 0.2 L and 0.3 L."""
    length = jnp.asarray(length_m, dtype=float)
    nose = 0.2 * length if nose_length_m is None else jnp.asarray(nose_length_m, dtype=float)
    tail = 0.3 * length if tail_length_m is None else jnp.asarray(tail_length_m, dtype=float)
    return Body(length_m=length, diameter_m=jnp.asarray(diameter_m, dtype=float),
                nose_length_m=nose, tail_length_m=tail,
                nose_index=jnp.asarray(nose_index, dtype=float),
                tail_angle_rad=jnp.deg2rad(jnp.asarray(tail_angle_deg, dtype=float)))


def _nose_nodes(body: Body):
    """Nose quadrature in phi in (0, pi/2): x, r, dx/dphi, dr/dphi, weights."""
    t, w = _GL_NOSE
    phi = 0.25 * jnp.pi * (jnp.asarray(t) + 1.0)
    w_phi = 0.25 * jnp.pi * jnp.asarray(w)
    a = body.nose_length_m
    radius = 0.5 * body.diameter_m
    sin_phi, cos_phi = jnp.sin(phi), jnp.cos(phi)          # sin_phi > 0 at every node
    power = 2.0 / body.nose_index
    x = a * (1.0 - cos_phi)
    r = radius * sin_phi**power
    dx = a * sin_phi
    dr = radius * power * sin_phi ** (power - 1.0) * cos_phi
    return x, r, dx, dr, w_phi


def _tail_nodes(body: Body):
    """Tail quadrature in s in (0, 1): x, r, dx/ds, dr/ds, weights."""
    t, w = _GL_TAIL
    s = 0.5 * (jnp.asarray(t) + 1.0)
    w_s = 0.5 * jnp.asarray(w)
    c = body.tail_length_m
    radius = 0.5 * body.diameter_m
    ct = c * jnp.tan(body.tail_angle_rad)
    x = body.length_m - c + c * s
    r = radius - (3.0 * radius - ct) * s**2 + (2.0 * radius - ct) * s**3
    dr = -2.0 * (3.0 * radius - ct) * s + 3.0 * (2.0 * radius - ct) * s**2
    dx = c * jnp.ones_like(s)
    return x, r, dx, dr, w_s


def body_radius(body: Body, x_m):
    """Radius r(x) of the profile, m (x from the nose; 0 outside 0..L)."""
    x = jnp.asarray(x_m, dtype=float)
    a, c, L = body.nose_length_m, body.tail_length_m, body.length_m
    radius = 0.5 * body.diameter_m
    xi = jnp.clip((x - a) / a, -1.0, 0.0)
    base = jnp.clip(1.0 - xi**2, 0.0, 1.0)
    base_safe = jnp.where(base > 0.0, base, 1.0)
    nose = jnp.where(base > 0.0, radius * base_safe ** (1.0 / body.nose_index), 0.0)
    s = jnp.clip((x - (L - c)) / c, 0.0, 1.0)
    ct = c * jnp.tan(body.tail_angle_rad)
    tail = radius - (3.0 * radius - ct) * s**2 + (2.0 * radius - ct) * s**3
    r = jnp.where(x < a, nose, jnp.where(x > L - c, tail, radius))
    return jnp.where((x < 0.0) | (x > L), 0.0, r)


def wetted_area(body: Body):
    """``S = int 2 pi r ds`` over the profile, m^2."""
    xn, rn, dxn, drn, wn = _nose_nodes(body)
    xt, rt, dxt, drt, wt = _tail_nodes(body)
    nose = jnp.sum(wn * 2.0 * jnp.pi * rn * jnp.sqrt(dxn**2 + drn**2))
    tail = jnp.sum(wt * 2.0 * jnp.pi * rt * jnp.sqrt(dxt**2 + drt**2))
    parallel = jnp.pi * body.diameter_m * body.parallel_length_m
    return nose + parallel + tail


def volume(body: Body):
    """``V = int pi r^2 dx``, m^3."""
    _, rn, dxn, _, wn = _nose_nodes(body)
    _, rt, dxt, _, wt = _tail_nodes(body)
    parallel = 0.25 * jnp.pi * body.diameter_m**2 * body.parallel_length_m
    return jnp.sum(wn * jnp.pi * rn**2 * dxn) + parallel + jnp.sum(wt * jnp.pi * rt**2 * dxt)


def prismatic_coefficient(body: Body):
    """``Cp = V / (pi D^2 / 4 * L)``."""
    return volume(body) / (0.25 * jnp.pi * body.diameter_m**2 * body.length_m)


def sectional_area_increments(body: Body):
    """Quadrature of the sectional-area slope: nodes ``x`` (m from the nose) and increments
    ``dA = (dA/dx) dx = 2 pi r (dr/dq) w_q`` (m^2) such that ``int f(x) A'(x) dx ~ sum f(x) dA``.
    The parallel middle body has A' = 0 and contributes nothing."""
    xn, rn, _, drn, wn = _nose_nodes(body)
    xt, rt, _, drt, wt = _tail_nodes(body)
    x = jnp.concatenate([xn, xt])
    d_area = jnp.concatenate([2.0 * jnp.pi * rn * drn * wn, 2.0 * jnp.pi * rt * drt * wt])
    return x, d_area
