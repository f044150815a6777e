"""What efficiency a lifting line allows at DTMB 4119's loading (docs/validation.md, torque error).

    python benchmarks/studies/lifting_line_bound.py [--J 0.833] [--KT 0.150] [--KT-inviscid 0.1569]
        [--eta 0.7102] [--reynolds 1e6] [--circulation FILE.csv] [--strips 16]
        [--turns 40] [--per-turn 96] [--ultimate-wake] [--no-hub-image]
        [--friction-line ittc78|ittc57] [--json FILE]

A moderately loaded lifting line, independent of the panel solver: Z straight radial bound
vortices carrying Gamma(r), trailing vortices as helices of constant radius at the local
hydrodynamic pitch angle beta_i (Lerbs 1952; Kerwin's lifting-line notes; the method of
OpenProp, Epps & Kimball 2013), with induced velocities from the Biot-Savart law on the
discretised helices (no induction-factor approximation) and, by default, the hub as an image
of each trailing vortex at r_h^2 / r. Per unit span, the
Kutta-Joukowski force with a section drag D' = rho/2 V*^2 c C_D along the local flow:

    T' = rho Gamma (omega r - u_t) - D' sin(beta_i),
    Q'/r = rho Gamma (V_A + u_a) + D' cos(beta_i),
    V*^2 = (V_A + u_a)^2 + (omega r - u_t)^2,  tan(beta_i) = (V_A + u_a) / (omega r - u_t),

summed over Z blades; KT = T / (rho n^2 D^4), KQ = Q / (rho n^2 D^5), eta = J KT / (2 pi KQ).
C_D is a friction line of the solver (``bem.forces.section_friction``; docs/theory.md):
``--friction-line ittc78`` (default, the solver's default: the ITTC-1978 smooth-blade drag
2 (1 + 2 t/c)(0.044 Re^(-1/6) - 5 Re^(-2/3))) or ``ittc57`` (2 C_F (1 + k) with the ITTC-57 line
C_F = 0.075 / (log10 Re - 2)^2 and Hoerner's form factor k = 2 t/c + 60 (t/c)^4), the section
Reynolds number scaled from Re(0.7R) by V* c.

It reports, at the given J:

* the **Betz-Lerbs optimum**: the circulation that minimises KQ for the given KT (SLSQP on
  the strip circulations, with the wake pitch updated to the solution's beta_i until it stops
  moving), inviscid (an upper bound on the inviscid efficiency at that thrust, in the
  lifting-line model) and with the friction drag on DTMB 4119's chords and thicknesses;
* the measured circulation's shape (Jessup 1989, ``dtmb4119_circulation.csv``) and, with
  ``--circulation``, another one (e.g. the solver's ``circulation.csv``), each scaled to the
  given KT, inviscid and with the friction;
* for each, with friction, the factor on C_D at which it gives the measured eta (``--eta``).

The optimum with friction is the most efficient way to give that thrust with this section
drag, so a measured efficiency above it says the model's drag is too high for the test.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from diffprop.bem.forces import section_friction
from diffprop.io.tables import read_table

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/, for _report
from _report import load_openwater  # noqa: E402


@functools.cache
def dtmb4119():
    """The built-in case's propeller (blades, hub ratio, radial table) and its file path."""
    case, prop, _ = load_openwater("dtmb4119")
    return case, prop


