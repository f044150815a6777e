"""Free-surface image (issue 28 item 4; paper eq. 2, ERRATA 14).

The free surface is the plane ``x . e_up = h`` (h = shaft depth, ``[conditions.NAME]
shaft_depth_m``) above the shaft axis. With the image point q' = M q of q, M the reflection
about that plane, the Green's function is

    G(p, q) = 1 / |p - q| + eps / |p - q'|,                                          (1)

    eps = +1  "rigid":    d phi / d n = 0 on the plane (paper eq. 2; the zero-Froude limit)
    eps = -1  "negative": phi = 0 on the plane (the high-Froude limit; ERRATA 14, the default)
    eps =  0  "none".

Why these are the two limits: the linearised free-surface condition is
g d phi / dz + d^2 phi / dt^2 = 0; for a propeller turning at n, d^2 / dt^2 ~ (2 pi n)^2 and
n^2 D / g = 1.4-2.3 here, so the second term dominates and phi -> 0 (Young & Kinnas 2003); at
zero Froude number the first term alone gives the rigid wall.

Image signs (the derivation behind :func:`image_corners` and :func:`image_influence`). Green's
identity with G of (1) has no free-surface integral: on the plane G and phi vanish (eps = -1)
or dG/dn and d phi / dn vanish (eps = +1). The body terms of ``solver`` (eq. 5) become

    S_ij -> S_ij + eps int_Sj 1 / |x_i - M q| dS       = S_ij + eps S(x_i, M P_j),
    D_ij -> D_ij + eps int_Sj n_q . grad_q (1 / |x_i - M q|) dS.

Since grad_q f(M q) = M grad f (M q) (M is symmetric and orthogonal), the second integrand is
(M n_q) . (x_i - q') / |x_i - q'|^3: the doublet kernel of the mirrored panel with the
MIRRORED normal M n. Mirroring the corners keeps the area but reverses the orientation:
((M c2 - M c0) x (M c3 - M c1)) = det(M) M ((c2 - c0) x (c3 - c1)) = -M n for corners taken in
the same order, so the image panel takes its corners in reversed order (c3, c2, c1, c0), whose
normal is +M n. So: the image of a source panel is a source of strength eps sigma; the image of
a doublet of strength mu with normal n is a doublet eps mu with the mirrored normal; rigid:
same strengths, negative: opposite. The wake sheet (normal toward the back side, strength
Delta phi) is mirrored the same way. The image terms carry no free term (the image lies
outside the fluid) and the Gauss row sum of the real body is unchanged; the rows of the image
doublet matrix of a closed body sum to 0 (a closed surface subtends 0 at an exterior point).
Checked exactly (tests/test_image.py): on plane points the kernels of (1) give phi = 0
(negative) and d phi / dn = 0 (rigid) to rounding, for sources and doublets; the added mass of
a sphere moving parallel to the plane follows the two-sphere reflection series
(:func:`sphere_added_mass_ratio`); the mean thrust change decays like h^-3.

Frame (docs/architecture.md, docs/wake.md): x downstream, theta from +y toward +z. At blade
angle theta_0 of blade 0 (wake-table convention, theta_w = 0 at 12 o'clock, a blade-fixed point
at frame angle theta_f sits at theta_w = theta_0 - theta_f; ``all_blades`` module docstring),
12 o'clock is the frame direction theta_f = theta_0, so in the blade-fixed frame
e_up = (0, cos theta_0, sin theta_0): the surface turns with the blade angle.

All-blade system with the image (``all_blades`` eq. 1, Morino Kutta Delta phi = K phi):

    (A_circ - W_circ K - D'(theta_0) - W'(theta_0) K) phi = -(S_circ + S'(theta_0)) sigma  (2)

with D', S' (Z N x Z N) and W' (Z N x Z MC) the eps-signed image influences of every blade's
panels and wake strips at every blade's collocation points (:func:`image_blocks`). The image
is never near the body under the ventilation guard ((h - R) / D >= 0.25: the nearest image is
0.5 D away, many panel diameters), so its coefficients use the far form; :func:`far_only`
proves it from the distances to the plane and :func:`image_near_pairs` builds exact near-pair
lists where it does not hold. (2) is solved per blade angle by GMRES (Saad & Schultz 1986,
``jax.scipy.sparse.linalg.gmres``) preconditioned by the image-free circulant solve
(``all_blades.solve_circulant``), differentiated implicitly (``jax.lax.custom_linear_solve``,
the transposed solve by GMRES with the transposed circulant solve). Linear (Morino) Kutta only.
Cost: the dense per-angle blocks dominate. The blade-relabelling symmetry (eq. 3, below: the
image at theta_0 + 2 pi / Z is the image at theta_0 with the blades relabelled) builds only
the key blade's rows, 1/Z of them, when the angle count is a multiple of Z; that path is
``all_blades.quasi_steady_revolution(image=ImageOptions(...))`` (:func:`relabelled_solve`),
with every output of the image-free revolution (-Cp_min, q_local, ...).
:func:`image_revolution` keeps the dense per-angle blocks (the reference the relabelled
path is tested against). Timings: ``benchmarks/behind_image.py`` (docs/performance.md).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from diffprop._pytree import pytree_dataclass, static_field
from diffprop.bem import all_blades as ab
from diffprop.bem import influence, solver
from diffprop.bem import openwater as ow
from diffprop.bem.kinematics import blade_rotations

#: the ``[conditions.NAME] image`` choices and their eps of module eq. (1)
IMAGE_SIGNS = {"negative": -1.0, "rigid": 1.0, "none": 0.0}


def image_sign(image: str) -> float:
    """eps of module eq. (1): -1 "negative" (phi = 0), +1 "rigid" (d phi / dn = 0), 0 "none"."""
    if image not in IMAGE_SIGNS:
        raise ValueError(f"image = {image!r}; allowed: {', '.join(IMAGE_SIGNS)}")
    return IMAGE_SIGNS[image]


def up_direction(blade_angle):
    """e_up (..., 3) in the blade-fixed frame at blade angle theta_0 (module docstring)."""
    t = jnp.asarray(blade_angle, float)
    return jnp.stack([jnp.zeros_like(t), jnp.cos(t), jnp.sin(t)], -1)


def mirror_points(points, up, depth_m):
    """M x = x + 2 (h - x . e_up) e_up: the reflection about the plane x . e_up = h."""
    dist = depth_m - jnp.sum(points * up, axis=-1, keepdims=True)
    return points + 2.0 * dist * up


def image_corners(corners, up, depth_m):
    """Image panels (..., 4, 3): corners mirrored and taken in reversed order, so that the
    image normal is the mirrored normal M n (module docstring)."""
    return mirror_points(corners, up, depth_m)[..., ::-1, :]


def empty_pairs(n_fields: int, n_panels: int, length: int = 256) -> influence.NearPairs:
    """A pair list with no valid pair: the far form everywhere."""
    z = jnp.zeros(length, jnp.int32)
    return influence.NearPairs(z, z, jnp.zeros(length), n_fields=int(n_fields),
                               n_panels=int(n_panels))


def image_influence(points, corners, up, depth_m, sign, *, near=None):
    """(eps S(x_i, M P_j), eps D(x_i, M P_j)) (M, N) for panels ``corners`` (..., N, 4, 3)
    (leading group axes summed, as ``influence.influence_matrices``) at ``points`` (M, 3);
    ``near``: pairs of the image panels (default: far form everywhere)."""
    img = image_corners(corners, up, depth_m)
    if near is None:
        near = empty_pairs(points.shape[0], int(np.prod(corners.shape[:-2])))
    s, d = influence.influence_matrices(points, img, near=near)
    return sign * s, sign * d


def image_doublet(points, corners, up, depth_m, sign, *, near=None):
    """eps D(x_i, M P_j) only (the wake strips); see :func:`image_influence`."""
    img = image_corners(corners, up, depth_m)
    if near is None:
        near = empty_pairs(points.shape[0], int(np.prod(corners.shape[:-2])))
    return sign * influence.doublet_matrix(points, img, near=near)


# ----------------------------------------------------------------------------------------
# Closed-form checks (tests, docs)
# ----------------------------------------------------------------------------------------
def sphere_added_mass_ratio(radius_over_depth, sign):
    """Added mass of a sphere (radius a, centre at depth h below the plane) moving parallel to
    the plane, over the free sphere's (2/3) pi rho a^3:

        m / m_0 = 1 + eps (3/16) (a/h)^3 + (3/256) (a/h)^6 + O((a/h)^8).

    The leading term is Milne-Thomson's (Theoretical Hydrodynamics, images of a sphere in a
    wall); the series here is the two-sphere method of reflections (Lamb, Hydrodynamics,
    art. 98, for spheres moving across their line of centres): the image sphere at distance
    2h moves with eps U (the parallel component of a reflected dipole is kept; eps = -1
    reverses it). Its dipole induces at the
    sphere a broadside stream -eps kappa U_e, kappa = a^3 / (2 (2h)^3) = (a/h)^3 / 16, so the
    sphere's own dipole is that of a velocity U_e = U / (1 - eps kappa), its surface potential
    -U_e a cos(theta) (1/2 + eps kappa), and m / m_0 = (1 + 2 eps kappa) / (1 - eps kappa) =
    1 + 3 eps kappa + 3 kappa^2 + ...; the non-uniform parts of the image field excite
    multipoles orthogonal to cos(theta) and enter at O((a/h)^8). Rigid wall: +3/16; phi = 0:
    -3/16."""
    k = np.asarray(radius_over_depth, float) ** 3 / 16.0
    return (1.0 + 2.0 * sign * k) / (1.0 - sign * k)


# ----------------------------------------------------------------------------------------
# All blades: image blocks at one blade angle
# ----------------------------------------------------------------------------------------
@pytree_dataclass
class ImageGeometry:
    """The all-blade geometry the image acts on (blade-fixed frame of blade 0).

    points        (Z N, 3) collocation points of every blade b (key centroids rotated by
                  2 pi b / Z; row b N + i)
    body_corners  (Z N, 4, 3) every blade's panels (column c N + j)
    wake_corners  (NW, Z MC, 4, 3) every blade's wake panels, summed over NW (column c MC + l)
    """

    points: jnp.ndarray
    body_corners: jnp.ndarray
    wake_corners: jnp.ndarray
    blades: int = static_field(default=1)


def image_geometry(abm: ab.AllBladeModel) -> ImageGeometry:
    panels, body = abm.model.panels, abm.body
    z = body.blades
    rot = blade_rotations(z)
    points = jnp.einsum("kab,nb->kna", rot, panels.centroids).reshape(-1, 3)
    corners = solver._copies(panels.corners, z).reshape(-1, 4, 3)
    return ImageGeometry(points, corners, ab._wake_copies_corners(body), z)


@pytree_dataclass
class ImagePairs:
    """Near pairs of the image panels for each blade angle (stacked, equal length), or
    empty lists (far form everywhere) when :func:`far_only` holds."""

    body: influence.NearPairs
    wake: influence.NearPairs


def far_only(geom: ImageGeometry, depth_m: float) -> bool:
    """True when no image panel comes within ``FAR_FACTOR (1 + margin)`` diameters d_j of a
    collocation point at ANY blade angle (concrete). The mirror keeps the axial coordinate and
    puts M c_j above the plane while x_i is below it, so
    |x_i - M c_j|^2 >= (x_i - c_j)_x^2 + (2 h - r_i - r_j)^2 (r: distance from the shaft
    axis, c_j the area centroid); every blade has the key blade's (x, r) values, so the key
    blade's points and panels decide it."""
    key = geom.points.shape[0] // geom.blades
    pts = np.asarray(geom.points[:key])
    x_p, r_p = pts[:, 0], np.hypot(pts[:, 1], pts[:, 2])
    band = influence.FAR_FACTOR * (1.0 + influence.NEAR_LIST_MARGIN)
    wake = np.asarray(geom.wake_corners)
    mc = wake.shape[1] // geom.blades
    for corners in (np.asarray(geom.body_corners[:key]), wake[:, :mc].reshape(-1, 4, 3)):
        g = influence.panel_geometry(jnp.asarray(corners))
        c, diam = np.asarray(g.area_centroid), np.asarray(g.diameter)
        r_c = np.hypot(c[:, 1], c[:, 2])
        gap = np.maximum(2.0 * depth_m - r_p[:, None] - r_c[None], 0.0)
        dist2 = (x_p[:, None] - c[None, :, 0]) ** 2 + gap ** 2
        if not np.all(dist2 > (band * diam[None]) ** 2):
            return False
    return True


