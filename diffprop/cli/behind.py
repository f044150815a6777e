"""``diffprop behind``: one operating point behind the hull, every blade over a revolution.

    diffprop behind --case uv120 --condition surface [--out DIR]
                    [--mesh design|verify|NC,MC] [--angles N] [--force]

Steps (issue 28 items 3-6), each with a status line:

1. the operating point: the condition's powering row at its ``speed_kn``
   (``diffprop.powering.table.solve_row``, as ``diffprop power``): R_T, T = R_T / (1 - t), the
   shaft speed n with T_behind(n) = T from the key-blade solve in the circumferential-mean
   effective wake (``diffprop.bem.behind.solve_in_wake``; its aligned wake sheet is the frozen
   sheet of every blade below);
2. the all-blade quasi-steady revolution at N blade angles without the image
   (``diffprop.bem.all_blades.quasi_steady_revolution``, the case's ``[bem] kutta``): KT, KQ
   per blade and of the propeller, -Cp_min per section on each section's local dynamic
   pressure q_l = rho/2 (V_x^2 + V_T^2), and, from the same solution, the pressure on every
   panel of the key blade (:func:`key_blade_pressure`);
3. the local cavitation number of every section of the key blade at every angle,
   sigma_l = (p_atm + rho g (h - r cos theta) - p_v) / q_l (``bem.cavitation.sigma_local``,
   theta the wake angle of the section's mid-chord point), and the margin
   m = sigma_l + Cp_min (``bem.cavitation.cavitation_margin``; m <= 0: inception);
4. where the condition's ``image`` is "negative" or "rigid": the same revolution with the
   free-surface image at ``shaft_depth_m`` (``diffprop.bem.image.image_revolution``, the
   image turning with the blade angle; linear (Morino) Kutta condition, the only form it
   has), and the key blade's pressures of the same per-angle solves
   (:func:`image_key_blade_pressure`), hence -Cp_min and margins with the image; beside them
   the image-free revolution with the linear Kutta condition, so that the image's effect is
   read at equal Kutta. The ``_image`` columns are these; the others are image-free with the
   case's Kutta condition.

Everything per angle is **quasi-steady** (each blade angle solved as a steady flow in the inflow
the blades see there; no shed vorticity): it overestimates fluctuations (at 0.7 R the reduced
frequency is about 0.7 at 1P and 2.6 at 4P). Blade angle: theta_0 of the key blade (blade 0),
the wake-table angle: 0 at 12 o'clock (toward the free surface), positive clockwise seen from
aft.

Writes into DIR (names :data:`FILES`; columns :data:`ANGLE_COLUMNS`, :data:`SECTION_COLUMNS`):
``behind_angles.csv``, ``behind_sections.csv``, ``behind_summary.json``, ``behind_forces.png``
(KT, KQ vs blade angle per blade and total), ``behind_cavitation.png`` (-Cp_min against
sigma_l at the worst radius over the revolution, and the Cp history at a face and a back point
there; paper Fig. 10 counterpart), ``behind_cp_map.png`` (Cp on the key blade's face and back
at the worst angle) and the wake figures of :mod:`diffprop.plots.wake` (Fig. 7 counterpart).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from diffprop.bem import all_blades as ab
from diffprop.bem import openwater as ow
from diffprop.bem import solver
from diffprop.bem.cavitation import cavitation_margin, sigma_local
from diffprop.cli import add_common_arguments, add_mesh_argument, mesh_options_from_args
from diffprop.cli.power import Progress, build_inputs
from diffprop.errors import DiffpropError
from diffprop.hull import wake_field
from diffprop.io.behind_case import load_powering_case
from diffprop.io.mesh_case import mesh_label
from diffprop.io.output import atomic_write_text, prepare_output_dir, write_csv
from diffprop.plots import wake as wake_plots

COMMAND = "behind"
HELP = ("one operating point behind the hull: every blade over a revolution (quasi-steady), "
        "per-angle forces, Cp and cavitation margins")
ORDER = 65
DEFAULT_ANGLES = 72
#: ``behind_angles.csv`` (public contract): per blade angle of the key blade
ANGLE_COLUMNS = ["angle_deg", "KT_key", "KQ_key", "KT_total", "KQ_total", "worst_r_R",
                 "minus_Cp_min", "sigma_local", "margin", "KT_key_image", "KQ_key_image",
                 "KT_total_image", "KQ_total_image", "worst_r_R_image", "minus_Cp_min_image",
                 "margin_image"]
#: ``behind_sections.csv`` (public contract): per blade angle and strip of the key blade
SECTION_COLUMNS = ["angle_deg", "r_R", "minus_Cp_min", "sigma_local", "margin",
                   "minus_Cp_min_image", "margin_image"]
FILES = ("behind_angles.csv", "behind_sections.csv", "behind_summary.json",
         "behind_forces.png", "behind_cavitation.png", "behind_cp_map.png") + wake_plots.FILES


def add_arguments(parser) -> None:
    add_common_arguments(parser)
    parser.add_argument("--condition", required=True, metavar="NAME",
                        help="the powering condition ([conditions.NAME] with speed_kn), "
                             "solved at its speed_kn")
    add_mesh_argument(parser)
    parser.add_argument("--angles", type=int, default=DEFAULT_ANGLES, metavar="N",
                        help=f"blade angles per revolution, equal steps (default "
                             f"{DEFAULT_ANGLES}; at least 2)")


# ----------------------------------------------------------------------------------------
# The key blade's panel pressures of a revolution
# ----------------------------------------------------------------------------------------
def _panel_samples(abm: ab.AllBladeModel, wake_sampler, blade_angle):
    """(vx, vt, vr) / V_S (3, A, Z, N) at every panel of every blade and angle, sampled as
    ``all_blades.quasi_steady_revolution`` does (r/R clipped to hub..tip)."""
    model = abm.model
    prop = model.propeller
    cen = model.panels.centroids
    r_panel = jnp.clip(jnp.sqrt(cen[:, 1] ** 2 + cen[:, 2] ** 2) / prop.radius_m,
                       prop.hub_radius_ratio, 1.0)
    th = ab.wake_angles(jnp.arctan2(cen[:, 2], cen[:, 1]), blade_angle, prop.blades)
    return jnp.stack(wake_sampler(jnp.broadcast_to(r_panel, th.shape), th))


@jax.jit
def _key_blade_pressure(abm: ab.AllBladeModel, v_panels, jump, ship_speed_m_s,
                        shaft_speed_rps, density):
    model, system = abm.model, abm.system
    panels = model.panels
    inflow = ab.frame_inflow(panels.centroids, *v_panels, ship_speed_m_s, shaft_speed_rps,
                             model.mesh.rotation)                          # (A, Z, N, 3)
    sigma = -jnp.sum(inflow * panels.normals, axis=-1)
    rhs = -ab.circulant_apply(system.blocks.source, jnp.moveaxis(sigma, 0, -1))  # (Z, N, A)
    phi = ab.solve_body(system, rhs) + ab.circulant_apply(
        ab.wake_influence_blocks(system), jnp.moveaxis(jump, 0, -1))
    phi_key = jnp.moveaxis(phi, -1, 0)[:, 0]                               # (A, N)
    _, p = jax.vmap(lambda f, v: solver._surface_flow(abm.body, panels, f, v, density))(
        phi_key, inflow[:, 0])
    return p


def key_blade_pressure(abm: ab.AllBladeModel, wake_sampler, shaft_speed_rps: float,
                       ship_speed_m_s: float, blade_angle, jump, density: float):
    """p - p_0 (Pa) on every panel of the key blade (blade 0) and its hub sector at each blade
    angle of a quasi-steady revolution, (A, N), from the revolution's trailing-edge jumps
    ``jump`` (A, Z, MC) (``QuasiSteadyRevolution.wake_jump``).

    The all-blade potential is affine in the jumps (``all_blades`` eq. 1):
    phi = A^-1 r + (A^-1 W) Delta phi with r = -S sigma, sigma = -V_in . n, for the Morino and
    the pressure Kutta condition alike, so it is rebuilt exactly from the jumps with the
    factorised modes (``all_blades.solve_body``, ``wake_influence_blocks``); the pressure is
    the revolution's, Bernoulli's with each panel's local inflow,
    p - p_0 = rho/2 (|V_in|^2 - |V|^2) (``solver._surface_flow``). The blade rows come first
    (flat (i, j) over (2 NC, MC), ``docs/architecture.md``); -min_i p / q_l per strip is the
    revolution's ``cp_min`` (checked in tests/test_cli_behind.py)."""
    v_panels = _panel_samples(abm, wake_sampler, jnp.asarray(blade_angle))
    return _key_blade_pressure(abm, v_panels, jnp.asarray(jump), jnp.asarray(ship_speed_m_s,
                               float), jnp.asarray(shaft_speed_rps, float),
                               jnp.asarray(density, float))