def helix_velocity(control_r, vortex_r, tan_beta, blades, *, turns=40, per_turn=96,
                   image_of=None, ultimate_tan_beta=None, transition=(1.0, 3.0)):
    """Axial and tangential velocity at (x=0, r=control_r, theta=0) of ``blades`` helices.

    ``vortex_r`` and ``tan_beta`` are arrays (one helix system each). Each helix starts on a
    bound vortex line (x = 0, theta_k = 2 pi k / Z) at radius ``vortex_r`` and runs
    downstream (+x) at pitch angle atan(tan_beta) seen from radius ``vortex_r``, unit
    circulation along +x; the sheet lags the blade, which moves toward +theta (the relative
    tangential flow is omega r - u_t). Straight segments, ``per_turn`` per turn over
    ``turns`` turns (the rest adds less than 1e-3 of u_a: a vortex cylinder's end effect
    decays as (R / x)^2). ``image_of``: place each helix at r_h^2 / vortex_r with the axial
    pitch of the one at ``vortex_r`` (the hub image). ``ultimate_tan_beta``: the pitch
    changes from the near value to this one (same convention) between the axial distances
    ``transition`` (in R; the solver's default is 0.5-1.5 D), by a smoothstep in the angle.
    """
    vortex_r = np.atleast_1d(np.asarray(vortex_r, float))[:, None, None]
    pitch = 2 * np.pi * vortex_r * np.atleast_1d(tan_beta)[:, None, None]
    radius = vortex_r if image_of is None else image_of ** 2 / vortex_r
    phi = np.linspace(0.0, 2 * np.pi * turns, turns * per_turn + 1)[None, None, :]
    if ultimate_tan_beta is None:
        x = pitch * phi / (2 * np.pi)
    else:
        ultimate = 2 * np.pi * vortex_r * np.atleast_1d(ultimate_tan_beta)[:, None, None]
        phi1 = 2 * np.pi * transition[0] / pitch
        phi2 = phi1 + 2 * np.pi * (transition[1] - transition[0]) / (0.5 * (pitch + ultimate))
        u = np.clip((phi - phi1) / (phi2 - phi1), 0.0, 1.0)
        local = pitch + (ultimate - pitch) * u * u * (3 - 2 * u)
        step = np.diff(phi, axis=-1) / (2 * np.pi)
        x = np.concatenate([np.zeros_like(local[..., :1]), np.cumsum(
            0.5 * (local[..., 1:] + local[..., :-1]) * step, axis=-1)], axis=-1)
    theta = 2 * np.pi * np.arange(blades)[None, :, None] / blades - phi
    nodes = np.stack(np.broadcast_arrays(x, radius * np.cos(theta),
                                         radius * np.sin(theta)), axis=-1)
    point = np.array([0.0, control_r, 0.0])
    r1 = point - nodes[..., :-1, :]
    r2 = point - nodes[..., 1:, :]
    seg = nodes[..., 1:, :] - nodes[..., :-1, :]
    cross = np.cross(r1, r2)
    n1 = np.linalg.norm(r1, axis=-1, keepdims=True)
    n2 = np.linalg.norm(r2, axis=-1, keepdims=True)
    factor = np.sum(seg * (r1 / n1 - r2 / n2), axis=-1)
    v = (cross * (factor / (4 * np.pi * np.sum(cross * cross, axis=-1)))[..., None]).sum(
        axis=(1, 2))
    return v[:, 0], v[:, 2]                              # e_theta at theta = 0 is +z


def induction_matrices(r_vortex, r_control, tan_beta_i, blades, hub_image, turns=40,
                       per_turn=96, ultimate_tan_beta=None):
    """u_a = A_a Gamma, u_t = A_t Gamma at the control points (horseshoes from r_vortex)."""
    n = len(r_control)
    ua_unit = np.zeros((n, n + 1))
    ut_unit = np.zeros((n, n + 1))
    for i, rc in enumerate(r_control):
        # the wake pitch of control point i (Lerbs): the same axial pitch at every rv
        tb = tan_beta_i[i] * r_control[i] / r_vortex
        tu = (None if ultimate_tan_beta is None
              else ultimate_tan_beta[i] * r_control[i] / r_vortex)
        kw = dict(turns=turns, per_turn=per_turn, ultimate_tan_beta=tu)
        a, t = helix_velocity(rc, r_vortex, tb, blades, **kw)
        if hub_image:
            ai, ti = helix_velocity(rc, r_vortex, tb, blades, image_of=r_vortex[0], **kw)
            a, t = a - ai, t - ti
        ua_unit[i], ut_unit[i] = a, t
    # strip j's horseshoe: the helix at r_vortex[j] carries +Gamma_j, the one at
    # r_vortex[j+1] -Gamma_j, in helix_velocity's orientation (a rising Gamma then gives
    # u_a > 0 and u_t > 0; tested against the vortex cylinder's limits)
    return ua_unit[:, :-1] - ua_unit[:, 1:], ut_unit[:, :-1] - ut_unit[:, 1:]


