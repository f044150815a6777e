"""HSP-5 (hub 0.2) code-to-code twins of PROPAN's runs (issue 30): the rigid geometric-pitch
wake, the cases' geometry conventions, and (slow) the comparison with PROPAN.

Reference: shared/reference/data/hsp5_propan_codetocode.csv (its header gives the geometry
conventions and PROPAN's settings). Cases: tests/data/hsp5_codetocode/.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

import diffprop  # noqa: F401  (float64)
from diffprop.bem import openwater as ow
from diffprop.errors import CaseError
from diffprop.geometry import blade as blade_mod
from diffprop.geometry.mesh import MeshOptions
from diffprop.geometry.radial import interpolate_table
from diffprop.io.case import load_case
from diffprop.io.openwater_case import load_openwater_case
from diffprop.io.propeller import load_propeller

CASES = Path(__file__).parent / "data" / "hsp5_codetocode"
PROPAN_CSV = (Path(__file__).resolve().parents[2] / "shared" / "reference" / "data"
              / "hsp5_propan_codetocode.csv")
VARIANTS = ("as_given", "zero_skew", "zero_rake", "no_skew_induced_rake")
SMALL = MeshOptions(chordwise_panels=8, radial_panels=8)


def _case(variant):
    return load_case(str(CASES / f"hsp5_h20_{variant}.toml"))


def _stations():
    """r/R, P/D, skew (rad) of the original hsp5 table (the twins' source)."""
    rows = [r for r in csv.DictReader(
        line for line in open(CASES / "hsp5_h20.csv") if not line.startswith("#"))]
    col = lambda k: np.array([float(r[k]) for r in rows])
    return col("r_R"), col("P_D"), np.radians(col("skew_deg"))


def header_mid_chord_x_D(variant, r_R, P_D, skew_rad):
    """The CSV header's mid-chord axial position x_m / D (positive aft):
    as_given: (r/R - 0.20) tan(5 deg) / 2 + skew_rad (P/D) / (2 pi);
    zero_skew: the generator-line rake alone (skew 0); zero_rake: the skew-induced rake alone;
    no_skew_induced_rake: the generator-line rake alone with the skew kept."""
    generator = (r_R - 0.20) * math.tan(math.radians(5.0)) / 2.0
    induced = skew_rad * P_D / (2.0 * math.pi)
    return {"as_given": generator + induced, "zero_skew": generator,
            "zero_rake": induced, "no_skew_induced_rake": generator}[variant]


def test_case_settings_parse():
    """The twins carry PROPAN's solver settings: rigid geometric wake, constant C_D = 0.008,
    pressure Kutta, hub 0.2, smooth blade."""
    for variant in VARIANTS:
        owc = load_openwater_case(_case(variant))
        assert owc.settings.wake_pitch == "geometric"
        assert owc.settings.kutta == "pressure"
        assert owc.conditions.friction_line == "constant"
        assert owc.conditions.section_drag == pytest.approx(0.008, rel=0, abs=0)
        prop = load_propeller(_case(variant))
        assert float(prop.hub_radius_ratio) == 0.2
        assert float(prop.blade_roughness_m) == 0.0


def test_unknown_wake_pitch_is_a_case_error(tmp_path):
    """``[bem] wake_pitch`` outside aligned | undisturbed | geometric: a one-line CaseError
    naming the key."""
    text = (CASES / "hsp5_h20_as_given.toml").read_text().replace(
        'wake_pitch = "geometric"', 'wake_pitch = "rigid"')
    (tmp_path / "hsp5_h20.csv").write_text((CASES / "hsp5_h20.csv").read_text())
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(CaseError, match="wake_pitch"):
        load_openwater_case(load_case(str(tmp_path / "bad.toml")))


@pytest.mark.parametrize("variant", VARIANTS)
def test_mid_chord_placement_matches_propan_header(variant):
    """At the table's stations the blade's mid-chord (the mean of its LE and TE nodes; x is
    linear in the chordwise offset, and camber and the closed TE give eta = 0 at both ends)
    lies at the header's x_m / D to 1e-12, at the skew angle theta_m = theta_s, and the
    finite tip chord c/D = 0.0238 is kept (no zero-chord tip)."""
    prop = load_propeller(_case(variant))
    r_R, P_D, skew = _stations()
    if variant == "zero_skew":
        skew = 0.0 * skew
    nodes = np.asarray(blade_mod.blade_nodes(prop, r_R, np.linspace(0.0, 1.0, 9),
                                             zero_tip_chord=False))
    nc = (nodes.shape[0] - 1) // 2
    le, te = nodes[nc], nodes[0]
    d = float(prop.diameter_m)
    x_mid_D = 0.5 * (le[:, 0] + te[:, 0]) / d
    np.testing.assert_allclose(x_mid_D, header_mid_chord_x_D(variant, r_R, P_D, skew),
                               rtol=0, atol=1e-12)
    theta = lambda p: np.arctan2(p[:, 2], p[:, 1])          # right-handed: z = r sin(theta)
    np.testing.assert_allclose(0.5 * (theta(le) + theta(te)), skew, rtol=0, atol=1e-12)
    r_tip = 0.5 * d
    unrolled = np.hypot(le[-1, 0] - te[-1, 0], r_tip * (theta(le)[-1] - theta(te)[-1]))
    chord_tip_D = unrolled / d                      # the chord on the unrolled cylinder
    assert chord_tip_D == pytest.approx(0.0238, rel=1e-12)


def test_geometric_wake_pitch_is_the_blade_pitch():
    """``wake_pitch = "geometric"``: the sheet's pitch is P(r) of the blade at every TE node
    radius and every J (near = ultimate), and the built sheet is that helix: for each strip
    edge 2 pi dx / d theta along the sheet equals P(r) (no contraction, no floor)."""
    prop = load_propeller(_case("as_given"))
    model = ow.prepare(prop, SMALL, assemble=False)
    settings = ow.SolverSettings(wake_pitch="geometric")
    r_R = np.asarray(model.mesh.node_r_m) / float(model.mesh.radius_m)
    p_blade = np.asarray(interpolate_table(prop.table, r_R, hub_radius_ratio=0.2,
                                           zero_tip_chord=False).P_D) * float(prop.diameter_m)
    low = np.asarray(ow.fixed_wake_pitch(model, 0.3, settings))
    high = np.asarray(ow.fixed_wake_pitch(model, 0.9, settings))
    np.testing.assert_array_equal(low, high)
    np.testing.assert_allclose(low, np.stack([p_blade, p_blade]), rtol=1e-13)
    undisturbed = np.asarray(ow.fixed_wake_pitch(model, 0.9, ow.SolverSettings(
        wake_pitch="undisturbed")))
    assert np.max(np.abs(undisturbed - low)) > 0.1 * float(prop.diameter_m)   # a real switch
    sheet = np.asarray(ow.wake_nodes_for(model, low))
    theta = np.unwrap(np.arctan2(sheet[..., 2], sheet[..., 1]), axis=0)
    pitch_sheet = 2.0 * np.pi * np.diff(sheet[..., 0], axis=0) / np.diff(theta, axis=0)
    np.testing.assert_allclose(pitch_sheet, np.broadcast_to(p_blade, pitch_sheet.shape),
                               rtol=1e-9)


def _propan(variant, j):
    rows = csv.DictReader(line for line in open(PROPAN_CSV) if not line.startswith("#"))
    for r in rows:
        if r["case"] == variant and float(r["J"]) == j:
            return float(r["KT"]), float(r["10KQ"]) / 10.0
    raise KeyError((variant, j))


@pytest.mark.slow
def test_skew_effect_matches_propan_at_codetocode_settings():
    """PROPAN's problem (the twins' settings, design mesh) at J = 0.5: KT and KQ of the
    skewed and unskewed blades within 4 % of PROPAN's and the relative skew effect
    (KT_unskewed / KT_skewed - 1) within 2 percentage points of PROPAN's -12.1 %.

    Tolerances: issue 30's goal is 2 % and 2 points; the design mesh (20 x 24 against
    PROPAN's 40 x 40) and the remaining differences of the two codes (diffprop closes the
    trailing edge, PROPAN keeps 0.0666 t_max; hub shapes) give up to about 3 % on KT at the
    design mesh (benchmarks/studies/skew_decomposition.py, docs/validation.md "Skewed
    blades: code to code with PROPAN"), and a solver change that reintroduces the aligned
    wake's skew bias moves the skew effect by about 3 points."""
    j = 0.5
    kt = {}
    for variant in ("as_given", "zero_skew"):
        case = _case(variant)
        prop, owc = load_propeller(case), load_openwater_case(case)
        curve = ow.open_water(prop, [j], conditions=owc.conditions, settings=owc.settings,
                              mesh_options=MeshOptions())
        assert bool(curve.kutta_converged[0])
        kt_ref, kq_ref = _propan(variant, j)
        kt[variant] = float(curve.thrust_coefficient[0])
        assert kt[variant] == pytest.approx(kt_ref, rel=0.04)
        assert float(curve.torque_coefficient[0]) == pytest.approx(kq_ref, rel=0.04)
    effect = kt["zero_skew"] / kt["as_given"] - 1.0
    propan = _propan("zero_skew", j)[0] / _propan("as_given", j)[0] - 1.0
    assert abs(effect - propan) < 0.02
