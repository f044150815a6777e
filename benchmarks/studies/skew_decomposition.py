"""Skew effect, diffprop vs PROPAN: switch one model choice at a time (issue 30).

    python benchmarks/studies/skew_decomposition.py [--J 0.3,0.4,0.5,0.6]
        [--rows default,wake,...] [--mesh 20,24] [--json FILE]

HSP-5 with a 0.2 hub (tests/data/hsp5_codetocode/: the skewed ``as_given`` blade and its
``zero_skew`` twin), each J, both blades, for each row: KT, 10 KQ and the relative skew effect
``(KT_unskewed - KT_skewed) / KT_skewed`` (PROPAN's "removing the skew lowers KT by ..."), next
to PROPAN's (shared/reference/data/hsp5_propan_codetocode.csv, the piecewise-linear rows).

Rows: ``default`` is diffprop's default model (aligned wake, ITTC-78 rough line with hsp5's
30 um roughness at its full-scale 3.783 rps in sea water, pressure Kutta, the design mesh's
spacings, elliptic tip closure, the table's pchip/spline interpolation, the default hub
length, forces of every blade strip). Each other row switches ONE choice to PROPAN's:

* ``wake``      rigid sheet at the blade's geometric pitch P(r) (``wake_pitch = "geometric"``)
* ``friction``  constant section drag C_D = 0.008 (smooth blade)
* ``spacing``   PROPAN's spacings at diffprop's panel counts: radial cosine-type with 20 deg
                end angles, chordwise full cosine (LE and TE)
                (``chordwise`` and ``radial``: each half alone)
* ``tip``       no elliptic tip closure: equal pressure on every strip (``tip_closure = 0``)
* ``kutta``     equal pressure AT the trailing edge (``kutta = "pressure-te"``, extrapolated)
* ``table``     piecewise-linear table interpolation (the table resampled linearly every
                0.005 R, so that diffprop's pchip/spline follows the broken line)
* ``hub``       PROPAN's hub length (nose and tail about 0.25 D from the root LE / TE)
* ``strip``     the outermost strip left out of the forces
* ``propan``    all of the above at once (PROPAN's problem at diffprop's panel counts; at 20
                per side the full-cosine chordwise spacing under-resolves the leading edge,
                KT -18 % at J = 0.5: compare ``wake+friction+tip+kutta+table+hub+strip``)
* ``propan40``  ``propan`` on PROPAN's 40 x 40 per side mesh (expensive)
* ``propan-X``  ``propan`` with the one choice X (a name above) back at diffprop's default:
                the same decomposition from PROPAN's end, cheap where the wake stays rigid
* ``X+Y+..``    exactly the named choices at PROPAN's, e.g. ``wake+tip`` (cheap: one choice
                added to the rigid wake)

``--mesh NC,MC`` replaces the design mesh's counts for every row (refinement study).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import jax.numpy as jnp
import numpy as np

import diffprop  # noqa: F401  (float64)
from diffprop.bem import openwater as ow
from diffprop.geometry.propeller import BladeTable
from diffprop.io.case import load_case
from diffprop.io.mesh_case import mesh_options
from diffprop.io.openwater_case import load_openwater_case
from diffprop.io.output import atomic_write_text

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/, for _report
from _report import load_openwater, report  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
CASES = ROOT / "tests" / "data" / "hsp5_codetocode"
PROPAN_CSV = ROOT.parent / "shared" / "reference" / "data" / "hsp5_propan_codetocode.csv"
ROWS = ("default", "wake", "friction", "spacing", "tip", "kutta", "table", "hub", "strip",
        "propan", "propan40")
PROPAN_SWITCHES = ("wake", "friction", "spacing", "tip", "kutta", "table", "hub", "strip")
TABLE_STEP_R = 0.005


def propan_reference(path=PROPAN_CSV) -> dict:
    """{(variant, J): (KT, 10KQ)} of PROPAN's piecewise-linear rows."""
    with open(path) as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    return {(r["case"], float(r["J"])): (float(r["KT"]), float(r["10KQ"])) for r in rows}


def cosine_end_angle_fractions(panels: int, end_angle_deg: float = 20.0) -> tuple:
    """Radial node fractions 0..1 of a cosine-type spacing with end angles a: theta_k =
    a + (pi - 2a) k / M, s_k = (cos a - cos theta_k) / (2 cos a) (a = 0: full cosine;
    PROPAN's "cosine-type, 20 deg end angles" read this way)."""
    a = math.radians(end_angle_deg)
    theta = a + (math.pi - 2.0 * a) * np.arange(panels + 1) / panels
    s = (math.cos(a) - np.cos(theta)) / (2.0 * math.cos(a))
    s[0], s[-1] = 0.0, 1.0
    return tuple(float(v) for v in s)