def _image_key_blade_pressure(abm, geom, pairs, v_panels, blade_angle, ship_speed_m_s,
                              shaft_speed_rps, depth_m, density, *, sign, tolerance,
                              max_iterations):
    from diffprop.bem import image as image_mod

    model, body, system = abm.model, abm.body, abm.system
    panels = model.panels
    inflow = ab.frame_inflow(panels.centroids, *v_panels, ship_speed_m_s, shaft_speed_rps,
                             model.mesh.rotation)                          # (A, Z, N, 3)
    sigma = -jnp.sum(inflow * panels.normals, axis=-1)
    rhs0 = jnp.moveaxis(-ab.circulant_apply(system.blocks.source, jnp.moveaxis(sigma, 0, -1)),
                        -1, 0)                                             # (A, Z, N)

    def one_angle(args):
        theta, rhs_a, sigma_a, pairs_a, inflow_a = args
        img = image_mod.image_blocks(geom, theta, depth_m, sign, pairs_a)
        rhs_a = rhs_a - (img.source @ sigma_a.reshape(-1)).reshape(rhs_a.shape)
        phi, _, rel = image_mod.solve_with_image(system, img, rhs_a, tolerance=tolerance,
                                                 max_iterations=max_iterations)
        _, p = solver._surface_flow(body, panels, phi[0], inflow_a[0], density)
        return p, rel

    return jax.lax.map(one_angle, (blade_angle, rhs0, sigma, pairs, inflow))


