"""The CLI's persistent compilation cache (diffprop.io.compile_cache)."""

import jax
import jax.numpy as jnp
import pytest
from jax.experimental.compilation_cache import compilation_cache as cc

from diffprop.io import compile_cache as C


def test_folder_choice(monkeypatch, tmp_path):
    """--compile-cache wins over DIFFPROP_COMPILE_CACHE, which wins over the XDG default;
    'off' (any case) turns the cache off."""
    monkeypatch.delenv(C.ENVIRONMENT_VARIABLE, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert C.resolve_directory(None) == tmp_path / "xdg" / "diffprop" / "jax"
    monkeypatch.setenv(C.ENVIRONMENT_VARIABLE, str(tmp_path / "env"))
    assert C.resolve_directory(None) == tmp_path / "env"
    assert C.resolve_directory(str(tmp_path / "flag")) == tmp_path / "flag"
    assert C.resolve_directory("OFF") is None
    monkeypatch.setenv(C.ENVIRONMENT_VARIABLE, "off")
    assert C.resolve_directory(None) is None


@pytest.fixture
def no_user_cache():
    """JAX without a cache folder (the test run's own, from conftest.py, is put back)."""
    saved = (jax.config.jax_compilation_cache_dir,
             jax.config.jax_persistent_cache_min_compile_time_secs)
    cc.set_cache_dir(None)
    cc.reset_cache()
    yield
    cc.set_cache_dir(saved[0])
    jax.config.update("jax_persistent_cache_min_compile_time_secs", saved[1])
    cc.reset_cache()


def test_programs_are_written_and_the_setting_restored(no_user_cache, monkeypatch, tmp_path):
    """Inside the block a compiled program lands in the folder (made user-only); after it,
    JAX has no cache folder again; 'off' writes nothing."""
    monkeypatch.setattr(C, "MIN_COMPILE_SECONDS", 0.0)
    folder = tmp_path / "cache"
    with C.compilation_cache(str(folder)) as used:
        assert used == folder
        jax.jit(lambda x: jnp.sin(x) * 3.25 + x**3)(jnp.arange(7.0)).block_until_ready()
    assert any(folder.iterdir())
    assert folder.stat().st_mode & 0o077 == 0
    assert not jax.config.jax_compilation_cache_dir
    with C.compilation_cache("off") as used:
        assert used is None
        assert not jax.config.jax_compilation_cache_dir


def test_user_setting_is_kept(tmp_path):
    """With a folder already set for JAX (here the test run's own) the block keeps it."""
    before = jax.config.jax_compilation_cache_dir
    assert before
    with C.compilation_cache(str(tmp_path / "other")) as used:
        assert str(used) == before
        assert jax.config.jax_compilation_cache_dir == before
    assert not (tmp_path / "other").exists()


def test_unusable_folder_warns_and_runs_without(no_user_cache, tmp_path):
    """A folder that cannot be made (here: below a plain file) turns the cache off with a
    warning instead of stopping the command."""
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.warns(UserWarning, match="compilation cache off"):
        with C.compilation_cache(str(blocker / "cache")) as used:
            assert used is None
    assert not jax.config.jax_compilation_cache_dir
