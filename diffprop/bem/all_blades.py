"""All-blade panel solution: every blade has its own unknowns (issue 28, item 3).

Key-blade symmetry (``solver``) puts the unknowns on blade 0 and its hub sector and sums the
influence of the Z rotated copies into one N x N matrix. In a wake field that varies around
the disc every blade sees its own inflow, so here blade b (with its hub sector, in its own
blade-fixed position, rotated by 2 pi b / Z about x) carries its own potential phi^(b) (N)
and trailing-edge jumps Delta phi^(b) (MC). Green's identity (paper eq. 5) at the
collocation points of blade b reads

    sum_c A_(c-b) phi^(c) = - sum_c S_(c-b) sigma^(c) + sum_c W_(c-b) Delta phi^(c)     (1)

with the per-copy blocks (subscripts mod Z; :func:`copy_blocks`)

    A_k = 2 pi I delta_k0 - D_k,  D_k, S_k (N, N): doublet and source influence of copy k
    (the key body rotated by 2 pi k / Z) at the key body's collocation points,
    W_k (N, MC): doublet influence of copy k's wake sheet (the same frozen helical sheet),

since rotating blades b and c together by -2 pi b / Z carries the pair onto (0, c - b). The
sums over k of D_k, S_k, W_k are the symmetric matrices of ``solver.assemble_body`` and
``solver.assemble_wake``. Gauss's self term (a closed surface subtends -2 pi at a point on
it) sets D_ii from the row sum over ALL copies (all blades and the full hub): the diagonal
entry belongs to copy 0, so block 0's diagonal takes the whole shift.

The system (1) with the linear (Morino) Kutta condition Delta phi^(b) = phi^(b)_back -
phi^(b)_face (``solver.solve_flow``) is block-circulant in the blade index. The discrete
Fourier transform over the blade index, x_hat_m = sum_b x^(b) w^(-m b) with w = exp(2 pi i /
Z), decouples it into Z complex systems (Davis 1979, "Circulant matrices", ch. 5)

    A_hat_m phi_hat_m = r_hat_m + W_hat_m Delta phi_hat_m,   Delta phi_hat_m = K phi_hat_m
    A_hat_m = sum_k A_k w^(m k),  W_hat_m = sum_k W_k w^(m k)                              (2)

(K the Kutta selector, the same on every blade). The data are real, so modes m and Z - m are
complex conjugates and only m = 0 .. Z // 2 are factorised (``numpy.fft.rfft`` layout);
mode 0 is the symmetric key-blade problem. Each mode's Kutta condition is the MC x MC
problem of ``solver.solve_flow``: with M_m = A_hat_m^-1 W_hat_m,
Delta phi_hat_m = (I - K M_m)^-1 K A_hat_m^-1 r_hat_m. The factors and M_m are built once per
geometry; every blade angle of a revolution is then a new right-hand side (all angles in one
batch of triangular solves). The pressure Kutta condition (``kutta="pressure"`` or
"pressure-te", the equations of ``solver.solve_flow`` on every blade) is Newton's method with
the exact Jacobian on the Z MC jumps of each angle, from the Morino jumps, with the potential
affine in the jumps, phi = A^-1 r + (A^-1 W) Delta phi (:func:`solve_body`,
:func:`wake_influence_blocks`).

Quasi-steady (labelled so in every output): at each blade angle the flow is solved as if the
inflow each blade sees there were steady, and the pressure is Bernoulli's with each panel's
local inflow, p - p_0 = rho/2 (|V_in|^2 - |V|^2). No shed vorticity, no d phi / dt: at 0.7 R
the reduced frequency is about 0.7 at 1P and 2.6 at 4P (issue 28), so it overestimates the
fluctuations (Sears' function falls below 1 there).

A non-circulant addition (a free-surface image breaks the blade symmetry) enters
:func:`solve_with_correction` as a matrix-free term, solved by GMRES preconditioned with the
circulant solve (:func:`solve_circulant`). The free-surface image of a revolution:
``quasi_steady_revolution(..., image=ImageOptions(shaft_depth_m, kind))`` (``image`` module
eqs. 2-3, linear Kutta), the per-angle GMRES in place of the circulant solve and every
other output as without it.

Inflow (wake-table conventions, ``diffprop.hull.wake_field``): ``theta_w = 0`` at 12
o'clock, positive clockwise seen from aft; a blade-fixed point at frame angle theta_f (from
+y toward +z, counter-clockwise seen from aft) of blade 0 at blade angle theta_0 sits at
theta_w = theta_0 - theta_f; blade b's copy of it at theta_0 - 2 pi b / Z - theta_f. With
(vx, vt, vr) / V_S sampled there, the inflow in the blade-fixed frame is

    V_in = V_S (vx e_x + vr e_r - vt e_theta) - Omega x x                               (3)

(e_theta toward increasing frame theta, so the wake's vt, clockwise, is -e_theta). The blade
angle advances as theta_0 = rotation * 2 pi n t (clockwise for a right-handed propeller).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from diffprop._pytree import pytree_dataclass, static_field
from diffprop.bem import influence, solver
from diffprop.bem import openwater as ow
from diffprop.bem.forces import friction_traction, propeller_forces, section_friction
from diffprop.bem.kinematics import angular_velocity

#: the label carried by every quasi-steady output
QUASI_STEADY = "quasi-steady"


# ----------------------------------------------------------------------------------------
# Per-copy influence blocks
# ----------------------------------------------------------------------------------------
@pytree_dataclass
class CopyBlocks:
    """Influence of each copy k = 0 .. Z-1 (rotation 2 pi k / Z) on the key collocation points.

    dipole  A_k (Z, N, N): 2 pi I delta_k0 - D_k, Gauss's self term in block 0
    source  S_k (Z, N, N)
    wake    W_k (Z, N, MC): copy k's wake sheet, whole strip length
    """

    dipole: jnp.ndarray
    source: jnp.ndarray
    wake: jnp.ndarray


def _wake_copies_corners(body: solver.BemBody):
    """Wake corners of all copies as (NW, Z * MC, 4, 3): the influence routine sums the
    leading (wake panel) axis, leaving one column per (copy, strip)."""
    grouped = solver._grouped_wake(body)                 # (Z, NW, MC, 4, 3)
    z, nw, mc = grouped.shape[:3]
    return jnp.swapaxes(grouped, 0, 1).reshape(nw, z * mc, 4, 3)


@jax.jit
def _wake_copy_search_geometry(body: solver.BemBody):
    return solver.body_panels(body).centroids, _wake_copies_corners(body)


def wake_copy_near_pairs(body: solver.BemBody, size=None):
    """Pair list (concrete, outside jit) for the per-copy wake blocks: the same pairs as
    ``solver.wake_near_pairs`` in the (wake panel, copy, strip) layout of
    :func:`copy_blocks`."""
    centroids, corners = _wake_copy_search_geometry(body)
    return solver._stable(influence.find_near_pairs(centroids, corners, size=size))


def copy_blocks(body: solver.BemBody, near_body, near_wake_copies, panels=None) -> CopyBlocks:
    """A_k, S_k, W_k of module eq. (1) (traceable).

    ``near_body``: the key body's pair list (``solver.body_near_pairs``; its panel index
    g N + j is the flat index of the copies, which is the layout used here);
    ``near_wake_copies``: :func:`wake_copy_near_pairs`. The blocks come from the same far
    form and exact near-pair corrections as ``solver.assemble_body`` / ``assemble_wake``,
    only not summed over the copies, so sum_k A_k, S_k, W_k equal those matrices to
    rounding (tests/test_all_blades.py).
    """
    panels = solver.body_panels(body) if panels is None else panels
    n, z = panels.areas.shape[0], body.blades
    copies = solver._copies(panels.corners, z).reshape(z * n, 4, 3)
    s, d = influence.influence_matrices(panels.centroids, copies, near=near_body)
    s = jnp.moveaxis(s.reshape(n, z, n), 1, 0)
    d = jnp.moveaxis(d.reshape(n, z, n), 1, 0)
    if body.gauss_self_term:
        # D_ii = -2 pi - sum_{(k, j) != (0, i)} D_k,ij: the row over all copies, in block 0
        excess = jnp.sum(d, axis=(0, 2)) + 2.0 * jnp.pi
        d = d.at[0].add(-jnp.diag(excess))
    a = -d.at[0].add(-2.0 * jnp.pi * jnp.eye(n))
    w = influence.doublet_matrix(panels.centroids, _wake_copies_corners(body),
                                 near=near_wake_copies)
    mc = body.n_strips
    w = jnp.moveaxis(w.reshape(n, z, mc), 1, 0)
    return CopyBlocks(a, s, w)


# ----------------------------------------------------------------------------------------
# Block-circulant algebra
# ----------------------------------------------------------------------------------------
def _block_modes(blocks):
    """sum_k C_k w^(m k), m = 0 .. Z // 2 (module eq. 2), from blocks (Z, ...) (complex)."""
    z = blocks.shape[0]
    return (z * jnp.fft.ifft(blocks, axis=0))[: z // 2 + 1]


def _to_modes(x):
    """x_hat_m = sum_b x^(b) w^(-m b), m = 0 .. Z // 2, for real x (Z, ...)."""
    return jnp.fft.rfft(x, axis=0)


def _from_modes(x_hat, blades: int):
    return jnp.fft.irfft(x_hat, n=blades, axis=0)


def circulant_apply(blocks, x):
    """(C x)^(b) = sum_k C_k x^((b + k) mod Z) for blocks C (Z, P, Q) and x (Z, Q, ...)."""
    z = blocks.shape[0]
    index = (jnp.arange(z)[None, :] + jnp.arange(z)[:, None]) % z     # [k, b] -> b + k
    return jnp.einsum("kpq,kbq...->bp...", blocks, x[index])


@pytree_dataclass
class CirculantSystem:
    """The factorised block-circulant problem of module eq. (2), per mode m = 0 .. Z // 2.

    blocks        the real per-copy blocks (for the matrix-vector product)
    factors       LU of each mode's A_hat_m (``solver.Factorisation``, batched over modes)
    wake_modes    W_hat_m (Zh, N, MC)
    influence     M_m = A_hat_m^-1 W_hat_m (Zh, N, MC)
    kutta         I - K M_m (Zh, MC, MC), K the Morino Kutta selector (back - face)
    """

    blocks: CopyBlocks
    factors: solver.Factorisation
    wake_modes: jnp.ndarray
    influence: jnp.ndarray
    kutta: jnp.ndarray
    blades: int = static_field(default=1)
    face: tuple = static_field(default=())
    back: tuple = static_field(default=())


def _kutta_select(x, face, back):
    """K x = x[back] - x[face] along axis 1 of x (Z, N, ...)."""
    return x[:, np.asarray(back)] - x[:, np.asarray(face)]


def _kutta_select_transpose(y, face, back, n):
    """K^T y (Z, N, ...) for y (Z, MC, ...)."""
    out = jnp.zeros((y.shape[0], n) + y.shape[2:], y.dtype)
    return out.at[:, np.asarray(back)].add(y).at[:, np.asarray(face)].add(-y)


def _mode_solve(factors, b, *, hermitian=False):
    """A_hat_m^-1 b_m (or A_hat_m^-H b_m) per mode; b (Zh, N, ...)."""
    if hermitian:         # A^H x = b  <=>  A^T conj(x) = conj(b)
        return jnp.conj(jax.vmap(lambda f, v: solver.lu_solve(f, v, transpose=True))(
            factors, jnp.conj(b)))
    return jax.vmap(solver.lu_solve)(factors, b)


def trailing_edge_indices(body: solver.BemBody):
    """(face, back) flat indices of the trailing-edge panels of each strip, as static tuples
    (``solver.trailing_edge_panels`` from the static panel counts)."""
    nc2, mc = body.patch_shapes[0]
    return tuple(range(mc)), tuple((nc2 - 1) * mc + j for j in range(mc))


def circulant_system(blocks: CopyBlocks, body: solver.BemBody) -> CirculantSystem:
    """Factorise each mode's body matrix and its Kutta problem (outside the differentiated
    path, like ``solver.factorise``; derivatives go through :func:`solve_all_blades`)."""
    blocks_c = jax.lax.stop_gradient(blocks)
    a_modes = _block_modes(blocks_c.dipole)
    lu, _, perm = jax.lax.linalg.lu(jnp.swapaxes(a_modes, -1, -2))
    factors = solver.Factorisation(lu, perm)
    w_modes = _block_modes(blocks_c.wake)
    m = _mode_solve(factors, w_modes)
    face, back = trailing_edge_indices(body)
    mc = len(face)
    kutta = jnp.eye(mc)[None] - _kutta_select(m, face, back)
    return CirculantSystem(blocks, factors, w_modes, m, kutta, body.blades, face, back)


def circulant_matvec(system: CirculantSystem, phi, jump):
    """The all-blade operator L (phi, Delta phi) = (A phi - W Delta phi, Delta phi - K phi),
    phi (Z, N, ...), jump (Z, MC, ...): module eq. (1) with the Morino Kutta condition."""
    blocks = system.blocks
    body = circulant_apply(blocks.dipole, phi) - circulant_apply(blocks.wake, jump)
    return body, jump - _kutta_select(phi, system.face, system.back)


def solve_circulant(system: CirculantSystem, body_rhs, kutta_rhs=None):
    """L^-1 (r, g) by the Fourier modes (no implicit differentiation; see
    :func:`solve_all_blades`): r (Z, N, ...) body right-hand side, g (Z, MC, ...) the Kutta
    one (default 0). Returns (phi (Z, N, ...), Delta phi (Z, MC, ...))."""
    z = system.blades
    r_hat = _to_modes(body_rhs)
    y = _mode_solve(system.factors, r_hat)
    k_rhs = _kutta_select(y, system.face, system.back)
    if kutta_rhs is not None:
        k_rhs = k_rhs + _to_modes(kutta_rhs)
    jump_hat = _batched_solve(system.kutta, k_rhs)
    phi_hat = y + jnp.einsum("mnl,ml...->mn...", system.influence, jump_hat)
    return _from_modes(phi_hat, z), _from_modes(jump_hat, z)


def _batched_solve(matrices, rhs):
    """matrices[m]^-1 rhs[m] for rhs (Zh, MC, ...)."""
    flat = rhs.reshape(rhs.shape[:2] + (-1,))
    return jnp.linalg.solve(matrices, flat).reshape(rhs.shape)


def solve_circulant_transpose(system: CirculantSystem, body_rhs, kutta_rhs):
    """L^-T (a, c): per mode the transposed system [[A^H, -K^T], [-W^H, I]] (u, v) = (a, c)
    (the DFT of a transposed block-circulant operator has the conjugate-transposed modes),
    solved with the same factors by Woodbury's identity:
    u = A^-H (z + K^T q), (I - (K M)^H) q = M^H z, z = a + K^T c; v = c + W^H u."""
    n = body_rhs.shape[1]
    a_hat, c_hat = _to_modes(body_rhs), _to_modes(kutta_rhs)
    zz = a_hat + _kutta_select_transpose(c_hat, system.face, system.back, n)
    mh_z = jnp.einsum("mnl,mn...->ml...", jnp.conj(system.influence), zz)
    q = _batched_solve(jnp.conj(jnp.swapaxes(system.kutta, -1, -2)), mh_z)
    u = _mode_solve(system.factors,
                    zz + _kutta_select_transpose(q, system.face, system.back, n),
                    hermitian=True)
    v = c_hat + jnp.einsum("mnl,mn...->ml...", jnp.conj(system.wake_modes), u)
    return _from_modes(u, system.blades), _from_modes(v, system.blades)


def solve_all_blades(system: CirculantSystem, body_rhs):
    """(phi, Delta phi) of module eq. (1) with the Morino Kutta condition (homogeneous), body
    right-hand side r (Z, N, ...). With Delta phi = K phi substituted, phi solves the square
    block-circulant system (A - W K) phi = r, whose modes are inverted by Woodbury's identity
    with the factors (:func:`solve_circulant`), and the jumps are K phi. Differentiated
    implicitly (``jax.lax.custom_linear_solve``: the tangent is one more circulant solve,
    reverse mode one transposed solve; derivatives w.r.t. the geometry enter through the
    blocks of the matrix-vector product)."""
    blocks = system.blocks
    face, back = system.face, system.back
    zeros = lambda x: jnp.zeros((x.shape[0], len(face)) + x.shape[2:], x.dtype)

    def matvec(phi):
        return (circulant_apply(blocks.dipole, phi)
                - circulant_apply(blocks.wake, _kutta_select(phi, face, back)))

    def solve(_, b):
        return solve_circulant(system, b)[0]

    def transpose_solve(_, b):
        return solve_circulant_transpose(system, b, zeros(b))[0]

    phi = jax.lax.custom_linear_solve(matvec, body_rhs, solve, transpose_solve)
    return phi, _kutta_select(phi, face, back)


def solve_body(system: CirculantSystem, rhs):
    """A^-1 r for the block-circulant body matrix alone (no Kutta), r (Z, N, ...), by the
    Fourier modes; differentiated implicitly like :func:`solve_all_blades` (the transposed
    modes are A_hat_m^H)."""
    z = system.blades

    def matvec(x):
        return circulant_apply(system.blocks.dipole, x)

    def solve(_, b):
        return _from_modes(_mode_solve(system.factors, _to_modes(b)), z)

    def transpose_solve(_, b):
        return _from_modes(_mode_solve(system.factors, _to_modes(b), hermitian=True), z)

    return jax.lax.custom_linear_solve(matvec, rhs, solve, transpose_solve)


def wake_influence_blocks(system: CirculantSystem):
    """The blocks M_k (Z, N, MC) of A^-1 W (block-circulant like A and W): the potential on the
    key body per unit jump on copy k's wake strips. From one solve with the MC columns of
    blade 0's wake, (W e_0)^(b) = W_(-b), whose solution is M_(-b); differentiated
    implicitly (:func:`solve_body`)."""
    z = system.blades
    minus = (-np.arange(z)) % z
    x = solve_body(system, system.blocks.wake[minus])
    return x[minus]


def _blade_kutta_residual(body: solver.BemBody, kutta: str, dissipation: float):
    """The pressure-Kutta residual of one blade, ``residual(jump, p, scale, jump_linear)``:
    ``solver.solve_flow``'s equations (equal pressure at the trailing-edge panels, or at the
    edge itself for "pressure-te"; the fourth-difference dissipation; the elliptic tip
    closure of ``body.tip_closure`` strips), repeated here for a blade of the all-blade
    system (p (N,) its pressures, scale (MC,) its 0.5 rho |V_in|^2 at the back TE panels)."""
    nc2, mc = body.patch_shapes[0]
    face, back = (np.asarray(v) for v in trailing_edge_indices(body))
    k_tip = int(body.tip_closure)
    if k_tip and not 0 < k_tip < mc:
        raise ValueError(f"tip_closure = {k_tip} strips must be in [1, {mc - 1}]")
    if k_tip:
        te = body.patches[0][0]
        seg = jnp.sqrt(jnp.sum((te[1:] - te[:-1]) ** 2, axis=-1))
        s_nodes = jnp.concatenate([jnp.zeros(1), jnp.cumsum(seg)])
        s_mid = 0.5 * (s_nodes[1:] + s_nodes[:-1])
        anchor = mc - k_tip - 1
        ratio = jnp.sqrt((s_nodes[-1] - s_mid[anchor + 1:]) / (s_nodes[-1] - s_mid[anchor]))
    if kutta == "pressure-te":
        w_face, w_back = solver.trailing_edge_extrapolation(body)

        def te_pressures(p):
            return (p[face] + w_face * (p[face] - p[face + mc]),
                    p[back] + w_back * (p[back] - p[back - mc]))
    else:
        def te_pressures(p):
            return p[face], p[back]
    n_pressure = anchor + 1 if k_tip else mc
    weight = (dissipation * (n_pressure / solver.KUTTA_DISSIPATION_STRIPS) ** 2
              if n_pressure >= 3 else 0.0)

    def pressure_jump(p, scale):
        p_face, p_back = te_pressures(p)
        return (p_back - p_face)[:n_pressure] / scale[:n_pressure]

    def residual(jump, p, scale, jump_linear):
        out = pressure_jump(p, scale)
        if weight:
            reference = jnp.max(jnp.abs(jump_linear)) + 1e-30
            out = out + solver.kutta_dissipation((jump - jump_linear)[:n_pressure], reference,
                                                 weight)
        if not k_tip:
            return out
        closure = (jump[anchor + 1:] - ratio * jump[anchor]) / (jnp.max(jnp.abs(jump)) + 1e-30)
        return jnp.concatenate([out, closure])

    return residual, pressure_jump


def solve_with_correction(system: CirculantSystem, correction, body_rhs, kutta_rhs=None, *,
                          tolerance: float = 1e-10, restart: int = 30, max_iterations: int = 10):
    """(L + E)^-1 (r, g) for a non-circulant matrix-free addition E to the body equation.

    ``correction(phi, jump) -> (Z, N)``: E's contribution to the body equation for one
    right-hand side (phi (Z, N), jump (Z, MC)), e.g. a free-surface image's influence.
    Restarted GMRES (``jax.scipy.sparse.linalg.gmres``; Saad & Schultz 1986) with the
    circulant solve :func:`solve_circulant` as its preconditioner ``M`` (and its start), so
    for a small E it converges in a few iterations. Returns
    (phi, jump, converged, relative residual); ``converged`` is
    |(L + E) x - b| <= 10 tolerance |b| (JAX's gmres reports no flag of its own).
    Not implicitly differentiated (the issue's image term is not built yet)."""
    if kutta_rhs is None:
        kutta_rhs = jnp.zeros((body_rhs.shape[0], len(system.face)))

    def full(x):
        body, kutta = circulant_matvec(system, *x)
        return body + correction(*x), kutta

    b = (body_rhs, kutta_rhs)
    x, _ = jax.scipy.sparse.linalg.gmres(
        full, b, x0=solve_circulant(system, *b), M=lambda v: solve_circulant(system, *v),
        tol=tolerance, atol=0.0, restart=restart, maxiter=max_iterations,
        solve_method="batched")
    res = jax.tree.map(lambda p, q: p - q, full(x), b)
    norm = lambda t: jnp.sqrt(sum(jnp.sum(v**2) for v in jax.tree.leaves(t)))
    rel = norm(res) / jnp.maximum(norm(b), 1e-300)
    return x[0], x[1], rel <= 10.0 * tolerance, rel


# ----------------------------------------------------------------------------------------
# The all-blade model
# ----------------------------------------------------------------------------------------
@pytree_dataclass
class AllBladeModel:
    """The geometry-fixed part of an all-blade analysis: the open-water model (mesh, panels,
    strips), the frozen wake sheet and the factorised circulant system."""

    model: ow.OpenWaterModel
    body: solver.BemBody
    system: CirculantSystem
    strip_theta_rad: jnp.ndarray          # (MC,) frame angle of each strip's mid-chord point


def strip_mid_chord_angle(blade_nodes):
    """Frame angle (rad, from +y toward +z) of each strip's mid-chord point: the mean of the
    leading- and trailing-edge nodes of its two bounding rows."""
    nc = (blade_nodes.shape[0] - 1) // 2
    te = 0.5 * (blade_nodes[0] + blade_nodes[-1])
    mid = 0.5 * (blade_nodes[nc] + te)
    mid = 0.5 * (mid[1:] + mid[:-1])
    return jnp.arctan2(mid[:, 2], mid[:, 1])


def build_all_blade_model(model: ow.OpenWaterModel, wake_nodes, near_wake_copies) -> AllBladeModel:
    """Traceable: the per-copy blocks for the frozen sheet ``wake_nodes`` and their
    factorised circulant system (``near_wake_copies``: :func:`wake_copy_near_pairs`)."""
    body = ow.bem_body(model.mesh, wake_nodes)
    blocks = copy_blocks(body, model.near.body, near_wake_copies, model.panels)
    return AllBladeModel(model, body, circulant_system(blocks, body),
                         strip_mid_chord_angle(model.mesh.blade_nodes))


_build_all_blade_model_jit = jax.jit(build_all_blade_model)


def prepare_all_blades(model: ow.OpenWaterModel, wake_nodes) -> AllBladeModel:
    """Concrete driver: pair lists of the per-copy wake blocks, then blocks and factors."""
    body = ow.bem_body(model.mesh, wake_nodes)
    return _build_all_blade_model_jit(model, wake_nodes, wake_copy_near_pairs(body))


# ----------------------------------------------------------------------------------------
# Inflow from a wake field
# ----------------------------------------------------------------------------------------
def blade_angles(angles: int, rotation: int):
    """Blade angle theta_0 (wake-table convention) of blade 0 at ``angles`` equal steps of one
    revolution, in time order: theta_0 = rotation * 2 pi k / angles."""
    return rotation * 2.0 * jnp.pi * jnp.arange(angles) / angles


def wake_angles(frame_theta, blade_angle, blades: int):
    """theta_w (..., Z, P) of the points at frame angles ``frame_theta`` (P,) on each blade b
    for blade-0 angles ``blade_angle`` (...): theta_0 - 2 pi b / Z - theta_f, mod 2 pi."""
    b = 2.0 * jnp.pi * jnp.arange(blades) / blades
    theta = (jnp.asarray(blade_angle)[..., None, None] - b[:, None] - frame_theta)
    return jnp.mod(theta, 2.0 * jnp.pi)


def frame_inflow(points, vx, vt, vr, ship_speed_m_s, shaft_speed_rps, rotation: int):
    """Module eq. (3): V_in (..., P, 3) in the blade-fixed frame at key-blade ``points``
    (P, 3) for wake samples vx, vt, vr (..., P) / V_S (wake-table convention)."""
    theta = jnp.arctan2(points[:, 2], points[:, 1])
    e_r = jnp.stack([jnp.zeros_like(theta), jnp.cos(theta), jnp.sin(theta)], -1)
    e_t = jnp.stack([jnp.zeros_like(theta), -jnp.sin(theta), jnp.cos(theta)], -1)
    e_x = jnp.array([1.0, 0.0, 0.0])
    u = ship_speed_m_s * (vx[..., None] * e_x + vr[..., None] * e_r - vt[..., None] * e_t)
    omega = angular_velocity(shaft_speed_rps, rotation)
    return u - jnp.cross(jnp.broadcast_to(omega, points.shape), points)


def section_inflow(radius_m, vx, vt, ship_speed_m_s, shaft_speed_rps,
                   rotation: int):
    """(V_x, V_T): the axial and relative tangential inflow of a blade section at radius r,
    V_x = vx V_S, V_T = omega r - rotation vt V_S (h5-api: swirl with the rotation lowers it)."""
    omega = 2.0 * jnp.pi * shaft_speed_rps
    return vx * ship_speed_m_s, omega * radius_m - rotation * vt * ship_speed_m_s


def volumetric_mean_axial(wake_sampler, hub_radius_ratio, radial_points: int = 81,
                          theta_points: int = 360):
    """int_hub^1 int vx r dtheta dr / int r dtheta dr of the sampler (trapezoid in r on
    radial_points nodes, periodic rectangle rule in theta, exact for harmonics below
    theta_points / 2)."""
    r = jnp.linspace(hub_radius_ratio, 1.0, radial_points)
    t = 2.0 * jnp.pi * jnp.arange(theta_points) / theta_points
    vx = wake_sampler(r[:, None] + 0.0 * t, t + 0.0 * r[:, None])[0]
    mean_t = jnp.mean(vx, axis=1)
    return jnp.trapezoid(mean_t * r, r) / jnp.trapezoid(r, r)


# ----------------------------------------------------------------------------------------
# One revolution, quasi-steady
# ----------------------------------------------------------------------------------------
@pytree_dataclass
class QuasiSteadyRevolution:
    """A quasi-steady revolution (``label`` = "quasi-steady"): per blade angle (A), per blade
    (Z), per strip (MC). Coefficients KT = T / (rho n^2 D^4), KQ = Q / (rho n^2 D^5) (blades'
    pressure + friction, as open water). Harmonic amplitudes: x(psi) = x_0 + sum_q a_q
    cos(q psi - phase_q), psi = 2 pi n t the shaft angle, q the order per revolution (qP).
    """

    blade_angle_rad: jnp.ndarray         # (A,) theta_0 of blade 0 (wake-table convention)
    advance_ratio: jnp.ndarray           # J = V_A,mean / (n D)
    thrust_coefficient: jnp.ndarray      # (A, Z) per blade
    torque_coefficient: jnp.ndarray      # (A, Z)
    thrust_coefficient_inviscid: jnp.ndarray   # (A, Z)
    torque_coefficient_inviscid: jnp.ndarray   # (A, Z)
    total_thrust_coefficient: jnp.ndarray      # (A,) the propeller
    total_torque_coefficient: jnp.ndarray      # (A,)
    mean_thrust_coefficient: jnp.ndarray
    mean_torque_coefficient: jnp.ndarray
    efficiency: jnp.ndarray              # eta_B = J KT_mean / (2 pi KQ_mean)
    thrust_harmonics: jnp.ndarray        # (A//2+1,) amplitude a_q of the total KT
    thrust_harmonic_phase_rad: jnp.ndarray
    torque_harmonics: jnp.ndarray        # (A//2+1,) of the total KQ
    blade_thrust_harmonics: jnp.ndarray  # (A//2+1,) of blade 0's KT
    blade_torque_harmonics: jnp.ndarray
    cp_min: jnp.ndarray                  # (A, Z, MC) -Cp_min = -min (p - p_0) / q_local
    dynamic_pressure_Pa: jnp.ndarray     # (A, Z, MC) q_local = rho/2 (V_x^2 + V_T^2) (sigma-ready)
    strip_radius_m: jnp.ndarray          # (MC,)
    strip_wake_theta_rad: jnp.ndarray    # (A, Z, MC) wake angle of each strip's mid-chord point
    section_axial_m_s: jnp.ndarray       # (A, Z, MC) V_x there
    section_tangential_m_s: jnp.ndarray  # (A, Z, MC) V_T there
    wake_jump: jnp.ndarray               # (A, Z, MC) Delta phi per blade
    kutta_converged: jnp.ndarray         # (A,) bool
    kutta_residual: jnp.ndarray          # (A,) max TE pressure jump over the blades (linear:
    #                                      on q_local; pressure forms: on 0.5 rho |V_in,TE|^2,
    #                                      over the strips that carry it, as solve_flow)
    kutta_iterations: jnp.ndarray        # (A,) Newton iterations (0: linear)
    image_solve_residual: jnp.ndarray | None = None  # (A,) GMRES |L phi - r| / |r| with the
    #                                      image (``image`` not "none"), else None
    shaft_depth_m: jnp.ndarray | None = None        # the image's h, else None
    kutta: str = static_field(default="linear")
    label: str = static_field(default=QUASI_STEADY)
    image: str = static_field(default="none")

    @property
    def key_blade_cp_min(self):
        """(A, MC): -Cp_min(r) of blade 0 at each angle."""
        return self.cp_min[:, 0]


def harmonics(values, axis=0):
    """(amplitude, phase) of orders q = 0 .. A // 2 along ``axis`` (A equal steps of one
    period): x = a_0 + sum a_q cos(q psi - phase_q); a_0 is the mean, and at q = A / 2
    (even A) the amplitude of the alternating term. Content above A / 2 aliases (order q
    shows at |q - k A|): e.g. at 24 angles a 5-blade total's 20P appears as 4P."""
    a = values.shape[axis]
    f = jnp.fft.rfft(values, axis=axis) / a
    q = jnp.arange(f.shape[axis])
    shape = [1] * values.ndim
    shape[axis] = -1
    factor = jnp.where((q == 0) | (2 * q == a), 1.0, 2.0).reshape(shape)
    amp = factor * jnp.abs(f)
    phase = jnp.arctan2(f.imag, f.real)
    return amp, phase


def _pressure_kutta_revolution(abm: AllBladeModel, rhs, jump_linear, inflow, density, *,
                               kutta, tolerance, max_iterations, dissipation, batch):
    """The pressure Kutta condition on every blade at every angle: Newton's method with the
    exact Jacobian (``solver._pressure_kutta``: jax.jacfwd, damped steps, custom_root for the
    implicit derivative) on the Z MC jumps of each angle, from the Morino jumps. The
    potential is affine in the jumps, phi = A^-1 r + M Delta phi (:func:`solve_body`,
    :func:`wake_influence_blocks`). rhs (Z, N, A); jump_linear, inflow (A, Z, ...).
    Returns phi, jumps (A, Z, ...), Newton iterations and final residual (A,)."""
    body, system, panels = abm.body, abm.system, abm.model.panels
    z, mc = system.blades, len(system.face)
    back = np.asarray(system.back)
    phi_b = jnp.moveaxis(solve_body(system, rhs), -1, 0)                   # (A, Z, N)
    m_blocks = wake_influence_blocks(system)                               # (Z, N, MC)
    blade_residual, _ = _blade_kutta_residual(body, kutta, dissipation)
    flow = jax.vmap(lambda f, v: solver._surface_flow(body, panels, f, v, density)[1])

    def one_angle(args):
        phi_b_a, inflow_a, linear_a = args
        scale = 0.5 * density * jnp.sum(inflow_a[:, back] ** 2, -1)         # (Z, MC)

        def residual(flat_jump):
            j = flat_jump.reshape(z, mc)
            p = flow(phi_b_a + circulant_apply(m_blocks, j), inflow_a)
            return jax.vmap(blade_residual)(j, p, scale, linear_a).reshape(-1)

        j, (iters, res) = solver._pressure_kutta(residual, linear_a.reshape(-1), tolerance,
                                                 max_iterations)
        return j.reshape(z, mc), iters, res

    jump, iters, res = jax.lax.map(one_angle, (phi_b, inflow, jump_linear),
                                   batch_size=batch)
    phi = phi_b + jnp.moveaxis(circulant_apply(m_blocks, jnp.moveaxis(jump, 0, -1)), -1, 0)
    return phi, jump, iters, res


@pytree_dataclass
class ImageOptions:
    """The free-surface image of a revolution (``diffprop.bem.image``): ``kind`` "negative"
    (phi = 0 on the surface, the default of ERRATA 14), "rigid" (d phi / dn = 0, paper eq. 2)
    or "none" (no image: the image-free revolution, bit for bit); ``shaft_depth_m`` h, the
    shaft's depth below the plane (> R); GMRES ``tolerance`` (relative residual) and
    ``max_iterations`` (restarts of 20)."""

    shaft_depth_m: jnp.ndarray
    kind: str = static_field(default="negative")
    tolerance: float = static_field(default=1e-11)
    max_iterations: int = static_field(default=5)


@pytree_dataclass
class _ImageInputs:
    """What the traced core needs for the image (built outside jit)."""

    geometry: object
    pairs: object
    depth_m: jnp.ndarray
    orbits: object = static_field(default=None)
    sign: float = static_field(default=0.0)
    tolerance: float = static_field(default=1e-11)
    max_iterations: int = static_field(default=5)


class _Hashable:
    """Wraps the concrete orbit arrays as a static, hashable jit argument."""

    def __init__(self, value):
        self.value = value
        self._key = tuple(np.asarray(a).tobytes() for a in (value.members, value.bases,
                                                              value.base))

    def __hash__(self):
        return hash(self._key)

    def __eq__(self, other):
        return isinstance(other, _Hashable) and self._key == other._key


def _revolution_core(abm: AllBladeModel, v_panels, v_strips, blade_angle, strip_theta_w,
                     advance_ratio, ship_speed_m_s, conditions: ow.OpenWaterConditions,
                     image_inputs: _ImageInputs | None = None, *,
                     friction: bool, kutta: str = "linear", tolerance: float = 1e-12,
                     max_iterations: int = 30, dissipation: float = solver.KUTTA_DISSIPATION,
                     batch: int | None = None):
    """The flows and forces for the inflow samples v_panels (3, A, Z, N) and v_strips
    (2, A, Z, MC) (vx, vt, vr / V_S; vx, vt at the strips' mid-chord points).
    ``image_inputs``: the free-surface image (``image`` module eq. 2, linear Kutta; the
    per-angle GMRES of ``image.relabelled_solve`` replaces the circulant solve)."""
    model, body, system = abm.model, abm.body, abm.system
    prop, panels = model.propeller, model.panels
    rotation, z = model.mesh.rotation, prop.blades
    n, rho = conditions.shaft_speed_rps, conditions.density_kg_m3
    inflow = frame_inflow(panels.centroids, *v_panels, ship_speed_m_s, n, rotation)
    sigma = -jnp.sum(inflow * panels.normals, axis=-1)                     # (A, Z, N)
    sigma_cols = jnp.moveaxis(sigma, 0, -1)                                # (Z, N, A)
    rhs = -circulant_apply(system.blocks.source, sigma_cols)
    image_residual = depth = None
    if image_inputs is None:
        phi, jump = solve_all_blades(system, rhs)
        phi, jump = jnp.moveaxis(phi, -1, 0), jnp.moveaxis(jump, -1, 0)    # (A, Z, ...)
    else:
        from diffprop.bem import image as image_mod

        ii = image_inputs
        depth = ii.depth_m
        phi, jump, image_residual = image_mod.relabelled_solve(
            abm, ii.geometry, ii.orbits.value, ii.pairs, sigma, jnp.moveaxis(rhs, -1, 0),
            depth, ii.sign, tolerance=ii.tolerance, max_iterations=ii.max_iterations)
    a_count = phi.shape[0]
    flat = lambda x: x.reshape((a_count * z,) + x.shape[2:])
    iterations = jnp.zeros(a_count)
    newton_residual = jnp.zeros(a_count)
    if kutta != "linear":
        phi, jump, iterations, newton_residual = _pressure_kutta_revolution(
            abm, rhs, jump, inflow, rho, kutta=kutta, tolerance=tolerance,
            max_iterations=max_iterations, dissipation=dissipation, batch=batch)
    vel, p = jax.vmap(lambda f, v: solver._surface_flow(body, panels, f, v, rho))(
        flat(phi), flat(inflow))

    # the sections' local inflow (h5-api: V_T = omega r - rotation vt V_S)
    r_s, mc = model.strips.radius_m, model.strips.radius_m.shape[0]
    vx_s, vt_s = section_inflow(r_s, v_strips[0], v_strips[1], ship_speed_m_s, n,
                                rotation)                                   # (A, Z, MC)
    q_local = 0.5 * rho * (vx_s**2 + vt_s**2)

    nc2 = model.mesh.blade_nodes.shape[0] - 1
    n_blade = nc2 * mc
    forces = blade_forces_per_angle(model, conditions, panels, vel, p, q_local, advance_ratio,
                                    n, rho, rotation, friction)
    per = lambda x: x.reshape(a_count, z)
    kt, kq = per(forces.thrust_coefficient), per(forces.torque_coefficient)
    kt_i, kq_i = per(forces.thrust_coefficient_inviscid), per(forces.torque_coefficient_inviscid)
    kt_tot, kq_tot = kt.sum(1), kq.sum(1)
    kt_mean, kq_mean = jnp.mean(kt_tot), jnp.mean(kq_tot)

    # -Cp_min per strip on the local dynamic pressure, and the Kutta residual
    p_grid = p[:, :n_blade].reshape(a_count, z, nc2, mc)
    cp_min = -jnp.min(p_grid, axis=2) / q_local
    if kutta == "linear":
        face, back = np.asarray(system.face), np.asarray(system.back)
        te_jump = (p[:, back] - p[:, face]).reshape(a_count, z, mc) / q_local
        residual = jnp.max(jnp.abs(te_jump), axis=(1, 2))
        converged = jnp.ones(a_count, bool)
        if image_inputs is not None:
            converged = image_residual <= 10.0 * image_inputs.tolerance
    else:   # what is left of the pressure jump itself, on the strips that carry it
        _, pressure_jump = _blade_kutta_residual(body, kutta, dissipation)
        scale = 0.5 * rho * jnp.sum(flat(inflow)[:, np.asarray(system.back)] ** 2, -1)
        te_jump = jax.vmap(pressure_jump)(p, scale).reshape(a_count, -1)
        residual = jnp.max(jnp.abs(te_jump), axis=1)
        converged = newton_residual <= 10.0 * tolerance

    t_amp, t_phase = harmonics(kt_tot)
    q_amp, _ = harmonics(kq_tot)
    bt_amp, _ = harmonics(kt[:, 0])
    bq_amp, _ = harmonics(kq[:, 0])
    return QuasiSteadyRevolution(
        blade_angle_rad=blade_angle, advance_ratio=advance_ratio,
        thrust_coefficient=kt, torque_coefficient=kq,
        thrust_coefficient_inviscid=kt_i, torque_coefficient_inviscid=kq_i,
        total_thrust_coefficient=kt_tot, total_torque_coefficient=kq_tot,
        mean_thrust_coefficient=kt_mean, mean_torque_coefficient=kq_mean,
        efficiency=advance_ratio * kt_mean / (2.0 * jnp.pi * kq_mean),
        thrust_harmonics=t_amp, thrust_harmonic_phase_rad=t_phase, torque_harmonics=q_amp,
        blade_thrust_harmonics=bt_amp, blade_torque_harmonics=bq_amp,
        cp_min=cp_min, dynamic_pressure_Pa=q_local, strip_radius_m=r_s,
        strip_wake_theta_rad=strip_theta_w, section_axial_m_s=vx_s,
        section_tangential_m_s=vt_s, wake_jump=jump,
        kutta_converged=converged, kutta_residual=residual, kutta_iterations=iterations,
        image_solve_residual=image_residual, shaft_depth_m=depth, kutta=kutta,
        image="none" if image_inputs is None else _IMAGE_KINDS[image_inputs.sign])


_IMAGE_KINDS = {-1.0: "negative", 1.0: "rigid", 0.0: "none"}


_revolution_core_jit = jax.jit(_revolution_core, static_argnames=(
    "friction", "kutta", "tolerance", "max_iterations", "dissipation", "batch"))


def quasi_steady_revolution(abm: AllBladeModel, wake_sampler, shaft_speed_rps: float,
                            ship_speed_m_s: float, angles: int = 72, *,
                            conditions: ow.OpenWaterConditions | None = None,
                            mean_axial_speed_m_s=None, kutta: str = "linear",
                            friction: bool = True, kutta_tolerance: float = 1e-12,
                            kutta_max_iterations: int = 30,
                            dissipation: float = solver.KUTTA_DISSIPATION,
                            batch: int | None = 8, image: ImageOptions | None = None,
                            image_geometry=None, image_pairs=None,
                            lower_only: bool = False, compiled=None) -> QuasiSteadyRevolution:
    """One revolution at ``angles`` equal blade angles, quasi-steady (module docstring).

    ``wake_sampler(r_R, theta_rad) -> (vx, vt, vr)``: the effective wake / V_S in the wake-
    table convention (``functools.partial(diffprop.hull.wake_field.sample, field)``), called
    once with broadcast arrays of every panel and strip of every blade at every angle. Panels
    are sampled at r/R clipped to [r_hub/R, 1] (hub panels at the hub radius), so a field
    given on hub..tip covers them.
    ``conditions``: density, viscosity, friction line (``shaft_speed_rps`` is replaced by the
    argument). ``mean_axial_speed_m_s``: V_A,mean for J (default: the sampler's volumetric
    mean of vx over hub..tip times V_S, :func:`volumetric_mean_axial`). ``kutta``: "linear"
    (Morino, one linear solve for all angles), "pressure" or "pressure-te" (``solver.solve_flow``'s
    forms on every blade: Newton on the Z MC jumps of each angle, ``kutta_tolerance``,
    ``kutta_max_iterations``, ``dissipation``; ``batch`` angles at a time, ``jax.lax.map``);
    ``result.kutta_converged`` per angle is the flag.
    Traceable in the sampler's leaves, the speeds and the model (the all-blade solve is
    differentiated implicitly).

    ``image``: :class:`ImageOptions` for the free-surface image (``diffprop.bem.image``,
    its eq. 2: per angle GMRES preconditioned by the circulant solve, differentiated
    implicitly), every output as without it; None or kind "none": the image-free
    revolution, bit for bit. Linear Kutta only (the pressure Kutta raises). The image
    blocks use the blade-relabelling symmetry (``image`` eq. 3): with ``angles`` a multiple
    of Z each angle costs 1/Z of its dense image blocks. ``result.kutta_converged`` is then
    the GMRES flag (residual <= 10 tolerance, ``result.image_solve_residual``).
    ``image_geometry``: ``image.image_geometry(abm)`` if built; ``image_pairs``:
    ``image.key_row_pairs`` for these angles (needed when ``shaft_depth_m`` is traced).
    ``lower_only``: return the lowered program (``.compile()`` it and pass it as
    ``compiled``: benchmarks time compilation and the run apart).
    """
    if kutta not in solver.KUTTA_CONDITIONS:
        raise ValueError(f"kutta must be one of {solver.KUTTA_CONDITIONS}, got {kutta!r}")
    if image is not None and image.kind not in ("negative", "rigid", "none"):
        raise ValueError(f"image kind = {image.kind!r}; allowed: negative, rigid, none")
    if image is not None and image.kind != "none" and kutta != "linear":
        raise ValueError(f"kutta = {kutta!r} with the free-surface image: only the linear "
                         f"(Morino) Kutta is implemented with the image; allowed: linear")
    if int(angles) < 2:
        raise ValueError(f"angles = {angles} blade angles per revolution; allowed: >= 2")
    model = abm.model
    prop = model.propeller
    conditions = conditions or ow.OpenWaterConditions()
    conditions = dataclasses.replace(conditions, shaft_speed_rps=shaft_speed_rps)
    rotation, z = model.mesh.rotation, prop.blades
    radius = prop.radius_m
    theta0 = blade_angles(int(angles), rotation)

    cen = model.panels.centroids
    # the field is given on the disc hub..tip: hub panels (nose, caps, sector) are sampled at
    # the hub radius, and blade centroids a rounding error outside the tip at the tip
    r_panel = jnp.sqrt(cen[:, 1] ** 2 + cen[:, 2] ** 2) / radius
    r_panel = jnp.clip(r_panel, prop.hub_radius_ratio, 1.0)
    th_panel = wake_angles(jnp.arctan2(cen[:, 2], cen[:, 1]), theta0, z)   # (A, Z, N)
    v_panels = jnp.stack(wake_sampler(jnp.broadcast_to(r_panel, th_panel.shape), th_panel))
    th_strip = wake_angles(abm.strip_theta_rad, theta0, z)                  # (A, Z, MC)
    v_strips = jnp.stack(wake_sampler(
        jnp.broadcast_to(model.strips.radius_m / radius, th_strip.shape), th_strip)[:2])
    if mean_axial_speed_m_s is None:
        mean_axial_speed_m_s = ship_speed_m_s * volumetric_mean_axial(
            wake_sampler, prop.hub_radius_ratio)
    j = mean_axial_speed_m_s / (shaft_speed_rps * prop.diameter_m)
    image_inputs = None
    if image is not None and image.kind != "none":
        image_inputs = _image_inputs(abm, image, theta0, image_geometry, image_pairs)
    args = (abm, v_panels, v_strips, theta0, th_strip, j, jnp.asarray(ship_speed_m_s, float),
            conditions, image_inputs)
    static = dict(friction=bool(friction), kutta=kutta, tolerance=float(kutta_tolerance),
                  max_iterations=int(kutta_max_iterations), dissipation=float(dissipation),
                  batch=None if batch is None else int(batch))
    if lower_only:
        return _revolution_core_jit.lower(*args, **static)
    if compiled is not None:
        return compiled(*args)
    return _revolution_core_jit(*args, **static)


def _image_inputs(abm: AllBladeModel, image: ImageOptions, theta0, geometry, pairs):
    """The concrete parts of the image (geometry, orbits, near-pair lists; outside jit)."""
    from diffprop.bem import image as image_mod

    radius = float(abm.model.propeller.radius_m)
    depth = image.shaft_depth_m
    if pairs is None:
        try:
            depth_value = float(depth)
        except jax.errors.ConcretizationTypeError as err:
            raise ValueError("a traced image shaft_depth_m needs image_pairs "
                             "(image.key_row_pairs at a concrete depth)") from err
        if not depth_value > radius:
            raise ValueError(f"image shaft_depth_m = {depth_value:g} m: the shaft must be "
                             f"deeper than the propeller radius; allowed: > {radius:g}")
    geom = image_mod.image_geometry(abm) if geometry is None else geometry
    orbits = image_mod.relabelling(np.asarray(theta0), abm.body.blades)
    if pairs is None:
        pairs = image_mod.key_row_pairs(geom, depth_value, orbits.bases)
    return _ImageInputs(geom, pairs, jnp.asarray(depth, float), _Hashable(orbits),
                        image_mod.image_sign(image.kind), float(image.tolerance),
                        int(image.max_iterations))


def uniform_sampler(axial_ratio: float):
    """A uniform wake vx = ``axial_ratio``, vt = vr = 0 (tests, checks)."""
    def sample(r_R, theta):
        shape = jnp.broadcast_shapes(jnp.shape(r_R), jnp.shape(theta))
        return (jnp.full(shape, axial_ratio, float), jnp.zeros(shape), jnp.zeros(shape))
    return sample


def harmonic_sampler(mean_ratio: float, amplitude: float, order: int, phase_rad: float = 0.0):
    """A radially uniform wake vx = mean (1 + amplitude cos(order theta - phase)), vt = vr = 0
    (volumetric mean ``mean_ratio`` for order >= 1)."""
    def sample(r_R, theta):
        shape = jnp.broadcast_shapes(jnp.shape(r_R), jnp.shape(theta))
        vx = mean_ratio * (1.0 + amplitude * jnp.cos(order * theta - phase_rad))
        return (jnp.broadcast_to(vx, shape), jnp.zeros(shape), jnp.zeros(shape))
    return sample


def frozen_wake_nodes(model: ow.OpenWaterModel, advance_ratio: float, conditions=None,
                      settings=None):
    """The wake sheet of the key-blade open-water solve at J (``openwater.solve_point``;
    aligned by default), and that point: the frozen sheet of an all-blade analysis when no
    mean-wake solve (``diffprop.bem.behind``) is at hand."""
    point = ow.solve_point(model, advance_ratio, conditions, settings)
    return point.wake_nodes, point


def blade_forces_per_angle(model, conditions, panels, velocity, pressure, dynamic_pressure,
                           advance_ratio, shaft_speed_rps, density, rotation, friction):
    """Each blade's forces at each angle (``forces.propeller_forces`` with ``blades=1``), from
    its panel velocities and pressures (A Z, N, ...) and its strips' local dynamic pressure
    q = 0.5 rho V_R^2 (A, Z, MC): the strip friction 0.5 rho V_R^2 C_D/2 along the local flow
    with the case's friction model (line, chord, blade roughness, section drag) as in
    ``openwater.point_forces``, the Reynolds number V_R c / nu (nu from ``reynolds_07R`` at the
    mean advance ratio where given)."""
    prop = model.propeller
    n, rho, d = shaft_speed_rps, density, prop.diameter_m
    r_s, chord = model.strips.radius_m, model.strips.chord_m
    mc = r_s.shape[0]
    nc2 = model.mesh.blade_nodes.shape[0] - 1
    n_blade, n_total = nc2 * mc, panels.areas.shape[0]
    rows = velocity.shape[0]
    mask = (jnp.arange(n_total) < n_blade).astype(float)
    if friction:
        vr_strip = jnp.sqrt(2.0 * dynamic_pressure / rho).reshape(rows, mc)
        if conditions.reynolds_07R is None:
            nu = conditions.kinematic_viscosity
        else:   # as open water: nu from Re(0.7R) at the mean advance ratio
            r07 = 0.7 * prop.radius_m
            va_mean = advance_ratio * n * d
            vr07 = jnp.sqrt(va_mean**2 + (2.0 * jnp.pi * n * r07) ** 2)
            nu = vr07 * jnp.interp(r07, r_s, chord) / conditions.reynolds_07R
        cf_k = section_friction(vr_strip * chord / nu, model.strips.thickness_ratio,
                                conditions.friction_line, chord_m=chord,
                                roughness_m=prop.blade_roughness_m,
                                section_drag=conditions.section_drag)
        pad = jnp.zeros((rows, n_total - n_blade))
        cf_panel = jnp.concatenate([jnp.tile(cf_k, (1, nc2)), pad], axis=1)
        vr_panel = jnp.concatenate([jnp.tile(vr_strip, (1, nc2)), pad], axis=1)
        tau = friction_traction(velocity, rho, cf_panel, vr_panel)
    else:
        tau = jnp.zeros_like(velocity)

    def one_blade(p_blade, traction):
        return propeller_forces(panels, p_blade, traction, blade_mask=mask, rotation=rotation,
                                blades=1, density=rho, shaft_speed_rps=n, diameter_m=d,
                                advance_ratio=advance_ratio)

    return jax.vmap(one_blade)(pressure, tau)
