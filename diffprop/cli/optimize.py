"""``diffprop optimize``: gradient-based design of the propeller in the case's powering conditions.

    diffprop optimize --case uv120 [--out DIR] [--mesh design|verify|NC,MC] [--resume DIR]
                      [--max-iter N] [--force]

The problem (``[optimize]``, :mod:`diffprop.io.optimize_case`; physics and constraints in
:mod:`diffprop.design.optimize`, the optimiser in :mod:`diffprop.design.optimize_al`):
minimise sum_c w_c PD_c / PD_c(start) over the B-spline offsets of the design families, each
condition's shaft speed root-found to the required thrust inside the model, subject to the
cavitation, thickness, skew-extent, root-overlap and second-difference constraints.

Run management: one progress line per iteration on stderr (iteration, objective, worst
constraint, KKT residual, seconds per iteration); a checkpoint (``checkpoint.npz`` +
``checkpoint.json``, each written atomically, the json naming the npz's SHA-256) at every
iteration boundary; Ctrl-C ends the run at the next boundary (a second Ctrl-C aborts);
``--resume DIR`` continues a checkpoint of the same case (case hash checked) and mesh.

Writes into DIR: ``result.json``, ``history.csv``, ``optimized.toml`` + ``optimized.csv`` (the
design at 41 radii, a case every command accepts), ``distributions.png``, ``history.png``,
and the checkpoint files.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import signal
import sys
import time
from pathlib import Path

import jax
import numpy as np

from diffprop.cli import add_common_arguments, add_mesh_argument, mesh_options_from_args
from diffprop.errors import DiffpropError

COMMAND = "optimize"
HELP = "gradient-based design of the propeller in the powering conditions ([optimize])"
ORDER = 80
FILES = ("result.json", "history.csv", "optimized.toml", "optimized.csv", "distributions.png",
         "history.png", "checkpoint.npz", "checkpoint.json")
HISTORY_COLUMNS = ["iteration", "objective", "merit", "worst_constraint", "worst_name", "kkt",
                   "mu", "step", "evaluations", "time_s"]
CHECKPOINT_VERSION = 1
WRITTEN_RADII = 41


def add_arguments(parser) -> None:
    add_common_arguments(parser)
    add_mesh_argument(parser)
    parser.add_argument("--resume", default=None, metavar="DIR",
                        help="continue the checkpoint in DIR (same case and mesh); the "
                             "outputs go to DIR unless --out is given")
    parser.add_argument("--max-iter", type=int, default=None, metavar="N",
                        help="iterations (accepted steps) in all, counting a resumed run's "
                             "(default: [optimize] max_iter)")


# ---- checkpoints -----------------------------------------------------------------------------

def case_hash(case, mesh_label: str, extra: str = "") -> str:
    """SHA-256 of the case file's text (and every file its sections name), the mesh and
    ``extra``."""
    h = hashlib.sha256()
    h.update(case.path.read_bytes() if case.path.is_file() else
             json.dumps(case.data, sort_keys=True, default=str).encode())
    for path in sorted(_named_files(case)):
        h.update(path.read_bytes())
    h.update(mesh_label.encode())
    h.update(extra.encode())
    return h.hexdigest()


def _named_files(case) -> set:
    out = set()

    def walk(v):
        if isinstance(v, dict):
            for w in v.values():
                walk(w)
        elif isinstance(v, list):
            for w in v:
                walk(w)
        elif isinstance(v, str) and v:
            p = case.resolve(v)
            if p.is_file():
                out.add(p)
    walk(case.data)
    return out


def save_checkpoint(folder, state, *, case_hash_hex: str, key, history: list,
                    extra: dict | None = None) -> None:
    """Write ``checkpoint.npz`` then ``checkpoint.json`` (atomically; the json holds the npz's
    SHA-256 so a torn pair is detected)."""
    from diffprop.design.optimize_al import state_to_arrays
    from diffprop.io.output import atomic_write_bytes, atomic_write_text

    folder = Path(folder)
    arrays, meta = state_to_arrays(state)
    arrays["prng_key"] = np.asarray(jax.random.key_data(key))
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    data = buf.getvalue()
    atomic_write_bytes(folder / "checkpoint.npz", data)
    doc = dict(version=CHECKPOINT_VERSION, case_hash=case_hash_hex, state=meta,
               npz_sha256=hashlib.sha256(data).hexdigest(), history=history,
               extra=extra or {})
    atomic_write_text(folder / "checkpoint.json", json.dumps(doc, indent=1))


def load_checkpoint(folder, settings, *, case_hash_hex: str):
    """(state, PRNG key, history, extra) of the checkpoint in ``folder``; refuses another
    case's (one-line error)."""
    from diffprop.design.optimize_al import state_from_arrays

    folder = Path(folder)
    jpath, npath = folder / "checkpoint.json", folder / "checkpoint.npz"
    if not jpath.is_file() or not npath.is_file():
        raise DiffpropError(f"--resume {folder}: no checkpoint.json / checkpoint.npz there")
    doc = json.loads(jpath.read_text())
    if doc.get("version") != CHECKPOINT_VERSION:
        raise DiffpropError(f"--resume {folder}: checkpoint version {doc.get('version')} "
                            f"(allowed: {CHECKPOINT_VERSION})")
    if doc.get("case_hash") != case_hash_hex:
        raise DiffpropError(f"--resume {folder}: the checkpoint belongs to another case or "
                            "mesh (case hash differs); start a new run")
    data = npath.read_bytes()
    if hashlib.sha256(data).hexdigest() != doc.get("npz_sha256"):
        raise DiffpropError(f"--resume {folder}: checkpoint.npz does not match "
                            "checkpoint.json (torn write?)")
    with np.load(io.BytesIO(data)) as z:
        arrays = {k: z[k] for k in z.files}
    state = state_from_arrays(arrays, doc["state"], settings)
    key = jax.random.wrap_key_data(np.asarray(arrays["prng_key"]))
    return state, key, doc.get("history", []), doc.get("extra", {})


