"""Pressure drag and Kutta-Joukowski ratio of a lifting elliptic wing (docs/validation.md, "What we
tried": "Is the torque gap a pressure-integration error?").

    python benchmarks/studies/wing_drag.py [--panels 20,40] [--aspect-ratio 8]
        [--sections 0.06,0.025,0 0.06,0,4] [--kutta pressure] [--json FILE]

Elliptic planform (root chord 1, straight quarter-chord line, 20 cosine-spaced strips), the
propeller's sections (NACA 66 mod thickness t/c, a = 0.8 mean line of camber f/c,
``diffprop.geometry.sections``) at incidence alpha, the propeller's ``cosine-le`` chordwise
spacing, a flat wake along x over 30 chords. Each ``--sections`` item is ``t/c,f/c,alpha_deg``.
For each chordwise count (panels per side): C_L and the pressure drag C_Dp by pressure
integration, against the elliptic wing's induced drag C_L^2 / (pi AR), and the strips' lift
over rho U Gamma dy (Kutta-Joukowski on the computed trailing-edge jump; 1 in a converged
solution). A pressure-integration error in the drag (an under-resolved leading-edge suction,
say) shows as C_Dp / C_Di away from 1. Writes JSON with ``--json`` (atomically).
"""

from __future__ import annotations

import argparse
import json

import jax.numpy as jnp
import numpy as np

import diffprop  # noqa: F401  (float64)
from diffprop.bem import solver
from diffprop.geometry.sections import section_coordinates
from diffprop.io.output import atomic_write_text


def cambered_elliptic_wing(n_chord, n_span, aspect_ratio, thickness_ratio, camber_ratio):
    """Node grid (2 NC + 1, MC + 1, 3) in the blade convention (TE face -> LE -> TE back,
    span -b/2 .. b/2) and the wake grid; the trailing edge closed at the mid-point."""
    span = aspect_ratio * np.pi / 4.0
    y = -0.5 * span * np.cos(np.linspace(0.0, np.pi, n_span + 1))
    chord = np.sqrt(np.clip(1.0 - (2.0 * y / span) ** 2, 0.0, None))
    xc = 0.5 * (1.0 - np.cos(np.pi * (np.arange(n_chord + 1) / n_chord) ** 2))   # cosine-le
    face, back = (np.asarray(a) for a in section_coordinates(xc, thickness_ratio, camber_ratio,
                                                             "naca66mod", "a=0.8"))
    xs = np.concatenate([face[::-1, 0], back[1:, 0]])
    zs = np.concatenate([face[::-1, 1], back[1:, 1]])
    x, z = (xs[:, None] - 0.25) * chord[None], zs[:, None] * chord[None]
    nodes = np.stack([x, np.broadcast_to(y, x.shape), z], -1)
    edge = 0.5 * (nodes[0] + nodes[-1])
    nodes[0], nodes[-1] = edge, edge
    xw = np.concatenate([[0.0], np.geomspace(0.02, 30.0, 24)])
    wake = edge[None] + xw[:, None, None] * np.array([1.0, 0.0, 0.0])
    return nodes, wake, span, np.pi * span / 4.0


def solve_wing(nodes, wake, alpha_deg, kutta):
    """The flow round the wing (unit free stream at ``alpha_deg``, density 1) and the
    pressure lift and drag per strip (MC,)."""
    n_span = nodes.shape[1] - 1
    body = solver.BemBody((jnp.asarray(nodes),), jnp.asarray(wake), 1)
    near = solver.near_lists(body)
    matrices = solver.assemble_body(body, near)
    panels = solver.body_panels(body)
    a = np.radians(alpha_deg)
    inflow = jnp.broadcast_to(jnp.array([np.cos(a), 0.0, np.sin(a)]), panels.centroids.shape)
    flow = solver.solve_flow(body, matrices, solver.factorise(matrices.dipole), inflow,
                             solver.assemble_wake(body, near), density=1.0, kutta=kutta)
    force = (-np.asarray(flow.pressure)[:, None] * np.asarray(panels.normals)
             * np.asarray(panels.areas)[:, None]).reshape(-1, n_span, 3).sum(0)
    lift = force[:, 2] * np.cos(a) - force[:, 0] * np.sin(a)
    drag = force[:, 2] * np.sin(a) + force[:, 0] * np.cos(a)
    return flow, lift, drag


def wing_forces(n_chord, aspect_ratio, thickness_ratio, camber_ratio, alpha_deg, kutta,
                n_span=20):
    nodes, wake, span, area = cambered_elliptic_wing(n_chord, n_span, aspect_ratio,
                                                     thickness_ratio, camber_ratio)
    flow, lift, drag = solve_wing(nodes, wake, alpha_deg, kutta)
    cl, cdp = lift.sum() / (0.5 * area), drag.sum() / (0.5 * area)
    kj = lift / (np.asarray(flow.wake_jump) * np.diff(nodes[0, :, 1]))
    mid = slice(n_span // 4, 3 * n_span // 4)          # |2y/b| < 0.7
    cdi = cl**2 / (np.pi * aspect_ratio)
    return {"CL": float(cl), "CDp": float(cdp), "CDi_elliptic": float(cdi),
            "CDp_over_CDi": float(cdp / cdi),
            "KJ_ratio_mid_span": [float(kj[mid].min()), float(kj[mid].max())],
            "kutta_converged": bool(flow.kutta_converged)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--panels", default="20,40", help="chordwise panels per side, a list")
    ap.add_argument("--aspect-ratio", type=float, default=8.0)
    ap.add_argument("--sections", nargs="+", default=["0.06,0.025,0", "0.06,0,4"],
                    help="t/c,f/c,alpha_deg per case")
    ap.add_argument("--kutta", default="pressure", choices=solver.KUTTA_CONDITIONS)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    rows = []
    for spec in args.sections:
        tc, fc, alpha = (float(v) for v in spec.split(","))
        for nc in (int(v) for v in args.panels.split(",")):
            row = {"t_c": tc, "f_c": fc, "alpha_deg": alpha, "panels_per_side": nc,
                   "aspect_ratio": args.aspect_ratio, "kutta": args.kutta,
                   **wing_forces(nc, args.aspect_ratio, tc, fc, alpha, args.kutta)}
            rows.append(row)
            print(f"t/c {tc} f/c {fc} alpha {alpha:g} deg, {nc} per side: CL {row['CL']:.4f} "
                  f"CDp {row['CDp']:.5f} CL^2/(pi AR) {row['CDi_elliptic']:.5f} "
                  f"ratio {row['CDp_over_CDi']:.3f}; L/(rho U Gamma dy) at |2y/b| < 0.7 "
                  f"{row['KJ_ratio_mid_span'][0]:.4f} .. {row['KJ_ratio_mid_span'][1]:.4f}"
                  f"{'' if row['kutta_converged'] else ' (Kutta not converged)'}", flush=True)
    if args.json:
        atomic_write_text(args.json, json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
