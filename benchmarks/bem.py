"""Benchmark of the open-water panel solution of DTMB 4119.

    python benchmarks/bem.py [--quick] [--json FILE]

Full: PROPAN's DTMB 4119 panel counts (40 chordwise per side x 40 radial = 3 200 panels per
blade, hub sector 72 axial x 16 circumferential = 1 152, wake 40 x 160 per blade); --quick:
the default mesh. Reports, measured in one run on this machine:

* ``compile_seconds``: first model build + first J minus the same work once compiled;
* ``seconds_per_J`` (6-point curve J = 0.5 .. 1.1, pressure Kutta, wake pitch set per J as
  the case says), and ``curve_seconds``; ``prepare_seconds`` (the J-independent model build:
  mesh, body matrices, LU) and ``curve_with_build_seconds``, their sum;
* ``solve_seconds``: our LU factorisation + solve of the body matrix (``solver.factorise``,
  ``solver.linear_solve``), and ``lapack_solve_seconds``: numpy.linalg.solve (LAPACK gesv)
  of the same matrix, each the best of 3 calls in alternation; ``curve_with_build_over_lapack``
  is the curve with the build in units of that LAPACK solve, measured in the same run (the
  10-s goal was 10.6 such solves on the 2026-12-18 box; the shared box's speed changes
  from day to day and within an hour, docs/performance.md, and the report records the CPU,
  the load and a LAPACK probe, ``_report.box_description``);
* ``ns_per_panel_pair``: body + wake assembly wall time / (field points x all source and
  doublet panels of all blades, wake included);
* ``peak_rss_mb``: peak resident memory of the process;
* with ``--profile``, ``stage_seconds``: compiled wall time of each stage (best of 3) at the
  last J of the curve: body far and near passes, LU, body and wake pair searches, wake far
  and near passes, and the flow solve with the pressure Kutta; and the wake far pass with its
  groups summed in one slice (``wake_far_unsliced``, best of 5 alternated with ``wake_far``).
"""

from __future__ import annotations

import argparse
import resource
import time

import jax
import numpy as np
from _report import best_of, interleaved_best_of, load_openwater, report

import diffprop  # noqa: F401
from diffprop.bem import influence, solver
from diffprop.bem import openwater as ow
from diffprop.geometry.mesh import MeshOptions

JS = (0.5, 0.7, 0.833, 0.9, 1.0, 1.1)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="default mesh instead of PROPAN's")
    ap.add_argument("--json", default=None, metavar="FILE")
    ap.add_argument("--wake", default=None, choices=("aligned", "undisturbed"))
    ap.add_argument("--profile", action="store_true", help="also time each stage")
    args = ap.parse_args(argv)
    _, prop, owc = load_openwater("dtmb4119")
    settings = owc.settings
    if args.wake:
        settings = ow.SolverSettings(kutta=settings.kutta, wake_pitch=args.wake)
    opts = MeshOptions() if args.quick else MeshOptions(
        chordwise_panels=40, radial_panels=40, hub_upstream_panels=16,
        hub_downstream_panels=16, hub_circumferential_panels=16, wake_panels=160)

    t0 = time.perf_counter()
    model = ow.prepare(prop, opts)
    jax.block_until_ready(model.factors.lu)
    p = ow.solve_point(model, JS[0], owc.conditions, settings)
    first = time.perf_counter() - t0

    t0 = time.perf_counter()
    model = ow.prepare(prop, opts)
    jax.block_until_ready(model.factors.lu)
    prepare_s = time.perf_counter() - t0
    times, pitch = [], None
    t_curve = time.perf_counter()
    for j in JS:
        t = time.perf_counter()
        p = ow.solve_point(model, j, owc.conditions, settings, initial_wake_pitch=pitch)
        jax.block_until_ready(p.forces.thrust_coefficient)
        pitch = p.wake_pitch_m if settings.wake_pitch == "aligned" else None
        times.append(time.perf_counter() - t)
    curve_s = time.perf_counter() - t_curve
    compile_s = max(first - prepare_s - times[0], 0.0)

    # assembly alone (compiled), body + one wake
    body = ow.bem_body(model.mesh, p.wake_nodes)
    near = solver.NearLists(model.near.body, ow._wake_near(model, p.wake_nodes))
    asm = jax.jit(lambda b, nr: (solver.assemble_body(b, nr).dipole, solver.assemble_wake(b, nr)))
    jax.block_until_ready(asm(body, near))
    t = time.perf_counter()
    jax.block_until_ready(asm(body, near))
    asm_s = time.perf_counter() - t
    n = model.matrices.dipole.shape[0]
    nw_panels = (body.wake_nodes.shape[0] - 1) * (body.wake_nodes.shape[1] - 1)
    pairs = n * prop.blades * (n + nw_panels)

    a = np.asarray(model.matrices.dipole)
    b = np.random.default_rng(0).normal(size=n)
    fac = jax.jit(lambda m, r: solver.linear_solve(m, solver.factorise(m), r))
    # best of 3 each, alternated (a single call varied by 15 % on the shared box)
    solves, _ = interleaved_best_of({"ours": lambda: fac(model.matrices.dipole, b),
                                     "lapack": lambda: np.linalg.solve(a, b)}, repeats=3)
    solve_s, lapack_s = solves["ours"].best, solves["lapack"].best

    out = {
        "mesh": "default" if args.quick else "PROPAN (40,40; hub 72x16; wake 160)",
        "panels": int(n), "wake_panels_per_blade": int(nw_panels), "blades": prop.blades,
        "wake_pitch": settings.wake_pitch, "kutta": settings.kutta,
        "compile_seconds": compile_s, "prepare_seconds": prepare_s,
        "seconds_per_J": float(np.mean(times)), "curve_seconds": curve_s,
        "curve_with_build_seconds": prepare_s + curve_s,
        "solve_seconds": solve_s, "lapack_solve_seconds": lapack_s,
        "solve_over_lapack": solve_s / lapack_s,
        "curve_with_build_over_lapack": (prepare_s + curve_s) / lapack_s,
        "assembly_seconds": asm_s, "ns_per_panel_pair": asm_s / pairs * 1e9,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }
    if args.profile:
        out["stage_seconds"] = stage_seconds(model, p, j, owc, settings)
    report(out, args.json)
    return 0


