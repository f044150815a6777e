"""How XLA:CPU spreads work over the cores: loop bodies against the top level (issue 5).

    python benchmarks/xla_threads.py [--json FILE]

XLA:CPU splits a loop fusion over the cores when it sits at the top level of a program, and
runs it on one thread inside a ``while`` loop (``lax.map``, ``lax.scan``); two independent
loops do not run concurrently. Every influence pass of the solver runs in such loops, for
memory (and, in reverse mode, for cache residency), which is why their reverse passes cannot
use a second core (docs/performance.md, "What we tried"). Measured here, best of REPEATS, with the
CPU seconds per wall second from ``getrusage`` (``*_cores``) in that call:

* ``synthetic``: six rounds of sin and sqrt on a 1024 x 4096 array, at the top level, under
  ``vmap`` over 8 chunks, as ``lax.map`` over 8 chunks, and as two ``lax.map`` over the halves;
* ``body_far_forward``: the body's far-form pass (default mesh, key-blade symmetry) as the
  solver runs it (``lax.map`` over 2^20-pair chunks) and as one block at the top level
  (summed over the blade copies too);
* ``body_far_vjp``: its hand-written VJP (random cotangents) as one block, and as
  ``lax.scan`` over 4 and 48 row blocks.
"""

from __future__ import annotations

import argparse
import warnings
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
from _report import best_of, report

import diffprop  # noqa: F401  (float64)
from diffprop.bem import influence, solver
from diffprop.bem import openwater as ow
from diffprop.geometry.mesh import MeshOptions
from diffprop.io.case import load_case
from diffprop.io.propeller import load_propeller

REPEATS = 8
_best = partial(best_of, repeats=REPEATS)


def _rounds(v):
    for _ in range(6):
        v = jnp.sin(v) * 1.0001 + jnp.sqrt(jnp.abs(v) + 1.0)
    return v


def _synthetic():
    x = jnp.asarray(np.random.default_rng(0).standard_normal((1024, 4096)))
    rows = x.shape[1]

    def mapped(v):
        return jax.lax.map(_rounds, v.reshape(8, -1, rows)).reshape(v.shape)

    def two_maps(v):
        half = v.shape[0] // 2
        return jnp.concatenate([mapped(v[:half]), mapped(v[half:])])

    variants = {"top_level": _rounds, "vmap_8": lambda v: jax.vmap(_rounds)(
        v.reshape(8, -1, rows)).reshape(v.shape), "lax_map_8": mapped, "two_lax_maps": two_maps}
    return {name: _best(jax.jit(fn), x) for name, fn in variants.items()}


def _scan_vjp(points, flat, g_s, g_d, blocks):
    def step(acc, args):
        x, gs, gd = args
        g_points, g_flat = influence._far_bwd(x, flat, gs, gd)
        return tuple(a + f for a, f in zip(acc, g_flat, strict=True)), g_points

    init = tuple(jnp.zeros_like(f) for f in flat)
    n = g_s.shape[1]
    g_flat, g_points = jax.lax.scan(step, init, (points.reshape(blocks, -1, 3),
                                                 g_s.reshape(blocks, -1, n),
                                                 g_d.reshape(blocks, -1, n)))
    return g_points, g_flat


def _one_block(points, flat, groups):
    """The far pass' (S, D) summed over the blade copies, every pair in one block."""
    n = flat[0].shape[0] // groups
    return tuple(sum(a[:, g * n:(g + 1) * n] for g in range(groups))
                 for a in influence._far_pairs_forward(points, flat))


def _body_far():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prop = load_propeller(load_case("dtmb4119"))
    model = ow.prepare(prop, MeshOptions())
    body = ow.bem_body(model.mesh, None)
    panels = solver.body_panels(body)
    points = panels.centroids
    corners = solver._copies(panels.corners, body.blades)
    geom = jax.jit(lambda c: influence.panel_geometry(c.reshape(-1, 4, 3)))(corners)
    flat = influence._flat_soa(influence._panel_soa(geom))
    forward = {
        "as_solved": _best(jax.jit(lambda p, g: influence._far_matrices(p, g, body.blades,
                                                                         True, None)),
                            points, geom),
        "one_block": _best(jax.jit(lambda p, f: _one_block(p, f, body.blades)), points, flat),
    }
    rng = np.random.default_rng(1)
    shape = (points.shape[0], flat[0].shape[0])
    g_s, g_d = (jnp.asarray(rng.standard_normal(shape)) for _ in range(2))
    vjp = {"one_block": _best(jax.jit(influence._far_bwd), points, flat, g_s, g_d)}
    for blocks in (4, 48):
        vjp[f"scan_{blocks}_blocks"] = _best(
            jax.jit(lambda p, f, a, b, k=blocks: _scan_vjp(p, f, a, b, k)), points, flat, g_s, g_d)
    return forward, vjp


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=None, metavar="FILE")
    args = ap.parse_args(argv)
    out = {}
    sections = [("synthetic", _synthetic())]
    forward, vjp = _body_far()
    sections += [("body_far_forward", forward), ("body_far_vjp", vjp)]
    for section, rows in sections:
        out[f"{section}_seconds"] = {k: float(v.best) for k, v in rows.items()}
        out[f"{section}_cores"] = {k: float(v.cores) for k, v in rows.items()}
    report(out, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
