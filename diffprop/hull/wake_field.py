"""The vehicle's wake in the propeller disc: a :class:`WakeField` on an (r/R, theta) grid.

Conventions (issue 28, the wake-table contract):

* ``theta = 0`` at 12 o'clock (toward the free surface), **positive clockwise seen from aft**
  (viewer downstream of the propeller looking forward).
* velocities are divided by the ship speed V_S: ``vx`` axial (positive downstream, the
  direction of the inflow to the propeller), ``vt`` tangential, **positive toward +theta**
  (clockwise seen from aft), ``vr`` radial, positive outward.
* the field is the **effective** wake: scaled so that its volumetric mean of vx over the disc
  from the hub to the tip is ``1 - w``,

      1 - w = int_{r_h}^{1} int_0^{2 pi} vx r dtheta dr / int_{r_h}^{1} int_0^{2 pi} r dtheta dr

  (:func:`volumetric_mean_axial`; r in units of R).

Between grid points the field is the bilinear interpolant (linear in r, linear and periodic in
theta) that :func:`sample` returns, and every mean here is the exact mean of that interpolant:
the theta mean is the periodic trapezoid rule, and the radial integral of the piecewise-linear
mean times r is done exactly segment by segment. Hence the volumetric mean of a scaled field
equals ``1 - w`` to rounding, and a table is reproduced exactly at its nodes.

Propeller frame (docs/architecture.md): seen from aft +y is at 12 o'clock at blade angle 0 and +z
at 9 o'clock, so the architecture's theta (from +y toward +z) runs **counter-clockwise** seen from
aft, opposite to the wake's. ``blade_angle`` is the wake angle of blade 0's generator line
(advancing as +2 pi n t for a right-handed propeller, -2 pi n t for a left-handed one); a
blade-fixed point at frame angle theta_b sits at wake angle ``blade_angle - theta_b``
(:func:`wake_theta`) for both hands, and the wake's tangential velocity along increasing frame
angle is ``-vt`` (:func:`sample_in_propeller_frame`). The tangential speed a blade section sees is
``omega r - rotation * vt V_S`` (rotation = +1 right-handed).

This module imports nothing from :mod:`diffprop.bem`; the solver takes plain arrays from
:func:`circumferential_mean` or :func:`sample`.
"""

from __future__ import annotations

import math
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from diffprop._pytree import pytree_dataclass, replace, static_field
from diffprop.errors import CaseError

#: the + arrangement of four stern planes (2 vertical, 2 horizontal; paper section 4.1)
CRUCIFORM_PLANE_ANGLES_DEG = (0.0, 90.0, 180.0, 270.0)
#: radial range a wake table may cover (r/R)
TABLE_RADIUS_RANGE = (0.0, 1.2)
TABLE_COLUMNS = ("r_R", "theta_deg", "vx_VS", "vt_VS", "vr_VS")
#: allowed ranges of the table's velocity columns (velocity / V_S)
TABLE_AXIAL_RANGE = (0.0, 2.0)          # 0 < vx_VS <= 2
TABLE_CROSSFLOW_LIMIT = 1.0             # |vt_VS|, |vr_VS| <= 1
#: a table that is checked (rescale=False) must meet 1 - w to this
TABLE_MEAN_TOLERANCE = 1e-3


@pytree_dataclass
class WakeField:
    """Effective wake on a tensor grid (all velocities / V_S).

    radius_ratio      (NR,) r/R, strictly increasing; covers hub_radius_ratio..1
    theta_rad         (NT,) strictly increasing in [0, 2 pi), theta_rad[0] = 0; periodic
                      (theta = 0 at 12 o'clock, positive clockwise seen from aft)
    axial             (NR, NT) vx / V_S
    tangential        (NR, NT) vt / V_S, positive toward +theta
    radial            (NR, NT) vr / V_S, positive outward
    hub_radius_ratio  lower end of the volumetric mean (the upper end is the tip, r/R = 1)
    source            "cruciform model", "uniform model" or the table's file name
    """

    radius_ratio: jnp.ndarray
    theta_rad: jnp.ndarray
    axial: jnp.ndarray
    tangential: jnp.ndarray
    radial: jnp.ndarray
    hub_radius_ratio: jnp.ndarray
    source: str = static_field(default="table")


