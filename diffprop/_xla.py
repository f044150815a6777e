"""The XLA:CPU code generator diffprop asks for: the classic loop emitters.

diffprop's programs are many small kernels (the panel geometry, its derivatives and the
transposes of its slices: about 2 400 fusions in the design gradient of the ``--quick`` mesh),
so on a CPU a fresh process spends most of its time in XLA's code generation. XLA:CPU's
MLIR-based fusion emitters, its default since 2025, compile each kernel more slowly than its
classic loop emitters. Measured on the 2-core box (2026-12-18, jaxlib 0.10.2, one process
each way; ``docs/performance.md``, "Compile time and XLA's emitters", has the commands):

* the design gradient of the ``--quick`` mesh compiles in 30.0 s instead of 48.7 s (and agrees
  to 1e-11 relative); at the default mesh the forward compiles in 7.0 s instead of 11.5 s;
* at the default mesh the compiled forward runs 5 % slower and the gradient 9 % slower; at
  PROPAN's panel counts the fixed-wake open-water curve takes the same time (6.9 s), and at
  4 016 panels the design gradient took 20 % longer (16.8 against 14.0 s, a day apart).

A command-line run, a test, a notebook cell or a design study of up to about a hundred
gradients at the default mesh is compile-bound, so diffprop turns the classic emitters on
when it is imported (``--xla_cpu_use_fusion_emitters=false`` appended to ``XLA_FLAGS``).
Long optimisations, and fine meshes, that reuse one compiled program may prefer XLA's
default: ``DIFFPROP_XLA_EMITTERS=default`` before the import, or any value of that flag in
``XLA_FLAGS`` (a setting of the user's is never changed).

XLA reads ``XLA_FLAGS`` once, when JAX first starts its backend, so the setting only takes
effect when diffprop is imported before the process' first JAX computation; otherwise it is
left alone (so that JAX's compilation-cache keys, which include ``XLA_FLAGS``, stay true).
An unknown flag in ``XLA_FLAGS`` aborts the process, and XLA is retiring the classic emitters,
so the flag is only set for the jaxlib versions it was checked with (``CHECKED_JAXLIB``).
"""

from __future__ import annotations

import os

ENVIRONMENT_VARIABLE = "DIFFPROP_XLA_EMITTERS"
CHOICES = ("classic", "default")
FLAG = "--xla_cpu_use_fusion_emitters"
#: (major, minor) of the jaxlib releases whose XLA has ``FLAG`` (checked by hand)
CHECKED_JAXLIB = ((0, 10),)


def _jaxlib_version() -> tuple[int, int] | None:
    try:
        import jaxlib

        major, minor = jaxlib.__version__.split(".")[:2]
        return int(major), int(minor)
    except (ImportError, AttributeError, ValueError):
        return None


def _backends_started() -> bool | None:
    """Whether JAX has started a backend (None: cannot tell)."""
    try:
        from jax._src import xla_bridge

        return bool(xla_bridge.backends_are_initialized())
    except (ImportError, AttributeError):
        return None


def choose_cpu_emitters(choice: str | None = None) -> str:
    """Ask XLA:CPU for its classic loop emitters unless ``choice`` (or the environment
    variable ``DIFFPROP_XLA_EMITTERS``) is ``"default"``. Returns what is in effect:
    ``"classic"``, ``"default"``, or ``"unchanged: <reason>"`` when the setting was left
    alone (the user's own flag, an unchecked jaxlib, a backend already started)."""
    value = choice if choice is not None else os.environ.get(ENVIRONMENT_VARIABLE, "classic")
    value = value.strip().lower() or "classic"
    if value not in CHOICES:
        raise ValueError(f"{ENVIRONMENT_VARIABLE}: {value!r} is not one of "
                         f"{', '.join(CHOICES)}")
    flags = os.environ.get("XLA_FLAGS", "")
    if FLAG in flags:
        return "unchanged: XLA_FLAGS sets " + FLAG.lstrip("-")
    if value == "default":
        return "default"
    if _jaxlib_version() not in CHECKED_JAXLIB:
        return "unchanged: jaxlib version not checked"
    if _backends_started() is not False:
        return "unchanged: JAX's backend already started"
    os.environ["XLA_FLAGS"] = (flags + " " + FLAG + "=false").strip()
    return "classic"


def emitters_in_effect() -> str:
    """``"classic"`` when ``XLA_FLAGS`` asks for the classic emitters, else ``"default"``
    (what the benchmarks record beside their timings)."""
    flags = os.environ.get("XLA_FLAGS", "").split()
    return "classic" if FLAG + "=false" in flags else "default"
