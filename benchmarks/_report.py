"""Shared by the benchmark scripts: a best-of timer, and the output (a two-column table on
stdout and optional JSON)."""

import json
import resource
import time
import warnings
from typing import Any, NamedTuple

import jax

from diffprop._xla import emitters_in_effect
from diffprop.io.case import load_case
from diffprop.io.openwater_case import load_openwater_case
from diffprop.io.output import atomic_write_text
from diffprop.io.propeller import load_propeller


class Timing(NamedTuple):
    first: float     # wall seconds of the first call (compile included when it compiles)
    best: float      # best wall seconds of the ``repeats`` later calls
    cores: float     # CPU seconds per wall second in that best call (getrusage)
    out: Any         # the result of the last call


def _cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def best_of(fn, *args, repeats: int) -> Timing:
    """Time ``fn(*args)`` (blocking on its result): the first call, then the best of
    ``repeats`` more (a single call varied by up to 2x on the shared box)."""
    return interleaved_best_of({"fn": fn}, *args, repeats=repeats)[0]["fn"]


def interleaved_best_of(fns: dict, *args, repeats: int) -> tuple[dict, list]:
    """Time several functions of the same arguments in alternation: each one's first call,
    then ``repeats`` rounds that call every function once. Returns ``{name: Timing}`` (best
    of the rounds) and the rounds' wall times ``[{name: seconds}]``, so that a ratio can
    also be taken within each round, where the box's load is the same for both."""
    first, outs = {}, {}
    for name, fn in fns.items():
        t = time.perf_counter()
        outs[name] = jax.block_until_ready(fn(*args))
        first[name] = time.perf_counter() - t
    best = {name: (float("inf"), 0.0) for name in fns}
    rounds = []
    for _ in range(repeats):
        walls = {}
        for name, fn in fns.items():
            t, c = time.perf_counter(), _cpu_seconds()
            outs[name] = jax.block_until_ready(fn(*args))
            wall = time.perf_counter() - t
            walls[name] = wall
            if wall < best[name][0]:
                best[name] = (wall, (_cpu_seconds() - c) / wall)
        rounds.append(walls)
    timings = {name: Timing(first[name], best[name][0], best[name][1], outs[name])
               for name in fns}
    return timings, rounds


def report(out: dict, json_path: str | None) -> None:
    # which XLA:CPU emitters compiled the programs (diffprop._xla): they change the compile
    # and the run times
    out = {**out, "xla_emitters": emitters_in_effect()}
    names = [f"{k}.{sub}" if isinstance(v, dict) else k
             for k, v in out.items() for sub in (v if isinstance(v, dict) else [None])]
    width = max(len(k) for k in names) + 2
    print(f"{'quantity':{width}s} value")
    for k, v in out.items():
        if isinstance(v, dict):
            for sub, val in v.items():
                print(f"{k + '.' + sub:{width}s} {val:.4g}")
            continue
        print(f"{k:{width}s} {v:.4g}" if isinstance(v, float) else f"{k:{width}s} {v}")
    if json_path:   # atomically: an interrupted run leaves the previous results whole
        atomic_write_text(json_path, json.dumps(out, indent=2))


def load_openwater(name: str):
    """The case ``name`` (built-in or a path), its propeller and its open-water settings,
    with the loaders' warnings (e.g. about the table's tip) silenced."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        case = load_case(name)
        return case, load_propeller(case), load_openwater_case(case)
