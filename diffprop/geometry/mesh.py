"""The propeller mesh: key blade, key hub sector and wake sheet (mesh contract, pure JAX).

``build_mesh(propeller, options, wake_pitch_m)`` is the whole table -> node grids pipeline
(radial interpolation, sections, wrapping on cylinders, hub, wake), a pure function that can be
jitted (``options`` static) and differentiated w.r.t. the :class:`BladeTable`, the diameter,
the hub ratio and the wake pitch. Panels follow from the grids by
:func:`diffprop.geometry.panels.panels_from_grid` (``key_panels``, ``blade_panels`` ...).

Grids (docs/architecture.md, "Mesh contract"):

* ``blade_nodes`` (2 NC + 1, MC + 1, 3): key blade (blade 0), :mod:`diffprop.geometry.blade`;
* ``hub_nodes`` (NHX + 1, NHT + 1, 3): key hub sector, :mod:`diffprop.geometry.hub`;
  NHX = hub_upstream_panels + NC + hub_downstream_panels; rows
  ``hub_blade_rows = (n_up, n_up + NC)`` are the ones that share the blade root nodes;
* ``wake_nodes`` (NW + 1, MC + 1, 3): key wake sheet, :mod:`diffprop.geometry.wake`.

Blade k (k = 0 .. Z-1) and its hub sector and wake are the key ones rotated by
``rotation * 2 pi k / Z`` about x (:func:`rotate_nodes`); the set of Z copies is the same as with
``+2 pi k / Z``. With this numbering hub sector k lies between blade k's back and blade k+1's face.

Panel orientation (normals into the fluid; wake normals toward the back): the corner order
``n[i,j], n[i+1,j], n[i+1,j+1], n[i,j+1]`` gives outward normals on a right-handed blade and wake;
it is reversed for a left-handed propeller (a mirror reverses orientation), and for the hub grid
(whose (axial, +theta) indices are the other way round) it is reversed for right-handed.
The helpers below apply this; ``blade_flip(rotation)`` etc. expose the rule.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from diffprop._pytree import pytree_dataclass, static_field
from diffprop.errors import CaseError
from diffprop.geometry import blade as blade_mod
from diffprop.geometry import hub as hub_mod
from diffprop.geometry import radial
from diffprop.geometry import wake as wake_mod
from diffprop.geometry.panels import Panels, concatenate_panels, panels_from_grid
from diffprop.geometry.propeller import Propeller

__all__ = [
    "MeshOptions",
    "PropellerMesh",
    "build_mesh",
    "build_mesh_compiled",
    "rotate_nodes",
    "blade_flip",
    "hub_flip",
    "wake_flip",
    "blade_panels",
    "hub_panels",
    "wake_panels",
    "key_panels",
    "all_blade_panels",
    "all_hub_panels",
    "all_body_panels",
    "all_wake_panels",
    "mesh_stats",
    "ultimate_wake_pitch",
    "check_mesh",
]

_TYPICAL_CHORD_D = 0.4     # chord / D near 0.7 R of common propellers (first wake panel default)


@dataclass(frozen=True)
class MeshOptions:
    """Discretisation choices (hashable: pass as a static argument to ``jax.jit``).

    chordwise_panels NC   panels on EACH side (face and back): a blade has 2 NC MC panels
    radial_panels MC      panels from root to tip
    chordwise_spacing     "cosine-le" (default) | "cosine" | "uniform" | tuple of NC + 1 fractions
    radial_spacing        "cosine" (refined at root and tip) | "half-cosine" (tip) | "uniform"
                          | tuple of MC + 1 fractions 0 .. 1
    tip_r_R               radius of the last node row / R (<= 1): the blade is gridded up to
                          it and closed there by a knife edge (or a point where the chord is 0)
    zero_tip_chord        None = detect from the (concrete) table; give a bool under jit
    hub_upstream_panels   axial panels from the nose point to the root LE (incl. the cap)
    hub_downstream_panels axial panels from the root TE to the tail point (incl. the cap)
    hub_circumferential_panels  NHT: panels across the sector between two blades
    hub_upstream_D        nose tip to root LE, axially, / D
    hub_downstream_D      root TE to tail tip, axially, / D
    hub_cap_ratio         cap length / hub radius (1 = hemisphere)
    wake_panels NW        wake panels per radial strip
    wake_length_D         axial length of the wake sheet / D
    wake_first_panel_D    length of the first wake panel / D; None = the trailing-edge panel of
                          a section of chord 0.4 D (a typical chord at 0.7 R)
    wake_growth           growth rate of the wake panel lengths (then uniform)
    wake_transition_D     (start, end) of the transition region, axial distance from TE / D
    wake_ultimate_pitch   "mean": one pitch for all radii in the ultimate wake, the mean of the
                          near-wake pitch weighted by r dr (a rigid helix: the sheet stops
                          shearing downstream, Kerwin & Lee 1978); "local": each strip keeps
                          its own pitch
    wake_ultimate_pitch_ratio  multiplies the ultimate-wake pitch
    wake_contraction      fractional radius reduction of the ultimate wake (0 = none)
    tip_closure_span      pressure Kutta: the strips whose centre lies in this outer fraction
                          of the span (root row to tip row) take the elliptic tip loading from
                          the first strip inside it instead of equal pressure (at least the
                          last strip; :func:`tip_closure_strips`). 0.0125 is the outer 1 % of R
                          on a 0.2 R hub
    """

    chordwise_panels: int = 20
    radial_panels: int = 24
    chordwise_spacing: str | tuple = "cosine-le"
    radial_spacing: str | tuple = "half-cosine"
    tip_r_R: float = 1.0
    zero_tip_chord: bool | None = None
    hub_upstream_panels: int = 10
    hub_downstream_panels: int = 12
    hub_circumferential_panels: int = 8
    hub_upstream_D: float = 0.6
    hub_downstream_D: float = 1.0
    hub_cap_ratio: float = 1.0
    wake_panels: int = 80
    wake_length_D: float = 4.0
    wake_first_panel_D: float | None = None
    wake_growth: float = 1.15
    wake_transition_D: tuple = (0.5, 1.5)
    wake_ultimate_pitch: str = "mean"
    wake_ultimate_pitch_ratio: float = 1.0
    wake_contraction: float = 0.0
    tip_closure_span: float = 0.0125

    def replace(self, **changes) -> MeshOptions:
        return dataclasses.replace(self, **changes)

    def chordwise_stations(self) -> np.ndarray:
        return blade_mod.chordwise_stations(self.chordwise_panels, self.chordwise_spacing)

    def radial_fractions(self) -> np.ndarray:
        return blade_mod.radial_stations(self.radial_panels, self.radial_spacing)

    def wake_stations(self) -> np.ndarray:
        first = self.wake_first_panel_D
        if first is None:
            x_c = self.chordwise_stations()
            first = (x_c[-1] - x_c[-2]) * _TYPICAL_CHORD_D
        return wake_mod.wake_stations(self.wake_panels, first / self.wake_length_D,
                                      self.wake_growth)


@pytree_dataclass
class PropellerMesh:
    """Node grids of the key blade, hub sector and wake (see module docstring) plus strip data.

    radius_m, hub_radius_m   tip and hub radius
    node_r_m (MC + 1,)       radius of each blade node row (j)
    strip_r_m (MC,)          radius of each radial strip's centre (mean of its two rows)
    chordwise_x_c (NC + 1,)  chord fractions of the section nodes (LE 0 .. TE 1)
    wake_pitch_m (MC + 1,)   near-wake pitch used at each node row
    """

    blade_nodes: jnp.ndarray
    hub_nodes: jnp.ndarray
    wake_nodes: jnp.ndarray
    radius_m: jnp.ndarray
    hub_radius_m: jnp.ndarray
    node_r_m: jnp.ndarray
    strip_r_m: jnp.ndarray
    chordwise_x_c: jnp.ndarray
    wake_pitch_m: jnp.ndarray
    blades: int = static_field(default=3)
    rotation: int = static_field(default=1)
    hub_blade_rows: tuple = static_field(default=(0, 0))
    tip_closure_strips: int = static_field(default=1)

    @property
    def chordwise_panels(self) -> int:
        return (self.blade_nodes.shape[0] - 1) // 2

    @property
    def radial_panels(self) -> int:
        return self.blade_nodes.shape[1] - 1

    @property
    def wake_panel_count(self) -> int:
        return self.wake_nodes.shape[0] - 1

    @property
    def trailing_edge_nodes(self):
        """TE node line (MC + 1, 3): the mean of the face and back TE nodes (equal: closed TE)."""
        return 0.5 * (self.blade_nodes[0] + self.blade_nodes[-1])


def tip_closure_strips(options: MeshOptions) -> int:
    """Number of tip strips closed by the elliptic tip loading (``options.tip_closure_span``).

    Static (from the radial stations only). Near a tip of vanishing chord the trailing-edge
    pressure jump of a strip hardly depends on the strip's own potential jump, so equal
    pressure there has more than one root: on DTMB 4119, 20 x 24 at J = 0.5, the strip at
    r/R = 0.9957 converged to Gamma ~ 0 or to the smooth value depending on the chordwise
    spacing (KT 0.2754 vs 0.2874). The closure removes that freedom over a fixed part of the
    span, whatever the radial panel count. At least one strip is closed and one stays open.
    """
    span = float(options.tip_closure_span)
    if not 0.0 <= span < 1.0:
        raise ValueError(f"tip_closure_span = {span} must be in [0, 1)")
    f = options.radial_fractions()
    mid = 0.5 * (f[1:] + f[:-1])
    count = int(np.count_nonzero(mid > 1.0 - span))
    return int(min(max(count, 1), len(mid) - 1))


def _zero_tip(propeller: Propeller, options: MeshOptions) -> bool:
    if options.zero_tip_chord is not None:
        return bool(options.zero_tip_chord)
    try:
        return radial.has_zero_tip_chord(propeller.table)
    except TypeError as exc:
        raise TypeError("build_mesh under jit/grad needs MeshOptions(zero_tip_chord=True/False)"
                        ) from exc


def build_mesh(propeller: Propeller, options: MeshOptions | None = None,
               wake_pitch_m=None) -> PropellerMesh:
    """Build the key blade, hub sector and wake grids of ``propeller`` (module docstring).

    ``wake_pitch_m`` (MC + 1,) or scalar: near-wake pitch at the blade's node rows; default the
    blade's own pitch at each row (the solver normally passes a hydrodynamic pitch).
    The ultimate wake uses ``wake_ultimate_pitch_ratio * ultimate_wake_pitch(wake_pitch_m, r_R,
    wake_ultimate_pitch)`` (default: the r dr weighted mean pitch, one value for all radii).
    """
    options = MeshOptions() if options is None else options
    if not 0.0 < options.tip_r_R <= 1.0:
        raise ValueError(f"tip_r_R = {options.tip_r_R} must be in (0, 1]")
    zero_tip_interp = _zero_tip(propeller, options)
    x_c = options.chordwise_stations()
    fractions = options.radial_fractions()
    diameter = jnp.asarray(propeller.diameter_m, dtype=float)
    radius = 0.5 * diameter
    hub_ratio = jnp.asarray(propeller.hub_radius_ratio, dtype=float)
    r_R = blade_mod.node_radii_R(hub_ratio, options.tip_r_R, fractions)
    nodes = blade_mod.blade_nodes(propeller, r_R, x_c, zero_tip_chord=zero_tip_interp)

    hub_radius = hub_ratio * radius
    hub = hub_mod.hub_sector_nodes(
        nodes, blades=propeller.blades, hub_radius_m=hub_radius,
        upstream_m=options.hub_upstream_D * diameter,
        downstream_m=options.hub_downstream_D * diameter,
        cap_length_m=options.hub_cap_ratio * hub_radius,
        n_up=options.hub_upstream_panels, n_down=options.hub_downstream_panels,
        n_circ=options.hub_circumferential_panels, rotation=propeller.rotation, x_c=x_c)

    if wake_pitch_m is None:
        tab = radial.interpolate_table(propeller.table, r_R, hub_radius_ratio=hub_ratio,
                                       zero_tip_chord=zero_tip_interp)
        wake_pitch = tab.P_D * diameter
    else:
        wake_pitch = jnp.broadcast_to(jnp.asarray(wake_pitch_m, dtype=float), r_R.shape)
    te = 0.5 * (nodes[0] + nodes[-1])
    s1, s2 = options.wake_transition_D
    wake = wake_mod.helical_wake(
        te, wake_pitch, rotation=propeller.rotation, n_panels=options.wake_panels,
        length_m=options.wake_length_D * diameter, stations=options.wake_stations(),
        transition_m=(s1 * diameter, s2 * diameter),
        ultimate_pitch_m=options.wake_ultimate_pitch_ratio * ultimate_wake_pitch(
            wake_pitch, r_R, options.wake_ultimate_pitch),
        contraction=options.wake_contraction)

    node_r = r_R * radius
    n_up = options.hub_upstream_panels
    return PropellerMesh(
        blade_nodes=nodes, hub_nodes=hub, wake_nodes=wake, radius_m=radius,
        hub_radius_m=hub_radius, node_r_m=node_r, strip_r_m=0.5 * (node_r[1:] + node_r[:-1]),
        chordwise_x_c=jnp.asarray(x_c), wake_pitch_m=wake_pitch,
        blades=propeller.blades, rotation=propeller.rotation,
        hub_blade_rows=(n_up, n_up + options.chordwise_panels),
        tip_closure_strips=tip_closure_strips(options))


#: :func:`build_mesh` compiled as one program (``options`` static), for concrete meshes (pair
#: searches, checks, export). Op by op, a fresh process compiles each of the mesh build's
#: primitives apart: 10.2 s for the 10 x 8 mesh of ``benchmarks/gradients.py --quick``
#: against 2.6 s compiled (warm, both take under 0.05 s); ``diffprop openwater --case
#: dtmb4119 --J 0.833`` went from 39.6 to 31.2 s in a fresh process.
build_mesh_compiled = jax.jit(build_mesh, static_argnums=1)


def ultimate_wake_pitch(wake_pitch, r_R, rule: str = "mean"):
    """Ultimate-wake pitch per node row: ``"local"`` (unchanged) or ``"mean"``: one pitch for all
    radii, ``int P_w r dr / int r dr`` (trapezoidal over the node rows ``r_R``). A per-strip
    ultimate pitch that varies with radius shears the far sheet (neighbouring helices drift apart
    by ``2 pi s (1/P_j - 1/P_j+1)``) and folds it on HSP-5 within 4 D."""
    if rule == "local":
        return wake_pitch
    if rule != "mean":
        raise ValueError(f"wake_ultimate_pitch {rule!r} must be 'mean' or 'local'")
    dr = jnp.diff(r_R)
    w = jnp.zeros_like(r_R).at[:-1].add(0.5 * dr).at[1:].add(0.5 * dr) * r_R
    return jnp.full_like(wake_pitch, jnp.sum(w * wake_pitch) / jnp.sum(w))


# ---- copies and panels ---------------------------------------------------------------------

def rotate_nodes(nodes, k: int, blades: int, rotation: int = 1):
    """Nodes of copy k: the key nodes rotated by ``rotation * 2 pi k / Z`` about x."""
    if k == 0:
        return jnp.asarray(nodes)
    return hub_mod.rotate_about_x(jnp.asarray(nodes), rotation * 2.0 * math.pi * k / blades)


def blade_flip(rotation: int) -> bool:
    """Corner-order reversal for blade and wake grids: True for a left-handed propeller."""
    return rotation == -1


def hub_flip(rotation: int) -> bool:
    """Corner-order reversal for the hub grid: True for a right-handed propeller."""
    return rotation == 1


wake_flip = blade_flip


def blade_panels(mesh: PropellerMesh, k: int = 0) -> Panels:
    """Panels of blade k, 2 NC MC of them, row-major over (i, j)."""
    return panels_from_grid(rotate_nodes(mesh.blade_nodes, k, mesh.blades, mesh.rotation),
                            flip=blade_flip(mesh.rotation))


def hub_panels(mesh: PropellerMesh, k: int = 0) -> Panels:
    """Panels of hub sector k (NHX NHT), row-major over (axial i, circumferential j)."""
    return panels_from_grid(rotate_nodes(mesh.hub_nodes, k, mesh.blades, mesh.rotation),
                            flip=hub_flip(mesh.rotation))


def wake_panels(mesh: PropellerMesh, k: int = 0) -> Panels:
    """Panels of wake sheet k (NW MC), row-major over (downstream i, radial j)."""
    return panels_from_grid(rotate_nodes(mesh.wake_nodes, k, mesh.blades, mesh.rotation),
                            flip=wake_flip(mesh.rotation))


def key_panels(mesh: PropellerMesh) -> Panels:
    """Key blade panels followed by the key hub sector panels."""
    return concatenate_panels(blade_panels(mesh), hub_panels(mesh))


def all_blade_panels(mesh: PropellerMesh) -> Panels:
    """Panels of all Z blades, blade by blade."""
    return concatenate_panels(*(blade_panels(mesh, k) for k in range(mesh.blades)))


def all_hub_panels(mesh: PropellerMesh) -> Panels:
    return concatenate_panels(*(hub_panels(mesh, k) for k in range(mesh.blades)))


def all_body_panels(mesh: PropellerMesh) -> Panels:
    """The closed body: all blades, then all hub sectors."""
    return concatenate_panels(all_blade_panels(mesh), all_hub_panels(mesh))


def all_wake_panels(mesh: PropellerMesh) -> Panels:
    return concatenate_panels(*(wake_panels(mesh, k) for k in range(mesh.blades)))


# ---- checks ---------------------------------------------------------------------------------

# compiled helpers for the concrete checks and exports (eager op-by-op dispatch is slow)
_jit_all_body_panels = jax.jit(all_body_panels)
_jit_blade_panels = jax.jit(blade_panels)
_jit_hub_panels = jax.jit(hub_panels)
_jit_wake_panels = jax.jit(wake_panels)
_jit_all_wake_panels = jax.jit(all_wake_panels)


def mesh_stats(mesh: PropellerMesh) -> dict:
    """Counts and closure figures of a concrete mesh (plain Python numbers)."""
    body = _jit_all_body_panels(mesh)
    areas = np.asarray(body.areas)
    vec = np.asarray(body.vector_areas()).sum(axis=0)
    volume = float(np.sum(np.asarray(body.centroids) * np.asarray(body.vector_areas())) / 3.0)
    nb = 2 * mesh.chordwise_panels * mesh.radial_panels
    nh = (mesh.hub_nodes.shape[0] - 1) * (mesh.hub_nodes.shape[1] - 1)
    return {
        "blade_panels_per_blade": nb,
        "hub_panels_per_sector": nh,
        "wake_panels_per_blade": mesh.wake_panel_count * mesh.radial_panels,
        "body_panels": int(areas.size),
        "wake_panels": int(mesh.blades * mesh.wake_panel_count * mesh.radial_panels),
        "body_area_m2": float(areas.sum()),
        "closure": float(np.linalg.norm(vec) / areas.sum()),
        "enclosed_volume_m3": volume,
        "min_panel_area_m2": float(areas.min()),
    }


def _fold_report(panels: Panels, shape: tuple[int, int], *, radial_axis: int,
                 triangles: bool = True, skip_last_strip: bool = False) -> str | None:
    """First folded panel of a grid's panels, as text, or None."""
    n = np.asarray(panels.normals).reshape(*shape, 3)
    areas = np.asarray(panels.areas).reshape(shape)
    c = np.asarray(panels.corners).reshape(*shape, 4, 3)
    scale = float(np.sqrt(np.max(areas))) if areas.size else 1.0
    bad = np.argwhere(~(areas > 1e-14 * scale * scale))
    if bad.size:
        return f"panel {tuple(int(v) for v in bad[0])} has area {areas[tuple(bad[0])]:.3g} m^2"
    # self-intersecting (bow-tie) quad: both diagonal splits have a triangle opposite to n
    # (a non-convex but simple quad has one split with both triangles along n)
    def split_bad(first, second):
        out = np.zeros(shape, dtype=bool)
        for a, b, d in (first, second):
            cr = np.cross(c[..., b, :] - c[..., a, :], c[..., d, :] - c[..., a, :])
            sign = np.einsum("...k,...k->...", cr, n)
            out |= sign < -0.2 * areas      # a sub-triangle of > 10 % of the area reversed
        return out

    if triangles:
        folded = split_bad((0, 1, 2), (0, 2, 3)) & split_bad((1, 2, 3), (1, 3, 0))
        if skip_last_strip and radial_axis == 1:
            folded[:, -1] = False
        if folded.any():
            idx = tuple(int(v) for v in np.argwhere(folded)[0])
            return f"panel {idx} is folded (self-intersecting quadrilateral)"
    # normal flips between radial neighbours
    if radial_axis == 1:
        dots = np.einsum("ijk,ijk->ij", n[:, 1:], n[:, :-1])
        if skip_last_strip:
            dots = dots[:, :-1]
    else:
        dots = np.einsum("ijk,ijk->ij", n[1:], n[:-1])
    flips = np.argwhere(dots < -0.5)
    if flips.size:
        idx = tuple(int(v) for v in flips[0])
        return f"panel normals flip between neighbours at {idx}"
    return None


