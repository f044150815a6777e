"""Mesh-convergence and tip-gridding study of the open-water solution (docs/validation.md).

    python benchmarks/studies/mesh_convergence.py [--case dtmb4119] [--meshes 20,16 40,32]
        [--J 0.5,0.833] [--tip 1.0] [--radial-spacing cosine half-cosine]
        [--reynolds 1e6 ...] [--friction-line ittc78] [--le-exponent 1.5]
        [--kutta linear] [--wake undisturbed] [--tip-closure-span 0.05]
        [--wake-length 4 8 --wake-panels 80 160] [--json FILE]

For each mesh (NC chordwise panels per side, MC radial) and each J: KT, 10 KQ (viscous and
inviscid), eta, the convergence flags and the circulation's odd-even content
(``circulation_oscillation``: ``solver.odd_even_content``, docs/validation.md "DTMB 4119 mesh
convergence"), with the case's solver settings (DTMB 4119: pressure Kutta and aligned wake
from the undisturbed pitch) unless ``--kutta`` / ``--wake`` replace them, Re(0.7R) from the
case or each of ``--reynolds``. Prints a table and writes JSON (a list of rows).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

import diffprop  # noqa: F401  (float64)
from diffprop.bem import openwater as ow
from diffprop.bem import solver
from diffprop.bem.solver import KUTTA_CONDITIONS
from diffprop.geometry.mesh import MeshOptions

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/, for _report
from _report import load_openwater  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="dtmb4119")
    ap.add_argument("--meshes", nargs="+", default=["20,24", "40,48"])
    ap.add_argument("--J", default="0.5,0.833")
    ap.add_argument("--tip", nargs="+", type=float, default=[1.0])
    ap.add_argument("--radial-spacing", nargs="+", default=[MeshOptions().radial_spacing],
                    help="radial spacing rule(s) of MeshOptions (cosine, half-cosine, uniform)")
    ap.add_argument("--reynolds", nargs="+", type=float, default=None,
                    help="Re(0.7R) values (default: the case's)")
    ap.add_argument("--le-exponent", type=float, default=None,
                    help="chordwise nodes x/c = (1 - cos(pi (k/NC)^P))/2 (default: the "
                         "MeshOptions rule, cosine-le = exponent 2)")
    ap.add_argument("--friction-line", default=None, choices=("ittc57", "ittc78"),
                    help="strip friction line (default: the case's)")
    ap.add_argument("--kutta", default=None, choices=KUTTA_CONDITIONS,
                    help="Kutta condition (default: the case's)")
    ap.add_argument("--wake", default=None, choices=("aligned", "undisturbed"),
                    help="wake pitch (default: the case's)")
    ap.add_argument("--tip-closure-span", type=float, default=MeshOptions().tip_closure_span,
                    help="span fraction of the elliptic tip closure (MeshOptions)")
    ap.add_argument("--wake-length", nargs="+", type=float,
                    default=[MeshOptions().wake_length_D],
                    help="axial length(s) of the wake sheet / D (MeshOptions.wake_length_D)")
    ap.add_argument("--wake-panels", nargs="+", type=int, default=None,
                    help="wake panels per strip, one per --wake-length (default: the "
                         "MeshOptions count scaled with the length, so the panels keep "
                         "their size)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    _, prop, owc = load_openwater(args.case)
    settings = dataclasses.replace(owc.settings, kutta=args.kutta or owc.settings.kutta,
                                   wake_pitch=args.wake or owc.settings.wake_pitch)
    base = MeshOptions()
    wake_panels = args.wake_panels or [
        round(base.wake_panels * length / base.wake_length_D) for length in args.wake_length]
    if len(wake_panels) != len(args.wake_length):
        ap.error("--wake-panels needs one count per --wake-length")
    rows = []
    for spec in args.meshes:
        nc, mc = (int(v) for v in spec.split(","))
        for tip, spacing, (wake_length, n_wake) in (
                (t, s, w) for t in args.tip for s in args.radial_spacing
                for w in zip(args.wake_length, wake_panels, strict=True)):
            t0 = time.perf_counter()
            chordwise = MeshOptions().chordwise_spacing
            if args.le_exponent is not None:
                k = np.arange(nc + 1) / nc
                x = 0.5 * (1.0 - np.cos(np.pi * k**args.le_exponent))
                x[0], x[-1] = 0.0, 1.0
                chordwise = tuple(float(v) for v in x)
            model = ow.prepare(prop, MeshOptions(chordwise_panels=nc, radial_panels=mc,
                                                 tip_r_R=tip, radial_spacing=spacing,
                                                 chordwise_spacing=chordwise,
                                                 tip_closure_span=args.tip_closure_span,
                                                 wake_length_D=wake_length,
                                                 wake_panels=n_wake))
            for j, re in ((float(v), re) for v in args.J.split(",")
                          for re in (args.reynolds or [owc.conditions.reynolds_07R])):
                cond = dataclasses.replace(owc.conditions, reynolds_07R=re,
                                           friction_line=(args.friction_line
                                                          or owc.conditions.friction_line))
                p = ow.solve_point(model, j, cond, settings)
                f = p.forces
                rows.append({
                    "mesh": spec, "tip_r_R": tip, "radial_spacing": spacing,
                    "key_panels": int(model.matrices.dipole.shape[0]),
                    "J": j, "reynolds_07R": re, "friction_line": cond.friction_line,
                    "kutta": settings.kutta, "wake_pitch": settings.wake_pitch,
                    "tip_closure_span": args.tip_closure_span,
                    "wake_length_D": wake_length, "wake_panels": n_wake,
                    "KT": float(f.thrust_coefficient),
                    "10KQ": 10 * float(f.torque_coefficient), "eta": float(f.efficiency),
                    "KT_inviscid": float(f.thrust_coefficient_inviscid),
                    "10KQ_inviscid": 10 * float(f.torque_coefficient_inviscid),
                    "kutta_converged": bool(p.flow.kutta_converged),
                    "wake_converged": bool(p.wake_converged),
                    "circulation_oscillation": float(solver.odd_even_content(
                        p.circulation, p.strip_radius_m / model.mesh.radius_m)),
                    "seconds": time.perf_counter() - t0,
                })
                r = rows[-1]
                print(f"{r['mesh']:>6s} {spacing} tip {tip:.3f} wake {wake_length:g} D x "
                      f"{n_wake} N {r['key_panels']:5d} J {j:.3f} "
                      f"Re {re} "
                      f"KT {r['KT']:.4f} 10KQ {r['10KQ']:.4f} KT_inv {r['KT_inviscid']:.4f} "
                      f"10KQ_inv {r['10KQ_inviscid']:.4f} osc {r['circulation_oscillation']:.1e} "
                      f"kutta {r['kutta_converged']} "
                      f"wake {r['wake_converged']}", flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)


if __name__ == "__main__":
    main()