def image_near_pairs(geom: ImageGeometry, depth_m: float, blade_angles,
                     lengths: tuple[int, int] | None = None) -> ImagePairs:
    """Per-angle near-pair lists of the image panels (concrete, outside jit), stacked along
    a leading angle axis with a common padded length; empty lists when :func:`far_only`.
    ``lengths``: pad the (body, wake) lists to at least these lengths (one compiled program
    for several depths; :func:`pair_lengths`)."""
    angles = np.atleast_1d(np.asarray(blade_angles, float))
    a = angles.shape[0]
    n_pts = geom.points.shape[0]
    n_body = geom.body_corners.shape[0]
    n_wake = int(np.prod(geom.wake_corners.shape[:-2]))
    min_body, min_wake = (256, 256) if lengths is None else lengths
    if far_only(geom, depth_m):
        stack = lambda p: jax.tree.map(lambda x: jnp.broadcast_to(x, (a,) + x.shape), p)
        return ImagePairs(stack(empty_pairs(n_pts, n_body, max(256, min_body))),
                          stack(empty_pairs(n_pts, n_wake, max(256, min_wake))))
    lists = {"body": [], "wake": []}
    for t in angles:
        up = up_direction(t)
        lists["body"].append(influence.find_near_pairs(
            geom.points, image_corners(geom.body_corners, up, depth_m)))
        lists["wake"].append(influence.find_near_pairs(
            geom.points, image_corners(geom.wake_corners, up, depth_m)))

    def stacked(ls, minimum):
        length = max([minimum] + [p.valid.shape[0] for p in ls])
        ls = [solver._stable(influence.pad_to_length(p, length)) for p in ls]
        return jax.tree.map(lambda *x: jnp.stack(x), *ls)

    return ImagePairs(stacked(lists["body"], min_body), stacked(lists["wake"], min_wake))


