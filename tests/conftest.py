"""Shared test set-up."""

import jax
import pytest


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_programs():
    """Drop JAX's compiled programs after each test module. Each XLA:CPU executable keeps
    memory maps of its own, and the whole suite in one process compiles thousands of them:
    without this the run crashed (segmentation fault inside XLA's compiler, in
    tests/test_radial_signed.py, twice) once the suite had grown past 350 tests, the pattern
    of the kernel's limit of 65 530 maps per process (vm.max_map_count)."""
    yield
    jax.clear_caches()
