"""`diffprop openwater`: the public output contract and the no-overwrite rule."""

import csv

from diffprop.cli import main


def test_openwater_cli_writes_contract_columns_and_refuses_overwrite(tmp_path, capsys):
    """One J on a coarse mesh: openwater.csv has exactly the issue's columns, with finite
    numbers and a convergence flag; the plots and the VTU are written; a second run into the
    same folder fails with exit 2 unless --force is given."""
    out = tmp_path / "ow"
    args = ["openwater", "--case", "dtmb4119", "--J", "0.833", "--mesh", "10,8",
            "--out", str(out)]
    assert main(args) == 0
    with open(out / "openwater.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["J", "KT", "KQ", "eta", "KT_inviscid", "KQ_inviscid",
                             "kutta_converged"]
    assert float(rows[0]["J"]) == 0.833
    assert 0.1 < float(rows[0]["KT"]) < 0.2 and 0.015 < float(rows[0]["KQ"]) < 0.04
    assert rows[0]["kutta_converged"] in ("True", "False")
    for name in ("openwater.png", "cp_07R.png", "circulation.csv", "blade_cp_J0.833.vtu"):
        assert (out / name).stat().st_size > 0
    capsys.readouterr()
    assert main(args) == 2
    assert "--force" in capsys.readouterr().err
