"""Lifting-line check of the panel solution's forces (docs/validation.md, "What we tried":
"Is the torque gap a pressure-integration error?").

    python benchmarks/studies/kutta_joukowski.py [--case dtmb4119] [--panels 20,24] [--J 0.5,0.833]
        [--lifting-line 0.25,0.5] [--wake aligned] [--kutta pressure] [--json FILE]

The panel solver gives thrust and torque by pressure integration (paper eq. 8). This script
recomputes them from the same solution by Kutta-Joukowski on a lifting line, so that a
spurious pressure drag (an under-resolved leading-edge suction, say) would show as a gap:

* bound vortex: the key blade's mean line (the midpoint of face and back nodes) at a chord
  fraction (arc length from the leading edge; the nearest mean-line node), one straight
  segment per strip carrying that strip's trailing-edge potential jump Gamma = Delta phi;
* trailing vortices: from each node of the lifting line along the mean line to the trailing
  edge, then along the solver's own wake sheet (the same nodes, aligned or undisturbed),
  with strength Gamma_{j-1} - Gamma_j (Gamma = 0 beyond root and tip: the root edge leaves a
  hub vortex, as the panel wake's root edge does);
* all Z blades; no hub (so the root strips are not comparable: the root vortex lies on the
  hub's surface, which the lifting line does not have);
* induced velocity u at each strip's centre on the lifting line by Biot-Savart (Katz &
  Plotkin 2001, eq. 10.115, straight segments), the local velocity V = V_in + u with
  V_in = V_A e_x - Omega x r;
* strip force F = rho Gamma V x dl (Kutta-Joukowski), T = -F_x, Q = rotation (r x F)_x, as the
  solver's pressure forces (diffprop.bem.forces).

Printed per J: the inviscid KT, 10 KQ, eta of both, and per strip the ratio of the pressure
force to the Kutta-Joukowski one, the potential jump between the trailing-edge panels
(phi_back - phi_face, the section's circulation as the surface velocities see it) over the
wake's jump Gamma (the pressure Kutta makes them differ; the linear Kutta makes them equal),
the induced velocities and the force's angle from the shaft
axis, atan((Q/r)/T), which for a force normal to the local flow is the hydrodynamic pitch
angle. Writes JSON with ``--json`` (atomically).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

import diffprop  # noqa: F401  (float64)
from diffprop.bem import openwater as ow
from diffprop.bem import solver
from diffprop.bem.kinematics import blade_rotations, inflow_velocity
from diffprop.io.mesh_case import mesh_options
from diffprop.io.output import atomic_write_text

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/, for _report
from _report import load_openwater  # noqa: E402


def segment_velocity_matrix(points, starts, ends, core=1e-9):
    """Velocity (P, S, 3) induced at ``points`` (P, 3) by each straight vortex segment
    start -> end (S, 3) of unit circulation (right-handed about start -> end):
    u = 1/(4 pi) (r1 x r2)/|r1 x r2|^2 r0 . (r1/|r1| - r2/|r2|) (Katz & Plotkin eq. 10.115),
    zero within ``core`` (relative to the segment length) of a segment's line."""
    r1 = points[:, None, :] - starts[None]
    r2 = points[:, None, :] - ends[None]
    r0 = (ends - starts)[None]
    cross = np.cross(r1, r2)
    cross2 = np.sum(cross**2, -1)
    n1, n2 = np.linalg.norm(r1, axis=-1), np.linalg.norm(r2, axis=-1)
    ok = (cross2 > core**2 * np.sum(r0**2, -1)) & (n1 > 0) & (n2 > 0)
    proj = (np.sum(r0 * r1, -1) / np.where(ok, n1, 1.0)
            - np.sum(r0 * r2, -1) / np.where(ok, n2, 1.0))
    k = np.where(ok, proj / np.where(ok, cross2, 1.0), 0.0)
    return k[..., None] * cross / (4.0 * np.pi)


def segment_velocity(points, starts, ends, strengths, core=1e-9):
    """Velocity (P, 3) induced at ``points`` (P, 3) by straight vortex segments start -> end
    (S, 3) of circulation ``strengths`` (S,): :func:`segment_velocity_matrix` summed."""
    return np.einsum("s,psa->pa", strengths,
                     segment_velocity_matrix(points, starts, ends, core))


