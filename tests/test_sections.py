"""Section library: ordinates vs the reference tables, conventions, TE rule, design constants."""

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from diffprop.geometry import sections as S
from diffprop.io.tables import read_table

DATA = Path("/work/shared/reference/data")
if not DATA.is_dir():  # the reference folder sits beside the repository
    DATA = Path(__file__).resolve().parents[2] / "shared" / "reference" / "data"
needs_data = pytest.mark.skipif(not DATA.is_dir(), reason="shared/reference/data not present")

MEAN_COLS = ("x_pct", "y_pct_AvD", "dydx_AvD", "y_pct_PDAS", "dydx_PDAS")


def _mid_and_half(face, back):
    return 0.5 * (face + back), 0.5 * (back - face)


@needs_data
def test_naca66mod_ordinates_match_table():
    """Back ordinate of the uncambered, TE-kept section = t/2 of Brockett's table to 1e-4 c
    (the interpolant passes through the stations, so the error is round-off)."""
    cols, _ = read_table(DATA / "naca66mod_thickness.csv", required=("x_c", "t_tmax"))
    t_c = 0.1
    face, back = S.section_coordinates(cols["x_c"], t_c, 0.0, "naca66mod", "none",
                                       trailing_edge="keep")
    np.testing.assert_allclose(np.asarray(back[:, 1]), 0.5 * t_c * cols["t_tmax"], atol=1e-4)
    np.testing.assert_allclose(np.asarray(face[:, 1]), -0.5 * t_c * cols["t_tmax"], atol=1e-4)
    np.testing.assert_allclose(np.asarray(back[:, 0]), cols["x_c"], atol=1e-15)


def test_naca66mod_leading_edge_sqrt_behaviour():
    """Near the LE t ~ a sqrt(x) (round nose): t/sqrt(x) tends to a finite positive limit; the
    ratios at x = 1e-6 and 1e-4 agree to 1 % (a cubic in x would give t/sqrt(x) -> 0)."""
    x = np.array([1e-6, 1e-4])
    t = np.asarray(S.thickness_shape(x, "naca66mod"))
    ratio = t / np.sqrt(x)
    assert ratio[0] > 1.0
    assert abs(ratio[0] / ratio[1] - 1.0) < 0.01


def test_naca66mod_shape_monotone_and_max():
    """Monotone rise to t_max = 1 at x = 0.45 and fall after it (no interpolation wiggles)."""
    x = np.linspace(0.0, 1.0, 4001)
    for te in S.TRAILING_EDGE_RULES:
        t = np.asarray(S.thickness_shape(x, "naca66mod", trailing_edge=te))
        i = int(np.argmax(t))
        assert abs(x[i] - 0.45) < 1e-3 and abs(t[i] - 1.0) < 1e-12
        assert np.all(np.diff(t[: i + 1]) >= 0.0) and np.all(np.diff(t[i:]) <= 0.0)


def test_trailing_edge_rule():
    """'close': zero TE thickness, face and back TE coincide, ordinates for x <= 0.9 unchanged,
    C1 at the blend start (one-sided slopes agree to 1e-6); 'keep': 0.0666 at x = 1."""
    assert float(S.thickness_shape(1.0, "naca66mod", trailing_edge="keep")) == pytest.approx(
        0.0666, abs=1e-12)
    assert float(S.thickness_shape(1.0, "naca66mod", trailing_edge="close")) == 0.0
    x = np.linspace(0.0, 0.9, 50)
    np.testing.assert_array_equal(np.asarray(S.thickness_shape(x, "naca66mod")),
                                  np.asarray(S.thickness_shape(x, "naca66mod",
                                                               trailing_edge="keep")))
    face, back = S.section_coordinates(np.array([0.0, 1.0]), 0.08, 0.03)
    np.testing.assert_allclose(np.asarray(face[-1]), np.asarray(back[-1]), atol=1e-15)
    np.testing.assert_allclose(np.asarray(face[0]), np.asarray(back[0]), atol=1e-15)
    f = lambda x: float(S.thickness_shape(x, "naca66mod"))
    h = 1e-7
    left = (f(0.9) - f(0.9 - h)) / h
    right = (f(0.9 + h) - f(0.9)) / h
    assert abs(left - right) < 1e-5


