"""Benchmark of the key-blade solve in a circumferential-mean wake against open water.

    python benchmarks/behind.py [--repeats 3] [--json FILE]

DTMB 4119 on the default mesh, the case's open-water settings (pressure Kutta, aligned wake)
at J = 0.833, one model (mesh, body matrices, LU: shared by both solves). Timed, each the
first call and then the best of ``--repeats`` rounds in alternation (``_report``):

* ``openwater``: ``openwater.solve_point`` at J;
* ``behind_uniform``: ``behind.solve_in_wake`` in the uniform inflow of the same V_A (the
  same flow, so the same alignment iterations: the overhead of the local-inflow path alone);
* ``behind_wake``: the same in a model wake of the same volumetric mean: a 1/7 power-law
  profile v_x ~ ((r - r_h) / (R - r_h) + 0.05)^(1/7) scaled to the mean, with a swirl
  v_t = -0.05 V_A (1 - r/R) against the rotation (its alignment may take other iterations).

Reports the seconds, ``*_over_openwater`` (best over best, and the median of the per-round
ratios, where the box's load is the same for both), the alignment iterations of each, and the
peak resident memory. The goal of issue 28 is the key-blade mean-wake solve within 1.2x of
the open-water solve.
"""

from __future__ import annotations

import argparse
import resource

import jax
import numpy as np
from _report import interleaved_best_of, load_openwater, report

import diffprop  # noqa: F401
from diffprop.bem import behind
from diffprop.bem import openwater as ow
from diffprop.bem.kinematics import mean_axial_speed
from diffprop.geometry.mesh import MeshOptions

J = 0.833


def model_wake(prop, va, nodes=17):
    """The benchmark's radial wake (module docstring) of volumetric mean ``va``."""
    rh, rt = prop.hub_radius_ratio * prop.radius_m, prop.radius_m
    r = np.linspace(rh, rt, nodes)
    shape = ((r - rh) / (rt - rh) + 0.05) ** (1.0 / 7.0)
    mean = float(mean_axial_speed(behind.radial_inflow(r, shape), rh, rt))
    return behind.radial_inflow(r, va * shape / mean, -0.05 * va * (1.0 - r / rt))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", default=None, metavar="FILE")
    args = ap.parse_args(argv)
    _, prop, owc = load_openwater("dtmb4119")
    settings, conditions = owc.settings, owc.conditions
    n = float(conditions.shaft_speed_rps)
    model = ow.prepare(prop, MeshOptions())
    jax.block_until_ready(model.factors.lu)
    va = J * n * prop.diameter_m
    rh, rt = prop.hub_radius_ratio * prop.radius_m, prop.radius_m
    uniform = behind.radial_inflow(np.linspace(rh, rt, 17), np.full(17, va))
    wake = model_wake(prop, va)

    fns = {
        "openwater": lambda: ow.solve_point(model, J, conditions, settings),
        "behind_uniform": lambda: behind.solve_in_wake(model, uniform, n, conditions, settings),
        "behind_wake": lambda: behind.solve_in_wake(model, wake, n, conditions, settings),
    }
    timings, rounds = interleaved_best_of(fns, repeats=args.repeats)
    base = timings["openwater"]
    out = {"mesh": "default", "panels": int(model.matrices.dipole.shape[0]),
           "advance_ratio": J, "wake_pitch": settings.wake_pitch, "kutta": settings.kutta,
           "repeats": args.repeats}
    for name, t in timings.items():
        out[f"{name}_seconds"] = t.best
        out[f"{name}_first_seconds"] = t.first
        out[f"{name}_wake_iterations"] = int(t.out.wake_iterations)
        out[f"{name}_KT"] = float(t.out.forces.thrust_coefficient)
        if name != "openwater":
            out[f"{name}_over_openwater"] = t.best / base.best
            out[f"{name}_over_openwater_median_round"] = float(
                np.median([r[name] / r["openwater"] for r in rounds]))
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    report(out, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
