"""Strip boundary-layer check of the friction correction (docs/validation.md, "What we tried":
"Is it friction?").

    python benchmarks/studies/strip_boundary_layer.py [--case dtmb4119] [--panels 20,24]
        [--J 0.5,0.7,0.833,0.9,1.0,1.1] [--json FILE]

The solver's viscous correction is a strip friction line (ITTC-57 C_F at the strip Reynolds
number times Hoerner's form factor, ``diffprop.bem.forces``): the same section drag at every
J. docs/validation.md reads the torque error's change of sign along the curve (too low at J = 0.5,
too high at 0.833 and 0.9) as a loading-dependent profile drag that such a line cannot have.
This script tests that reading with the textbook integral boundary layer of a 2-D section,
run on each strip's own computed surface-speed distribution (no coupling back to the
potential flow; a diagnostic, not a solver option):

* each strip's chordwise panel row, from its stagnation point (where the surface velocity's
  component along the row changes sign, interpolated) to the trailing edge on face and back,
  edge speed U_e the velocity's component along the row at the panel centroids (blade
  frame; the swept-wing independence principle) or, as a variant, the whole speed |V|; arc
  length s along them;
* laminar: Thwaites' method, theta^2 = 0.45 nu / U_e^6 int_0^s U_e^5 ds
  (Thwaites 1949; White, Viscous Fluid Flow, 3rd ed., eq. 4-134), lambda = theta^2 U_e' / nu;
* transition (``michel``): Michel's criterion Re_theta >= 1.174 (1 + 22 400 / Re_s) Re_s^0.46
  (Michel 1951; Cebeci & Bradshaw 1977), or laminar separation lambda < -0.09; or
  (``turbulent``) fully turbulent from the stagnation point;
* turbulent: Head's entrainment method with the Ludwieg-Tillmann skin friction
  (Head 1958; White eq. 6-111 .. 6-115; Cebeci & Cousteix), H = 1.4 at transition,
  integrated by ``scipy.integrate.solve_ivp`` on a pchip U_e(s). H is held at or below 2.4
  (turbulent separation; the strips where it is reached are counted);
* drag: Squire-Young at the last station of each side,
  C_D = sum over both sides of 2 (theta / c) (U_e / V_R)^((H + 5) / 2) (Squire & Young 1938),
  V_R = sqrt(V_A^2 + (2 pi n r)^2) the section inflow speed of the friction line.

Each strip's friction traction (its direction along the local flow and its chordwise spread
as the solver has them) is then scaled by C_D,BL / (2 C_F (1 + k)), and KT, KQ recomputed
from the inviscid pressure forces plus that friction, by the solver's own
``ow.point_forces(..., strip_friction=C_D / 2)``. Also printed: the pressure force within
1 % of the chord of the leading edge (the leading-edge suction's share).

scipy's cumulative trapezoid, ODE solver and pchip are used rather than hand-written steps;
the method is cheap (a few ms per strip) and runs in numpy because it is a post-processing
check, not part of the differentiated chain.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from scipy.integrate import cumulative_trapezoid, solve_ivp
from scipy.interpolate import PchipInterpolator

import diffprop  # noqa: F401  (float64)
from diffprop._pytree import replace as pytree_replace
from diffprop.bem import openwater as ow
from diffprop.bem import solver
from diffprop.bem.forces import section_friction
from diffprop.io.mesh_case import mesh_options
from diffprop.io.output import atomic_write_text

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/, for _report
from _report import load_openwater  # noqa: E402

H_SEPARATION = 2.4          # Head's method: turbulent separation at H of about 2.4 (White 6-8)
H_TRANSITION = 1.4          # shape factor of a young turbulent layer


def arc_length(points):
    """Cumulative arc length along axis 0 of ``points`` (K, ..., 3), from 0."""
    steps = np.linalg.norm(np.diff(points, axis=0), axis=-1)
    return np.concatenate([np.zeros((1,) + steps.shape[1:]), np.cumsum(steps, axis=0)])


def thwaites(s, ue, nu):
    """Thwaites' laminar momentum thickness theta(s) and parameter lambda(s) for an edge speed
    ue(s) that starts at a stagnation point (s[0] = 0, ue[0] = 0): theta^2 = 0.45 nu ue^-6
    int ue^5 ds, with the stagnation value 0.075 nu / ue'(0) (Hiemenz flow in Thwaites' form).
    """
    s, ue = np.asarray(s, float), np.asarray(ue, float)
    integral = cumulative_trapezoid(ue**5, s, initial=0.0)
    theta2 = np.empty_like(s)
    theta2[1:] = 0.45 * nu * integral[1:] / ue[1:]**6
    theta2[0] = 0.075 * nu / (ue[1] / s[1])
    lam = theta2 * np.gradient(ue, s) / nu
    return np.sqrt(theta2), lam


def michel_transition(s, ue, theta, lam, nu):
    """First station index where Michel's criterion or laminar separation (lambda < -0.09)
    is met, or None for a laminar layer to the end."""
    re_s = ue * s / nu
    re_theta = ue * theta / nu
    with np.errstate(divide="ignore", invalid="ignore"):
        crit = 1.174 * (1.0 + 22400.0 / re_s) * re_s**0.46
    hit = (re_theta >= crit) | (lam < -0.09)
    hit[0] = False
    idx = np.flatnonzero(hit)
    return int(idx[0]) if idx.size else None


def head_h1(h):
    """Head's entrainment shape factor H1(H) (Cebeci & Bradshaw's fit)."""
    h = np.maximum(h, 1.11)
    return np.where(h <= 1.6, 3.3 + 0.8234 * (h - 1.1)**-1.287,
                    3.3 + 1.5501 * (h - 0.6778)**-3.064)


def head_h(h1):
    """The inverse of :func:`head_h1`."""
    h1 = np.maximum(h1, 3.3 + 1e-9)
    return np.where(h1 >= 5.3, 1.1 + ((h1 - 3.3) / 0.8234)**(-1 / 1.287),
                    0.6778 + ((h1 - 3.3) / 1.5501)**(-1 / 3.064))


def head_turbulent(s, ue, nu, s0, theta0, h0=H_TRANSITION):
    """Head's method from s0 (momentum thickness theta0, shape factor h0) to s[-1]:
    d theta/ds = C_f/2 - (H + 2) theta U'/U,  d(U theta H1)/ds = U 0.0306 (H1 - 3)^-0.6169,
    C_f = 0.246 10^(-0.678 H) Re_theta^-0.268 (Ludwieg-Tillmann). Returns theta, H at s[-1]
    and where H first reached the separation value (None: nowhere; beyond it H is held)."""
    u = PchipInterpolator(s, ue)
    du = u.derivative()

    def rhs(x, y):
        theta, h1 = y
        ux, dux = float(u(x)), float(du(x))
        h = min(float(head_h(h1)), H_SEPARATION)
        re_theta = max(ux * theta / nu, 50.0)
        cf = 0.246 * 10.0**(-0.678 * h) * re_theta**-0.268
        dtheta = cf / 2 - (h + 2) * theta * dux / ux
        entrain = 0.0306 * max(h1 - 3.0, 1e-6)**-0.6169
        dh1 = (entrain - h1 * dux * theta / ux - h1 * dtheta) / theta
        return [dtheta, dh1]

    def separation(x, y):
        return float(head_h(y[1])) - H_SEPARATION

    if s[-1] <= s0:
        return theta0, h0, None
    sol = solve_ivp(rhs, (s0, s[-1]), [theta0, float(head_h1(h0))], method="RK45",
                    rtol=1e-8, atol=1e-12, events=separation)
    theta, h1 = sol.y[:, -1]
    hits = sol.t_events[0]
    return theta, min(float(head_h(h1)), H_SEPARATION), (float(hits[0]) if hits.size else None)


def side_layer(s, ue, nu, transition="michel"):
    """Boundary layer of one side from the stagnation point: (theta, H) at its last station,
    the transition position as a fraction of the side's length (0: at the stagnation point,
    1: laminar throughout) and the turbulent separation's (None: attached to the end)."""
    theta, lam = thwaites(s, ue, nu)
    i = 1 if transition == "turbulent" else michel_transition(s, ue, theta, lam, nu)
    if i is None:    # laminar to the end: Thwaites' H(lambda) (White eq. 4-136)
        la = float(np.clip(lam[-1], -0.09, 0.25))
        h = 2.61 - 3.75 * la + 5.24 * la**2 if la >= 0 else 2.088 + 0.0731 / (la + 0.14)
        return theta[-1], h, 1.0, None
    th, h, sep = head_turbulent(s, ue, nu, s[i], theta[i])
    return (th, h, (s[i] if transition != "turbulent" else 0.0) / s[-1],
            None if sep is None else sep / s[-1])