def pair_lengths(*pairs: ImagePairs) -> tuple[int, int]:
    """The common (body, wake) list lengths of several :class:`ImagePairs`."""
    return (max(p.body.valid.shape[-1] for p in pairs),
            max(p.wake.valid.shape[-1] for p in pairs))


@pytree_dataclass
class ImageBlocks:
    """eps-signed image influences at one blade angle (module eq. 2), rows b N + i."""

    dipole: jnp.ndarray     # D' (Z N, Z N)
    source: jnp.ndarray     # S' (Z N, Z N)
    wake: jnp.ndarray       # W' (Z N, Z MC)


def image_blocks(geom: ImageGeometry, blade_angle, depth_m, sign, pairs=None) -> ImageBlocks:
    """D', S', W' of module eq. (2) at one blade angle (traceable; ``pairs``: one angle's
    :class:`ImagePairs` entries, default far form)."""
    up = up_direction(blade_angle)
    s, d = image_influence(geom.points, geom.body_corners, up, depth_m, sign,
                           near=None if pairs is None else pairs.body)
    w = image_doublet(geom.points, geom.wake_corners, up, depth_m, sign,
                      near=None if pairs is None else pairs.wake)
    return ImageBlocks(d, s, w)


# ----------------------------------------------------------------------------------------
# Solves
# ----------------------------------------------------------------------------------------
def kutta_matrix(system: ab.CirculantSystem, n: int):
    """K (Z MC, Z N): Delta phi^(b) = phi^(b)_back - phi^(b)_face, blade-major."""
    z, face, back = system.blades, np.asarray(system.face), np.asarray(system.back)
    mc = face.size
    k = np.zeros((z, mc, z, n))
    for b in range(z):
        k[b, np.arange(mc), b, back] = 1.0
        k[b, np.arange(mc), b, face] = -1.0
    return jnp.asarray(k.reshape(z * mc, z * n))