def check_mesh(mesh: PropellerMesh, file: str = "<case>") -> None:
    """Raise a one-line :class:`CaseError` if a panel has area <= 0 or folds (concrete mesh).

    Checks: every blade, hub and wake panel has positive area; no quadrilateral is
    self-intersecting (each of its four corner triangles agrees with its normal); blade and wake
    normals do not flip between radial neighbours (an accordion fold, e.g. from a skew or rake
    that changes too fast along the radius); every hub panel faces away from the axis.
    """
    nc, mc = mesh.chordwise_panels, mesh.radial_panels
    r_R = np.asarray(mesh.node_r_m) / float(mesh.radius_m)
    blade = _jit_blade_panels(mesh)
    # the tip strip closes the blade (a fan of triangles around the collapsed tip point, or the
    # knife edge where the thickness drops to 0): its panels turn and twist by design, so only
    # their areas are checked
    msg = _fold_report(blade, (2 * nc, mc), radial_axis=1, skip_last_strip=True)
    if msg is not None:
        j = _strip_of(msg)
        where = f" between r/R = {r_R[j]:.3f} and {r_R[j + 1]:.3f}" if j is not None else ""
        raise CaseError(f"{file}: blade mesh: {msg}{where}; the table's skew, rake or pitch "
                        "change too fast along the radius (smooth the table or refine it)")
    hub = _jit_hub_panels(mesh)
    hub_shape = (mesh.hub_nodes.shape[0] - 1, mesh.hub_nodes.shape[1] - 1)
    msg = _fold_report(hub, hub_shape, radial_axis=-1)
    if msg is None:
        cen = np.asarray(hub.centroids)
        radial_dir = cen[:, 1:] / np.maximum(np.linalg.norm(cen[:, 1:], axis=1, keepdims=True),
                                            1e-300)
        n_r = np.einsum("ik,ik->i", np.asarray(hub.normals)[:, 1:], radial_dir)
        inward = np.flatnonzero(n_r < -1e-6)
        if inward.size:
            i, j = divmod(int(inward[0]), hub_shape[1])
            msg = f"panel {(i, j)} faces the axis"
    if msg is not None:
        raise CaseError(f"{file}: hub mesh: {msg}; neighbouring blade roots overlap or nearly "
                        "touch on the hub (root too thick, long or skewed for Z blades), or the "
                        "hub panels are too few (change hub_panels)")
    wake = _jit_wake_panels(mesh)
    msg = _fold_report(wake, (mesh.wake_panel_count, mc), radial_axis=1, triangles=False)
    if msg is not None:
        raise CaseError(f"{file}: wake mesh: {msg}; check the wake pitch, or use more wake "
                        "panels for the wake length")


def _strip_of(msg: str) -> int | None:
    import re

    m = re.search(r"\((\d+), (\d+)\)", msg)
    return int(m.group(2)) if m else None
