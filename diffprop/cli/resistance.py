"""``diffprop resistance``: resistance and effective power vs speed for every condition.

Writes ``DIR/resistance.csv`` (columns :data:`COLUMNS`; one row per condition, speed and
source: ``estimate`` and, where the case gives a curve, ``given``; CF and Rn are empty on given
rows; where the wave estimate is outside its validity (the crown closer than 1 D to the
surface) there are no estimate rows and the given rows' source says why, e.g. ``given (wave
estimate not valid: crown 0.25 m below the surface (< R = 1.75 m; ...))``: the given curve then
carries the condition, powering included) and ``DIR/resistance.png`` (RT and PE vs speed), and
prints the table with the estimate and the given curve side by side.
"""

from __future__ import annotations

import math

import numpy as np

from diffprop.cli import add_common_arguments
from diffprop.errors import CaseError
from diffprop.fluid.constants import KNOT_M_S
from diffprop.hull.resistance import resistance
from diffprop.io.hull_case import HullCase, load_hull_case
from diffprop.io.output import prepare_output_dir, write_csv
from diffprop.io.ranges import parse_values

COMMAND = "resistance"
HELP = "hull resistance RT, CT and effective power PE vs speed for each condition"
ORDER = 10
COLUMNS = ["condition", "V_kn", "Fn", "Rn", "CF", "CT", "RT_kN", "PE_kW", "source"]
FILES = ("resistance.csv", "resistance.png")
DEFAULT_SPEEDS = "1:10:0.5"


def add_arguments(parser) -> None:
    add_common_arguments(parser)
    parser.add_argument("--speeds", default=None, metavar="RANGE",
                        help="speeds in knots: start:stop:step (stop included) or a list 4,6,8 "
                             "(default: the given tables' speeds, else 1:10:0.5)")


def default_speeds_kn(hc: HullCase) -> list[float]:
    """The given tables' speeds within the range common to all tables, else 1:10:0.5."""
    curves = [c.given_resistance for c in hc.conditions.values()
              if c.given_resistance is not None]
    if not curves:
        return parse_values(DEFAULT_SPEEDS, "--speeds")
    lo = max(float(c.x[0]) for c in curves)
    hi = min(float(c.x[-1]) for c in curves)
    speeds = sorted({round(float(v) / KNOT_M_S, 9) for c in curves for v in np.asarray(c.x)
                     if lo - 1e-12 <= float(v) <= hi + 1e-12})
    return speeds or parse_values(DEFAULT_SPEEDS, "--speeds")