def circulant_dense(blocks):
    """The full (Z P, Z Q) matrix of per-copy blocks (Z, P, Q): entry (b, c) = C_(c - b)."""
    z = blocks.shape[0]
    idx = (np.arange(z)[None, :] - np.arange(z)[:, None]) % z        # [b, c] -> c - b
    full = blocks[idx]                                                 # (Z, Z, P, Q)
    return jnp.swapaxes(full, 1, 2).reshape(z * blocks.shape[1], z * blocks.shape[2])


def dense_operator(system: ab.CirculantSystem, img: ImageBlocks | None = None):
    """The matrix of module eq. (2) (Z N x Z N; small meshes: tests and references)."""
    blocks = system.blocks
    n = blocks.dipole.shape[1]
    k = kutta_matrix(system, n)
    op = circulant_dense(blocks.dipole) - circulant_dense(blocks.wake) @ k
    if img is not None:
        op = op - img.dipole - img.wake @ k
    return op


def image_matvec(system: ab.CirculantSystem, img: ImageBlocks, phi):
    """Module eq. (2)'s operator on phi (Z, N)."""
    z, n = phi.shape
    body = (ab.circulant_apply(system.blocks.dipole, phi)
            - ab.circulant_apply(system.blocks.wake, ab._kutta_select(phi, system.face,
                                                                        system.back)))
    jump = ab._kutta_select(phi, system.face, system.back).reshape(-1)
    corr = img.dipole @ phi.reshape(-1) + img.wake @ jump
    return body - corr.reshape(z, n)


def _gmres(matvec, b, precondition, tolerance, restart, max_iterations):
    x, _ = jax.scipy.sparse.linalg.gmres(
        matvec, b, x0=precondition(b), M=precondition, tol=tolerance, atol=0.0,
        restart=restart, maxiter=max_iterations, solve_method="batched")
    return x


def solve_with_image(system: ab.CirculantSystem, img: ImageBlocks, body_rhs, *,
                     tolerance: float = 1e-11, restart: int = 20, max_iterations: int = 5):
    """phi (Z, N) of module eq. (2) for one blade angle, r (Z, N); returns (phi, jump
    (Z, MC), relative residual |L phi - r| / |r|). GMRES preconditioned by the circulant
    solve; differentiated implicitly (custom_linear_solve: tangents and cotangents are one
    more preconditioned GMRES each, the transposed one with the transposed circulant
    solve). The caller checks the residual (flag)."""
    face, back = system.face, system.back
    zeros = lambda x: jnp.zeros((x.shape[0], len(face)) + x.shape[2:], x.dtype)
    matvec = lambda phi: image_matvec(system, img, phi)

    def solve(mv, b):
        return _gmres(mv, b, lambda v: ab.solve_circulant(system, v)[0],
                      tolerance, restart, max_iterations)

    def transpose_solve(vm, b):
        return _gmres(vm, b, lambda v: ab.solve_circulant_transpose(system, v, zeros(v))[0],
                      tolerance, restart, max_iterations)

    phi = jax.lax.custom_linear_solve(matvec, body_rhs, solve, transpose_solve)
    res = matvec(phi) - body_rhs
    rel = jnp.sqrt(jnp.sum(res**2)) / jnp.maximum(jnp.sqrt(jnp.sum(body_rhs**2)), 1e-300)
    return phi, ab._kutta_select(phi, face, back), jax.lax.stop_gradient(rel)


