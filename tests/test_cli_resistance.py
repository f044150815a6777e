"""``diffprop resistance``: CSV contract, given rows exact, no overwrite, one-line errors."""

import csv
import subprocess
import sys

import pytest

from diffprop.cli import main
from diffprop.io.case import builtin_case_path

COLUMNS = ["condition", "V_kn", "Fn", "Rn", "CF", "CT", "RT_kN", "PE_kW", "source"]


def _rows(path):
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        return header, [dict(zip(header, r, strict=True)) for r in reader]


def _table(condition):
    path = builtin_case_path("uv120").parent / f"uv_resistance_{condition}.csv"
    lines = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    return {float(row[0]): row[2] for row in (ln.split(",") for ln in lines[1:])}  # V -> RT text


def test_uv120_writes_estimate_and_given_side_by_side(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["resistance", "--case", "uv120", "--out", "out"]) == 0
    header, rows = _rows(tmp_path / "out" / "resistance.csv")
    assert header == COLUMNS
    assert (tmp_path / "out" / "resistance.png").stat().st_size > 10_000
    for condition in ("submerged", "surface"):
        given = [r for r in rows if r["condition"] == condition
                 and r["source"].startswith("given")]
        est = [r for r in rows if r["condition"] == condition and r["source"] == "estimate"]
        table = _table(condition)
        assert len(given) == len(table) == 20
        # surfaced (axis 2 m, crown 0.25 m < R deep) the wave estimate is outside its validity:
        # no estimate rows, and the given rows say why in their source
        assert len(est) == (20 if condition == "submerged" else 0)
        assert all(r["source"] == ("given" if condition == "submerged" else
                                   "given (wave estimate not valid: crown 0.25 m below the "
                                   "surface (< R = 1.75 m; needs axis depth >= 5.25 m))")
                   for r in given)
        for r in given:                       # the paper's values come back unchanged
            assert float(r["RT_kN"]) == float(table[float(r["V_kn"])])
            assert r["CF"] == "" and r["Rn"] == ""
        for r in est:
            assert float(r["CF"]) > 0 and float(r["Rn"]) > 1e6
    out = capsys.readouterr().out
    assert "given/est" in out and "submerged" in out


def test_given_rows_equal_table_values(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["resistance", "--case", "uv120", "--out", "o", "--speeds", "0.5,8,10"]) == 0
    _, rows = _rows(tmp_path / "o" / "resistance.csv")
    got = {(r["condition"], float(r["V_kn"])): float(r["RT_kN"]) for r in rows
           if r["source"].startswith("given")}
    assert got[("submerged", 8.0)] == 8.770136
    assert got[("surface", 10.0)] == 17.28024
    assert got[("surface", 0.5)] == 0.053183


def test_refuses_to_overwrite_without_force(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    args = ["resistance", "--case", "uv120", "--out", "o", "--speeds", "8"]
    assert main(args) == 0
    before = (tmp_path / "o" / "resistance.csv").read_text()
    capsys.readouterr()
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "--force" in err and err.count("\n") == 1
    assert (tmp_path / "o" / "resistance.csv").read_text() == before
    assert main([*args, "--force"]) == 0


def test_twice_without_out_makes_two_numbered_folders(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for _ in range(2):
        assert main(["resistance", "--case", "uv120", "--speeds", "4,8"]) == 0
    folders = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert folders == ["resistance-001", "resistance-002"]
    assert all((tmp_path / "runs" / f / "resistance.csv").is_file() for f in folders)


def test_minimal_case_with_one_condition(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mini.toml").write_text(
        '[water]\nkind = "fresh"\ntemperature_C = 20.0\n'
        "[hull]\nlength_m = 4.356\ndiameter_m = 0.508\n"
        "[conditions.tow]\nspeed_kn = 6.0\n")
    assert main(["resistance", "--case", "mini.toml", "--out", "m"]) == 0
    _, rows = _rows(tmp_path / "m" / "resistance.csv")
    assert {r["source"] for r in rows} == {"estimate"}
    assert [float(r["V_kn"]) for r in rows] == [1.0 + 0.5 * i for i in range(19)]


@pytest.mark.parametrize("extra, match", [
    (["--speeds", "12"], "never extrapolated"),
    (["--speeds=-1,4"], "allowed: > 0"),
    (["--speeds", "a:b"], "start:stop:step"),
])
def test_bad_speeds_exit_2_with_one_line(tmp_path, monkeypatch, capsys, extra, match):
    monkeypatch.chdir(tmp_path)
    assert main(["resistance", "--case", "uv120", *extra]) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


def test_bad_case_exits_2_without_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[water]\nkind = "sea"\ntemperature_C = 15.0\n'
                   "[hull]\nlength_m = 3.0\ndiameter_m = 3.5\n"
                   "[conditions.a]\nspeed_kn = 8.0\n")
    proc = subprocess.run([sys.executable, "-m", "diffprop", "resistance", "--case", str(bad)],
                          capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1
    assert "bad.toml" in proc.stderr and "L/D > 1" in proc.stderr
