"""Benchmark of the influence-coefficient assembly (diffprop.bem.influence).

    python benchmarks/influence.py [--quick] [--json FILE]

Geometry: a synthetic 3-bladed propeller at PROPAN's DTMB 4119 panel counts (per blade
40 chordwise per side x 40 radial = 3 200 panels, hub sector 16 x 72 = 1 152, wake
40 radial x 160 streamwise), so M = 4 352 collocation points, N = 3 x 4 352 = 13 056 body
panels and 19 200 wake panels; ``--quick`` halves every count (about 16x less work).
Reported: ns per panel pair = assembly wall time / (field points x panels), compile time
separately, the near-pair count and the time of the near (exact) part alone.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

import diffprop  # noqa: F401
from diffprop.bem import influence as inf
from diffprop.bem.kinematics import blade_rotations


def _grid_quads(nodes):
    """(I+1, J+1, 3) node grid -> (I*J, 4, 3) panels, corners (i,j),(i+1,j),(i+1,j+1),(i,j+1)."""
    c = np.stack([nodes[:-1, :-1], nodes[1:, :-1], nodes[1:, 1:], nodes[:-1, 1:]], axis=2)
    return c.reshape(-1, 4, 3)


def synthetic_propeller(nc=40, mc=40, nhx=16, nht=72, nw=160, blades=3):
    """Key blade + hub sector (K, 4, 3), all copies (Z, K, 4, 3), wake copies (Z, NW, MC, 4, 3)."""
    rh, pitch = 0.2, 1.0
    s = 0.5 * (1 - np.cos(np.linspace(0, np.pi, mc + 1)))
    r = rh + (0.995 - rh) * s
    phi = np.arctan(pitch / (2 * np.pi * r))
    chord = 0.5 * np.sqrt(np.clip(1.05 - r**2, 0.0, None)) + 0.05
    u = 0.5 * (1 - np.cos(np.linspace(0, np.pi, nc + 1)))  # 0 LE .. 1 TE
    xi_side = (u - 0.5)[::-1]  # face: TE -> LE
    xi = np.concatenate([xi_side, -xi_side[::-1][1:]])  # face TE->LE, back LE->TE
    side = np.concatenate([-np.ones(nc + 1), np.ones(nc)])
    xi_c = xi[:, None] * chord[None, :]
    t = 0.06 * chord[None, :] * (1 - (2 * xi[:, None]) ** 2)
    eta = side[:, None] * 0.5 * t
    x = xi_c * np.sin(phi) - eta * np.cos(phi)
    th = (xi_c * np.cos(phi) + eta * np.sin(phi)) / r
    blade = np.stack([x, r * np.cos(th), r * np.sin(th)], -1)
    xh = np.linspace(-0.6, 0.6, nhx + 1)
    th_h = np.linspace(-np.pi / blades, np.pi / blades, nht + 1)
    hub = np.stack(np.broadcast_arrays(xh[:, None], rh * np.cos(th_h)[None, :],
                                       rh * np.sin(th_h)[None, :]), -1)
    hub = hub[:, ::-1]  # outward normals
    key = np.concatenate([_grid_quads(blade), _grid_quads(hub)])
    te = blade[0]
    dx = np.linspace(0, 3.0, nw + 1)
    rr = r[None, :]
    th_w = np.arctan2(te[:, 2], te[:, 1])[None, :] + dx[:, None] * 2 * np.pi / pitch
    wake_nodes = np.stack(np.broadcast_arrays(te[None, :, 0] + dx[:, None],
                                              rr * np.cos(th_w), rr * np.sin(th_w)), -1)
    wake = _grid_quads(wake_nodes).reshape(nw, mc, 4, 3)
    rot = np.asarray(blade_rotations(blades))
    copies = np.einsum("kab,nib->knia", rot, key)
    wakes = np.einsum("kab,wmib->kwmia", rot, wake)
    return key, copies, wakes


ACCURACY_SHAPES = {
    "square": [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]],
    "sheared aspect 8": [[0, 0, 0], [1, 0, 0], [4, 0.3, 0], [3, 0.3, 0]],
    "trapezoid": [[0, 0, 0], [1, 0, 0], [0.7, 0.4, 0], [0.2, 0.4, 0]],
    "triangle (c2 = c3)": [[0, 0, 0], [1, 0, 0], [0.3, 1, 0], [0.3, 1, 0]],
    "twisted (non-planar)": [[0, 0, 0], [1, 0, 0.1], [1, 1, 0], [0, 1, 0.1]],
}


def accuracy_table(rhos=(1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 6.0), directions=200):
    """Max errors of the far form and of the blended assembly value against Gauss-Legendre
    quadrature (8x8 cells x 12^2 points) on spheres of radius rho diameters about the area
    centroid: S relative, D relative to A/R^2."""
    from diffprop.bem.influence_quadrature import quadrature_influence

    rng = np.random.default_rng(1)
    dirs = rng.normal(size=(directions, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    far = jax.jit(inf.far_influence)
    blended = jax.jit(inf.blended_influence)
    rows = []
    for name, c in ACCURACY_SHAPES.items():
        c = np.asarray(c, float)
        g = inf.panel_geometry(c)
        dm, area = float(g.diameter), float(g.area)
        for rho in rhos:
            pts = np.asarray(g.area_centroid) + dirs * rho * dm
            qs, qd = quadrature_influence(pts, c, subdivisions=8, order=12)
            scale_d = area / (rho * dm) ** 2
            fs, fd = far(pts, g)
            bs, bd = blended(pts, g)
            rows.append({"shape": name, "rho": rho,
                         "far_S": float(np.max(np.abs(fs - qs) / qs)),
                         "far_D": float(np.max(np.abs(fd - qd)) / scale_d),
                         "assembly_S": float(np.max(np.abs(bs - qs) / qs)),
                         "assembly_D": float(np.max(np.abs(bd - qd)) / scale_d)})
    print(f"{'shape':22s} {'rho':>4s} {'far S':>9s} {'far D':>9s} {'asm S':>9s} {'asm D':>9s}")
    for r in rows:
        print(f"{r['shape']:22s} {r['rho']:4.1f} {r['far_S']:9.1e} {r['far_D']:9.1e} "
              f"{r['assembly_S']:9.1e} {r['assembly_D']:9.1e}")
    return rows


def _time(fn, *args, repeat=3):
    """(compile seconds, best wall seconds, CPU seconds of that run, output)."""
    t0 = time.perf_counter()
    out = jax.block_until_ready(fn(*args))
    first = time.perf_counter() - t0
    best, cpu = np.inf, np.inf
    for _ in range(repeat):
        c0 = time.process_time()
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        wall = time.perf_counter() - t0
        if wall < best:
            best, cpu = wall, time.process_time() - c0
    return first - best, best, cpu, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="half the panel counts each way")
    ap.add_argument("--json", metavar="FILE", help="write the results as JSON")
    ap.add_argument("--batch-size", type=int, default=None, help="field points per chunk")
    ap.add_argument("--grad", action="store_true",
                    help="also time a reverse-mode gradient of the body matrices w.r.t. the "
                         "key-blade corners and report the peak resident memory")
    ap.add_argument("--accuracy", action="store_true",
                    help="only print the far-field / blended accuracy table vs quadrature")
    args = ap.parse_args(argv)
    if args.accuracy:
        rows = accuracy_table()
        if args.json:
            with open(args.json, "w") as fh:
                json.dump({"accuracy": rows}, fh, indent=2)
        return 0
    f = 2 if args.quick else 1
    key, copies, wakes = synthetic_propeller(40 // f, 40 // f, 16 // f, 72 // f, 160 // f)
    x = np.asarray(inf.panel_geometry(key).centre)
    m = len(x)
    rows = []
    t0 = time.perf_counter()
    near_body = inf.find_near_pairs(x, copies)
    near_wake = inf.find_near_pairs(x, wakes)
    t_pairs = time.perf_counter() - t0

    body = jax.jit(lambda p, c: inf.influence_matrices(p, c, near=near_body,
                                                        batch_size=args.batch_size))
    wake = jax.jit(lambda p, c: inf.doublet_matrix(p, c, near=near_wake,
                                                   batch_size=args.batch_size))
    compile_b, run_b, cpu_b, _ = _time(body, x, copies)
    n_body = copies.shape[0] * copies.shape[1]
    rows.append(("body S+D (grouped Z)", m, n_body, near_body.count, compile_b, run_b, cpu_b))
    compile_w, run_w, cpu_w, _ = _time(wake, x, wakes)
    n_wake = int(np.prod(wakes.shape[:3]))
    rows.append(("wake D (grouped strips)", m, n_wake, near_wake.count, compile_w, run_w,
                 cpu_w))

    print(f"jax {jax.__version__}, {os.cpu_count()} cpus, near-pair search {t_pairs:.2f} s")
    print(f"load average {os.getloadavg()[0]:.1f} (other processes share the 2 cores)")
    print(f"{'assembly':26s} {'M':>6s} {'N':>7s} {'near':>9s} {'compile s':>10s} "
          f"{'run s':>8s} {'cpu s':>7s} {'ns/pair':>8s}")
    result = {"quick": args.quick, "cpus": os.cpu_count(), "near_pair_search_seconds": t_pairs,
              "cases": []}
    for name, mm, nn, nearc, comp, run, cpu in rows:
        ns = run / (mm * nn) * 1e9
        print(f"{name:26s} {mm:6d} {nn:7d} {nearc:9d} {comp:10.2f} {run:8.3f} {cpu:7.3f} "
              f"{ns:8.2f}")
        result["cases"].append({"name": name, "field_points": mm, "panels": nn,
                                "near_pairs": nearc, "compile_seconds": comp,
                                "run_seconds": run, "cpu_seconds": cpu,
                                "ns_per_panel_pair": ns})
    result["load_average"] = os.getloadavg()[0]
    if args.grad:
        rng = np.random.default_rng(0)
        ws = jnp.asarray(rng.normal(size=(m, key.shape[0])))
        wd = jnp.asarray(rng.normal(size=(m, key.shape[0])))
        blades = copies.shape[0]
        rot = blade_rotations(blades)

        def objective(key_corners, ws, wd, near):
            cp = jnp.einsum("kab,nib->knia", rot, key_corners)
            pts = inf.panel_geometry(key_corners).centre
            s_mat, d_mat = inf.influence_matrices(pts, cp, near=near,
                                                  batch_size=args.batch_size)
            return jnp.sum(ws * s_mat) + jnp.sum(wd * d_mat)

        grad = jax.jit(jax.grad(objective))
        compile_g, run_g, cpu_g, g = _time(grad, jnp.asarray(key), ws, wd, near_body, repeat=1)


        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        finite = bool(np.all(np.isfinite(np.asarray(g))))
        print(f"reverse-mode gradient of the body matrices w.r.t. {key.shape[0]} key panels: "
              f"compile {compile_g:.1f} s, run {run_g:.2f} s (forward {run_b:.2f} s), "
              f"peak RSS of this process {peak:.0f} MB, finite {finite}")
        result.update({"grad_seconds": run_g, "grad_compile_seconds": compile_g,
                       "grad_over_forward": run_g / run_b, "peak_rss_mb": peak,
                       "grad_finite": finite})
    total_run = run_b + run_w
    total_pairs = m * (n_body + n_wake)
    result["ns_per_panel_pair"] = total_run / total_pairs * 1e9
    result["compile_seconds"] = compile_b + compile_w
    print(f"{'all (body + wake)':26s} {m:6d} {n_body + n_wake:7d} {'':9s} "
          f"{compile_b + compile_w:10.2f} {total_run:8.3f} {result['ns_per_panel_pair']:8.2f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
