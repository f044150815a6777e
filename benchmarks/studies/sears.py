"""Time stepping against the Sears function: a high-aspect-ratio wing in a convected
sinusoidal gust (issue 28 item 3; diffprop.bem.time_stepping).

    python benchmarks/studies/sears.py [--k 0.1,0.3,0.5,1,2,3] [--kutta pressure linear]
        [--aspect-ratio 40] [--steps-per-period 32] [--json FILE]

Rectangular wing of chord c = 1 (mid-chord on x = 0), NACA 0008, the chord closing
elliptically over the outer chord of each tip, 16 panels per side (cosine) x 24 strips
(cosine), U = 1, gust w = w0 sin(omega (t - x / U)), w0 = 0.01 U, k = omega c / (2 U). The
sheet holds 3 periods of shed wake (rows one step apart, the first half a step), 5 periods
are run from rest and the last one analysed. Ours: the lift's first harmonic over the
quasi-steady lift of the same wing in a uniform upwash w0 (so the 3-D lift slope cancels
at k -> 0), against the 2-D Sears function S(k) = 2 / (pi k [H0^(2)(k) - i H1^(2)(k)])
(mid-chord reference). Printed per Kutta form and k: |S| ours and Sears, their ratio, the
phases and the periodicity (change of the harmonic over the last period). The same
configuration as tests/test_time_stepping.py. Writes JSON with ``--json`` (atomically).
"""

from __future__ import annotations

import argparse
import json

import jax
import jax.numpy as jnp
import numpy as np
from scipy import special

import diffprop  # noqa: F401  (float64)
from diffprop.bem import solver
from diffprop.bem import time_stepping as ts
from diffprop.io.output import atomic_write_text

GUST = 0.01
WAKE_PERIODS, PERIODS = 3, 5


def sears(k):
    return 2.0 / (np.pi * k * (special.hankel2(0, k) - 1j * special.hankel2(1, k)))


def rectangular_wing(n_chord, n_span, aspect_ratio, thickness_ratio=0.08, tip_chords=1.0):
    span = aspect_ratio
    y = -0.5 * span * np.cos(np.linspace(0.0, np.pi, n_span + 1))
    edge = 1.0 - 2.0 * tip_chords / span
    u = np.clip((np.abs(2.0 * y / span) - edge) / (1.0 - edge), 0.0, 1.0)
    chord = np.sqrt(1.0 - u**2)
    xc = 0.5 * (1.0 - np.cos(np.pi * np.arange(n_chord + 1) / n_chord))
    half = 5.0 * thickness_ratio * (0.2969 * np.sqrt(xc) - 0.1260 * xc - 0.3516 * xc**2
                                    + 0.2843 * xc**3 - 0.1036 * xc**4)
    xs = np.concatenate([xc[::-1], xc[1:]])
    zs = np.concatenate([-half[::-1], half[1:]])
    x = (xs[:, None] - 0.5) * chord[None]
    nodes = np.stack([x, np.broadcast_to(y, x.shape), zs[:, None] * chord[None]], -1)
    return jnp.asarray(nodes), float(np.sum(np.diff(y) * 0.5 * (chord[1:] + chord[:-1])))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--k", default="0.1,0.3,0.5,1,2,3")
    ap.add_argument("--kutta", nargs="+", default=["pressure", "linear"],
                    choices=["pressure", "linear"])
    ap.add_argument("--aspect-ratio", type=float, default=40.0)
    ap.add_argument("--steps-per-period", type=int, default=32)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    steps = args.steps_per_period
    nodes, area = rectangular_wing(16, 24, args.aspect_ratio)
    base = solver.BemBody((nodes,), None, 1)
    panels = solver.body_panels(base)
    mats = solver.assemble_body(base, solver.NearLists(solver.body_near_pairs(base), None),
                                panels)
    factors = solver.factorise(mats.dipole)
    steady = solver.BemBody((nodes,), ts.stepped_flat_wake(nodes[0], 1.0, 100.0 / 60, 60), 1)
    flow = solver.solve_flow(
        steady, mats, factors, jnp.broadcast_to(jnp.array([1.0, 0.0, GUST]),
                                                panels.centroids.shape),
        solver.assemble_wake(steady, solver.near_lists(steady), panels), density=1.0,
        kutta="linear", panels=panels)
    lift_qs = float(solver.integrate_forces(panels, flow.pressure)[0][2])
    rows_out = []
    x = np.asarray(panels.centroids[:, 0])
    for k in (float(v) for v in args.k.split(",")):
        omega = 2.0 * k
        dt = 2.0 * np.pi / omega / steps
        body = solver.BemBody((nodes,), ts.stepped_flat_wake(nodes[0], 1.0, dt,
                                                             WAKE_PERIODS * steps), 1)
        system = ts.time_stepping_system(
            body, mats, factors, ts.row_wake_matrix(body, ts.row_near_pairs(body, panels),
                                                    panels))
        t = np.arange(PERIODS * steps) * dt
        inflow = np.zeros((t.size, x.size, 3))
        inflow[..., 0] = 1.0
        inflow[..., 2] = GUST * np.sin(omega * (t[:, None] - x[None]))
        for kutta in args.kutta:
            hist = ts.time_step(body, system, jnp.asarray(inflow), dt, density=1.0,
                                panels=panels, keep_velocity=False, kutta=kutta)
            lift = np.asarray(jax.vmap(
                lambda p: solver.integrate_forces(panels, p)[0][2])(hist.pressure))
            c = complex(ts.first_harmonic(lift, steps))
            c0 = complex(ts.first_harmonic(lift[:-steps], steps))
            ours, ref = 1j * c / lift_qs, sears(k)
            row = {"kutta": kutta, "k": k, "S_ours_abs": abs(ours), "S_sears_abs": abs(ref),
                   "amplitude_ratio": abs(ours) / abs(ref),
                   "phase_ours_deg": float(np.degrees(np.angle(ours))),
                   "phase_sears_deg": float(np.degrees(np.angle(ref))),
                   "periodicity": abs(c - c0) / abs(c),
                   "kutta_converged": bool(hist.kutta_converged)}
            rows_out.append(row)
            print(f"{kutta:8s} k {k:4.2f}  |S| {row['S_ours_abs']:.4f} (Sears "
                  f"{row['S_sears_abs']:.4f}, ratio {row['amplitude_ratio']:.3f})  phase "
                  f"{row['phase_ours_deg']:7.2f} deg (Sears {row['phase_sears_deg']:7.2f})  "
                  f"periodic {row['periodicity']:.1e}", flush=True)
    if args.json:
        atomic_write_text(args.json, json.dumps(
            {"aspect_ratio": args.aspect_ratio, "steps_per_period": steps,
             "lift_slope_3d": lift_qs / (0.5 * area * GUST), "rows": rows_out},
            indent=2))


if __name__ == "__main__":
    main()
