"""The named meshes ``design`` and ``verify``: the preset table, ``[mesh] preset``, ``--mesh``
and its precedence over the case, one-line errors, and (slow) the 1 % criterion of ``verify``."""

import sys
import types

import numpy as np
import pytest

from diffprop.cli import main
from diffprop.errors import CaseError
from diffprop.geometry.mesh import MeshOptions
from diffprop.io.case import case_from_dict
from diffprop.io.mesh_case import (
    DEFAULT_MESH_PRESET,
    MESH_PRESETS,
    mesh_label,
    mesh_options,
    parse_mesh_argument,
)


def _counts(opts):
    return opts.chordwise_panels, opts.radial_panels


def test_preset_table_design_is_the_default_and_verify_is_30_by_24():
    """The issue's two meshes: design = 20 x 24 (also MeshOptions()'s counts, so the Python
    API's default and the command's agree), verify = 30 x 24."""
    assert set(MESH_PRESETS) == {"design", "verify"} and DEFAULT_MESH_PRESET == "design"
    assert MESH_PRESETS["design"][:2] == (20, 24) == _counts(MeshOptions())
    assert MESH_PRESETS["verify"][:2] == (30, 24)
    assert all(p.description and "\n" not in p.description for p in MESH_PRESETS.values())
    assert _counts(mesh_options(None)) == (20, 24)
    assert _counts(mesh_options(None, mesh="verify")) == (30, 24)
    assert _counts(mesh_options(None, mesh="12,8")) == (12, 8)
    assert _counts(mesh_options(None, mesh=(12, 8))) == (12, 8)
    assert mesh_label(mesh_options(None, mesh="verify")) == "verify (30 x 24)"
    assert mesh_label(mesh_options(None, mesh=(12, 8))) == "12 x 8"


def test_case_preset_and_precedence_of_the_command_line():
    """[mesh] preset sets only the counts (other keys keep their values); the command line's
    mesh (a preset or NC,MC) wins over the case's preset and over its panels."""
    case = case_from_dict({"mesh": {"preset": "verify", "wake_panels": 50}}, "c.toml")
    opts = mesh_options(case)
    assert _counts(opts) == (30, 24) and opts.wake_panels == 50
    assert _counts(mesh_options(case, mesh="design")) == (20, 24)
    assert _counts(mesh_options(case, mesh="10,6")) == (10, 6)
    by_panels = case_from_dict({"mesh": {"panels": [16, 12]}}, "c.toml")
    assert _counts(mesh_options(by_panels)) == (16, 12)
    assert _counts(mesh_options(by_panels, mesh="verify")) == (30, 24)
    assert _counts(mesh_options(by_panels, panels=(8, 6))) == (8, 6)     # the older keyword


@pytest.mark.parametrize("table, message", [
    ({"preset": "fine"}, "c.toml: mesh.preset = 'fine' must be one of 'design', 'verify'"),
    ({"preset": 30}, "mesh.preset = 30 must be one of"),
    ({"preset": "verify", "panels": [30, 24]}, "mesh.preset = 'verify' and panels both set"),
])
def test_bad_case_preset_is_a_one_line_error(table, message):
    with pytest.raises(CaseError) as err:
        mesh_options(case_from_dict({"mesh": table}, "c.toml"))
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("text", ["fine", "30", "30,24,2", "0,5", "30,x", "401,24", ""])
def test_bad_mesh_argument_is_a_one_line_error(text):
    with pytest.raises(CaseError) as err:
        parse_mesh_argument(text)
    msg = str(err.value)
    assert msg.startswith(f"--mesh {text!r} must be a named mesh (design or verify)")
    assert "1 .. 400" in msg and "\n" not in msg


def test_parse_mesh_argument():
    assert parse_mesh_argument("verify") == "verify"
    assert parse_mesh_argument(" design ") == "design"
    assert parse_mesh_argument("30, 24") == (30, 24)


