"""``diffprop power``: the powering table, every powering condition at every speed.

    diffprop power --case uv120 [--speeds 1:10:1] [--mesh design|verify|NC,MC] [--out DIR]

Per condition and speed (``diffprop.powering.table``): R_T from the condition's resistance
source, T = R_T / (1 - t), the shaft speed n with T_behind(n) = T (key blade in the
circumferential-mean effective wake, root to |T - R_T/(1 - t)| / T < 1e-10), the thrust
identity J_T in open water at the same n, the efficiencies and powers
(``diffprop.powering.bookkeeping``), and the worst cavitation margin sigma_l + Cp_min over the
key blade's strips and 72 blade angles at the condition's shaft depth. The free-surface image
is not in this key-blade model (it is the all-blade analysis of ``diffprop behind``).

Writes into DIR:
* ``power.csv``, columns :data:`COLUMNS` (the public contract of issue 28): J, KT, KQ are the
  behind-hull values (J = V_A / (n D), V_A = V_S (1 - w)); Q in kN m; powers in kW;
* ``power_details.csv``: per row the thrust-identity J_T, KQ_ow(J_T), the ITTC ratio
  KQ_ow/KQ, the Taylor wake w_T, both roots' residuals and evaluations, every convergence flag,
  and where the worst cavitation margin is (r/R, blade angle);
* ``power.png``: thrust, torque, efficiencies and powers vs speed, each condition (paper
  Fig. 11).
"""

from __future__ import annotations

import math
import sys
import time

from diffprop.bem import openwater as ow
from diffprop.bem.cavitation import CavitationConditions
from diffprop.cli import add_common_arguments
from diffprop.errors import DiffpropError
from diffprop.fluid.constants import KNOT_M_S
from diffprop.io.behind_case import load_powering_case, powering_resistance
from diffprop.io.mesh_case import mesh_label, mesh_options, parse_mesh_argument
from diffprop.io.openwater_case import load_openwater_case
from diffprop.io.output import prepare_output_dir, write_csv
from diffprop.io.ranges import parse_values

COMMAND = "power"
HELP = "powering: shaft speed, efficiencies and powers vs speed behind the hull"
ORDER = 60
COLUMNS = ["condition", "V_kn", "source", "RT_kN", "T_kN", "Q_kNm", "rpm", "J", "KT", "KQ",
           "eta_O", "eta_R", "eta_B", "eta_H", "eta_D", "PE_kW", "PD_kW", "PB_kW",
           "sigma_min_margin"]
DETAIL_COLUMNS = ["condition", "V_kn", "J_T", "KQ_ow", "KQ_ratio", "w_T", "eta_M",
                  "shaft_residual", "shaft_evaluations", "shaft_converged", "identity_residual",
                  "identity_evaluations", "identity_converged", "wake_converged",
                  "kutta_converged", "margin_r_R", "margin_angle_deg"]
FILES = ("power.csv", "power_details.csv", "power.png")
DEFAULT_SPEEDS = "1:10:1"


def add_arguments(parser) -> None:
    add_common_arguments(parser)
    parser.add_argument("--speeds", default=None, metavar="RANGE",
                        help=f"speeds in knots: start:stop:step (stop included) or a list "
                             f"4,6,8 (default {DEFAULT_SPEEDS})")
    parser.add_argument("--mesh", default=None, metavar="design|verify|NC,MC",
                        help="panel mesh: a named mesh or NC chordwise panels per side and MC "
                             "radial panels (default: the case's [mesh], else design)")


class Progress:
    """One status line on stderr: ``[k/N] what it is doing (elapsed)``; rewritten in place on
    a terminal, one line per row otherwise. (tqdm is not a dependency; the other commands
    print per-point lines.)"""

    def __init__(self, total: int, stream=None):
        self.total, self.done, self.stream = total, 0, stream or sys.stderr
        self.start = time.perf_counter()
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.label = ""

    def _write(self, text: str, final: bool = False) -> None:
        elapsed = time.perf_counter() - self.start
        line = f"[{self.done}/{self.total}] {text} ({elapsed:5.0f} s)"
        if self.tty:
            self.stream.write("\r\033[K" + line + ("\n" if final else ""))
        elif final:
            self.stream.write(line + "\n")
        self.stream.flush()

    def row(self, label: str) -> None:
        self.label = label
        self._write(f"{label}: starting")

    def stage(self, text: str) -> None:
        self._write(f"{self.label}: {text}")

    def finish_row(self, text: str) -> None:
        self.done += 1
        self._write(f"{self.label}: {text}", final=True)


