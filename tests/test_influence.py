"""Tests of the panel influence coefficients (diffprop.bem.influence).

Reference values: tensor Gauss-Legendre quadrature of the same flat projected panel
(diffprop.bem.influence_quadrature), closed forms (rectangle self term), and Gauss's theorem
on closed polyhedra.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import diffprop  # noqa: F401  (float64)
from diffprop.bem import influence as inf
from diffprop.bem.influence_quadrature import projected_corners, quadrature_influence

TWO_PI = 2 * np.pi
exact_jit = jax.jit(inf.source_doublet_exact)
far_jit = jax.jit(inf.source_doublet_far)

SHAPES = {
    "square": [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]],
    "sheared_aspect8": [[0, 0, 0], [1, 0, 0], [4, 0.3, 0], [3, 0.3, 0]],
    "trapezoid": [[0, 0, 0], [1, 0, 0], [0.7, 0.4, 0], [0.2, 0.4, 0]],
    "triangle_c2_eq_c3": [[0, 0, 0], [1, 0, 0], [0.3, 1, 0], [0.3, 1, 0]],
    "triangle_c0_eq_c1": [[0.2, 0.9, 0], [0.2, 0.9, 0], [0, 0, 0], [1, 0.1, 0]],
    "twisted": [[0, 0, 0], [1, 0, 0.1], [1, 1, 0], [0, 1, 0.1]],
}


def _rotated(c, seed):
    """Shape moved to a random orientation and position (tests frame independence)."""
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    return np.asarray(c, float) @ q.T + rng.normal(size=3)


def _geom(c):
    g = inf.panel_geometry(c)
    return (np.asarray(g.area_centroid), np.asarray(g.normal), float(g.diameter),
            float(g.area), np.asarray(g.axis_l), np.asarray(g.axis_m))


def _test_points(c, seed):
    """Points at 0.3 to 3 diameters: random, in the plane, on edge-line extensions, and
    beside corners (all >= 0.25 diameters from the panel, where 24x24x12^2 Gauss points
    are accurate to ~1e-13)."""
    rng = np.random.default_rng(seed)
    cen, n, dm, _, l, m = _geom(c)
    p, _ = projected_corners(c)
    pts = []
    for _ in range(12):  # random, rejected if too close to the panel
        x = cen + rng.normal(size=3) * dm
        if abs((x - cen) @ n) > 0.3 * dm or np.linalg.norm(x - cen) > 1.5 * dm:
            pts.append(x)
    for k in range(4):
        a, b = p[k], p[(k + 1) % 4]
        if np.linalg.norm(b - a) > 0:  # edge-line extension beyond b, in the plane
            pts.append(b + 0.4 * dm * (b - a) / np.linalg.norm(b - a))
        pts.append(a + 0.3 * dm * (a - cen) / np.linalg.norm(a - cen))  # beside a corner
        pts.append(a + 0.3 * dm * n)  # above a corner
    for ang in np.linspace(0, 2 * np.pi, 5)[:-1]:  # in the plane, outside
        pts.append(cen + 1.6 * dm * (np.cos(ang) * l + np.sin(ang) * m))
    return np.array(pts)


@pytest.mark.parametrize("name", list(SHAPES))
def test_exact_matches_quadrature(name):
    """Closed forms vs 12x12 cells x 12x12 Gauss points at >= 0.25 diameters: the quadrature
    converges to ~1e-13 there, so 1e-11 relative (to max |S|, max |D| over the points)
    tests the formulas, not the reference."""
    c = _rotated(SHAPES[name], 3)
    pts = _test_points(c, 4)
    qs, _ = quadrature_influence(pts, c, subdivisions=12, order=12)
    # the doublet is the solid angle of the TRUE contour: any surface through it, here the
    # bilinear one (identical to the projected panel when the corners are coplanar)
    _, qd = quadrature_influence(pts, c, subdivisions=12, order=12, surface="bilinear")
    es, ed = exact_jit(pts, c)
    assert np.max(np.abs(es - qs)) < 1e-11 * np.max(np.abs(qs))
    assert np.max(np.abs(ed - qd)) < 1e-11 * np.max(np.abs(qd))


def test_self_term_rectangle_closed_form():
    """Source at the centre of an a x b rectangle: 2 a asinh(b/a) + 2 b asinh(a/b)
    (direct integration); doublet principal value 0; exact to rounding."""
    a, b = 2.0, 0.5
    c = _rotated([[0, 0, 0], [a, 0, 0], [a, b, 0], [0, b, 0]], 5)
    cen = c.mean(axis=0)
    s, d = inf.source_doublet_exact(cen, c)
    assert abs(float(s) - (2 * a * np.arcsinh(b / a) + 2 * b * np.arcsinh(a / b))) < 1e-13
    assert abs(float(d)) < 1e-12


@pytest.mark.parametrize("name", list(SHAPES))
def test_limits_at_the_panel(name):
    """D jumps by +-2 pi from its value on the centroid (the principal value, 0 on a planar
    panel) to just above/below it, and is 0 in the plane outside a planar panel; S continuous
    across the panel (its z-derivative jumps by 4 pi, so at z = 1e-9 d the change is
    ~1e-8)."""
    c = _rotated(SHAPES[name], 6)
    cen, n, dm, _, l, _ = _geom(c)
    h = 1e-9 * dm
    s0, d0 = inf.source_doublet_exact(cen, c)
    sp, dp = inf.source_doublet_exact(cen + h * n, c)
    sm, dm_ = inf.source_doublet_exact(cen - h * n, c)
    planar = name != "twisted"
    if planar:      # 2 pi minus a sum of four atan2: rounding only
        assert abs(float(d0)) < 1e-12
    else:  # the fan of a twisted panel is a shallow cone at its apex: PV small, nonzero
        assert abs(float(d0)) < 0.2
    assert abs(float(dp) - float(d0) - TWO_PI) < 1e-6
    assert abs(float(dm_) - float(d0) + TWO_PI) < 1e-6
    assert abs(float(sp) - float(s0)) < 1e-7 * float(s0)
    assert abs(float(sm) - float(s0)) < 1e-7 * float(s0)
    _, d_out = inf.source_doublet_exact(cen + 2.0 * dm * l, c)
    if planar:
        assert abs(float(d_out)) < 1e-14   # rounding of the (zero) corner heights
    # the self source term equals the limit of quadrature-free formula from slightly off-plane
    # and is positive and finite
    assert np.isfinite(float(s0)) and float(s0) > 0


def test_far_point_source_limit():
    """S -> A/R and D -> A z / R^3 at R = 1e4 diameters (quadrupole terms ~1e-8 relative)."""
    c = _rotated(SHAPES["trapezoid"], 7)
    cen, n, dm, area, _, _ = _geom(c)
    x = cen + 1e4 * dm * (n + np.array([0.3, -0.2, 0.1])) / np.linalg.norm(
        n + np.array([0.3, -0.2, 0.1])
    )
    r = x - cen
    R = np.linalg.norm(r)
    for fn in (inf.source_doublet_exact, inf.source_doublet_far):
        s, d = fn(x, c)
        assert abs(float(s) * R / area - 1) < 1e-7
        assert abs(float(d) * R**3 / (area * (r @ n)) - 1) < 1e-6


# measured max errors of the far form (point + quadrupole + octupole) over 200 directions
# and 6 shapes (docs/influence.md); asserted bounds are these with ~30 % headroom:
# S relative, D relative to A/R^2. The error is O((d/R)^4) for every shape.
FAR_BOUNDS = {  # rho: (S, D)
    2.5: (1.7e-4, 6.0e-4),
    3.0: (8.5e-5, 2.9e-4),
    4.0: (2.7e-5, 9.0e-5),
    6.0: (5.5e-6, 1.9e-5),
}


@pytest.mark.parametrize("name", list(SHAPES))
def test_far_field_accuracy(name):
    """Far form vs quadrature on spheres of radius rho diameters about the area centroid."""
    c = _rotated(SHAPES[name], 8)
    cen, _, dm, area, _, _ = _geom(c)
    rng = np.random.default_rng(9)
    dirs = rng.normal(size=(60, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    for rho, (bs, bd) in FAR_BOUNDS.items():
        pts = cen + rho * dm * dirs
        qs, qd = quadrature_influence(pts, c, subdivisions=6, order=12)
        fs, fd = far_jit(pts, c)
        assert np.max(np.abs(fs - qs) / qs) < bs, rho
        assert np.max(np.abs(fd - qd)) / (area / (rho * dm) ** 2) < bd, rho


# ----------------------------------------------------------------------- assembly


def _sphere(nt=8, nph=16, radius=1.0):
    """UV sphere, outward normals; pole rows are triangles (two coincident corners)."""
    th = np.linspace(0, np.pi, nt + 1)
    ph = np.linspace(0, 2 * np.pi, nph + 1)
    t, p = np.meshgrid(th, ph, indexing="ij")
    x = radius * np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    c = np.stack([x[:-1, :-1], x[1:, :-1], x[1:, 1:], x[:-1, 1:]], 2).reshape(-1, 4, 3)
    return c


def _cube(k=4):
    """Closed cube [-1, 1]^3 with k x k panels per face, outward normals (planar panels)."""
    s = np.linspace(-1, 1, k + 1)
    a, b = np.meshgrid(s, s, indexing="ij")
    faces = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            pts = np.zeros(a.shape + (3,))
            u, v = [i for i in range(3) if i != axis]
            pts[..., axis] = sign
            pts[..., u] = a
            pts[..., v] = b
            q = np.stack([pts[:-1, :-1], pts[1:, :-1], pts[1:, 1:], pts[:-1, 1:]], 2)
            q = q.reshape(-1, 4, 3)
            n = np.cross(q[:, 2] - q[:, 0], q[:, 3] - q[:, 1])
            if n[0, axis] * sign < 0:
                q = q[:, ::-1]
            faces.append(q)
    return np.concatenate(faces)


def test_closed_cube_row_sums():
    """Gauss: the closed polyhedron seen from a point on it subtends -2 pi (outward normals,
    self PV 0). Flat panels make it exact: 1e-12 with near='exact'; the blended matrix is
    off by at most the far-field error summed over the row (bound 2e-3)."""
    c = _cube(4)
    x = np.asarray(inf.panel_geometry(c).centre)
    _, d = jax.jit(lambda p, q: inf.influence_matrices(p, q, near="exact"))(x, c)
    assert np.max(np.abs(np.sum(d, axis=1) + TWO_PI)) < 1e-12
    near = inf.find_near_pairs(x, c)
    _, d = jax.jit(lambda p, q, nr: inf.influence_matrices(p, q, near=nr))(x, c, near)
    assert np.max(np.abs(np.sum(d, axis=1) + TWO_PI)) < 2e-3


def test_sphere_row_sums_and_blend():
    """UV sphere (non-planar quads + triangle poles), collocation at the area centroids: the
    doublet is the solid angle of each TRUE contour and neighbours share edges, so the row
    sums are -2 pi to rounding (1e-11; the projected flat panels left gaps of up to 2e-2
    here); blended vs all-exact matrices agree within the far-field bounds (S 4e-4
    relative, D 1e-3 absolute), self terms identical (both exact)."""
    c = _sphere()
    x = np.asarray(inf.panel_geometry(c).area_centroid)
    near = inf.find_near_pairs(x, c)
    s, d = jax.jit(lambda p, q, nr: inf.influence_matrices(p, q, near=nr))(x, c, near)
    se, de = jax.jit(lambda p, q: inf.influence_matrices(p, q, near="exact"))(x, c)
    assert np.max(np.abs(np.sum(de, axis=1) + TWO_PI)) < 1e-11
    assert np.max(np.abs(s - se) / se) < 4e-4
    assert np.max(np.abs(d - de)) < 1e-3
    assert np.max(np.abs(np.diag(np.asarray(d)) - np.diag(np.asarray(de)))) < 1e-13


def test_twisted_closed_body_row_sums():
    """A closed body of strongly twisted quads (a cube grid with random node moves of 15 %
    of the panel size): every doublet row sums to -2 pi to rounding (Gauss; the self term
    is the principal value of the twisted fan), which the projected flat panels miss by
    O(twist)."""
    rng = np.random.default_rng(11)
    c = _cube(5)
    nodes, inverse = np.unique(c.reshape(-1, 3).round(12), axis=0, return_inverse=True)
    nodes = nodes + 0.15 * 0.4 * rng.uniform(-1, 1, size=nodes.shape)
    c = nodes[inverse.reshape(-1)].reshape(c.shape)
    g = inf.panel_geometry(c)
    assert float(jnp.max(jnp.abs(g.warp) / g.diameter)) > 0.02       # really twisted
    x = np.asarray(g.area_centroid)
    _, de = jax.jit(lambda p, q: inf.influence_matrices(p, q, near="exact"))(x, c)
    assert np.max(np.abs(np.sum(de, axis=1) + TWO_PI)) < 1e-11


def test_grouped_columns_and_doublet_matrix():
    """Grouped corners (G, N, 4, 3) give the sum of the G separate matrices (to rounding);
    doublet_matrix equals the D of influence_matrices; chunk sizes do not change results;
    many groups of few columns (the wake-strip path, a 0/1 matmul) likewise."""
    c = _sphere(4, 8)
    rng = np.random.default_rng(10)
    groups = np.stack([c, c + np.array([2.5, 0, 0]), c * 1.3 + np.array([0, 3.0, 0])])
    x = np.asarray(inf.panel_geometry(c).centre) + 0.01 * rng.normal(size=(len(c), 3))
    near = inf.find_near_pairs(x, groups)
    assemble = jax.jit(lambda p, q, nr: inf.influence_matrices(p, q, near=nr))
    s, d = inf.influence_matrices(x, groups, near=near, batch_size=7, pair_batch=100)
    size = near.field_index.shape[0]
    parts = [assemble(x, g, inf.find_near_pairs(x, g, size=size)) for g in groups]
    assert np.allclose(s, sum(p[0] for p in parts), rtol=1e-13, atol=1e-13)
    assert np.allclose(d, sum(p[1] for p in parts), rtol=1e-13, atol=1e-13)
    d2 = inf.doublet_matrix(x, groups, near=near)
    assert np.allclose(d2, d, rtol=1e-13, atol=1e-13)
    strips = np.concatenate([groups.reshape(-1, 4, 3)] * 2).reshape(48, 4, 4, 3)
    d_s = inf.doublet_matrix(x, strips, near=inf.find_near_pairs(x, strips))
    flat = strips.reshape(-1, 4, 3)
    d_flat = inf.doublet_matrix(x, flat, near=inf.find_near_pairs(x, flat))
    assert np.allclose(d_s, np.asarray(d_flat).reshape(len(x), 48, 4).sum(axis=1),
                       rtol=1e-12, atol=1e-12)


def test_near_pairs_cover_and_bucket():
    """The list covers rho < far (1 + margin); moving a panel into the band of a pair
    not in the list is reported by uncovered_pairs; size is a bucket >= count."""
    c = _sphere(6, 12)
    x = np.asarray(inf.panel_geometry(c).centre)
    near = inf.find_near_pairs(x, c)
    assert near.field_index.shape[0] >= near.count
    assert inf.uncovered_pairs(near, x, c) == 0
    far_point = np.array([[30.0, 0, 0]])
    near1 = inf.find_near_pairs(far_point, c)
    assert near1.count == 0
    assert inf.uncovered_pairs(near1, np.array([[1.2, 0, 0]]), c) > 0


def test_trim_padding_keeps_the_pairs_and_the_matrices():
    """trim_padding cuts a padded list to the next multiple of ``multiple`` pairs: every valid
    pair kept, the influence matrices unchanged (bit for bit: the cut entries are padding,
    whose corrections are masked to zero), and a list whose valid entries do not come first
    is refused."""
    c = _sphere(6, 12)
    x = np.asarray(inf.panel_geometry(c).centre)
    near = inf.find_near_pairs(x, c, size=inf.find_near_pairs(x, c).field_index.shape[0] + 900)
    cut = inf.trim_padding(near, multiple=256)
    assert cut.field_index.shape[0] == -(-near.count // 256) * 256 < near.field_index.shape[0]
    assert float(np.sum(cut.valid)) == near.count
    full = inf.influence_matrices(x, c, near=near, pair_batch=256)
    trimmed = inf.influence_matrices(x, c, near=cut, pair_batch=256)
    for a, b in zip(full, trimmed, strict=True):
        assert np.array_equal(np.asarray(a), np.asarray(b))
    shuffled = dataclasses.replace(near, valid=near.valid[::-1])
    with pytest.raises(ValueError, match="valid pairs must come first"):
        inf.trim_padding(shuffled)
    # pad_to_length: exactly the requested length, the valid pairs first and unchanged, the
    # same matrices bit for bit; a length below the valid pairs is refused
    longer = inf.pad_to_length(cut, near.count + 1000)
    assert longer.field_index.shape[0] == near.count + 1000
    assert float(np.sum(longer.valid)) == near.count
    assert np.array_equal(np.asarray(longer.panel_index[:near.count]),
                          np.asarray(near.panel_index[:near.count]))
    padded = inf.influence_matrices(x, c, near=longer, pair_batch=256)
    for a, b in zip(full, padded, strict=True):
        assert np.array_equal(np.asarray(a), np.asarray(b))
    with pytest.raises(ValueError, match=f"allowed: >= {near.count}"):
        inf.pad_to_length(near, near.count - 1)
    with pytest.raises(ValueError, match="valid pairs must come first"):
        inf.pad_to_length(shuffled, near.count + 10)


# ----------------------------------------------------------------------- gradients


@jax.jit
def _grad_sum(points, corners):
    def f(p, q):
        s, d = inf.source_doublet_exact(p, q)
        return jnp.sum(s) + jnp.sum(d)

    return jax.grad(f, argnums=(0, 1))(points, corners)


@jax.jit
def _grad_own_centroid(q):
    def f(q):
        s, d = inf.source_doublet_exact(inf.panel_geometry(q).area_centroid, q)
        return s + d

    return jax.grad(f)(q)


@pytest.mark.parametrize("name", list(SHAPES))
def test_gradients_finite_at_special_points(name):
    """No NaN/inf: field point = own centroid (computed from the same corners), corner mean,
    in the plane outside, just off the plane at the centroid, on an edge-line extension,
    for every shape (incl. triangles)."""
    c = jnp.asarray(_rotated(SHAPES[name], 11))
    cen, n, dm, _, l, _ = _geom(np.asarray(c))
    assert np.all(np.isfinite(_grad_own_centroid(c)))
    pts = jnp.asarray(np.stack([
        np.asarray(c).mean(axis=0), cen, cen + 1.5 * dm * l, cen + 1e-12 * n,
        np.asarray(c)[1] + 0.5 * (np.asarray(c)[1] - np.asarray(c)[0]),
    ]))
    gp, gc = _grad_sum(pts, jnp.broadcast_to(c, (len(pts), 4, 3)))
    assert np.all(np.isfinite(gp)) and np.all(np.isfinite(gc))


def _fd_check(f, x, seed, h=1e-5):
    """Directional derivative: AD (jvp) vs central difference along a random direction."""
    rng = np.random.default_rng(seed)
    v = rng.normal(size=np.shape(x))
    _, ad = jax.jvp(f, (x,), (jnp.asarray(v),))
    fd = (f(x + h * v) - f(x - h * v)) / (2 * h)
    return np.max(np.abs(ad - fd)) / np.max(np.abs(fd))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_exact_kernel_ad_vs_fd(seed):
    """Exact S and D at random geometry (random quad, random near points incl. one in the
    plane) vs central differences h = 1e-5 (truncation ~1e-10, rounding ~1e-11): 1e-6."""
    rng = np.random.default_rng(seed)
    c = np.array(SHAPES["square"], float) + 0.2 * rng.normal(size=(4, 3))
    cen, n, dm, _, l, _ = _geom(c)
    pts = cen + 0.8 * dm * rng.normal(size=(6, 3))
    pts[0] = cen + 1.3 * dm * l  # in the plane
    corners = jnp.broadcast_to(jnp.asarray(c), (6, 4, 3))

    @jax.jit
    def f_corners(q):
        s, d = inf.source_doublet_exact(pts, q)
        return jnp.concatenate([s, d])

    @jax.jit
    def f_points(p):
        s, d = inf.source_doublet_exact(p, corners)
        return jnp.concatenate([s, d])

    assert _fd_check(f_corners, corners, seed) < 1e-6
    assert _fd_check(f_points, jnp.asarray(pts), seed + 10) < 1e-6


def test_assembly_gradients_finite_and_match_fd():
    """Blended matrices of a perturbed, stretched sphere (triangle poles; pairs in every
    regime incl. the blend band): the reverse-mode gradient of a random linear functional
    matches a central difference (h = 1e-5, truncation ~1e-10) along a random direction to
    1e-6 relative, (a) w.r.t. the corners with the collocation points = panel centres
    computed from them (self pairs: they stay on their panel, D = PV 0), (b) w.r.t. field
    points off the surface (a point leaving its own panel would jump by 2 pi)."""
    rng = np.random.default_rng(12)
    c0 = _sphere(5, 8) * np.array([1.0, 1.0, 2.5])
    c0 = c0 + 0.02 * rng.normal(size=c0.shape)
    x_on = np.asarray(inf.panel_geometry(c0).centre)
    x_off = x_on + 0.05 * rng.normal(size=x_on.shape)
    near_on = inf.find_near_pairs(x_on, c0)
    near_off = inf.find_near_pairs(x_off, c0)
    ws = jnp.asarray(rng.normal(size=(len(c0), len(c0))))
    wd = jnp.asarray(rng.normal(size=(len(c0), len(c0))))

    def f(x, q, nr):
        s, d = inf.influence_matrices(x, q, near=nr, batch_size=16, pair_batch=256)
        return jnp.sum(ws * s) + jnp.sum(wd * d)

    f = jax.jit(f)
    f_q = jax.jit(lambda q, nr: f(inf.panel_geometry(q).centre, q, nr))
    gq = jax.jit(jax.grad(f_q))(jnp.asarray(c0), near_on)
    gx = jax.jit(jax.grad(f))(jnp.asarray(x_off), jnp.asarray(c0), near_off)
    assert np.all(np.isfinite(gq)) and np.all(np.isfinite(gx))
    vq = rng.normal(size=c0.shape)
    vx = rng.normal(size=x_off.shape)
    h = 1e-5
    fd_q = (f_q(c0 + h * vq, near_on) - f_q(c0 - h * vq, near_on)) / (2 * h)
    fd_x = (f(x_off + h * vx, c0, near_off) - f(x_off - h * vx, c0, near_off)) / (2 * h)
    assert abs(float(jnp.sum(gq * vq)) - fd_q) < 1e-6 * abs(fd_q)
    assert abs(float(jnp.sum(gx * vx)) - fd_x) < 1e-6 * abs(fd_x)


def test_blend_is_smooth_across_the_band():
    """Along a ray from 2 to 5 diameters the blended S and D and their derivatives have no
    jump at near_factor and far_factor: second differences on a fine grid stay small
    (a value jump of the exact-far difference ~1e-4 would give a second difference ~1e-4,
    a slope jump ~1e-4 * h)."""
    c = jnp.asarray(_rotated(SHAPES["triangle_c2_eq_c3"], 13))
    cen, n, dm, _, l, _ = _geom(np.asarray(c))
    direction = (0.6 * l + 0.8 * n)
    t = np.linspace(2.0, 5.0, 3001)
    pts = cen + np.outer(t * dm, direction)
    g = inf.panel_geometry(c)
    s, d = inf.blended_influence(pts, g)
    h = t[1] - t[0]
    for v in (np.asarray(s), np.asarray(d)):
        second = np.abs(np.diff(v, 2)) / h**2
        assert np.max(second) < 10 * np.median(second) + 1e-3


def test_fast_rsqrt_accuracy_and_derivative():
    """fast_rsqrt vs 1/sqrt over 1e-30..1e30: <= 4e-16 relative (four Newton steps from a
    3.4 % guess reach rounding); its JVP is -x^(-3/2)/2 to rounding."""
    x = np.exp(np.random.default_rng(20).uniform(-69, 69, 20000))
    y = np.asarray(jax.jit(inf.fast_rsqrt)(x))
    assert np.max(np.abs(y * np.sqrt(x) - 1)) < 6e-16
    dy = np.asarray(jax.jit(jax.vmap(jax.grad(inf.fast_rsqrt)))(x[:100]))
    assert np.allclose(dy, -0.5 * x[:100] ** -1.5, rtol=2e-15, atol=0)


def test_far_pass_custom_vjp_matches_autodiff():
    """The hand-written VJP of the far pass equals generic AD of the same forward code for
    the points and all 21 panel scalars (round-off: the VJP takes lax.rsqrt where the forward
    takes fast_rsqrt, 1 ulp apart; bound 1e-12), including a pair
    inside the R^2 floor (self-pair clamp); the same for the doublet-only kernel."""
    rng = np.random.default_rng(21)
    c = rng.normal(size=(7, 4, 3)) * 0.3 + rng.normal(size=(7, 1, 3)) * 2
    geom = inf.panel_geometry(c)
    flat = inf._flat_soa(inf._panel_soa(geom))
    pts = jnp.asarray(rng.normal(size=(5, 3)) * 2).at[0].set(geom.area_centroid[0] + 0.01)
    ws = jnp.asarray(rng.normal(size=(5, 7)))
    wd = jnp.asarray(rng.normal(size=(5, 7)))

    def objective(fn):
        def f(p, fl):
            s, d = fn(p, fl)
            return jnp.sum(ws * s) + jnp.sum(wd * d)
        return jax.jit(jax.grad(f, argnums=(0, 1)))

    a = objective(inf._far_pairs)(pts, flat)
    b = objective(inf._far_pairs_forward)(pts, flat)
    assert np.max(np.abs(a[0] - b[0])) <= 1e-12 * np.max(np.abs(b[0]))
    for x, y in zip(a[1], b[1], strict=True):
        assert np.max(np.abs(x - y)) <= 1e-12 * max(np.max(np.abs(y)), 1e-300)
    assert np.max(np.abs(a[1][-1])) > 0  # the floor pair's cotangent is exercised
    # the D-only kernel of the wake (its VJP skips every S term) against generic AD of D
    grad_d = jax.jit(jax.grad(lambda p, fl: jnp.sum(wd * inf._far_doublet_pairs(p, fl)),
                              argnums=(0, 1)))
    ref_d = jax.jit(jax.grad(lambda p, fl: jnp.sum(wd * inf._far_pairs_forward(p, fl)[1]),
                             argnums=(0, 1)))
    a, b = grad_d(pts, flat), ref_d(pts, flat)
    assert np.max(np.abs(a[0] - b[0])) <= 1e-12 * np.max(np.abs(b[0]))
    for x, y in zip(a[1], b[1], strict=True):
        assert np.max(np.abs(x - y)) <= 1e-12 * max(np.max(np.abs(y)), 1e-300)


@pytest.mark.parametrize("sliced", [False, True])
def test_grouped_wake_far_pass_custom_vjp_matches_generic_ad(monkeypatch, sliced):
    """The many-group far pass (the wake's per-strip sums) has its own VJP, whose reverse pass
    runs in row blocks of about VJP_PAIRS_PER_BLOCK pairs whatever the forward chunk. With both
    sizes shrunk so that the forward has 3 chunks and the reverse 6 blocks (padding in
    both), the gradient of a weighted sum of D w.r.t. points and corners equals generic AD
    of the plain kernels (``forward_mode_kernels``) to round-off (1e-12 relative). With
    ``sliced`` the forward adds its 12 groups in 4 slices (``GROUPED_SLICES`` 8 does not
    divide 12, so its half is taken) before the group sum: D equals the plain kernels' to
    1e-14 of its largest entry, and so does the gradient."""
    rng = np.random.default_rng(5)
    groups, n = 12, 3                      # > _UNROLLED_GROUPS: the grouped path
    corners = jnp.asarray(rng.normal(size=(groups, n, 4, 3)) * 0.2
                          + rng.normal(size=(groups, n, 1, 3)) * 2)
    pts = jnp.asarray(rng.normal(size=(11, 3)) * 2)
    w = jnp.asarray(rng.normal(size=(11, n)))
    far_only = inf.find_near_pairs(pts, corners, near_factor=1e-3, far_factor=2e-3)

    def f(p, c):
        return jnp.sum(w * inf.doublet_matrix(p, c, near=far_only))

    monkeypatch.setattr(inf, "VJP_PAIRS_PER_BLOCK", 2 * groups * n)
    monkeypatch.setattr(inf, "GROUPED_PAIRS_PER_CHUNK", 4 * groups * n)
    monkeypatch.setattr(inf, "GROUPED_SLICE_MIN_PAIRS", 0 if sliced else 1 << 40)
    assert inf._group_slices(groups, 11 * groups * n) == (4 if sliced else 1)
    geom = inf.panel_geometry(corners.reshape(-1, 4, 3))
    with pytest.raises(ValueError, match="slices = 5 must divide the 12 groups"):
        inf._far_matrices(pts, geom, groups, False, None, slices=5)
    d_custom = inf.doublet_matrix(pts, corners, near=far_only)
    with inf.forward_mode_kernels():
        d_plain = inf.doublet_matrix(pts, corners, near=far_only)
    assert float(jnp.max(jnp.abs(d_custom - d_plain))) <= 1e-14 * float(jnp.max(jnp.abs(d_plain)))
    custom = jax.grad(f, argnums=(0, 1))(pts, corners)
    with inf.forward_mode_kernels():
        plain = jax.grad(f, argnums=(0, 1))(pts, corners)
    for a, b in zip(custom, plain, strict=True):
        scale = float(np.max(np.abs(np.asarray(b))))
        assert float(np.max(np.abs(np.asarray(a) - np.asarray(b)))) <= 1e-12 * scale


def test_near_pass_custom_vjp_matches_generic_ad():
    """The near pass' reverse mode (``_near_apply``'s VJP: recomputed chunks, NEAR_BWD_MERGE
    forward chunks per reverse step, the hand-written VJPs of the contour doublet and the
    flat source) equals generic AD of the plain kernels (``forward_mode_kernels``) for the
    gradient of weighted sums of S and D w.r.t. points and corners, to round-off (1e-12
    relative). ``pair_batch`` is shrunk so the list has several chunks, padded to a multiple
    of the merge (an all-padding chunk included), with points close to the panels."""
    rng = np.random.default_rng(8)
    groups, n = 3, 6
    corners = jnp.asarray(rng.normal(size=(groups, n, 4, 3)) * 0.25
                          + rng.normal(size=(groups, n, 1, 3)) * 0.6)
    centres = np.asarray(jnp.mean(corners.reshape(-1, 4, 3), axis=1))
    pts = jnp.asarray(np.concatenate([centres[::2] + rng.normal(size=(9, 3)) * 0.05,
                                      rng.normal(size=(6, 3))]))
    near = inf.find_near_pairs(pts, corners)
    k = int(near.field_index.shape[0])
    batch = max(1, -(-k // 5))                 # 5 chunks -> padded to 8 (merge 4)
    assert near.count > 20 and -(-k // batch) % inf.NEAR_BWD_MERGE != 0
    ws = jnp.asarray(rng.normal(size=(pts.shape[0], n)))
    wd = jnp.asarray(rng.normal(size=(pts.shape[0], n)))

    def f(p, c):
        s, d = inf.influence_matrices(p, c, near=near, pair_batch=batch)
        return jnp.sum(ws * s) + jnp.sum(wd * d)

    custom = jax.jit(jax.grad(f, argnums=(0, 1)))(pts, corners)
    with inf.forward_mode_kernels():
        plain = jax.jit(jax.grad(f, argnums=(0, 1)))(pts, corners)
    for a, b in zip(custom, plain, strict=True):
        scale = float(np.max(np.abs(np.asarray(b))))
        assert float(np.max(np.abs(np.asarray(a) - np.asarray(b)))) <= 1e-12 * scale


def test_flat_source_hand_vjp_matches_generic_ad():
    """The flat panel source's hand-written VJP (``_flat_source_vjp``: four edge logs and the
    projected panel's solid angle, used by the near pass' reverse mode) equals generic AD of
    the same forward (``_flat_source``) for the points and every panel-table column, at 300
    random warped quadrilaterals and points, one 1e-3 above its panel's centroid and one ON
    its panel (the self pair, z masked to 0, solid-angle term off). Bound: 1e-12 relative per
    leaf plus 1e-13 of the largest leaf, the fan test's (measured 2e-11 relative only for a
    point 1e-6 off the plane, where forward-mode AD, generic reverse and the hand VJP all
    differ by 1e-11: round-off amplified near the surface, so that point is left out). A
    point on an edge (log-singular) must still give finite gradients. On the default mesh
    the body near pass' gradient matches generic AD to 3e-14 relative (dev script)."""
    _check_exact_kernel_vjp(23, "flat", inf._flat_source, inf._flat_source_vjp,
                            on_panel_point=True)