@pytest.fixture
def evaluations(monkeypatch):
    """A stand-in for diffprop.design.evaluate that records the mesh it was given (no solve)."""
    recorded = []

    def open_water_sensitivities(space, x, advance_ratio, *, mesh_options, conditions,
                                 settings):
        recorded.append(mesh_options)
        zero = np.zeros(space.size)
        return {"KT": 0.2, "KQ": 0.03, "eta": 0.6, "dKT": zero, "dKQ": zero, "deta": zero,
                "kutta_converged": True, "wake_converged": True}

    module = types.ModuleType("diffprop.design.evaluate")
    module.open_water_sensitivities = open_water_sensitivities
    monkeypatch.setitem(sys.modules, "diffprop.design.evaluate", module)
    return recorded


@pytest.mark.parametrize("flags, counts", [
    (["--mesh", "verify"], (30, 24)),
    (["--mesh", "design"], (20, 24)),
    (["--mesh", "9,7"], (9, 7)),
    (["--panels", "9,7"], (9, 7)),                 # the deprecated alias
    ([], (20, 24)),                                # dtmb4119.toml: panels = [20, 24]
])
def test_mesh_flag_reaches_the_solver(evaluations, tmp_path, capsys, flags, counts):
    """`diffprop sensitivity` hands the chosen mesh to the evaluation and names it."""
    assert main(["sensitivity", "--case", "dtmb4119", "--J", "0.6", "--families", "pitch",
                 "--out", str(tmp_path / "s"), *flags]) == 0
    assert [_counts(o) for o in evaluations] == [counts]
    captured = capsys.readouterr()
    assert mesh_label(evaluations[0]) in captured.out
    assert ("--panels is deprecated" in captured.err) == ("--panels" in flags)


@pytest.mark.parametrize("command", ["geometry", "openwater", "sensitivity"])
@pytest.mark.parametrize("flags, message", [
    (["--mesh", "fine"], "--mesh 'fine' must be a named mesh (design or verify)"),
    (["--mesh", "0,5"], "--mesh '0,5' must be a named mesh"),
    (["--mesh", "verify", "--panels", "8,6"], "--mesh and --panels both set the mesh"),
])
def test_bad_mesh_flag_is_a_one_line_error(evaluations, tmp_path, capsys, command, flags,
                                           message):
    """Every command that builds a mesh takes --mesh and rejects a bad one in one line, before
    anything is written or solved."""
    out = tmp_path / "o"
    extra = ["--J", "0.6"] if command != "geometry" else []
    assert main([command, "--case", "dtmb4119", "--out", str(out), *extra, *flags]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists() and evaluations == []


@pytest.mark.slow
def test_verify_mesh_meets_the_one_percent_criterion():
    """The ``verify`` mesh (30 x 24) against a mesh twice as fine each way (60 x 48): DTMB 4119
    (the built-in case, its solver settings and friction line), KT and KQ at J = 0.5 and
    0.833 each within 1 %. The tolerance is issue 27's definition of ``verify`` (ruling 3):
    the coarsest mesh whose forces change by less than 1 % when both panel counts double.
    About 5 minutes on 2 cores (60 x 48 has 6 416 key panels)."""
    from diffprop.bem import openwater as ow
    from diffprop.io.case import load_case
    from diffprop.io.openwater_case import load_openwater_case
    from diffprop.io.propeller import load_propeller

    case = load_case("dtmb4119")
    propeller = load_propeller(case)
    owc = load_openwater_case(case)
    coarse = mesh_options(case, mesh="verify")
    nc, mc = _counts(coarse)
    fine = coarse.replace(chordwise_panels=2 * nc, radial_panels=2 * mc)
    js = (0.5, 0.833)
    curves = [ow.open_water(propeller, js, conditions=owc.conditions, settings=owc.settings,
                            model=ow.prepare(propeller, opts)) for opts in (coarse, fine)]
    for j, p_coarse, p_fine in zip(js, curves[0].points, curves[1].points, strict=True):
        for p in (p_coarse, p_fine):
            assert bool(p.flow.kutta_converged) and bool(p.wake_converged), j
        for name in ("thrust_coefficient", "torque_coefficient"):
            a, b = float(getattr(p_coarse.forces, name)), float(getattr(p_fine.forces, name))
            print(f"J = {j}: {name} {nc}x{mc} {a:.6f}, {2 * nc}x{2 * mc} {b:.6f}, "
                  f"change {100 * (a / b - 1):+.3f} % ({owc.conditions.friction_line})")
            assert abs(a / b - 1.0) < 0.01, (j, name, a, b)