# ----------------------------------------------------------------------------------------
# One revolution, quasi-steady, with the image
# ----------------------------------------------------------------------------------------
@pytree_dataclass
class ImageRevolution:
    """A quasi-steady revolution with the free-surface image (``label`` "quasi-steady"):
    KT = T / (rho n^2 D^4), KQ = Q / (rho n^2 D^5) per blade angle (A) and blade (Z), blades'
    pressure + friction as open water (``all_blades.QuasiSteadyRevolution``)."""

    blade_angle_rad: jnp.ndarray         # (A,) theta_0 of blade 0 (wake-table convention)
    advance_ratio: jnp.ndarray
    thrust_coefficient: jnp.ndarray      # (A, Z)
    torque_coefficient: jnp.ndarray      # (A, Z)
    total_thrust_coefficient: jnp.ndarray    # (A,)
    total_torque_coefficient: jnp.ndarray    # (A,)
    mean_thrust_coefficient: jnp.ndarray
    mean_torque_coefficient: jnp.ndarray
    efficiency: jnp.ndarray              # J KT_mean / (2 pi KQ_mean)
    wake_jump: jnp.ndarray               # (A, Z, MC)
    solve_residual: jnp.ndarray          # (A,) relative residual of module eq. (2)
    converged: jnp.ndarray               # (A,) bool: residual <= 10 tolerance
    depth_m: jnp.ndarray
    image: str = static_field(default="negative")
    label: str = static_field(default=ab.QUASI_STEADY)


def _image_revolution_core(abm, geom, pairs, v_panels, v_strips, blade_angle, advance_ratio,
                           ship_speed_m_s, depth_m, conditions, *, sign, friction, tolerance,
                           max_iterations):
    model, body, system = abm.model, abm.body, abm.system
    prop, panels = model.propeller, model.panels
    rotation, z = model.mesh.rotation, prop.blades
    n, rho = conditions.shaft_speed_rps, conditions.density_kg_m3
    inflow = ab.frame_inflow(panels.centroids, *v_panels, ship_speed_m_s, n, rotation)
    sigma = -jnp.sum(inflow * panels.normals, axis=-1)                     # (A, Z, N)
    rhs0 = jnp.moveaxis(-ab.circulant_apply(system.blocks.source, jnp.moveaxis(sigma, 0, -1)),
                        -1, 0)                                             # (A, Z, N)

    def one_angle(args):
        theta, rhs_a, sigma_a, pairs_a = args
        img = image_blocks(geom, theta, depth_m, sign, pairs_a)
        rhs_a = rhs_a - (img.source @ sigma_a.reshape(-1)).reshape(rhs_a.shape)
        return solve_with_image(system, img, rhs_a, tolerance=tolerance,
                                max_iterations=max_iterations)

    phi, jump, rel = jax.lax.map(one_angle, (blade_angle, rhs0, sigma, pairs))
    a_count = phi.shape[0]
    flat = lambda x: x.reshape((a_count * z,) + x.shape[2:])
    vel, p = jax.vmap(lambda f, v: solver._surface_flow(body, panels, f, v, rho))(
        flat(phi), flat(inflow))

    r_s = model.strips.radius_m
    vx_s, vt_s = ab.section_inflow(r_s, v_strips[0], v_strips[1], ship_speed_m_s, n, rotation)
    q_local = 0.5 * rho * (vx_s**2 + vt_s**2)
    forces = ab.blade_forces_per_angle(model, conditions, panels, vel, p, q_local,
                                       advance_ratio, n, rho, rotation, friction)
    kt = forces.thrust_coefficient.reshape(a_count, z)
    kq = forces.torque_coefficient.reshape(a_count, z)
    kt_m, kq_m = jnp.mean(kt.sum(1)), jnp.mean(kq.sum(1))
    return kt, kq, kt_m, kq_m, jump, rel


_image_revolution_jit = jax.jit(_image_revolution_core, static_argnames=(
    "sign", "friction", "tolerance", "max_iterations"))


def _sample(abm, wake_sampler, theta0):
    model = abm.model
    prop = model.propeller
    z, radius = prop.blades, prop.radius_m
    cen = model.panels.centroids
    r_panel = jnp.clip(jnp.sqrt(cen[:, 1] ** 2 + cen[:, 2] ** 2) / radius,
                       prop.hub_radius_ratio, 1.0)
    th_panel = ab.wake_angles(jnp.arctan2(cen[:, 2], cen[:, 1]), theta0, z)
    v_panels = jnp.stack(wake_sampler(jnp.broadcast_to(r_panel, th_panel.shape), th_panel))
    th_strip = ab.wake_angles(abm.strip_theta_rad, theta0, z)
    v_strips = jnp.stack(wake_sampler(
        jnp.broadcast_to(model.strips.radius_m / radius, th_strip.shape), th_strip)[:2])
    return v_panels, v_strips


