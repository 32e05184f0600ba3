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


# --------------------------------------------------------- stored traced programs (urwpg_jax.exported)
def test_fingerprint__pins_values_and_refuses_the_unknown() -> None:
    import numpy as np

    from urwpg_jax import exported

    def make(scale: float):  # noqa: ANN202
        def f(x):  # noqa: ANN001, ANN202
            return x * scale
        return f

    fp = exported.fingerprint
    assert fp(make(2.0))[0] == fp(make(2.0))[0]  # a new closure of the same code and values: the same
    assert fp(make(2.0))[0] != fp(make(3.0))[0]  # another closure value
    a = {"w": np.arange(4, dtype=np.float32)}
    b = {"w": np.arange(4, dtype=np.float32)}
    assert fp(a)[0] == fp(b)[0]
    b["w"][3] = 7.0
    assert fp(a)[0] != fp(b)[0]  # array contents count
    assert fp(np.int32(1))[0] != fp(np.int64(1))[0]  # and dtypes
    mission = urwpg_jax_make("match1v1")
    other = mission.replace(params=mission.params.replace(obs_noise=not mission.params.obs_noise))
    got, packages = fp(mission)
    assert got == fp(urwpg_jax_make("match1v1"))[0] and got != fp(other)[0]
    assert "urwpg_jax" in packages
    with pytest.raises(exported.UnpinnedError, match="cannot pin down"):
        fp(object())


def urwpg_jax_make(name: str):  # noqa: ANN201
    import urwpg_jax

    return urwpg_jax.make(name, total_seconds=60)


def test_artifact_key__changes_with_source_switches_and_shapes(monkeypatch: pytest.MonkeyPatch) -> None:
    import jax.numpy as jnp

    from urwpg_jax import collisions_fast, exported

    mission = urwpg_jax_make("match1v1")
    key = ("physics", mission, 8, 1, 32)
    args = (jnp.zeros((8, 3)), jnp.zeros((8,), jnp.int32))
    base = exported.artifact_key("physics", key, args, (0,))
    assert exported.artifact_key("physics", key, args, (0,)) == base
    assert exported.artifact_key("physics", key, (jnp.zeros((16, 3)), args[1]), (0,)) != base  # shapes
    assert exported.artifact_key("physics", key, args, ()) != base  # donation
    monkeypatch.setattr(collisions_fast, "PROFILE_SKIP", frozenset({"pair"}))  # a switch read when tracing
    assert exported.artifact_key("physics", key, args, (0,)) != base
    monkeypatch.setattr(collisions_fast, "PROFILE_SKIP", frozenset())
    assert exported.artifact_key("physics", key, args, (0,)) == base  # as in the source: the same key
    real = exported.package_source_hash
    monkeypatch.setattr(exported, "package_source_hash",
                        lambda pkg: "edited" if pkg == "urwpg_jax" else real(pkg))  # an edited module
    assert exported.artifact_key("physics", key, args, (0,)) != base
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_enable_fast_math=true")
    monkeypatch.setattr(exported, "package_source_hash", real)
    assert exported.artifact_key("physics", key, args, (0,)) != base  # other XLA flags