def stage_seconds(model, point, j, owc, settings) -> dict:
    """Compiled wall time of each stage at one J (best of 3): where a curve's time goes."""
    body0 = ow.bem_body(model.mesh, None)
    wake_body = ow.bem_body(model.mesh, point.wake_nodes)
    panels = solver.body_panels(body0)
    pts = panels.centroids
    body_corners = solver._copies(panels.corners, body0.blades)
    wake_corners = solver._grouped_wake(wake_body)
    near_b = model.near.body
    near_w = ow._wake_near(model, point.wake_nodes)
    groups_w = wake_corners.shape[0] * wake_corners.shape[1]

    def far(groups, source, slices=None):
        return jax.jit(lambda p, c: influence._far_matrices(
            p, influence.panel_geometry(c.reshape(-1, 4, 3)), groups, source, None, slices))

    def near(source):
        return jax.jit(lambda p, c, n: influence._near_corrections(
            p, influence.panel_geometry(c.reshape(-1, 4, 3)), n, source, 1024))

    far_b, far_w, far_w1 = far(body0.blades, True), far(groups_w, False), far(groups_w, False, 1)
    near_bf, near_wf = near(True), near(False)
    lu = jax.jit(solver.factorise)
    kw = dict(kutta=settings.kutta, tolerance=settings.kutta_tolerance,
              max_iterations=settings.kutta_max_iterations, friction=settings.friction)
    jj = jax.numpy.asarray(float(j))
    stages = {
        "body_far": lambda: far_b(pts, body_corners),
        "body_near": lambda: near_bf(pts, body_corners, near_b),
        "body_lu": lambda: lu(model.matrices.dipole).lu,
        "body_pair_search": lambda: solver.body_near_pairs(body0).valid,
        "wake_near": lambda: near_wf(pts, wake_corners, near_w),
        "wake_pair_search": lambda: ow._wake_near(model, point.wake_nodes).valid,
        "solve_with_wake": lambda: ow._solve_with_wake(
            model, point.wake_nodes, near_w, jj, owc.conditions, **kw)[1].thrust_coefficient,
    }
    out = {name: best_of(fn, repeats=3).best for name, fn in stages.items()}
    # the wake far pass as run (its groups added in slices, influence.GROUPED_SLICES) and in
    # one slice, alternated: the box's speed drifts within a run
    walls, _ = interleaved_best_of({"wake_far": lambda: far_w(pts, wake_corners),
                                    "wake_far_unsliced": lambda: far_w1(pts, wake_corners)},
                                   repeats=5)
    return {**out, **{k: v.best for k, v in walls.items()}}

if __name__ == "__main__":
    raise SystemExit(main())