def test_naca4_closed_trailing_edge():
    """Closed-TE 4-digit form (-0.1036): zero at x = 1, max 1 near x = 0.2995; NACA 0012 half
    thickness at x = 0.1 is 0.04683 c (A&vD App. I, open TE: the TE change is < 3e-6 there)."""
    assert abs(float(S.thickness_shape(1.0, "naca4"))) < 1e-12
    x = np.linspace(0, 1, 20001)
    t = np.asarray(S.thickness_shape(x, "naca4"))
    assert abs(t.max() - 1.0) < 1e-8 and abs(x[np.argmax(t)] - 0.2995) < 1e-3
    raw = 0.12 * float(S.thickness_shape(0.1, "naca4")) * S._NACA4_MAX / 2.0
    assert raw == pytest.approx(0.04683, abs=1e-4)


def test_elliptic():
    x = np.array([0.0, 0.25, 0.5, 1.0])
    np.testing.assert_allclose(np.asarray(S.thickness_shape(x, "elliptic")),
                               [0.0, np.sqrt(0.75), 1.0, 0.0], atol=1e-15)
    assert S.thickness_area_factor("elliptic") == pytest.approx(np.pi / 4, abs=1e-12)


@needs_data
@pytest.mark.parametrize("column", ["y_pct_PDAS", "y_pct_AvD"])
def test_a08_meanline_matches_table(column):
    """Closed-form a=0.8 at CLi = 1 (f/c = 0.067943) vs the tables: the mean line is the
    midpoint of face and back (thickness laid normal to it), to 1e-4 c (measured 4.5e-7 c vs
    PDAS, 5e-6 c vs A&vD's 3-decimal values); slopes vs A&vD within 1e-4."""
    cols, _ = read_table(DATA / "naca_a08_meanline.csv", optional=MEAN_COLS)
    x = cols["x_pct"] / 100.0
    f_c = S._a08_max()[1]
    face, back = S.section_coordinates(x, 0.1, f_c, "naca66mod", "a=0.8")
    mid, _ = _mid_and_half(face, back)
    np.testing.assert_allclose(np.asarray(mid[:, 1]), cols[column] / 100.0, atol=1e-4)
    np.testing.assert_allclose(np.asarray(mid[:, 0]), x, atol=1e-15)
    y, slope = S.meanline_shape(x, "a=0.8")
    interior = (x > 0) & (x < 1)
    np.testing.assert_allclose(f_c * np.asarray(slope)[interior], cols["dydx_AvD"][interior],
                               atol=1e-4)
    assert f_c == pytest.approx(0.067943, abs=1e-6)


@needs_data
def test_a08mod_meanline_matches_table():
    """a=0.8 (mod) construction vs the A&vD and PDAS tables to 1e-4 c (measured 5e-7 c vs PDAS,
    8.5e-6 c vs A&vD); slopes within 1e-4 at all stations but the singular LE."""
    cols, _ = read_table(DATA / "naca_a08mod_meanline.csv", optional=MEAN_COLS)
    x = cols["x_pct"] / 100.0
    y, slope = S.meanline_shape(x, "a=0.8mod")
    for col in ("y_pct_PDAS", "y_pct_AvD"):
        np.testing.assert_allclose(S._A08MOD_YMAX * np.asarray(y), cols[col] / 100.0,
                                   atol=1e-4)
    m = x > 0
    np.testing.assert_allclose(S._A08MOD_YMAX * np.asarray(slope)[m], cols["dydx_AvD"][m],
                               atol=1e-4)