class StopFlag:
    """Ctrl-C sets the flag (the run ends at the next iteration boundary); a second Ctrl-C
    raises KeyboardInterrupt."""

    def __init__(self):
        self.stop = False
        self._old = None

    def __enter__(self):
        def handler(signum, frame):
            if self.stop:
                raise KeyboardInterrupt
            self.stop = True
            print("\ndiffprop optimize: stopping at the next iteration boundary (Ctrl-C "
                  "again to abort)", file=sys.stderr)
        try:
            self._old = signal.signal(signal.SIGINT, handler)
        except ValueError:                  # not the main thread
            self._old = None
        return self

    def __exit__(self, *exc):
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
        return False

    def __call__(self) -> bool:
        return self.stop


def drive(problem, settings, folder, *, case_hash_hex: str, seed: int = 0, resume=None,
          stream=None, should_stop=None):
    """Run (or resume from the checkpoint in ``resume``) the optimiser on ``problem``,
    checkpointing into ``folder`` at every iteration; returns (state, history)."""
    from diffprop.design import optimize_al as al

    stream = stream or sys.stderr
    Path(folder).mkdir(parents=True, exist_ok=True)
    if resume is not None:
        state, key, history, _ = load_checkpoint(resume, settings, case_hash_hex=case_hash_hex)
    else:
        state, key, history = None, jax.random.PRNGKey(seed), []
    z0 = np.zeros(problem.n_variables) if hasattr(problem, "n_variables") else None
    names = getattr(problem, "constraint_names", None)
    clock = {"t": time.perf_counter()}

    def callback(st):
        now = time.perf_counter()
        dt, clock["t"] = now - clock["t"], now
        ev = st.evaluation
        k = int(np.argmin(ev.g)) if ev.g.size else 0
        res = al.kkt_residual(ev, st, problem.lower, problem.upper)
        row = dict(iteration=st.iteration, objective=ev.f, merit=ev.merit,
                   worst_constraint=float(ev.g[k]) if ev.g.size else math.inf,
                   worst_name=names[k] if names else str(k), kkt=res["kkt"], mu=st.mu,
                   step=st.last_step, evaluations=st.evaluations, time_s=dt)
        row.update(ev.info)
        history.append(row)
        save_checkpoint(folder, st, case_hash_hex=case_hash_hex, key=key, history=history)
        stream.write(f"[it {st.iteration}/{settings.max_iter}] objective {ev.f:.6f}  worst "
                     f"{row['worst_constraint']:+.3e} ({row['worst_name']})  kkt "
                     f"{res['kkt']:.2e}  mu {st.mu:g}  {dt:.1f} s/it  [{st.status}]\n")
        stream.flush()

    start = getattr(problem, "z0", z0)
    state = al.run(problem, start, problem.lower, problem.upper, settings, state=state,
                   callback=callback, should_stop=should_stop)
    return state, history


