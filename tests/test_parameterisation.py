"""Design parameterisation: exact base at x = 0, exact round trip, gradients, bounds, errors."""

import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.interpolate import BSpline

from diffprop.design.parameterisation import (
    DEFAULT_BOUNDS,
    FAMILIES,
    bounds,
    bspline_basis,
    check_design,
    clamped_knots,
    design_vector,
    flatten,
    make_design_space,
    offsets_at,
    station_offsets,
    to_propeller,
    unflatten,
    variable_labels,
)
from diffprop.errors import CaseError
from diffprop.geometry.radial import FIELDS, has_zero_tip_chord, interpolate_fields
from diffprop.io.propeller import load_propeller, read_blade_table
from diffprop.io.propeller_writer import BLADE_COLUMNS, write_blade_table, write_case

CASES = ("dtmb4119", "hsp5")


def _propeller(case):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # dtmb4119.csv has an ignored column
        return load_propeller(case)


def _bits(a):
    return np.asarray(a, dtype=np.float64).tobytes()


def _random_designs(space, count, seed):
    """Seeded uniform samples inside the bounds (all admissible with the default bounds)."""
    lo, hi = bounds(space)
    rng = np.random.default_rng(seed)
    return [rng.uniform(lo, hi) for _ in range(count)]


@pytest.mark.parametrize("case", CASES)
def test_zero_design_is_the_base_table_bit_for_bit(case):
    prop = _propeller(case)
    space = make_design_space(prop, FAMILIES)
    x0 = design_vector(space)
    assert x0.shape == (space.size,) and not np.any(np.asarray(x0))
    for out in (to_propeller(space, x0), jax.jit(to_propeller)(space, x0)):
        for col in BLADE_COLUMNS:
            assert _bits(getattr(out.table, col)) == _bits(getattr(prop.table, col)), col
        assert out.blades == prop.blades and out.name == prop.name


@pytest.mark.parametrize("case", CASES)
def test_write_read_round_trip_is_bit_exact(case, tmp_path):
    """write_blade_table -> read_blade_table and write_case -> load_propeller give back the
    same doubles (repr is the shortest round-trip decimal), at x = 0 and at random designs."""
    prop = _propeller(case)
    space = make_design_space(prop, FAMILIES)
    for k, x in enumerate([np.zeros(space.size), *_random_designs(space, 2, seed=1)]):
        designed = to_propeller(space, x)
        csv_path = write_blade_table(designed, tmp_path / f"t{k}.csv")
        table, ignored = read_blade_table(csv_path, float(prop.hub_radius_ratio))
        assert ignored == []
        for col in BLADE_COLUMNS:
            assert _bits(getattr(table, col)) == _bits(getattr(designed.table, col)), (k, col)
        toml_path = write_case(designed, tmp_path / f"case{k}.toml", f"blade{k}.csv",
                               other_sections={"bem": {"kutta": "linear"}})
        back = load_propeller(toml_path)
        for col in BLADE_COLUMNS:
            assert _bits(getattr(back.table, col)) == _bits(getattr(designed.table, col)), col
        assert _bits(back.diameter_m) == _bits(prop.diameter_m)
        assert _bits(back.hub_radius_ratio) == _bits(prop.hub_radius_ratio)
        assert (back.blades, back.rotation, back.thickness_form, back.meanline, back.name) == (
            prop.blades, prop.rotation, prop.thickness_form, prop.meanline, prop.name)
        assert "[bem]" in toml_path.read_text()


def _scalar_simple(space, x):
    t = to_propeller(space, x).table
    return (jnp.sum(t.P_D * t.c_D) + jnp.sum(t.skew_deg * t.f_c)
            + jnp.sum(t.rake_D * t.t_D) + jnp.sum(t.c_D * t.t_D * t.P_D))