def linear_table(table: BladeTable, step: float = TABLE_STEP_R) -> BladeTable:
    """The table resampled at every ``step`` of r/R by piecewise-linear interpolation (the
    original stations kept), so that any C1 interpolant of it follows the broken line."""
    r = np.asarray(table.r_R)
    fine = np.union1d(r, np.arange(r[0], r[-1] + 1e-12, step))
    fine = fine[np.concatenate([[True], np.diff(fine) > 1e-9])]
    lin = {f: jnp.asarray(np.interp(fine, r, np.asarray(getattr(table, f))))
           for f in ("c_D", "P_D", "skew_deg", "rake_D", "t_D", "f_c")}
    return BladeTable(r_R=jnp.asarray(fine), **lin)


def default_setup(variant: str):
    """(propeller, mesh options, conditions, settings) of diffprop's default model on the
    0.2-hub twin ``variant``: hsp5's conditions and roughness, aligned wake."""
    case, prop, _ = load_openwater(str(CASES / f"hsp5_h20_{variant}.toml"))
    hsp5 = load_case("hsp5")
    conditions = load_openwater_case(hsp5).conditions          # ittc78, 3.783 rps, sea
    prop = dataclasses.replace(prop, blade_roughness_m=jnp.asarray(30e-6))
    return prop, mesh_options(case), conditions, ow.SolverSettings()


def setup(row: str, variant: str, counts=None):
    prop, opts, cond, settings = default_setup(variant)
    if row.startswith("propan-"):
        back = row.split("-", 1)[1]
        if back not in PROPAN_SWITCHES:
            raise SystemExit(f"unknown choice {back!r} in {row!r} (known: "
                             f"{', '.join(PROPAN_SWITCHES)})")
        switches = tuple(s for s in PROPAN_SWITCHES if s != back)
    elif "+" in row:
        switches = tuple(row.split("+"))
    else:
        switches = PROPAN_SWITCHES if row.startswith("propan") else (row,)
    post = {"tip_closure": None, "exclude_outer_strip": False}
    if row == "propan40":
        counts = (40, 40)
    if counts is not None:
        opts = opts.replace(chordwise_panels=counts[0], radial_panels=counts[1])
    for s in switches:
        if s == "default":
            pass
        elif s == "wake":
            settings = dataclasses.replace(settings, wake_pitch="geometric")
        elif s == "friction":
            cond = dataclasses.replace(cond, friction_line="constant", section_drag=0.008)
            prop = dataclasses.replace(prop, blade_roughness_m=jnp.asarray(0.0))
        elif s == "spacing":
            opts = opts.replace(chordwise_spacing="cosine",
                                radial_spacing=cosine_end_angle_fractions(opts.radial_panels))
        elif s == "chordwise":     # the chordwise half of "spacing"
            opts = opts.replace(chordwise_spacing="cosine")
        elif s == "radial":        # the radial half of "spacing"
            opts = opts.replace(radial_spacing=cosine_end_angle_fractions(opts.radial_panels))
        elif s == "tip":
            post["tip_closure"] = 0
        elif s == "kutta":
            settings = dataclasses.replace(settings, kutta="pressure-te")
        elif s == "table":
            prop = dataclasses.replace(prop, table=linear_table(prop.table))
        elif s == "hub":
            opts = opts.replace(hub_upstream_D=0.25, hub_downstream_D=0.25)
        elif s == "strip":
            post["exclude_outer_strip"] = True
        else:
            raise SystemExit(f"unknown row {s!r} (known: {', '.join(ROWS)})")
    return prop, opts, cond, settings, post


def without_outer_strip(model):
    """The model's panels with the blade's outermost strip given zero area (left out of the
    forces, PROPAN's post-processing); flows are unchanged."""
    nb = model.mesh.blade_nodes
    n_rows, mc = nb.shape[0] - 1, nb.shape[1] - 1
    outer = np.arange(n_rows) * mc + (mc - 1)
    panels = model.panels
    return dataclasses.replace(panels, areas=panels.areas.at[outer].set(0.0))