def test_fan_solid_angle_hand_vjp_matches_generic_ad():
    """The contour doublet's hand-written VJP (``_fan_solid_angle_vjp``, used by the near
    pass' reverse mode) equals generic AD of the same forward (``_fan_solid_angle``) for the
    points and every panel-table column, at 300 random warped quadrilaterals and points (one
    at 1e-3 above its panel's centroid); bound 1e-12 relative per leaf plus 1e-13 of the
    largest leaf (see below). A point on an edge (log-singular source, near-singular doublet)
    must still give finite gradients. On real meshes the near pass' gradient differed by 3e-11
    relative (pairs whose field point nearly touches the panel, where round-off is amplified)."""
    _check_exact_kernel_vjp(17, "fan", inf._fan_solid_angle, inf._fan_solid_angle_vjp)


def _check_exact_kernel_vjp(seed, option, generic, hand, on_panel_point=False):
    """Gradients of ``_exact_from_table`` (a weighted sum of S and D at 300 random warped
    quads and points, one 1e-3 above its panel's centroid, optionally one on its panel) with
    the part ``option`` ("fan" or "flat") as ``generic`` vs ``hand``: per leaf within 1e-12
    relative plus 1e-13 of the largest leaf; finite for a point on an edge."""
    rng = np.random.default_rng(seed)
    n = 300
    c = rng.normal(size=(n, 4, 3)) * 0.3
    c[..., 2] *= 0.2
    geom = inf.panel_geometry(jnp.asarray(c))
    t = inf._panel_table(geom)
    pts = rng.normal(size=(n, 3)) * 0.5
    pts[1] = np.asarray(geom.area_centroid[1] + 1e-3 * geom.normal[1])
    if on_panel_point:
        pts[2] = np.asarray(geom.area_centroid[2])
    pts = jnp.asarray(pts)
    w = jnp.asarray(rng.normal(size=(2, n)))

    def grad_with(kernel, p):
        def f(p, tab):
            x, y, z = inf._local_coords(p[:, 0], p[:, 1], p[:, 2], tab)
            s, d = inf._exact_from_table(x, y, z, tab, **{option: kernel})
            return jnp.sum(w[0] * s) + jnp.sum(w[1] * d)
        return jax.jit(jax.grad(f, argnums=(0, 1)))(p, t)

    ref = jax.tree_util.tree_leaves(grad_with(generic, pts))
    got = jax.tree_util.tree_leaves(grad_with(hand, pts))
    assert len(ref) == len(got)
    # some columns' cotangents are sums of O(top) terms that nearly cancel (the apex cx, cy:
    # a flat fan's solid angle does not depend on its apex), so each leaf may also differ by
    # round-off of the largest leaf: 1e-13 of it (measured 3e-15 of it for the fan)
    top = max(float(np.max(np.abs(np.asarray(a)))) for a in ref)
    for a, b in zip(ref, got, strict=True):
        a, b = np.asarray(a), np.asarray(b)
        assert np.max(np.abs(a - b)) <= 1e-12 * float(np.max(np.abs(a))) + 1e-13 * top
    edge = pts.at[3].set(jnp.asarray(0.5 * (c[3, 0] + c[3, 1])))
    assert all(np.all(np.isfinite(np.asarray(g)))
               for g in jax.tree_util.tree_leaves(grad_with(hand, edge)))
