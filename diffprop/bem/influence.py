"""Influence coefficients of constant-strength source and doublet quadrilateral panels.

Definitions (no 4 pi factors; the solver owns all signs and constants). For a flat
quadrilateral panel P with corners c0..c3 and a field point x:

* source potential  ``S(x, P) = int_P 1/|x - q| dS_q``  (> 0),
* doublet potential ``D(x, P) = int_P n.(x - q)/|x - q|^3 dS_q``, the signed solid angle
  subtended by P at x: -> +2 pi as x approaches the panel from the side ``n`` points to,
  -> -2 pi from the other side, 0 in the panel plane outside the panel, and the principal
  value ON the panel (0 when the panel is planar; the solver adds the 2 pi jump itself).

Panel: ``n = (c2 - c0) x (c3 - c1) / |..|`` (architecture.md: points into the fluid); the
reference point is the corner mean ``c``; non-planar corners are projected on the plane
through ``c`` normal to ``n`` (the projected quad has the same diagonals, so its area is
``|(c2 - c0) x (c3 - c1)| / 2``). Local axes ``l = (c2 - c0)/|c2 - c0|``, ``m = n x l``.
A triangle is a quad with two coincident (adjacent) corners.

Exact formulas (any field point; Hess & Smith 1967, Newman 1986 J. Eng. Math. 20, Katz &
Plotkin 2001 sec. 10.4), in local coordinates ``(x, y, z)`` of the field point, corners
``(xi_k, eta_k, 0)``, ``u_k = xi_k - x``, ``v_k = eta_k - y``, ``r_k = |(u_k, v_k, z)|``,
edge k from corner k to k+1 with length ``d_k``:

* ``D``: the solid angle of the TRUE (non-planar) contour c0 c1 c2 c3, as the sum over the
  fan of four triangles (a, c_k, c_k+1) about the collocation point ``a`` (the projected
  panel's area centroid), each by van Oosterom & Strackee (1983, IEEE Trans. Biomed. Eng. 30)
  with one atan2. A constant doublet depends only on its contour, and neighbouring panels
  share corners and straight edges, so a closed body's doublet rows sum to -2 pi exactly
  however twisted its panels (:func:`_warped_doublet`). On a planar panel this equals the
  flat panel's solid angle ``D_flat = 2 [Omega_012/2 + Omega_023/2]`` of the two triangles
  (c0 c1 c2) and (c0 c2 c3), which the source formula below uses:
  ``tan(Omega/2) = 2 A_t z / (r_a r_b r_c + (r_a.r_b) r_c + (r_a.r_c) r_b + (r_b.r_c) r_a)``
  with ``A_t`` the signed triangle area; the two half angles are added as the argument of the
  product of the complex numbers ``den + i num`` (one atan2, exact since |Omega| <= 2 pi).
* ``S = sum_k a_k L_k - z D_flat`` (source: the projected flat panel) with
  ``a_k = (u_k dv_k - v_k du_k)/d_k`` the signed in-plane distance from the projected
  field point to edge line k (> 0 inside) and
  ``L_k = int_edge ds/|x - q| = ln((r_k + r_k+1 + d_k)/(r_k + r_k+1 - d_k))``. This follows
  from the divergence theorem in the panel plane, ``div_2(rho/R) = 1/R + z^2/R^3``
  (Newman 1986 eq. 2.8 form). At the panel centroid it is the finite closed-form self term
  (square of side a: ``4 a ln(1 + sqrt 2)``).

Far field (point source and point doublet with second- and third-moment corrections),
about the area centroid ``c_A`` with ``r = x - c_A``, ``R = |r|``, ``u = 1/R^2``, in-plane
moments ``Q = int s s^T dS``, ``O = int s s s dS`` (``s`` the in-plane offset from ``c_A``),
``q = r.Q.r``, ``T = tr Q``, ``C = int (r.s)^3 dS``, ``V = int |s|^2 s dS``:

* ``S ~ R^-1 [A + u (3 q u - T)/2 + u^2 (5 C u - 3 r.V)/2]`` (Taylor series of 1/|r - s|),
* ``D ~ z u R^-1 [A + 3 u (5 q u - T)/2 + 5 u^2 (7 C u - 3 r.V)/2]`` (``D = -n.grad_x S``).

The neglected term is O((d/R)^4) relative for every shape. Measured against Gauss-Legendre
quadrature (docs/influence.md): beyond ``FAR_FACTOR`` = 3.5 diameters at most 3.5e-5 in S
(relative) and 1.2e-4 A/R^2 in D; the exact forms agree with quadrature to 1e-13.

Assembly: the far form is computed for every pair (cheap, fused, chunked over field points
with ``lax.map`` under ``jax.checkpoint``, custom VJP); the exact form only for a padded
static list of near pairs built outside jit by :func:`find_near_pairs`; their correction
``w (exact - far)`` is scatter-added, with ``w`` a C2 smooth weight of ``rho^2`` where
``rho = R / diameter``: ``w = 1`` for ``rho <= near_factor``, ``0`` for ``rho >= far_factor``.
Values and gradients are therefore continuous when the geometry moves; the pair list covers
``rho < far_factor * (1 + margin)`` at build time.
"""

from __future__ import annotations

import dataclasses
import math
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from diffprop._pytree import pytree_dataclass, static_field

TWO_PI = 2.0 * math.pi

#: default blend band, in panel diameters (distance from the area centroid): exact inside
#: ``NEAR_FACTOR``, far-field expansion outside ``FAR_FACTOR``. Chosen from the measured
#: far-field errors (docs/influence.md).
NEAR_FACTOR = 2.5
FAR_FACTOR = 3.5
#: relative margin of the near-pair list beyond ``FAR_FACTOR``
NEAR_LIST_MARGIN = 0.15
#: a field point within ``PLANE_TOL * diameter`` of the plane and inside the panel is ON it
PLANE_TOL = 1e-10
#: default number of (field point, panel) pairs per chunk of the far-field pass
PAIRS_PER_CHUNK = 1 << 20
#: chunk size of the far pass for many-group matrices (the wake: the per-strip sums are one
#: matmul per chunk, which runs better with more rows; PROPAN-size wake far pass 0.45 s at
#: 2^20 pairs per chunk, 0.35-0.37 s at 2^22)
GROUPED_PAIRS_PER_CHUNK = 1 << 22
#: the grouped (wake) far pass sums its groups in up to this many slices of whole groups
#: inside one fused kernel before the group-sum matmul, when it has at least
#: ``GROUPED_SLICE_MIN_PAIRS`` pairs: the (B, P / slices) intermediate and the matmul shrink
#: by the slice count (PROPAN-size wake far pass, 4 352 points x 19 200 panels, best of 5
#: alternated in one process, 2026-12-21: 0.575 s unsliced, 0.493 s in 2 slices, 0.366 s in
#: 8, 1.24 s in 16; the PROPAN-size solve_with_wake compiles in 8.3-8.6 s sliced against
#: 5.8-6.2 s; default-mesh pass compile 0.89 / 1.33 / 2.70 s for 1 / 2 / 8 slices, so small
#: passes, where the pass costs little, keep one slice; docs/performance.md)
GROUPED_SLICES = 8
GROUPED_SLICE_MIN_PAIRS = 1 << 25
#: row blocks of the grouped (wake) far pass' VJP, in pairs: its dozen (B, P) cotangent arrays
#: of 2 MiB each stay near the 2 MiB-per-core L2 cache (wake VJP block 15 ns per pair at 2^18,
#: 34 at 2^20; default-mesh design gradient 1.00 -> 0.95 s)
VJP_PAIRS_PER_BLOCK = 1 << 18
# the near passes' reverse runs this many forward chunks (of `pair_batch` pairs) per step:
# fewer, larger steps (default mesh, isolated gradients, dev script: body near pass 0.157-0.161
# s against 0.173-0.178 s unmerged, wake near pass 0.183-0.187 s against 0.191-0.196 s; 2 and 8
# were no better than 1 and 4); the forward keeps its chunks (4 096-pair forward chunks were
# slower)
NEAR_BWD_MERGE = 4


# --------------------------------------------------------------------------- helpers


@jax.custom_jvp
def fast_rsqrt(x):
    """``1/sqrt(x)`` for positive normal float64 ``x``, to 4e-16 relative (measured).

    Bit-level initial guess (magic constant 0x5FE6EB50C7B537A9, 3.4 % error) and four
    Newton steps ``y <- y (3/2 - x y^2 / 2)`` (quadratic convergence: 1.7e-3, 4.5e-6, 3e-11,
    < 1 ulp). Pure multiply-adds, so XLA fuses and vectorises it; ``lax.rsqrt`` on the CPU
    costs about 3 ns per element here and ``1/sqrt`` is rewritten into it.
    """
    i = jax.lax.bitcast_convert_type(x, jnp.int64)
    y = jax.lax.bitcast_convert_type(
        jnp.int64(0x5FE6EB50C7B537A9) - jnp.right_shift(i, 1), jnp.float64
    )
    h = 0.5 * x
    for _ in range(4):
        y = y * (1.5 - h * y * y)
    return y


@fast_rsqrt.defjvp
def _fast_rsqrt_jvp(primals, tangents):
    (x,), (dx,) = primals, tangents
    y = fast_rsqrt(x)
    return y, -0.5 * y * y * y * dx


def _safe_sqrt(s):
    """sqrt with a finite (zero) gradient at s == 0 (double-where)."""
    ok = s > 0
    safe = jnp.where(ok, s, 1.0)
    return jnp.where(ok, safe * fast_rsqrt(safe), 0.0)


def _safe_norm(v):
    return _safe_sqrt(jnp.sum(v * v, axis=-1))


