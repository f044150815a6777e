"""``diffprop openwater``: open-water KT, KQ, eta vs J by the panel method.

Writes into DIR:
* ``openwater.csv`` with columns ``J,KT,KQ,eta,KT_inviscid,KQ_inviscid,kutta_converged``
  (KT, KQ viscous-corrected; the public contract of issue 4);
* ``openwater_details.csv``: per J also eta_inviscid, the wake-alignment flag and iterations,
  the pressure-Kutta iterations and residual, and the hub's pressure thrust coefficient;
* ``circulation.csv``: G = Gamma / (2 pi R V_A) per radial strip and J;
* ``openwater.png`` (with the measured points when the case names ``measured_openwater``),
  ``cp_07R.png`` (chordwise Cp at r/R = 0.7, face and back, each J; paper Fig. 9);
* ``blade_cp_J<J>.vtu`` per J: all panels with Cp for ParaView;
* ``cavitation.csv`` when ``[conditions.openwater]`` gives ``shaft_depth_m``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from diffprop.bem import openwater as ow
from diffprop.bem.cavitation import (
    cavitation_summary,
    local_cavitation_number,
    section_pressure_coefficient,
)
from diffprop.cli import add_common_arguments, add_mesh_argument, mesh_options_from_args
from diffprop.errors import DiffpropError
from diffprop.io.case import load_case
from diffprop.io.export import write_vtu
from diffprop.io.mesh_case import mesh_label
from diffprop.io.openwater_case import load_openwater_case
from diffprop.io.output import prepare_output_dir, write_csv
from diffprop.io.propeller import load_propeller, measured_openwater_path
from diffprop.io.ranges import parse_values
from diffprop.io.tables import read_table

COMMAND = "openwater"
HELP = "open-water KT, KQ, efficiency and pressure vs advance ratio (panel method)"
ORDER = 30
COLUMNS = ["J", "KT", "KQ", "eta", "KT_inviscid", "KQ_inviscid", "kutta_converged"]


def add_arguments(parser) -> None:
    add_common_arguments(parser)
    parser.add_argument("--J", default=None, metavar="RANGE",
                        help="advance ratios: start:stop:step (stop included) or a list "
                             "0.5,0.7,0.833 (default: the case's advance_ratios)")
    add_mesh_argument(parser)


def section_cp(point: ow.OpenWaterPoint, model: ow.OpenWaterModel, r_R: float = 0.7):
    """Chordwise Cp (by n^2 D^2) on face and back at r/R, interpolated between strips."""
    mesh = model.mesh
    nc, mc = mesh.chordwise_panels, mesh.radial_panels
    cp = np.asarray(point.flow.pressure)[: 2 * nc * mc].reshape(2 * nc, mc)
    rr = np.asarray(mesh.strip_r_m) / float(mesh.radius_m)
    k = int(np.clip(np.searchsorted(rr, r_R) - 1, 0, mc - 2))
    w = float(np.clip((r_R - rr[k]) / (rr[k + 1] - rr[k]), 0.0, 1.0))
    strip = (1 - w) * cp[:, k] + w * cp[:, k + 1]
    x_c = np.asarray(mesh.chordwise_x_c)
    mid = 0.5 * (x_c[1:] + x_c[:-1])          # LE -> TE
    return mid[::-1], strip[:nc], mid, strip[nc:]


def run(args) -> int:
    case = load_case(args.case)
    propeller = load_propeller(case)
    owc = load_openwater_case(case)
    options = mesh_options_from_args(case, args)
    js = parse_values(args.J, "--J") if args.J else list(owc.advance_ratios)
    if any(j < 0 or j > 3 for j in js):
        raise DiffpropError(f"--J {args.J}: advance ratios must lie in 0 .. 3")
    vtus = [f"blade_cp_J{j:.4g}.vtu" for j in js]
    files = ["openwater.csv", "openwater_details.csv", "circulation.csv", "openwater.png",
             "cp_07R.png", "cavitation.csv", *vtus]
    out = prepare_output_dir(args.out, COMMAND, files, force=args.force)

    model = ow.prepare(propeller, options)
    curve = ow.open_water(propeller, js, conditions=owc.conditions, settings=owc.settings,
                          model=model)
    cond = owc.conditions
    rho, n, d = cond.density_kg_m3, cond.shaft_speed_rps, float(propeller.diameter_m)

    rows, details, circ, cav_rows, sections = [], [], [], [], []
    print(f"{propeller.name}: mesh {mesh_label(options)}, {model.matrices.dipole.shape[0]} "
          f"key panels ({2 * model.mesh.chordwise_panels} x {model.mesh.radial_panels} per "
          "blade), "
          f"Z = {propeller.blades}, Kutta: {owc.settings.kutta}, wake: {owc.settings.wake_pitch}")
    print(f"{'J':>6} {'KT':>8} {'10KQ':>8} {'eta':>7} {'KT_inv':>8} {'10KQ_inv':>8}  kutta  wake")
    for j, p, vtu in zip(js, curve.points, vtus, strict=True):
        f = p.forces
        kt, kq = float(f.thrust_coefficient), float(f.torque_coefficient)
        rows.append([j, kt, kq, float(f.efficiency), float(f.thrust_coefficient_inviscid),
                     float(f.torque_coefficient_inviscid), bool(p.flow.kutta_converged)])
        details.append([j, float(f.efficiency_inviscid), bool(p.wake_converged),
                        int(p.wake_iterations), int(p.flow.kutta_iterations),
                        float(p.flow.kutta_residual), float(f.hub_thrust_coefficient)])
        print(f"{j:6.3f} {kt:8.4f} {10 * kq:8.4f} {float(f.efficiency):7.4f} "
              f"{float(f.thrust_coefficient_inviscid):8.4f} "
              f"{10 * float(f.torque_coefficient_inviscid):8.4f}  "
              f"{'yes' if bool(p.flow.kutta_converged) else 'NO':>5}  "
              f"{'yes' if bool(p.wake_converged) else 'NO':>4}")
        for r, g in zip(np.asarray(p.strip_radius_m) / (0.5 * d), np.asarray(p.circulation),
                        strict=True):
            circ.append([j, float(r), float(g)])
        xf, cf, xb, cb = section_cp(p, model)
        scale = 0.5 * rho * n**2 * d**2
        sections.append(dict(J=j, x_c_face=xf, cp_face=cf / scale, x_c_back=xb,
                             cp_back=cb / scale))
        cp_key = np.asarray(p.flow.pressure) / scale
        mesh_j = dataclasses.replace(model.mesh, wake_nodes=p.wake_nodes)
        write_vtu(out / vtu, mesh_j, {"Cp_nD": cp_key})
        if owc.cavitation is not None:
            nc, mc = model.mesh.chordwise_panels, model.mesh.radial_panels
            va = j * n * d
            r = np.asarray(model.strips.radius_m)
            cp_vr = section_pressure_coefficient(
                np.asarray(p.flow.pressure)[: 2 * nc * mc].reshape(2 * nc, mc), r, va, n, rho)
            sigma = local_cavitation_number(owc.cavitation, r, va, n, rho)
            mcp, sig, incept, margin = cavitation_summary(cp_vr, sigma)
            for rk, a, b in zip(r / (0.5 * d), np.asarray(mcp), np.asarray(sig), strict=True):
                cav_rows.append([j, float(rk), float(a), float(b), bool(a > b)])
            print(f"       cavitation: {'INCEPTION' if bool(incept) else 'none'} "
                  f"(min margin sigma + Cp_min = {float(margin):.3f})")

    write_csv(out / "openwater.csv", COLUMNS, rows)
    write_csv(out / "openwater_details.csv",
              ["J", "eta_inviscid", "wake_converged", "wake_iterations", "kutta_iterations",
               "kutta_residual", "KT_hub"], details)
    write_csv(out / "circulation.csv", ["J", "r_R", "G"], circ)
    if cav_rows:
        write_csv(out / "cavitation.csv", ["J", "r_R", "minus_Cp_min", "sigma_local",
                                           "inception"], cav_rows)
    measured = None
    mpath = measured_openwater_path(case)
    if mpath is not None:
        cols, _ = read_table(mpath, required=("J", "KT", "10KQ"), optional=("eta",))
        measured = cols
    from diffprop.plots.openwater import plot_chordwise_cp, plot_open_water

    plot_open_water(curve, out / "openwater.png", measured, title=propeller.name)
    plot_chordwise_cp(sections, out / "cp_07R.png", title=f"{propeller.name}: Cp at r/R = 0.7")
    if not all(r[-1] for r in rows) or not all(d_[2] for d_ in details):
        print("warning: some iterations did not converge (see kutta_converged and "
              "openwater_details.csv)")
    print(f"wrote {out}")
    return 0