class LiftingLine:
    """DTMB 4119 lifting line at one J, lengths in R, speeds in V_A, rho = 1."""

    def __init__(self, advance_ratio, strips, reynolds_07R, hub_image=False, *,
                 blades=None, turns=40, per_turn=96, friction_scale=1.0,
                 ultimate_wake=False, friction_line="ittc57"):
        _, prop = dtmb4119()
        table = prop.table
        self.blades = prop.blades if blades is None else blades
        self.ultimate_wake = ultimate_wake
        self.turns, self.per_turn = turns, per_turn
        self.friction_scale = friction_scale
        self.friction_line = friction_line
        self.J = advance_ratio
        self.omega = np.pi / advance_ratio               # omega R / V_A = pi / J
        # cosine spacing, control points midway in the angle (Kerwin's lifting-line rule)
        angle = np.linspace(0, np.pi, strips + 1)
        hub = float(prop.hub_radius_ratio)
        span = 1 - hub
        self.r_vortex = hub + span * (1 - np.cos(angle)) / 2
        self.r = hub + span * (1 - np.cos(0.5 * (angle[1:] + angle[:-1]))) / 2
        self.dr = np.diff(self.r_vortex)
        r_R, c_D, t_D = (np.asarray(a, float) for a in (table.r_R, table.c_D, table.t_D))
        self.chord = 2 * np.interp(self.r, r_R, c_D)         # c / R (control points: c > 0)
        self.t_c = np.interp(self.r, r_R, t_D) / np.interp(self.r, r_R, c_D)
        self.reynolds_07R = reynolds_07R
        self.hub_image = hub_image
        self.set_pitch(np.full(strips, 1.0) / (self.omega * self.r))

    def set_pitch(self, tan_beta_i, ultimate_tan_beta=None):
        """Induction matrices for the wake pitch tan(beta_i) per control point (Lerbs), and,
        with ``ultimate_wake``, an ultimate pitch reached between 1 and 3 R downstream."""
        self.tan_beta_i = np.asarray(tan_beta_i, float)
        self.tan_beta_u = (None if not self.ultimate_wake else self.tan_beta_i
                           if ultimate_tan_beta is None else np.asarray(ultimate_tan_beta))
        self.a_mat, self.t_mat = induction_matrices(
            self.r_vortex, self.r, self.tan_beta_i, self.blades, self.hub_image,
            self.turns, self.per_turn, self.tan_beta_u)

    def drag_coefficient(self, speed):
        """C_D of the solver's friction line ``friction_line`` (``bem.forces.section_friction``,
        which returns C_D / 2) at Re scaled from Re(0.7R) by V* c, times ``friction_scale``."""
        ref = np.interp(0.7, self.r, speed * self.chord)
        re = self.reynolds_07R * speed * self.chord / ref
        per_side = section_friction(re, self.t_c, self.friction_line)
        return self.friction_scale * 2 * np.asarray(per_side)

    def forces(self, gamma, friction):
        ua = self.a_mat @ gamma
        ut = self.t_mat @ gamma
        axial = 1 + ua
        tangential = self.omega * self.r - ut
        speed = np.hypot(axial, tangential)
        thrust = gamma * tangential
        torque = gamma * axial * self.r
        if friction:
            drag = 0.5 * speed ** 2 * self.chord * self.drag_coefficient(speed)
            thrust = thrust - drag * axial / speed
            torque = torque + drag * tangential / speed * self.r
        J = self.J
        kt = self.blades * np.sum(thrust * self.dr) * J ** 2 / 4   # n = V_A / (J D), D = 2 R
        kq = self.blades * np.sum(torque * self.dr) * J ** 2 / 8
        return kt, kq, J * kt / (2 * np.pi * kq), axial / tangential

    def ultimate_pitch(self, gamma):
        """tan(beta) of the far wake: the induced velocities doubled (momentum theory), as the
        solver's aligned wake takes them (docs/theory.md)."""
        return (1 + 2 * self.a_mat @ gamma) / (self.omega * self.r - 2 * self.t_mat @ gamma)

    def converge_pitch(self, gamma_of_pitch, friction, iterations=40, tol=1e-6):
        """Update the wake pitch to the beta_i of the circulation ``gamma_of_pitch()`` (a
        solve at the current pitch, with or without ``friction``) until it stops moving.

        Returns the circulation and the last relative change of tan(beta_i); the pitch is
        relaxed by 1/2 (the change is below 1e-6 after 15-25 updates here).
        """
        for _ in range(iterations):
            gamma = gamma_of_pitch()
            tan_beta = self.forces(gamma, friction)[3]
            change = np.max(np.abs(tan_beta - self.tan_beta_i) / self.tan_beta_i)
            ultimate = None
            if self.ultimate_wake:
                target = self.ultimate_pitch(gamma)
                change = max(change, np.max(np.abs(target - self.tan_beta_u) / self.tan_beta_u))
                ultimate = 0.5 * (self.tan_beta_u + target)
            self.set_pitch(0.5 * (self.tan_beta_i + tan_beta), ultimate)
            if change < tol:
                break
        return gamma, change