def _safe_unit(v):
    norm = _safe_norm(v)
    return v / jnp.where(norm > 0, norm, 1.0)[..., None]


# --------------------------------------------------------------------------- panel geometry


@pytree_dataclass
class PanelGeometry:
    """Flat-panel data derived from corners ``(..., 4, 3)`` (leading axes kept).

    Fields: ``centre`` corner mean (plane reference point), ``axis_l``, ``axis_m``,
    ``normal`` (right-handed local frame, ``normal = l x m``), ``local_corners``
    ``(..., 4, 2)`` projected corners in (l, m) about ``centre``, ``area``,
    ``area_centroid`` (3-D), ``second_moments`` ``(..., 3)`` = (Q_ll, Q_lm, Q_mm) and
    ``third_moments`` ``(..., 4)`` = (O_lll, O_llm, O_lmm, O_mmm) about the area centroid
    (``Q_ab = int s_a s_b dS``, ``O_abc = int s_a s_b s_c dS``), ``diameter`` (largest
    corner-to-corner distance), ``warp`` the height ``h`` of corner 0 above the plane (the
    corners sit at heights ``(h, -h, h, -h)``: the plane contains both diagonal directions).
    """

    centre: jax.Array
    axis_l: jax.Array
    axis_m: jax.Array
    normal: jax.Array
    local_corners: jax.Array
    area: jax.Array
    area_centroid: jax.Array
    second_moments: jax.Array
    third_moments: jax.Array
    diameter: jax.Array
    warp: jax.Array


def _next_vertex(x):
    """``x[..., k + 1]`` (cyclic) of the polygon's vertex values."""
    return jnp.roll(x, -1, axis=-1)


def _polygon_moment(x, y, x1, y1, p, q):
    """``int x^p y^q dA`` over the polygon with vertices ``(x, y)[..., k]`` (Green's theorem).

    ``p! q!/(p+q+2)! sum_k cr_k sum_ij C(i+j, i) C(p+q-i-j, p-i) x_k^i x_k+1^(p-i)
    y_k^j y_k+1^(q-j)`` with ``cr_k = x_k y_k+1 - x_k+1 y_k`` (e.g. Steger 1996, "On the
    calculation of arbitrary moments of polygons"); exact for any simple polygon.
    ``x1, y1``: the next vertices, ``_next_vertex(x), _next_vertex(y)``, rolled once by the
    caller for all its moments (each roll is its own slices and concatenation, and their
    transposes in a gradient).
    """
    cr = x * y1 - x1 * y
    acc = 0.0
    for i in range(p + 1):
        for j in range(q + 1):
            coef = math.comb(i + j, i) * math.comb(p + q - i - j, p - i)
            acc = acc + coef * x**i * x1 ** (p - i) * y**j * y1 ** (q - j)
    scale = math.factorial(p) * math.factorial(q) / math.factorial(p + q + 2)
    return scale * jnp.sum(cr * acc, axis=-1)


def panel_geometry(corners) -> PanelGeometry:
    """Projected flat panel of each quadrilateral ``corners (..., 4, 3)``.

    Polygon area, centroid and second moments by the shoelace (Green) formulas, e.g.
    ``int xi^2 dA = 1/12 sum (xi_k^2 + xi_k xi_k+1 + xi_k+1^2)(xi_k eta_k+1 - xi_k+1 eta_k)``.
    Degenerate (zero-length) edges contribute zero and give finite gradients.
    """
    corners = jnp.asarray(corners, dtype=jnp.float64)
    c0, c1, c2, c3 = (corners[..., k, :] for k in range(4))
    centre = 0.25 * (c0 + c1 + c2 + c3)
    diag1 = c2 - c0
    diag2 = c3 - c1
    normal = _safe_unit(jnp.cross(diag1, diag2))
    axis_l = _safe_unit(diag1)
    axis_m = jnp.cross(normal, axis_l)
    rel = corners - centre[..., None, :]
    xi = jnp.sum(rel * axis_l[..., None, :], axis=-1)
    eta = jnp.sum(rel * axis_m[..., None, :], axis=-1)
    vertices = (xi, eta, _next_vertex(xi), _next_vertex(eta))
    area = _polygon_moment(*vertices, 0, 0)
    safe_area = jnp.where(area != 0, area, 1.0)
    cx = _polygon_moment(*vertices, 1, 0) / safe_area
    cy = _polygon_moment(*vertices, 0, 1) / safe_area
    sx = xi - cx[..., None]  # corners about the area centroid
    sy = eta - cy[..., None]
    vertices = (sx, sy, _next_vertex(sx), _next_vertex(sy))
    q_ll = _polygon_moment(*vertices, 2, 0)
    q_lm = _polygon_moment(*vertices, 1, 1)
    q_mm = _polygon_moment(*vertices, 0, 2)
    third = [_polygon_moment(*vertices, 3 - k, k) for k in range(4)]
    area_centroid = centre + cx[..., None] * axis_l + cy[..., None] * axis_m
    pairs = [(0, 1), (1, 2), (2, 3), (3, 0), (0, 2), (1, 3)]
    dist = jnp.stack([_safe_norm(corners[..., a, :] - corners[..., b, :]) for a, b in pairs])
    diameter = jnp.max(dist, axis=0)
    return PanelGeometry(
        centre=centre,
        axis_l=axis_l,
        axis_m=axis_m,
        normal=normal,
        local_corners=jnp.stack([xi, eta], axis=-1),
        area=area,
        area_centroid=area_centroid,
        second_moments=jnp.stack([q_ll, q_lm, q_mm], axis=-1),
        third_moments=jnp.stack(third, axis=-1),
        diameter=diameter,
        warp=jnp.sum(rel[..., 0, :] * normal, axis=-1),
    )


# --------------------------------------------------------------------------- exact kernel


_NEAR_COLUMNS = (
    "c0", "c1", "c2", "l0", "l1", "l2", "m0", "m1", "m2", "n0", "n1", "n2",
    "xi0", "xi1", "xi2", "xi3", "eta0", "eta1", "eta2", "eta3",
    "d0", "d1", "d2", "d3", "inv_d0", "inv_d1", "inv_d2", "inv_d3", "a012", "a023",
    "cx", "cy", "area", "qll", "qlm", "qmm", "olll", "ollm", "olmm", "ommm", "diam", "warp",
    "dself",
)
_MOMENT_COLUMNS = ("area", "qll", "qlm", "qmm", "olll", "ollm", "olmm", "ommm")


def _panel_table(geom: PanelGeometry) -> dict:
    """Per-panel scalars used by the exact and far kernels (arrays shaped like ``area``)."""
    lc = geom.local_corners
    xi = [lc[..., k, 0] for k in range(4)]
    eta = [lc[..., k, 1] for k in range(4)]
    t = {}
    for a, name in enumerate("012"):
        t["c" + name] = geom.centre[..., a]
        t["l" + name] = geom.axis_l[..., a]
        t["m" + name] = geom.axis_m[..., a]
        t["n" + name] = geom.normal[..., a]
    for k in range(4):
        t[f"xi{k}"] = xi[k]
        t[f"eta{k}"] = eta[k]
        du = xi[(k + 1) % 4] - xi[k]
        dv = eta[(k + 1) % 4] - eta[k]
        d2 = du * du + dv * dv
        ok = d2 > 0
        d = _safe_sqrt(d2)
        t[f"d{k}"] = d
        t[f"inv_d{k}"] = jnp.where(ok, 1.0 / jnp.where(ok, d, 1.0), 0.0)
    # twice the signed areas of triangles (0, 1, 2) and (0, 2, 3)
    t["a012"] = (xi[1] - xi[0]) * (eta[2] - eta[0]) - (eta[1] - eta[0]) * (xi[2] - xi[0])
    t["a023"] = (xi[2] - xi[0]) * (eta[3] - eta[0]) - (eta[2] - eta[0]) * (xi[3] - xi[0])
    rel = geom.area_centroid - geom.centre
    t["cx"] = jnp.sum(rel * geom.axis_l, axis=-1)
    t["cy"] = jnp.sum(rel * geom.axis_m, axis=-1)
    for c, value in zip(_MOMENT_COLUMNS, _moments(geom), strict=True):
        t[c] = value
    t["diam"] = geom.diameter
    t["warp"] = geom.warp
    t["dself"] = _warped_self_term(t)
    return t


def _warped_self_term(t):
    """Principal value of the true contour's solid angle at the panel's own collocation
    point (the fan apex a): the mean of its one-sided limits, ``Omega_+ - 2 pi``.

    ``Omega_+`` is the limit from the side of the normal: the van Oosterom & Strackee form of
    :func:`_warped_doublet` at ``x = a + eps n`` divided through by ``eps`` (exact as
    eps -> 0): with ``b, c`` the corners relative to a, ``num = n.(b x c)``,
    ``den = |b||c| - (n.b)|c| - (n.c)|b| + b.c``. It is exactly 0 on a flat panel; on a
    twisted one it makes each row of the doublet matrix of a closed body sum to -2 pi.
    """
    h = t["warp"]
    bx = [t[f"xi{k}"] - t["cx"] for k in range(4)]
    by = [t[f"eta{k}"] - t["cy"] for k in range(4)]
    bz = [h, -h, h, -h]
    rb = [_safe_sqrt(bx[k] ** 2 + by[k] ** 2 + bz[k] ** 2) for k in range(4)]
    total = 0.0
    for k in range(4):
        n = (k + 1) % 4
        num = bx[k] * by[n] - by[k] * bx[n]
        den = (rb[k] * rb[n] - bz[k] * rb[n] - bz[n] * rb[k]
               + bx[k] * bx[n] + by[k] * by[n] + bz[k] * bz[n])
        ok = (num != 0) | (den != 0)
        total = total + jnp.where(ok, jnp.arctan2(jnp.where(ok, num, 0.0),
                                                  jnp.where(ok, den, 1.0)), 0.0)
    return 2.0 * total - TWO_PI


