"""Design parameterisation: a flat design vector x -> a :class:`Propeller` (pure JAX).

The design vector holds **B-spline control-point offsets** added to a base propeller's radial
distributions. For every variable family the offset along the radius is

    s(r) = sum_i B_i(r) a_i          (clamped B-spline of degree p = min(3, n - 1) on [hub, 1],
                                      de Boor 1978, *A Practical Guide to Splines*, ch. IX)

evaluated **at the base table's stations** (the basis matrix ``B[k, i] = B_i(r_k)`` is computed
once with numpy, Cox-de Boor recursion), and applied to the table column as

=========  ===========  ==================================  ===========================
family     column       new value at station k              unit of an offset a_i
=========  ===========  ==================================  ===========================
pitch      P_D          P_D + s                             P/D
skew       skew_deg     skew_deg + s                        deg
chord      c_D          c_D (1 + s)                         relative chord (0.1 = +10 %)
camber     f_c          f_c + s                             f/c
rake       rake_D       rake_D + s                          rake/D
thickness  t_D          t_D (1 + s)                         relative thickness
=========  ===========  ==================================  ===========================

Properties (tested in ``tests/test_parameterisation.py``):

* x = 0 gives the base table **exactly** (``b + 0.0`` and ``b * 1.0`` are exact in IEEE
  arithmetic); the multiplicative families keep a zero tip chord (and its zero thickness)
  exactly zero for every x.
* The basis is non-negative and a partition of unity on [hub, 1] (sum_i B_i(r) = 1), so the
  offset at any station lies between the smallest and the largest control offset; with bounds
  ``lower > -1`` the chord and thickness stay positive.
* The control point i sits at its Greville abscissa ``(t_{i+1} + ... + t_{i+p}) / p`` (the
  radius where B_i has most influence; :func:`variable_labels` reports it).
* ``to_propeller`` is linear in x for every family (so differentiable everywhere, jit-able,
  vmap-able); everything that needs concrete values (:func:`check_design`) is separate.

The ordering of x: families in ``space.families`` order, control points by increasing radius
within a family.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import jax.numpy as jnp
import numpy as np

from diffprop._pytree import pytree_dataclass, replace, static_field
from diffprop.errors import CaseError
from diffprop.geometry.propeller import Propeller

__all__ = [
    "FAMILIES",
    "FAMILY_COLUMN",
    "FAMILY_UNIT",
    "MULTIPLICATIVE",
    "DEFAULT_BOUNDS",
    "DEFAULT_FAMILIES",
    "DesignSpace",
    "make_design_space",
    "bspline_basis",
    "design_vector",
    "to_propeller",
    "station_offsets",
    "offsets_at",
    "bounds",
    "unflatten",
    "flatten",
    "variable_labels",
    "check_design",
]

FAMILIES = ("pitch", "skew", "chord", "camber", "rake", "thickness")
DEFAULT_FAMILIES = ("pitch", "skew", "chord", "camber")
FAMILY_COLUMN = {"pitch": "P_D", "skew": "skew_deg", "chord": "c_D", "camber": "f_c",
                 "rake": "rake_D", "thickness": "t_D"}
FAMILY_UNIT = {"pitch": "P/D", "skew": "deg", "chord": "relative c/D", "camber": "f/c",
               "rake": "rake/D", "thickness": "relative t/D"}
MULTIPLICATIVE = ("chord", "thickness")
DEFAULT_BOUNDS = {"pitch": (-0.15, 0.15), "skew": (-15.0, 15.0), "chord": (-0.2, 0.2),
                  "camber": (-0.02, 0.02), "rake": (-0.05, 0.05), "thickness": (-0.2, 0.2)}
DEFAULT_CONTROL_POINTS = 5
MAX_CONTROL_POINTS = 30


@pytree_dataclass
class DesignSpace:
    """Base propeller (leaves) plus the hashable description of the design variables.

    base            the propeller at x = 0
    families        variable families, a subset of :data:`FAMILIES`, in x order
    degrees         B-spline degree per family
    knots           clamped knot vector per family (r/R, from hub to 1)
    control_r_R     Greville abscissa of each control point per family (r/R)
    lower, upper    bounds of each control offset per family (family units)
    basis           per family the matrix B[k][i] = B_i(r_k) at the base table stations
    station_r_R     the base table stations the basis was evaluated at

    Build with :func:`make_design_space`. Everything but ``base`` is static (tuples), so a
    ``DesignSpace`` can be passed straight into ``jax.jit``-ed functions.
    """

    base: Propeller
    families: tuple = static_field(default=())
    degrees: tuple = static_field(default=())
    knots: tuple = static_field(default=())
    control_r_R: tuple = static_field(default=())
    lower: tuple = static_field(default=())
    upper: tuple = static_field(default=())
    basis: tuple = static_field(default=())
    station_r_R: tuple = static_field(default=())

    @property
    def sizes(self) -> tuple[int, ...]:
        return tuple(len(r) for r in self.control_r_R)

    @property
    def size(self) -> int:
        return int(sum(self.sizes))


# ---- B-spline basis (numpy, concrete) -------------------------------------------------------

def clamped_knots(n_control: int, start: float, end: float) -> tuple[np.ndarray, int]:
    """Clamped knot vector with uniform interior knots on [start, end]; returns (knots, p).

    Degree p = min(3, n_control - 1); n_control - p - 1 interior knots; the end knots are
    repeated p + 1 times so the spline interpolates the end control values.
    """
    if n_control < 1:
        raise ValueError("need at least one control point")
    p = min(3, n_control - 1)
    interior = np.linspace(start, end, n_control - p + 1)[1:-1]
    knots = np.concatenate([np.full(p + 1, start), interior, np.full(p + 1, end)])
    return knots, p


def bspline_basis(knots, degree: int, x) -> np.ndarray:
    """All B-spline basis functions B_{i,p}(x), shape (len(x), len(knots) - p - 1).

    Cox-de Boor recursion (de Boor 1978, ch. IX, eq. 14):
    ``B_{i,0} = 1 on [t_i, t_{i+1})``;
    ``B_{i,k} = (x - t_i) / (t_{i+k} - t_i) B_{i,k-1}
    + (t_{i+k+1} - x) / (t_{i+k+1} - t_{i+1}) B_{i+1,k-1}``
    (terms with a zero denominator are 0). The right end x = t_last belongs to the last
    non-empty interval, so the basis is a partition of unity on the closed interval.
    """
    t = np.asarray(knots, dtype=float)
    x = np.atleast_1d(np.asarray(x, dtype=float))
    n_int = len(t) - 1
    b = np.zeros((len(x), n_int))
    last = int(np.flatnonzero(t[1:] > t[:-1])[-1])            # last non-empty interval
    for i in range(n_int):
        if t[i + 1] > t[i]:
            inside = (x >= t[i]) & (x < t[i + 1])
            if i == last:
                inside |= x == t[i + 1]
            b[:, i] = inside
    for k in range(1, degree + 1):
        nb = np.zeros((len(x), n_int - k))
        for i in range(n_int - k):
            d1 = t[i + k] - t[i]
            d2 = t[i + k + 1] - t[i + 1]
            if d1 > 0:
                nb[:, i] += (x - t[i]) / d1 * b[:, i]
            if d2 > 0:
                nb[:, i] += (t[i + k + 1] - x) / d2 * b[:, i + 1]
        b = nb
    return b


def greville_abscissae(knots, degree: int) -> np.ndarray:
    """Greville abscissae ``(t_{i+1} + ... + t_{i+p}) / p`` (the knot itself for p = 0)."""
    t = np.asarray(knots, dtype=float)
    n = len(t) - degree - 1
    if degree == 0:
        return 0.5 * (t[:n] + t[1:n + 1])
    g = np.array([t[i + 1:i + degree + 1].mean() for i in range(n)])
    g[0], g[-1] = t[0], t[-1]          # clamped ends: exactly the end knots (no rounding)
    return g


# ---- construction --------------------------------------------------------------------------

def _per_family(value, families, default, what):
    if isinstance(value, Mapping):
        unknown = [k for k in value if k not in families]
        if unknown:
            raise CaseError(f"design: {what} given for '{unknown[0]}', which is not a design "
                            f"family here (families: {', '.join(families)})")
        return {f: value.get(f, default[f] if isinstance(default, Mapping) else default)
                for f in families}
    return {f: (value if value is not None else
                (default[f] if isinstance(default, Mapping) else default)) for f in families}


def make_design_space(propeller: Propeller, families: Sequence[str] = DEFAULT_FAMILIES, *,
                      control_points: int | Mapping[str, int] = DEFAULT_CONTROL_POINTS,
                      bounds: Mapping[str, tuple[float, float]] | None = None) -> DesignSpace:
    """The design space of ``propeller`` (concrete) with the given families.

    ``control_points``: number of B-spline control points, one int for all families or a dict
    family -> int (1 .. 30; degree min(3, n - 1); 1 = a uniform offset over the radius).
    ``bounds``: dict family -> (lower, upper) offsets (family units, lower <= 0 <= upper so that
    the base design is admissible; chord and thickness lower > -1); missing families take
    :data:`DEFAULT_BOUNDS`.
    """
    families = tuple(families)
    if not families:
        raise CaseError(f"design: no design families (known: {', '.join(FAMILIES)})")
    for f in families:
        if f not in FAMILIES:
            raise CaseError(f"design: unknown family '{f}' (known: {', '.join(FAMILIES)})")
    if len(set(families)) != len(families):
        raise CaseError(f"design: family listed twice in {', '.join(families)}")
    counts = _per_family(control_points, families, DEFAULT_CONTROL_POINTS, "control_points")
    bnds = _per_family(bounds or {}, families, DEFAULT_BOUNDS, "bounds")

    r = np.asarray(propeller.table.r_R, dtype=float)
    hub = float(np.asarray(propeller.hub_radius_ratio))
    if r[0] < hub or r[-1] > 1.0:
        raise CaseError(f"design: table stations {r[0]:g} .. {r[-1]:g} lie outside the blade "
                        f"[hub {hub:g}, 1]")
    degrees, knots, radii, lower, upper, basis = [], [], [], [], [], []
    for f in families:
        n = counts[f]
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not (
                1 <= n <= MAX_CONTROL_POINTS):
            raise CaseError(f"design: control_points for '{f}' = {n!r} (allowed: integer 1 .. "
                            f"{MAX_CONTROL_POINTS})")
        t, p = clamped_knots(int(n), hub, 1.0)
        lo, hi = (float(v) for v in bnds[f])
        if not (np.isfinite(lo) and np.isfinite(hi) and lo <= 0.0 <= hi and lo < hi):
            raise CaseError(f"design: bounds for '{f}' = ({lo:g}, {hi:g}) (allowed: finite, "
                            "lower <= 0 <= upper, lower < upper)")
        if f in MULTIPLICATIVE and lo <= -1.0:
            raise CaseError(f"design: lower bound for '{f}' = {lo:g} (allowed: > -1, a "
                            "relative change that keeps it positive)")
        b = bspline_basis(t, p, r)
        degrees.append(p)
        knots.append(tuple(float(v) for v in t))
        radii.append(tuple(float(v) for v in greville_abscissae(t, p)))
        lower.append((lo,) * int(n))
        upper.append((hi,) * int(n))
        basis.append(tuple(tuple(float(v) for v in row) for row in b))
    return DesignSpace(base=propeller, families=families, degrees=tuple(degrees),
                       knots=tuple(knots), control_r_R=tuple(radii), lower=tuple(lower),
                       upper=tuple(upper), basis=tuple(basis),
                       station_r_R=tuple(float(v) for v in r))


# ---- the map x -> propeller (pure JAX) ------------------------------------------------------

def design_vector(space: DesignSpace) -> jnp.ndarray:
    """x0 = 0: the base propeller."""
    return jnp.zeros(space.size)


def unflatten(space: DesignSpace, x) -> dict:
    """x -> {family: control offsets (n_f,)} (slices; works on tracers)."""
    x = jnp.asarray(x, dtype=float)
    if x.shape != (space.size,):
        raise ValueError(f"design vector has shape {x.shape}; this space needs ({space.size},)")
    out, start = {}, 0
    for f, n in zip(space.families, space.sizes, strict=True):
        out[f] = x[start:start + n]
        start += n
    return out


def flatten(space: DesignSpace, offsets: Mapping[str, object]) -> jnp.ndarray:
    """{family: control offsets} -> x; every family of the space must be present."""
    missing = [f for f in space.families if f not in offsets]
    extra = [f for f in offsets if f not in space.families]
    if missing or extra:
        raise ValueError(f"offsets must have exactly the families {', '.join(space.families)}"
                         f" (missing: {missing}, extra: {extra})")
    parts = []
    for f, n in zip(space.families, space.sizes, strict=True):
        a = jnp.asarray(offsets[f], dtype=float)
        if a.shape != (n,):
            raise ValueError(f"offsets['{f}'] has shape {a.shape}; needs ({n},)")
        parts.append(a)
    return jnp.concatenate(parts)


def station_offsets(space: DesignSpace, x) -> dict:
    """{family: s(r_k) at the base stations} = B a (linear in x)."""
    offsets = unflatten(space, x)
    return {f: jnp.asarray(np.asarray(b, dtype=float)) @ offsets[f]
            for f, b in zip(space.families, space.basis, strict=True)}


def offsets_at(space: DesignSpace, x, r_R) -> dict:
    """{family: s(r)} at arbitrary **concrete** radii ``r_R`` (r/R in [hub, 1]); linear in x.

    The smooth B-spline offset itself, not its radial interpolation through the table
    stations (pchip for chord and thickness; a linear-in-data spline for pitch, camber, skew
    and rake, see docs/sections.md).
    """
    r = np.asarray(r_R, dtype=float)
    lo = space.knots[0][0] if space.knots else 0.0
    if r.size and (r.min() < lo - 1e-12 or r.max() > 1.0 + 1e-12):
        raise ValueError(f"offsets_at: radii {r.min():g} .. {r.max():g} outside [{lo:g}, 1]")
    r = np.clip(r, lo, 1.0)
    offsets = unflatten(space, x)
    out = {}
    for f, t, p in zip(space.families, space.knots, space.degrees, strict=True):
        b = bspline_basis(np.asarray(t), p, r.reshape(-1))
        out[f] = (jnp.asarray(b) @ offsets[f]).reshape(r.shape)
    return out


def to_propeller(space: DesignSpace, x) -> Propeller:
    """The propeller of design ``x`` (pure, jit-able, linear in x; module table of rules).

    Additive families: ``y = y_base + B a``; multiplicative (chord, thickness):
    ``y = y_base (1 + B a)``. Columns of families not in the space are the base's.
    """
    table = space.base.table
    changes = {}
    for f, s in station_offsets(space, x).items():
        column = FAMILY_COLUMN[f]
        base = getattr(table, column)
        changes[column] = base * (1.0 + s) if f in MULTIPLICATIVE else base + s
    return replace(space.base, table=replace(table, **changes))


def bounds(space: DesignSpace) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) of every design variable, arrays of shape (space.size,)."""
    lo = np.array([v for fam in space.lower for v in fam], dtype=float)
    hi = np.array([v for fam in space.upper for v in fam], dtype=float)
    return lo, hi