_image_key_blade_pressure_jit = jax.jit(_image_key_blade_pressure,
                                        static_argnames=("sign", "tolerance", "max_iterations"))


def image_key_blade_pressure(abm: ab.AllBladeModel, wake_sampler, shaft_speed_rps: float,
                             ship_speed_m_s: float, blade_angle, depth_m: float, image: str,
                             density: float, *, geometry=None, pairs=None,
                             tolerance: float = 1e-11, max_iterations: int = 5):
    """(p - p_0 (A, N) on the key blade, relative residual (A,)) of the quasi-steady
    revolution with the free-surface image: the same per-angle system as
    ``diffprop.bem.image.image_revolution`` (its eq. 2, linear Kutta: ``image_blocks`` and
    ``solve_with_image``, GMRES preconditioned by the circulant solve, the same tolerance),
    whose potential is kept here for the key blade's pressures, Bernoulli's with each panel's
    local inflow (``solver._surface_flow``). ``geometry``, ``pairs``: ``image.image_geometry``
    and ``image.image_near_pairs`` if already built (pass the same to ``image_revolution``)."""
    from diffprop.bem import image as image_mod

    geom = image_mod.image_geometry(abm) if geometry is None else geometry
    theta = jnp.asarray(blade_angle)
    if pairs is None:
        pairs = image_mod.image_near_pairs(geom, float(depth_m), np.asarray(theta))
    v_panels = _panel_samples(abm, wake_sampler, theta)
    return _image_key_blade_pressure_jit(
        abm, geom, pairs, v_panels, theta, jnp.asarray(ship_speed_m_s, float),
        jnp.asarray(shaft_speed_rps, float), jnp.asarray(depth_m, float),
        jnp.asarray(density, float), sign=image_mod.image_sign(image),
        tolerance=float(tolerance), max_iterations=int(max_iterations))