# ---- the command -----------------------------------------------------------------------------

def _portable_sections(case) -> dict:
    """The case's sections except [propeller] and [optimize], with every relative path that
    names an existing file made absolute (so the written case reads from anywhere)."""
    def fix(v):
        if isinstance(v, dict):
            return {k: fix(w) for k, w in v.items()}
        if isinstance(v, list):
            return [fix(w) for w in v]
        if isinstance(v, str) and v and case.resolve(v).is_file():
            return str(case.resolve(v).resolve())
        return v
    return {k: fix(v) for k, v in case.data.items() if k not in ("propeller", "optimize")}


def _toml_inline(v) -> str:
    from diffprop.io.propeller_writer import _toml_key, _toml_value

    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_inline(w)}" for k, w in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_inline(w) for w in v) + "]"
    return _toml_value(v)


def sections_toml(data: dict) -> str:
    """TOML of ``{section: {key: value | {sub: ...}}}``; arrays of tables inline (the
    propeller writer's ``toml_text`` has no arrays of tables)."""
    from diffprop.io.propeller_writer import _toml_key

    lines: list[str] = []

    def table(name, body):
        scalars = {k: v for k, v in body.items() if not isinstance(v, dict)}
        subs = {k: v for k, v in body.items() if isinstance(v, dict)}
        if scalars or not subs:
            lines.extend(["", f"[{name}]"])
            lines.extend(f"{_toml_key(k)} = {_toml_inline(v)}" for k, v in scalars.items())
        for k, v in subs.items():
            table(f"{name}.{_toml_key(k)}", v)

    for name, body in data.items():
        table(_toml_key(name), body)
    return "\n".join(lines) + "\n"


def write_design_case(propeller, path, case, comment: str | None = None) -> Path:
    """The design as a case: ``[propeller]`` + its 41-radius table (``write_case``), then the
    case's other sections with absolute file paths (:func:`_portable_sections`)."""
    from diffprop.io.output import atomic_write_text
    from diffprop.io.propeller_writer import write_case

    path = write_case(resampled_propeller(propeller), path, comment=comment)
    return atomic_write_text(path, path.read_text() + sections_toml(_portable_sections(case)))


def resampled_propeller(prop, n: int = WRITTEN_RADII):
    """The propeller with its table evaluated at ``n`` equally spaced radii over the table's
    span (the same interpolation rules as every solve). Re-reading it re-interpolates the
    samples: open-water eta moves by ~2e-4 on a 6 x 6 mesh (tests/test_optimize.py); keeping
    the original stations in the set or tabulating the hub gap made it worse (4-5e-4)."""
    import jax.numpy as jnp

    from diffprop._pytree import replace
    from diffprop.geometry.radial import has_zero_tip_chord, interpolate_table

    r = np.asarray(prop.table.r_R, float)
    rq = jnp.linspace(r[0], r[-1], n)
    tab = interpolate_table(prop.table, rq, hub_radius_ratio=prop.hub_radius_ratio,
                            zero_tip_chord=has_zero_tip_chord(prop.table))
    return replace(prop, table=tab)


def _final_rows(problem, x, water, settings, options):
    """Concrete powering rows (eta_O, eta_B, PD, thrust identity) of design x per condition."""
    import jax.numpy as jnp

    from diffprop.bem import openwater as ow
    from diffprop.design.parameterisation import to_propeller
    from diffprop.powering.table import RowInputs, solve_row

    prop = to_propeller(problem.space, jnp.asarray(x))
    model = ow.prepare(prop, options)
    rows = {}
    for c in problem.conditions:
        pc_cond = c.case_condition
        inp = RowInputs(condition=c.name, speed_m_s=c.speed_m_s, resistance_N=c.resistance_N,
                        source=pc_cond.resistance_source, thrust_deduction=c.thrust_deduction,
                        wake_fraction=c.wake_fraction, eta_M=c.eta_M, wake=pc_cond.wake,
                        cavitation=c.cavitation)
        rows[c.name] = solve_row(model, inp, water, settings=settings)
    return rows


