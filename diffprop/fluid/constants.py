"""Physical constants and unit conversions used across the chain (SI)."""

GRAVITY_M_S2 = 9.80665          # standard gravity (CGPM 1901)
KNOT_M_S = 1852.0 / 3600.0      # one international knot in m/s (exact)
STANDARD_ATMOSPHERE_PA = 101325.0
