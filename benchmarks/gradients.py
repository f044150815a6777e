"""Benchmark of design gradients through the whole BEM (issue 5).

    python benchmarks/gradients.py [--quick] [--json FILE] [--panels NC,MC [--no-fd]]
        [--wake aligned|undisturbed|both] [--breakdown] [--passes] [--closure]

At the default mesh (``--quick``: a 10 x 8 coarse mesh), pressure Kutta, for the design
space pitch/skew/chord/camber (5 control points each; --quick: 3), measured in one run.
The wake pitch (``--wake``): by default both, the aligned wake first, since that is the
default evaluation (``SolverSettings()``, the case files, ``diffprop sensitivity``); the
top-level keys below are for it, and the key ``undisturbed`` holds the same timings for
the wake pitch fixed at the undisturbed inflow (one solve, no fixed point), at the same
design in the same run. ``--quick`` times the undisturbed wake alone (the aligned one's
compile takes it past a few minutes).

* ``forward_seconds``: one evaluation of eta (compiled; compile excluded);
* ``gradient_seconds``: reverse-mode gradient of eta w.r.t. all n variables,
  ``jax.jit(jax.grad(lambda f, x: f(x)["eta"], argnums=1))(f, x)`` (one compiled program;
  the evaluation ``f`` is a pytree, so its pair lists are arguments of that program);
* ``grad_over_forward``: their ratio (goal <= 3); the two are called in alternation,
  ``REPEATS`` rounds, each the best of its rounds; ``grad_over_forward_rounds`` gives the
  range and median of the ratio within each round (the same box load for both), also as
  numbers (``grad_over_forward_rounds_min``, ``_median``, ``_max``, as the key
  ``undisturbed`` has them);
* ``gradient_unjitted_seconds``, ``unjitted_grad_over_forward``: the same with a bare
  ``jax.grad(eta)`` (the forward and reverse parts as two programs, with partial evaluation
  and transposition in Python on every call); NaN with ``--quick`` unless ``--unjitted``;
* ``fd_over_ad``: the speed-up over finite differences of all variables as the issue
  defines it, n + 1 evaluations (one-sided differences) over the gradient time, the
  evaluations' time taken from the timed central-difference loop (``fd_seconds``, 2 n
  evaluations at the step h) as ``fd_seconds (n + 1) / (2 n)``; ``fd_central_over_ad``:
  the 2 n central differences themselves over the gradient time (the cost of a two-sided
  check);
* ``max_rel_error``: per-variable AD vs FD at a seeded random admissible design, the FD
  Richardson-extrapolated from central differences at the steps h and h / 2 (h =
  ``--fd-step`` of each bound width, default 1e-3), which removes their O(h^2) truncation;
  ``max_rel_error_central``: the same against the central differences at h alone (the
  truncation shows there);
* ``peak_rss_mb``: the process' peak after the headline wake's gradients;
  ``peak_rss_mb_all`` after the other wake's too;
* ``wall_seconds``: the whole run from the script's first line to the report, imports,
  setup, compiles, timings and checks included (what ``time`` gives, less the interpreter's
  start; issue 5's "--quick finishes in about a minute").

``--closure`` adds ``gradient_closure_seconds`` and ``gradient_closure_compile_seconds``:
the same gradient jitted as a closure over ``f`` (``jax.jit(jax.grad(lambda x:
f(x)["eta"]))``), whose pair lists become constants embedded in the compiled program.

``--breakdown`` adds ``breakdown_gradient_seconds``: the gradient with the body matrices
(A, S), the wake matrix W, or both held constant (``stop_gradient``), and with one influence
pass held at a time (body or wake, near-pair corrections or all-pairs far form), so the
differences from "none" are those reverse passes in place (all compiled from the same traced
evaluation, timed interleaved, best of REPEATS).

``--passes`` adds ``pass_seconds``: each of the four influence passes alone (body / wake,
near-pair corrections / all-pairs far form) at the same design, as a function of the panel
centroids and corners, with a seeded random cotangent: ``forward``; ``reverse``, which is
``jax.jit(jax.grad)`` of a loss linear in the pass' output (XLA then drops the pass' forward,
whose value that gradient never needs, so only the custom VJP's recomputation and cotangent
work run); and ``forward_and_reverse``, the same for a loss nonlinear in the output (sin),
whose gradient needs the forward too. ``reverse`` is what the pass adds to the whole
gradient, where its forward runs anyway for the solve.

``--panels NC,MC`` replaces the blade mesh (e.g. ``40,44``: 4 016 key panels, the issue's
"about 4 000 body panels" memory check) and ``--no-fd`` skips the finite differences there.
"""