def _local_coords(x0, x1, x2, t):
    """Field point components -> panel-local (x, y, z) about the corner mean."""
    r0 = x0 - t["c0"]
    r1 = x1 - t["c1"]
    r2 = x2 - t["c2"]
    return (
        r0 * t["l0"] + r1 * t["l1"] + r2 * t["l2"],
        r0 * t["m0"] + r1 * t["m1"] + r2 * t["m2"],
        r0 * t["n0"] + r1 * t["n1"] + r2 * t["n2"],
    )


def _exact_from_table(x, y, z, t, plane_tol=PLANE_TOL, fan=None, flat=None):
    """Exact (S, D) at local coordinates (x, y, z); all arrays broadcast elementwise.

    ``fan``: the contour solid-angle kernel, :func:`_fan_solid_angle` (generic AD, the
    default) or :func:`_fan_solid_angle_vjp` (hand-written VJP, the near pass' reverse mode);
    ``flat``: the flat panel's source, :func:`_flat_source` (default) or
    :func:`_flat_source_vjp` likewise.
    """
    u = [t[f"xi{k}"] - x for k in range(4)]
    v = [t[f"eta{k}"] - y for k in range(4)]
    du = [t[f"xi{(k + 1) % 4}"] - t[f"xi{k}"] for k in range(4)]
    dv = [t[f"eta{(k + 1) % 4}"] - t[f"eta{k}"] for k in range(4)]
    cross = [u[k] * dv[k] - v[k] * du[k] for k in range(4)]  # a_k d_k: > 0 inside edge k
    inside = (cross[0] >= 0) & (cross[1] >= 0) & (cross[2] >= 0) & (cross[3] >= 0)
    on_panel = inside & (jnp.abs(z) <= plane_tol * t["diam"])
    z = jnp.where(on_panel, 0.0, z)
    source = (flat or _flat_source)(
        tuple(u), tuple(v), z, tuple(cross),
        tuple(t[f"d{k}"] for k in range(4)), tuple(t[f"inv_d{k}"] for k in range(4)),
        t["a012"], t["a023"], on_panel)
    doublet = _warped_doublet(x, y, z, u, v, t, on_panel, fan)
    return source, doublet


def _flat_source_terms(us, vs, z, cross, ds, inv_ds, a012, a023, on_panel):
    """The intermediate values of :func:`_flat_source` (shared by its forward and VJP)."""
    z2 = z * z
    r = [_safe_sqrt(us[k] * us[k] + vs[k] * vs[k] + z2) for k in range(4)]
    logs = []
    for k in range(4):
        s = r[k] + r[(k + 1) % 4]
        den = s - ds[k]
        ok = den > 0
        logs.append((s, ok, jnp.log(jnp.where(ok, (s + ds[k]) / jnp.where(ok, den, 1.0), 1.0))))

    def dot(a, b):
        return us[a] * us[b] + vs[a] * vs[b] + z2

    dots = {(a, b): dot(a, b) for a, b in ((0, 1), (0, 2), (1, 2), (0, 3), (2, 3))}
    r0, r1, r2, r3 = r
    den1 = r0 * r1 * r2 + dots[0, 1] * r2 + dots[0, 2] * r1 + dots[1, 2] * r0
    den2 = r0 * r2 * r3 + dots[0, 2] * r3 + dots[0, 3] * r2 + dots[2, 3] * r0
    num1 = a012 * z
    num2 = a023 * z
    re = den1 * den2 - num1 * num2
    im = num1 * den2 + num2 * den1
    ang_ok = ((re != 0) | (im != 0)) & ~on_panel
    return r, logs, dots, (den1, num1, den2, num2), (re, im, ang_ok)


def _flat_source(us, vs, z, cross, ds, inv_ds, a012, a023, on_panel):
    """Source potential of the flat (projected) quadrilateral, Hess & Smith / Newman (1986):
    ``S = sum_k a_k L_k - z D_flat`` with ``a_k = u_k dv_k - v_k du_k`` (``cross``: the
    signed distance to edge k times its length ``d_k``),
    ``L_k = ln((r_k + r_k+1 + d_k) / (r_k + r_k+1 - d_k)) / d_k`` and ``D_flat`` the flat
    panel's solid angle (triangles (0,1,2), (0,2,3), van Oosterom & Strackee, as
    ``2 arg((den1 + i num1)(den2 + i num2))``).
    ``us, vs``: corners minus the point, in the panel plane; ``z``: the point's height
    (0 on the panel); ``ds, inv_ds``: edge lengths and their inverses."""
    terms = _flat_source_terms(us, vs, z, cross, ds, inv_ds, a012, a023, on_panel)
    return _flat_source_value(z, cross, inv_ds, terms)[0]


def _flat_source_value(z, cross, inv_ds, terms):
    """``(S, D_flat)`` from :func:`_flat_source_terms`."""
    _, logs, _, _, (re, im, ang_ok) = terms
    source = 0.0
    for k in range(4):
        source = source + cross[k] * inv_ds[k] * logs[k][2]
    flat_doublet = _flat_solid_angle(z, re, im, ang_ok)
    return source - z * flat_doublet, flat_doublet


def _flat_solid_angle(z, re, im, ang_ok):
    """``2 arg(re + i im)``, the flat panel's solid angle (0 where masked)."""
    # arg(re + i im) = Omega/2 lies in [0, pi] for z >= 0 and in [-pi, 0] for z < 0 (the
    # integrand z/R^3 has the sign of z). Rotating by -/+ pi/2 moves atan2's branch cut out
    # of that range, so points near the panel (Omega/2 near +-pi) do not flip sign.
    sign = jnp.where(z >= 0, 1.0, -1.0)
    half = sign * (0.5 * math.pi) + jnp.arctan2(
        jnp.where(ang_ok, -sign * re, 1.0), jnp.where(ang_ok, sign * im, 1.0)
    )
    return jnp.where(ang_ok, 2.0 * half, 0.0)


@jax.custom_vjp
def _flat_source_vjp(us, vs, z, cross, ds, inv_ds, a012, a023, on_panel):
    """:func:`_flat_source` with a hand-written VJP: ``d L_k = (2 s dd - 2 d ds) /
    (s^2 - d^2)`` (s = r_k + r_k+1), ``d D_flat = 2 sum_j (den_j dnum_j - num_j dden_j) /
    (den_j^2 + num_j^2)`` over the two triangles, and the product rule through the lengths
    ``r_k``. Generic AD of the four logs and the solid angle cost about 7x their forward
    inside the near pass."""
    return _flat_source(us, vs, z, cross, ds, inv_ds, a012, a023, on_panel)


def _flat_source_fwd(*args):
    _, _, z, cross, _, inv_ds, *_ = args
    terms = _flat_source_terms(*args)
    value, flat_doublet = _flat_source_value(z, cross, inv_ds, terms)
    return value, (args, terms, flat_doublet)


def _flat_source_bwd(res, g):
    args, terms, flat_doublet = res
    us, vs, z, cross, ds, inv_ds, a012, a023, on_panel = args
    r, logs, dots, (den1, num1, den2, num2), (re, im, ang_ok) = terms
    g_u, g_v, g_r = [0.0] * 4, [0.0] * 4, [0.0] * 4
    g_cross, g_d, g_inv_d = [], [], []
    for k in range(4):            # cross_k inv_d_k L_k
        s, ok, log_k = logs[k]
        g_cross.append(g * inv_ds[k] * log_k)
        g_inv_d.append(g * cross[k] * log_k)
        q = jnp.where(ok, 2.0 * g * cross[k] * inv_ds[k]
                      / jnp.where(ok, (s + ds[k]) * (s - ds[k]), 1.0), 0.0)
        g_d.append(q * s)
        g_r[k] = g_r[k] - q * ds[k]
        g_r[(k + 1) % 4] = g_r[(k + 1) % 4] - q * ds[k]
    g_z = -g * flat_doublet                                 # - z D_flat
    g_flat = -g * z
    g_dots = dict.fromkeys(dots, 0.0)
    g_area = []
    for den, num, area, (i, j, k) in ((den1, num1, a012, (0, 1, 2)),
                                      (den2, num2, a023, (0, 2, 3))):
        m = den * den + num * num
        use = ang_ok & (m > 0)
        scale = jnp.where(use, 2.0 * g_flat / jnp.where(use, m, 1.0), 0.0)
        g_num, g_den = scale * den, -scale * num
        g_area.append(g_num * z)
        g_z = g_z + g_num * area
        g_r[i] = g_r[i] + g_den * (r[j] * r[k] + dots[j, k])
        g_r[j] = g_r[j] + g_den * (r[i] * r[k] + dots[i, k])
        g_r[k] = g_r[k] + g_den * (r[i] * r[j] + dots[i, j])
        g_dots[i, j] = g_dots[i, j] + g_den * r[k]
        g_dots[i, k] = g_dots[i, k] + g_den * r[j]
        g_dots[j, k] = g_dots[j, k] + g_den * r[i]
    for (i, j), gd in g_dots.items():   # u_i u_j + v_i v_j + z^2
        g_u[i] = g_u[i] + gd * us[j]
        g_u[j] = g_u[j] + gd * us[i]
        g_v[i] = g_v[i] + gd * vs[j]
        g_v[j] = g_v[j] + gd * vs[i]
        g_z = g_z + 2.0 * z * gd
    for k in range(4):                  # r_k = |(u_k, v_k, z)|, 0 at r_k = 0
        sc = jnp.where(r[k] > 0, g_r[k] / jnp.where(r[k] > 0, r[k], 1.0), 0.0)
        g_u[k] = g_u[k] + sc * us[k]
        g_v[k] = g_v[k] + sc * vs[k]
        g_z = g_z + sc * z

    return (_fit(g_u, us), _fit(g_v, vs), _fit(g_z, z), _fit(g_cross, cross), _fit(g_d, ds),
            _fit(g_inv_d, inv_ds), _fit(g_area[0], a012), _fit(g_area[1], a023), None)


