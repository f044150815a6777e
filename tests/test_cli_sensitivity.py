"""``diffprop sensitivity``: CSV contract, plot, no overwrite, one-line errors.

The BEM evaluation is replaced by a stand-in with the exact signature of
``diffprop.design.evaluate.open_water_sensitivities`` (placed in ``sys.modules`` for the test
only), so these tests check the command, not the solver: its "KT, KQ, eta" are smooth
functions of the designed blade table and their jax.grad.
"""

import csv
import sys
import types

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from diffprop.cli import main
from diffprop.design.parameterisation import to_propeller, variable_labels

COLUMNS = ["family", "r_R", "dKT", "dKQ", "deta"]


def _fake_scalars(space, x, advance_ratio):
    t = to_propeller(space, x).table
    kt = 0.1 * jnp.sum(t.P_D * t.c_D) - 0.05 * advance_ratio + 1e-3 * jnp.sum(t.skew_deg * t.c_D)
    kq = 0.01 * jnp.sum(t.P_D**2 * t.c_D) + jnp.sum(t.f_c * t.c_D)
    return jnp.stack([kt, kq, advance_ratio * kt / (2.0 * jnp.pi * kq)])


@pytest.fixture
def calls(monkeypatch):
    """Install the stand-in evaluator; returns the list of recorded calls."""
    recorded = []

    def open_water_sensitivities(space, x, advance_ratio, *, mesh_options, conditions,
                                 settings):
        recorded.append(dict(space=space, x=np.asarray(x), J=advance_ratio,
                             mesh_options=mesh_options, conditions=conditions,
                             settings=settings))
        values = _fake_scalars(space, x, advance_ratio)
        jac = jax.jacrev(_fake_scalars, argnums=1)(space, x, advance_ratio)
        return {"KT": float(values[0]), "KQ": float(values[1]), "eta": float(values[2]),
                "dKT": np.asarray(jac[0]), "dKQ": np.asarray(jac[1]),
                "deta": np.asarray(jac[2]), "kutta_converged": True, "wake_converged": False}

    module = types.ModuleType("diffprop.design.evaluate")
    module.open_water_sensitivities = open_water_sensitivities
    monkeypatch.setitem(sys.modules, "diffprop.design.evaluate", module)
    return recorded


def _read(path):
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        return header, [dict(zip(header, r, strict=True)) for r in reader]


def test_single_J_writes_exact_columns_plot_and_table(calls, tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["sensitivity", "--case", "dtmb4119", "--J", "0.6", "--mesh", "8,6",
                 "--out", str(out)]) == 0
    header, rows = _read(out / "sensitivity.csv")
    assert header == COLUMNS
    assert len(calls) == 1
    call = calls[0]
    space = call["space"]
    assert call["J"] == 0.6 and not np.any(call["x"])          # the base design x0 = 0
    assert (call["mesh_options"].chordwise_panels, call["mesh_options"].radial_panels) == (8, 6)
    assert call["settings"].kutta in ("pressure", "linear")
    assert space.families == ("pitch", "skew", "chord", "camber") and space.size == 20
    labels = variable_labels(space)
    assert len(rows) == len(labels)
    expected = jax.jacrev(_fake_scalars, argnums=1)(space, jnp.zeros(space.size), 0.6)
    for k, (row, (family, r)) in enumerate(zip(rows, labels, strict=True)):
        assert row["family"] == family
        assert float(row["r_R"]) == pytest.approx(r, rel=1e-9)
        for i, key in enumerate(("dKT", "dKQ", "deta")):
            assert float(row[key]) == pytest.approx(float(expected[i][k]), rel=1e-9, abs=1e-300)
    assert any(float(r["dKT"]) != 0.0 for r in rows if r["family"] == "pitch")
    assert (out / "sensitivity.png").stat().st_size > 10_000
    text = capsys.readouterr().out
    assert "KT =" in text and "kutta_converged = True" in text
    assert "wake_converged = False" in text and "warning" in text
    assert "per P/D" in text and "per deg" in text


def test_several_J_add_a_leading_J_column(calls, tmp_path):
    out = tmp_path / "s"
    assert main(["sensitivity", "--case", "dtmb4119", "--J", "0.5,0.8", "--families",
                 "pitch,skew", "--control-points", "4", "--out", str(out)]) == 0
    header, rows = _read(out / "sensitivity.csv")
    assert header == ["J", *COLUMNS]
    assert [c["J"] for c in calls] == [0.5, 0.8]
    assert len(rows) == 2 * 8
    assert [float(r["J"]) for r in rows] == [0.5] * 8 + [0.8] * 8
    assert {r["family"] for r in rows} == {"pitch", "skew"}


def test_refuses_to_overwrite_without_force(calls, tmp_path, capsys):
    out = tmp_path / "s"
    args = ["sensitivity", "--case", "dtmb4119", "--J", "0.6", "--families", "pitch",
            "--out", str(out)]
    assert main(args) == 0
    first = (out / "sensitivity.csv").read_text()
    capsys.readouterr()
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "--force" in err and "sensitivity" in err and err.count("\n") == 1
    assert len(calls) == 1                              # refused before any evaluation
    assert main([*args, "--force"]) == 0
    assert (out / "sensitivity.csv").read_text() == first


@pytest.mark.parametrize("extra, message", [
    (["--J", "4"], "--J 4 is out of range"),
    (["--J", "0.6", "--families", "pitch,twist"], "unknown family 'twist'"),
    (["--J", "0.6", "--panels", "8"], "--panels"),
    (["--J", "0.6", "--mesh", "8"], "--mesh '8' must be a named mesh"),
    (["--J", "0.6", "--control-points", "0"], "control_points"),
])
def test_bad_arguments_give_one_line_errors(calls, tmp_path, capsys, extra, message):
    out = tmp_path / "s"
    assert main(["sensitivity", "--case", "dtmb4119", "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert calls == [] and not (out / "sensitivity.csv").exists()


def test_missing_evaluator_is_a_one_line_error(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "diffprop.design.evaluate", None)   # import fails
    out = tmp_path / "s"
    assert main(["sensitivity", "--case", "dtmb4119", "--J", "0.6", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "diffprop.design.evaluate" in err and err.count("\n") == 1
    assert not out.exists()