from __future__ import annotations

# ruff: noqa: E402   (the clock starts before the imports, which wall_seconds counts)
import time

_STARTED = time.perf_counter()

import argparse
import dataclasses
import resource
import warnings

import jax
import jax.numpy as jnp
import numpy as np
from _report import best_of, interleaved_best_of, report

import diffprop  # noqa: F401
from diffprop.bem import openwater as ow
from diffprop.design import bounds, make_design_space
from diffprop.design.evaluate import open_water_function
from diffprop.geometry.mesh import MeshOptions, build_mesh_compiled, mesh_stats
from diffprop.io.case import load_case
from diffprop.io.propeller import load_propeller

J_DESIGN = 0.833   # DTMB 4119's design advance ratio, where every timing is taken
REPEATS = 7      # timed rounds of the forward and the gradient (best one reported)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", default=None, metavar="FILE")
    ap.add_argument("--wake", default=None, choices=("aligned", "undisturbed", "both"),
                    help="wake pitch of the evaluation (default: both, aligned first, the "
                         "default evaluation; --quick: undisturbed)")
    ap.add_argument("--panels", default=None, metavar="NC,MC",
                    help="blade panels (chordwise per side, radial) instead of the preset")
    ap.add_argument("--no-fd", action="store_true", help="skip the finite differences")
    ap.add_argument("--unjitted", action=argparse.BooleanOptionalAction, default=None,
                    help="also time the bare jax.grad (default: yes, but not with --quick, "
                         "where its tracing and compiling of the pieces take most of a "
                         "minute)")
    ap.add_argument("--breakdown", action="store_true",
                    help="also time the gradient with the body / wake matrices or one "
                         "influence pass held constant")
    ap.add_argument("--passes", action="store_true",
                    help="also time each influence pass alone: forward, reverse alone, both")
    ap.add_argument("--closure", action="store_true",
                    help="also time the gradient jitted as a closure over f")
    ap.add_argument("--fd-step", type=float, default=1e-3,
                    help="central-difference step as a fraction of each bound width")
    args = ap.parse_args(argv)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prop = load_propeller(load_case("dtmb4119"))
    ncp = 3 if args.quick else 5
    space = make_design_space(prop, ("pitch", "skew", "chord", "camber"), control_points=ncp)
    mesh = (MeshOptions(chordwise_panels=10, radial_panels=8, wake_panels=16,
                        hub_upstream_panels=4, hub_downstream_panels=4,
                        hub_circumferential_panels=4) if args.quick else MeshOptions())
    if args.panels:
        nc, mc = (int(v) for v in args.panels.split(","))
        mesh = mesh.replace(chordwise_panels=nc, radial_panels=mc)
    wake = args.wake or ("undisturbed" if args.quick else "both")
    wakes = ("aligned", "undisturbed") if wake == "both" else (wake,)
    lo, hi = bounds(space)
    # a seeded random admissible design (the base design is checked in
    # tests/test_design_gradients.py)
    x = jnp.asarray(lo + (hi - lo) * np.random.default_rng(7).uniform(0.3, 0.7, lo.size))
    conditions = ow.OpenWaterConditions(reynolds_07R=1e6)
    # the first wake is the headline (the default evaluation, aligned, unless --wake or
    # --quick says otherwise); finite differences, the bare jax.grad, --closure,
    # --breakdown and --passes are taken for it
    settings = ow.SolverSettings(kutta="pressure", wake_pitch=wakes[0])
    f, timed, rounds, setup_s = _time_gradient(space, x, mesh, settings, conditions)
    headline = _wake_summary(timed, rounds)
    fwd, grad_s = headline["forward_seconds"], headline["gradient_seconds"]
    g = timed["gradient"].out
    eta = lambda x: f(x)["eta"]     # f calls one jitted program: the forward is compiled
    unjitted = (not args.quick) if args.unjitted is None else args.unjitted
    grad_eager_s = best_of(jax.grad(eta), x, repeats=REPEATS).best if unjitted else float("nan")
    closure = None
    if args.closure:
        timing = best_of(jax.jit(jax.grad(eta)), x, repeats=REPEATS)
        closure = {"gradient_closure_seconds": timing.best,
                   "gradient_closure_compile_seconds": timing.first - timing.best,
                   "gradient_closure_max_difference": float(np.max(np.abs(
                       np.asarray(timing.out) - np.asarray(g))))}
    g = np.asarray(g)
    peak_rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0

    n = x.size
    check = ({"fd_seconds": float("nan"), "max_rel_error": float("nan"),
              "max_rel_error_central": float("nan")} if args.no_fd
             else _fd_check(eta, g, x, lo, hi, args.fd_step))
    fd_s = check["fd_seconds"]
    breakdown = _breakdown(space, x, mesh, settings, conditions) if args.breakdown else None
    passes = _passes(space, x, mesh, settings, conditions) if args.passes else None
    others = {}
    for other in wakes[1:]:   # the same design and mesh, the other wake pitch, in this run
        other_settings = dataclasses.replace(settings, wake_pitch=other)
        f2, t2, r2, _ = _time_gradient(space, x, mesh, other_settings, conditions)
        others[other] = _wake_summary(t2, r2)
        if not args.no_fd:   # the same check for this wake (its timing is not reported)
            result = _fd_check(lambda x, f2=f2: f2(x)["eta"], t2["gradient"].out, x, lo, hi,
                               args.fd_step)
            others[other].update(max_rel_error=result["max_rel_error"],
                                 max_rel_error_central=result["max_rel_error_central"])
    counts = mesh_stats(build_mesh_compiled(prop, ow.resolve_options(prop, mesh)))
    key_panels = counts["blade_panels_per_blade"] + counts["hub_panels_per_sector"]
    out = {
        "mesh": f"{mesh.chordwise_panels}x{mesh.radial_panels}"
                + (" (coarse)" if args.quick and not args.panels else ""),
        "key_panels": int(key_panels), "variables": int(n),
        "wake_pitch": wakes[0], "setup_seconds": setup_s,
        "forward_compile_seconds": timed["forward"].first - fwd,
        "timing": f"best of {REPEATS} calls (forward and gradient: rounds in alternation)",
        **headline,
        "grad_over_forward_rounds": f"{headline['grad_over_forward_rounds_min']:.2f} .. "
                                    f"{headline['grad_over_forward_rounds_max']:.2f}, median "
                                    f"{headline['grad_over_forward_rounds_median']:.2f}",
        "gradient_unjitted_seconds": grad_eager_s, "unjitted_grad_over_forward": grad_eager_s / fwd,
        "fd_seconds": fd_s, "fd_over_ad": fd_s * (n + 1) / (2 * n) / grad_s,
        "fd_central_over_ad": fd_s / grad_s,
        "fd_step": args.fd_step, "max_rel_error": check["max_rel_error"],
        "max_rel_error_central": check["max_rel_error_central"],
        "peak_rss_mb": peak_rss_mb,
    }
    out.update(others)
    if others:   # the process' peak after the other wake's gradient too
        out["peak_rss_mb_all"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    if closure:
        out.update(closure)
    if breakdown:
        out["breakdown_gradient_seconds"] = breakdown
    if passes:
        out["pass_seconds"] = passes
    out["wall_seconds"] = time.perf_counter() - _STARTED
    report(out, args.json)
    return 0


def _central_differences(fn, x, lo, hi, step):
    """Central differences of the scalar ``fn`` in each variable, the step ``step`` of that
    variable's bound width (step choice: docs/performance.md)."""
    fd = np.zeros(x.size)
    for i in range(x.size):
        h = step * (hi[i] - lo[i])
        e = jnp.zeros(x.size).at[i].set(h)
        fd[i] = (float(fn(x + e)) - float(fn(x - e))) / (2 * h)
    return fd


def _fd_check(fn, g, x, lo, hi, step):
    """AD gradient ``g`` of ``fn`` against finite differences: ``fd_seconds`` (the 2 n
    central differences at the step h = ``step`` of each bound width, timed),
    ``max_rel_error`` against their Richardson extrapolation with the step h / 2,
    (4 D(h/2) - D(h)) / 3, which removes the O(h^2) truncation that dominates the plain
    difference at h = 1e-3 (docs/performance.md), and ``max_rel_error_central`` against D(h)."""
    t = time.perf_counter()
    d_h = _central_differences(fn, x, lo, hi, step)
    fd_seconds = time.perf_counter() - t
    d_h2 = _central_differences(fn, x, lo, hi, step / 2)
    return {"fd_seconds": fd_seconds, "max_rel_error": _max_rel(g, (4.0 * d_h2 - d_h) / 3.0),
            "max_rel_error_central": _max_rel(g, d_h)}


def _wake_summary(timed, rounds):
    """One wake's keys: best forward and gradient, their ratio, the gradient's compile time
    and the ratio within each timed round (min, median, max)."""
    fwd, grad = timed["forward"], timed["gradient"]
    ratios = [r["gradient"] / r["forward"] for r in rounds]
    return {"forward_seconds": fwd.best, "gradient_seconds": grad.best,
            "grad_over_forward": grad.best / fwd.best,
            "gradient_compile_seconds": grad.first - grad.best,
            "grad_over_forward_rounds_min": float(np.min(ratios)),
            "grad_over_forward_rounds_median": float(np.median(ratios)),
            "grad_over_forward_rounds_max": float(np.max(ratios))}


def _max_rel(g, fd):
    """Largest per-variable |AD - FD| / |FD|, the denominator floored at 1e-3 of the
    largest |FD| (variables the output hardly depends on)."""
    g, fd = np.asarray(g), np.asarray(fd)
    return float((np.abs(g - fd) / np.maximum(np.abs(fd), 1e-3 * np.max(np.abs(fd)))).max())


def _time_gradient(space, x, mesh, settings, conditions):
    """The evaluation ``f`` of eta at ``x`` and its forward and jitted reverse-mode gradient
    timed in alternation (``REPEATS`` rounds, compile excluded): (f, timings, rounds,
    setup seconds)."""
    t = time.perf_counter()
    f = open_water_function(space, J_DESIGN, mesh_options=mesh, settings=settings, x_ref=x,
                            conditions=conditions)
    setup_s = time.perf_counter() - t
    eta = lambda x: f(x)["eta"]     # f calls one jitted program: the forward is compiled
    # the gradient compiled as one program too, as an optimisation loop would use it, with f
    # (a pytree) as its argument; the un-jitted jax.grad (two programs, residuals handed
    # between them, partial evaluation and transposition in Python on every call) is
    # reported beside it by the caller
    grad_f = jax.jit(jax.grad(lambda f, x: f(x)["eta"], argnums=1))
    grad = lambda x: grad_f(f, x)
    # the forward and the gradient called in alternation, so both see the same box load
    timed, rounds = interleaved_best_of({"forward": eta, "gradient": grad}, x, repeats=REPEATS)
    return f, timed, rounds, setup_s


def _reference(space, x, mesh, settings, conditions):
    """The concrete reference solve at ``x`` and its fixed pair lists, as
    ``open_water_function`` makes them: (options, model, point, near_body, near_wake)."""
    from diffprop.design import evaluate as ev
    from diffprop.design.parameterisation import to_propeller

    prop = to_propeller(space, x)
    options = ow.resolve_options(prop, mesh)
    model = ow.prepare(prop, options)
    point = ow.solve_point(model, J_DESIGN, conditions, settings)
    return (options, model, point, *ev.fixed_pair_lists(model, point.wake_nodes))


def _breakdown(space, x, mesh, settings, conditions):
    """Gradient seconds with the body matrices, the wake matrix or both held constant, and
    with one influence pass held at a time (the near-pair corrections or the all-pairs far
    form, of the body (source and doublet) or of the wake (doublet only)): the differences
    from "none" are those passes' reverse costs in place."""
    from diffprop.bem import influence, solver
    from diffprop.design import evaluate as ev

    options, _, point, near_body, near_wake = _reference(space, x, mesh, settings, conditions)
    body_fn, wake_fn = solver.assemble_body, solver.assemble_wake
    near_fn, far_fn = influence._near_corrections, influence._far_matrices
    held = {"none": set(), "body_matrices": {"body"}, "wake_matrix": {"wake"},
            "both": {"body", "wake"}, "body_near_pass": {"body_near"},
            "body_far_pass": {"body_far"}, "wake_near_pass": {"wake_near"},
            "wake_far_pass": {"wake_far"}}

    def holding(fn, part):
        """``fn`` with its output held constant when ``part`` is in the current variant."""
        def wrapped(*a, **k):
            out = fn(*a, **k)
            return jax.tree_util.tree_map(jax.lax.stop_gradient, out) if part in parts else out
        return wrapped

    def holding_pass(fn, kind):
        """A kernel pass, told apart by ``want_source`` (its 4th argument): True for the body."""
        def wrapped(*a):
            out = fn(*a)
            side = "body" if a[3] else "wake"
            return jax.lax.stop_gradient(out) if f"{side}_{kind}" in parts else out
        return wrapped

    parts: set = set()
    grads = {}
    try:
        solver.assemble_body = holding(body_fn, "body")
        solver.assemble_wake = holding(wake_fn, "wake")
        influence._near_corrections = holding_pass(near_fn, "near")
        influence._far_matrices = holding_pass(far_fn, "far")
        for name, which in held.items():
            parts.clear()
            parts.update(which)     # read by the wrappers while this variant is traced

            def eta(x, near_body, near_wake, pitch):
                return ev._evaluate_body(space, x, near_body, near_wake, pitch,
                                         jnp.asarray(J_DESIGN), conditions, settings,
                                         options)["eta"]

            # a new function per variant, so each is traced (and held) afresh
            g = jax.jit(jax.grad(eta))
            jax.block_until_ready(g(x, near_body, near_wake, point.wake_pitch_m))
            grads[name] = g
    finally:
        solver.assemble_body, solver.assemble_wake = body_fn, wake_fn
        influence._near_corrections, influence._far_matrices = near_fn, far_fn
    best = dict.fromkeys(grads, np.inf)
    for _ in range(REPEATS):
        for name, g in grads.items():
            t = time.perf_counter()
            jax.block_until_ready(g(x, near_body, near_wake, point.wake_pitch_m))
            best[name] = min(best[name], time.perf_counter() - t)
    return best


def _passes(space, x, mesh, settings, conditions):
    """Seconds of each influence pass alone (best of REPEATS, compiled): see ``--passes``."""
    from diffprop.bem import influence, solver

    _, model, point, near_body, near_wake = _reference(space, x, mesh, settings, conditions)
    body = ow.bem_body(model.mesh, point.wake_nodes)
    panels = solver.body_panels(body)
    centroids = panels.centroids
    body_corners = solver._copies(panels.corners, body.blades)
    wake_corners = solver._grouped_wake(body)
    rng = np.random.default_rng(3)
    out = {}
    for side, corners, near, source in (("body", body_corners, near_body, True),
                                        ("wake", wake_corners, near_wake, False)):
        groups = int(np.prod(corners.shape[:-3]))
        for kind in ("near", "far"):
            def run(points, corners, kind=kind, near=near, source=source, groups=groups):
                geom = influence.panel_geometry(corners.reshape(-1, 4, 3))
                if kind == "near":
                    parts = influence._near_corrections(points, geom, near, source, 1024)
                else:
                    parts = influence._far_matrices(points, geom, groups, source, None)
                return [a for a in parts if a is not None]

            shapes = [a.shape for a in jax.jit(run)(centroids, corners)]
            cot = [jnp.asarray(rng.standard_normal(sh)) for sh in shapes]

            def linear(p, c, run=run, cot=cot):
                return sum(jnp.sum(a * g) for a, g in zip(run(p, c), cot, strict=True))

            def nonlinear(p, c, run=run, cot=cot):
                return sum(jnp.sum(jnp.sin(a) * g) for a, g in zip(run(p, c), cot, strict=True))

            fns = {"forward": jax.jit(linear),
                   "reverse": jax.jit(jax.grad(linear, argnums=(0, 1))),
                   "forward_and_reverse": jax.jit(jax.grad(nonlinear, argnums=(0, 1)))}
            for name, fn in fns.items():
                out[f"{side}_{kind}.{name}"] = best_of(fn, centroids, corners,
                                                         repeats=REPEATS).best
    return out


if __name__ == "__main__":
    raise SystemExit(main())