# ---- quadrature of the bilinear interpolant ------------------------------------------------------
def _theta_weights(theta):
    """Periodic trapezoid weights / (2 pi): the exact theta mean of the periodic linear
    interpolant through the nodes (any spacing)."""
    nxt = jnp.roll(theta, -1).at[-1].add(2.0 * jnp.pi)
    prv = jnp.roll(theta, 1).at[0].add(-2.0 * jnp.pi)
    return 0.5 * (nxt - prv) / (2.0 * jnp.pi)


def _theta_mean(field: WakeField, values):
    return values @ _theta_weights(field.theta_rad)


def _radial_moment(radius, mean, lo, hi):
    """Exact ``int_lo^hi m(r) r dr`` for the piecewise-linear m through (radius, mean)."""
    r0, r1 = radius[:-1], radius[1:]
    m0, m1 = mean[:-1], mean[1:]
    a = jnp.clip(lo, r0, r1)
    b = jnp.clip(hi, r0, r1)
    slope = (m1 - m0) / (r1 - r0)
    sq = 0.5 * (b * b - a * a)
    cube = (b**3 - a**3) / 3.0
    return jnp.sum(m0 * sq + slope * (cube - r0 * sq))


@jax.jit
def volumetric_mean_axial(field: WakeField):
    """Volumetric mean of vx / V_S over hub..tip (module docstring; the effective 1 - w).

    Exact for the bilinear interpolant; pure jnp (differentiable in every leaf)."""
    mean_r = _theta_mean(field, field.axial)
    hub = field.hub_radius_ratio
    return (_radial_moment(field.radius_ratio, mean_r, hub, 1.0)
            / (0.5 * (1.0 - hub * hub)))


def scale_to_wake_fraction(field: WakeField, wake_fraction) -> WakeField:
    """The field with vx multiplied so that its volumetric mean is ``1 - wake_fraction``
    (vt and vr unchanged)."""
    factor = (1.0 - wake_fraction) / volumetric_mean_axial(field)
    return replace(field, axial=field.axial * factor)


@jax.jit
def circumferential_mean(field: WakeField, radius_ratio):
    """``(vx_mean, vt_mean, vr_mean)`` at ``radius_ratio`` (any shape): the theta means of the
    three components (periodic trapezoid, exact for the interpolant), linear in r between grid
    radii. vt_mean keeps the wake convention (positive clockwise seen from aft). Pure jnp."""
    r = jnp.asarray(radius_ratio, dtype=float)
    out = []
    for comp in (field.axial, field.tangential, field.radial):
        m = _theta_mean(field, comp)
        out.append(jnp.interp(r, field.radius_ratio, m, left=jnp.nan, right=jnp.nan))
    return tuple(out)


@partial(jax.jit, static_argnames="component")
def harmonics(field: WakeField, orders, component: str = "axial"):
    """Circumferential harmonics of one component at each grid radius.

    ``v(r, theta) = v_0(r) + sum_k A_k(r) cos(k theta - phi_k(r))``:
    ``c_k = (1 / 2 pi) int v exp(-i k theta) dtheta`` (periodic trapezoid),
    ``A_0 = c_0``, ``A_k = 2 |c_k|``, ``phi_k = -arg c_k``. Returns ``(amplitude, phase_rad)``,
    each ``(NR, len(orders))``. On a uniform theta grid this is the DFT, so a field with M-fold
    symmetry on a grid of a multiple of M points has only orders that are multiples of M."""
    values = {"axial": field.axial, "tangential": field.tangential,
              "radial": field.radial}[component]
    k = jnp.asarray(orders, dtype=float)
    w = _theta_weights(field.theta_rad)
    phase = k[:, None] * field.theta_rad[None, :]
    re = values @ (w[None, :] * jnp.cos(phase)).T
    im = -(values @ (w[None, :] * jnp.sin(phase)).T)
    modulus = jnp.sqrt(re * re + im * im)
    amplitude = jnp.where(k[None, :] == 0.0, re, 2.0 * modulus)
    return amplitude, -jnp.arctan2(im, re)


