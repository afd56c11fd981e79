"""The command lines' persistent compilation cache: on by default, in the folder named by
``JAXDEM_COMPILE_CACHE``, off with the opt-out flag or ``JAXDEM_COMPILE_CACHE=off``."""

import jax
import pytest

from jaxdem.io import compile_cache


@pytest.fixture(autouse=True)
def restore_config():
    before = jax.config.jax_compilation_cache_dir
    yield
    jax.config.update("jax_compilation_cache_dir", before)


def test_enable_uses_the_named_folder(tmp_path, monkeypatch):
    monkeypatch.setenv(compile_cache.ENV, str(tmp_path / "xla"))
    assert compile_cache.enable() == tmp_path / "xla"
    assert jax.config.jax_compilation_cache_dir == str(tmp_path / "xla") and (tmp_path / "xla").is_dir()


@pytest.mark.parametrize("flag, env", [(True, ""), (False, "off")])
def test_opting_out_leaves_it_off(flag, env, monkeypatch):
    monkeypatch.setenv(compile_cache.ENV, env)
    before = jax.config.jax_compilation_cache_dir
    assert compile_cache.enable(opt_out=flag) is None
    assert jax.config.jax_compilation_cache_dir == before