def image_revolution(abm: ab.AllBladeModel, wake_sampler, shaft_speed_rps: float,
                     ship_speed_m_s: float, angles: int = 72, *, depth_m: float,
                     image: str = "negative", conditions: ow.OpenWaterConditions | None = None,
                     mean_axial_speed_m_s=None, friction: bool = True,
                     tolerance: float = 1e-11, max_iterations: int = 5,
                     geometry: ImageGeometry | None = None,
                     pairs: ImagePairs | None = None, compiled=None,
                     lower_only: bool = False) -> ImageRevolution:
    """One quasi-steady revolution with the free-surface image at shaft depth ``depth_m``
    (module eq. 2; linear (Morino) Kutta; inflow as ``all_blades.quasi_steady_revolution``,
    whose ``image = "none"`` result this reproduces). ``image``: "negative" (default),
    "rigid", "none". ``geometry``, ``pairs``: :func:`image_geometry`,
    :func:`image_near_pairs` if already built. ``result.converged`` per angle is the flag.
    ``lower_only``: return the lowered program instead (``.compile()`` it and pass it back as
    ``compiled``: benchmarks time compilation and the run apart).
    """
    sign = image_sign(image)
    model = abm.model
    prop = model.propeller
    radius = float(prop.radius_m)
    if not depth_m > radius:
        raise ValueError(f"depth_m = {depth_m:g} m: the shaft must be deeper than the "
                         f"propeller radius {radius:g} m (allowed: > {radius:g})")
    if int(angles) < 2:
        raise ValueError(f"angles = {angles} blade angles per revolution; allowed: >= 2")
    conditions = conditions or ow.OpenWaterConditions()
    conditions = dataclasses.replace(conditions, shaft_speed_rps=shaft_speed_rps)
    theta0 = ab.blade_angles(int(angles), model.mesh.rotation)
    geom = image_geometry(abm) if geometry is None else geometry
    if pairs is None:
        pairs = image_near_pairs(geom, float(depth_m), np.asarray(theta0))
    v_panels, v_strips = _sample(abm, wake_sampler, theta0)
    if mean_axial_speed_m_s is None:
        mean_axial_speed_m_s = ship_speed_m_s * ab.volumetric_mean_axial(
            wake_sampler, prop.hub_radius_ratio)
    j = mean_axial_speed_m_s / (shaft_speed_rps * prop.diameter_m)
    args = (abm, geom, pairs, v_panels, v_strips, theta0, j, jnp.asarray(ship_speed_m_s, float),
            jnp.asarray(depth_m, float), conditions)
    static = dict(sign=sign, friction=bool(friction), tolerance=float(tolerance),
                  max_iterations=int(max_iterations))
    if lower_only:
        return _image_revolution_jit.lower(*args, **static)
    run = _image_revolution_jit if compiled is None else (lambda *a, **_: compiled(*a))
    kt, kq, kt_m, kq_m, jump, rel = run(*args, **static)
    return ImageRevolution(
        blade_angle_rad=theta0, advance_ratio=j, thrust_coefficient=kt, torque_coefficient=kq,
        total_thrust_coefficient=kt.sum(1), total_torque_coefficient=kq.sum(1),
        mean_thrust_coefficient=kt_m, mean_torque_coefficient=kq_m,
        efficiency=j * kt_m / (2.0 * jnp.pi * kq_m), wake_jump=jump, solve_residual=rel,
        converged=rel <= 10.0 * tolerance, depth_m=jnp.asarray(depth_m, float), image=image)


# ----------------------------------------------------------------------------------------
# The blade-relabelling symmetry: image blocks from the key blade's rows
# ----------------------------------------------------------------------------------------
# Rotating the whole configuration (all blades, their wakes and the plane) by
# R_b = ``blade_rotations(Z)[b]`` (angle 2 pi b / Z from +y toward +z) changes no influence,
# and R_b e_up(t) = e_up(t + 2 pi b / Z). Blade b's points are R_b times the key points and
# copy c's panels R_c times the key panels, so the (b, c) block of D', S', W' at blade angle
# theta is the key blade's (row 0) block of copy c - b at theta - 2 pi b / Z:
#
#     X'(theta)[b, c] = K_X(theta - 2 pi b / Z)[c - b],   K_X(t) = X'(t)[0, :]     (3)
#
# (subscripts mod Z; tests/test_image_revolution.py checks (3) against image_blocks to
# 1e-10). When the blade angles of a revolution are invariant under the turn 2 pi / Z
# (angles a multiple of Z), every angle theta - 2 pi b / Z is itself an angle of the set, so
# the key rows of the A angles (N x Z N each: 1/Z of one angle's full blocks) give every
# angle's blocks: a Z-fold saving. The angles fall into A / Z orbits of Z angles under the
# turn; each orbit's Z key-row sets are built once and serve its Z angles. Other angle
# sets take the Z key-row sets at theta - 2 pi b / Z per angle (the full blocks' cost).
@pytree_dataclass
class KeyRowBlocks:
    """The key blade's rows of D', S', W' (module eq. 3) at Z base angles, and for one blade
    angle the base index of each row blade b (a permutation, traced).

    dipole  (Z, N, Z N)   K_D'(t_m), columns c' N + j for copy c' = c - b
    source  (Z, N, Z N)   K_S'(t_m)
    wake    (Z, N, Z MC)  K_W'(t_m)
    base    (Z,) int      blade b's rows come from base angle t_base[b]
    """

    dipole: jnp.ndarray
    source: jnp.ndarray
    wake: jnp.ndarray
    base: jnp.ndarray | None = None


@dataclasses.dataclass(frozen=True)
class Relabelling:
    """Orbits of the blade angles (concrete numpy; :func:`relabelling`).

    members  (C, G) int  angle indices of each orbit (G = Z when the set is invariant under
                         2 pi / Z, else G = 1)
    bases    (C, Z) float  the base angles t_m whose key rows the orbit needs
    base     (C, G, Z) int  for orbit member g and row blade b: the m with
                         t_m = theta_g - 2 pi b / Z (mod 2 pi)
    """

    members: np.ndarray
    bases: np.ndarray
    base: np.ndarray

    @property
    def symmetric(self) -> bool:
        return self.members.shape[1] > 1

    @property
    def order(self) -> np.ndarray:
        """For angle index k: its flat position in ``members.reshape(-1)``."""
        return np.argsort(self.members.reshape(-1))