def lifting_line(blade_nodes, wake_nodes, gamma, chord_fraction):
    """Vortex segments (starts, ends, strengths) of the key blade's lifting line and its
    trailing system, and the lifting-line nodes (MC+1, 3). ``gamma`` is the bound
    circulation per strip, right-handed about the root -> tip direction."""
    nc = (blade_nodes.shape[0] - 1) // 2
    mean = 0.5 * (blade_nodes[nc::-1] + blade_nodes[nc:])     # (NC+1, MC+1, 3), LE -> TE
    arc = np.concatenate([np.zeros((1, mean.shape[1])),
                          np.cumsum(np.linalg.norm(np.diff(mean, axis=0), axis=-1), 0)])
    arc = arc / np.where(arc[-1] > 0, arc[-1], 1.0)
    k0 = np.argmin(np.abs(arc - chord_fraction), axis=0)
    cols = np.arange(mean.shape[1])
    line = mean[k0, cols]
    outer = np.concatenate([[0.0], gamma, [0.0]])
    starts, ends, strengths = [line[:-1]], [line[1:]], [gamma]
    for j in cols:          # the trailing line of node j (25 columns, not panels)
        path = np.concatenate([mean[k0[j]:, j], wake_nodes[1:, j]])
        starts.append(path[:-1])
        ends.append(path[1:])
        strengths.append(np.full(len(path) - 1, outer[j] - outer[j + 1]))
    return np.concatenate(starts), np.concatenate(ends), np.concatenate(strengths), line