def test_package_source_hash__follows_every_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from urwpg_jax import exported

    pkg = tmp_path / "cc_r7_pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("X = 1\n")
    (pkg / "sub" / "m.py").write_text("def f():\n    return 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    h1 = exported.package_source_hash.__wrapped__("cc_r7_pkg")
    (pkg / "sub" / "m.py").write_text("def f():\n    return 2\n")
    assert exported.package_source_hash.__wrapped__("cc_r7_pkg") != h1


def test_stored_program__round_trip_and_stale_or_corrupt_fall_back(tmp_path: Path,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    import jax
    import jax.numpy as jnp
    import numpy as np

    from urwpg_jax import exported

    monkeypatch.setattr(exported, "_folder", lambda: tmp_path)

    def step(x, y, n):  # noqa: ANN001, ANN202
        return jax.lax.fori_loop(0, n, lambda i, c: (jnp.sin(c[0]) * 2 + y, c[1] + 1), (x, y))

    args = (jnp.arange(4.0, dtype=jnp.float32), jnp.ones(4, jnp.float32), jnp.int32(1))
    exp, _ = exported.flat_export(jax.jit(step), args, 2)
    path = exported.store("k1", exp, "step")
    assert path is not None and path.is_file()
    loaded = exported.load("k1", "step")
    assert loaded is not None
    want = jax.jit(step)(*args)
    got = exported.caller(loaded, args, 2, (0,)).lower(*args).compile()(*args)  # x donated
    assert args[0].is_deleted()
    for a, b in zip(jax.tree.leaves(got), jax.tree.leaves(want), strict=True):
        assert np.array_equal(np.asarray(a), np.asarray(b))
    # stored under another key: stale, never served
    (tmp_path / "k2.bin").write_bytes(path.read_bytes())
    with pytest.warns(RuntimeWarning, match=r"k2\.bin cannot be used \(stale"):
        assert exported.load("k2", "step") is None
    raw = bytearray(path.read_bytes())
    raw[-20] ^= 0xFF  # one flipped byte in the program
    path.write_bytes(bytes(raw))
    with pytest.warns(RuntimeWarning, match=r"corrupt.*tracing it again"):
        assert exported.load("k1", "step") is None
    path.write_bytes(b"garbage")
    with pytest.warns(RuntimeWarning, match="bad header"):
        assert exported.load("k1", "step") is None
    assert exported.load("absent", "step") is None  # no file: no warning, traced


def test_flat_export__refuses_outputs_unlike_the_carried_arguments() -> None:
    import jax
    import jax.numpy as jnp

    from urwpg_jax import exported

    with pytest.raises(ValueError, match="differ from the first 1 arguments"):
        exported.flat_export(jax.jit(lambda x, y: (x, y)), (jnp.zeros(2), jnp.zeros(3)), 1)


_STORED = r"""
import sys, warnings
from urwpg_jax import compile_cache
compile_cache.enable(sys.argv[1], min_compile_seconds=0)
import jax, jax.numpy as jnp, numpy as np
from urwpg_jax import programs, rollout as ro
import test_programs as tp
warnings.simplefilter("always")
r = ro.rollout(tp._mission(), (tp.GEAR, tp.CRUISE), None, jax.random.split(jax.random.key(4), 5), 25)
src = {x["program"]: x["source"] for x in programs.COMPILE_LOG}
print(src["physics"], src["policy:gear"], int(jnp.sum(r.scores)), float(jnp.sum(r.final.fish.pos)))
"""


def test_stored_programs__next_process_loads_them_and_a_corrupt_one_is_traced(tmp_path: Path) -> None:
    """While the persistent cache is on, the physics and policy programs are stored traced: the next process
    loads them (no tracing) and plays the same matches; a corrupted file is reported and traced again."""
    pytest.importorskip("flatbuffers", reason="jax.export serializes with flatbuffers (pip install it)")
    here = Path(__file__).resolve().parent
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(here.parent), str(here),
                                                       os.environ.get("PYTHONPATH", "")]))
    cache = tmp_path / "xla"

    def play() -> tuple[list[str], str]:
        out = subprocess.run([sys.executable, "-c", _STORED, str(cache)], env=env, capture_output=True,
                             text=True, timeout=600, cwd=tmp_path)
        assert out.returncode == 0, out.stderr[-2000:]
        return out.stdout.strip().splitlines()[-1].split(), out.stderr

    first, _ = play()
    second, _ = play()
    assert first[:2] == ["traced+stored", "traced+stored"], first
    assert second[:2] == ["exported", "exported"], second
    assert first[2:] == second[2:]
    stored = sorted((cache / "exported").glob("*.bin"))
    assert len(stored) == 3  # physics, policy:gear, policy:cruise
    for p in stored:
        p.write_bytes(p.read_bytes()[:-10] + b"0123456789")
    third, err = play()
    assert third[:2] == ["traced+stored", "traced+stored"] and third[2:] == first[2:], third
    assert err.count("cannot be used (corrupt") == 3, err[-2000:]
