"""Process-wide XLA settings that faithfulness needs; imported before anything touches JAX.

Why (spec section 12):
* XLA on CPU contracts ``a + b*c`` into one fused multiply-add, which rounds once where the original rounds
  twice. ``--xla_cpu_max_isa=AVX`` removes FMA instructions from generated code; it only works when set before
  JAX creates its CPU client, so we add it to ``XLA_FLAGS`` at import time.
* XLA's algebraic simplifier rewrites float arithmetic in ways IEEE forbids: ``(x * c1) * c2`` becomes
  ``x * (c1 * c2)`` and ``(x * c) / d`` becomes ``x * (c / d)`` (measured on the tail animation: 1-ulp
  errors). ``--xla_disable_hlo_passes=algsimp`` keeps the arithmetic as written; ``--xla_allow_excess_precision
  =false`` stops XLA from skipping float32 roundings between conversions.
* The original computes a few terms in double (``Math.Cos`` of a float, the displacement before integer
  truncation). We enable 64-bit types so those few terms can be computed as the original does; every array the
  simulator keeps is explicitly float32/int32.

Set ``URWPG_FAST_MATH=1`` to skip all of them (faster, no longer bit-exact with the original).

Two more flags are about speed, not faithfulness (golden tests pass with and without them), each added unless
``XLA_FLAGS`` already sets it:
* XLA's CPU backend runs LLVM at ``-O3`` by default; ``--xla_backend_optimization_level=2`` compiles the
  collision pass in about two thirds of the time and runs it as fast (measured with ``urwpg bench``).
* XLA's CPU runtime executes every op of a while-loop or conditional body as its own thunk, which costs more
  than the op itself on the small compacted buffers of the collision pass; ``xla_cpu_small_while_loop_byte_
  threshold`` (default 1 kB) lets loops touching up to 2 MB be compiled into one kernel each. On recorded
  striker-play states (B=512, 1 core) the collision pass went from 52 ms to 32 ms; 5 MB would give 29 ms but
  2.5 s more compile.
And the pass list that disables algsimp also disables ``reshape-mover`` (it moves reshapes, no arithmetic):
on the rollout module it and the other simplification passes kept undoing each other, so the pipelines ran to
their 25-iteration cap; without it they settle in 11 and 5 (XLA compile of a striker rollout 17.4 -> 15.3 s,
the same run time).
"""

from __future__ import annotations

import os
import sys
import warnings

FAITHFUL_FLAGS = (
    "--xla_cpu_max_isa=AVX",
    # algsimp: faithfulness (above). reshape-mover only moves reshapes and transposes (no arithmetic) but on
    # the rollout module it undoes what the other simplification passes do, so XLA's simplification pipelines
    # ran to their 25-iteration cap (11 and 5 iterations without it): 2 s less compile, the same speed.
    "--xla_disable_hlo_passes=algsimp,reshape-mover",
    "--xla_allow_excess_precision=false",
    # Without algsimp the fused expressions of the collision pass get deep enough that the MLIR fusion
    # emitter recurses past its thread's stack (segfault, seen in gdb); the classic emitter copes.
    "--xla_cpu_use_fusion_emitters=false",
)
COMPILE_FLAGS = (
    "--xla_backend_optimization_level=2",
    # XLA CPU runs every op of a while/cond body as its own thunk (~0.1-1 us each); loops touching less than
    # this many bytes are compiled into one kernel instead (default 1 kB).
    "--xla_backend_extra_options=xla_cpu_small_while_loop_byte_threshold=2000000",
)


def _apply() -> None:
    flags = os.environ.get("XLA_FLAGS", "")
    if os.environ.get("URWPG_FAST_MATH") != "1":
        missing = [f for f in FAITHFUL_FLAGS if f.split("=")[0] not in flags]
        if missing and "jax" in sys.modules and _backend_initialised():
            warnings.warn(
                "urwpg_jax was imported after JAX had started its CPU backend, so XLA may fuse a+b*c into FMA "
                "and reassociate constants: results will not be bit-exact with URWPGSim2D. Import urwpg_jax "
                f"before jax, or set XLA_FLAGS='{' '.join(FAITHFUL_FLAGS)}' in the environment.",
                stacklevel=3,
            )
        flags = " ".join([flags, *missing]).strip()
    extra = [f for f in COMPILE_FLAGS if f.split("=")[0] not in flags]
    os.environ["XLA_FLAGS"] = " ".join([flags, *extra]).strip()
    import jax

    jax.config.update("jax_enable_x64", True)


def _backend_initialised() -> bool:
    try:
        from jax._src import xla_bridge

        return bool(getattr(xla_bridge, "_backends", {}))
    except Exception:  # pragma: no cover - private API moved
        return False


def set_host_device_count(n: int, replace: bool = False) -> None:
    """Ask XLA for ``n`` CPU devices (to shard a batch across cores). Must run before JAX starts.

    A device count already in XLA_FLAGS (the user's) wins, unless ``replace`` (an explicit request such as
    ``urwpg bench --devices N``, which must not inherit an earlier in-process request through os.environ)."""
    flags = os.environ.get("XLA_FLAGS", "")
    if replace:
        flags = " ".join(f for f in flags.split() if "xla_force_host_platform_device_count" not in f)
    if "xla_force_host_platform_device_count" not in flags:
        os.environ["XLA_FLAGS"] = (flags + f" --xla_force_host_platform_device_count={int(n)}").strip()


_apply()