def relabelling(blade_angle, blades: int, *, tol: float = 1e-9) -> Relabelling:
    """The orbits of module eq. (3) for the blade angles ``blade_angle`` (A,) (concrete)."""
    theta = np.mod(np.asarray(blade_angle, float), 2.0 * np.pi)
    a, z = theta.shape[0], int(blades)
    shift = 2.0 * np.pi * np.arange(z) / z
    target = np.mod(theta[:, None] - shift[None], 2.0 * np.pi)             # (A, Z)
    dist = np.abs(np.mod(target[:, :, None] - theta[None, None] + np.pi, 2.0 * np.pi) - np.pi)
    match = np.argmin(dist, axis=-1)                                       # (A, Z)
    if z > 1 and np.all(np.min(dist, axis=-1) < tol):
        seen, members = np.zeros(a, bool), []
        for k in range(a):
            if not seen[k]:
                orbit = match[k]               # k - 2 pi b / Z for b = 0..Z-1: k's orbit
                seen[orbit] = True
                members.append(orbit)
        members = np.array(members)                                        # (C, Z)
        pos = {int(k): (c, g) for c, row in enumerate(members) for g, k in enumerate(row)}
        base = np.array([[[pos[int(match[k, b])][1] for b in range(z)] for k in row]
                         for row in members])
        return Relabelling(members, theta[members], base)
    members = np.arange(a)[:, None]
    base = np.broadcast_to(np.arange(z), (a, 1, z)).copy()
    return Relabelling(members, target, base)


def key_row_pairs(geom: ImageGeometry, depth_m: float, bases,
                  lengths: tuple[int, int] | None = None) -> ImagePairs:
    """Near-pair lists of the key rows at the base angles ``bases`` (C, Z) (concrete),
    stacked (C, Z, ...), or empty lists when :func:`far_only` holds."""
    bases = np.asarray(bases, float)
    key = geom.points.shape[0] // geom.blades
    pts = geom.points[:key]
    n_body = geom.body_corners.shape[0]
    n_wake = int(np.prod(geom.wake_corners.shape[:-2]))
    min_body, min_wake = (256, 256) if lengths is None else lengths
    stack = lambda p: jax.tree.map(lambda x: jnp.broadcast_to(x, bases.shape + x.shape), p)
    if far_only(geom, depth_m):
        return ImagePairs(stack(empty_pairs(key, n_body, max(256, min_body))),
                          stack(empty_pairs(key, n_wake, max(256, min_wake))))
    body, wake = [], []
    for t in bases.reshape(-1):
        up = up_direction(t)
        body.append(influence.find_near_pairs(pts, image_corners(geom.body_corners, up,
                                                                 depth_m)))
        wake.append(influence.find_near_pairs(pts, image_corners(geom.wake_corners, up,
                                                                 depth_m)))

    def stacked(ls, minimum):
        length = max([minimum] + [p.valid.shape[0] for p in ls])
        ls = [solver._stable(influence.pad_to_length(p, length)) for p in ls]
        out = jax.tree.map(lambda *x: jnp.stack(x), *ls)
        return jax.tree.map(lambda x: x.reshape(bases.shape + x.shape[1:]), out)

    return ImagePairs(stacked(body, min_body), stacked(wake, min_wake))


def key_row_blocks(geom: ImageGeometry, base_angles, depth_m, sign, pairs=None):
    """K_D', K_S', K_W' (Z, N, ...) of module eq. (3) at the Z base angles (traceable;
    ``pairs``: one orbit's :func:`key_row_pairs` entries (Z, ...), default far form); one
    base angle at a time (``jax.lax.map``) to bound the memory."""
    key = geom.points.shape[0] // geom.blades
    pts = geom.points[:key]

    def one(args):
        t, p = args
        up = up_direction(t)
        s, d = image_influence(pts, geom.body_corners, up, depth_m, sign,
                               near=None if p is None else p.body)
        w = image_doublet(pts, geom.wake_corners, up, depth_m, sign,
                          near=None if p is None else p.wake)
        return d, s, w

    d, s, w = jax.lax.map(one, (jnp.asarray(base_angles), pairs))
    return KeyRowBlocks(d, s, w)


def relabelled_apply(blocks, base, x):
    """(X' x)^(b) = K_X(t_base[b]) x^((b + c') mod Z) summed over c' (module eq. 3), for key
    rows ``blocks`` (Z, N, Z Q), ``base`` (Z,) a permutation and x (Z, Q). Each base matrix is
    used by exactly one row blade, so the product costs one dense (Z N x Z Q) matvec."""
    z = x.shape[0]
    shifted = x[(jnp.arange(z)[:, None] + jnp.arange(z)[None]) % z]      # [b, c'] -> x[b+c']
    inverse = jnp.argsort(base)                                           # base m -> blade b
    y = jnp.einsum("mnq,mq->mn", blocks, shifted[inverse].reshape(z, -1))
    return y[base]