def _num(x: float):
    return x if math.isfinite(x) else None


def table_row(row) -> list:
    p, inp = row.point, row.inputs
    return [inp.condition, inp.speed_m_s / KNOT_M_S, inp.source, p.resistance_N * 1e-3,
            p.thrust_N * 1e-3, p.torque_Nm * 1e-3, 60.0 * p.shaft_speed_rps, p.advance_ratio,
            p.thrust_coefficient, p.torque_coefficient, p.eta_O, p.eta_R, p.eta_B, p.eta_H,
            p.eta_D, p.effective_power_W * 1e-3, p.delivered_power_W * 1e-3,
            p.brake_power_W * 1e-3, _num(row.margin)]


def detail_row(row) -> list:
    p, inp = row.point, row.inputs
    return [inp.condition, inp.speed_m_s / KNOT_M_S, p.thrust_identity_advance_ratio,
            p.open_water_torque_coefficient, p.torque_ratio, p.taylor_wake_fraction, p.eta_M,
            f"{row.shaft.residual:.3e}", row.shaft.evaluations, row.shaft.converged,
            f"{row.identity.residual:.3e}", row.identity.evaluations, row.identity.converged,
            bool(row.behind.wake_converged) and bool(row.open_water.wake_converged),
            bool(row.behind.flow.kutta_converged) and bool(row.open_water.flow.kutta_converged),
            _num(row.margin_radius_ratio), _num(row.margin_angle_deg)]


def _cell(v):
    """CSV text: floats with 10 significant digits."""
    if v is None:
        return ""
    return format(v, ".10g") if isinstance(v, float) else v


def build_inputs(pc, speeds_kn):
    """(RowInputs per condition and speed, water conditions) of a powering case: every
    resistance is evaluated here, before anything is solved or written (a speed outside a
    given curve is a one-line error)."""
    from diffprop.powering.table import RowInputs, water_conditions

    for v in speeds_kn:
        if not math.isfinite(v) or v <= 0.0:
            raise DiffpropError(f"--speeds: speed {v:g} kn is out of range (allowed: > 0)")
    owc = load_openwater_case(pc.case)
    water_props = pc.hull_case.water
    water = water_conditions(float(water_props.density_kg_m3),
                             float(water_props.kinematic_viscosity_m2_s),
                             owc.conditions.friction_line)
    inputs = []
    for cond in pc.conditions:
        res = powering_resistance(pc, cond, speeds_kn)
        cav = CavitationConditions(shaft_depth_m=cond.shaft_depth_m,
                                   atmospheric_pressure_Pa=cond.atmospheric_pressure_Pa,
                                   vapour_pressure_Pa=float(water_props.vapour_pressure_Pa))
        for v, rt in zip(speeds_kn, [float(x) for x in res.total_resistance_N], strict=True):
            inputs.append(RowInputs(
                condition=cond.name, speed_m_s=v * KNOT_M_S, resistance_N=rt,
                source=cond.resistance_source, thrust_deduction=cond.thrust_deduction,
                wake_fraction=cond.wake_fraction, eta_M=cond.eta_M, wake=cond.wake,
                cavitation=cav))
    return inputs, water, owc.settings


def solve_table(propeller, inputs, water, options, settings, progress=None) -> list:
    """Every row, in order; each condition's rows start from the previous speed's shaft speed
    (the same KT / J^2: n scaled with V_A) and behind-hull wake sheet."""
    from diffprop.powering.table import solve_row

    progress = progress or Progress(len(inputs), stream=_Null())
    progress.row("preparing the panel model")
    model = ow.prepare(propeller, options)
    rows, guesses = [], {}
    d = float(propeller.diameter_m)
    for inp in inputs:
        progress.row(f"{inp.condition} {inp.speed_m_s / KNOT_M_S:g} kn")
        prev = guesses.get(inp.condition)
        n_guess = None
        if prev is not None:
            n_guess = inp.speed_m_s * (1.0 - inp.wake_fraction) / (prev[0] * d)
        row = solve_row(model, inp, water, settings=settings, shaft_speed_guess=n_guess,
                        wake_pitch_guess=None if prev is None else prev[1],
                        stage=progress.stage)
        guesses[inp.condition] = (row.point.advance_ratio, row.behind.wake_pitch_m)
        rows.append(row)
        progress.finish_row(f"{60.0 * row.point.shaft_speed_rps:.2f} rpm, |T/T_req - 1| = "
                            f"{abs(row.shaft.residual):.1e}"
                            + ("" if row.converged else ", NOT CONVERGED"))
    return rows


