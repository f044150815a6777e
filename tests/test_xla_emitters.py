"""The XLA:CPU emitter setting made at import (diffprop._xla)."""

import os
import subprocess
import sys

import pytest

import diffprop
from diffprop import _xla


@pytest.fixture
def fresh(monkeypatch):
    """``choose_cpu_emitters`` as in a process whose backend has not started, on a checked
    jaxlib, with neither XLA_FLAGS nor DIFFPROP_XLA_EMITTERS set."""
    monkeypatch.delenv("XLA_FLAGS", raising=False)
    monkeypatch.delenv(_xla.ENVIRONMENT_VARIABLE, raising=False)
    monkeypatch.setattr(_xla, "_backends_started", lambda: False)
    monkeypatch.setattr(_xla, "_jaxlib_version", lambda: _xla.CHECKED_JAXLIB[0])
    return monkeypatch


def test_classic_by_default_and_the_users_choices_win(fresh):
    assert _xla.choose_cpu_emitters() == "classic"
    assert os.environ["XLA_FLAGS"] == _xla.FLAG + "=false"
    assert _xla.emitters_in_effect() == "classic"
    # called again (a second import path): the flag is not appended twice
    assert _xla.choose_cpu_emitters().startswith("unchanged: XLA_FLAGS")
    assert os.environ["XLA_FLAGS"].count(_xla.FLAG) == 1
    # the user's own flag, with others beside it, is kept as it is
    fresh.setenv("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=true " + _xla.FLAG + "=true")
    assert _xla.choose_cpu_emitters().startswith("unchanged")
    assert os.environ["XLA_FLAGS"].endswith(_xla.FLAG + "=true")
    assert _xla.emitters_in_effect() == "default"
    # other flags are kept and the classic one appended
    fresh.setenv("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=true")
    assert _xla.choose_cpu_emitters() == "classic"
    assert os.environ["XLA_FLAGS"].split() == ["--xla_cpu_multi_thread_eigen=true",
                                               _xla.FLAG + "=false"]
    # DIFFPROP_XLA_EMITTERS=default leaves XLA's default
    fresh.delenv("XLA_FLAGS")
    fresh.setenv(_xla.ENVIRONMENT_VARIABLE, "Default")
    assert _xla.choose_cpu_emitters() == "default"
    assert "XLA_FLAGS" not in os.environ


def test_left_alone_where_it_cannot_be_set_safely(fresh):
    """An unknown flag in XLA_FLAGS aborts the process, so an unchecked jaxlib gets none;
    after the backend has started the flag would not take effect (and would make JAX's
    cache keys say otherwise)."""
    fresh.setattr(_xla, "_jaxlib_version", lambda: (99, 0))
    assert _xla.choose_cpu_emitters() == "unchanged: jaxlib version not checked"
    fresh.setattr(_xla, "_jaxlib_version", lambda: _xla.CHECKED_JAXLIB[0])
    for started in (True, None):
        fresh.setattr(_xla, "_backends_started", lambda started=started: started)
        assert _xla.choose_cpu_emitters() == "unchanged: JAX's backend already started"
    assert "XLA_FLAGS" not in os.environ


def test_a_bad_value_is_one_line_naming_the_variable(fresh):
    fresh.setenv(_xla.ENVIRONMENT_VARIABLE, "fast")
    with pytest.raises(ValueError, match=r"^DIFFPROP_XLA_EMITTERS: 'fast' is not one of "
                                         r"classic, default$"):
        _xla.choose_cpu_emitters()


def test_import_sets_it_in_a_fresh_process_and_xla_accepts_it():
    """The real thing: a fresh interpreter that imports diffprop first gets the flag, and
    XLA compiles and runs with it (an unknown flag would abort the interpreter), with the
    same numbers; one that computed with JAX before the import is left alone."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("XLA_FLAGS", _xla.ENVIRONMENT_VARIABLE)}
    program = ("import os, diffprop, jax, jax.numpy as jnp\n"
               "print(diffprop.XLA_EMITTERS, os.environ.get('XLA_FLAGS'), "
               "float(jax.jit(lambda x: jnp.sum(jnp.sin(x) * jnp.exp(-x)))(jnp.arange(9.0))))")
    before = "import jax.numpy as jnp; jnp.ones(2).sum()\n"
    runs = [subprocess.run([sys.executable, "-c", text], env=env, capture_output=True,
                           text=True, timeout=120) for text in (program, before + program)]
    for run in runs:
        assert run.returncode == 0, run.stderr[-2000:]
    first, late = (run.stdout.split() for run in runs)
    if _xla._jaxlib_version() in _xla.CHECKED_JAXLIB:
        assert first[:2] == ["classic", _xla.FLAG + "=false"]
    else:
        assert first[0] == "unchanged:"
    assert late[:4] == ["unchanged:", "JAX's", "backend", "already"]
    assert late[-2] == "None"
    assert abs(float(first[-1]) - float(late[-1])) <= 1e-15 * abs(float(late[-1]))


def test_this_test_process_uses_the_classic_emitters():
    """CI compiles with the classic emitters (their compile time is why they are the
    default): diffprop is imported before the suite's first computation."""
    if _xla.FLAG in os.environ.get("XLA_FLAGS", "").replace(_xla.FLAG + "=false", "") or \
            os.environ.get(_xla.ENVIRONMENT_VARIABLE, "").strip().lower() == "default":
        pytest.skip("the emitters were chosen from outside the test run")
    if _xla._jaxlib_version() not in _xla.CHECKED_JAXLIB:
        assert diffprop.XLA_EMITTERS == "unchanged: jaxlib version not checked"
    else:
        assert diffprop.XLA_EMITTERS == "classic"
