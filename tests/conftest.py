"""Shared test set-up."""

import jax
import pytest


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