def _scalar_interpolated(space, x):
    """Through the pchip interpolation (tip transform for the zero-chord DTMB 4119 tip)."""
    prop = to_propeller(space, x)
    rq = jnp.linspace(float(prop.hub_radius_ratio), 0.99, 23)
    t = interpolate_fields(prop.table, rq, FIELDS,
                           zero_tip_chord=has_zero_tip_chord(space.base.table))
    return (jnp.sum(t["P_D"] * t["c_D"]) + jnp.sum(jnp.sin(jnp.radians(t["skew_deg"])) * t["f_c"])
            + jnp.sum(t["t_D"] * t["c_D"]) + jnp.sum(t["rake_D"]))


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("scalar", [_scalar_simple, _scalar_interpolated])
def test_grad_matches_central_differences_at_random_designs(case, scalar):
    """jax.grad vs central FD per variable at 2 seeded random admissible designs (and at x = 0
    for the direct scalar); forward mode (jacfwd) agrees with reverse (direct scalar).

    Step per variable: h = 1e-5 (upper - lower), i.e. 3e-6 P/D, 3e-4 deg, 4e-6 relative
    chord, 4e-7 f/c. ``_scalar_simple`` is quadratic in x (the map is linear), so central FD is
    exact up to rounding (~eps |f| / h ~ 1e-10 relative). Through pchip the FD truncation error
    (~h^2) was measured at 5e-8 for h = 1e-4 (upper - lower) and 5e-10 for h = 1e-5, hence 1e-5.
    Tolerance: 1e-8 relative to the largest gradient component (every component is compared
    against that scale).

    x = 0 (DTMB 4119's flat skew and rake columns) is checked through the whole solver in
    tests/test_design_gradients.py::test_gradient_at_the_base_design.
    """
    prop = _propeller(case)
    space = make_design_space(prop, FAMILIES)
    lo, hi = bounds(space)
    steps = 1e-5 * (hi - lo)
    f_batch = jax.jit(jax.vmap(lambda x: scalar(space, x)))
    g = jax.jit(jax.grad(lambda x: scalar(space, x)))
    g_fwd = (jax.jit(jax.jacfwd(lambda x: scalar(space, x))) if scalar is _scalar_simple
             else None)                       # (compile time; mode agreement checked once)
    designs = _random_designs(space, 2, seed=7)
    if scalar is _scalar_simple:
        designs.append(np.zeros(space.size))
    shifts = np.diag(steps)
    for x in designs:
        ad = np.asarray(g(jnp.asarray(x)))
        values = np.asarray(f_batch(jnp.asarray(np.concatenate([x + shifts, x - shifts]))))
        fd = (values[:space.size] - values[space.size:]) / (2.0 * steps)
        assert np.all(np.isfinite(ad))
        scale = np.max(np.abs(ad))
        assert scale > 0.0
        np.testing.assert_allclose(ad, fd, rtol=0.0, atol=1e-8 * scale)
        if g_fwd is not None:
            np.testing.assert_allclose(np.asarray(g_fwd(jnp.asarray(x))), ad, rtol=1e-12,
                                       atol=1e-14 * scale)


def test_gradients_finite_at_the_flat_zero_skew_rake_base():
    """DTMB 4119 has zero skew and rake (flat columns): the gradient through the pchip
    interpolation is finite there (no NaN from 0/0 in the harmonic-mean slopes)."""
    prop = _propeller("dtmb4119")
    space = make_design_space(prop, FAMILIES)
    g = np.asarray(jax.grad(lambda x: _scalar_interpolated(space, x))(design_vector(space)))
    assert np.all(np.isfinite(g)) and np.any(g != 0.0)


@pytest.mark.parametrize("case", CASES)
def test_station_offsets_stay_within_the_bounds(case):
    """Non-negative basis + partition of unity: every station offset lies in [lower, upper];
    at the corners x = lower / x = upper it equals the bound (to rounding)."""
    prop = _propeller(case)
    space = make_design_space(prop, FAMILIES)
    lo, hi = bounds(space)
    assert lo.shape == hi.shape == (space.size,)
    for (fam, _), a, b in zip(variable_labels(space), lo, hi, strict=True):
        assert (a, b) == DEFAULT_BOUNDS[fam]
    for x in [lo, hi, *_random_designs(space, 5, seed=3)]:
        check_design(space, x)
        for fam, s in station_offsets(space, x).items():
            lo_f, hi_f = DEFAULT_BOUNDS[fam]
            tol = 1e-14 * max(abs(lo_f), abs(hi_f))          # rounding of B a
            assert np.all(np.asarray(s) >= lo_f - tol) and np.all(np.asarray(s) <= hi_f + tol)
    corner = station_offsets(space, hi)
    for fam, s in corner.items():
        np.testing.assert_allclose(np.asarray(s), DEFAULT_BOUNDS[fam][1], rtol=1e-14)
    p_hi = to_propeller(space, hi).table
    np.testing.assert_allclose(np.asarray(p_hi.P_D), np.asarray(prop.table.P_D) + 0.15,
                               rtol=1e-14)
    np.testing.assert_allclose(np.asarray(p_hi.c_D), np.asarray(prop.table.c_D) * 1.2,
                               rtol=1e-14)


def test_zero_tip_chord_stays_exactly_zero():
    prop = _propeller("dtmb4119")
    assert has_zero_tip_chord(prop.table)
    space = make_design_space(prop, FAMILIES)
    lo, hi = bounds(space)
    for x in [lo, hi, *_random_designs(space, 3, seed=11)]:
        t = to_propeller(space, x).table
        assert float(t.c_D[-1]) == 0.0 and float(t.t_D[-1]) == 0.0
        assert has_zero_tip_chord(t)
        assert np.all(np.asarray(t.c_D[:-1]) > 0.0)
    grad_tip = jax.grad(lambda x: to_propeller(space, x).table.c_D[-1])(jnp.asarray(hi))
    assert np.all(np.asarray(grad_tip) == 0.0)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 8])