# ----------------------------------------------------------------------------------------
# The command
# ----------------------------------------------------------------------------------------
def _angle_deg(theta_rad) -> np.ndarray:
    """Wake-table blade angle in [0, 360) deg."""
    return np.mod(np.degrees(np.asarray(theta_rad, float)), 360.0)


def _rounded(x, digits: int = 10):
    if x is None:
        return None
    x = float(x)
    return float(f"{x:.{digits}g}") if math.isfinite(x) else None


def _harmonic_table(amplitudes, orders) -> dict:
    a = np.asarray(amplitudes, float)
    return {f"{q}P": _rounded(a[q]) for q in orders if q < a.size}


def run(args) -> int:
    t_start = time.perf_counter()
    pc = load_powering_case(args.case)
    cond = pc.condition(args.condition)          # one-line CaseError listing the conditions
    angles = int(args.angles)
    if angles < 2:
        raise DiffpropError(f"--angles {angles}: blade angles per revolution; allowed: >= 2")
    options = mesh_options_from_args(pc.case, args)
    inputs, water, settings = build_inputs(pc, [cond.speed_kn])
    inp = next(i for i in inputs if i.condition == cond.name)
    out = prepare_output_dir(args.out, COMMAND, FILES, force=args.force)

    from diffprop.powering.table import solve_row

    prop = pc.propeller
    z = int(prop.blades)
    radius = float(prop.radius_m)
    rho = float(water.density_kg_m3)
    with_image = cond.image != "none"
    steps = 5 + int(with_image)
    progress = Progress(steps)
    print(f"{pc.case.name}: {prop.name}, Z = {z}, D = {float(prop.diameter_m):g} m; mesh "
          f"{mesh_label(options)}; condition {cond.name}: {cond.speed_kn:g} kn, shaft depth "
          f"{cond.shaft_depth_m:g} m, image {cond.image}; wake: {cond.wake.source}, "
          f"w = {cond.wake_fraction:g}; {angles} blade angles, quasi-steady")

    # 1. the operating point
    progress.row("panel model")
    model = ow.prepare(prop, options)
    progress.finish_row(f"{int(model.panels.areas.shape[0])} panels")
    progress.row(f"operating point at {cond.speed_kn:g} kn")
    row = solve_row(model, inp, water, settings=settings, stage=progress.stage)
    n = float(row.point.shaft_speed_rps)
    progress.finish_row(f"{60.0 * n:.2f} rpm, |T/T_req - 1| = {abs(row.shaft.residual):.1e}"
                        + ("" if row.converged else ", NOT CONVERGED"))
    behind_pt = row.behind
    va_mean = float(behind_pt.mean_axial_speed_m_s)
    ship_speed = float(inp.speed_m_s)
    sampler = partial(wake_field.sample, cond.wake)
    conditions = dataclasses.replace(water, shaft_speed_rps=n)

    # 2. all blades, quasi-steady, no image
    progress.row("all-blade influence blocks and Fourier modes")
    abm = jax.block_until_ready(ab.prepare_all_blades(model, behind_pt.wake_nodes))
    progress.finish_row("factorised")
    kutta = settings.kutta
    progress.row(f"quasi-steady revolution, {angles} angles, {kutta} Kutta, no image")
    rev = jax.block_until_ready(ab.quasi_steady_revolution(
        abm, sampler, n, ship_speed, angles, conditions=conditions,
        mean_axial_speed_m_s=va_mean, kutta=kutta, kutta_tolerance=settings.kutta_tolerance,
        kutta_max_iterations=settings.kutta_max_iterations))
    pressure = np.asarray(key_blade_pressure(abm, sampler, n, ship_speed, rev.blade_angle_rad,
                                             rev.wake_jump, rho))
    rev_ok = bool(np.all(np.asarray(rev.kutta_converged)))
    nc, mc = model.mesh.chordwise_panels, model.mesh.radial_panels
    p_blade = pressure[:, : 2 * nc * mc].reshape(angles, 2 * nc, mc)
    q_key = np.asarray(rev.dynamic_pressure_Pa)[:, 0]                     # (A, MC)
    cp_blade = p_blade / q_key[:, None, :]                                # on the local q_l
    # the rebuilt pressures against the revolution's own -Cp_min (a consistency check)
    cp_rev = np.asarray(rev.key_blade_cp_min)
    rebuild_error = float(np.max(np.abs(-cp_blade.min(axis=1) - cp_rev))
                          / max(1.0, float(np.max(np.abs(cp_rev)))))
    progress.finish_row(f"mean KT {float(rev.mean_thrust_coefficient):.4f}"
                        + ("" if rev_ok else ", Kutta NOT CONVERGED at some angles"))

    # 3. the key blade's cavitation margins
    r_s = np.asarray(rev.strip_radius_m)                                  # (MC,)
    omega = 2.0 * np.pi * n
    vx_key = np.asarray(rev.section_axial_m_s)[:, 0]                      # (A, MC)
    vT_key = np.asarray(rev.section_tangential_m_s)[:, 0]
    vt_wake = model.mesh.rotation * (omega * r_s[None] - vT_key)          # wake-table v_t
    theta_key = np.asarray(rev.strip_wake_theta_rad)[:, 0]
    sigma = np.asarray(sigma_local(r_s[None], theta_key, vx_key, vt_wake, n,
                                   model.mesh.rotation, inp.cavitation, rho))   # (A, MC)
    minus_cp = np.asarray(rev.key_blade_cp_min)                           # (A, MC)
    margin = np.asarray(cavitation_margin(-minus_cp, sigma))
    worst_j = np.argmin(margin, axis=1)                                   # per angle
    a_worst, j_worst = np.unravel_index(int(np.argmin(margin)), margin.shape)
    angle_deg = _angle_deg(rev.blade_angle_rad)

    # 4. the image
    img = lin = None
    if with_image:
        from diffprop.bem import image as image_mod

        progress.row(f"quasi-steady revolution with the {cond.image} image, linear Kutta")
        depth = float(cond.shaft_depth_m)
        geom = image_mod.image_geometry(abm)
        pairs = image_mod.image_near_pairs(geom, depth, np.asarray(rev.blade_angle_rad))
        img = jax.block_until_ready(image_mod.image_revolution(
            abm, sampler, n, ship_speed, angles, depth_m=depth, image=cond.image,
            conditions=conditions, mean_axial_speed_m_s=va_mean, geometry=geom, pairs=pairs))
        progress.stage("the key blade's pressures with the image")
        p_img, rel_img = image_key_blade_pressure(abm, sampler, n, ship_speed,
                                                  rev.blade_angle_rad, depth, cond.image, rho,
                                                  geometry=geom, pairs=pairs)
        lin = jax.block_until_ready(ab.quasi_steady_revolution(
            abm, sampler, n, ship_speed, angles, conditions=conditions,
            mean_axial_speed_m_s=va_mean, kutta="linear"))
        p_img = np.asarray(p_img)[:, : 2 * nc * mc].reshape(angles, 2 * nc, mc)
        minus_cp_img = -p_img.min(axis=1) / q_key                          # (A, MC)
        margin_img = np.asarray(cavitation_margin(-minus_cp_img, sigma))
        margin_lin = np.asarray(cavitation_margin(-np.asarray(lin.key_blade_cp_min), sigma))
        img_ok = bool(np.all(np.asarray(img.converged))) and bool(
            np.all(np.asarray(rel_img) <= 1e-10))
        progress.finish_row(f"mean KT {float(img.mean_thrust_coefficient):.4f} (image-free "
                            f"linear {float(lin.mean_thrust_coefficient):.4f})"
                            + ("" if img_ok else ", GMRES NOT CONVERGED at some angles"))

    # 5. files
    progress.row("writing tables and figures")
    kt, kq = np.asarray(rev.thrust_coefficient), np.asarray(rev.torque_coefficient)
    kt_tot, kq_tot = np.asarray(rev.total_thrust_coefficient), np.asarray(
        rev.total_torque_coefficient)
    ar = np.arange(angles)
    angle_rows = []
    for a in range(angles):
        j = worst_j[a]
        row_a = [float(angle_deg[a]), float(kt[a, 0]), float(kq[a, 0]), float(kt_tot[a]),
                 float(kq_tot[a]), float(r_s[j] / radius), float(minus_cp[a, j]),
                 float(sigma[a, j]), float(margin[a, j])]
        if img is not None:
            ji = int(np.argmin(margin_img[a]))
            row_a += [float(img.thrust_coefficient[a, 0]), float(img.torque_coefficient[a, 0]),
                      float(img.total_thrust_coefficient[a]),
                      float(img.total_torque_coefficient[a]), float(r_s[ji] / radius),
                      float(minus_cp_img[a, ji]), float(margin_img[a, ji])]
        else:
            row_a += [None] * 7
        angle_rows.append(row_a)
    write_csv(out / "behind_angles.csv", ANGLE_COLUMNS, angle_rows)
    write_csv(out / "behind_sections.csv", SECTION_COLUMNS,
              ([float(angle_deg[a]), float(r_s[j] / radius), float(minus_cp[a, j]),
                float(sigma[a, j]), float(margin[a, j])]
               + ([None, None] if img is None else [float(minus_cp_img[a, j]),
                                                    float(margin_img[a, j])])
               for a in ar for j in range(r_s.size)))

    summary = _summary(pc, cond, options, row, rev, img, lin, angles, margin, minus_cp, sigma,
                       a_worst, j_worst, angle_deg, r_s / radius, kutta)
    summary["revolution"]["pressure_rebuild_error"] = _rounded(rebuild_error, 3)
    if img is not None:
        summary["worst_margin"]["image"] = (
            "not included here (case Kutta, no image); with the image: worst_margin_image")
        for key, grid, what in (
                ("worst_margin_image", margin_img,
                 f"{cond.image} image, linear Kutta (the image solve's)"),
                ("worst_margin_linear_no_image", margin_lin, "no image, linear Kutta")):
            a_i, j_i = np.unravel_index(int(np.argmin(grid)), grid.shape)
            mcp = minus_cp_img if grid is margin_img else np.asarray(lin.key_blade_cp_min)
            summary[key] = {"margin": _rounded(grid[a_i, j_i]), "r_R": _rounded(r_s[j_i] / radius),
                            "angle_deg": _rounded(angle_deg[a_i]),
                            "minus_Cp_min": _rounded(mcp[a_i, j_i]),
                            "sigma_local": _rounded(sigma[a_i, j_i]), "model": what}
        summary["image_revolution"]["pressure_solve_residual_max"] = _rounded(
            np.max(np.asarray(rel_img)), 3)
    atomic_write_text(out / "behind_summary.json", json.dumps(summary, indent=2) + "\n")

    from diffprop.plots import behind as behind_plots

    title = (f"{pc.case.name} {cond.name}, {cond.speed_kn:g} kn, {60 * n:.1f} rpm "
             f"(quasi-steady)")
    behind_plots.plot_forces(angle_deg, kt, kq, out / "behind_forces.png", title=title,
                             image=None if img is None else (
                                 np.asarray(img.total_thrust_coefficient),
                                 np.asarray(img.total_torque_coefficient), cond.image))
    behind_plots.plot_cavitation(angle_deg, r_s[j_worst] / radius, minus_cp[:, j_worst],
                                 sigma[:, j_worst], cp_blade[:, :, j_worst],
                                 out / "behind_cavitation.png", title=title,
                                 image=None if img is None else (
                                     minus_cp_img[:, j_worst], cond.image))
    behind_plots.plot_cp_map(model.mesh.blade_nodes, cp_blade[a_worst], float(radius),
                             out / "behind_cp_map.png",
                             title=f"{title}: key blade at {angle_deg[a_worst]:.1f} deg "
                                   f"(worst margin {margin[a_worst, j_worst]:.3f})")
    wake_plots.plot_wake(cond.wake, out, title=f"{pc.case.name} {cond.name}: effective wake "
                                                 f"({cond.wake.source})")
    progress.finish_row("done")

    print(format_summary(summary))
    if not (row.converged and rev_ok and (img is None or bool(np.all(np.asarray(
            img.converged))))):
        print("warning: some solve did not converge (see behind_summary.json 'converged')")
    print(f"wrote {', '.join(FILES[:3])} and the figures into {out} "
          f"({time.perf_counter() - t_start:.0f} s)")
    return 0


