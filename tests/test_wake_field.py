"""Wake field (diffprop/hull/wake_field.py): volumetric mean, cruciform harmonics, sampling,
table round trip and one-line errors for bad tables."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad

from diffprop.errors import CaseError
from diffprop.hull.wake_field import (
    WakeField,
    circumferential_mean,
    cruciform_wake,
    distortion_coefficient,
    harmonics,
    sample,
    sample_in_propeller_frame,
    table_columns,
    uniform_wake,
    volumetric_mean_axial,
    wake_theta,
)
from diffprop.io.behind_case import read_wake_table, wake_from_table, write_wake_table


@pytest.fixture(scope="module")
def cruciform():
    # hub 0.2 with 41 radii puts r/R = 0.7 on a grid node (step 0.02)
    return cruciform_wake(0.35, 0.2)


@pytest.mark.parametrize("w, hub", [(0.35, 0.15), (0.0, 0.2), (0.6, 0.3)])
def test_volumetric_mean_is_one_minus_w(w, hub):
    """The scaling is linear in C and uses the same quadrature, so only rounding is left."""
    field = cruciform_wake(w, hub)
    assert abs(float(volumetric_mean_axial(field)) - (1.0 - w)) < 1e-10
    assert abs(float(volumetric_mean_axial(uniform_wake(w, hub))) - (1.0 - w)) < 1e-12


def test_volumetric_mean_against_independent_quadrature(cruciform):
    """The exact segment integral agrees with adaptive quadrature of the interpolated
    circumferential mean times r (scipy quad, breakpoints at the grid radii; tolerance 1e-9 is
    quad's accuracy on a piecewise-linear integrand)."""
    hub = float(cruciform.hub_radius_ratio)
    radii = np.asarray(cruciform.radius_ratio)
    grid_mean = np.asarray(circumferential_mean(cruciform, radii)[0])
    assert np.allclose(grid_mean, np.asarray(cruciform.axial).mean(axis=1), atol=1e-14)
    mean_r = lambda r: float(np.interp(r, radii, grid_mean)) * r
    pts = [float(r) for r in radii[1:-1]]
    num, _ = quad(mean_r, hub, 1.0, points=pts, limit=200, epsabs=1e-13)
    assert num / (0.5 * (1.0 - hub**2)) == pytest.approx(0.65, abs=1e-9)


def test_cruciform_harmonics_are_multiples_of_four(cruciform):
    orders = np.arange(1, 25)
    amp, _ = harmonics(cruciform, orders)
    amp = np.asarray(amp)
    fourth = amp[:, 3]
    others = amp[:, orders % 4 != 0]
    assert np.all(fourth > 0.01)
    assert np.max(others / fourth[:, None]) < 1e-10
    assert np.all(amp[:, orders == 8] > 1e-3) and np.all(amp[:, orders == 12] > 1e-4)


def test_cruciform_fourth_harmonic_matches_gaussian_fourier_coefficient(cruciform):
    """At 0.7R four Gaussians of depth d = 0.15 and rms width s = 5 deg have
    A_4 = 2 * 4 * d s sqrt(2 pi) / (2 pi) * exp(-(4 s)^2 / 2) (their wrapped tails are below
    exp(-(pi/4)^2 / (2 s^2)) ~ 1e-35; the 0.5 deg grid resolves them spectrally): 1e-9 relative."""
    i = int(np.argmin(np.abs(np.asarray(cruciform.radius_ratio) - 0.7)))
    assert float(cruciform.radius_ratio[i]) == pytest.approx(0.7, abs=1e-12)
    s = math.radians(5.0)
    expected = 8.0 * 0.15 * s * math.sqrt(2.0 * math.pi) / (2.0 * math.pi) * math.exp(-8.0 * s * s)
    amp, phase = harmonics(cruciform, [4])
    assert float(amp[i, 0]) == pytest.approx(expected, rel=1e-9)
    # deficits (minima) at 12 o'clock: -A cos(4 theta) = A cos(4 theta - pi)
    assert abs(math.remainder(float(phase[i, 0]) - math.pi, 2.0 * math.pi)) < 1e-9


def test_cruciform_planes_in_plus_arrangement_and_deeper_inboard(cruciform):
    """Minima behind the planes at 0, 90, 180, 270 deg (paper 4.1: 2 vertical, 2 horizontal);
    DC(r) falls outward (deeper and wider deficits inboard); the inflow stays positive."""
    th = np.asarray(cruciform.theta_rad)
    for row in np.asarray(cruciform.axial)[::5]:
        minima = np.sort(np.rad2deg(th[np.argsort(row)[:4]]))
        assert np.allclose(minima, [0.0, 90.0, 180.0, 270.0])
    dc = np.asarray(distortion_coefficient(cruciform))
    assert np.all(np.diff(dc) < 0.0) and dc[0] > 2.0 * dc[-1]
    assert float(jnp.min(cruciform.axial)) > 0.0
    assert float(jnp.max(jnp.abs(cruciform.tangential))) == 0.0


def _harmonic_field():
    r = jnp.linspace(0.2, 1.0, 5)
    th = jnp.arange(36) * (2.0 * jnp.pi / 36)
    vx = 0.5 + 0.1 * r[:, None] * jnp.cos(3.0 * th[None, :] - 0.4)
    vt = 0.05 * jnp.sin(th)[None, :] * jnp.ones((5, 1))
    return WakeField(radius_ratio=r, theta_rad=th, axial=vx, tangential=vt,
                     radial=jnp.zeros_like(vx), hub_radius_ratio=jnp.asarray(0.2), source="t")


def test_harmonics_amplitude_and_phase_and_dc_of_known_field():
    field = _harmonic_field()
    amp, phase = harmonics(field, [0, 1, 3])
    r = np.asarray(field.radius_ratio)
    assert np.allclose(amp[:, 0], 0.5, atol=1e-14)
    assert np.allclose(amp[:, 1], 0.0, atol=1e-14)
    assert np.allclose(amp[:, 2], 0.1 * r, atol=1e-14)
    assert np.allclose(phase[:, 2], 0.4, atol=1e-12)
    amp_t, phase_t = harmonics(field, [1], component="tangential")   # sin = cos(theta - pi/2)
    assert np.allclose(amp_t[:, 0], 0.05) and np.allclose(phase_t[:, 0], math.pi / 2)
    vx = np.asarray(field.axial)
    assert np.allclose(distortion_coefficient(field), (vx.max(1) - vx.min(1)) / 0.5, atol=1e-14)
    vx_m, vt_m, vr_m = circumferential_mean(field, jnp.array([0.2, 0.55]))
    assert np.allclose(vx_m, 0.5, atol=1e-14) and np.allclose(vt_m, 0.0, atol=1e-14)


def test_sample_nodes_periodicity_and_nan_outside():
    field = _harmonic_field()
    r = field.radius_ratio[:, None]
    th = field.theta_rad[None, :]
    vx, vt, vr = sample(field, r, th)
    assert np.allclose(vx, field.axial, atol=1e-14) and np.allclose(vt, field.tangential,
                                                                      atol=1e-14)
    a = sample(field, 0.47, 0.3)[0]
    assert float(sample(field, 0.47, 0.3 + 2.0 * math.pi)[0]) == pytest.approx(float(a), abs=1e-13)
    assert float(sample(field, 0.47, 0.3 - 4.0 * math.pi)[0]) == pytest.approx(float(a), abs=1e-13)
    # between the last node (350 deg) and 360 = 0 the interpolant closes the circle linearly
    mid = float(sample(field, 0.2, math.radians(355.0))[0])
    assert mid == pytest.approx(0.5 * float(field.axial[0, -1] + field.axial[0, 0]), abs=1e-14)
    assert np.isnan(float(sample(field, 1.05, 0.0)[0]))
    assert np.isnan(float(sample(field, 0.1, 0.0)[0]))


def test_sample_gradient_matches_finite_differences_at_random_points():
    """AD of the bilinear sample in r and theta against central differences (h = 1e-6) at 20
    random points (a node within h of a point would be a kink: with 20 points the chance is
    ~1e-4). The interpolant is linear there, so FD is exact to round-off: 1e-7 absolute."""
    field = cruciform_wake(0.35, 0.15)
    rng = np.random.default_rng(7)
    f = jax.jit(lambda r, t: sample(field, r, t)[0])
    grad = jax.jit(jax.grad(f, argnums=(0, 1)))
    h = 1e-6
    for r, t in zip(rng.uniform(0.16, 0.99, 20), rng.uniform(-1.0, 7.0, 20), strict=True):
        gr, gt = grad(r, t)
        fr = (f(r + h, t) - f(r - h, t)) / (2 * h)
        ft = (f(r, t + h) - f(r, t - h)) / (2 * h)
        assert float(gr) == pytest.approx(float(fr), abs=1e-7)
        assert float(gt) == pytest.approx(float(ft), abs=1e-7)


def test_volumetric_mean_gradient_in_the_field_leaves():
    """d(mean)/d(vx) is the quadrature weight: the mean is linear in vx, so AD equals the
    mean of the unit perturbation (checked by a directional finite difference, 1e-10)."""
    field = cruciform_wake(0.35, 0.15)
    direction = jnp.asarray(np.random.default_rng(3).normal(size=field.axial.shape))
    g = jax.grad(lambda a: volumetric_mean_axial(WakeField(
        field.radius_ratio, field.theta_rad, a, field.tangential, field.radial,
        field.hub_radius_ratio)))(field.axial)
    h = 1e-3
    plus = volumetric_mean_axial(WakeField(field.radius_ratio, field.theta_rad,
                                           field.axial + h * direction, field.tangential,
                                           field.radial, field.hub_radius_ratio))
    minus = volumetric_mean_axial(WakeField(field.radius_ratio, field.theta_rad,
                                            field.axial - h * direction, field.tangential,
                                            field.radial, field.hub_radius_ratio))
    assert float(jnp.sum(g * direction)) == pytest.approx(float((plus - minus) / (2 * h)),
                                                          abs=1e-10)


def test_propeller_frame_angle_and_tangential_sign():
    """Seen from aft +y is 12 o'clock at blade angle 0 and +z is 9 o'clock (270 deg clockwise):
    frame angle +90 deg -> wake angle 270 deg; a blade at wake angle psi carries its generator
    line (frame angle 0) at psi; frame tangential velocity = -vt."""
    assert float(wake_theta(math.pi / 2, 0.0)) == pytest.approx(1.5 * math.pi)
    assert float(wake_theta(0.0, 1.0)) == pytest.approx(1.0)
    assert float(wake_theta(0.25, 1.0)) == pytest.approx(0.75)
    field = _harmonic_field()
    vx, vtf, vr = sample_in_propeller_frame(field, 0.6, 0.3, 1.2)
    vx_w, vt_w, _ = sample(field, 0.6, 0.9)
    assert float(vx) == pytest.approx(float(vx_w), abs=1e-15)
    assert float(vtf) == pytest.approx(-float(vt_w), abs=1e-15)


# ---- tables -------------------------------------------------------------------------------------
def test_table_round_trip_and_rescaling(tmp_path):
    field = cruciform_wake(0.35, 0.15, radial_points=9, theta_points=72)
    path = write_wake_table(field, tmp_path / "wake.csv")
    back = wake_from_table(path, 0.35, 0.15)
    for a, b in ((back.axial, field.axial), (back.theta_rad, field.theta_rad),
                 (back.radius_ratio, field.radius_ratio), (back.tangential, field.tangential)):
        assert np.allclose(a, b, rtol=1e-15, atol=1e-15)
    assert back.source == "wake.csv"
    # the table is the shape; the case's w sets the level (vx multiplied)
    rescaled = wake_from_table(path, 0.5, 0.15)
    assert abs(float(volumetric_mean_axial(rescaled)) - 0.5) < 1e-12
    assert np.allclose(rescaled.axial / field.axial, 0.5 / 0.65, rtol=1e-12)
    # checked instead of rescaled
    wake_from_table(path, 0.35, 0.15, rescale=False)
    with pytest.raises(CaseError, match="volumetric mean"):
        wake_from_table(path, 0.5, 0.15, rescale=False)


def test_table_rows_in_any_order_and_a_closing_360_column(tmp_path):
    field = _harmonic_field()
    cols = table_columns(field)
    order = np.random.default_rng(0).permutation(cols["r_R"].size)
    rows = [",".join(f"{cols[c][i]:.17g}" for c in cols) for i in order]
    closing = [f"{r:.17g},360,{v:.17g},{t:.17g},0" for r, v, t in
               zip(np.asarray(field.radius_ratio), np.asarray(field.axial[:, 0]),
                   np.asarray(field.tangential[:, 0]), strict=True)]
    (tmp_path / "w.csv").write_text("# a comment\n" + ",".join(cols) + "\n"
                                    + "\n".join(rows + closing) + "\n")
    back = read_wake_table(tmp_path / "w.csv", 0.2)
    assert back.theta_rad.shape == (36,)
    assert np.allclose(back.axial, field.axial, atol=1e-15)


def _grid_text(mutate=None, radii=(0.2, 0.6, 1.0), angles=(0, 90, 180, 270)):
    lines = ["r_R,theta_deg,vx_VS,vt_VS,vr_VS"]
    rows = [[r, t, 0.7, 0.0, 0.0] for r in radii for t in angles]
    if mutate:
        rows = mutate(rows)
    lines += [",".join(str(v) for v in row) for row in rows]
    return "\n".join(lines) + "\n"


def _set(i, j, value):
    def mutate(rows):
        rows[i][j] = value
        return rows
    return mutate


@pytest.mark.parametrize("text, match", [
    ("r_R,theta_deg,vx_VS,vt_VS\n0.2,0,0.7,0\n", "missing column 'vr_VS'"),
    (_grid_text(_set(5, 0, 1.3)),
     r"column 'r_R' row 6 = 1.3 is out of range \(allowed: > 0, <= 1.2\)"),
    (_grid_text(_set(2, 1, 400)), r"column 'theta_deg' row 3 = 400 .*allowed: >= 0, <= 360"),
    (_grid_text(_set(4, 2, -0.1)), r"column 'vx_VS' row 5 = -0.1 .*allowed: > 0, <= 2"),
    (_grid_text(_set(7, 3, 1.5)), r"column 'vt_VS' row 8 = 1.5 .*\|vt_VS\| <= 1"),
    (_grid_text(_set(0, 4, "nan")), "row 1"),
    (_grid_text(lambda rows: rows + [rows[3]]), "row 13 repeats r_R = 0.2, theta_deg = 270"),
    (_grid_text(lambda rows: rows[:-1]),
     "not a full regular grid: no row for r_R = 1, theta_deg = 270"),
    (_grid_text(angles=(10, 100, 190, 280)), "starts at 10"),
    (_grid_text(angles=(0, 90, 180, 270, 360), mutate=_set(4, 2, 0.9)),
     r"column 'vx_VS' row 5 at theta_deg = 360 differs"),
    (_grid_text(angles=(0, 120, 240)), ">= 4"),
    (_grid_text(radii=(0.2, 0.6, 0.9)), "must cover the hub 0.2 to the tip 1"),
    (_grid_text(radii=(0.3, 0.6, 1.0)), "must cover the hub 0.2 to the tip 1"),
    (_grid_text(radii=(0.5,)), ">= 2 radii"),
])
def test_bad_tables_are_one_line_errors(tmp_path, text, match):
    path = tmp_path / "wake.csv"
    path.write_text(text)
    with pytest.raises(CaseError, match=match) as exc:
        wake_from_table(path, 0.35, 0.2)
    message = str(exc.value)
    assert "\n" not in message and message.startswith("wake.csv")


def test_bad_model_inputs():
    with pytest.raises(CaseError, match="wake_fraction"):
        cruciform_wake(1.2, 0.15)
    with pytest.raises(CaseError, match="hub_radius_ratio"):
        cruciform_wake(0.3, 0.0)
    with pytest.raises(CaseError, match="<= 0"):
        cruciform_wake(0.9, 0.15, deficit_depth=0.5)


def test_wake_plots_write_pngs(tmp_path):
    """The three figures are written (non-trivial PNGs), also for a field with swirl."""
    from diffprop.plots.wake import FILES, plot_wake

    paths = plot_wake(cruciform_wake(0.35, 0.15, radial_points=9, theta_points=72), tmp_path)
    assert [p.name for p in paths] == list(FILES)
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 20_000
    swirl = plot_wake(_harmonic_field(), tmp_path / "swirl")
    assert all(p.stat().st_size > 20_000 for p in swirl)