_flat_source_vjp.defvjp(_flat_source_fwd, _flat_source_bwd)


def _warped_doublet(x, y, z, u, v, t, on_panel, fan=None):
    """Solid angle of the TRUE (non-planar) panel contour, as the fan of four triangles
    (a, c_k, c_k+1) about the collocation point a (the flat panel's area centroid).

    A constant-strength doublet's potential depends on its bounding contour only, so
    neighbouring panels, which share corners and straight edges, close exactly: the row sums
    of the doublet matrix over a closed body are -2 pi to rounding however twisted the
    panels (the projected flat panels of the plain formula leave gaps at their edges; on
    skewed blade tips those gaps made row sums of -13.7 instead of -2 pi). The collocation
    point is a vertex of its own fan; ON the panel the value is the principal value
    :func:`_warped_self_term` (exactly 0 on a flat panel).
    Corner heights above the projection plane are ``(h, -h, h, -h)`` (``t["warp"]``).
    """
    h = t["warp"]
    zc = [h - z, -h - z, h - z, -h - z]               # corner heights relative to the point
    ax, ay, az = t["cx"] - x, t["cy"] - y, -z        # apex (area centroid, in the plane)
    total = (fan or _fan_solid_angle)(ax, ay, az, tuple(u), tuple(v), tuple(zc), on_panel)
    return jnp.where(on_panel, t["dself"], total)


def _fit(cot, primal):
    """A cotangent (or a list of them) in its primal's shape (or the tuple's shapes)."""
    if isinstance(primal, tuple):
        return tuple(_fit(c, p) for c, p in zip(cot, primal, strict=True))
    return jnp.broadcast_to(cot, jnp.shape(primal))


def _dot3(p, q):
    """``p . q`` of 3-tuples of arrays."""
    return p[0] * q[0] + p[1] * q[1] + p[2] * q[2]


def _cross3(p, q):
    """``p x q`` of 3-tuples of arrays."""
    return (p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0])


def _fan_terms(a, bs, on_panel):
    """Per triangle (a, b_k, b_k+1) of the fan: ``num = -a.(b x c)``, ``den`` (van Oosterom &
    Strackee), the mask, and the lengths ``|a|``, ``|b_k|``; ``a``, ``bs[k]`` are 3-tuples
    of arrays (the apex and the corners relative to the field point)."""
    ra = _safe_sqrt(_dot3(a, a))
    rk = [_safe_sqrt(_dot3(b, b)) for b in bs]
    terms = []
    for k in range(4):
        b, c = bs[k], bs[(k + 1) % 4]
        bxc = _cross3(b, c)
        # -a . (b x c): positive for a point on the side the normal points to
        num = -_dot3(a, bxc)
        ab, ac, bc = _dot3(a, b), _dot3(a, c), _dot3(b, c)
        den = ra * rk[k] * rk[(k + 1) % 4] + ab * rk[(k + 1) % 4] + ac * rk[k] + bc * ra
        ok = ((num != 0) | (den != 0)) & ~on_panel
        terms.append((num, den, ok, bxc, ab, ac, bc))
    return ra, rk, terms


def _fan_solid_angle(ax, ay, az, us, vs, ws, on_panel):
    """``2 sum_k atan2(num_k, den_k)``: the solid angle of the fan of triangles (a, c_k, c_k+1)
    (terms masked where num = den = 0 or the point is on the panel)."""
    bs = [(us[k], vs[k], ws[k]) for k in range(4)]
    _, _, terms = _fan_terms((ax, ay, az), bs, on_panel)
    total = 0.0
    for num, den, ok, *_ in terms:
        total = total + jnp.where(ok, jnp.arctan2(jnp.where(ok, num, 0.0),
                                                  jnp.where(ok, den, 1.0)), 0.0)
    return 2.0 * total


@jax.custom_vjp
def _fan_solid_angle_vjp(ax, ay, az, us, vs, ws, on_panel):
    """:func:`_fan_solid_angle` with a hand-written VJP: per triangle
    ``d atan2(num, den) = (den dnum - num dden) / (num^2 + den^2)``, with
    ``d num = -(b x c).da - (c x a).db - (a x b).dc`` and ``den``'s product rule through the
    lengths (``d|p| = p.dp / |p|``, 0 at |p| = 0 like ``_safe_sqrt``). Generic AD of the four
    atan2 terms cost about 7x their forward inside the near pass."""
    return _fan_solid_angle(ax, ay, az, us, vs, ws, on_panel)


def _fan_fwd(ax, ay, az, us, vs, ws, on_panel):
    return _fan_solid_angle(ax, ay, az, us, vs, ws, on_panel), (ax, ay, az, us, vs, ws, on_panel)


def _fan_bwd(res, g):
    ax, ay, az, us, vs, ws, on_panel = res
    a = (ax, ay, az)
    bs = [(us[k], vs[k], ws[k]) for k in range(4)]
    ra, rk, terms = _fan_terms(a, bs, on_panel)
    ga = [0.0, 0.0, 0.0]
    gb = [[0.0, 0.0, 0.0] for _ in range(4)]
    g_ra = 0.0
    g_rk = [0.0] * 4
    for k, (num, den, ok, bxc, ab, ac, bc) in enumerate(terms):
        n = (k + 1) % 4
        b, c = bs[k], bs[n]
        scale = jnp.where(ok, 2.0 * g / jnp.where(ok, num * num + den * den, 1.0), 0.0)
        g_num = scale * den
        g_den = -scale * num
        cxa, axb = _cross3(c, a), _cross3(a, b)
        for i in range(3):
            ga[i] = ga[i] - g_num * bxc[i] + g_den * (b[i] * rk[n] + c[i] * rk[k])
            gb[k][i] = gb[k][i] - g_num * cxa[i] + g_den * (a[i] * rk[n] + c[i] * ra)
            gb[n][i] = gb[n][i] - g_num * axb[i] + g_den * (a[i] * rk[k] + b[i] * ra)
        g_ra = g_ra + g_den * (rk[k] * rk[n] + bc)
        g_rk[k] = g_rk[k] + g_den * (ra * rk[n] + ac)
        g_rk[n] = g_rk[n] + g_den * (ra * rk[k] + ab)

    def along(vec, cot, vec_cot, length):
        """``vec_cot`` plus the length's cotangent along ``vec / length`` (0 at length 0)."""
        s = jnp.where(length > 0, cot / jnp.where(length > 0, length, 1.0), 0.0)
        return [vc + s * v for vc, v in zip(vec_cot, vec, strict=True)]

    ga = along(a, g_ra, ga, ra)
    gb = [along(bs[k], g_rk[k], gb[k], rk[k]) for k in range(4)]

    return (_fit(ga[0], ax), _fit(ga[1], ay), _fit(ga[2], az),
            _fit([gb[k][0] for k in range(4)], us), _fit([gb[k][1] for k in range(4)], vs),
            _fit([gb[k][2] for k in range(4)], ws), None)


_fan_solid_angle_vjp.defvjp(_fan_fwd, _fan_bwd)


def exact_influence(points, geom: PanelGeometry, *, plane_tol=PLANE_TOL):
    """Exact ``(S, D)`` of panels ``geom`` at ``points (..., 3)`` (broadcasting leading axes).

    Self-influence (point on the panel within ``plane_tol * diameter`` of its plane): the
    finite source integral and the doublet principal value (0 on a planar panel,
    :func:`_warped_self_term`).
    """
    p = jnp.asarray(points, jnp.float64)
    t = _panel_table(geom)
    x, y, z = _local_coords(p[..., 0], p[..., 1], p[..., 2], t)
    return _exact_from_table(x, y, z, t, plane_tol)


def source_doublet_exact(points, corners, *, plane_tol=PLANE_TOL):
    """Exact ``(S, D)`` of quadrilaterals ``corners (..., 4, 3)`` at ``points (..., 3)``."""
    return exact_influence(points, panel_geometry(corners), plane_tol=plane_tol)


# --------------------------------------------------------------------------- far kernel


def _far_from_local(rl, rm, z, mom, r2_floor):
    """Multipole form to third order; ``mom = (A, Q_ll, Q_lm, Q_mm, O_lll, O_llm, O_lmm, O_mmm)``.

    With ``u = 1/R^2``, ``q = r.Q.r``, ``T = tr Q``, ``C = int (r.s)^3 dS``,
    ``V = int |s|^2 s dS``: ``S = R^-1 [A + u (3 q u - T)/2 + u^2 (5 C u - 3 r.V)/2]`` and
    ``D = -n.grad S = z u R^-1 [A + 3 u (5 q u - T)/2 + 5 u^2 (7 C u - 3 r.V)/2]``.
    """
    area, q_ll, q_lm, q_mm, o_lll, o_llm, o_lmm, o_mmm = mom
    inv_r = fast_rsqrt(jnp.maximum(rl * rl + rm * rm + z * z, r2_floor))
    u = inv_r * inv_r
    q = (q_ll * rl + 2.0 * q_lm * rm) * rl + q_mm * rm * rm
    trace = q_ll + q_mm
    cube = (o_lll * rl + 3.0 * o_llm * rm) * rl * rl + (3.0 * o_lmm * rl + o_mmm * rm) * rm * rm
    r_dot_v = (o_lll + o_lmm) * rl + (o_llm + o_mmm) * rm
    qu = q * u
    cu = cube * u
    source = inv_r * (area + u * (0.5 * (3.0 * qu - trace) + u * 0.5 * (5.0 * cu - 3.0 * r_dot_v)))
    doublet = (z * u * inv_r) * (
        area + u * (1.5 * (5.0 * qu - trace) + u * 2.5 * (7.0 * cu - 3.0 * r_dot_v))
    )
    return source, doublet


