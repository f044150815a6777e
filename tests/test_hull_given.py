"""Given curves: exact at table points, monotone PCHIP between, never extrapolated."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from diffprop.errors import CaseError
from diffprop.hull.given import check_within, evaluate, given_curve
from diffprop.io.case import builtin_case_path
from diffprop.io.tables import read_table


def _uv_table(condition):
    path = builtin_case_path("uv120").parent / f"uv_resistance_{condition}.csv"
    cols, _ = read_table(path, required=("V_kn", "RT_kN"))
    return cols["V_kn"], cols["RT_kN"]


@pytest.mark.parametrize("condition", ["submerged", "surface"])
def test_paper_tables_reproduced_exactly_at_table_points(condition):
    v, rt = _uv_table(condition)
    curve = given_curve(v, rt)
    assert np.array_equal(np.asarray(evaluate(curve, v)), rt)


def test_matches_scipy_pchip_and_is_monotone():
    """Same Fritsch-Butland slopes as SciPy: agreement to 1e-12 on random data."""
    rng = np.random.default_rng(7)
    x = np.sort(rng.uniform(0.0, 10.0, 12))
    y = np.cumsum(rng.uniform(0.0, 2.0, 12))           # monotone data
    curve = given_curve(x, y)
    xq = np.linspace(x[0], x[-1], 2001)
    yq = np.asarray(evaluate(curve, xq))
    assert np.allclose(yq, PchipInterpolator(x, y)(xq), rtol=0, atol=1e-12)
    assert np.all(np.diff(yq) >= -1e-12)


def test_outside_the_table_is_an_error_or_nan_never_extrapolated():
    v, rt = _uv_table("submerged")
    curve = given_curve(v, rt, x_label="V_kn", source="uv_resistance_submerged.csv")
    with pytest.raises(CaseError, match="never extrapolated") as exc:
        check_within(curve, [5.0, 10.5])
    assert "\n" not in str(exc.value) and "10.5" in str(exc.value)
    assert np.isnan(float(jax.jit(lambda q: evaluate(curve, q))(10.5)))
    assert np.isnan(float(evaluate(curve, 0.4)))


def test_gradient_between_points_matches_differences():
    v, rt = _uv_table("surface")
    curve = given_curve(v, rt)
    g = float(jax.grad(lambda q: evaluate(curve, q))(7.3))
    fd = (float(evaluate(curve, 7.3 + 1e-6)) - float(evaluate(curve, 7.3 - 1e-6))) / 2e-6
    assert g == pytest.approx(fd, rel=1e-6)


def test_bad_tables_rejected():
    with pytest.raises(CaseError, match="increase strictly"):
        given_curve([1.0, 2.0, 2.0], [1.0, 2.0, 3.0])
    with pytest.raises(CaseError, match="at least 2"):
        given_curve([1.0], [1.0])
    with pytest.raises(CaseError, match="not finite"):
        given_curve([1.0, 2.0], [1.0, jnp.nan])