def squire_young(theta, h, ue_end, v_ref, chord):
    """Section drag of one side, 2 (theta / c) (U_e / V)^((H + 5) / 2) (Squire & Young 1938)."""
    return 2.0 * theta / chord * (ue_end / v_ref)**((h + 5.0) / 2.0)


def strip_drag(centroids, velocity, chord, v_ref, nu, transition="michel", edge="chordwise"):
    """Section drag C_D of one strip from its chordwise row of panel centroids (K, 3) and
    surface velocities (K, 3), ordered round the section (trailing edge -> leading edge ->
    trailing edge). Returns C_D, the transition fractions (side before / after the
    stagnation point) and the turbulent separation positions (fractions, or None); NaN
    where the row has no stagnation point."""
    k = centroids.shape[0]
    tangent = np.gradient(centroids, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1)[:, None]
    along = np.sum(velocity * tangent, axis=1)
    speed = np.abs(along) if edge == "chordwise" else np.linalg.norm(velocity, axis=1)
    arc = arc_length(centroids)
    changes = np.flatnonzero(along[:-1] * along[1:] <= 0)
    if changes.size == 0:
        return np.nan, (np.nan, np.nan), (None, None)
    k0 = int(changes[np.argmin(np.abs(changes + 0.5 - k / 2))])
    f = along[k0] / (along[k0] - along[k0 + 1])
    s0 = arc[k0] + f * (arc[k0 + 1] - arc[k0])
    sides = ((np.concatenate([[0.0], s0 - arc[k0::-1]]), np.concatenate([[0.0], speed[k0::-1]])),
             (np.concatenate([[0.0], arc[k0 + 1:] - s0]), np.concatenate([[0.0], speed[k0 + 1:]])))
    cd, xtr, sep = 0.0, [], []
    for s, ue in sides:
        theta, h, x, separated = side_layer(s, ue, nu, transition)
        cd += squire_young(theta, h, ue[-1], v_ref, chord)
        xtr.append(x)
        sep.append(separated)
    return cd, tuple(xtr), tuple(sep)


