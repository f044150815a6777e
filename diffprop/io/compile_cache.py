"""JAX's persistent compilation cache for the command line (and scripts that want it).

A fresh ``diffprop`` process spends most of a single-point run compiling: ``diffprop
openwater --case dtmb4119 --J 0.833`` compiles about 100 XLA programs (19 s of its 31 s on the
2-core box, 2026-12-18). JAX can keep compiled programs on disk and load them in a later
process (``jax.config`` option ``jax_compilation_cache_dir``; the "persistent compilation
cache" of the JAX docs), so only the first run of a mesh size and solver setting pays: that
run took 27.9-28.7 s with the cache empty or off and 11.4 s with it filled (79 entries,
1.5 MB; the rest is importing, tracing, the plots and the VTK file).

The CLI turns it on by default, in ``$XDG_CACHE_HOME/diffprop/jax`` (``~/.cache/diffprop/jax``
when that variable is unset), created readable by the user alone: JAX trusts its cache, so a
cache folder that others can write would let them run code in this process. ``--compile-cache
DIR`` or the environment variable ``DIFFPROP_COMPILE_CACHE=DIR`` picks another folder, ``off``
turns it off. A cache folder the user gave JAX directly (``JAX_COMPILATION_CACHE_DIR`` or
``jax.config``) is left alone. Entries are keyed by the program, the JAX/XLA versions and
flags, so a stale entry is never loaded; deleting the folder is always safe, and is how to
reclaim its space (no size limit is set: JAX's eviction needs the ``filelock`` package; one
mesh and setting takes 1.5-6 MB). Runs that share the folder at the same time are safe: JAX
reports an entry it cannot read (say, one another process is still writing) and compiles.
"""

from __future__ import annotations

import contextlib
import os
import warnings
from pathlib import Path

import jax
from jax.experimental.compilation_cache import compilation_cache as cc

#: value of ``--compile-cache`` / ``DIFFPROP_COMPILE_CACHE`` that turns the cache off
OFF = "off"
ENVIRONMENT_VARIABLE = "DIFFPROP_COMPILE_CACHE"
#: programs that compile faster than this are not written (JAX's own default is 1 s; 0 here:
#: the openwater run above took 11.4 s with every program cached, 14.5 s with those over 0.5 s)
MIN_COMPILE_SECONDS = 0.0


def default_directory() -> Path:
    """``$XDG_CACHE_HOME/diffprop/jax``, or ``~/.cache/diffprop/jax``."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "diffprop" / "jax"


def resolve_directory(choice: str | None) -> Path | None:
    """The cache folder for a ``--compile-cache`` value (None: the environment variable, then
    :func:`default_directory`); None when the cache is off."""
    value = choice if choice is not None else os.environ.get(ENVIRONMENT_VARIABLE)
    if value is None or value == "":
        return default_directory()
    if value.strip().lower() == OFF:
        return None
    return Path(value).expanduser()


def enable_compilation_cache(choice: str | None = None) -> Path | None:
    """Turn JAX's persistent compilation cache on for the rest of the process (a notebook's
    or a script's first line), in the folder :func:`resolve_directory` gives. Returns the
    folder in use: None when off; the user's own folder when JAX already has one (kept)."""
    if jax.config.jax_compilation_cache_dir:     # the user configured JAX: keep theirs
        return Path(jax.config.jax_compilation_cache_dir)
    try:
        directory = resolve_directory(choice)
        if directory is None:
            return None
        directory.mkdir(mode=0o700, parents=True, exist_ok=True)
    except (OSError, RuntimeError) as exc:      # unwritable folder, or no home directory
        warnings.warn(f"compilation cache off: cannot use {choice or 'the default folder'} "
                      f"({exc}); set --compile-cache DIR or {ENVIRONMENT_VARIABLE}",
                      stacklevel=2)
        return None
    jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_SECONDS)
    cc.set_cache_dir(str(directory))
    cc.reset_cache()
    return directory


@contextlib.contextmanager
def compilation_cache(choice: str | None = None):
    """:func:`enable_compilation_cache` while the block runs (the CLI's commands); the
    previous setting comes back afterwards. Yields the folder in use."""
    previous = (jax.config.jax_compilation_cache_dir,
                jax.config.jax_persistent_cache_min_compile_time_secs)
    directory = enable_compilation_cache(choice)
    try:
        yield directory
    finally:
        if directory is not None and not previous[0]:
            cc.set_cache_dir(None)
            cc.reset_cache()
            jax.config.update("jax_persistent_cache_min_compile_time_secs", previous[1])


__all__ = ["compilation_cache", "default_directory", "enable_compilation_cache",
           "resolve_directory"]
