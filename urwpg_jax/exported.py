"""Traced programs kept on disk (``jax.export``), so that a new process skips JAX's tracing and lowering.

JAX's persistent compilation cache (:mod:`urwpg_jax.compile_cache`) stores XLA's executables, but a new
process still traces and lowers the collision pass (about 15 s on the 2-core VM) before the cache can
answer. Here the lowered program of :mod:`urwpg_jax.programs`' physics and policy programs is serialized
(``jax.export``, StableHLO bytecode) into ``<cache folder>/exported``; a later process deserializes it,
lowers the call (milliseconds) and XLA's executable comes from the persistent cache.

An artifact is keyed on everything the traced program depends on, as a SHA-256: the format, the jax and
jaxlib versions, the platform and devices, ``XLA_FLAGS`` and ``URWPG_FAST_MATH``, the JAX settings
that change tracing, **a hash of the source** of ``urwpg_jax`` and of every package a fingerprinted function
comes from (so an edited module never serves its old program), the module-level switches of those packages
(``UPPER_CASE`` scalars, read when a program is traced, e.g. ``collisions_fast.PROFILE_SKIP``), the program's
key (mission, policy, layouts, shard size: :func:`fingerprint`) and the arguments' shapes, dtypes and
shardings. Anything that :func:`fingerprint` cannot pin down (an object of unknown type) makes the program
not storable: it is traced, as before, and the reason is logged. A stale artifact (its stored key differs),
an unreadable or corrupt one falls back to tracing with a warning naming the file; it is then rewritten.

Only programs whose outputs have the structure of their first ``n`` arguments are stored (the one-trip
physics and policy programs), so a loaded program needs no pytree serialization: its inputs and outputs
travel as flat lists of arrays. On several devices a stored program is exported and compiled with JAX's
default partitioner (Shardy), not GSPMD as traced programs are (``programs._gspmd``): the call of an
exported program does not lower under GSPMD. The results are the same bit for bit (tests).

What the key cannot see: a function replaced at run time in a module (monkeypatching), a global that is not
an ``UPPER_CASE`` literal changed at run time, or code of a package that no fingerprinted function or class
comes from (a policy that calls into a third package which changed without its version). The ``urwpg``
commands do none of these; a library user who does can set :data:`STORE` False or delete the folder.
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
import functools
import hashlib
import importlib.util
import json
import os
import sys
import types
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = 1  # of the artifact file; bump on any change of what is stored or how it is keyed
MAGIC = b"URWPGEXP"
_PROJECT_PACKAGES = ("urwpg_jax", "strategies", "search")
# environment variables read when a program is traced or compiled (urwpg_jax._xla_setup)
_TRACE_ENV = ("XLA_FLAGS", "URWPG_FAST_MATH")
_JAX_SETTINGS = ("jax_enable_x64", "jax_default_prng_impl", "jax_threefry_partitionable",
                 "jax_default_matmul_precision", "jax_numpy_rank_promotion", "jax_use_shardy_partitioner")


class UnpinnedError(TypeError):
    """An object whose value :func:`fingerprint` cannot determine (a program that uses it is not stored)."""


# ------------------------------------------------------------------------------------------------ keying
@functools.cache
def package_source_hash(package: str) -> str | None:
    """SHA-256 of every ``.py`` file under a top-level package (relative paths and contents), or None when
    the package has no source folder (a built-in or a namespace without files: then nothing is stored)."""
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        origin = getattr(spec, "origin", None) if spec else None
        if origin and origin.endswith(".py"):  # a single-module package
            return hashlib.sha256(Path(origin).read_bytes()).hexdigest()
        return None
    h = hashlib.sha256()
    for root in sorted(spec.submodule_search_locations):
        base = Path(root)
        for f in sorted(base.rglob("*.py")):
            h.update(str(f.relative_to(base)).encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def _fp_function(fn: Any, seen: set[int], packages: set[str]) -> Any:
    mod = getattr(fn, "__module__", None) or ""
    qual = getattr(fn, "__qualname__", None) or getattr(fn, "__name__", None)
    if not mod or not qual or mod == "__main__":
        raise UnpinnedError(f"function {fn!r} has no importable module (defined in __main__ or generated)")
    if not mod.startswith(("jax", "numpy", "builtins", "math", "operator", "functools")):
        packages.add(mod.split(".")[0])
    out: list[Any] = ["fn", mod, qual]
    code = getattr(fn, "__code__", None)
    if code is not None:
        # the source file pins the code; closures and defaults are values made at run time
        out.append(code.co_firstlineno)
        out.append([_fp(c.cell_contents, seen, packages) for c in (fn.__closure__ or ())])
        out.append(_fp(fn.__defaults__, seen, packages))
        out.append(_fp(fn.__kwdefaults__, seen, packages))
    return out


def _fp(x: Any, seen: set[int], packages: set[str]) -> Any:
    """A JSON-able value that is equal for equal programs (see :func:`fingerprint`)."""
    if x is None or isinstance(x, (bool, str)):
        return x
    if isinstance(x, (int, float)) and not isinstance(x, enum.Enum):
        return [type(x).__name__, repr(x)]
    if isinstance(x, enum.Enum):
        return ["enum", type(x).__module__, type(x).__qualname__, x.name]
    if isinstance(x, bytes):
        return ["bytes", hashlib.sha256(x).hexdigest()]
    if isinstance(x, np.generic):
        return ["np", x.dtype.str, repr(x.item())]
    if isinstance(x, np.ndarray) or type(x).__module__.startswith(("jax", "jaxlib")) and hasattr(x, "dtype") \
            and hasattr(x, "shape") and not isinstance(x, type):
        try:
            a = np.asarray(x)
        except Exception as exc:  # noqa: BLE001  (a tracer or a key array: no value to pin)
            raise UnpinnedError(f"array {type(x).__name__} has no host value ({exc})") from exc
        digest = hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()
        return ["array", a.dtype.str, list(a.shape), digest]
    if id(x) in seen:
        return ["cycle"]
    seen = seen | {id(x)}
    if isinstance(x, (tuple, list)):
        return [type(x).__name__] + [_fp(v, seen, packages) for v in x]
    if isinstance(x, (frozenset, set)):
        return ["set"] + sorted(json.dumps(_fp(v, seen, packages)) for v in x)
    if isinstance(x, dict):
        return ["dict"] + sorted([json.dumps(_fp(k, seen, packages)), _fp(v, seen, packages)]
                                 for k, v in x.items())
    if isinstance(x, functools.partial):
        return ["partial", _fp(x.func, seen, packages), _fp(x.args, seen, packages),
                _fp(x.keywords, seen, packages)]
    if isinstance(x, types.MethodType):
        return ["method", _fp(x.__self__, seen, packages), _fp_function(x.__func__, seen, packages)]
    if isinstance(x, (types.FunctionType, types.BuiltinFunctionType)):
        return _fp_function(x, seen, packages)
    if isinstance(x, type):
        return ["type", x.__module__, x.__qualname__]
    import jax

    if isinstance(x, jax.tree_util.PyTreeDef):
        return ["treedef", str(x)]
    if dataclasses.is_dataclass(x):
        packages.add(type(x).__module__.split(".")[0])
        return ["dc", type(x).__module__, type(x).__qualname__] + [
            [f.name, _fp(getattr(x, f.name), seen, packages)] for f in dataclasses.fields(x)]
    if callable(x) and hasattr(x, "__wrapped__") and type(x).__module__.split(".")[0] in ("jax", "jaxlib"):
        return ["wrapped", _fp(x.__wrapped__, seen, packages)]  # a jitted function: what it wraps
    if hasattr(x, "_fields") and isinstance(x, tuple):  # pragma: no cover (namedtuples are tuples above)
        return ["nt", type(x).__qualname__] + [_fp(v, seen, packages) for v in x]
    raise UnpinnedError(f"cannot pin down a {type(x).__module__}.{type(x).__qualname__} value")


def fingerprint(x: Any) -> tuple[Any, frozenset[str]]:
    """(a JSON-able fingerprint of ``x``, the top-level packages its functions and classes come from).

    Values are taken by content (numbers, strings, arrays by their bytes, dataclasses field by field,
    functions by module, name, closure cells and defaults: their code is pinned by the source hash of their
    package, :func:`package_source_hash`). Raises :class:`UnpinnedError` for anything else."""
    packages: set[str] = set()
    return _fp(x, set(), packages), frozenset(packages)


_NO_DEFAULT = object()


@functools.cache
def _source_defaults(path: str) -> dict[str, Any]:
    """The top-level ``UPPER_CASE = value`` assignments of a module's source whose value is a literal (or
    ``frozenset``/``set``/``tuple`` of one): name -> value; others map to a marker (not a switch)."""
    import ast

    out: dict[str, Any] = {}
    try:
        tree = ast.parse(Path(path).read_text())
    except (OSError, SyntaxError, ValueError):
        return out
    for node in tree.body:
        target = node.targets[0] if isinstance(node, ast.Assign) and len(node.targets) == 1 else (
            node.target if isinstance(node, ast.AnnAssign) else None)
        if not isinstance(target, ast.Name) or not target.id.isupper() or node.value is None:
            continue
        value: Any = _NO_DEFAULT
        try:
            value = ast.literal_eval(node.value)
        except ValueError:
            v = node.value
            make = {"frozenset": frozenset, "set": set, "tuple": tuple}
            if isinstance(v, ast.Call) and isinstance(v.func, ast.Name) and v.func.id in make \
                    and not v.keywords and len(v.args) <= 1:
                with contextlib.suppress(ValueError):
                    value = make[v.func.id](*(ast.literal_eval(a) for a in v.args))
        out[target.id] = value
    return out


def _switches(packages: frozenset[str]) -> list[Any]:
    """The module-level ``UPPER_CASE`` settings (numbers, strings, flags, frozensets, tuples) that a loaded
    module of ``packages`` assigns in its own source as a literal and that differ from it now. Some are read
    when a program is traced, so a changed one must not serve the old program; an unchanged one is pinned by
    the source hash, and taking only the changed ones keeps the key the same whichever modules a process
    happened to import."""
    out = []
    for name in sorted(m for m in list(sys.modules) if m.split(".")[0] in packages):
        mod = sys.modules.get(name)
        path = getattr(mod, "__file__", None)
        if mod is None or not path or not path.endswith(".py"):
            continue
        defaults = _source_defaults(path)
        for k, v in sorted(vars(mod).items()):
            if not k.isupper() or not isinstance(v, (bool, int, float, str, frozenset, tuple, type(None))):
                continue
            d = defaults.get(k, _NO_DEFAULT)
            if d is _NO_DEFAULT or (type(d) is type(v) and d == v):
                continue  # imported, computed (a constant) or as in the source
            try:
                out.append([name, k, _fp(v, set(), set())])
            except UnpinnedError:
                continue
    return out


def artifact_key(name: str, program_key: Any, args: Any, donate: tuple[int, ...]) -> str:
    """The SHA-256 an artifact of program ``name`` (keyed ``program_key`` in :mod:`urwpg_jax.programs`) for
    these arguments is stored under. Raises :class:`UnpinnedError` where something cannot be pinned down."""
    import jax
    import jaxlib

    fp, packages = fingerprint(program_key)
    packages = frozenset(packages | {"urwpg_jax"})
    sources = {}
    for pkg in sorted(packages):
        h = package_source_hash(pkg)
        if h is None:
            raise UnpinnedError(f"package {pkg!r} has no source files to hash")
        sources[pkg] = h
    leaves, tree = jax.tree_util.tree_flatten(args)
    avals = [[str(jax.typeof(a)), str(getattr(a, "sharding", None))] for a in leaves]
    settings = {k: str(getattr(jax.config, k, None)) for k in _JAX_SETTINGS}
    env = {k: v for k, v in sorted(os.environ.items()) if k in _TRACE_ENV}
    devices = [str(d.device_kind) for d in jax.devices()]
    blob = json.dumps([FORMAT, jax.__version__, jaxlib.__version__, jax.default_backend(), devices, env,
                       settings, sources, _switches(packages), name, fp, str(tree), avals, list(donate)],
                      sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()


# ------------------------------------------------------------------------------------------------ storing
def _folder() -> Path | None:
    """``<compile cache folder>/exported`` while the persistent cache is on (:mod:`urwpg_jax.compile_cache`),
    else None (nothing is stored or loaded: tests and ``urwpg bench`` trace every program)."""
    import jax

    base = jax.config.jax_compilation_cache_dir
    return None if not base else Path(base) / "exported"


STORE = True  # store and load artifacts whenever the persistent cache is on


def enabled() -> bool:
    """Whether programs are stored and loaded now (:data:`STORE`, the persistent cache on, and
    ``flatbuffers``, which ``jax.export`` serializes with, installed)."""
    return STORE and _folder() is not None and why_off() is None


@functools.cache
def why_off() -> str | None:
    """Why stored programs cannot be used in this environment, or None."""
    if importlib.util.find_spec("flatbuffers") is None:
        return "the flatbuffers package is not installed (pip install flatbuffers): every program is traced"
    return None


def note_stored(family: str, shard: int) -> None:
    """Record that a program of ``family`` (:func:`artifact_key` of its key without the shard size) is
    stored at shard size ``shard`` (a hint for :func:`stored_shards`; each artifact is still checked)."""
    folder = _folder()
    if folder is None:
        return
    path = folder / f"shards-{family}.json"
    try:
        have = set(stored_shards(family)) | {int(shard)}
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(json.dumps(sorted(have)))
        os.replace(tmp, path)
    except OSError:
        pass  # a hint only


def stored_shards(family: str) -> list[int]:
    """The shard sizes :func:`note_stored` recorded for ``family`` (empty when off or unreadable)."""
    folder = _folder()
    if folder is None:
        return []
    try:
        got = json.loads((folder / f"shards-{family}.json").read_text())
        return [int(x) for x in got]
    except (OSError, ValueError, TypeError):
        return []


def load(key: str, label: str) -> Any | None:
    """The stored ``jax.export.Exported`` for ``key``, or None (absent; or stale/corrupt, with a warning:
    the caller traces the program and stores it again)."""
    folder = _folder()
    if folder is None:
        return None
    path = folder / f"{key}.bin"
    if not path.exists():
        return None
    from jax import export

    try:
        raw = path.read_bytes()
        if not raw.startswith(MAGIC):
            raise ValueError("not an urwpg artifact (bad header)")
        n = int.from_bytes(raw[len(MAGIC):len(MAGIC) + 4], "little")
        head = json.loads(raw[len(MAGIC) + 4:len(MAGIC) + 4 + n])
        if head.get("format") != FORMAT or head.get("key") != key:
            raise ValueError(f"stale: stored for key {str(head.get('key'))[:12]}, "
                             f"format {head.get('format')}")
        body = raw[len(MAGIC) + 4 + n:]
        if hashlib.sha256(body).hexdigest() != head.get("sha256"):
            raise ValueError("corrupt: its content does not match its checksum")
        return export.deserialize(bytearray(body))
    except Exception as exc:  # noqa: BLE001  (anything wrong with the file: trace instead, say so)
        warnings.warn(f"urwpg: the stored program {label} at {path} cannot be used ({exc}); tracing it again "
                      "and replacing the file", RuntimeWarning, stacklevel=3)
        return None


def store(key: str, exp: Any, label: str) -> Path | None:
    """Write ``exp`` (a ``jax.export.Exported``) under ``key``; returns the file, None when off or on failure
    (a warning: the program still runs, only a later process traces it again)."""
    folder = _folder()
    if folder is None:
        return None
    body = bytes(exp.serialize())
    head = json.dumps({"format": FORMAT, "key": key, "program": label,
                       "sha256": hashlib.sha256(body).hexdigest()}).encode()
    path = folder / f"{key}.bin"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_bytes(MAGIC + len(head).to_bytes(4, "little") + head + body)
        os.replace(tmp, path)  # atomic: a reader never sees half a file
    except OSError as exc:
        warnings.warn(f"urwpg: could not store the program {label} in {folder} ({exc})", RuntimeWarning,
                      stacklevel=3)
        return None
    return path


def flat_export(fn: Any, args: tuple[Any, ...], n_out: int) -> tuple[Any, Any]:
    """(the ``Exported`` of ``fn`` taking and returning flat lists of arrays, the arguments' treedef).

    ``fn``'s outputs must have the structure of its first ``n_out`` arguments (checked: ValueError)."""
    import jax
    from jax import export

    leaves, tree = jax.tree_util.tree_flatten(args)

    def flat(*xs: Any) -> Any:
        out = fn(*jax.tree_util.tree_unflatten(tree, list(xs)))
        out_leaves, out_tree = jax.tree_util.tree_flatten(out)
        want = jax.tree_util.tree_structure(tuple(args[:n_out]))
        if out_tree != want:
            raise ValueError(f"outputs {out_tree} differ from the first {n_out} arguments' structure {want}")
        return out_leaves

    return export.export(jax.jit(flat))(*leaves), tree


def caller(exp: Any, args: tuple[Any, ...], n_out: int, donate: tuple[int, ...]) -> Callable[..., Any]:
    """A jitted function of the original arguments that calls the flat ``exp`` (see :func:`flat_export`),
    donating the leaves of the ``donate`` arguments."""
    import jax

    leaves, tree = jax.tree_util.tree_flatten(args)
    out_tree = jax.tree_util.tree_structure(tuple(args[:n_out]))
    counts = [len(jax.tree_util.tree_leaves(a)) for a in args]
    starts = np.cumsum([0] + counts)
    donated = tuple(int(i) for d in donate for i in range(starts[d], starts[d + 1]))
    call = jax.jit(lambda *xs: exp.call(*xs), donate_argnums=donated)

    def run(*a: Any) -> Any:
        return jax.tree_util.tree_unflatten(out_tree, call(*jax.tree_util.tree_leaves(a)))

    run.lower = lambda *a: _Lowered(call.lower(*jax.tree_util.tree_leaves(a)), out_tree)  # type: ignore
    del leaves, tree
    return run


@dataclasses.dataclass
class _Lowered:
    lowered: Any
    out_tree: Any

    def compile(self) -> Loaded:
        return Loaded(self.lowered.compile(), self.out_tree)


class Loaded:
    """A compiled stored program called with the original (pytree) arguments; other attributes are the
    executable's (``memory_analysis`` ...)."""

    def __init__(self, exe: Any, out_tree: Any) -> None:
        self.executable, self._out_tree = exe, out_tree

    def __call__(self, *a: Any) -> Any:
        import jax

        return jax.tree_util.tree_unflatten(self._out_tree, self.executable(*jax.tree_util.tree_leaves(a)))

    def __getattr__(self, name: str) -> Any:
        return getattr(self.executable, name)
