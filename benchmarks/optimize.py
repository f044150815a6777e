"""Benchmark of ``diffprop optimize`` (issue 29): the uv120 design run on this box.

    python benchmarks/optimize.py [--case uv120] [--mesh design] [--max-iter 3] [--json FILE]

Runs the command in-process (``diffprop.cli.main``) into a temporary folder and reports from
its ``result.json``: the setup (baseline powering rows, reference solves, the compile of the
value-and-gradient function), the optimiser loop, seconds per iteration, evaluations, the
objective before and after, and per condition eta_O, eta_B and PD before and after (the
concrete powering rows of ``diffprop power`` on the same mesh), the worst constraint, and
the peak resident memory. A finite-difference iteration would cost 2 n forward evaluations
(n variables) against one value-and-gradient here: ``fd_iteration_estimate_s`` is
2 n x (loop seconds / evaluations), an upper bound of a gradient evaluation's cost used as
the forward cost.
"""

from __future__ import annotations

import argparse
import json
import resource
import tempfile
from pathlib import Path

from _report import report

from diffprop.cli import main as cli_main


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="uv120")
    ap.add_argument("--mesh", default="design")
    ap.add_argument("--max-iter", type=int, default=3)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "opt"
        rc = cli_main(["optimize", "--case", args.case, "--mesh", args.mesh, "--max-iter",
                       str(args.max_iter), "--out", str(out)])
        if rc != 0:
            raise SystemExit(rc)
        res = json.loads((out / "result.json").read_text())
    per_it = res["timing"]["per_iteration_s"]
    n_var = len(res["design_vector"])
    loop = res["timing"]["loop_s"]
    evals = max(res["evaluations"], 1)
    row = {
        "case": res["case"], "mesh": res["mesh"], "status": res["status"],
        "iterations": res["iterations"], "evaluations": res["evaluations"],
        "setup_seconds": res["timing"]["setup_s"], "loop_seconds": loop,
        "seconds_per_iteration": {f"it{k + 1}": t for k, t in enumerate(per_it)},
        "objective_start": res["objective_start"], "objective": res["objective"],
        "kkt": res["kkt"]["kkt"],
        "worst_constraint": min(v["margin"] for v in res["constraints"].values()),
        "fd_iteration_estimate_s": 2 * n_var * loop / evals,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }
    for name, c in res["conditions"].items():
        row[name] = {f"{q}_{tag}": c[f"powering_{tag}"][q]
                     for tag in ("before", "after") for q in ("eta_O", "eta_B", "PD_kW", "rpm")}
        row[name]["cavitation_min_before"] = c["model_before"]["cavitation_margin_min"]
        row[name]["cavitation_min_after"] = c["model_after"]["cavitation_margin_min"]
    report(row, args.json)


if __name__ == "__main__":
    main()
