"""One quasi-steady all-blade revolution behind the hull (issue 28 item 3), timed.

    python benchmarks/behind_revolution.py [--case hsp5] [--angles 72] [--speed-kn 8]
        [--wake-fraction 0.35] [--rps 3.783] [--kutta pressure] [--mesh NC,MC] [--json FILE]

HSP-5 (5 blades) on its case mesh (the design mesh, 20 x 24 blade panels, hub 10/12/8, wake
80) in the built-in cruciform model wake (``diffprop.hull.wake_field.cruciform_wake``, w =
0.35 as uv120) at 8 kn and 227 rpm. Steps, each timed (wall seconds; ``first`` includes
tracing and XLA compilation):

* ``prepare``: mesh, key-blade body matrices and LU (``openwater.prepare``);
* ``mean_wake_solve``: the key-blade solve in the circumferential-mean wake
  (``bem.behind.solve_in_wake``, aligned sheet, the same Kutta form): the frozen sheet;
* ``all_blade_build``: per-copy blocks A_k, S_k, W_k and the factorised Fourier modes
  (``all_blades.prepare_all_blades``);
* ``revolution``: ``all_blades.quasi_steady_revolution`` at ``--angles`` blade angles (first
  call and one more), with ``--kutta`` (default "pressure": Newton on each angle's Z MC jumps;
  "linear": one solve for all angles).

Prints a table and with ``--json`` writes it (benchmarks/_report.py), with the peak resident
memory of the process (``resource.getrusage``, ru_maxrss) and the results: mean KT, KQ, eta_B
(quasi-steady), the key-blade mean-wake KT beside them, the 5P total-thrust harmonic, the
blade's 4P harmonic and the largest -Cp_min over the revolution with its radius and angle.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from functools import partial
from pathlib import Path

import jax
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import load_openwater, report  # noqa: E402

from diffprop.bem import all_blades as ab  # noqa: E402
from diffprop.bem import behind  # noqa: E402
from diffprop.bem import openwater as ow  # noqa: E402
from diffprop.hull import wake_field  # noqa: E402
from diffprop.io.mesh_case import mesh_options  # noqa: E402

KNOT_M_S = 1852.0 / 3600.0


def _timed(fn, *args, **kw):
    t = time.perf_counter()
    out = jax.block_until_ready(fn(*args, **kw))
    return out, time.perf_counter() - t


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="hsp5")
    ap.add_argument("--angles", type=int, default=72)
    ap.add_argument("--speed-kn", type=float, default=8.0)
    ap.add_argument("--wake-fraction", type=float, default=0.35)
    ap.add_argument("--rps", type=float, default=227.0 / 60.0)
    ap.add_argument("--kutta", default="pressure", choices=("linear", "pressure", "pressure-te"))
    ap.add_argument("--mesh", default=None, help="panel counts NC,MC (default: the case's)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)

    case, prop, owc = load_openwater(args.case)
    options = mesh_options(case, mesh=args.mesh)
    ship_speed = args.speed_kn * KNOT_M_S
    n = args.rps
    conditions = owc.conditions
    field = wake_field.cruciform_wake(args.wake_fraction, float(prop.hub_radius_ratio))
    sampler = partial(wake_field.sample, field)

    t0 = time.perf_counter()
    model, t_prepare = _timed(ow.prepare, prop, options)
    radius = float(prop.radius_m)
    r_R = np.asarray(field.radius_ratio)
    vx_mean, vt_mean, _ = wake_field.circumferential_mean(field, field.radius_ratio)
    inflow = behind.radial_inflow(r_R * radius, np.asarray(vx_mean) * ship_speed,
                                  np.asarray(vt_mean) * ship_speed)
    settings = ow.SolverSettings(kutta=args.kutta)
    t = time.perf_counter()
    point = behind.solve_in_wake(model, inflow, n, conditions, settings)
    t_mean = time.perf_counter() - t
    abm, t_build = _timed(ab.prepare_all_blades, model, point.wake_nodes)
    va_mean = float(point.mean_axial_speed_m_s)
    run = partial(ab.quasi_steady_revolution, abm, sampler, n, ship_speed, args.angles,
                  conditions=conditions, mean_axial_speed_m_s=va_mean, kutta=args.kutta)
    res, t_first = _timed(run)
    res, t_again = _timed(run)
    total = time.perf_counter() - t0

    cp = np.asarray(res.cp_min)                      # (A, Z, MC)
    a, b, j = np.unravel_index(np.argmax(cp), cp.shape)
    kt_h = np.asarray(res.thrust_harmonics)
    kt_b = np.asarray(res.blade_thrust_harmonics)
    z = prop.blades
    out = {
        "case": args.case,
        "blades": z,
        "angles": args.angles,
        "panels": int(model.panels.areas.shape[0]),
        "label": res.label,
        "kutta": args.kutta,
        "speed_kn": args.speed_kn,
        "shaft_speed_rps": n,
        "wake": f"{field.source}, w = {args.wake_fraction}",
        "advance_ratio": float(res.advance_ratio),
        "seconds": {"prepare": t_prepare, "mean_wake_solve": t_mean,
                    "all_blade_build": t_build, "revolution_first": t_first,
                    "revolution": t_again, "total": total},
        "peak_memory_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "KT_mean": float(res.mean_thrust_coefficient),
        "KQ_mean": float(res.mean_torque_coefficient),
        "eta_B": float(res.efficiency),
        "KT_mean_wake_key_blade": float(point.forces.thrust_coefficient),
        "KQ_mean_wake_key_blade": float(point.forces.torque_coefficient),
        "KT_total_harmonic_ZP_over_mean": float(kt_h[z] / kt_h[0]),
        "KT_blade_harmonic_4P_over_mean": float(kt_b[4] / kt_b[0]),
        "KT_blade_harmonic_1P_over_mean": float(kt_b[1] / kt_b[0]),
        "minus_cp_min_max": float(cp[a, b, j]),
        "minus_cp_min_max_r_R": float(res.strip_radius_m[j] / radius),
        "minus_cp_min_max_wake_theta_deg": float(np.degrees(res.strip_wake_theta_rad[a, b, j])),
        "mean_wake_converged": bool(point.wake_converged),
        "kutta_converged_all_angles": bool(np.all(np.asarray(res.kutta_converged))),
        "kutta_iterations_max": float(np.max(np.asarray(res.kutta_iterations))),
        "kutta_residual_max": float(np.max(np.asarray(res.kutta_residual))),
    }
    report(out, args.json)
    return out


if __name__ == "__main__":
    main()