def test_meanline_c1_and_normalised():
    """Every mean line has max 1 (to 1e-6) and a continuous slope (no jumps > 1e-3 between
    neighbouring points of a 1e-5 grid for x > 0.05, where the curvature term is < 3e-4; a
    kink, e.g. at the a=0.8 (mod) blend, would jump by O(1e-2))."""
    x = np.linspace(0.0, 1.0, 100001)
    for form in ("a=0.8", "a=0.8mod", "naca4", "parabolic"):
        y, slope = (np.asarray(v) for v in S.meanline_shape(x, form))
        assert abs(y.max() - 1.0) < 2e-4 if form == "a=0.8mod" else abs(y.max() - 1.0) < 1e-6
        jumps = np.abs(np.diff(slope[x > 0.05]))
        assert jumps.max() < 1e-3, form


def test_thickness_laid_normal_to_meanline():
    """Face-back distance = local thickness, the segment is normal to the mean-line tangent,
    and the back lies on the +y side (suction side) for positive thickness."""
    x = np.linspace(0.02, 0.98, 25)
    t_c, f_c = 0.09, 0.04
    face, back = S.section_coordinates(x, t_c, f_c, "naca66mod", "a=0.8")
    mid, half = _mid_and_half(np.asarray(face), np.asarray(back))
    t = t_c * np.asarray(S.thickness_shape(x, "naca66mod"))
    np.testing.assert_allclose(2.0 * np.hypot(half[:, 0], half[:, 1]), t, rtol=1e-12)
    _, slope = S.meanline_shape(x, "a=0.8")
    tangent = np.stack([np.ones_like(x), f_c * np.asarray(slope)], axis=-1)
    np.testing.assert_allclose(np.sum(half * tangent, axis=-1), 0.0, atol=1e-15)
    assert np.all(back[:, 1] > face[:, 1])


def test_shapes_broadcast():
    x = np.linspace(0, 1, 7)
    face, back = S.section_coordinates(x, np.full((3, 1), 0.1), np.zeros(4))
    assert face.shape == back.shape == (3, 4, 7, 2)


@pytest.mark.parametrize("thickness", S.THICKNESS_FORMS)
@pytest.mark.parametrize("meanline", S.MEANLINES)
def test_finite_gradients_at_zero_camber_and_ends(thickness, meanline):
    """Coordinates and their gradients w.r.t. t_c and f_c are finite at f_c = 0 and at x = 0, 1,
    for every form; the gradient matches central differences (1e-6 rel or 1e-10 abs)."""
    x = np.array([0.0, 1e-3, 0.3, 0.95, 1.0])

    def total(t_c, f_c):
        face, back = S.section_coordinates(x, t_c, f_c, thickness, meanline)
        w = jnp.arange(1.0, 1.0 + face.size).reshape(face.shape)
        return jnp.sum(w * face) + jnp.sum(w[::-1] * back)

    total = jax.jit(total)
    grad = jax.jit(jax.grad(total, argnums=(0, 1)))
    for f0 in (0.0, 0.02):
        g = grad(0.1, f0)
        assert all(np.isfinite(float(v)) for v in g)
        h = 1e-6
        fd_t = (total(0.1 + h, f0) - total(0.1 - h, f0)) / (2 * h)
        fd_f = (total(0.1, f0 + h) - total(0.1, f0 - h)) / (2 * h)
        for a, b in ((g[0], fd_t), (g[1], fd_f)):
            assert abs(float(a) - float(b)) <= max(1e-6 * abs(float(b)), 1e-10) + 1e-8