def run_row(row, js, counts=None):
    out = {}
    for variant in ("as_given", "zero_skew"):
        prop, opts, cond, settings, post = setup(row, variant, counts)
        t = time.perf_counter()
        model = ow.prepare(prop, opts)
        if post["tip_closure"] is not None:
            model = dataclasses.replace(
                model, mesh=dataclasses.replace(model.mesh, tip_closure_strips=0))
        curve = ow.open_water(prop, js, conditions=cond, settings=settings, model=model)
        kt, kq = curve.thrust_coefficient, curve.torque_coefficient
        if post["exclude_outer_strip"]:
            panels = without_outer_strip(model)
            f = [ow.point_forces(model, p.flow, panels, p.advance_ratio, cond)
                 for p in curve.points]
            kt = np.array([float(x.thrust_coefficient) for x in f])
            kq = np.array([float(x.torque_coefficient) for x in f])
        out[variant] = {
            "KT": [float(v) for v in kt], "10KQ": [float(10 * v) for v in kq],
            "kutta_converged": [bool(v) for v in curve.kutta_converged],
            "wake_converged": [bool(v) for v in curve.wake_converged],
            "circulation": [[float(g) for g in p.circulation] for p in curve.points],
            "strip_r_R": [float(r) for r in np.asarray(curve.points[0].strip_radius_m)
                          / float(prop.radius_m)],
            "seconds": time.perf_counter() - t,
            "mesh": [opts.chordwise_panels, opts.radial_panels],
        }
        print(f"  {row} {variant}: {out[variant]['seconds']:.0f} s", file=sys.stderr,
              flush=True)
    return out


def skew_effect(kt_skewed, kt_unskewed):
    """(KT_unskewed - KT_skewed) / KT_skewed: the relative change of KT when the skew is
    removed (negative: removing the skew lowers KT)."""
    return kt_unskewed / kt_skewed - 1.0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--J", default="0.3,0.4,0.5,0.6")
    ap.add_argument("--rows", default=",".join(r for r in ROWS if r != "propan40"))
    ap.add_argument("--mesh", default=None, help="NC,MC for every row (default: design)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    js = [float(v) for v in args.J.split(",")]
    counts = tuple(int(v) for v in args.mesh.split(",")) if args.mesh else None
    ref = propan_reference()
    results = {"J": js, "rows": {}}
    head = (f"{'row':9s} {'J':>4s} {'KT skew':>8s} {'dPROPAN':>8s} {'KT noskew':>9s} "
            f"{'dPROPAN':>8s} {'10KQ skew':>9s} {'dPROPAN':>8s} {'skew eff':>8s} "
            f"{'PROPAN':>7s}")
    lines = [head]
    for row in args.rows.split(","):
        res = run_row(row, js, counts)
        results["rows"][row] = res
        for k, j in enumerate(js):
            ks, ku = res["as_given"]["KT"][k], res["zero_skew"]["KT"][k]
            qs = res["as_given"]["10KQ"][k]
            ps, pqs = ref[("as_given", j)]
            pu, _ = ref[("zero_skew", j)]
            lines.append(
                f"{row:9s} {j:4.2f} {ks:8.4f} {100 * (ks / ps - 1):+7.1f}% {ku:9.4f} "
                f"{100 * (ku / pu - 1):+7.1f}% {qs:9.4f} {100 * (qs / pqs - 1):+7.1f}% "
                f"{100 * skew_effect(ks, ku):+7.1f}% {100 * skew_effect(ps, pu):+6.1f}%")
        print("\n".join(lines[-len(js):]), flush=True)
        if args.json:   # after every row: a long run keeps what it has
            atomic_write_text(args.json + ".partial", json.dumps(results, indent=1))
    print("\n".join(lines))
    summary = {"study": "skew_decomposition", "mesh": "x".join(map(str, counts or ()))
               or "design"}
    for key in ("KT", "10KQ"):
        summary[key] = {f"{row} {v} J={j:g}": res[v][key][k]
                        for row, res in results["rows"].items() for v in res
                        for k, j in enumerate(js)}
    summary["skew_effect"] = {
        f"{row} J={j:g}": skew_effect(res["as_given"]["KT"][k], res["zero_skew"]["KT"][k])
        for row, res in results["rows"].items() for k, j in enumerate(js)}
    summary["converged"] = {
        f"{row} {v} J={j:g}": float(res[v]["kutta_converged"][k] and res[v]["wake_converged"][k])
        for row, res in results["rows"].items() for v in res for k, j in enumerate(js)}
    report(summary, args.json)
    if args.json:   # the circulations G(r) beside it
        atomic_write_text(str(Path(args.json).with_suffix("")) + "_circulation.json",
                          json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
