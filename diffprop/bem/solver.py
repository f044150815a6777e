"""Morino potential-based panel solver (paper eqs. 2-5; Morino & Kuo 1974; Hsin 1990).

Green's third identity for the perturbation potential phi of the flow exterior to the body
S_B (normals n into the fluid) with a doublet wake S_W, at a control point x_i on the body,
with the free-space Green's function 1/R:

    2 pi phi_i - sum_j D_ij phi_j = - sum_j S_ij sigma_j + sum_l W_il Delta phi_l      (eq. 5)

    D_ij = int_{S_j} n_q . (x_i - q) / |x_i - q|^3 dS   (solid angle; principal value 0 for j = i)
    S_ij = int_{S_j} 1 / |x_i - q| dS
    W_il = sum over the wake panels of strip l of the same doublet integral

with the source strength sigma = d phi / d n = -V_in . n (kinematic condition) and the wake
doublet strength Delta phi_l = phi_back - phi_face at the trailing edge of strip l (constant
along the strip in steady flow). With key-blade symmetry (uniform inflow) the unknowns live
on the key blade and its hub sector; every coefficient sums the influence of all Z copies.

The body matrix A = 2 pi I - D and the source matrix S do not depend on the advance ratio;
the wake enters only through the N x MC matrix W. So one LU factorisation of A serves every
J: phi = A^-1 b + (A^-1 W) Delta phi, i.e. the solution is affine in the MC trailing-edge
jumps (a Woodbury-type low-rank update). The Kutta condition then is an MC x MC problem:

* linear (Morino) Kutta:  Delta phi = phi_back - phi_face      (a linear MC x MC solve);
* pressure Kutta: p_back = p_face on the trailing-edge panels of every strip (at a closed
  propeller tip the ``tip_closure`` outer strips follow the elliptic tip loading instead, and
  take the perturbation velocity of the strip inside them), solved by
  Newton's method with the exact Jacobian (jax.jacfwd), from the Morino solution; the
  iteration reports whether it converged. ``"pressure-te"`` makes the pressures equal at the
  trailing edge itself, each side extrapolated from its last two panels
  (:func:`trailing_edge_extrapolation`). Under differentiation it is treated by the
  implicit function theorem (``jax.lax.custom_root``), not by unrolling. Both pressure forms
  carry a small fourth-difference dissipation across the strips
  (:data:`KUTTA_DISSIPATION`, :func:`kutta_dissipation`), which removes an odd-even
  (sawtooth) mode of the circulation that equal pressure alone cannot see on fine radial
  meshes (docs/validation.md, "DTMB 4119 mesh convergence").

The large linear solves use ``jax.lax.custom_linear_solve`` with the LU factors (held out
of the differentiated path), so reverse mode costs one adjoint (transposed) solve.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from diffprop._pytree import pytree_dataclass, static_field
from diffprop.bem import influence
from diffprop.bem.kinematics import blade_rotations
from diffprop.bem.surface_velocity import surface_velocity
from diffprop.geometry.panels import panels_from_grid


# ----------------------------------------------------------------------------------------
# The body as the solver sees it
# ----------------------------------------------------------------------------------------
@pytree_dataclass
class BemBody:
    """Key body (structured patches) and key wake sheet.

    patches     tuple of node grids (I+1, J+1, 3); when ``lifting``, patch 0 is the lifting
                surface with the mesh contract of docs/architecture.md (i: TE face -> LE ->
                TE back, j: root -> tip)
    wake_nodes  (NW+1, MC+1, 3) key wake sheet leaving patch 0's trailing edge, or None
    blades      number of symmetry copies about the x axis (1 for a wing or a sphere)
    patch_flips per patch: reverse the corner order so normals point into the fluid
                (``diffprop.geometry.mesh.blade_flip`` / ``hub_flip``); default all False
    wake_flip   the same for the wake grid (normals toward the back side)
    tip_closure pressure Kutta: the number of tip strips (a closed tip) that take the elliptic
                tip loading from the first strip inboard of them instead of equal pressure
                (0: none; see ``solve_flow``)
    gauss_self_term  the patches form one closed surface: each doublet self term is set from
                Gauss's identity so that every row of D sums to -2 pi (``assemble_body``)
    """

    patches: tuple
    wake_nodes: jnp.ndarray | None
    blades: int = static_field(default=1)
    patch_flips: tuple = static_field(default=())
    wake_flip: bool = static_field(default=False)
    tip_closure: int = static_field(default=0)
    gauss_self_term: bool = static_field(default=True)

    def flip_of(self, k: int) -> bool:
        return bool(self.patch_flips[k]) if self.patch_flips else False

    @property
    def lifting(self) -> bool:
        return self.wake_nodes is not None

    @property
    def patch_shapes(self) -> tuple:
        return tuple((p.shape[0] - 1, p.shape[1] - 1) for p in self.patches)

    @property
    def n_panels(self) -> int:
        return sum(a * b for a, b in self.patch_shapes)

    @property
    def n_strips(self) -> int:
        return self.patch_shapes[0][1]


def body_panels(body: BemBody):
    """Panels of the key body, patches concatenated (row-major within each patch).

    The collocation point of each panel is the area centroid of the *flat* panel that the
    influence integrals use (corners projected on the plane through their mean, normal to
    the diagonals' cross product). On a twisted blade panel the 3-D centroid lies off that
    plane, where the doublet integral jumps by 2 pi; collocating on the flat panel keeps the
    self term the principal value.
    """
    parts = [panels_from_grid(p, flip=body.flip_of(k)) for k, p in enumerate(body.patches)]
    panels = jax.tree.map(lambda *xs: jnp.concatenate(xs, axis=0), *parts)
    flat = influence.panel_geometry(panels.corners)
    return dataclasses.replace(panels, centroids=flat.area_centroid)


def wake_panel_corners(body: BemBody):
    """(NW * MC, 4, 3) corners of the key wake, normals toward the back side."""
    return panels_from_grid(body.wake_nodes, flip=body.wake_flip).corners


def split_patches(values, body: BemBody):
    """Split a flat per-panel array (N, ...) into per-patch grids (I, J, ...)."""
    out, start = [], 0
    for a, b in body.patch_shapes:
        out.append(values[start:start + a * b].reshape((a, b) + values.shape[1:]))
        start += a * b
    return out


def trailing_edge_panels(body: BemBody):
    """Flat indices of the face and back trailing-edge panels of each strip of patch 0."""
    nc2, mc = body.patch_shapes[0]
    j = jnp.arange(mc)
    return j, (nc2 - 1) * mc + j


def _copies(corners, blades: int):
    rot = blade_rotations(blades)
    return jnp.einsum("kab,nib->knia", rot, corners)


# ----------------------------------------------------------------------------------------
# Near-field pair lists (concrete, outside the differentiated path)
# ----------------------------------------------------------------------------------------
@pytree_dataclass
class NearLists:
    body: object       # influence.NearPairs over all blade copies
    wake: object       # influence.NearPairs over all wake copies (None if non-lifting)


def _stable(near):
    """The pair list with its concrete pair count dropped from the static structure, so that
    lists of the same padded size share one compiled program."""
    return dataclasses.replace(near, count=0)


def _grouped_wake(body: BemBody):
    """Wake corners of all copies grouped as (Z, NW, MC, 4, 3): the influence routine sums
    the leading axes, giving the per-strip matrix (N, MC) directly."""
    nw, mc = body.wake_nodes.shape[0] - 1, body.wake_nodes.shape[1] - 1
    return _copies(wake_panel_corners(body), body.blades).reshape(body.blades, nw, mc, 4, 3)


def body_near_pairs(body: BemBody, size=None):
    """Pair list for the exact near-field body integrals (all blade copies grouped).

    ``size``: optional padded length (to reuse a compiled program)."""
    centroids, corners = _body_search_geometry(body)
    return _stable(influence.find_near_pairs(centroids, corners, size=size))


@jax.jit
def _body_search_geometry(body: BemBody):
    panels = body_panels(body)
    return panels.centroids, _copies(panels.corners, body.blades)


@jax.jit
def _wake_search_geometry(body: BemBody):
    # compiled: op-by-op evaluation of the panel geometry took 0.05 s of the 0.15 s search
    # at PROPAN's panel counts, once per J and per rebuilt list in the wake alignment
    return body_panels(body).centroids, _grouped_wake(body)


def wake_near_pairs(body: BemBody, size=None):
    """Pair list for the exact near-field wake integrals (all copies grouped), or None."""
    if not body.lifting:
        return None
    centroids, wake_corners = _wake_search_geometry(body)
    return _stable(influence.find_near_pairs(centroids, wake_corners, size=size))


def pair_list_size(pairs, growth: float = 1.25) -> int:
    """Padded size with head room, for lists that will be rebuilt as the geometry moves."""
    return int(256 * np.ceil(growth * pairs.valid.shape[0] / 256))


def near_lists(body: BemBody) -> NearLists:
    """Pair lists for the exact near-field integrals, from the concrete geometry."""
    return NearLists(body_near_pairs(body), wake_near_pairs(body))


# ----------------------------------------------------------------------------------------
# Assembly
# ----------------------------------------------------------------------------------------
@pytree_dataclass
class BodyMatrices:
    dipole: jnp.ndarray     # A = 2 pi I - D  (N, N)
    source: jnp.ndarray     # S (N, N)


def assemble_body(body: BemBody, near: NearLists, panels=None) -> BodyMatrices:
    """J-independent body matrices, summed over the Z blade copies.

    Self terms (``body.gauss_self_term``, default): a closed surface seen from a point on it
    subtends -2 pi (Gauss), so D_ii = -2 pi - sum_{j != i} D_ij (Katz & Plotkin 2001
    sec. 12.2 use the same identity as a check; Hess 1990 and many propeller codes as the
    definition). The kernel's own principal value (``influence._warped_self_term``) is
    exact for a regular panel but ill-conditioned on the slivers that the leading-edge
    refinement makes (chordwise width 1e-5 c at the tip, where it returned -2 pi instead of
    ~0); the identity also absorbs the far-field truncation error of the row (~5e-3).
    ``panels``: ``body_panels(body)`` if already built (default: built here).
    """
    panels = body_panels(body) if panels is None else panels
    n = panels.areas.shape[0]
    s_sum, d_sum = influence.influence_matrices(
        panels.centroids, _copies(panels.corners, body.blades), near=near.body)
    if body.gauss_self_term:        # shift each diagonal entry by its row's excess over -2 pi
        d_sum = d_sum - jnp.diag(jnp.sum(d_sum, axis=1) + 2.0 * jnp.pi)
    return BodyMatrices(dipole=2.0 * jnp.pi * jnp.eye(n) - d_sum, source=s_sum)


def assemble_wake(body: BemBody, near: NearLists, panels=None):
    """W (N, MC): doublet influence of each wake strip (all Z copies, whole strip length).
    ``panels``: ``body_panels(body)`` if already built (default: built here)."""
    panels = body_panels(body) if panels is None else panels
    return influence.doublet_matrix(panels.centroids, _grouped_wake(body), near=near.wake)


# ----------------------------------------------------------------------------------------
# Linear solves with an adjoint
# ----------------------------------------------------------------------------------------
@pytree_dataclass
class Factorisation:
    """LU of the **transposed** matrix, ``P A^T = L U`` (LAPACK ``getrf`` of ``A^T``): ``lu``
    holds L (unit lower, below the diagonal) and U, ``permutation`` P as a permutation of
    rows (``P b = b[permutation]``; LAPACK's row interchanges are not kept, nothing reads
    them).

    Why ``A^T``: JAX's arrays are row-major and LAPACK's column-major, so the row-major
    buffer of ``A`` is LAPACK's ``A^T`` as it stands. ``jax.lax.linalg.lu(A)`` took 1.03 s
    at N = 4 352 on the 2-core box and ``lu(A.T)`` 0.73 s (2026-12-18, best of 5; SciPy's
    ``lu_factor`` 0.95 s on a C-ordered array, 0.66 s on an F-ordered one). Partial pivoting
    of ``A^T`` is column pivoting of ``A``, as stable."""
    lu: jnp.ndarray
    permutation: jnp.ndarray


def factorise(matrix) -> Factorisation:
    """LU of the body matrix (of its transpose, :class:`Factorisation`), outside the
    differentiated path (used only to solve)."""
    lu, _, permutation = jax.lax.linalg.lu(jax.lax.stop_gradient(matrix).T)
    return Factorisation(lu, permutation)


def lu_solve(factors: Factorisation, b, *, transpose: bool = False):
    """``A^-1 b`` (``A^-T b`` with ``transpose``) from ``P A^T = L U``: two LAPACK triangular
    solves (``trsm``) and a row permutation, as ``jax.scipy.linalg.lu_solve`` does.

    Not that function itself: LAPACK takes column-major matrices and JAX's arrays are
    row-major, so XLA:CPU copies the N x N factors into LAPACK's layout in every compiled
    program that solves with them (0.09 s at N = 4 352 on the 2-core box, for a triangular
    solve that then takes 0.01 s with one right-hand side). Here the triangles are handed to
    LAPACK as ``lu.T`` with the transpose flag set instead: the transpose of a row-major array
    is the same memory read column-major, so XLA passes it as a bitcast
    (``tests/test_lu_solve.py`` checks the compiled program). Measured (2026-12-18,
    N = 4 352, best of 7, a program of one triangular solve): 0.094 -> 0.0105 s with one
    right-hand side, 0.110 -> 0.025 s with 41; the results are equal to every bit.
    """
    lu_t = factors.lu.T          # L^T (unit upper) and U^T (lower), free in LAPACK's layout
    x = b.reshape(b.shape[0], -1)
    if transpose:                # A^T x = b:  L U x = P b
        x = x[factors.permutation]
        x = jax.lax.linalg.triangular_solve(lu_t, x, left_side=True, lower=False,
                                            transpose_a=True, unit_diagonal=True)
        x = jax.lax.linalg.triangular_solve(lu_t, x, left_side=True, lower=True,
                                            transpose_a=True)
    else:                        # A x = b:  U^T L^T (P x) = b
        x = jax.lax.linalg.triangular_solve(lu_t, x, left_side=True, lower=True)
        x = jax.lax.linalg.triangular_solve(lu_t, x, left_side=True, lower=False,
                                            unit_diagonal=True)
        x = jnp.zeros_like(x).at[factors.permutation].set(x)
    return x.reshape(b.shape)


def linear_solve(matrix, factors: Factorisation, rhs):
    """x = matrix^-1 rhs, differentiated implicitly (one transposed solve in reverse mode)."""
    def matvec(x):
        return matrix @ x

    def solve(_, b):
        return lu_solve(factors, b)

    def transpose_solve(_, b):
        return lu_solve(factors, b, transpose=True)

    return jax.lax.custom_linear_solve(matvec, rhs, solve, transpose_solve)


# ----------------------------------------------------------------------------------------
# Flow quantities
# ----------------------------------------------------------------------------------------
@pytree_dataclass
class FlowSolution:
    potential: jnp.ndarray          # phi at key-body centroids (N,)
    wake_jump: jnp.ndarray          # Delta phi per strip (MC,) (zeros if non-lifting)
    source: jnp.ndarray             # sigma = -V_in . n (N,)
    velocity: jnp.ndarray           # total surface velocity in the body frame (N, 3), m/s
    inflow: jnp.ndarray             # V_in at centroids (N, 3)
    pressure: jnp.ndarray           # p - p_0 (N,), Pa
    kutta_residual: jnp.ndarray     # max |p_back - p_face| / (0.5 rho |V_in,TE|^2) at the TE
    #                                 (the pressure forms: over the strips that carry it)
    kutta_iterations: jnp.ndarray
    kutta_converged: jnp.ndarray    # bool


def _surface_flow(body: BemBody, panels, phi, inflow, density):
    frozen = (int(body.tip_closure),) if body.lifting else ()
    vel = surface_velocity(split_patches(phi, body), split_patches(panels.centroids, body),
                           split_patches(panels.normals, body), split_patches(inflow, body),
                           frozen_tip_rows=frozen)
    vel = jnp.concatenate([v.reshape(-1, 3) for v in vel], axis=0)
    pressure = 0.5 * density * (jnp.sum(inflow**2, -1) - jnp.sum(vel**2, -1))
    return vel, pressure


#: the Kutta conditions of :func:`solve_flow` (``[bem] kutta``)
KUTTA_CONDITIONS = ("pressure", "linear", "pressure-te")

# Weight of the pressure Kutta's fourth-difference dissipation (:func:`kutta_dissipation`),
# applied as KUTTA_DISSIPATION (M' / KUTTA_DISSIPATION_STRIPS)^2 for M' strips, so that it
# vanishes like h^2 on smooth solutions. Chosen on DTMB 4119 at J = 0.833 (docs/validation.md,
# "Radial convergence"): it leaves the default 20 x 24 mesh's inviscid KT unchanged to 5
# digits and lets 80 and 96 strips converge. A first version without the (M'/48)^2 factor,
# acting on the jumps rather than on their correction to the Morino ones, did not converge
# at 80 strips with weights 0.1 and 0.01, and with 10 moved the default mesh's KT by 5e-4.
KUTTA_DISSIPATION = 1.0
KUTTA_DISSIPATION_STRIPS = 48


def kutta_dissipation(jump, reference, weight):
    '''The dissipation ``-weight D2^T D2 (jump / reference)`` added to the pressure-Kutta
    residual of the strips that carry one (MC',) (dimensionless, like the residual).

    D2 is the (MC'-2) x MC' second difference across the strips, so D2^T D2 is the
    fourth difference in the interior with the natural end rows of a smoothing penalty: it
    vanishes on linear distributions and is O(h^4 d^4 Gamma / ds^4) on smooth ones, while
    the odd-even mode (-1)^j A gets 16 A. Why it is needed: the surface velocity comes from
    central differences of the potential across the strips (``surface_velocity``), which a
    sawtooth in the trailing-edge jumps does not reach, and once the strips are narrower
    than the trailing-edge panels the chordwise part of the residual hardly sees it either.
    Equal pressure then leaves that mode nearly free: on DTMB 4119 (20 per side, J = 0.833,
    fixed wake) Newton's root had a sawtooth of 0.5 % of the peak circulation at 64 strips,
    and at 80 and 96 strips Newton stalled at a residual of 1e-4 with an alternating
    circulation of +-25 to +-47 (the peak is 0.034). The sign follows the residual's own:
    (p_back - p_face) falls as the jump (phi_back - phi_face) grows. This is the
    artificial dissipation of central-difference flow solvers (Jameson, Schmidt & Turkel
    1981), applied to the Kutta equations only.
    '''
    g = jump / reference
    d2 = g[:-2] - 2.0 * g[1:-1] + g[2:]
    penalty = jnp.zeros_like(g).at[:-2].add(d2).at[1:-1].add(-2.0 * d2).at[2:].add(d2)
    return -weight * penalty


def odd_even_content(jump, r_R, outer: float = 0.95):
    """Odd-even (sawtooth) content of a radial distribution, the mode that
    :func:`kutta_dissipation` damps: max over the strips inside r/R = ``outer`` of
    |G_(j-1) - 2 G_j + G_(j+1)| / 4, over max |G| (the tip's own curvature left out). A
    smooth DTMB 4119 circulation gives 3e-3 to 4e-3 at 24 strips and 5e-4 to 1e-3 at 48-96
    (linear Kutta); the undamped pressure Kutta gave 5e-3 at 64 strips and about 1 at 80."""
    g = jnp.asarray(jump)
    alternating = jnp.abs(g[:-2] - 2.0 * g[1:-1] + g[2:]) / 4.0
    inner = jnp.asarray(r_R)[1:-1] < outer
    return jnp.max(jnp.where(inner, alternating, 0.0)) / jnp.max(jnp.abs(g))


def solve_flow(
    body: BemBody,
    matrices: BodyMatrices,
    factors: Factorisation,
    inflow,
    wake_matrix=None,
    *,
    density: float = 1000.0,
    kutta: str = "pressure",
    tolerance: float = 1e-12,
    max_iterations: int = 30,
    dissipation: float = KUTTA_DISSIPATION,
    panels=None,
) -> FlowSolution:
    """Solve eq. (5) with the Kutta condition for the inflow ``V_in`` at the key centroids.

    ``kutta``: "linear" (Morino), "pressure" (iterative, equal pressure on the two
    trailing-edge panels of each strip) or "pressure-te" (equal pressure at the trailing edge
    itself: each side's pressure extrapolated from its last two panels, linear in the square
    root of the arc length from the trailing edge, :func:`trailing_edge_extrapolation`).
    ``tolerance`` is on the TE pressure jump normalised by the local 0.5 rho |V_in|^2, plus
    the pressure forms' dissipation (weight ``dissipation``, :func:`kutta_dissipation`; 0
    turns it off). ``panels``: ``body_panels(body)`` if already built (default: built here;
    each build is a trace of the panel geometry, and under ``jax.grad`` a reverse pass).
    """
    panels = body_panels(body) if panels is None else panels
    sigma = -jnp.sum(inflow * panels.normals, axis=-1)
    rhs = -matrices.source @ sigma
    if not body.lifting:
        phi = linear_solve(matrices.dipole, factors, rhs)
        vel, p = _surface_flow(body, panels, phi, inflow, density)
        z = jnp.zeros(())
        return FlowSolution(phi, jnp.zeros((0,)), sigma, vel, inflow, p, z, z.astype(int),
                            jnp.asarray(True))

    mc = body.n_strips
    both = linear_solve(matrices.dipole, factors, jnp.concatenate([rhs[:, None], wake_matrix],
                                                                  axis=1))
    phi_b, influence_w = both[:, 0], both[:, 1:]
    face, back = trailing_edge_panels(body)

    # Morino Kutta: Delta phi = phi_back - phi_face, with phi = phi_b + M Delta phi.
    k_phi_b = phi_b[back] - phi_b[face]
    k_m = influence_w[back] - influence_w[face]
    jump_linear = jnp.linalg.solve(jnp.eye(mc) - k_m, k_phi_b)
    scale = 0.5 * density * jnp.sum(inflow[back] ** 2, -1)

    # Tip closure (``body.tip_closure`` = k strips): at a closed (zero-chord or knife-edge) tip
    # the outer strips' trailing-edge panels are nearly degenerate and their pressure jump
    # hardly depends on their own Delta phi, so equal pressure there is ill-posed (Newton
    # stalls, or lands on a spurious root with Gamma ~ 0). Those k strips instead follow the
    # elliptic tip loading Gamma ~ sqrt(s_tip - s) from the anchor strip just inboard of them
    # (s the arc length along the trailing edge).
    k_tip = int(body.tip_closure)
    if k_tip:
        if not 0 < k_tip < mc:
            raise ValueError(f"tip_closure = {k_tip} strips must be in [1, {mc - 1}]")
        te = body.patches[0][0]
        seg = jnp.sqrt(jnp.sum((te[1:] - te[:-1]) ** 2, axis=-1))
        s_nodes = jnp.concatenate([jnp.zeros(1), jnp.cumsum(seg)])
        s_mid = 0.5 * (s_nodes[1:] + s_nodes[:-1])
        anchor = mc - k_tip - 1
        ratio = jnp.sqrt((s_nodes[-1] - s_mid[anchor + 1:]) / (s_nodes[-1] - s_mid[anchor]))

    if kutta == "pressure-te":
        w_face, w_back = trailing_edge_extrapolation(body)

        def te_pressures(p):
            return (p[face] + w_face * (p[face] - p[face + mc]),
                    p[back] + w_back * (p[back] - p[back - mc]))
    else:
        def te_pressures(p):
            return p[face], p[back]

    n_pressure = anchor + 1 if k_tip else mc      # strips that carry equal pressure
    reference = jnp.max(jnp.abs(jump_linear)) + 1e-30
    weight = (dissipation * (n_pressure / KUTTA_DISSIPATION_STRIPS) ** 2
              if kutta != "linear" and n_pressure >= 3 else 0.0)

    def te_pressure_jump(p):
        p_face, p_back = te_pressures(p)
        return (p_back - p_face)[:n_pressure] / scale[:n_pressure]

    def residual(jump):
        phi = phi_b + influence_w @ jump
        _, p = _surface_flow(body, panels, phi, inflow, density)
        pressure_jump = te_pressure_jump(p)
        if weight:
            pressure_jump = pressure_jump + kutta_dissipation(
                (jump - jump_linear)[:n_pressure], reference, weight)
        if not k_tip:
            return pressure_jump
        closure = (jump[anchor + 1:] - ratio * jump[anchor]) / (jnp.max(jnp.abs(jump)) + 1e-30)
        return jnp.concatenate([pressure_jump, closure])

    if kutta == "linear":
        jump = jump_linear
        iters = jnp.asarray(0)
        res = jnp.max(jnp.abs(residual(jump)))
        converged = jnp.asarray(True)
    elif kutta in ("pressure", "pressure-te"):
        jump, (iters, res) = _pressure_kutta(residual, jump_linear, tolerance, max_iterations)
        converged = res <= tolerance * 10.0
    else:
        raise ValueError(f"kutta must be one of {KUTTA_CONDITIONS}, got {kutta!r}")
    phi = phi_b + influence_w @ jump
    vel, p = _surface_flow(body, panels, phi, inflow, density)
    if kutta != "linear":
        # what is left of the pressure jump itself (the iteration's residual also holds the
        # dissipation, which is what it drove below the tolerance)
        res = jnp.max(jnp.abs(te_pressure_jump(p)))
    return FlowSolution(phi, jump, sigma, vel, inflow, p, res, iters, converged)


def trailing_edge_extrapolation(body: BemBody):
    """Weights w (MC,) per side with p_TE = p_1 + w (p_1 - p_2) for ``kutta = "pressure-te"``.

    p_1, p_2 are the pressures of the last and last-but-one panels of the side, whose centres
    lie at arc lengths s_1 < s_2 from the trailing edge along the strip's mid-line (the mean of
    its two bounding grid lines). Near a trailing edge where the Kutta condition holds the
    loading grows like sqrt(s) (thin-aerofoil theory: the flat-plate loading
    ~ sqrt((1 - x)/x)), so p is extrapolated linearly in sqrt(s) to s = 0:
    w = sqrt(s_1) / (sqrt(s_2) - sqrt(s_1)). Equal pressure at the panel centroids ("pressure")
    imposes zero loading half a panel upstream of the edge, which unloads the aft chord by an
    amount that shrinks with the trailing-edge panel (docs/validation.md, mesh convergence). Arc
    lengths, not distances to the edge: on a strip of vanishing chord (a wing tip) the second
    centroid can lie nearer the edge's midpoint than the first.
    """
    nodes = body.patches[0]
    mid = 0.5 * (nodes[:, 1:] + nodes[:, :-1])                 # (2 NC + 1, MC, 3)

    def weight(first, second, third):
        a = jnp.sqrt(jnp.sum((mid[second] - mid[first]) ** 2, axis=-1))
        b = jnp.sqrt(jnp.sum((mid[third] - mid[second]) ** 2, axis=-1))
        r1, r2 = jnp.sqrt(0.5 * a), jnp.sqrt(a + 0.5 * b)
        return r1 / (r2 - r1)

    return weight(0, 1, 2), weight(-1, -2, -3)


def _pressure_kutta(residual, initial, tolerance, max_iterations):
    """Newton iteration on the MC trailing-edge jumps, differentiated implicitly."""

    def newton(f, x0):
        def cond(state):
            _, k, r = state
            return (k < max_iterations) & (r > tolerance)

        def body_fn(state):
            x, k, _ = state
            fx = f(x)
            jac = jax.jacfwd(f)(x)
            step = jnp.linalg.solve(jac, fx)
            # damped Newton: of the step lengths 1, 1/2, ..., 1/128 take the one with the
            # smallest residual (light loading can make the full step overshoot)
            alphas = 0.5 ** jnp.arange(8.0)
            trials = x[None, :] - alphas[:, None] * step[None, :]
            norms = jax.vmap(lambda t: jnp.max(jnp.abs(f(t))))(trials)
            best = jnp.argmin(norms)
            return trials[best], k + 1, norms[best]

        r0 = jnp.max(jnp.abs(f(x0)))
        x, k, r = jax.lax.while_loop(cond, body_fn, (x0, jnp.asarray(0), r0))
        # auxiliary outputs are floats: custom_root differentiates through them
        return x, (k.astype(float), r)

    def tangent_solve(g, y):
        # g is linear: its matrix from its action on the basis (no forward-mode AD needed,
        # so this also works through kernels that carry custom VJPs)
        jac = jax.vmap(g)(jnp.eye(y.size)).T
        return jnp.linalg.solve(jac, y)

    return jax.lax.custom_root(residual, initial, newton, tangent_solve, has_aux=True)


def integrate_forces(panels, pressure, traction=None):
    """Force and moment about the origin on the panels, F = sum (-p n + tau) dS (N, N m).

    For propellers see :func:`diffprop.bem.forces.propeller_forces` (symmetry copies, KT, KQ).
    """
    f = -pressure[:, None] * panels.normals * panels.areas[:, None]
    if traction is not None:
        f = f + traction * panels.areas[:, None]
    return f.sum(0), jnp.cross(panels.centroids, f).sum(0)
