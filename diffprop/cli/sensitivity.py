"""``diffprop sensitivity``: design gradients of KT, KQ and eta at one (or more) advance ratios.

    diffprop sensitivity --case dtmb4119 --J 0.6 [--mesh design|verify|NC,MC]
                         [--families pitch,skew] [--control-points 5] [--out DIR] [--force]

Writes ``DIR/sensitivity.csv`` with exactly the columns ``family,r_R,dKT,dKQ,deta`` (one row per
design variable = B-spline control point, :mod:`diffprop.design.parameterisation`; with several
J a leading column ``J`` is added and the rows repeat per J) and ``DIR/sensitivity.png`` (one
panel per family: dKT, 10 dKQ and deta along the radius). ``r_R`` is the control point's
Greville abscissa. Each derivative is with respect to that control-point offset, in the
family's unit: per unit P/D (pitch), per degree (skew), per unit relative chord change (chord:
c = c_base (1 + s), so 0.01 = +1 %), per unit f/c (camber), per unit rake/D, per unit relative
thickness change. Prints KT, KQ, eta, the convergence flags and the table.

The gradients come from :func:`diffprop.design.evaluate.open_water_sensitivities` (looked up
when the command runs). Conditions and solver settings: ``[conditions.openwater]`` and ``[bem]``
(:mod:`diffprop.io.openwater_case`); the mesh: ``[mesh]`` (:mod:`diffprop.io.mesh_case`) with
``--mesh`` (named mesh or NC,MC; ``--panels NC,MC`` is its deprecated alias) overriding its panel
counts.
"""

from __future__ import annotations

import importlib
import math

import numpy as np

from diffprop.cli import add_common_arguments, add_mesh_argument, mesh_options_from_args
from diffprop.design.parameterisation import (
    DEFAULT_CONTROL_POINTS,
    DEFAULT_FAMILIES,
    FAMILY_UNIT,
    MAX_CONTROL_POINTS,
    design_vector,
    make_design_space,
    variable_labels,
)
from diffprop.errors import CaseError, DiffpropError
from diffprop.io.case import load_case
from diffprop.io.mesh_case import mesh_label
from diffprop.io.output import prepare_output_dir, write_csv
from diffprop.io.propeller import load_propeller
from diffprop.io.ranges import parse_values

COMMAND = "sensitivity"
HELP = "design gradients of KT, KQ, eta w.r.t. pitch/skew/chord/camber control points"
ORDER = 40
COLUMNS = ["family", "r_R", "dKT", "dKQ", "deta"]
FILES = ("sensitivity.csv", "sensitivity.png")
J_RANGE = (0.0, 3.0)
RESULT_KEYS = ("KT", "KQ", "eta", "dKT", "dKQ", "deta", "kutta_converged", "wake_converged")


def add_arguments(parser) -> None:
    add_common_arguments(parser)
    parser.add_argument("--J", required=True, metavar="J",
                        help="advance ratio(s): one value, a list 0.5,0.7 or start:stop:step")
    add_mesh_argument(parser)
    parser.add_argument("--families", default=",".join(DEFAULT_FAMILIES), metavar="LIST",
                        help="design families: pitch,skew,chord,camber,rake,thickness "
                             f"(default {','.join(DEFAULT_FAMILIES)})")
    parser.add_argument("--control-points", type=int, default=DEFAULT_CONTROL_POINTS,
                        metavar="N", help="B-spline control points per family "
                                          f"(1 .. {MAX_CONTROL_POINTS}, default "
                                          f"{DEFAULT_CONTROL_POINTS})")


def _advance_ratios(text: str) -> list[float]:
    values = parse_values(text, "--J")
    lo, hi = J_RANGE
    for j in values:
        if not (math.isfinite(j) and lo <= j <= hi):
            raise CaseError(f"--J {j:g} is out of range (allowed: {lo:g} .. {hi:g})")
    return values


def _families(text: str) -> tuple[str, ...]:
    families = tuple(f.strip() for f in text.split(",") if f.strip())
    if not families:
        raise CaseError("--families: give at least one family")
    return families


def _evaluator():
    """The differentiable evaluation (imported when the command runs)."""
    name = "diffprop.design.evaluate"
    try:
        module = importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name != name:
            raise
        raise DiffpropError(f"{name} is not available in this installation; "
                            "the sensitivity command needs it") from None
    return module.open_water_sensitivities


