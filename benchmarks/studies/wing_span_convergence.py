"""Spanwise convergence of a lifting elliptic wing: our panel method against an independent
vortex-lattice reference (docs/validation.md, "Bodies with known answers").

    python benchmarks/studies/wing_span_convergence.py [--aspect-ratio 8]
        [--panel-strips 12,24,48,96] [--vlm-strips 12,24,48,96,192,384]
        [--kutta linear pressure] [--json FILE]

The propeller's radial mesh study (docs/validation.md) found KT falling by 2-3 % per doubling of the
radial strips, the outer span unloading. A blade with DTMB 4119's zero tip chord
(c ~ sqrt(1 - r/R)) shares its tip with an elliptic wing, so this script measures how a
lifting-surface solution of that wing converges with spanwise refinement:

* **panel**: our solver (``diffprop.bem.solver``) on the elliptic wing of
  ``benchmarks/studies/wing_drag.py`` (root chord 1, straight quarter-chord line, cosine spanwise
  spacing over the whole span, NACA 66 mod t/c = 0.06 symmetric, 4 deg, 20 panels per side,
  flat wake along x);
* **VLM**: a flat elliptic plate at 4 deg, 8 chordwise x N spanwise horseshoe vortices (bound
  segment at each panel's quarter chord, control point at its three-quarter chord, trailing
  legs 1e4 chords long; Katz & Plotkin section 12.3), the same cosine spanwise nodes, control
  points at the strips' mid-span (``midpoint``, what a panel method's centroid collocation
  is) or at the mid-angle of the cosine map (``semicircle``: Lan 1974's quasi-vortex-lattice
  placement). Independent of ``diffprop`` except for the Biot-Savart segment
  (``kutta_joukowski.segment_velocity_matrix``, tested in ``tests/test_lifting_line_check.py``).

Printed per strip count N (whole span): C_L / alpha (per radian) and the strip circulation
at 2y/b = 0.5, 0.9 and 0.95 over its root value (elliptic loading: 0.866, 0.436, 0.312).
Writes JSON with ``--json`` (atomically).
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from kutta_joukowski import segment_velocity_matrix
from wing_drag import cambered_elliptic_wing, solve_wing

import diffprop  # noqa: F401  (float64)
from diffprop.bem import solver
from diffprop.io.output import atomic_write_text

ALPHA_DEG = 4.0
STATIONS = (0.5, 0.9, 0.95)          # 2y/b where the normalised circulation is reported


def _normalised(eta, gamma):
    root = np.interp(0.0, eta, gamma)
    return [float(v) for v in np.interp(STATIONS, eta, gamma) / root]


def panel_wing(n_span, aspect_ratio, kutta, n_chord=20, thickness_ratio=0.06):
    """C_L / alpha and the normalised strip circulation of the panel solution."""
    nodes, wake, span, area = cambered_elliptic_wing(n_chord, n_span, aspect_ratio,
                                                     thickness_ratio, 0.0)
    flow, lift, _ = solve_wing(nodes, wake, ALPHA_DEG, kutta)
    a = np.radians(ALPHA_DEG)
    y = nodes[0, :, 1]
    eta = (y[1:] + y[:-1]) / span
    return {"CL_per_rad": float(lift.sum() / (0.5 * area) / a),
            "G_over_root": _normalised(eta, np.asarray(flow.wake_jump)),
            "kutta_converged": bool(flow.kutta_converged)}


def vlm_wing(n_span, aspect_ratio, collocation, n_chord=8):
    """C_L / alpha and the normalised strip circulation of the vortex lattice (module doc)."""
    span = aspect_ratio * np.pi / 4.0
    theta = np.pi * np.linspace(0.0, 1.0, n_span + 1)
    y = -0.5 * span * np.cos(theta)
    y_cp = (0.5 * (y[1:] + y[:-1]) if collocation == "midpoint"
            else -0.5 * span * np.cos(0.5 * (theta[1:] + theta[:-1])))
    chord = lambda v: np.sqrt(np.clip(1.0 - (2.0 * v / span) ** 2, 0.0, None))  # noqa: E731
    s = np.linspace(0.0, 1.0, n_chord + 1)
    x_nodes = chord(y)[None] * (s[:, None] - 0.25)                        # (NC+1, NS+1)
    x_cp = chord(y_cp)[None] * (s[:-1, None] + 0.75 / n_chord - 0.25)     # (NC, NS)
    points = np.stack([x_cp, np.broadcast_to(y_cp, x_cp.shape), np.zeros_like(x_cp)], -1)
    x_bound = x_nodes[:-1] + 0.25 * (x_nodes[1:] - x_nodes[:-1])          # (NC, NS+1)

    def corner(cols):
        xb = x_bound[:, cols]
        return np.stack([xb, np.broadcast_to(y[cols], xb.shape), np.zeros_like(xb)],
                        -1).reshape(-1, 3)

    a, b = corner(slice(0, -1)), corner(slice(1, None))
    far = np.array([1e4, 0.0, 0.0])
    p = points.reshape(-1, 3)
    w = (segment_velocity_matrix(p, a, b) + segment_velocity_matrix(p, b, b + far)
         + segment_velocity_matrix(p, a + far, a))[..., 2]
    alpha = np.radians(ALPHA_DEG)
    gamma = np.linalg.solve(w, np.full(p.shape[0], -np.sin(alpha)))
    strip = gamma.reshape(n_chord, n_span).sum(0)
    cl = 2.0 * np.sum(strip * np.diff(y)) / (np.pi * span / 4.0)
    return {"CL_per_rad": float(cl / alpha), "G_over_root": _normalised(2.0 * y_cp / span, strip)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--aspect-ratio", type=float, default=8.0)
    ap.add_argument("--panel-strips", default="12,24,48,96",
                    help="strip counts (whole span) of the panel runs; '' for none")
    ap.add_argument("--vlm-strips", default="12,24,48,96,192,384",
                    help="strip counts (whole span) of the VLM runs; '' for none")
    ap.add_argument("--kutta", nargs="+", default=["linear", "pressure"],
                    choices=solver.KUTTA_CONDITIONS)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    rows = []

    def show(row):
        rows.append(row)
        g = " / ".join(f"{v:.4f}" for v in row["G_over_root"])
        print(f"AR {row['aspect_ratio']:g} {row['method']:<22s} N {row['strips']:4d}  "
              f"CL/alpha {row['CL_per_rad']:.4f}  G/G_root at {STATIONS}: {g}", flush=True)

    for kutta in args.kutta:
        for n in (int(v) for v in args.panel_strips.split(",") if v):
            show({"method": f"panel, {kutta} Kutta", "strips": n,
                  "aspect_ratio": args.aspect_ratio,
                  **panel_wing(n, args.aspect_ratio, kutta)})
    for collocation in ("midpoint", "semicircle"):
        for n in (int(v) for v in args.vlm_strips.split(",") if v):
            show({"method": f"VLM, {collocation}", "strips": n,
                  "aspect_ratio": args.aspect_ratio,
                  **vlm_wing(n, args.aspect_ratio, collocation)})
    if args.json:
        atomic_write_text(args.json, json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