def leading_edge_mask(centroids, fraction):
    """Mask (K, M) of the panels within ``fraction`` of each section's half perimeter (arc
    length along the centroid row, rows ordered TE -> LE -> TE) of the leading edge."""
    nk = centroids.shape[0]
    arc = arc_length(centroids)
    s_le = 0.5 * (arc[nk // 2 - 1] + arc[nk // 2])
    return np.abs(arc - s_le) < fraction * arc[-1] / 2


def check_point(model, point, conditions, leading_edge=0.01):
    """The friction line's and the strip boundary layer's KT, KQ at one solved point, and
    the pressure force within ``leading_edge`` of the chord of the leading edge; all forces
    by the solver's own ``ow.point_forces``."""
    prop, mesh = model.propeller, model.mesh
    j = float(point.advance_ratio)
    panels = solver.body_panels(ow.bem_body(mesh, point.wake_nodes))
    blade = np.asarray(mesh.blade_nodes)
    nk, mc = blade.shape[0] - 1, blade.shape[1] - 1
    nbl = nk * mc
    vr = np.asarray(ow.section_speed(model, j, conditions))
    re = np.asarray(ow.section_reynolds(model, j, conditions, vr))
    chord = np.asarray(model.strips.chord_m)
    nu = vr * chord / re
    line = np.asarray(section_friction(re, model.strips.thickness_ratio,
                                       conditions.friction_line))          # per side

    def coefficients(flow, strip_friction=None, friction=True):
        f = ow.point_forces(model, flow, panels, j, conditions, friction=friction,
                            strip_friction=strip_friction)
        return float(f.thrust_coefficient), float(f.torque_coefficient)

    forces = point.forces
    out = {"J": j, "KT_inviscid": float(forces.thrust_coefficient_inviscid),
           "10KQ_inviscid": 10 * float(forces.torque_coefficient_inviscid),
           "KT_ittc57": float(forces.thrust_coefficient),
           "10KQ_ittc57": 10 * float(forces.torque_coefficient)}
    cen = np.asarray(panels.centroids)[:nbl].reshape(nk, mc, 3)
    v = np.asarray(point.flow.velocity)[:nbl].reshape(nk, mc, 3)
    near = np.zeros(panels.areas.shape[0])
    near[:nbl] = leading_edge_mask(cen, leading_edge).reshape(-1)
    kt_le, kq_le = coefficients(pytree_replace(point.flow, pressure=point.flow.pressure * near),
                                friction=False)
    out["leading_edge_1pc"] = {"KT": kt_le, "10KQ": 10 * kq_le}
    r_r = np.asarray(model.strips.radius_m) / float(prop.radius_m)
    for edge, mode in EDGES_MODES:
        rows = [strip_drag(cen[:, i], v[:, i], chord[i], vr[i], nu[i], mode, edge)
                for i in range(mc)]
        cd = np.array([r[0] for r in rows])
        kt, kq = coefficients(point.flow, np.where(np.isfinite(cd), cd / 2, line))
        seps = [x for r in rows for x in r[2] if x is not None]
        out[f"{mode}_{edge}"] = {
            "KT": kt, "10KQ": 10 * kq, "eta": j * kt / (2 * np.pi * kq),
            "strips_without_stagnation": int(np.sum(~np.isfinite(cd))),
            "strips_separated": int(sum(any(x is not None for x in r[2]) for r in rows)),
            "earliest_separation": min(seps, default=None),
            "strip": [{"r_R": float(r_r[i]), "CD_bl": float(cd[i]), "CD_line": float(2 * line[i]),
                       "transition_face_back": [float(x) for x in rows[i][1]],
                       "separation_face_back": list(rows[i][2])} for i in range(mc)]}
    return out


#: the boundary-layer variants: (edge speed, transition), the first two printed in full
EDGES_MODES = (("chordwise", "turbulent"), ("chordwise", "michel"),
               ("speed", "turbulent"), ("speed", "michel"))

MEASURED = {0.5: (0.280, 0.46), 0.7: (0.205, 0.36), 0.833: (0.150, 0.28), 0.9: (0.125, 0.24),
            1.0: (0.075, 0.18), 1.1: (0.030, 0.11)}   # dtmb4119_openwater.csv, set OpenProp


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="dtmb4119")
    ap.add_argument("--panels", default=None, metavar="NC,MC")
    ap.add_argument("--J", default="0.5,0.7,0.833,0.9,1.0,1.1")
    ap.add_argument("--json", default=None, metavar="FILE")
    args = ap.parse_args(argv)
    case, prop, owc = load_openwater(args.case)
    panels = tuple(int(x) for x in args.panels.split(",")) if args.panels else None
    opts = ow.resolve_options(prop, mesh_options(case, panels=panels))
    model = ow.prepare(prop, opts)
    points, pitch = [], None
    for j in (float(x) for x in args.J.split(",")):
        p = ow.solve_point(model, j, owc.conditions, owc.settings, initial_wake_pitch=pitch)
        pitch = p.wake_pitch_m if owc.settings.wake_pitch == "aligned" else None
        points.append(check_point(model, p, owc.conditions))
    print("J      friction line: KT 10KQ eta (errors) | BL fully turbulent | "
          "BL Michel transition  (edge speed: chordwise component)")
    for o in points:
        j, m = o["J"], MEASURED.get(round(o["J"], 3))
        cols = []
        for kt, kq in ((o["KT_ittc57"], o["10KQ_ittc57"]),
                       (o["turbulent_chordwise"]["KT"], o["turbulent_chordwise"]["10KQ"]),
                       (o["michel_chordwise"]["KT"], o["michel_chordwise"]["10KQ"])):
            eta = j * kt / (2 * np.pi * kq / 10)
            err = (f" ({kt / m[0] - 1:+.1%} {kq / m[1] - 1:+.1%} "
                   f"{eta / (j * m[0] / (2 * np.pi * m[1] / 10)) - 1:+.1%})") if m else ""
            cols.append(f"{kt:.4f} {kq:.4f} {eta:.3f}{err}")
        print(f"{j:5.3f}  " + " | ".join(cols))
    print("\nedge speed |V| (spanwise flow included): KT, 10KQ turbulent | Michel")
    for o in points:
        t, mi = o["turbulent_speed"], o["michel_speed"]
        print(f"  J {o['J']:5.3f}: {t['KT']:.4f} {t['10KQ']:.4f} | {mi['KT']:.4f} {mi['10KQ']:.4f}")
    print("\npressure force within 1 % of the chord of the leading edge: KT, 10KQ")
    for o in points:
        le = o["leading_edge_1pc"]
        print(f"  J {o['J']:5.3f}: {le['KT']:+.4f} {le['10KQ']:+.4f}")
    strips = points[0]["michel_chordwise"]["strip"]
    mid = min(range(len(strips)), key=lambda i: abs(strips[i]["r_R"] - 0.7))
    print(f"\nsection C_D / (2 C_F (1 + k)) over the strips (min .. max), C_D at r/R = "
          f"{strips[mid]['r_R']:.2f}, transition x/s (face, back) there, strips separated "
          "(earliest x/s)")
    for o in points:
        for key in [f"{m}_{e}" for e, m in EDGES_MODES]:
            st = o[key]["strip"]
            ratio = [x["CD_bl"] / x["CD_line"] for x in st if np.isfinite(x["CD_bl"])]
            sep = o[key]["earliest_separation"]
            print(f"  J {o['J']:5.3f} {key:20s} {min(ratio):.2f} .. {max(ratio):.2f}  "
                  f"{st[mid]['CD_bl']:.4f} (line {st[mid]['CD_line']:.4f})  "
                  f"{st[mid]['transition_face_back'][0]:.2f} "
                  f"{st[mid]['transition_face_back'][1]:.2f}  "
                  f"{o[key]['strips_separated']} ({'-' if sep is None else f'{sep:.3f}'})")
    if args.json:   # atomically: an interrupted run leaves the previous results whole
        atomic_write_text(args.json, json.dumps(
            {"case": args.case, "mesh": f"{opts.chordwise_panels},{opts.radial_panels}",
             "points": points}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
