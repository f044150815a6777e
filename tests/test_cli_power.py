"""``diffprop power``: the exact columns of power.csv, the refusal to overwrite, and the
powering identities on a real row in a uniform inflow (where the behind-hull solve is open
water: eta_R = 1, J_T = J).

One run (module fixture) of a reduced uv120: the submerged condition only, the uniform wake,
HSP-5 on an 8 x 8 blade mesh with a short wake and a coarse hub, one speed (8 kn).
"""

from __future__ import annotations

import csv
import shutil
from importlib import resources
from pathlib import Path

import pytest

from diffprop.cli import main
from diffprop.cli.power import COLUMNS, DETAIL_COLUMNS

SMALL_MESH = """[mesh]
panels = [8, 8]
hub_panels = [4, 4, 4]
wake_panels = 16
wake_length_D = 2.0
"""


def _small_case(folder: Path) -> Path:
    cases = resources.files("diffprop.cases")
    text = (cases / "uv120.toml").read_text()
    start = text.index("[conditions.surface]")
    end = text.index("# ---- powering")
    text = text[:start] + text[end:]
    text = text.replace('model = "cruciform"', 'model = "uniform"')
    text = text[:text.index("[mesh]")] + SMALL_MESH
    for name in ("uv_resistance_submerged.csv", "hsp5.csv"):
        shutil.copy(cases / name, folder / name)
    path = folder / "uv_small.toml"
    path.write_text(text)
    return path


def _read(path: Path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], [dict(zip(rows[0], r, strict=True)) for r in rows[1:]]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("power")
    case = _small_case(folder)
    out = folder / "out"
    rc = main(["power", "--case", str(case), "--speeds", "8", "--out", str(out),
               "--compile-cache", "off"])
    return rc, case, out


def test_power_csv_has_exactly_the_issue_columns(run):
    rc, _, out = run
    assert rc == 0
    header, rows = _read(out / "power.csv")
    assert header == COLUMNS
    assert header == ("condition,V_kn,source,RT_kN,T_kN,Q_kNm,rpm,J,KT,KQ,eta_O,eta_R,eta_B,"
                      "eta_H,eta_D,PE_kW,PD_kW,PB_kW,sigma_min_margin").split(",")
    assert [(r["condition"], float(r["V_kn"]), r["source"]) for r in rows] == [
        ("submerged", 8.0, "given")]
    assert (out / "power.png").stat().st_size > 0
    header, _ = _read(out / "power_details.csv")
    assert header == DETAIL_COLUMNS


def test_uniform_inflow_row_meets_the_root_and_the_identities(run):
    """The root meets |T - RT/(1 - t)| / T < 1e-10; in a uniform inflow J_T = J to 1e-8 and
    eta_R = 1 to 1e-8 (the behind path reproduces open water to ~1e-15, and the identity root
    is met to 1e-10 in KT; the CSV's 10 digits resolve 1e-9); eta_D = eta_H eta_B,
    PD = PE / eta_D, PB = PD / eta_M and T = RT / (1 - t) to the CSV's 10 digits (1e-8)."""
    _, _, out = run
    _, rows = _read(out / "power.csv")
    _, details = _read(out / "power_details.csv")
    r = {k: float(v) for k, v in rows[0].items() if k not in ("condition", "source")}
    d = details[0]
    assert d["shaft_converged"] == "True" and d["identity_converged"] == "True"
    assert d["wake_converged"] == "True" and d["kutta_converged"] == "True"
    assert abs(float(d["shaft_residual"])) < 1e-10
    assert abs(float(d["J_T"]) - r["J"]) < 1e-8
    assert abs(r["eta_R"] - 1.0) < 1e-8
    assert abs(float(d["KQ_ratio"]) - 1.0) < 1e-8
    assert abs(float(d["w_T"]) - 0.35) < 1e-8
    rel = lambda a, b: abs(a / b - 1.0)
    assert rel(r["T_kN"], r["RT_kN"] / 0.85) < 1e-8
    assert rel(r["eta_D"], r["eta_H"] * r["eta_B"]) < 1e-8
    assert rel(r["eta_B"], r["eta_O"] * r["eta_R"]) < 1e-8
    assert rel(r["PD_kW"], r["PE_kW"] / r["eta_D"]) < 1e-8
    assert rel(r["PB_kW"], r["PD_kW"] / float(d["eta_M"])) < 1e-8
    assert rel(r["eta_H"], 0.85 / 0.65) < 1e-9
    assert r["rpm"] > 0 and 0.0 < r["eta_O"] < 1.0
    assert r["sigma_min_margin"] == r["sigma_min_margin"]     # a number (the case has depths)


def test_refuses_to_overwrite_without_force(run, capsys):
    _, case, out = run
    before = (out / "power.csv").read_bytes()
    rc = main(["power", "--case", str(case), "--speeds", "8", "--out", str(out),
               "--compile-cache", "off"])
    assert rc == 2
    assert "--force" in capsys.readouterr().err
    assert (out / "power.csv").read_bytes() == before


def test_bad_speeds_are_one_line_errors(run, capsys):
    _, case, out = run
    rc = main(["power", "--case", str(case), "--speeds", "0.2", "--out", str(out / "x")])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "0.2" in err
    assert not (out / "x" / "power.csv").exists()
