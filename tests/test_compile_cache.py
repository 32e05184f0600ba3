"""The persistent compilation cache of the ``urwpg`` commands (urwpg_jax.compile_cache)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from urwpg_jax import cli, compile_cache


def test_cache_dir_follows_the_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv("URWPG_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert compile_cache.cache_dir() == tmp_path / "xdg" / "urwpg-jax" / "xla"
    monkeypatch.setenv("URWPG_CACHE_DIR", str(tmp_path / "mine"))
    assert compile_cache.cache_dir() == tmp_path / "mine"
    for off in ("off", "OFF", "0", ""):
        monkeypatch.setenv("URWPG_CACHE_DIR", off)
        assert compile_cache.cache_dir() is None
        assert compile_cache.enable() is None


def test_unwritable_folder_names_the_variable(tmp_path: Path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    with pytest.raises(ValueError, match="URWPG_CACHE_DIR"):
        compile_cache.enable(blocker / "xla")


def test_enabled_cache_stores_compiled_programs(tmp_path: Path) -> None:
    # In a child process: the cache is process-wide JAX configuration.
    code = (
        "import urwpg_jax\n"
        "from urwpg_jax import compile_cache\n"
        f"compile_cache.enable({str(tmp_path)!r}, min_compile_seconds=0)\n"
        "import jax, jax.numpy as jnp\n"
        "print(jax.jit(lambda x: jnp.sin(x) * 2 + 1)(jnp.arange(3.0)))\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "URWPG_CACHE_DIR"}
    subprocess.run([sys.executable, "-c", code], check=True, env=env, capture_output=True, timeout=120)
    assert any(p.is_file() for p in tmp_path.rglob("*")), "no cache entry was written"


def test_bench_alone_runs_without_the_cache() -> None:
    parser = cli.build_parser()
    assert parser.parse_args(["bench", "--quick"])._uses_cache is False  # it measures cold compiles
    assert parser.parse_args(["play", "demo", "demo"])._uses_cache is True
