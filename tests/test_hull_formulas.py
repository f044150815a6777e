"""ITTC-57 friction line, Hoerner form factors, appendage drag: hand values."""

import jax.numpy as jnp
import pytest

from diffprop.hull import appendages
from diffprop.hull.appendages import appendage_drag_area, appendage_wetted_area
from diffprop.hull.form_factor import hoerner_body_form_factor, hoerner_foil_form_factor
from diffprop.hull.friction import froude_number, ittc57_friction_coefficient, reynolds_number


def test_ittc57_hand_values():
    # CF = 0.075 / (log10 Rn - 2)^2: Rn = 1e7 -> 0.075/25, Rn = 1e8 -> 0.075/36
    assert float(ittc57_friction_coefficient(1e7)) == pytest.approx(0.003, rel=1e-14)
    assert float(ittc57_friction_coefficient(1e8)) == pytest.approx(0.075 / 36.0, rel=1e-14)
    assert float(ittc57_friction_coefficient(1e9)) == pytest.approx(0.075 / 49.0, rel=1e-14)


def test_similarity_numbers():
    assert float(reynolds_number(2.0, 5.0, 1e-6)) == pytest.approx(1e7)
    # the paper's Table 2: Fn = 0.283359 at 8 kn; with L = 21.5 m and g = 9.80665: 0.28343
    assert float(froude_number(8 * 1852 / 3600, 21.5)) == pytest.approx(0.28343, abs=1e-5)


def test_hoerner_body_form_factor_at_L_D_6_14():
    # D/L = 1/6.14 = 0.162866; 1.5 * 0.162866^1.5 = 0.098592; 7 * 0.162866^3 = 0.030241
    assert float(hoerner_body_form_factor(6.14, 1.0)) == pytest.approx(0.128833, abs=2e-6)
    assert float(hoerner_body_form_factor(21.5, 3.5)) == pytest.approx(
        1.5 * (3.5 / 21.5) ** 1.5 + 7 * (3.5 / 21.5) ** 3, rel=1e-14)


def test_hoerner_foil_form_factor_naca0010():
    # 2 * 0.1 + 60 * 0.1^4 = 0.206
    assert float(hoerner_foil_form_factor(0.10)) == pytest.approx(0.206, rel=1e-14)


def test_appendage_drag_area_by_hand():
    app = appendages([dict(name="planes", kind="hydroplane", count=4, chord_m=1.0,
                           planform_area_m2=1.125, thickness_chord_ratio=0.10,
                           form_factor="hoerner"),
                      dict(name="sail", kind="sail", count=1, chord_m=2.0,
                           planform_area_m2=3.0, thickness_chord_ratio=0.2, form_factor=0.3)])
    s = appendage_wetted_area(app)
    assert float(s[0]) == pytest.approx(1.125 * (1.977 + 0.052))
    v, nu = 4.0, 1.0e-6     # chord Rn 4e6 and 8e6
    cf1 = 0.075 / (jnp.log10(4e6) - 2.0) ** 2
    cf2 = 0.075 / (jnp.log10(8e6) - 2.0) ** 2
    expect = 4 * float(s[0]) * cf1 * 1.206 + float(s[1]) * cf2 * 1.3
    assert float(appendage_drag_area(app, v, nu)) == pytest.approx(float(expect), rel=1e-12)
    assert float(appendage_drag_area(None, v, nu)) == 0.0