def _moments(geom: PanelGeometry):
    qm = geom.second_moments
    om = geom.third_moments
    return (geom.area, qm[..., 0], qm[..., 1], qm[..., 2],
            om[..., 0], om[..., 1], om[..., 2], om[..., 3])


def _far_r2_floor(geom: PanelGeometry):
    # the far form is never used inside near_factor; clamping R^2 at (diameter/4)^2 keeps it
    # finite (and differentiable) at the self pair; the near correction subtracts the same.
    return (0.25 * geom.diameter) ** 2


def far_influence(points, geom: PanelGeometry):
    """Far-field ``(S, D)``: point source/doublet at the area centroid + second- and
    third-moment (quadrupole, octupole) terms, see the module docstring.

    ``R^2`` is floored at ``(diameter/4)^2`` (irrelevant where the form is used).
    """
    rel = jnp.asarray(points, jnp.float64) - geom.area_centroid
    rl = jnp.sum(rel * geom.axis_l, axis=-1)
    rm = jnp.sum(rel * geom.axis_m, axis=-1)
    z = jnp.sum(rel * geom.normal, axis=-1)
    return _far_from_local(rl, rm, z, _moments(geom), _far_r2_floor(geom))


def source_doublet_far(points, corners):
    """Far-field ``(S, D)`` of quadrilaterals ``corners (..., 4, 3)`` at ``points (..., 3)``."""
    return far_influence(points, panel_geometry(corners))


def blend_weight(rho2, near_factor=NEAR_FACTOR, far_factor=FAR_FACTOR):
    """Weight of the exact form: 1 for rho <= near_factor, 0 for rho >= far_factor.

    C2 (quintic smoothstep) in ``t = (rho^2 - near^2)/(far^2 - near^2)``; a function of
    ``rho^2`` so no square root is differentiated at the self pair.
    """
    t = jnp.clip((rho2 - near_factor**2) / (far_factor**2 - near_factor**2), 0.0, 1.0)
    return 1.0 - t * t * t * (t * (6.0 * t - 15.0) + 10.0)


def blended_influence(points, geom: PanelGeometry, *, near_factor=NEAR_FACTOR,
                      far_factor=FAR_FACTOR, plane_tol=PLANE_TOL):
    """What the assembly returns for these pairs: ``far + w (exact - far)`` (pointwise)."""
    s_far, d_far = far_influence(points, geom)
    s_ex, d_ex = exact_influence(points, geom, plane_tol=plane_tol)
    rel = jnp.asarray(points, jnp.float64) - geom.area_centroid
    w = blend_weight(jnp.sum(rel * rel, axis=-1) / geom.diameter**2, near_factor, far_factor)
    return s_far + w * (s_ex - s_far), d_far + w * (d_ex - d_far)


# --------------------------------------------------------------------------- near pairs


@pytree_dataclass
class NearPairs:
    """Padded list of (field point, panel) pairs that get the exact form.

    ``field_index``, ``panel_index`` int32 arrays of static length (a size bucket);
    ``valid`` float64 1/0 mask of the real entries (padding points at pair (0, 0)).
    ``panel_index`` counts panels of the flattened ``corners`` (all group axes), so with
    grouped corners ``(G, N, 4, 3)`` it is ``g * N + j``.
    Static: the blend band and the shape the list was built for.
    """

    field_index: jax.Array
    panel_index: jax.Array
    valid: jax.Array
    near_factor: float = static_field(default=NEAR_FACTOR)
    far_factor: float = static_field(default=FAR_FACTOR)
    n_fields: int = static_field(default=0)
    n_panels: int = static_field(default=0)
    count: int = static_field(default=0)


def _bucket(n, minimum=256):
    """Smallest size >= n of the form ceil(minimum * 2^(k/4)) rounded up to 256."""
    size = minimum
    k = 0
    while size < n:
        k += 1
        size = int(math.ceil(minimum * 2.0 ** (k / 4.0) / 256.0) * 256)
    return size


_panel_geometry_jit = jax.jit(lambda c: panel_geometry(c))


def panel_diameters(corners) -> np.ndarray:
    """Largest corner-to-corner distance of each panel ``(N, 4, 3)`` (concrete numpy): the
    length ``d`` of the near-pair rule (:func:`find_near_pairs`)."""
    return np.asarray(_panel_geometry_jit(jnp.asarray(np.asarray(corners, np.float64))).diameter)


def _near_pair_arrays(field_points, corners, radius_factor):
    """All (field, panel) pairs with ``|x - c_A| < radius_factor * diameter`` (numpy).

    Panels are binned by diameter (factor-2 bins) so that each bin needs one fixed-radius
    k-d-tree query (scipy ``sparse_distance_matrix``), then filtered per panel.
    Returns field, panel, rho = |x - c_A| / diameter, and the point array.
    """
    from scipy.spatial import cKDTree

    pts = np.asarray(field_points, dtype=np.float64).reshape(-1, 3)
    geom = jax.device_get(
        _panel_geometry_jit(jnp.asarray(np.asarray(corners, np.float64).reshape(-1, 4, 3)))
    )
    cen = np.asarray(geom.area_centroid)
    diam = np.asarray(geom.diameter)
    point_tree = cKDTree(pts)
    fields, panels, rhos = [], [], []
    positive = diam[diam > 0]
    dmin = positive.min() if positive.size else 1.0
    level = np.floor(np.log2(np.maximum(diam, dmin) / dmin)).astype(np.int64)
    for lev in np.unique(level):
        idx = np.nonzero(level == lev)[0]
        radius = radius_factor * diam[idx].max()
        sub = cKDTree(cen[idx]).sparse_distance_matrix(
            point_tree, radius, output_type="ndarray"
        )
        j = idx[sub["i"]]
        rho = sub["v"] / np.where(diam[j] > 0, diam[j], 1.0)
        keep = rho < radius_factor
        fields.append(sub["j"][keep].astype(np.int64))
        panels.append(j[keep])
        rhos.append(rho[keep])
    field = np.concatenate(fields) if fields else np.zeros(0, np.int64)
    panel = np.concatenate(panels) if panels else np.zeros(0, np.int64)
    rho = np.concatenate(rhos) if rhos else np.zeros(0)
    return field, panel, rho, pts


def find_near_pairs(field_points, corners, *, near_factor=NEAR_FACTOR, far_factor=FAR_FACTOR,
                    margin=NEAR_LIST_MARGIN, size=None) -> NearPairs:
    """Pairs with ``|x - c_A| < far_factor (1 + margin) diameter`` (concrete arrays, not jit).

    ``corners`` is ``(N, 4, 3)`` or grouped ``(..., N, 4, 3)`` (flattened panel index).
    ``size``: pad to exactly this length (error if too small); default: a size bucket
    (steps of 2^(1/4)) so that small geometry changes do not change the shape.
    """
    if not 0 < near_factor < far_factor:
        raise ValueError(f"need 0 < near_factor < far_factor, got {near_factor}, {far_factor}")
    field, panel, rho, pts = _near_pair_arrays(field_points, corners, far_factor * (1.0 + margin))
    # order: pairs inside near_factor, in the blend band, in the margin (each by field, panel),
    # so that chunks of margin pairs (weight 0 at the build geometry) are skipped at run time
    band = np.where(rho < near_factor, 0, np.where(rho < far_factor, 1, 2))
    n_panels = int(np.prod(np.shape(corners)[:-2]))
    order = np.argsort((band * len(pts) + field) * n_panels + panel)
    field, panel = field[order], panel[order]
    n = len(field)
    length = _bucket(n) if size is None else int(size)
    if length < n:
        raise ValueError(f"size={size} is smaller than the {n} near pairs found")
    fi = np.zeros(length, np.int32)
    pi = np.zeros(length, np.int32)
    valid = np.zeros(length, np.float64)
    fi[:n] = field
    pi[:n] = panel
    valid[:n] = 1.0
    return NearPairs(
        field_index=jnp.asarray(fi),
        panel_index=jnp.asarray(pi),
        valid=jnp.asarray(valid),
        near_factor=float(near_factor),
        far_factor=float(far_factor),
        n_fields=int(pts.shape[0]),
        n_panels=n_panels,
        count=int(n),
    )


def _valid_pairs(near: NearPairs, name: str) -> int:
    """Number of valid pairs of ``near`` (concrete); they must come first."""
    valid = np.asarray(near.valid)
    n = int(np.count_nonzero(valid))
    if n and not np.all(valid[:n] > 0):
        raise ValueError(f"{name}: the valid pairs must come first")
    return n