def test_a08_ideal_angle_and_cli():
    """a=0.8: alpha_i = 1.54 deg at CLi = 1 (A&vD; closed form 1.5396), linear in f/c; the
    Glauert thin-aerofoil integrals of our ordinates give the same to 1e-3 deg / 1e-3."""
    f_c = S._a08_max()[1]
    assert float(S.design_lift_coefficient("a=0.8", f_c)) == pytest.approx(1.0, abs=1e-12)
    assert float(S.ideal_angle_deg("a=0.8", f_c)) == pytest.approx(1.54, abs=5e-3)
    assert float(S.ideal_angle_deg("a=0.8", 0.0679)) == pytest.approx(1.5396 * 0.0679 / f_c,
                                                                        abs=1e-4)
    assert float(S.design_lift_coefficient("a=0.8", 2 * f_c)) == pytest.approx(2.0, abs=1e-12)
    alpha, cl = S.thin_aerofoil_ideal("a=0.8")
    assert np.degrees(alpha) * f_c == pytest.approx(1.5396, abs=1e-3)
    assert cl * f_c == pytest.approx(1.0, abs=1e-3)


def test_other_design_constants():
    """a=0.8 (mod): A&vD's 1.40 deg at CLi = 1, i.e. at the line's max camber 0.066549 (A&vD
    print 0.06651, the ordinate at the x = 0.50 station, 0.06 % lower); parabolic arc: alpha_i = 0,
    CLi = 4 pi f/c (thin-aerofoil theory); 'none': zero. Our a=0.8 (mod) ordinates give a
    Glauert ideal angle of 1.35 deg (documented discrepancy with A&vD's 1.40)."""
    f_mod = S._A08MOD_YMAX
    assert f_mod == pytest.approx(0.06651, rel=1e-3)
    assert float(S.ideal_angle_deg("a=0.8mod", f_mod)) == pytest.approx(1.40, abs=1e-12)
    assert float(S.design_lift_coefficient("a=0.8mod", f_mod)) == pytest.approx(1.0)
    assert float(S.ideal_angle_deg("parabolic", 0.02)) == pytest.approx(0.0, abs=1e-9)
    assert float(S.design_lift_coefficient("parabolic", 0.02)) == pytest.approx(
        4 * np.pi * 0.02, rel=1e-9)
    assert float(S.design_lift_coefficient("none", 0.02)) == 0.0
    alpha, _ = S.thin_aerofoil_ideal("a=0.8mod")
    assert np.degrees(alpha) * f_mod == pytest.approx(1.349, abs=5e-3)


def test_naca4_meanline_constants():
    """NACA 4412 mean line (m = 0.04, p = 0.4): thin-aerofoil zero-lift angle
    alpha_i - CL_i / (2 pi) = -4.15 deg (A&vD ch. 4 / Anderson, thin-aerofoil theory), to
    0.01 deg; moving p changes the ideal angle."""
    a = float(S.ideal_angle_deg("naca4", 0.04))
    cl = float(S.design_lift_coefficient("naca4", 0.04))
    assert a - np.degrees(cl / (2 * np.pi)) == pytest.approx(-4.15, abs=0.01)
    assert float(S.ideal_angle_deg("naca4", 0.04, naca4_camber_position=0.2)) != a


def test_section_properties():
    """Area factors: NACA 66 mod 0.72101 kept (OpenProp's 0.7207 uses a pchip in x: 0.04 %),
    closed = kept - 0.0666 * 0.1 / 3 exactly; NACA 4-digit 0.6808; elliptic pi/4."""
    keep = S.thickness_area_factor("naca66mod", "keep")
    close = S.thickness_area_factor("naca66mod", "close")
    assert keep == pytest.approx(0.7207, rel=1e-3)
    assert keep - close == pytest.approx(0.0666 * 0.1 / 3.0, abs=1e-12)
    assert S.thickness_area_factor("naca4") == pytest.approx(0.6808, abs=1e-4)
    props = S.section_properties("elliptic")
    assert props["modulus_coefficient"] == pytest.approx(3 * np.pi / 16 / 6, rel=1e-12)


def test_bad_form_names():
    with pytest.raises(ValueError):
        S.thickness_shape(0.5, "naca65")
    with pytest.raises(ValueError):
        S.meanline_shape(0.5, "a=1.0")
    with pytest.raises(ValueError):
        S.thickness_shape(0.5, "naca66mod", trailing_edge="blunt")