def _row_dict(row) -> dict:
    p = row.point
    return dict(eta_O=p.eta_O, eta_B=p.eta_B, eta_R=p.eta_R, eta_D=p.eta_D,
                PD_kW=p.delivered_power_W * 1e-3, rpm=60.0 * p.shaft_speed_rps,
                KT=p.thrust_coefficient, KQ=p.torque_coefficient, J=p.advance_ratio,
                J_T=p.thrust_identity_advance_ratio, margin_sigma_plus_cp=row.margin,
                converged=bool(row.converged))


def run(args) -> int:
    import jax.numpy as jnp

    from diffprop.design.optimize import DesignProblem, build_conditions, design_space_for
    from diffprop.design.parameterisation import to_propeller, variable_labels
    from diffprop.io.behind_case import load_powering_case
    from diffprop.io.mesh_case import mesh_label
    from diffprop.io.openwater_case import load_openwater_case
    from diffprop.io.optimize_case import load_optimize_settings
    from diffprop.io.output import atomic_write_text, prepare_output_dir, write_csv
    from diffprop.powering.table import powering_settings, water_conditions

    pc = load_powering_case(args.case)
    opt = load_optimize_settings(pc.case, [c.name for c in pc.conditions])
    if args.max_iter is not None and args.max_iter < 1:
        raise DiffpropError(f"--max-iter {args.max_iter} (allowed: >= 1)")
    options = mesh_options_from_args(pc.case, args)
    label = mesh_label(options)
    chash = case_hash(pc.case, label)
    if args.resume is not None:
        out_arg = args.out or args.resume
        out = prepare_output_dir(out_arg, COMMAND, (), force=True)
    else:
        out = prepare_output_dir(args.out, COMMAND, FILES, force=args.force)
    owc = load_openwater_case(pc.case)
    wp = pc.hull_case.water
    water = water_conditions(float(wp.density_kg_m3), float(wp.kinematic_viscosity_m2_s),
                             owc.conditions.friction_line)
    settings = powering_settings(owc.settings)
    prop0 = pc.propeller
    space = design_space_for(prop0, opt)
    print(f"{pc.case.name}: {prop0.name}, Z = {prop0.blades}, D = {float(prop0.diameter_m):g} "
          f"m; mesh {label}; {space.size} variables ({', '.join(opt.families)}, "
          f"{opt.control_points} control points each); weights "
          + ", ".join(f"{k} {v:g}" for k, v in opt.weights.items()) + f"; margin {opt.margin:g}")
    t0 = time.perf_counter()

    def say(text):
        sys.stderr.write(f"[setup] {text} ({time.perf_counter() - t0:.0f} s)\n")
        sys.stderr.flush()

    conds = build_conditions(space, pc, opt, options, water, settings, progress=say)
    problem = DesignProblem(space, conds, opt, options, float(wp.density_kg_m3),
                            float(wp.vapour_pressure_Pa))
    problem.z0 = np.zeros(space.size)
    al_settings = opt.al_settings(args.max_iter)
    say("baseline details")
    before = problem.details(np.zeros(space.size))
    bad = [k for k, v in before["constraints"].items() if not v["satisfied"]]
    if bad:
        print("the start violates: " + ", ".join(
            f"{k} ({before['constraints'][k]['margin']:+.3g})" for k in bad))
    setup_s = time.perf_counter() - t0
    with StopFlag() as flag:
        t1 = time.perf_counter()
        state, history = drive(problem, al_settings, out, case_hash_hex=chash, seed=opt.seed,
                               resume=args.resume, should_stop=flag)
        loop_s = time.perf_counter() - t1
    x = problem.x_of(state.z)
    after = problem.details(x)
    say("concrete powering rows of the start and the result")
    rows_before = {c.name: c.baseline_row for c in conds}
    rows_after = _final_rows(problem, x, water, settings, options)
    from diffprop.design import optimize_al as al
    res = al.kkt_residual(state.evaluation, state, problem.lower, problem.upper)
    prop = to_propeller(space, jnp.asarray(x))
    result = dict(
        case=pc.case.name, mesh=label, converged=state.status == "converged",
        status=state.status, iterations=state.iteration, evaluations=state.evaluations,
        objective=after["objective"], objective_start=before["objective"],
        kkt=res, penalty_mu=state.mu,
        multipliers=dict(zip(problem.constraint_names, map(float, state.lam), strict=True)),
        conditions={c.name: dict(model_after=after["conditions"][c.name],
                                 model_before=before["conditions"][c.name],
                                 powering_before=_row_dict(rows_before[c.name]),
                                 powering_after=_row_dict(rows_after[c.name]))
                    for c in conds},
        constraints=after["constraints"], constraints_start=before["constraints"],
        expanded_area_ratio=after["expanded_area_ratio"],
        expanded_area_ratio_start=before["expanded_area_ratio"],
        root_angular_extent_rad=after["root_angular_extent_rad"],
        root_allowed_rad=after["root_allowed_rad"],
        allowable_stress_MPa=opt.allowable_stress_MPa, safety_factor=opt.safety_factor,
        design_vector=[dict(family=f, r_R=r, value=float(v))
                       for (f, r), v in zip(variable_labels(space), x, strict=True)],
        timing=dict(setup_s=setup_s, loop_s=loop_s,
                    per_iteration_s=[h["time_s"] for h in history]),
        full_check="not run: the all-blade / image analysis is not wired in (see docs)")
    atomic_write_text(out / "result.json", json.dumps(result, indent=1))
    cols = HISTORY_COLUMNS + sorted({k for h in history for k in h} - set(HISTORY_COLUMNS))
    write_csv(out / "history.csv", cols,
              ([_cell(h.get(k, "")) for k in cols] for h in history))
    write_design_case(prop, out / "optimized.toml", pc.case,
                      comment=f"diffprop optimize --case {pc.case.name}: {state.status} after "
                              f"{state.iteration} iterations, objective "
                              f"{after['objective']:.6f}")
    from diffprop.plots.optimize import plot_distributions, plot_history
    plot_distributions(prop0, prop, out / "distributions.png",
                       title=f"{pc.case.name}: {prop0.name} and the optimised blade")
    plot_history(history, out / "history.png", title=f"{pc.case.name}: optimisation history")
    print(format_summary(result))
    print(f"wrote {out / 'result.json'}, history.csv, optimized.toml (+ .csv), "
          "distributions.png, history.png")
    return 0