def trim_padding(near: NearPairs, multiple: int = 1024 * NEAR_BWD_MERGE) -> NearPairs:
    """The list with its padding cut to the next multiple of ``multiple`` pairs (concrete
    arrays, outside jit; the valid entries come first). For lists that stay fixed while the
    geometry moves (the design evaluation): the padded chunks are skipped by the kernel, but
    each still costs its gathers and its cotangent scatter in reverse mode."""
    n = _valid_pairs(near, "trim_padding")
    length = min(near.valid.shape[0], max(int(multiple), -(-n // int(multiple)) * int(multiple)))
    return pad_to_length(near, length, name="trim_padding")


def pad_to_length(near: NearPairs, length: int, *, name: str = "pair list") -> NearPairs:
    """The list cut to its valid pairs and padded (valid 0, pair (0, 0)) to exactly ``length``
    (concrete arrays, outside jit). Lists of equal length share compiled programs, e.g. the
    design evaluations built at different reference designs. ``ValueError`` if ``length`` is
    smaller than the number of valid pairs."""
    n = _valid_pairs(near, name)
    length = int(length)
    if length < n:
        raise ValueError(f"{name}: length {length} is below its {n} pairs; allowed: >= {n}")

    def fit(a):
        a = np.asarray(a)[:n]
        return jnp.asarray(np.concatenate([a, np.zeros(length - n, a.dtype)]))

    return dataclasses.replace(near, field_index=fit(near.field_index),
                               panel_index=fit(near.panel_index), valid=fit(near.valid))


def uncovered_pairs(near: NearPairs, field_points, corners) -> int:
    """Number of pairs now inside ``far_factor`` that ``near`` lacks (concrete arrays).

    Zero means the list built earlier is still exact for this geometry; otherwise rebuild it
    (the assembled matrix would use the far form there, with its small blend-band error).
    """
    field, panel, _, _ = _near_pair_arrays(field_points, corners, near.far_factor)
    n_panels = near.n_panels
    have = np.asarray(near.field_index, np.int64)[: near.count] * n_panels + np.asarray(
        near.panel_index, np.int64
    )[: near.count]
    need = field * n_panels + panel
    return int(np.count_nonzero(~np.isin(need, have)))


# --------------------------------------------------------------------------- assembly


def _panel_soa(geom: PanelGeometry):
    """Per-panel scalars of the far form in structure-of-arrays layout, each (P,)."""
    c = geom.area_centroid
    l, m, n = geom.axis_l, geom.axis_m, geom.normal
    return (
        l[:, 0], l[:, 1], l[:, 2], jnp.sum(l * c, axis=-1),
        m[:, 0], m[:, 1], m[:, 2], jnp.sum(m * c, axis=-1),
        n[:, 0], n[:, 1], n[:, 2], jnp.sum(n * c, axis=-1),
        _moments(geom), _far_r2_floor(geom),
    )


def _far_block(points, soa, groups, want_source):
    """Far form for a block of field points ``(B, 3)`` against all panels, summed over groups.

    Returns ``(S, D)`` of shape ``(B, N)`` (S is None when not wanted).
    """
    if want_source:
        s, d = (_far_pairs if _use_custom_vjp() else _far_pairs.fun)(points, _flat_soa(soa))
    else:
        s = None
        d = (_far_doublet_pairs if _use_custom_vjp() else _far_doublet_pairs.fun)(
            points, _flat_soa(soa))
    if groups > 1:
        d = _group_sum(d, groups)
        if want_source:
            s = _group_sum(s, groups)
    return (s if want_source else None), d


def _flat_soa(soa):
    (l0, l1, l2, lc, m0, m1, m2, mc, n0, n1, n2, nc, mom, floor) = soa
    return (l0, l1, l2, lc, m0, m1, m2, mc, n0, n1, n2, nc, *mom, floor)


def _far_local(points, flat):
    """Field points (B, 3) in every panel's frame about its area centroid: (rl, rm, z) (B, P)."""
    (l0, l1, l2, lc, m0, m1, m2, mc, n0, n1, n2, nc) = flat[:12]
    x0 = points[:, 0:1]
    x1 = points[:, 1:2]
    x2 = points[:, 2:3]
    return (x0 * l0 + x1 * l1 + x2 * l2 - lc, x0 * m0 + x1 * m1 + x2 * m2 - mc,
            x0 * n0 + x1 * n1 + x2 * n2 - nc)


def _far_pairs_forward(points, flat):
    rl, rm, z = _far_local(points, flat)
    return _far_from_local(rl, rm, z, flat[12:20], flat[20])


#: the far and near passes carry hand-written VJPs (fast reverse mode); forward mode
#: (``jax.jvp``/``jacfwd``) cannot go through a custom VJP, so ``forward_mode_kernels()``
#: switches to the plain (generically differentiable) kernels while it is active.
_CUSTOM_VJP = [True]


def _use_custom_vjp() -> bool:
    return _CUSTOM_VJP[-1]


def custom_vjp_kernels_active() -> bool:
    """True unless ``forward_mode_kernels()`` is active (callers that pick a reverse-mode-only
    derivative rule, e.g. a custom VJP, ask this)."""
    return _use_custom_vjp()


class forward_mode_kernels:
    """Context manager: trace the kernels without custom VJPs (for jax.jvp / jacfwd)."""

    def __enter__(self):
        _CUSTOM_VJP.append(False)
        return self

    def __exit__(self, *exc):
        _CUSTOM_VJP.pop()
        return False


@jax.custom_vjp
def _far_pairs(points, flat):
    """Far form ``(S, D)`` (B, P) of points (B, 3) and panels (flat SoA tuple of (P,) arrays).

    Custom VJP: the hand-derived cotangents of all 21 panel scalars and the points in one
    recomputation (reverse mode of the generic AD costs ~17x the forward pass here).
    """
    return _far_pairs_forward(points, flat)


def _far_pairs_fwd(points, flat):
    return _far_pairs_forward(points, flat), (points, flat)


def _far_pairs_bwd(res, cotangents):
    points, flat = res
    g_s, g_d = cotangents
    return _far_bwd(points, flat, g_s, g_d)


def _far_bwd(points, flat, g_s, g_d):
    """Cotangents of the far form; ``g_s = None``: D only (the wake), skipping every S term
    (a zero cotangent would still cost the full arithmetic)."""
    (l0, l1, l2, lc, m0, m1, m2, mc, n0, n1, n2, nc) = flat[:12]
    area, q_ll, q_lm, q_mm, o_lll, o_llm, o_lmm, o_mmm = flat[12:20]
    floor = flat[20]
    rl, rm, z = _far_local(points, flat)
    raw = rl * rl + rm * rm + z * z
    clamped = raw < floor
    r2 = jnp.maximum(raw, floor)
    # lax.rsqrt here (and a divide for g_r2 below), not fast_rsqrt: XLA:CPU will not duplicate
    # such "expensive" ops into the twelve fusions that feed the products below, so each is
    # computed once per pair and read back, where the cheap multiply-add chain was recomputed
    # in every one of them (wake block of 2^18 pairs: 22 -> 15 ns per pair, dev measurement;
    # 1 ulp from the forward's fast_rsqrt)
    inv_r = jax.lax.rsqrt(r2)
    u = inv_r * inv_r
    trace = q_ll + q_mm
    q = (q_ll * rl + 2.0 * q_lm * rm) * rl + q_mm * rm * rm
    cube = (o_lll * rl + 3.0 * o_llm * rm) * rl * rl + (3.0 * o_lmm * rl + o_mmm * rm) * rm * rm
    v_l = o_lll + o_lmm
    v_m = o_llm + o_mmm
    r_dot_v = v_l * rl + v_m * rm
    # powers r2^(-k/2) times the cotangents
    p1 = inv_r
    p3 = u * inv_r
    p5 = u * p3
    p7 = u * p5
    p9 = u * p7
    gdz = g_d * z
    # d/d(A, T, q, cube, r.V) of S = A p1 + 1.5 q p5 - 0.5 T p3 + 2.5 C p7 - 1.5 r.V p5 and of
    # D = z (A p3 + 7.5 q p7 - 1.5 T p5 + 17.5 C p9 - 7.5 r.V p7)
    g_area = gdz * p3
    g_trace = -1.5 * gdz * p5
    g_q = 7.5 * gdz * p7
    g_cube = 17.5 * gdz * p9
    g_rv = -g_q
    if g_s is not None:
        g_area = g_area + g_s * p1
        g_trace = g_trace - 0.5 * g_s * p3
        g_q = g_q + 1.5 * g_s * p5
        g_cube = g_cube + 2.5 * g_s * p7
        g_rv = g_rv - 1.5 * g_s * p5
    bracket_d = area * p3 + 7.5 * q * p7 - 1.5 * trace * p5 + 17.5 * cube * p9 - 7.5 * r_dot_v * p7
    # d/d(r2): d r2^(-k/2) = -(k/2) r2^(-k/2) u
    g_r2 = gdz * (3.0 * area * p3 + 52.5 * q * p7 - 7.5 * trace * p5 + 157.5 * cube * p9
                  - 52.5 * r_dot_v * p7)
    if g_s is not None:
        g_r2 = g_r2 + g_s * (area * p1 + 7.5 * q * p5 - 1.5 * trace * p3 + 17.5 * cube * p7
                             - 7.5 * r_dot_v * p5)
    g_r2 = (-0.5 * g_r2) / r2     # = -u/2 (...), see inv_r
    g_raw = jnp.where(clamped, 0.0, g_r2)
    g_floor = jnp.where(clamped, g_r2, 0.0)
    g_rl = (g_q * 2.0 * (q_ll * rl + q_lm * rm)
            + g_cube * 3.0 * ((o_lll * rl + 2.0 * o_llm * rm) * rl + o_lmm * rm * rm)
            + g_rv * v_l + g_raw * 2.0 * rl)
    g_rm = (g_q * 2.0 * (q_lm * rl + q_mm * rm)
            + g_cube * 3.0 * (o_llm * rl * rl + (2.0 * o_lmm * rl + o_mmm * rm) * rm)
            + g_rv * v_m + g_raw * 2.0 * rm)
    g_z = g_d * bracket_d + g_raw * 2.0 * z

    hi = jax.lax.Precision.HIGHEST
    ones = jnp.ones((points.shape[0],), points.dtype)

    def col(v):
        return jnp.dot(ones, v, precision=hi)

    # rl = x.l - lc etc.: the panel-axis cotangents and the centroid-offset column sums are
    # (P, B) @ (B, 4) products with the points extended by a column of ones; the other
    # column sums (B,) @ (B, P) products (XLA:CPU's strided column reductions are several
    # times slower; stacking the nine into one product was slower still: it materialises them)
    ext = jnp.concatenate([points, ones[:, None]], axis=1)
    g_l = jnp.dot(g_rl.T, ext, precision=hi)
    g_m = jnp.dot(g_rm.T, ext, precision=hi)
    g_n = jnp.dot(g_z.T, ext, precision=hi)
    rl2 = rl * rl
    rm2 = rm * rm
    rlm = rl * rm
    g_flat = (
        g_l[:, 0], g_l[:, 1], g_l[:, 2], -g_l[:, 3],
        g_m[:, 0], g_m[:, 1], g_m[:, 2], -g_m[:, 3],
        g_n[:, 0], g_n[:, 1], g_n[:, 2], -g_n[:, 3],
        col(g_area),
        col(g_q * rl2 + g_trace),
        col(g_q * 2.0 * rlm),
        col(g_q * rm2 + g_trace),
        col(g_cube * rl2 * rl + g_rv * rl),
        col(g_cube * 3.0 * rl2 * rm + g_rv * rm),
        col(g_cube * 3.0 * rl * rm2 + g_rv * rl),
        col(g_cube * rm2 * rm + g_rv * rm),
        col(g_floor),
    )
    axes = jnp.stack([jnp.stack([l0, l1, l2], 1), jnp.stack([m0, m1, m2], 1),
                      jnp.stack([n0, n1, n2], 1)])  # (3, P, 3)
    g_points = (jnp.dot(g_rl, axes[0], precision=hi) + jnp.dot(g_rm, axes[1], precision=hi)
                + jnp.dot(g_z, axes[2], precision=hi))
    g_flat = tuple(jnp.broadcast_to(g, f.shape) for g, f in zip(g_flat, flat, strict=True))
    return g_points, g_flat


_far_pairs.defvjp(_far_pairs_fwd, _far_pairs_bwd)


@jax.custom_vjp
def _far_doublet_pairs(points, flat):
    """The far form's D alone (B, P), with the D-only hand-written VJP (the wake: its source
    strength is zero, and the full VJP did the S arithmetic on a zero cotangent)."""
    return _far_pairs_forward(points, flat)[1]


def _far_doublet_pairs_fwd(points, flat):
    return _far_doublet_pairs(points, flat), (points, flat)


def _far_doublet_pairs_bwd(res, g_d):
    points, flat = res
    return _far_bwd(points, flat, None, g_d)


_far_doublet_pairs.defvjp(_far_doublet_pairs_fwd, _far_doublet_pairs_bwd)


@partial(jax.custom_vjp, nondiff_argnums=(2, 3, 4))
def _grouped_doublet_far(points, flat, groups, rows, slices):
    """Far-form D of points ``(M, 3)`` (M a multiple of ``rows``) summed over ``groups`` groups
    of the panels (the wake strips), in forward chunks of ``rows`` points.

    The forward adds the groups in ``slices`` slices of whole groups (``slices`` divides
    ``groups``; :func:`_group_slices` chooses it) inside each chunk's fused kernel before the
    group-sum matmul (``GROUPED_SLICES``).

    Custom VJP, independent of the forward chunking: the reverse pass recomputes the pairs in
    row blocks of about ``VJP_PAIRS_PER_BLOCK`` pairs (it materialises some fifteen (B, P)
    arrays, which the large forward chunks would push out of the cache), with the group sum's
    transpose (the cotangent of every panel of a strip is the strip's) and the far form's
    hand-written VJP. Forward chunks of ``GROUPED_PAIRS_PER_CHUNK`` halve the wake's far pass
    at PROPAN's panel counts; the same chunks under generic reverse mode made the default-mesh
    gradient 1.16 -> 1.37 s and the 4 000-panel one 6.8 -> 8.2 s.
    """
    m = points.shape[0]
    p = flat[0].shape[0]
    per = p // slices
    parts = [tuple(a[k * per:(k + 1) * per] for a in flat) for k in range(slices)]

    def block(pts):
        # the slices' far forms added in one fused loop, (rows, P / slices), then the matmul
        d = sum(_far_pairs_forward(pts, part)[1] for part in parts)
        return _group_sum(d, groups // slices)

    out = jax.lax.map(block, points.reshape(m // rows, rows, 3))
    return out.reshape(m, out.shape[-1])


def _group_slices(groups: int, pairs: int) -> int:
    """How many slices of whole groups the grouped far pass adds before its group sum: the
    largest of ``GROUPED_SLICES`` and its halves that divides ``groups``, or 1 below
    ``GROUPED_SLICE_MIN_PAIRS`` pairs."""
    if pairs < GROUPED_SLICE_MIN_PAIRS:
        return 1
    k = GROUPED_SLICES
    while k > 1 and groups % k:
        k //= 2
    return k


def _grouped_doublet_far_fwd(points, flat, groups, rows, slices):
    return _grouped_doublet_far(points, flat, groups, rows, slices), (points, flat)


def _grouped_doublet_far_bwd(groups, rows, slices, res, g):
    points, flat = res
    m, n = g.shape
    p = flat[0].shape[0]
    rb = max(1, min(m, VJP_PAIRS_PER_BLOCK // max(1, p)))
    nblk = -(-m // rb)
    pad = nblk * rb - m
    if pad:     # padding rows carry zero cotangents; every cotangent is linear in them
        points = jnp.concatenate([points, jnp.broadcast_to(points[:1], (pad, 3))])
        g = jnp.concatenate([g, jnp.zeros((pad, n), g.dtype)])

    def step(acc, args):
        x, gb = args
        g_points, g_flat = _far_bwd(x, flat, None, jnp.tile(gb, (1, groups)))
        return tuple(a + f for a, f in zip(acc, g_flat, strict=True)), g_points

    init = tuple(jnp.zeros_like(f) for f in flat)
    g_flat, g_points = jax.lax.scan(step, init, (points.reshape(nblk, rb, 3),
                                                 g.reshape(nblk, rb, n)))
    return g_points.reshape(nblk * rb, 3)[:m], g_flat


_grouped_doublet_far.defvjp(_grouped_doublet_far_fwd, _grouped_doublet_far_bwd)


def _group_sum(values, groups):
    """``(B, G*N) -> (B, N)`` summed over many groups of few columns (wake strips).

    A matmul with a 0/1 aggregation matrix (2 N flops per pair in BLAS) beats XLA's strided
    reduction about 3x here; for wide groups a reshape-sum.
    """
    b, p = values.shape
    n = p // groups
    if n <= 1024:
        aggregate = jnp.tile(jnp.eye(n, dtype=values.dtype), (groups, 1))
        return jnp.dot(values, aggregate, precision=jax.lax.Precision.HIGHEST)
    return jnp.sum(values.reshape(b, groups, n), axis=1)


#: up to this many groups (blade copies) the far pass loops over them, one fused (B, N)
#: kernel each (measured 14 ns/pair against 42 for slicing a (B, G N) result)
_UNROLLED_GROUPS = 8


def _default_batch(n_pairs_per_point, n_points, pairs_per_chunk=None):
    chunk = PAIRS_PER_CHUNK if pairs_per_chunk is None else pairs_per_chunk
    return int(max(1, min(n_points, chunk // max(1, n_pairs_per_point))))


def _far_matrices(points, geom, groups, want_source, batch_size, slices=None):
    """Far-form ``(S, D)`` (M, N) of all pairs, summed over ``groups`` (S None unless
    ``want_source``). ``slices``: for the grouped D-only pass, how many slices of whole
    groups its forward adds before the group sum (default :func:`_group_slices`; it must
    divide ``groups``)."""
    soa = _panel_soa(geom)
    m = points.shape[0]
    p = geom.area.shape[0]
    # the large chunks only where the grouped D-only pass with its row-blocked VJP runs (under
    # forward_mode_kernels the plain pass may still be transposed, e.g. by custom_root)
    grouped = groups > _UNROLLED_GROUPS and not want_source and _use_custom_vjp()
    chunk = GROUPED_PAIRS_PER_CHUNK if grouped else PAIRS_PER_CHUNK
    b = _default_batch(p, m, chunk) if batch_size is None else int(batch_size)
    b = max(1, min(b, m))
    nb = -(-m // b)
    pad = nb * b - m
    padded = jnp.concatenate([points, jnp.broadcast_to(points[:1], (pad, 3))]) if pad else points

    if grouped:
        k = _group_slices(groups, nb * b * p) if slices is None else int(slices)
        if k < 1 or groups % k:
            raise ValueError(f"slices = {k} must divide the {groups} groups")
        d = _grouped_doublet_far(padded, _flat_soa(soa), groups, b, k)
        return None, d[:m]

    if groups <= _UNROLLED_GROUPS:
        n_cols = p // groups
        parts = [
            jax.tree_util.tree_map(lambda a, g=g: a[g * n_cols : (g + 1) * n_cols], soa)
            for g in range(groups)
        ]

        def kernel(pts):
            outs = [_far_block(pts, part, 1, want_source) for part in parts]
            d = sum(o[1] for o in outs)
            return (sum(o[0] for o in outs), d) if want_source else (None, d)
    else:

        def kernel(pts):
            return _far_block(pts, soa, groups, want_source)

    @jax.checkpoint
    def block(pts):
        s, d = kernel(pts)
        return (s, d) if want_source else d

    out = jax.lax.map(block, padded.reshape(nb, b, 3))
    n = p // groups
    if want_source:
        s, d = out
        return s.reshape(nb * b, n)[:m], d.reshape(nb * b, n)[:m]
    return None, out.reshape(nb * b, n)[:m]


def _near_pair_kernel(x, rows, ok, cfg):
    """``w (exact - far)`` for a chunk of pairs: points ``x (b, 3)``, table rows ``(b, F)``."""
    near_factor, far_factor, want_source, _ = cfg
    custom = _use_custom_vjp()
    fan = _fan_solid_angle_vjp if custom else _fan_solid_angle
    flat = _flat_source_vjp if custom else _flat_source
    # split (whose transpose is one concatenate), not F slices
    cols = jnp.split(rows, len(_NEAR_COLUMNS), axis=1)
    t = {c: v[:, 0] for c, v in zip(_NEAR_COLUMNS, cols, strict=True)}
    x0, x1, x2 = (v[:, 0] for v in jnp.split(x, 3, axis=1))
    xl, yl, zl = _local_coords(x0, x1, x2, t)
    rl = xl - t["cx"]
    rm = yl - t["cy"]
    w = ok * blend_weight((rl * rl + rm * rm + zl * zl) / (t["diam"] * t["diam"]),
                          near_factor, far_factor)

    def exact_minus_far(xl, yl, zl, rl, rm, w):
        s_ex, d_ex = _exact_from_table(xl, yl, zl, t, fan=fan, flat=flat)
        mom = tuple(t[c] for c in _MOMENT_COLUMNS)
        s_far, d_far = _far_from_local(rl, rm, zl, mom, (0.25 * t["diam"]) ** 2)
        return w * (s_ex - s_far), w * (d_ex - d_far)

    def skipped(xl, yl, zl, rl, rm, w):
        return jnp.zeros_like(w), jnp.zeros_like(w)

    # chunks whose pairs all lie beyond far_factor (the list's margin) cost nothing
    cs, cd = jax.lax.cond(jnp.any(w > 0), exact_minus_far, skipped, xl, yl, zl, rl, rm, w)
    return (cs, cd) if want_source else (jnp.zeros_like(cd), cd)


@partial(jax.custom_vjp, nondiff_argnums=(5,))
def _near_apply(points, packed, fi, pi, valid, cfg):
    """Corrections ``(nb, b)`` x 2 for chunked pair lists ``fi, pi, valid (nb, b)``.

    Custom VJP: the backward pass recomputes each chunk, takes its VJP and scatter-adds the
    per-pair cotangents into carried (M, 3) and (P, F) accumulators in place, ``cfg[3]``
    forward chunks per step (``NEAR_BWD_MERGE``; ``nb`` is a multiple of it). Generic AD of
    a scan over a closed-over table rebuilds a dense zero cotangent of the whole table per
    chunk, which made the near pass' gradient 18x its forward.
    """
    def block(args):
        f, j, ok = args
        return _near_pair_kernel(points[f], packed[j], ok, cfg)

    return jax.lax.map(block, (fi, pi, valid))


def _near_apply_fwd(points, packed, fi, pi, valid, cfg):
    return _near_apply(points, packed, fi, pi, valid, cfg), (points, packed, fi, pi, valid)


def _near_apply_bwd(cfg, res, cotangents):
    points, packed, fi, pi, valid = res
    g_s, g_d = cotangents
    merge = cfg[3]              # the reverse pass runs `merge` forward chunks at a time
    if merge > 1:
        fi, pi, valid, g_s, g_d = (a.reshape(a.shape[0] // merge, -1)
                                   for a in (fi, pi, valid, g_s, g_d))

    def step(carry, args):
        acc_x, acc_t = carry
        f, j, ok, gs, gd = args
        x = points[f]
        rows = packed[j]
        _, vjp = jax.vjp(lambda xx, rr: _near_pair_kernel(xx, rr, ok, cfg), x, rows)
        gx, grows = vjp((gs, gd))
        return (acc_x.at[f].add(gx), acc_t.at[j].add(grows)), None

    init = (jnp.zeros_like(points), jnp.zeros_like(packed))
    (g_points, g_packed), _ = jax.lax.scan(step, init, (fi, pi, valid, g_s, g_d))
    return g_points, g_packed, None, None, None


_near_apply.defvjp(_near_apply_fwd, _near_apply_bwd)


def _near_corrections(points, geom, near: NearPairs, want_source, pair_batch):
    """``w (exact - far)`` for each listed pair, in chunks of ``pair_batch`` pairs.

    The per-panel scalars are packed in one (P, F) table so that each pair gathers one row.
    """
    k = near.field_index.shape[0]
    b = max(1, min(int(pair_batch), k))
    nb = -(-k // b)
    merge = max(1, min(NEAR_BWD_MERGE, nb))
    nb = -(-nb // merge) * merge
    pad = nb * b - k
    fi, pi, valid = near.field_index, near.panel_index, near.valid
    if pad:
        fi = jnp.concatenate([fi, jnp.zeros(pad, fi.dtype)])
        pi = jnp.concatenate([pi, jnp.zeros(pad, pi.dtype)])
        valid = jnp.concatenate([valid, jnp.zeros(pad, valid.dtype)])
    t_all = _panel_table(geom)
    packed = jnp.stack([t_all[c] for c in _NEAR_COLUMNS], axis=1)
    cfg = (float(near.near_factor), float(near.far_factor), bool(want_source), merge)
    near_apply = _near_apply if _use_custom_vjp() else _near_apply.fun
    cs, cd = near_apply(points, packed, fi.reshape(nb, b), pi.reshape(nb, b),
                         valid.reshape(nb, b), cfg)
    if want_source:
        return cs.reshape(-1)[:k], cd.reshape(-1)[:k]
    return None, cd.reshape(-1)[:k]


def _exact_matrices(points, geom, groups, want_source, batch_size):
    m = points.shape[0]
    p = geom.area.shape[0]
    b = _default_batch(8 * p, m) if batch_size is None else int(batch_size)
    b = max(1, min(b, m))
    nb = -(-m // b)
    pad = nb * b - m
    padded = jnp.concatenate([points, jnp.broadcast_to(points[:1], (pad, 3))]) if pad else points
    n = p // groups

    @jax.checkpoint
    def block(pts):
        s, d = exact_influence(pts[:, None, :], geom)
        s = jnp.sum(s.reshape(b, groups, n), axis=1)
        d = jnp.sum(d.reshape(b, groups, n), axis=1)
        return s, d

    s, d = jax.lax.map(block, padded.reshape(nb, b, 3))
    return s.reshape(nb * b, n)[:m], d.reshape(nb * b, n)[:m]


def _assemble(field_points, corners, near, want_source, batch_size, pair_batch):
    points = jnp.asarray(field_points, jnp.float64).reshape(-1, 3)
    corners = jnp.asarray(corners, jnp.float64)
    if corners.ndim < 3 or corners.shape[-2:] != (4, 3):
        raise ValueError(f"corners must have shape (..., N, 4, 3), got {corners.shape}")
    n = corners.shape[-3]
    groups = int(np.prod(corners.shape[:-3])) if corners.ndim > 3 else 1
    geom = panel_geometry(corners.reshape(-1, 4, 3))
    if isinstance(near, str):
        if near != "exact":
            raise ValueError(f"near must be a NearPairs or 'exact', got {near!r}")
        s, d = _exact_matrices(points, geom, groups, want_source, batch_size)
        return (s, d) if want_source else d
    if not isinstance(near, NearPairs):
        raise TypeError(f"near must be a NearPairs (find_near_pairs) or 'exact', got {near!r}")
    if near.n_fields != points.shape[0] or near.n_panels != groups * n:
        raise ValueError(
            f"near pairs were built for {near.n_fields} field points x {near.n_panels} panels, "
            f"got {points.shape[0]} x {groups * n}"
        )
    s, d = _far_matrices(points, geom, groups, want_source, batch_size)
    cs, cd = _near_corrections(points, geom, near, want_source, pair_batch)
    col = near.panel_index % n
    d = d.at[near.field_index, col].add(cd)
    if want_source:
        s = s.at[near.field_index, col].add(cs)
        return s, d
    return d


def influence_matrices(field_points, corners, *, near, batch_size=None, pair_batch=1024):
    """Source and doublet influence matrices ``(S (M, N), D (M, N))``.

    ``S[i, j] = sum_g S(x_i, P_gj)``, ``D[i, j] = sum_g D(x_i, P_gj)`` (definitions in the
    module docstring; no 4 pi). ``field_points (M, 3)``; ``corners (N, 4, 3)`` or grouped
    ``(G1, ..., N, 4, 3)``: all leading group axes are summed (key-blade symmetry: blade
    copies; wake: panels of one trailing-edge strip), without materialising the
    ungrouped matrix.

    ``near``: a :class:`NearPairs` from :func:`find_near_pairs` (built outside jit from the
    same-shaped, concrete geometry): far form for all pairs, exact form blended in over the
    band of ``near``; or the string ``"exact"``: exact formula for every pair (small
    problems and tests). ``batch_size``: field points per chunk of the all-pairs pass
    (default about 2^20 pairs per chunk); ``pair_batch``: near pairs per chunk.
    Differentiable (reverse mode checkpointed per chunk) w.r.t. points and corners.
    """
    return _assemble(field_points, corners, near, True, batch_size, pair_batch)


def doublet_matrix(field_points, corners, *, near, batch_size=None, pair_batch=1024):
    """Doublet matrix ``D (M, N)`` only (e.g. the wake); see :func:`influence_matrices`."""
    return _assemble(field_points, corners, near, False, batch_size, pair_batch)
