"""Shared by the benchmark scripts: a best-of timer, and the output (a two-column table on
stdout and optional JSON)."""

import json
import os
import platform
import resource
import time
import warnings
from typing import Any, NamedTuple

import jax
import numpy as np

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


def cpu_model() -> str:
    """The CPU's model name with its family and model numbers (Linux: the first processor of
    /proc/cpuinfo; a virtual machine may name only the vendor's line, e.g. "AMD EPYC"), or
    what ``platform`` says."""
    fields = {}
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if not line.strip():
                    break
                key, _, value = line.partition(":")
                fields[key.strip()] = value.strip()
    except OSError:
        pass
    if "model name" not in fields:
        return platform.processor() or platform.machine()
    numbers = [f"{k} {fields[k]}" for k in ("cpu family", "model") if k in fields]
    return fields["model name"] + (f" ({', '.join(numbers)})" if numbers else "")


#: size of the box probe's LAPACK solve (:func:`box_description`)
PROBE_SIZE = 2048


def box_description(probe_size: int | None = None) -> dict:
    """What ran a benchmark, for putting runs from different boxes or hours side by side.

    ``cpu_model``, ``cpu_count``, ``load_average_1min`` (os.getloadavg at the end of the run),
    and ``probe_lapack_<N>_seconds``: numpy.linalg.solve (LAPACK gesv) of a fixed random
    N x N system, best of 3 (N = ``probe_size``, default ``PROBE_SIZE``). The shared 2-core
    box is not always as fast: on 2026-12-21 numpy's solve of the 4 352 PROPAN-size matrix
    took 1.05-1.83 s for about an hour and 0.83-0.95 s later, as on 2026-12-18 (docs/performance.md,
    Speed).
    """
    probe_size = PROBE_SIZE if probe_size is None else int(probe_size)
    a = np.random.default_rng(0).normal(size=(probe_size, probe_size))
    b = np.ones(probe_size)
    walls = []
    for _ in range(3):
        t = time.perf_counter()
        np.linalg.solve(a, b)
        walls.append(time.perf_counter() - t)
    return {"cpu_model": cpu_model(), "cpu_count": os.cpu_count(),
            "load_average_1min": float(os.getloadavg()[0]),
            f"probe_lapack_{probe_size}_seconds": min(walls)}


def report(out: dict, json_path: str | None) -> None:
    # which XLA:CPU emitters compiled the programs (diffprop._xla): they change the compile
    # and the run times; and which box ran them, how loaded, how fast (box_description)
    out = {**out, "xla_emitters": emitters_in_effect(), **box_description()}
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