def _cell(v):
    if isinstance(v, float):
        return format(v, ".10g")
    return v


def format_summary(result: dict) -> str:
    lines = [f"status {result['status']} after {result['iterations']} iterations "
             f"({result['evaluations']} evaluations); objective {result['objective_start']:.6f}"
             f" -> {result['objective']:.6f}"]
    head = (f"{'condition':<11}{'':>7}{'eta_O':>8}{'eta_B':>8}{'PD_kW':>9}{'rpm':>8}{'KT':>8}"
            f"{'10KQ':>8}{'cav':>9}")
    lines.append(head)
    for name, c in result["conditions"].items():
        for tag, p, m in (("before", c["powering_before"], c["model_before"]),
                          ("after", c["powering_after"], c["model_after"])):
            lines.append(f"{name:<11}{tag:>7}{p['eta_O']:>8.4f}{p['eta_B']:>8.4f}"
                         f"{p['PD_kW']:>9.3f}{p['rpm']:>8.2f}{p['KT']:>8.4f}"
                         f"{10 * p['KQ']:>8.4f}{m['cavitation_margin_min']:>9.3f}")
    worst = sorted(result["constraints"].items(), key=lambda kv: kv[1]["margin"])[:4]
    lines.append("tightest constraints: " + ", ".join(f"{k} {v['margin']:+.3g}"
                                                     for k, v in worst))
    return "\n".join(lines)