@jax.jit
def distortion_coefficient(field: WakeField):
    """DC(r) = (vx_max(r) - vx_min(r)) / vx_mean(r) at each grid radius.

    The peak-to-peak circumferential variation of the axial velocity over its circumferential
    mean at that radius (the definition of issue 28). It is not the harmonic-based
    Hadler-Cheng/ITTC non-uniformity measure; :func:`harmonics` gives those amplitudes."""
    return ((jnp.max(field.axial, axis=1) - jnp.min(field.axial, axis=1))
            / _theta_mean(field, field.axial))


# ---- sampling ----------------------------------------------------------------------------------
@jax.jit
def sample(field: WakeField, r_R, theta_rad):
    """``(vx, vt, vr) / V_S`` at broadcasting ``r_R`` and ``theta_rad`` (wake convention).

    Bilinear interpolation (jax.scipy RegularGridInterpolator) on the grid closed periodically
    in theta; theta is taken modulo 2 pi. Outside the grid's radial range the result is NaN
    (never clipped). Pure jnp: differentiable in r_R, theta_rad and the field's leaves."""
    from jax.scipy.interpolate import RegularGridInterpolator

    r, th = jnp.broadcast_arrays(jnp.asarray(r_R, dtype=float),
                                 jnp.asarray(theta_rad, dtype=float))
    th = jnp.mod(th, 2.0 * jnp.pi)
    theta_closed = jnp.concatenate([field.theta_rad, jnp.array([2.0 * jnp.pi])])
    points = jnp.stack([r.ravel(), th.ravel()], axis=-1)
    out = []
    for comp in (field.axial, field.tangential, field.radial):
        closed = jnp.concatenate([comp, comp[:, :1]], axis=1)
        interp = RegularGridInterpolator((field.radius_ratio, theta_closed), closed,
                                         method="linear", bounds_error=False,
                                         fill_value=jnp.nan)
        out.append(interp(points).reshape(r.shape))
    return tuple(out)


def wake_theta(theta_frame_rad, blade_angle_rad):
    """Wake angle (clockwise from 12 o'clock seen from aft, in [0, 2 pi)) of a blade-fixed point
    at architecture frame angle ``theta_frame_rad`` (from +y toward +z) when blade 0's generator
    line is at wake angle ``blade_angle_rad`` (module docstring; either hand)."""
    return jnp.mod(jnp.asarray(blade_angle_rad) - jnp.asarray(theta_frame_rad), 2.0 * jnp.pi)


def sample_in_propeller_frame(field: WakeField, r_R, theta_frame_rad, blade_angle_rad):
    """``(vx, v_theta_frame, vr) / V_S`` at blade-fixed points: v_theta_frame is the component
    along increasing architecture angle (from +y toward +z), ``-vt`` of the wake convention."""
    vx, vt, vr = sample(field, r_R, wake_theta(theta_frame_rad, blade_angle_rad))
    return vx, -vt, vr


# ---- built-in model wakes ----------------------------------------------------------------------
def _check_model_inputs(wake_fraction, hub_radius_ratio):
    w, h = float(wake_fraction), float(hub_radius_ratio)
    if not (math.isfinite(w) and 0.0 <= w < 1.0):
        raise CaseError(f"wake_fraction = {w:g} is out of range (allowed: 0 <= w < 1)")
    if not (math.isfinite(h) and 0.0 < h < 1.0):
        raise CaseError(f"hub_radius_ratio = {h:g} is out of range (allowed: 0 < r_h/R < 1)")
    return w, h


