"""Shared test set-up."""

import os
import shutil
import tempfile

import jax
import pytest

#: JAX's persistent compilation cache for one test run: the modules drop their compiled
#: programs (below), and many of them compile the same solver programs again (the same
#: case and mesh), which then load from this cache instead of going through XLA. One fresh
#: directory per run (shared by pytest-xdist's workers through the environment), so the run
#: time does not depend on earlier runs; set DIFFPROP_TEST_JAX_CACHE to keep one.
_CACHE_ENV = "DIFFPROP_TEST_JAX_CACHE"
_created_cache = []     # the directory this process made (the xdist controller), removed at exit


def pytest_configure(config):
    if not os.environ.get(_CACHE_ENV):
        os.environ[_CACHE_ENV] = tempfile.mkdtemp(prefix="diffprop-jax-cache-")
        _created_cache.append(os.environ[_CACHE_ENV])
    jax.config.update("jax_compilation_cache_dir", os.environ[_CACHE_ENV])
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


def pytest_unconfigure(config):
    for path in _created_cache:
        shutil.rmtree(path, ignore_errors=True)
    if _created_cache:
        os.environ.pop(_CACHE_ENV, None)


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_programs():
    """Drop JAX's compiled programs after each test module. Each XLA:CPU executable keeps
    memory maps of its own, and the whole suite in one process compiles thousands of them.
    Without this the run crashed twice, once the suite had grown past 350 tests, with a
    segmentation fault inside XLA's compiler in tests/test_radial_signed.py (which passes
    alone). With it the maps peak at about 29 000 within a module. We read the crash as the
    kernel's limit of 65 530 maps per process (vm.max_map_count); the count without this
    fixture was not measured."""
    yield
    jax.clear_caches()
