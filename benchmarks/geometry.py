"""Geometry build time: table -> key blade, hub and wake grids -> key panels.

    python benchmarks/geometry.py [--case dtmb4119] [--repeat 5] [--json FILE]

For the default mesh (MeshOptions(): 20 x 24 blade panels, hub 10/12/8, wake 80) and a 4x finer one
(2x each way on the blade, the hub and the wake), times
* ``first``: first call of the jitted build returning the PropellerMesh, the key panels and the
  key wake panels (trace + XLA compile + run),
* ``jit``: median of ``--repeat`` later calls (compiled),
* ``grad first`` / ``grad jit``: the same for the gradient of the projected face area w.r.t.
  the whole blade table (reverse mode),
and prints a table; ``--json FILE`` writes the numbers.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import statistics
import time
import warnings

import jax
import jax.numpy as jnp

from diffprop.geometry import mesh as M
from diffprop.geometry import radial
from diffprop.io.case import load_case
from diffprop.io.propeller import load_propeller


def _time(fn, *args, repeat: int):
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    first = time.perf_counter() - t0
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        runs.append(time.perf_counter() - t0)
    return first, statistics.median(runs)


def bench(case: str, repeat: int) -> list[dict]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prop = load_propeller(load_case(case))
    zero_tip = radial.has_zero_tip_chord(prop.table)
    base = M.MeshOptions(zero_tip_chord=zero_tip)
    fine = base.replace(chordwise_panels=2 * base.chordwise_panels,
                        radial_panels=2 * base.radial_panels,
                        hub_upstream_panels=2 * base.hub_upstream_panels,
                        hub_downstream_panels=2 * base.hub_downstream_panels,
                        hub_circumferential_panels=2 * base.hub_circumferential_panels,
                        wake_panels=2 * base.wake_panels)
    rows = []
    for label, opts in (("default", base), ("4x finer", fine)):
        def full(p, opts=opts):
            mesh = M.build_mesh(p, opts)
            return mesh, M.key_panels(mesh), M.wake_panels(mesh)

        build = jax.jit(full)
        first, warm = _time(build, prop, repeat=repeat)

        def projected(table, opts=opts):
            mesh = M.build_mesh(dataclasses.replace(prop, table=table), opts)
            bp = M.blade_panels(mesh)
            n = bp.areas.shape[0] // 2
            return jnp.sum(bp.areas[:n] * bp.normals[:n, 0])

        grad = jax.jit(jax.grad(projected))
        g_first, g_warm = _time(grad, prop.table, repeat=repeat)
        mesh, key, wake = build(prop)
        rows.append({
            "case": case, "mesh": label,
            "panels_NC_MC": [opts.chordwise_panels, opts.radial_panels],
            "key_panels": int(key.count),
            "wake_panels_per_blade": int(wake.count),
            "first_s": first, "jit_s": warm, "grad_first_s": g_first, "grad_jit_s": g_warm,
        })
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="dtmb4119")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", default=None, metavar="FILE")
    args = ap.parse_args(argv)
    rows = bench(args.case, args.repeat)
    device = jax.devices()[0]
    head = (f"{'case':<10}{'mesh':<10}{'NC,MC':>8}{'key panels':>12}{'wake/blade':>12}"
            f"{'first [s]':>11}{'jit [ms]':>10}{'grad first [s]':>16}{'grad jit [ms]':>15}")
    print(f"device: {device.platform} ({device.device_kind}), {platform.processor() or ''}")
    print(head)
    print("-" * len(head))
    for r in rows:
        nc_mc = "{},{}".format(*r["panels_NC_MC"])
        print(f"{r['case']:<10}{r['mesh']:<10}{nc_mc:>8}"
              f"{r['key_panels']:>12}{r['wake_panels_per_blade']:>12}{r['first_s']:>11.2f}"
              f"{1e3 * r['jit_s']:>10.2f}{r['grad_first_s']:>16.2f}{1e3 * r['grad_jit_s']:>15.2f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"device": f"{device.platform} {device.device_kind}", "rows": rows}, fh,
                      indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
