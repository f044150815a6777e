"""One quasi-steady all-blade revolution WITH the free-surface image (issue 28 item 4), timed.

    python benchmarks/behind_image.py [--case hsp5] [--angles 75] [--speed-kn 8]
        [--wake-fraction 0.35] [--rps 3.783] [--depth-m 2.0] [--image negative]
        [--mesh NC,MC] [--method relabelled|direct] [--json FILE]

HSP-5 (5 blades) on its case mesh (the design mesh) in the built-in cruciform model wake
(w = 0.35, as uv120) at 8 kn and 227 rpm, shaft 2.0 m below the surface (uv120's surface
condition, tip immersion (h - R)/D = 0.87), negative image (phi = 0; ERRATA 14), linear
(Morino) Kutta on the frozen sheet of the key-blade mean-wake solve. Steps (wall seconds;
``first`` includes tracing and XLA compilation):

* ``prepare``: mesh, key-blade body matrices and LU (``openwater.prepare``);
* ``mean_wake_solve``: the key-blade solve in the circumferential-mean wake (the frozen sheet);
* ``all_blade_build``: per-copy blocks and the factorised Fourier modes;
* ``image_pairs``: the image's near-pair lists (``image.key_row_pairs`` for the key rows of
  the base angles, ``--method relabelled``; ``image.image_near_pairs`` for every angle,
  ``--method direct``; none needed where ``image.far_only`` proves the far form exact enough);
* ``revolution_no_image``: ``all_blades.quasi_steady_revolution`` (linear Kutta), first call
  and one more;
* ``revolution_image``: the revolution with the image at ``--angles`` angles, its compilation
  (``revolution_image_compile``, ahead of time) and one run. ``--method relabelled``
  (default): ``all_blades.quasi_steady_revolution(image=ImageOptions(...))``, the image blocks
  from the key blade's rows by the blade-relabelling symmetry (``image`` eq. 3: with
  ``--angles`` a multiple of Z, 1/Z of the dense blocks per angle; the default 75 angles
  for 5 blades); ``--method direct``: ``image.image_revolution``, per angle the dense image
  blocks D', S', W' (Z N x Z N, far form). Both: a GMRES solve per angle preconditioned by
  the circulant solve.

Prints a table and with ``--json`` writes it (benchmarks/_report.py), with the peak resident
memory (ru_maxrss) and the results: mean KT, KQ with and without the image, their change, the
blade's 1P thrust harmonic, and the largest GMRES relative residual.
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
from diffprop.bem import image as im  # noqa: E402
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
    ap.add_argument("--angles", type=int, default=75)
    ap.add_argument("--speed-kn", type=float, default=8.0)
    ap.add_argument("--wake-fraction", type=float, default=0.35)
    ap.add_argument("--rps", type=float, default=227.0 / 60.0)
    ap.add_argument("--depth-m", type=float, default=2.0)
    ap.add_argument("--image", default="negative", choices=("negative", "rigid", "none"))
    ap.add_argument("--mesh", default=None, help="panel counts NC,MC (default: the case's)")
    ap.add_argument("--method", default="relabelled", choices=("relabelled", "direct"))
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
    settings = ow.SolverSettings(kutta="linear")
    t = time.perf_counter()
    point = behind.solve_in_wake(model, inflow, n, conditions, settings)
    t_mean = time.perf_counter() - t
    abm, t_build = _timed(ab.prepare_all_blades, model, point.wake_nodes)
    va_mean = float(point.mean_axial_speed_m_s)

    geom = im.image_geometry(abm)
    theta0 = np.asarray(ab.blade_angles(args.angles, model.mesh.rotation))
    t = time.perf_counter()
    far = im.far_only(geom, args.depth_m)
    orbits = im.relabelling(theta0, prop.blades)
    if args.method == "relabelled":
        pairs = jax.block_until_ready(im.key_row_pairs(geom, args.depth_m, orbits.bases))
    else:
        pairs = jax.block_until_ready(im.image_near_pairs(geom, args.depth_m, theta0))
    t_pairs = time.perf_counter() - t
    near_count = int(np.asarray(pairs.body.valid).sum() + np.asarray(pairs.wake.valid).sum())

    plain = partial(ab.quasi_steady_revolution, abm, sampler, n, ship_speed, args.angles,
                    conditions=conditions, mean_axial_speed_m_s=va_mean, kutta="linear")
    ref, t_plain_first = _timed(plain)
    ref, t_plain = _timed(plain)
    if args.method == "relabelled":
        run = partial(ab.quasi_steady_revolution, abm, sampler, n, ship_speed, args.angles,
                      conditions=conditions, mean_axial_speed_m_s=va_mean, kutta="linear",
                      image=ab.ImageOptions(np.float64(args.depth_m), args.image),
                      image_geometry=geom, image_pairs=pairs)
    else:
        run = partial(im.image_revolution, abm, sampler, n, ship_speed, args.angles,
                      depth_m=args.depth_m, image=args.image, conditions=conditions,
                      mean_axial_speed_m_s=va_mean, geometry=geom, pairs=pairs)
    t = time.perf_counter()
    compiled = run(lower_only=True).compile()
    t_compile = time.perf_counter() - t
    res, t_again = _timed(run, compiled=compiled)
    total = time.perf_counter() - t0

    kt_b, _ = ab.harmonics(res.thrust_coefficient[:, 0])
    kt_b0, _ = ab.harmonics(ref.thrust_coefficient[:, 0])
    kt_b, kt_b0 = np.asarray(kt_b), np.asarray(kt_b0)
    kt, kt0 = float(res.mean_thrust_coefficient), float(ref.mean_thrust_coefficient)
    kq, kq0 = float(res.mean_torque_coefficient), float(ref.mean_torque_coefficient)
    out = {
        "case": args.case,
        "blades": prop.blades,
        "angles": args.angles,
        "panels_per_blade_and_hub_sector": int(model.panels.areas.shape[0]),
        "all_blade_unknowns": int(model.panels.areas.shape[0] * prop.blades),
        "label": res.label,
        "method": args.method,
        "angle_orbits_under_2pi_over_Z": int(orbits.members.shape[0]),
        "key_row_sets_built": int(orbits.bases.size),
        "kutta": "linear",
        "image": args.image,
        "shaft_depth_m": args.depth_m,
        "tip_immersion_over_D": (args.depth_m - radius) / float(prop.diameter_m),
        "far_form_proved_everywhere": bool(far),
        "image_near_pairs_total": near_count,
        "speed_kn": args.speed_kn,
        "shaft_speed_rps": n,
        "wake": f"{field.source}, w = {args.wake_fraction}",
        "advance_ratio": float(res.advance_ratio),
        "seconds": {"prepare": t_prepare, "mean_wake_solve": t_mean,
                    "all_blade_build": t_build, "image_pairs": t_pairs,
                    "revolution_no_image_first": t_plain_first,
                    "revolution_no_image": t_plain,
                    "revolution_image_compile": t_compile, "revolution_image": t_again,
                    "total": total},
        "peak_memory_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "KT_mean_image": kt,
        "KT_mean_no_image": kt0,
        "KT_change_relative": kt / kt0 - 1.0,
        "KQ_mean_image": kq,
        "KQ_mean_no_image": kq0,
        "KQ_change_relative": kq / kq0 - 1.0,
        "KT_blade_harmonic_1P_over_mean_image": float(kt_b[1] / kt_b[0]),
        "KT_blade_harmonic_1P_over_mean_no_image": float(kt_b0[1] / kt_b0[0]),
        "gmres_converged_all_angles": bool(np.all(np.asarray(
            res.kutta_converged if args.method == "relabelled" else res.converged))),
        "gmres_relative_residual_max": float(np.max(np.asarray(
            res.image_solve_residual if args.method == "relabelled" else res.solve_residual))),
    }
    report(out, args.json)
    return out


if __name__ == "__main__":
    main()