def bound_circulation(blade_nodes, wake_jump):
    """The trailing-edge jump Delta phi = phi_back - phi_face as circulation right-handed
    about root -> tip: the sign of the section loop face TE -> LE -> back TE's vector area
    along the strip direction."""
    j = blade_nodes.shape[1] // 2
    loop = blade_nodes[:, j]
    area = 0.5 * np.sum(np.cross(loop, np.roll(loop, -1, axis=0)), axis=0)
    span = blade_nodes[blade_nodes.shape[0] // 2, j + 1] - blade_nodes[blade_nodes.shape[0] // 2, j]
    return np.sign(area @ span) * wake_jump


def compare(model, point, conditions, chord_fraction):
    """Pressure-integrated against Kutta-Joukowski strip forces for one solved point."""
    prop, mesh = model.propeller, model.mesh
    body = ow.bem_body(mesh, point.wake_nodes)
    panels = solver.body_panels(body)
    blade = np.asarray(mesh.blade_nodes)
    nc2, mc = blade.shape[0] - 1, blade.shape[1] - 1
    nbl = nc2 * mc
    rot, z = mesh.rotation, prop.blades
    rho, n, d = conditions.density_kg_m3, conditions.shaft_speed_rps, prop.diameter_m
    va = point.advance_ratio * n * d
    force = (-np.asarray(point.flow.pressure)[:nbl, None] * np.asarray(panels.normals)[:nbl]
             * np.asarray(panels.areas)[:nbl, None])
    centroids = np.asarray(panels.centroids)[:nbl]
    t_p = -force[:, 0].reshape(-1, mc).sum(0)
    q_p = rot * np.cross(centroids, force)[:, 0].reshape(-1, mc).sum(0)
    gamma = bound_circulation(blade, np.asarray(point.flow.wake_jump))
    starts, ends, strengths, line = lifting_line(blade, np.asarray(point.wake_nodes), gamma,
                                                 chord_fraction)
    centres = 0.5 * (line[1:] + line[:-1])
    induced = np.zeros_like(centres)
    for r in np.asarray(blade_rotations(z)):        # the Z blades
        induced += segment_velocity(centres, starts @ r.T, ends @ r.T, strengths)
    v_in = np.asarray(inflow_velocity(centres, va, n, rot))
    f_kj = rho * gamma[:, None] * np.cross(v_in + induced, line[1:] - line[:-1])
    t_kj = -f_kj[:, 0]
    q_kj = rot * np.cross(centres, f_kj)[:, 0]
    potential = np.asarray(point.flow.potential)[:nbl].reshape(nc2, mc)
    section_jump = (potential[-1] - potential[0]) / np.asarray(point.flow.wake_jump)
    radius = np.linalg.norm(centres[:, 1:], axis=1)
    e_theta = np.stack([np.zeros(mc), -centres[:, 2], centres[:, 1]], 1) / radius[:, None]
    kt = lambda t: z * t / (rho * n**2 * d**4)          # noqa: E731
    kq = lambda q: z * q / (rho * n**2 * d**5)          # noqa: E731
    eta = lambda t, q: point.advance_ratio * kt(t) / (2 * np.pi * kq(q))   # noqa: E731
    return {
        "chord_fraction": chord_fraction,
        "KT_pressure": float(kt(t_p.sum())), "10KQ_pressure": float(10 * kq(q_p.sum())),
        "eta_pressure": float(eta(t_p.sum(), q_p.sum())),
        "KT_KJ": float(kt(t_kj.sum())), "10KQ_KJ": float(10 * kq(q_kj.sum())),
        "eta_KJ": float(eta(t_kj.sum(), q_kj.sum())),
        "r_R": (radius / (0.5 * d)).tolist(),
        "T_ratio": (t_p / t_kj).tolist(), "Q_ratio": (q_p / q_kj).tolist(),
        "section_jump_over_wake_jump": section_jump.tolist(),
        "ua_over_VA": (induced[:, 0] / va).tolist(),
        "ut_over_omega_r": (-rot * np.sum(induced * e_theta, 1)
                            / (2 * np.pi * n * radius)).tolist(),
        "angle_KJ_deg": np.degrees(np.arctan2(q_kj / radius, t_kj)).tolist(),
        "angle_pressure_deg": np.degrees(np.arctan2(q_p / radius, t_p)).tolist(),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="dtmb4119")
    ap.add_argument("--panels", default=None, help="NC,MC (default: the case's mesh)")
    ap.add_argument("--J", default="0.5,0.833")
    ap.add_argument("--lifting-line", default="0.25,0.5",
                    help="chord fractions of the bound vortex, from the leading edge")
    ap.add_argument("--wake", default=None, choices=("aligned", "undisturbed"))
    ap.add_argument("--kutta", default=None, choices=solver.KUTTA_CONDITIONS)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    case, prop, owc = load_openwater(args.case)
    panels = tuple(int(v) for v in args.panels.split(",")) if args.panels else None
    options = ow.resolve_options(prop, mesh_options(case, panels=panels))
    settings = dataclasses.replace(owc.settings, wake_pitch=args.wake or owc.settings.wake_pitch,
                                   kutta=args.kutta or owc.settings.kutta)
    model = ow.prepare(prop, options)
    rows = []
    for j in (float(v) for v in args.J.split(",")):
        point = ow.solve_point(model, j, owc.conditions, settings)
        for frac in (float(v) for v in args.lifting_line.split(",")):
            row = {"J": j, "mesh": f"{options.chordwise_panels},{options.radial_panels}",
                   "wake_pitch": settings.wake_pitch, "kutta": settings.kutta,
                   **compare(model, point, owc.conditions, frac)}
            rows.append(row)
            print(f"J {j:.3f} mesh {row['mesh']} {settings.kutta} Kutta, {settings.wake_pitch} "
                  f"wake, lifting line at {frac:.2f} c: inviscid KT / 10KQ / eta  pressure "
                  f"{row['KT_pressure']:.4f} / {row['10KQ_pressure']:.4f} / "
                  f"{row['eta_pressure']:.3f}   Kutta-Joukowski {row['KT_KJ']:.4f} / "
                  f"{row['10KQ_KJ']:.4f} / {row['eta_KJ']:.3f}")
            print("   r/R   T_p/T_KJ  Q_p/Q_KJ  jump_TE/Gamma  ua/VA  ut/(omega r)  angle KJ  "
                  "pressure (deg)")
            for i in range(0, len(row["r_R"]), 3):
                print(f"  {row['r_R'][i]:.3f}  {row['T_ratio'][i]:8.3f}  {row['Q_ratio'][i]:8.3f}"
                      f"  {row['section_jump_over_wake_jump'][i]:13.4f}"
                      f"  {row['ua_over_VA'][i]:6.3f}  {row['ut_over_omega_r'][i]:10.4f}"
                      f"  {row['angle_KJ_deg'][i]:8.2f}  {row['angle_pressure_deg'][i]:8.2f}")
    if args.json:
        atomic_write_text(args.json, json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
