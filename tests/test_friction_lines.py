"""Strip friction lines of the viscous correction (diffprop.bem.forces.section_friction)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import diffprop  # noqa: F401  (float64)
from diffprop.bem.forces import ittc78_section_friction, section_friction
from diffprop.errors import CaseError
from diffprop.io.case import case_from_dict, load_case
from diffprop.io.openwater_case import load_openwater_case


def test_ittc78_model_line_values():
    """ITTC-1978 model-propeller section drag C_D = 2 (1 + 2 t/c)(0.044 Re^-1/6 - 5 Re^-2/3):
    at Re = 1e6 the bracket is 0.044/10 - 5/1e4 = 0.0039 exactly (per side), 17 % below the
    ITTC-57 line's 0.075/16 = 0.0046875; it stays below ITTC-57 over the model-test range
    1e5 .. 1e7 (checked at 9 points: a sign slip in either exponent would break this)."""
    assert float(ittc78_section_friction(1e6)) == pytest.approx(0.0039, rel=1e-12)
    tc = 0.05
    assert float(section_friction(1e6, tc, "ittc78")) == pytest.approx(0.0039 * 1.1, rel=1e-12)
    assert float(section_friction(1e6, tc, "ittc57")) == pytest.approx(
        0.075 / 16 * (1 + 2 * tc + 60 * tc**4), rel=1e-12)
    re = np.logspace(5, 7, 9)
    assert np.all(np.asarray(section_friction(re, tc, "ittc78"))
                  < np.asarray(section_friction(re, tc, "ittc57")))
    with pytest.raises(ValueError, match="friction line"):
        section_friction(1e6, tc, "blasius")


def test_ittc78_finite_with_finite_gradient_at_vanishing_reynolds_number():
    """A zero-chord tip strip can have Re -> 0 where the bracket would turn negative (below
    1.3e4): the value stays positive and finite, its derivative finite (held at 2e4), and
    above 2e4 the derivative is the formula's own (central difference, rel. 1e-6)."""
    for re in (0.0, 1e2, 1.5e4):
        v, g = jax.value_and_grad(lambda r: section_friction(r, 0.0, "ittc78"))(jnp.asarray(re))
        assert np.isfinite(float(v)) and float(v) > 0 and np.isfinite(float(g))
    re, h = 3e5, 1.0
    g = jax.grad(lambda r: ittc78_section_friction(r))(jnp.asarray(re))
    fd = (ittc78_section_friction(re + h) - ittc78_section_friction(re - h)) / (2 * h)
    assert float(g) == pytest.approx(float(fd), rel=1e-6)


def _case(tmp_path, line):
    data = dict(load_case("dtmb4119").data)
    data["conditions"] = {"openwater": {"reynolds_07R": 1e6, "friction_line": line}}
    return case_from_dict(data, tmp_path / "test.toml")


def test_case_key_friction_line(tmp_path):
    """[conditions.openwater] friction_line reaches the conditions; the default is ITTC-57;
    a bad value is a one-line CaseError naming the file and the key."""
    assert load_openwater_case(load_case("dtmb4119")).conditions.friction_line == "ittc57"
    assert load_openwater_case(_case(tmp_path, "ittc78")).conditions.friction_line == "ittc78"
    with pytest.raises(CaseError, match=r"test\.toml.*friction_line") as err:
        load_openwater_case(_case(tmp_path, "laminar"))
    assert "\n" not in str(err.value)