def test_bspline_basis_partition_of_unity_and_scipy(n):
    """Cox-de Boor basis: >= 0, sums to 1 on [hub, 1] (both ends included), equals
    scipy.interpolate.BSpline.design_matrix to 1e-14, interpolates the end control values."""
    knots, p = clamped_knots(n, 0.2, 1.0)
    assert p == min(3, n - 1)
    x = np.concatenate([[0.2, 1.0], np.linspace(0.2, 1.0, 101), np.sort(
        np.random.default_rng(0).uniform(0.2, 1.0, 50))])
    b = bspline_basis(knots, p, x)
    assert b.shape == (len(x), n)
    assert np.all(b >= 0.0)
    np.testing.assert_allclose(b.sum(axis=1), 1.0, rtol=0.0, atol=1e-14)
    ref = BSpline.design_matrix(x, knots, p).toarray()
    np.testing.assert_allclose(b, ref, rtol=0.0, atol=1e-14)
    if n > 1:
        assert b[0, 0] == 1.0 and b[1, -1] == 1.0


def test_flatten_unflatten_and_labels():
    prop = _propeller("hsp5")
    space = make_design_space(prop, ("skew", "pitch"), control_points={"skew": 6, "pitch": 3},
                              bounds={"skew": (-5.0, 10.0)})
    assert space.sizes == (6, 3) and space.degrees == (3, 2)
    labels = variable_labels(space)
    assert [f for f, _ in labels] == ["skew"] * 6 + ["pitch"] * 3
    radii = [r for _, r in labels]
    assert radii[0] == 0.15 and radii[5] == 1.0 and radii[6] == 0.15 and radii[8] == 1.0
    assert all(a < b for a, b in zip(radii[:5], radii[1:6], strict=True))
    lo, hi = bounds(space)
    assert list(lo[:6]) == [-5.0] * 6 and list(hi[6:]) == [0.15] * 3
    x = np.arange(9.0) / 100.0
    parts = unflatten(space, x)
    assert list(parts) == ["skew", "pitch"]
    assert _bits(flatten(space, parts)) == _bits(x)
    with pytest.raises(ValueError):
        flatten(space, {"skew": parts["skew"]})
    with pytest.raises(ValueError):
        unflatten(space, np.zeros(4))
    # families not in the space are untouched
    t = to_propeller(space, x).table
    assert _bits(t.c_D) == _bits(prop.table.c_D) and _bits(t.f_c) == _bits(prop.table.f_c)


def test_bad_designs_give_one_line_errors():
    prop = _propeller("dtmb4119")
    space = make_design_space(prop, ("pitch", "chord"))
    x = np.zeros(space.size)
    x[2] = 0.3                                    # pitch[2] above +0.15
    with pytest.raises(CaseError) as err:
        check_design(space, x)
    msg = str(err.value)
    assert "\n" not in msg and "pitch[2]" in msg and "-0.15 .. 0.15" in msg
    x = np.zeros(space.size)
    x[space.sizes[0] + 4] = -0.25                 # chord[4] below -0.2
    with pytest.raises(CaseError, match=r"chord\[4\].*out of bounds"):
        check_design(space, x)
    with pytest.raises(CaseError, match="not finite"):
        check_design(space, np.full(space.size, np.nan))
    with pytest.raises(CaseError, match="shape"):
        check_design(space, np.zeros(3))
    # within (wide) bounds but the pitch goes negative near the root
    wide = make_design_space(prop, ("pitch",), bounds={"pitch": (-2.0, 2.0)})
    x = np.zeros(wide.size)
    x[0] = -1.5
    with pytest.raises(CaseError) as err:
        check_design(wide, x)
    msg = str(err.value)
    assert "\n" not in msg and "pitch[0]" in msg and "P_D" in msg and "> 0" in msg


def test_bad_design_space_arguments():
    prop = _propeller("dtmb4119")
    with pytest.raises(CaseError, match="unknown family 'twist'"):
        make_design_space(prop, ("pitch", "twist"))
    with pytest.raises(CaseError, match="lower <= 0 <= upper"):
        make_design_space(prop, ("pitch",), bounds={"pitch": (0.1, 0.2)})
    with pytest.raises(CaseError, match="> -1"):
        make_design_space(prop, ("chord",), bounds={"chord": (-1.0, 0.2)})
    with pytest.raises(CaseError, match="control_points"):
        make_design_space(prop, ("pitch",), control_points=0)
    with pytest.raises(CaseError, match="not a design family"):
        make_design_space(prop, ("pitch",), bounds={"skew": (-1.0, 1.0)})


def test_offsets_at_any_radius_match_the_station_offsets():
    """offsets_at (B-spline at arbitrary radii) equals B a at the stations, is the bound at
    x = upper everywhere, and rejects radii outside [hub, 1]."""
    prop = _propeller("hsp5")
    space = make_design_space(prop, FAMILIES)
    x = _random_designs(space, 1, seed=5)[0]
    at_stations = offsets_at(space, x, np.asarray(prop.table.r_R))
    for fam, s in station_offsets(space, x).items():
        np.testing.assert_allclose(np.asarray(at_stations[fam]), np.asarray(s), rtol=0,
                                   atol=1e-15 * max(1.0, abs(DEFAULT_BOUNDS[fam][1])))
    r = np.linspace(0.15, 1.0, 41)
    _, hi = bounds(space)
    for fam, s in offsets_at(space, hi, r).items():
        np.testing.assert_allclose(np.asarray(s), DEFAULT_BOUNDS[fam][1], rtol=1e-14)
    with pytest.raises(ValueError):
        offsets_at(space, x, [0.1, 0.5])