def uniform_wake(wake_fraction, hub_radius_ratio, radial_points: int = 11,
                 theta_points: int = 72) -> WakeField:
    """A uniform axial inflow ``vx = 1 - w`` (no swirl): the open-water limit."""
    w, h = _check_model_inputs(wake_fraction, hub_radius_ratio)
    r = jnp.linspace(h, 1.0, radial_points)
    th = jnp.arange(theta_points) * (2.0 * jnp.pi / theta_points)
    zeros = jnp.zeros((radial_points, theta_points))
    return WakeField(radius_ratio=r, theta_rad=th, axial=zeros + (1.0 - w), tangential=zeros,
                     radial=zeros, hub_radius_ratio=jnp.asarray(h), source="uniform model")


@partial(jax.jit, static_argnums=tuple(range(2, 11)))
def _cruciform_field(w, h, plane_angles_deg, power_law_exponent, deficit_depth, deficit_width_deg,
                     reference_radius_ratio, depth_exponent, width_exponent, radial_points,
                     theta_points) -> WakeField:
    """The cruciform model's grid (:func:`cruciform_wake`), one compiled program."""
    r = h + (1.0 - h) * jnp.linspace(0.0, 1.0, radial_points)
    th = jnp.arange(theta_points) * (2.0 * jnp.pi / theta_points)
    depth = deficit_depth * (reference_radius_ratio / r) ** depth_exponent
    width = jnp.deg2rad(deficit_width_deg) * (reference_radius_ratio / r) ** width_exponent
    deficit = jnp.zeros((radial_points, theta_points))
    for angle in plane_angles_deg:
        d_theta = jnp.mod(th - math.radians(angle) + jnp.pi, 2.0 * jnp.pi) - jnp.pi
        deficit = deficit + depth[:, None] * jnp.exp(
            -0.5 * (d_theta[None, :] / width[:, None]) ** 2)
    profile = jnp.broadcast_to((r**power_law_exponent)[:, None], deficit.shape)
    zeros = jnp.zeros_like(deficit)

    def field(axial):
        return WakeField(radius_ratio=r, theta_rad=th, axial=axial, tangential=zeros,
                         radial=zeros, hub_radius_ratio=h, source="cruciform model")

    c = ((1.0 - w) + volumetric_mean_axial(field(deficit))) / volumetric_mean_axial(field(profile))
    return field(c * profile - deficit)


def cruciform_wake(wake_fraction, hub_radius_ratio, stern_planes: int = 4, *,
                   plane_angles_deg=None, power_law_exponent: float = 1.0 / 7.0,
                   deficit_depth: float = 0.15, deficit_width_deg: float = 5.0,
                   reference_radius_ratio: float = 0.7, depth_exponent: float = 0.5,
                   width_exponent: float = 1.0, radial_points: int = 41,
                   theta_points: int = 720) -> WakeField:
    """Built-in MODEL wake of a vehicle with cruciform stern planes (not a measured wake).

    A radial power-law profile with Gaussian deficits behind the stern planes:

        vx(r, theta) = C r^n - sum_k d(r) exp(-(theta - theta_k)^2 / (2 s(r)^2)),   vt = vr = 0

    with ``n = power_law_exponent`` (1/7, the turbulent boundary-layer profile, r in R),
    ``d(r) = deficit_depth (r_ref / r)^depth_exponent`` and
    ``s(r) = deficit_width_deg (r_ref / r)^width_exponent`` (0.15 V_S deep and 5 deg rms wide
    at r_ref = 0.7R; deeper and wider inboard: width_exponent = 1 keeps the deficit's
    physical width r s constant, like the plane wake of a plane), theta - theta_k wrapped to
    (-pi, pi]. The planes are at ``plane_angles_deg``, by default evenly spaced from 12 o'clock,
    for 4 planes the + arrangement 0, 90, 180, 270 deg (2 vertical, 2 horizontal; paper section
    4.1). C is chosen so that the volumetric mean over hub..tip is exactly 1 - w (C enters
    linearly). With 4 planes the field has harmonics 4, 8, 12, ... only (``theta_points`` a
    multiple of the plane count keeps that exact on the grid).

    The depth, width and exponents are modelling assumptions (the paper's Fig. 7 shows a nearly
    uniform stern flow and no numbers); the deficit magnitude is typical of appendage wakes.
    """
    w, h = _check_model_inputs(wake_fraction, hub_radius_ratio)
    if plane_angles_deg is None:
        plane_angles_deg = tuple(360.0 * k / stern_planes for k in range(stern_planes))
    if len(plane_angles_deg) != stern_planes:
        raise CaseError(f"cruciform_wake: {len(plane_angles_deg)} plane angles for "
                        f"{stern_planes} stern planes")
    result = _cruciform_field(jnp.asarray(w), jnp.asarray(h), tuple(map(float, plane_angles_deg)),
                              float(power_law_exponent), float(deficit_depth),
                              float(deficit_width_deg), float(reference_radius_ratio),
                              float(depth_exponent), float(width_exponent), int(radial_points),
                              int(theta_points))
    vmin = float(jnp.min(result.axial))
    if vmin <= 0.0:
        raise CaseError(f"cruciform_wake: w = {w:g} with deficit_depth = {deficit_depth:g} gives "
                        f"vx/V_S = {vmin:.3g} <= 0 somewhere (allowed: a positive axial inflow)")
    return result