def _num(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def resistance_rows(hc: HullCase, speeds_kn: list[float]) -> list[dict]:
    """One dict per (condition, speed, source) with the :data:`COLUMNS` keys."""
    for v in speeds_kn:
        if not math.isfinite(v) or v <= 0.0:
            raise CaseError(f"--speeds: speed {v:g} kn is out of range (allowed: > 0)")
    speeds = np.asarray(speeds_kn, dtype=float) * KNOT_M_S
    rows = []
    for name, cond in hc.conditions.items():
        sources = [] if name in hc.estimate_blocked else ["estimate"]
        if cond.given_resistance is not None:
            sources.append("given")
        results = {s: resistance(hc.hull, hc.water, speeds, cond, source=s) for s in sources}
        for i, v in enumerate(speeds_kn):
            for s, r in results.items():
                given = s == "given"
                label = s
                if given and name in hc.estimate_blocked:    # the given curve carries it
                    label = f"given ({hc.estimate_blocked[name]})"
                rows.append(dict(
                    condition=name, V_kn=float(v), Fn=float(r.froude_number[i]),
                    Rn=None if given else _num(r.reynolds_number[i]),
                    CF=None if given else _num(r.friction_coefficient[i]),
                    CT=_num(r.total_coefficient[i]), RT_kN=_num(r.RT_kN[i]),
                    PE_kW=_num(r.PE_kW[i]), source=label))
    return rows


def _cell(v):
    """CSV text: floats with 10 significant digits (given table values come back unchanged)."""
    return format(v, ".10g") if isinstance(v, float) else v


def _summary(hc: HullCase) -> list[str]:
    d, w = hc.derived, hc.water
    area = hc.hull.wetted_area_m2
    area_text = (f"S = {float(area):.1f} m2 (given)" if area is not None else
                 f"S = {d['integrated_wetted_area_m2']:.1f} m2 (integrated)")
    k = hc.hull.form_factor
    lines = [
        f"case {hc.case.name}: L = {d['length_m']:.3f} m, D = {d['diameter_m']:.3f} m, "
        f"{area_text}, volume {d['volume_m3']:.1f} m3 ({d['displacement_t']:.1f} t), "
        f"Cp = {d['prismatic_coefficient']:.3f}",
        f"water: {w.kind}, {float(w.temperature_C):g} C, rho = {float(w.density_kg_m3):.2f} kg/m3,"
        f" nu = {float(w.kinematic_viscosity_m2_s):.5e} m2/s"
        + ("" if hc.case.has("water") else " (default: the case has no [water])")
        + "; form factor "
        + ("Hoerner" if k is None else f"k = {float(k):g}")
        + f", CA = {float(hc.hull.correlation_allowance):g}",
    ]
    for name, why in hc.estimate_blocked.items():
        lines.append(f"note: condition {name}: {why}")
    return lines


def format_table(rows: list[dict]) -> str:
    """Estimate and given side by side per condition and speed."""
    by_key: dict[tuple[str, float], dict[str, dict]] = {}
    for r in rows:
        source = "given" if r["source"].startswith("given") else r["source"]
        by_key.setdefault((r["condition"], r["V_kn"]), {})[source] = r
    head = (f"{'condition':<12}{'V_kn':>6}{'Fn':>8}{'Rn':>11}{'CF':>10}{'CT':>10}"
            f"{'RT_kN':>9}{'PE_kW':>9} |{'RT_given':>9}{'PE_given':>9}{'given/est':>10}")
    lines = [head, "-" * len(head)]

    def f(v, spec):
        return format(v, spec) if v is not None else " " * len(format(0.0, spec))

    for (cond, v), src in by_key.items():
        e, g = src.get("estimate"), src.get("given")
        base = e or g
        line = f"{cond:<12}{v:>6.2f}{base['Fn']:>8.4f}"
        if e is not None:
            line += (f"{f(e['Rn'], '11.3e')}{f(e['CF'], '10.6f')}{f(e['CT'], '10.6f')}"
                     f"{f(e['RT_kN'], '9.4f')}{f(e['PE_kW'], '9.3f')}")
        else:
            line += " " * 49
        line += " |"
        if g is not None:
            ratio = (g["RT_kN"] / e["RT_kN"]) if e is not None and e["RT_kN"] else None
            line += f"{f(g['RT_kN'], '9.4f')}{f(g['PE_kW'], '9.3f')}{f(ratio, '10.3f')}"
        lines.append(line)
    return "\n".join(lines)


def run(args) -> int:
    hc = load_hull_case(args.case)
    speeds = parse_values(args.speeds, "--speeds") if args.speeds else default_speeds_kn(hc)
    rows = resistance_rows(hc, speeds)          # all errors before anything is written
    out = prepare_output_dir(args.out, COMMAND, FILES, force=args.force)
    write_csv(out / "resistance.csv", COLUMNS, ([_cell(r[c]) for c in COLUMNS] for r in rows))
    from diffprop.plots.resistance import plot_resistance

    plot_resistance(rows, out / "resistance.png",
                    title=f"{hc.case.name}: resistance and effective power")
    print("\n".join(_summary(hc)))
    print(format_table(rows))
    print(f"wrote {out / 'resistance.csv'} and {out / 'resistance.png'}")
    return 0
