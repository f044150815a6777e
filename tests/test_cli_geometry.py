"""``diffprop geometry``: writes its files, refuses to overwrite without --force, [mesh] keys."""

import pytest

from diffprop.cli import main
from diffprop.cli.geometry import FILES
from diffprop.errors import CaseError
from diffprop.io.case import case_from_dict
from diffprop.io.mesh_case import mesh_options, parse_panels_argument


def test_geometry_command_writes_and_refuses_overwrite(tmp_path, capsys):
    out = tmp_path / "geo"
    rc = main(["geometry", "--case", "hsp5", "--out", str(out), "--mesh", "8,6"])
    assert rc == 0
    for f in FILES:
        assert (out / f).is_file() and (out / f).stat().st_size > 0, f
    text = capsys.readouterr().out
    assert "expanded area ratio" in text and "|sum n dS| / area" in text
    assert "mesh 8 x 6:" in text and "blade panels 16 x 6 = 96 per blade" in text
    rc = main(["geometry", "--case", "hsp5", "--out", str(out), "--mesh", "8,6"])
    assert rc == 2
    assert "--force" in capsys.readouterr().err
    # --panels NC,MC: the deprecated alias of --mesh NC,MC, with a note on stderr
    rc = main(["geometry", "--case", "hsp5", "--out", str(out), "--panels", "8,6", "--force"])
    assert rc == 0
    captured = capsys.readouterr()
    assert "blade panels 16 x 6" in captured.out and "--panels is deprecated" in captured.err


def test_bad_panels_argument_is_one_line_error(capsys):
    with pytest.raises(CaseError):
        parse_panels_argument("20")
    rc = main(["geometry", "--case", "hsp5", "--panels", "0,5", "--out", "/nonexistent/x"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "--panels" in err


def test_mesh_section_keys_and_errors():
    case = case_from_dict({"mesh": {"panels": [12, 10], "tip_r_R": 0.995,
                                    "radial_spacing": "half-cosine", "hub_panels": [6, 8, 5],
                                    "wake_panels": 50, "wake_length_D": 3.0}}, "c.toml")
    opts = mesh_options(case)
    assert (opts.chordwise_panels, opts.radial_panels, opts.tip_r_R) == (12, 10, 0.995)
    assert opts.radial_spacing == "half-cosine" and opts.hub_circumferential_panels == 5
    assert (opts.wake_panels, opts.wake_length_D) == (50, 3.0)
    assert mesh_options(case, panels=(4, 3)).radial_panels == 3
    for bad, word in (({"panel": [1, 2]}, "unknown key 'panel'"),
                      ({"tip_r_R": 1.2}, "tip_r_R"),
                      ({"panels": [10]}, "list of 2 integers"),
                      ({"radial_spacing": "log"}, "radial_spacing")):
        with pytest.raises(CaseError) as err:
            mesh_options(case_from_dict({"mesh": bad}, "c.toml"))
        assert word in str(err.value) and "\n" not in str(err.value)
        assert str(err.value).startswith("c.toml")