# ---- tables -------------------------------------------------------------------------------------
def _row_error(file, column, row, value, allowed):
    return CaseError(f"{file}: column '{column}' row {row} = {value:g} is out of range "
                     f"(allowed: {allowed})")


def wake_from_columns(columns: dict, hub_radius_ratio, file: str = "wake table") -> WakeField:
    """A wake table's columns (:data:`TABLE_COLUMNS`, one entry per row) as a field, not scaled.

    The CSV reader is :func:`diffprop.io.behind_case.wake_from_table` (io sits above hull).
    Validation (one-line :class:`CaseError` naming ``file``, column, row and the allowed range):
    r_R in (0, 1.2], theta_deg in [0, 360], vx_VS in (0, 2], |vt_VS|, |vr_VS| <= 1; the rows form
    a full regular grid (every r_R with every theta_deg, each pair once, in any row order) with at
    least 2 radii and 4 angles; theta covers 0..360 once: theta_deg = 0 is present and a 360 column,
    if given, must repeat the 0 column (it is then dropped); r_R must cover hub..1.
    """
    for c in TABLE_COLUMNS:
        if c not in columns:
            raise CaseError(f"{file}: missing column '{c}' (has: {', '.join(columns)})")
    cols = {c: np.asarray(columns[c], dtype=float) for c in TABLE_COLUMNS}
    r, t = cols["r_R"], cols["theta_deg"]
    lo, hi = TABLE_RADIUS_RANGE
    checks = (("r_R", r, lambda v: (v > lo) & (v <= hi), f"> {lo:g}, <= {hi:g}"),
              ("theta_deg", t, lambda v: (v >= 0.0) & (v <= 360.0), ">= 0, <= 360"),
              ("vx_VS", cols["vx_VS"], lambda v: (v > TABLE_AXIAL_RANGE[0])
               & (v <= TABLE_AXIAL_RANGE[1]), f"> 0, <= {TABLE_AXIAL_RANGE[1]:g}"),
              ("vt_VS", cols["vt_VS"], lambda v: np.abs(v) <= TABLE_CROSSFLOW_LIMIT,
               f"|vt_VS| <= {TABLE_CROSSFLOW_LIMIT:g}"),
              ("vr_VS", cols["vr_VS"], lambda v: np.abs(v) <= TABLE_CROSSFLOW_LIMIT,
               f"|vr_VS| <= {TABLE_CROSSFLOW_LIMIT:g}"))
    for name, values, ok, allowed in checks:
        bad = np.flatnonzero(~ok(values))
        if bad.size:
            raise _row_error(file, name, bad[0] + 1, values[bad[0]], allowed)
    radii, ri = np.unique(r, return_inverse=True)
    angles, ti = np.unique(t, return_inverse=True)
    if radii.size < 2:
        raise CaseError(f"{file}: column 'r_R' has {radii.size} distinct value "
                        "(allowed: >= 2 radii)")
    seen = np.full((radii.size, angles.size), -1)
    for row, (i, j) in enumerate(zip(ri, ti, strict=True)):
        if seen[i, j] >= 0:
            raise CaseError(f"{file}: row {row + 1} repeats r_R = {r[row]:g}, theta_deg = "
                            f"{t[row]:g} of row {seen[i, j] + 1} (allowed: each grid point once)")
        seen[i, j] = row
    missing = np.argwhere(seen < 0)
    if missing.size:
        i, j = missing[0]
        raise CaseError(f"{file}: not a full regular grid: no row for r_R = {radii[i]:g}, "
                        f"theta_deg = {angles[j]:g} (allowed: every r_R with every theta_deg)")
    grids = {c: cols[c][seen] for c in ("vx_VS", "vt_VS", "vr_VS")}
    if angles[0] != 0.0:
        raise CaseError(f"{file}: column 'theta_deg' starts at {angles[0]:g} (allowed: the grid "
                        "covers 0..360 once, starting at theta_deg = 0)")
    if angles[-1] == 360.0:
        for c, g in grids.items():
            diff = np.abs(g[:, -1] - g[:, 0])
            if np.any(diff > 1e-9 * np.maximum(1.0, np.abs(g[:, 0]))):
                i = int(np.argmax(diff))
                raise CaseError(f"{file}: column '{c}' row {seen[i, -1] + 1} at theta_deg = 360 "
                                "differs from theta_deg = 0 (allowed: periodic, equal values)")
        grids = {c: g[:, :-1] for c, g in grids.items()}
        angles = angles[:-1]
    if angles.size < 4:
        raise CaseError(f"{file}: column 'theta_deg' has {angles.size} distinct angles in "
                        "[0, 360) (allowed: >= 4)")
    hub = float(hub_radius_ratio)
    if radii[0] > hub + 1e-12 or radii[-1] < 1.0 - 1e-12:
        raise CaseError(f"{file}: column 'r_R' spans {radii[0]:g}..{radii[-1]:g} (allowed: it "
                        f"must cover the hub {hub:g} to the tip 1)")
    return WakeField(radius_ratio=jnp.asarray(radii), theta_rad=jnp.deg2rad(jnp.asarray(angles)),
                     axial=jnp.asarray(grids["vx_VS"]), tangential=jnp.asarray(grids["vt_VS"]),
                     radial=jnp.asarray(grids["vr_VS"]), hub_radius_ratio=jnp.asarray(hub),
                     source=file)