def _summary(pc, cond, options, row, rev, img, lin, angles, margin, minus_cp, sigma,
             a_worst, j_worst, angle_deg, r_R, kutta) -> dict:
    z = int(pc.propeller.blades)
    # 1P and every blade rate kZ up to the revolution's Nyquist order
    orders = sorted({1} | set(range(z, angles // 2 + 1, z)))
    b = row.behind
    kt_h, kq_h = np.asarray(rev.thrust_harmonics), np.asarray(rev.torque_harmonics)
    out = {
        "label": rev.label,
        "note": "every per-angle quantity is quasi-steady (steady flow at each blade angle, no "
                "shed vorticity): it overestimates fluctuations",
        "case": pc.case.name, "propeller": pc.propeller.name, "blades": z,
        "condition": cond.name, "speed_kn": cond.speed_kn, "shaft_depth_m": cond.shaft_depth_m,
        "image": cond.image, "wake": cond.wake.source, "wake_fraction": cond.wake_fraction,
        "mesh": mesh_label(options), "angles": angles, "kutta": kutta,
        "angle_convention": "blade angle of the key blade, 0 at 12 o'clock (toward the free "
                            "surface), positive clockwise seen from aft",
        "operating_point": {
            "shaft_speed_rps": _rounded(row.point.shaft_speed_rps),
            "rpm": _rounded(60.0 * row.point.shaft_speed_rps),
            "required_thrust_N": _rounded(row.point.thrust_N),
            "resistance_N": _rounded(row.point.resistance_N),
            "shaft_residual": _rounded(row.shaft.residual, 3),
            "J": _rounded(b.advance_ratio),
            "key_blade_mean_wake": {"KT": _rounded(b.forces.thrust_coefficient),
                                    "KQ": _rounded(b.forces.torque_coefficient),
                                    "eta_B": _rounded(b.forces.efficiency)},
            "eta_O": _rounded(row.point.eta_O), "eta_R": _rounded(row.point.eta_R),
        },
        "revolution": {
            "KT_mean": _rounded(rev.mean_thrust_coefficient),
            "KQ_mean": _rounded(rev.mean_torque_coefficient),
            "eta_B": _rounded(rev.efficiency),
            "KT_key_mean": _rounded(np.mean(np.asarray(rev.thrust_coefficient)[:, 0])),
            "KQ_key_mean": _rounded(np.mean(np.asarray(rev.torque_coefficient)[:, 0])),
            "KT_total_harmonics": _harmonic_table(kt_h, orders),
            "KQ_total_harmonics": _harmonic_table(kq_h, orders),
            "KT_key_harmonics": _harmonic_table(rev.blade_thrust_harmonics,
                                                sorted({1, 2, 4, z})),
            "harmonics_note": "amplitude a_q of x = x_0 + sum a_q cos(q psi - phase_q), q per "
                              "revolution; blade rates q = kZ up to N/2 (N angles); quasi-steady",
        },
        "worst_margin": {
            "margin": _rounded(margin[a_worst, j_worst]),
            "r_R": _rounded(r_R[j_worst]),
            "angle_deg": _rounded(angle_deg[a_worst]),
            "minus_Cp_min": _rounded(minus_cp[a_worst, j_worst]),
            "sigma_local": _rounded(sigma[a_worst, j_worst]),
            "inception_anywhere": bool(np.any(margin <= 0.0)),
            "image": "none in this condition",
        },
        "converged": {
            "operating_point": bool(row.converged),
            "revolution_kutta_all_angles": bool(np.all(np.asarray(rev.kutta_converged))),
        },
    }
    if img is not None:
        lin_kt, lin_kq = float(lin.mean_thrust_coefficient), float(lin.mean_torque_coefficient)
        img_kt_h = np.asarray(ab.harmonics(jnp.asarray(img.total_thrust_coefficient))[0])
        img_kq_h = np.asarray(ab.harmonics(jnp.asarray(img.total_torque_coefficient))[0])
        out["image_revolution"] = {
            "image": img.image, "kutta": "linear", "depth_m": _rounded(img.depth_m),
            "KT_mean": _rounded(img.mean_thrust_coefficient),
            "KQ_mean": _rounded(img.mean_torque_coefficient),
            "eta_B": _rounded(img.efficiency),
            "KT_total_harmonics": _harmonic_table(img_kt_h, orders),
            "KQ_total_harmonics": _harmonic_table(img_kq_h, orders),
            "image_free_linear_KT_mean": _rounded(lin_kt),
            "image_free_linear_KQ_mean": _rounded(lin_kq),
            "KT_change": _rounded(float(img.mean_thrust_coefficient) / lin_kt - 1.0, 6),
            "KQ_change": _rounded(float(img.mean_torque_coefficient) / lin_kq - 1.0, 6),
            "solve_residual_max": _rounded(np.max(np.asarray(img.solve_residual)), 3),
        }
        out["converged"]["image_all_angles"] = bool(np.all(np.asarray(img.converged)))
    return out


def format_summary(s: dict) -> str:
    op, rv, wm = s["operating_point"], s["revolution"], s["worst_margin"]
    z = s["blades"]
    kb = op["key_blade_mean_wake"]
    lines = [
        f"operating point: {op['rpm']:.2f} rpm, J = {op['J']:.4f}; key blade in the mean wake "
        f"KT {kb['KT']:.4f}, 10KQ {10 * kb['KQ']:.4f}",
        f"all blades ({s['label']}, {s['kutta']} Kutta, no image): KT {rv['KT_mean']:.4f}, "
        f"10KQ {10 * rv['KQ_mean']:.4f}, eta_B {rv['eta_B']:.4f}; {z}P thrust "
        f"{rv['KT_total_harmonics'].get(f'{z}P', float('nan')):.2e}",
        f"worst cavitation margin {wm['margin']:.4f} at r/R {wm['r_R']:.3f}, blade angle "
        f"{wm['angle_deg']:.1f} deg (-Cp_min {wm['minus_Cp_min']:.3f}, sigma_l "
        f"{wm['sigma_local']:.3f}); image: {wm['image']}",
    ]
    if "image_revolution" in s:
        ir = s["image_revolution"]
        lines.append(f"with the {ir['image']} image (linear Kutta): KT {ir['KT_mean']:.4f} "
                     f"({100 * ir['KT_change']:+.2f} % vs image-free linear), 10KQ "
                     f"{10 * ir['KQ_mean']:.4f} ({100 * ir['KQ_change']:+.2f} %)")
    return "\n".join(lines)
