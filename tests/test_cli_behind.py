"""``diffprop behind`` (issue 28 items 3-6): one operating point, every blade over a
revolution, quasi-steady. One run of the built-in uv120 surface condition (HSP-5, 5 blades,
the cruciform wake, the negative image at 2 m) on a tiny mesh (8 x 8) at 8 blade angles,
shared by the module; the refusals run before anything is solved."""

from __future__ import annotations

import csv
import json
from importlib import resources

import pytest

from diffprop.cli import main
from diffprop.cli.behind import ANGLE_COLUMNS, FILES, SECTION_COLUMNS

ANGLES = 8
MESH = "8,8"


def _read(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


@pytest.fixture(scope="module")
def linear_case(tmp_path_factory):
    """The built-in uv120 with ``[bem] kutta = "linear"``: the all-blade pressure Kutta is
    ``diffprop.bem.all_blades``' own (tests/test_all_blades.py); on this 8 x 8 mesh in the
    cruciform wake it departs from the key-blade solve by more than the wake effect (mean KT
    -5.6 %), and the image solve has the linear form only."""
    folder = tmp_path_factory.mktemp("case")
    for f in resources.files("diffprop.cases").iterdir():
        if f.name.startswith(("uv120", "uv_", "hsp5")):
            (folder / f.name).write_bytes(f.read_bytes())
    toml = folder / "uv120.toml"
    text = toml.read_text()
    assert "[bem]" not in text
    toml.write_text(text + '\n[bem]\nkutta = "linear"\n')
    return toml


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, linear_case):
    out = tmp_path_factory.mktemp("behind")
    rc = main(["behind", "--case", str(linear_case), "--condition", "surface", "--mesh", MESH,
               "--angles", str(ANGLES), "--out", str(out), "--force", "--compile-cache", "off"])
    assert rc == 0
    return out


def test_writes_exactly_the_documented_files_and_columns(run_dir):
    for name in FILES:
        assert (run_dir / name).is_file(), name
    head, rows = _read(run_dir / "behind_angles.csv")
    assert head == ANGLE_COLUMNS
    assert len(rows) == ANGLES
    assert all(len(r) == len(ANGLE_COLUMNS) for r in rows)
    angles = sorted(float(r[0]) for r in rows)
    assert angles == pytest.approx([360.0 * k / ANGLES for k in range(ANGLES)])
    # the surface condition has the negative image: its columns are filled
    assert all(r[ANGLE_COLUMNS.index("KT_total_image")] != "" for r in rows)
    head, rows = _read(run_dir / "behind_sections.csv")
    assert head == SECTION_COLUMNS
    assert len(rows) == ANGLES * 8                      # 8 strips per angle
    summary = json.loads((run_dir / "behind_summary.json").read_text())
    assert summary["label"] == "quasi-steady"
    assert summary["angles"] == ANGLES and summary["image"] == "negative"
    assert summary["kutta"] == "linear"
    assert "image_revolution" in summary


def test_margin_columns_are_consistent(run_dir):
    """margin = sigma_local - (-Cp_min) in every row (each value to 6 significant digits in
    the files, so to 1e-5 of the larger term), and
    the per-angle worst section is the minimum over that angle's sections."""
    head, rows = _read(run_dir / "behind_sections.csv")
    by_angle = {}
    for r in rows:
        a, _, mcp, sig, m, mcp_i, m_i = (float(v) for v in r)
        assert m == pytest.approx(sig - mcp, abs=1e-5 * max(1.0, abs(sig), abs(mcp)))
        assert m_i == pytest.approx(sig - mcp_i, abs=1e-5 * max(1.0, abs(sig), abs(mcp_i)))
        by_angle.setdefault(a, []).append(m)
    _, arows = _read(run_dir / "behind_angles.csv")
    for r in arows:
        assert float(r[ANGLE_COLUMNS.index("margin")]) == pytest.approx(
            min(by_angle[float(r[0])]), rel=1e-5)
    summary = json.loads((run_dir / "behind_summary.json").read_text())
    worst = min(min(v) for v in by_angle.values())
    assert summary["worst_margin"]["margin"] == pytest.approx(worst, rel=1e-5)
    assert "worst_margin_image" in summary and "worst_margin_linear_no_image" in summary
    assert summary["image_revolution"]["pressure_solve_residual_max"] < 1e-9


def test_key_blade_pressure_rebuilds_the_revolutions_cp_min(run_dir):
    """The key blade's panel pressures rebuilt from the revolution's jumps
    (``key_blade_pressure``: phi = A^-1 r + A^-1 W Delta phi, exact for either Kutta form)
    give the revolution's own -Cp_min per strip to rounding (1e-8 relative)."""
    summary = json.loads((run_dir / "behind_summary.json").read_text())
    assert summary["revolution"]["pressure_rebuild_error"] < 1e-8


def test_mean_thrust_agrees_with_the_key_blade_mean_wake_solve(run_dir):
    """Mean KT of the propeller over the revolution against the key-blade solve in the
    circumferential-mean wake at the same n (the same frozen sheet and Kutta form).

    They differ by the response to the wake's variation around the disc, which is of second
    order in the deficits (issue 28: a radially uniform 1P wake moves the mean by < 1 %; on the
    design mesh at 72 angles the cruciform wake's difference is +0.8 %, benchmarks/results/
    behind_revolution.json), and by the sampling of the narrow stern-plane deficits (5 deg rms
    at 0.7 R) at 8 angles x 5 blades; 3 % bounds both on this mesh (measured -1.4 %, linear
    Kutta, 8 x 8)."""
    s = json.loads((run_dir / "behind_summary.json").read_text())
    kt_rev = s["revolution"]["KT_mean"]
    kt_key = s["operating_point"]["key_blade_mean_wake"]["KT"]
    assert kt_rev == pytest.approx(kt_key, rel=0.03)


def test_refuses_an_existing_folder_without_force(run_dir, capsys):
    rc = main(["behind", "--case", "uv120", "--condition", "surface", "--mesh", MESH,
               "--angles", str(ANGLES), "--out", str(run_dir)])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--force" in err[0] and "already holds" in err[0]


def test_unknown_condition_is_a_one_line_error_listing_the_conditions(tmp_path, capsys):
    rc = main(["behind", "--case", "uv120", "--condition", "surfaced", "--mesh", MESH,
               "--out", str(tmp_path / "x")])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "surfaced" in err[0] and "surface" in err[0] and "submerged" in err[0]
    assert not (tmp_path / "x").exists()


def test_rejects_too_few_angles(tmp_path, capsys):
    rc = main(["behind", "--case", "uv120", "--condition", "surface", "--angles", "1",
               "--out", str(tmp_path / "y")])
    assert rc == 2
    assert "--angles" in capsys.readouterr().err