def minimise_torque(line, thrust, friction, start):
    """At the line's current wake pitch: the circulation of least KQ with KT = thrust (SLSQP)."""
    return minimize(lambda g: line.forces(g, friction)[1], start,
                    constraints=[{"type": "eq",
                                  "fun": lambda g: line.forces(g, friction)[0] - thrust}],
                    method="SLSQP", options={"ftol": 1e-14, "maxiter": 500}).x


def scale_to_thrust(line, base, thrust, friction):
    """At the line's current wake pitch: s * base with KT = thrust (bracket, then bisection)."""
    lo, hi = 0.0, 1.0
    while line.forces(hi * base, friction)[0] < thrust:
        lo, hi = hi, 2 * hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if line.forces(mid * base, friction)[0] < thrust else (lo, mid)
    return 0.5 * (lo + hi) * base


def shape_base(line, shape_r, shape_g):
    """A circulation shape (G vs r/R, any scale) at the control points, Gamma peak 2 pi 0.03."""
    base = np.interp(line.r, shape_r, shape_g)
    return 2 * np.pi * 0.03 * base / base.max()


def torque_minimiser(line, thrust, friction, start=None):
    """A solve at the line's current pitch: the Betz-Lerbs optimum, warm-started from the
    previous call's circulation."""
    state = {"gamma": start if start is not None else 0.2 * np.sqrt(
        np.clip((line.r - line.r_vortex[0]) * (1 - line.r), 0, None))}

    def solve():
        state["gamma"] = minimise_torque(line, thrust, friction, state["gamma"])
        return state["gamma"]

    return solve


def shape_scaler(line, shape_r, shape_g, thrust, friction):
    """A solve at the line's current pitch: the shape scaled to the thrust."""
    base = shape_base(line, shape_r, shape_g)
    return lambda: scale_to_thrust(line, base, thrust, friction)


def optimum(line, thrust, friction, start=None, tol=1e-6):
    """The circulation that minimises KQ at KT = thrust (Betz-Lerbs, numerically): SLSQP on
    the strip circulations, repeated with the wake pitch of each solution until it stops
    moving. Returns the circulation and the last relative pitch change."""
    return line.converge_pitch(torque_minimiser(line, thrust, friction, start), friction,
                               tol=tol)


def scaled(line, shape_r, shape_g, thrust, friction, tol=1e-6):
    """A circulation shape (G vs r/R, any scale) scaled so that KT = thrust, with its own
    converged wake pitch. Returns the circulation and the last relative pitch change."""
    return line.converge_pitch(shape_scaler(line, shape_r, shape_g, thrust, friction),
                               friction, tol=tol)


