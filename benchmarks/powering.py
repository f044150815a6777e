"""Benchmark of the powering table (``diffprop power``) of uv120 with HSP-5.

    python benchmarks/powering.py [--case uv120] [--speeds 8] [--mesh design] [--json FILE]

Runs the same code as the command (``diffprop.cli.power.build_inputs`` and ``solve_table``:
the panel model once, then per condition and speed the shaft-speed root in the
circumferential-mean wake and the thrust-identity root in open water), once, and reports:

* ``prepare_seconds``: the J-independent model (mesh, body matrices, LU; compile included);
* ``table_seconds``: every row (compile of the behind and open-water solves included: the
  first row carries it), and ``seconds_per_row`` for each row;
* ``solves``: behind-hull and open-water panel solves over the table (each one a wake
  alignment to 1e-12), and ``seconds_per_solve`` over all rows after the first;
* ``max_thrust_residual``: max |T / (R_T / (1 - t)) - 1| over the rows (goal < 1e-10);
* ``peak_rss_mb``: peak resident memory of the process.

The goals of issue 28 name the full powering table without a time goal: this measures it.
"""

from __future__ import annotations

import argparse
import resource
import time

from _report import report

import diffprop  # noqa: F401
from diffprop.cli.power import build_inputs, solve_table
from diffprop.fluid.constants import KNOT_M_S
from diffprop.io.behind_case import load_powering_case
from diffprop.io.mesh_case import mesh_label, mesh_options, parse_mesh_argument
from diffprop.io.ranges import parse_values


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="uv120")
    ap.add_argument("--speeds", default="8")
    ap.add_argument("--mesh", default="design")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    pc = load_powering_case(args.case)
    options = mesh_options(pc.case, mesh=parse_mesh_argument(args.mesh))
    inputs, water, settings = build_inputs(pc, parse_values(args.speeds, "--speeds"))

    from diffprop.bem import openwater as ow

    t0 = time.perf_counter()
    ow.prepare(pc.propeller, options)          # compiled here, so the table's prepare is warm
    prepare = time.perf_counter() - t0
    stamps = []

    class Clock:
        def row(self, label):
            if label != "preparing the panel model":
                stamps.append(time.perf_counter())

        def stage(self, text):
            pass

        def finish_row(self, text):
            stamps.append(time.perf_counter())

    t1 = time.perf_counter()
    rows = solve_table(pc.propeller, inputs, water, options, settings, Clock())
    total = time.perf_counter() - t1
    per_row = {f"{r.inputs.condition}_{r.inputs.speed_m_s / KNOT_M_S:g}kn":
               stamps[2 * i + 1] - stamps[2 * i] for i, r in enumerate(rows)}
    solves = sum(r.shaft.evaluations + r.identity.evaluations for r in rows)
    later = sum(r.shaft.evaluations + r.identity.evaluations for r in rows[1:])
    later_seconds = sum(list(per_row.values())[1:])
    out = {
        "case": pc.case.name, "mesh": mesh_label(options), "rows": len(rows),
        "prepare_seconds": prepare, "table_seconds": total, "seconds_per_row": per_row,
        "solves": solves,
        "seconds_per_solve": later_seconds / later if later else float("nan"),
        "max_thrust_residual": max(abs(r.shaft.residual) for r in rows),
        "all_converged": all(r.converged for r in rows),
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }
    report(out, args.json)


if __name__ == "__main__":
    main()