class _Null:
    def write(self, text):
        pass

    def flush(self):
        pass


def run(args) -> int:
    pc = load_powering_case(args.case)
    speeds = parse_values(args.speeds or DEFAULT_SPEEDS, "--speeds")
    mesh = parse_mesh_argument(args.mesh) if args.mesh else None
    options = mesh_options(pc.case, mesh=mesh)
    inputs, water, settings = build_inputs(pc, speeds)
    out = prepare_output_dir(args.out, COMMAND, FILES, force=args.force)

    prop = pc.propeller
    print(f"{pc.case.name}: {prop.name}, Z = {prop.blades}, D = {float(prop.diameter_m):g} m; "
          f"mesh {mesh_label(options)}; wake: {pc.wake.source}; water rho = "
          f"{water.density_kg_m3:.2f} kg/m3, nu = {water.kinematic_viscosity:.4e} m2/s")
    for cond in pc.conditions:
        note = f"; {cond.resistance_note}" if cond.resistance_note else ""
        print(f"  {cond.name}: t = {cond.thrust_deduction:g}, w = {cond.wake_fraction:g}, "
              f"eta_M = {cond.eta_M:.4f}, shaft depth {cond.shaft_depth_m:g} m, resistance: "
              f"{cond.resistance_source}{note}")
    rows = solve_table(prop, inputs, water, options, settings, Progress(len(inputs)))

    write_csv(out / "power.csv", COLUMNS, ([_cell(v) for v in table_row(r)] for r in rows))
    write_csv(out / "power_details.csv", DETAIL_COLUMNS,
              ([_cell(v) for v in detail_row(r)] for r in rows))
    from diffprop.plots.powering import plot_powering

    plot_powering([dict(zip(COLUMNS, table_row(r), strict=True)) for r in rows],
                  out / "power.png", title=f"{pc.case.name} with {prop.name}: powering")
    print(format_table(rows))
    bad = [r for r in rows if not r.converged]
    if bad:
        print(f"warning: {len(bad)} row(s) did not converge (see power_details.csv)")
    print(f"wrote {out / 'power.csv'}, {out / 'power_details.csv'} and {out / 'power.png'}")
    return 0


def format_table(rows) -> str:
    head = (f"{'condition':<11}{'V_kn':>6}{'RT_kN':>8}{'T_kN':>8}{'rpm':>8}{'J':>7}{'KT':>7}"
            f"{'10KQ':>7}{'eta_O':>7}{'eta_R':>7}{'eta_B':>7}{'eta_H':>7}{'eta_D':>7}"
            f"{'PE_kW':>8}{'PD_kW':>8}{'PB_kW':>8}{'margin':>8}")
    lines = [head, "-" * len(head)]
    for r in rows:
        p = r.point
        lines.append(
            f"{r.inputs.condition:<11}{r.inputs.speed_m_s / KNOT_M_S:>6.2f}"
            f"{p.resistance_N * 1e-3:>8.3f}{p.thrust_N * 1e-3:>8.3f}"
            f"{60 * p.shaft_speed_rps:>8.2f}{p.advance_ratio:>7.4f}"
            f"{p.thrust_coefficient:>7.4f}{10 * p.torque_coefficient:>7.4f}{p.eta_O:>7.4f}"
            f"{p.eta_R:>7.4f}{p.eta_B:>7.4f}{p.eta_H:>7.4f}{p.eta_D:>7.4f}"
            f"{p.effective_power_W * 1e-3:>8.3f}{p.delivered_power_W * 1e-3:>8.3f}"
            f"{p.brake_power_W * 1e-3:>8.3f}{r.margin:>8.3f}")
    return "\n".join(lines)