def _check_result(result: dict, n: int) -> dict:
    missing = [k for k in RESULT_KEYS if k not in result]
    if missing:
        raise RuntimeError(f"open_water_sensitivities returned no {missing[0]!r}")
    out = {k: float(result[k]) for k in ("KT", "KQ", "eta")}
    for k in ("dKT", "dKQ", "deta"):
        a = np.asarray(result[k], dtype=float).reshape(-1)
        if a.shape != (n,):
            raise RuntimeError(f"open_water_sensitivities: {k} has shape {a.shape}, "
                               f"expected ({n},)")
        out[k] = a
    out["kutta_converged"] = bool(result["kutta_converged"])
    out["wake_converged"] = bool(result["wake_converged"])
    return out


def sensitivity_rows(space, results: dict[float, dict]) -> list[dict]:
    """One dict per (J, control point) with J, family, r_R, dKT, dKQ, deta."""
    labels = variable_labels(space)
    rows = []
    for j, res in results.items():
        for k, (family, r) in enumerate(labels):
            rows.append(dict(J=j, family=family, r_R=r, dKT=float(res["dKT"][k]),
                             dKQ=float(res["dKQ"][k]), deta=float(res["deta"][k])))
    return rows


def _cell(v):
    return format(v, ".10g") if isinstance(v, float) else str(v)


def format_table(rows: list[dict], several_j: bool) -> str:
    head = (f"{'J':>6} " if several_j else "") + (
        f"{'family':<10}{'r_R':>8}{'dKT':>14}{'dKQ':>14}{'deta':>14}  unit of the offset")
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append((f"{r['J']:>6.3f} " if several_j else "")
                     + f"{r['family']:<10}{r['r_R']:>8.4f}{r['dKT']:>14.6e}{r['dKQ']:>14.6e}"
                     f"{r['deta']:>14.6e}  per {FAMILY_UNIT[r['family']]}")
    return "\n".join(lines)


def run(args) -> int:
    from diffprop.io.openwater_case import load_openwater_case  # (imported late: bem stage)

    case = load_case(args.case)
    propeller = load_propeller(case)
    ow = load_openwater_case(case)
    mesh_options = mesh_options_from_args(case, args)
    advance_ratios = _advance_ratios(args.J)
    space = make_design_space(propeller, _families(args.families),
                              control_points=args.control_points)
    x = design_vector(space)
    evaluate = _evaluator()
    out = prepare_output_dir(args.out, COMMAND, FILES, force=args.force)   # before the solves

    results = {}
    for j in advance_ratios:
        res = evaluate(space, x, j, mesh_options=mesh_options, conditions=ow.conditions,
                       settings=ow.settings)
        results[j] = _check_result(res, space.size)
    rows = sensitivity_rows(space, results)
    several = len(advance_ratios) > 1
    columns = (["J"] if several else []) + COLUMNS
    write_csv(out / "sensitivity.csv", columns, ([_cell(r[c]) for c in columns] for r in rows))
    from diffprop.plots.sensitivity import plot_sensitivity

    plot_sensitivity(rows, out / "sensitivity.png",
                     title=f"{propeller.name}: design sensitivities "
                           f"(mesh {mesh_label(mesh_options)})")

    print(f"case {case.name}: {propeller.name}, {space.size} design variables "
          f"({', '.join(f'{f} x{n}' for f, n in zip(space.families, space.sizes, strict=True))}),"
          f" mesh {mesh_label(mesh_options)}, "
          f"kutta = {ow.settings.kutta}, wake = {ow.settings.wake_pitch}")
    for j, res in results.items():
        print(f"J = {j:g}: KT = {res['KT']:.6f}, 10KQ = {10.0 * res['KQ']:.6f}, "
              f"eta = {res['eta']:.6f}; kutta_converged = {res['kutta_converged']}, "
              f"wake_converged = {res['wake_converged']}")
        if not (res["kutta_converged"] and res["wake_converged"]):
            print(f"warning: J = {j:g}: the solution did not converge; its gradients are not "
                  "those of a converged solution")
    print(format_table(rows, several))
    print(f"wrote {out / 'sensitivity.csv'} and {out / 'sensitivity.png'}")
    return 0