def relabelled_dense(rows: KeyRowBlocks) -> ImageBlocks:
    """The full D', S', W' (Z N x Z ...) from key rows with ``rows.base`` (tests, small
    meshes): block (b, c) = K(t_base[b])[c - b]."""
    z, n = rows.dipole.shape[:2]

    def full(k):
        q = k.shape[-1] // z
        kb = k[rows.base].reshape(z, n, z, q)                            # [b, n, c', q]
        idx = (np.arange(z)[None, :] - np.arange(z)[:, None]) % z        # [b, c] -> c - b
        blocks = kb[np.arange(z)[:, None], :, idx]                        # (Z, Z, N, Q)
        return jnp.swapaxes(blocks, 1, 2).reshape(z * n, z * q)

    return ImageBlocks(full(rows.dipole), full(rows.source), full(rows.wake))


def relabelled_matvec(system: ab.CirculantSystem, rows: KeyRowBlocks, phi):
    """Module eq. (2)'s operator on phi (Z, N) with the image from key rows (eq. 3)."""
    face, back = system.face, system.back
    jump = ab._kutta_select(phi, face, back)
    body = (ab.circulant_apply(system.blocks.dipole, phi)
            - ab.circulant_apply(system.blocks.wake, jump))
    return (body - relabelled_apply(rows.dipole, rows.base, phi)
            - relabelled_apply(rows.wake, rows.base, jump))


def _gmres_early_exit(matvec, b, precondition, tolerance, restart, max_iterations):
    """GMRES that stops inside a restart cycle once converged (``solve_method=
    "incremental"``): the "batched" form always runs all ``restart`` Arnoldi steps, i.e.
    ``restart`` products with the dense image rows, where this image converges in a few."""
    x, _ = jax.scipy.sparse.linalg.gmres(
        matvec, b, x0=precondition(b), M=precondition, tol=tolerance, atol=0.0,
        restart=restart, maxiter=max_iterations, solve_method="incremental")
    return x


def solve_with_key_rows(system: ab.CirculantSystem, rows: KeyRowBlocks, body_rhs, *,
                        tolerance: float = 1e-11, restart: int = 20,
                        max_iterations: int = 5):
    """:func:`solve_with_image` with the image of module eq. (3) (key rows, ``rows.base``
    set for this angle): (phi (Z, N), jump (Z, MC), relative residual). GMRES with the
    early exit (:func:`_gmres_early_exit`)."""
    face, back = system.face, system.back
    zeros = lambda x: jnp.zeros((x.shape[0], len(face)) + x.shape[2:], x.dtype)
    matvec = lambda phi: relabelled_matvec(system, rows, phi)

    def solve(mv, b):
        return _gmres_early_exit(mv, b, lambda v: ab.solve_circulant(system, v)[0],
                                 tolerance, restart, max_iterations)

    def transpose_solve(vm, b):
        return _gmres_early_exit(
            vm, b, lambda v: ab.solve_circulant_transpose(system, v, zeros(v))[0],
            tolerance, restart, max_iterations)

    phi = jax.lax.custom_linear_solve(matvec, body_rhs, solve, transpose_solve)
    res = matvec(phi) - body_rhs
    rel = jnp.sqrt(jnp.sum(res**2)) / jnp.maximum(jnp.sqrt(jnp.sum(body_rhs**2)), 1e-300)
    return phi, ab._kutta_select(phi, face, back), jax.lax.stop_gradient(rel)


def relabelled_solve(abm: ab.AllBladeModel, geom: ImageGeometry, orbits: Relabelling,
                     pairs: ImagePairs | None, sigma, rhs, depth_m, sign, *,
                     tolerance: float = 1e-11, max_iterations: int = 5):
    """phi (A, Z, N), jump (A, Z, MC), relative residual (A,) of module eq. (2) at every
    blade angle, sigma and the image-free rhs (A, Z, N) in angle order (traceable):
    ``jax.lax.map`` over the orbits, the key rows of each orbit's base angles built once
    (:func:`key_row_blocks`) and used by its members."""
    system = abm.system
    members = np.asarray(orbits.members)
    flat = members.reshape(-1)
    c, g = members.shape
    per_orbit = lambda x: x[flat].reshape((c, g) + x.shape[1:])

    def one_orbit(args):
        bases, base, sig, r, p = args
        rows = key_row_blocks(geom, bases, depth_m, sign, p)

        def one_angle(a):
            b_a, sig_a, r_a = a
            rows_a = dataclasses.replace(rows, base=b_a)
            r_a = r_a - relabelled_apply(rows.source, b_a, sig_a)
            return solve_with_key_rows(system, rows_a, r_a, tolerance=tolerance,
                                       max_iterations=max_iterations)

        return jax.lax.map(one_angle, (base, sig, r))

    phi, jump, rel = jax.lax.map(one_orbit, (
        jnp.asarray(orbits.bases), jnp.asarray(orbits.base, jnp.int32), per_orbit(sigma),
        per_orbit(rhs), pairs))
    order = orbits.order
    unflat = lambda x: x.reshape((c * g,) + x.shape[2:])[order]
    return unflat(phi), unflat(jump), unflat(rel)
