"""Water properties against the ITTC 2011 tables (7.5-02-01-03) at 15 C.

Reference values (ITTC 2011 fresh/sea water tables, 15 C, S = 35 g/kg for sea water):
fresh rho = 999.1026 kg/m3, nu = 1.1386e-6 m2/s; sea rho = 1025.9 kg/m3 (1025.97 from EOS-80),
nu = 1.1892e-6 m2/s; fresh-water vapour pressure 1705.8 Pa. Tolerances: density 0.1 kg/m3
(the sea-water table value is quoted to 0.1), viscosity 3e-4 relative (the Sharqawy 2010 fits
are within +-0.05 % of IAPWS 2008, the ITTC tables print 5 digits), vapour pressure 5e-4.
"""

import jax
import numpy as np
import pytest

from diffprop.fluid import water_properties
from diffprop.fluid.water import pure_water_density, sea_water_density


def test_fresh_water_15C_matches_ittc_table():
    w = water_properties("fresh", 15.0)
    assert abs(float(w.density_kg_m3) - 999.1026) < 0.01
    assert float(w.kinematic_viscosity_m2_s) == pytest.approx(1.1386e-6, rel=3e-4)
    assert float(w.vapour_pressure_Pa) == pytest.approx(1705.8, rel=5e-4)
    assert float(w.salinity_g_kg) == 0.0


def test_sea_water_15C_matches_ittc_table():
    w = water_properties("sea", 15.0)
    assert abs(float(w.density_kg_m3) - 1025.9) < 0.1
    # EOS-80 hand evaluation: 999.1026 + 27.2241 - 0.9448 + 0.5918 = 1025.974
    assert float(w.density_kg_m3) == pytest.approx(1025.974, abs=2e-3)
    assert float(w.kinematic_viscosity_m2_s) == pytest.approx(1.1892e-6, rel=3e-4)
    ratio = float(w.vapour_pressure_Pa) / float(water_properties("fresh", 15.0).vapour_pressure_Pa)
    assert ratio == pytest.approx(1.0 / (1.0 + 0.57357 * 35.0 / 965.0), rel=1e-12)


def test_sea_water_at_zero_salinity_is_fresh_water():
    t = np.linspace(0.0, 40.0, 9)
    assert np.allclose(np.asarray(sea_water_density(t, 0.0)), np.asarray(pure_water_density(t)),
                       rtol=0, atol=1e-12)


def test_density_maximum_near_4C_and_viscosity_falls_with_temperature():
    d_rho = jax.grad(lambda t: water_properties("fresh", t).density_kg_m3)
    assert float(d_rho(3.0)) > 0.0 > float(d_rho(5.0))
    temps = (0.0, 10.0, 20.0, 30.0)
    nu = [float(water_properties("sea", t).kinematic_viscosity_m2_s) for t in temps]
    assert all(a > b for a, b in zip(nu, nu[1:], strict=False))


def test_temperature_gradients_match_central_differences():
    """AD vs central differences (step 1e-3 C; truncation ~1e-9 relative)."""
    for kind in ("fresh", "sea"):
        for field in ("density_kg_m3", "kinematic_viscosity_m2_s", "vapour_pressure_Pa"):
            def f(t, kind=kind, field=field):
                return getattr(water_properties(kind, t), field)
            g = float(jax.grad(f)(15.0))
            fd = (float(f(15.001)) - float(f(14.999))) / 0.002
            assert g == pytest.approx(fd, rel=1e-6)


def test_salinity_gradient_finite_at_zero():
    g = jax.grad(lambda s: sea_water_density(15.0, s))(0.0)
    assert np.isfinite(float(g))


def test_unknown_kind_rejected():
    with pytest.raises(ValueError):
        water_properties("brackish", 15.0)