def variable_labels(space: DesignSpace) -> list[tuple[str, float]]:
    """(family, r/R of the control point) for every design variable, in x order."""
    return [(f, r) for f, radii in zip(space.families, space.control_r_R, strict=True)
            for r in radii]


# ---- admissibility (concrete) ---------------------------------------------------------------

def check_design(space: DesignSpace, x) -> None:
    """Raise a one-line :class:`CaseError` unless ``x`` is admissible.

    Admissible: right length, finite, every offset within its bounds, and at every base
    station pitch P/D > 0, chord c/D > 0 (except an exactly zero tip chord, which stays 0) and
    thickness t/D > 0 where the base thickness is > 0. The message names the family, the
    control point (index and r/R; for a station violation the control point with the largest
    basis weight there) and the allowed range.
    """
    x = np.asarray(x, dtype=float)
    if x.shape != (space.size,):
        raise CaseError(f"design: vector has shape {x.shape}; this space needs ({space.size},)")
    labels = variable_labels(space)
    lo, hi = bounds(space)
    for k in range(space.size):
        f, r = labels[k]
        i = k - sum(space.sizes[:space.families.index(f)])
        if not np.isfinite(x[k]):
            raise CaseError(f"design: {f}[{i}] (r/R = {r:.4g}) = {x[k]} is not finite")
        if not lo[k] <= x[k] <= hi[k]:
            raise CaseError(f"design: {f}[{i}] (r/R = {r:.4g}) = {x[k]:.6g} is out of bounds "
                            f"(allowed: {lo[k]:g} .. {hi[k]:g} {FAMILY_UNIT[f]})")
    prop = to_propeller(space, x)
    base = space.base.table
    rules = (("pitch", "P_D", np.ones(len(space.station_r_R), dtype=bool)),
             ("chord", "c_D", np.asarray(base.c_D) > 0.0),
             ("thickness", "t_D", np.asarray(base.t_D) > 0.0))
    for f, column, where in rules:
        if f not in space.families:
            continue
        y = np.asarray(getattr(prop.table, column))
        bad = np.flatnonzero(where & ~(y > 0.0))
        if bad.size:
            j = int(bad[0])
            fi = space.families.index(f)
            weights = np.asarray(space.basis[fi])[j]
            i = int(np.argmax(weights))
            raise CaseError(
                f"design: {f} control point {f}[{i}] (r/R = {space.control_r_R[fi][i]:.4g}) "
                f"makes {column} = {y[j]:.6g} at station r/R = {space.station_r_R[j]:g} "
                f"(allowed: > 0)")