def check_wake_fraction(field: WakeField, wake_fraction, file: str = "wake table") -> None:
    """One-line error unless the field's volumetric mean is 1 - w to
    :data:`TABLE_MEAN_TOLERANCE` (for a table that is checked rather than rescaled)."""
    mean = float(volumetric_mean_axial(field))
    w = float(wake_fraction)
    if abs(mean - (1.0 - w)) > TABLE_MEAN_TOLERANCE:
        raise CaseError(f"{file}: volumetric mean of vx_VS over hub..tip = {mean:.6g}, but "
                        f"1 - wake_fraction = {1.0 - w:.6g} (allowed: within "
                        f"{TABLE_MEAN_TOLERANCE:g})")


def table_columns(field: WakeField) -> dict[str, np.ndarray]:
    """The field as table columns (:data:`TABLE_COLUMNS`, r-major rows; theta in degrees)."""
    r = np.asarray(field.radius_ratio)
    t = np.rad2deg(np.asarray(field.theta_rad))
    rr, tt = np.meshgrid(r, t, indexing="ij")
    return {"r_R": rr.ravel(), "theta_deg": tt.ravel(),
            "vx_VS": np.asarray(field.axial).ravel(),
            "vt_VS": np.asarray(field.tangential).ravel(),
            "vr_VS": np.asarray(field.radial).ravel()}


__all__ = [
    "WakeField", "cruciform_wake", "uniform_wake", "wake_from_columns", "check_wake_fraction",
    "table_columns", "scale_to_wake_fraction", "volumetric_mean_axial",
    "circumferential_mean", "harmonics", "distortion_coefficient", "sample", "wake_theta",
    "sample_in_propeller_frame", "CRUCIFORM_PLANE_ANGLES_DEG",
]