def friction_scale_for(line, solve, eta_target):
    """The factor on C_D at which ``solve()`` (at the line's current wake pitch) gives eta_target.

    The wake pitch is held at the one converged with the full friction line; the caller
    re-converges it at the factor found and reports the eta there (within 1e-4 of the target
    in every run so far).
    """
    lo, hi = 0.0, 4.0
    for _ in range(40):
        line.friction_scale = 0.5 * (lo + hi)
        eta = line.forces(solve(), True)[2]
        lo, hi = (line.friction_scale, hi) if eta > eta_target else (lo, line.friction_scale)
    return 0.5 * (lo + hi)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--J", type=float, default=0.833)
    ap.add_argument("--KT", type=float, default=0.150,
                    help="thrust to give with friction (default: the measured 0.150)")
    ap.add_argument("--KT-inviscid", type=float, default=0.1569,
                    help="thrust for the inviscid rows (default: the solver's inviscid KT "
                         "at J = 0.833)")
    ap.add_argument("--eta", type=float, default=0.7102,
                    help="the measured efficiency, for the friction factor it needs")
    ap.add_argument("--reynolds", type=float, default=1e6, help="Re(0.7R)")
    ap.add_argument("--strips", type=int, default=16)
    ap.add_argument("--turns", type=int, default=40)
    ap.add_argument("--per-turn", type=int, default=96)
    ap.add_argument("--no-hub-image", action="store_true",
                    help="no image of the trailing vortices in the hub (a free hub vortex; "
                         "the optimum only, since a given circulation's root vortex would "
                         "lie on the first control point)")
    ap.add_argument("--ultimate-wake", action="store_true",
                    help="the helices' pitch grows to the far wake's (induced velocities "
                         "doubled) between 1 and 3 R downstream, as the solver's aligned wake")
    ap.add_argument("--circulation", default=None,
                    help="a circulation.csv of `diffprop openwater` (its row at --J)")
    ap.add_argument("--friction-line", choices=("ittc78", "ittc57"), default="ittc78",
                    help="section drag line (default: the solver's default, ittc78)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    case, prop = dtmb4119()
    measured, _ = read_table(case.resolve("dtmb4119_circulation.csv"), required=("r_R", "G"))
    hub = float(prop.hub_radius_ratio)
    shapes = {}     # without the hub image a given root circulation sheds a free root vortex
    if not args.no_hub_image:
        shapes["Jessup (measured)"] = (np.r_[hub, measured["r_R"]],
                                       np.r_[measured["G"][0], measured["G"]])
        if args.circulation:
            d = np.genfromtxt(args.circulation, delimiter=",", names=True)
            d = d[np.isclose(d["J"], args.J)]
            shapes["solver"] = (np.r_[hub, d["r_R"], 1.0], np.r_[d["G"][0], d["G"], 0.0])
    rows = []

    def line_():
        return LiftingLine(args.J, args.strips, args.reynolds, not args.no_hub_image,
                           turns=args.turns, per_turn=args.per_turn,
                           ultimate_wake=args.ultimate_wake,
                           friction_line=args.friction_line)

    for name in ["Betz-Lerbs optimum", *shapes]:
        for friction in (False, True):
            thrust = args.KT if friction else args.KT_inviscid
            line = line_()
            solve = (shape_scaler(line, *shapes[name], thrust, friction) if name in shapes
                     else torque_minimiser(line, thrust, friction))
            gamma, change = line.converge_pitch(solve, friction)
            kt, kq, eta, _ = line.forces(gamma, friction)
            g = gamma / (2 * np.pi)
            row = {"circulation": name, "friction": friction, "KT": kt, "10KQ": 10 * kq,
                   "eta": eta, "G_peak": float(g.max()),
                   "G_07": float(np.interp(0.7, line.r, g)), "pitch_change": float(change),
                   "r_R": line.r.tolist(), "G": g.tolist()}
            extra = ""
            if friction:
                # the C_D factor at which this circulation gives the measured eta, at the pitch
                # just converged, then the pitch re-converged at that factor
                factor = friction_scale_for(line, solve, args.eta)
                line.friction_scale = factor
                gamma_f, _ = line.converge_pitch(solve, True)
                row["friction_factor_for_measured_eta"] = factor
                row["eta_at_that_factor_reconverged"] = line.forces(gamma_f, True)[2]
                extra = (f" C_D factor for eta {args.eta}: {factor:.3f} (eta "
                         f"{row['eta_at_that_factor_reconverged']:.4f} re-converged)")
            rows.append(row)
            print(f"{name:20s} friction {str(friction):5s} KT {kt:.4f} 10KQ {10 * kq:.4f} "
                  f"eta {eta:.4f} G(0.7) {row['G_07']:.4f} peak {g.max():.4f} "
                  f"(pitch change {change:.0e}){extra}", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"J": args.J, "KT": args.KT, "KT_inviscid": args.KT_inviscid,
                       "eta_measured": args.eta, "reynolds_07R": args.reynolds,
                       "strips": args.strips, "turns": args.turns, "per_turn": args.per_turn,
                       "hub_image": not args.no_hub_image,
                       "ultimate_wake": args.ultimate_wake,
                       "friction_line": args.friction_line, "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
