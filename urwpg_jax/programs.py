"""Closed-loop rollouts from separately compiled programs, so a mission compiles its physics once.

A rollout of B matches runs as a host loop over cycles of four kinds of jitted program, each compiled once
per (mission, shard size, devices) and reused by every strategy pair and every match length:

* ``init``: the kick-off states and the per-match key streams;
* ``physics``: one server cycle of the whole shard (:func:`urwpg_jax.engine.step_batch`), the scoring-event
  table and the progress sum updated in place;
* ``policy``: one strategy's decisions for the slots it plays (its own program per policy, so a new
  opponent compiles only its policy), merged into the decisions in force where the match plays it;
* ``finish``: scores, winner, measure, fouls and the mean progress from the last state.

The match length is the number of loop iterations, so it is no part of any program. The batch is cut into
shards whose sizes come from one fixed :data:`LADDER` (:func:`plan_shards`; several shards of mixed sizes
where that is cheaper, so a new batch size reuses the programs of the sizes already built or stored), the
last padded with matches that start finished (an absorbing no-op for the engine, gated out of the
collision narrow phase, though the policies still run on them) and dropped from the results. Every match
keeps its own keys, so the results are those of the one-program scan (:func:`urwpg_jax.rollout._run_batch`),
bit for bit (``tests/test_programs.py``).

Why a host loop: a program compiled for (strategy pair, B, T) as one scan paid the whole collision pass's
compile (most of it) for every new pair, batch and length. Each cycle here costs one dispatch per program
(tens of microseconds) against milliseconds of work at the batch sizes search plays.

The physics and policy programs run their body inside a while loop of one trip (:func:`_one_trip`): XLA's
CPU runtime then runs the body's many small ops as loop kernels rather than one thunk per op, which is where
the host loop lost about 7 % of CPU per fish-step to the one-program scan (benchmarks/README.md).

Every compile is recorded in :data:`COMPILE_LOG` (program, seconds, CPU seconds, where it came from),
which ``urwpg bench``, ``urwpg tournament``, ``urwpg tune`` and ``urwpg train`` report. While the
persistent compile cache is on, the physics and policy programs are stored traced (:mod:`urwpg_jax.exported`)
and a later process loads them instead of tracing them.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import time
from collections.abc import Iterator, Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from . import engine, exported
from .match_state import MatchState
from .observe import observe
from .policy import Policy
from .state import I32

MAX_SHARD_PER_DEVICE = 2048  # fish-steps per CPU-second stop growing around here (benchmarks/README.md)

# One entry per compiled program: {"program", "seconds", "mission", "shard", "devices"} (see compile_log()).
COMPILE_LOG: list[dict[str, Any]] = []


def compile_log(since: int = 0) -> list[dict[str, Any]]:
    """The compiles recorded after the first ``since`` (``len(COMPILE_LOG)`` taken before some work)."""
    return [dict(r) for r in COMPILE_LOG[since:]]


def compile_summary(records: Sequence[dict[str, Any]], field: str = "seconds") -> dict[str, float]:
    """Seconds (``field``: wall ``seconds`` or process ``cpu_seconds``) by program name (summed over shard
    sizes) and ``total``."""
    out: dict[str, float] = {}
    for r in records:
        out[r["program"]] = out.get(r["program"], 0.0) + float(r.get(field, 0.0))
    out["total"] = float(sum(float(r.get(field, 0.0)) for r in records))
    return out


def compile_origins(records: Sequence[dict[str, Any]]) -> str:
    """Where the compiled programs came from, for a log line: e.g. ``physics@64 exported + xla cache,
    policy:striker@64 traced+stored``, CPU seconds in total (:meth:`_Program._build`); '' for none."""
    parts = []
    for r in records:
        how = r.get("source", "traced") + (" + xla cache" if r.get("xla_cache") == "hit" else "")
        parts.append(f"{r['program']}@{r['shard']} {how}")
    if not parts:
        return ""
    cpu = sum(float(r.get("cpu_seconds", 0.0)) for r in records)
    return f"{', '.join(parts)}; {cpu:.1f} CPU-s"


def shard_plan(batch: int, devices: int) -> tuple[int, int]:
    """(matches per shard, shards) for ``batch`` matches on ``devices`` devices: per device the next power of
    two at or above the device's share, at most :data:`MAX_SHARD_PER_DEVICE` (then several shards)."""
    per_dev = -(-int(batch) // int(devices))
    size = 1
    while size < per_dev and size < MAX_SHARD_PER_DEVICE:
        size *= 2
    shard = size * int(devices)
    return shard, -(-int(batch) // shard)


# Run the cycles of a rollout as one fused ``loop`` program per (mission, policies, shard size) instead of the
# host loop over the physics and policy programs (see run()). Off: measured no faster than the host loop
# (``urwpg bench --fused``, benchmarks/README.md), and it compiles the whole collision pass per strategy set.
FUSED = False

# Match-cycles worth playing to skip a compile: about 40 CPU-s at 256 matches per device (87 k fish-steps per
# CPU-s, 3v3), the CPU time of a physics compile (36-47 CPU-s, round 7) and less than its wall time
PAD_BUDGET = 600_000


def choose_shard(batch: int, devices: int, compiled: Sequence[int] = (), cycles: int = 0) -> tuple[int, int]:
    """(matches per shard, shards) to play ``batch`` matches of ``cycles`` cycles with: the largest shard size
    already ``compiled`` that is at least a quarter of :func:`shard_plan`'s fresh size (smaller shards run
    slower per match) and either pads the batch to at most twice the fresh size's total or adds at most
    :data:`PAD_BUDGET` padding match-cycles (padding matches start finished, so they skip the collision
    narrow phase, but the policies run on them); else :func:`shard_plan`. Why: a new shard size compiles the
    physics and the policies again."""
    shard, n = shard_plan(batch, devices)
    for c in sorted(set(compiled), reverse=True):
        m = -(-int(batch) // c)
        if 4 * c >= shard and (m * c <= 2 * shard * n or 0 < cycles * (m * c - batch) <= PAD_BUDGET):
            return c, m
    return shard, n


# The shard sizes per device a rollout plays on by default (plan_shards): a fixed ladder, so that any batch
# size runs on programs of a few sizes (several shards of mixed sizes per cycle where it needs them) and a
# new batch size compiles nothing once its rungs are built, in this process or (stored, see exported) any
# later one. Ratio 8 up to 256, then 2: a batch of a power of two per device above 256 plays as one shard,
# since CPU per match keeps falling up to 2048 per device (MAX_SHARD_PER_DEVICE).
LADDER = (4, 32, 256, 512, 1024, 2048)
# CPU per match-cycle at each rung relative to 256 per device, striker vs striker, 2 devices. 4 and 32:
# 7.5 k and 26.7 k against 86.6 k fish-steps per CPU-s (3 rounds interleaved, loaded VM). 512: 0.72, the
# lead's quiet runs at B = 1024 (one shard of 1024: 164-181 k fish-steps/s; two of 512: 107-139 k, the same
# cores busy). 2048: 0.53, 512's cost times the quiet B = 1024 -> 4096 gain of round 3 (186 k -> 252 k).
# 1024 interpolated, not measured. benchmarks/README.md, round 7.
RUNG_COST = {4: 11.0, 32: 3.0, 256: 1.0, 512: 0.72, 1024: 0.62, 2048: 0.53}


def _covers(batch: int, rungs: Sequence[int]) -> list[list[int]]:
    """Candidate layouts of ``batch`` on ``rungs`` (shard totals): from the largest rung down, k or k + 1
    shards of each (k = what fits), the rest left to the smaller rungs; at the smallest, enough for all."""
    rungs = sorted(set(rungs), reverse=True)
    out: list[list[int]] = []

    def go(rest: int, i: int, acc: list[int]) -> None:
        if rest <= 0:
            out.append(acc)
            return
        r = rungs[i]
        if i == len(rungs) - 1:
            out.append(acc + [r] * -(-rest // r))
            return
        k = rest // r
        go(rest - k * r, i + 1, acc + [r] * k)
        go(0, i + 1, acc + [r] * (k + 1))

    go(int(batch), 0, [])
    return out


def plan_shards(batch: int, devices: int, available: Sequence[int] = (), cycles: int = 0) -> list[int]:
    """The shard sizes (totals over ``devices``) to play ``batch`` matches of ``cycles`` cycles on, from the
    :data:`LADDER`: the layout of least estimated cost, where playing costs each shard's size (padding
    included) times its :data:`RUNG_COST` per cycle and each rung not ``available`` (built in this process
    or stored on disk) costs :data:`PAD_BUDGET` match-cycles (a compile). ``cycles`` 0 (unknown): the layout
    of least play cost that uses only available rungs, where it costs at most twice the best layout's, else
    the best layout. Sizes come largest first."""
    rungs = [r * int(devices) for r in LADDER]
    have = {int(a) for a in available} & set(rungs)
    w = {r * int(devices): RUNG_COST.get(r, 1.0) for r in LADDER}

    def play(lay: list[int]) -> float:
        return sum(x * w[x] for x in lay)

    cands = [lay for n in range(1, 1 << len(rungs)) for lay in
             _covers(batch, [r for j, r in enumerate(rungs) if n >> j & 1])]
    best = min(cands, key=lambda lay: (play(lay), len(lay)))
    if cycles > 0:
        def cost(lay: list[int]) -> float:
            return cycles * play(lay) + PAD_BUDGET * len(set(lay) - have)

        return min(cands, key=lambda lay: (cost(lay), len(lay)))
    ok = [lay for lay in cands if set(lay) <= have and play(lay) <= 2 * play(best)]
    return min(ok, key=lambda lay: (play(lay), len(lay))) if ok else best


# ------------------------------------------------------------------------------------------------ programs
class _Program:
    """A jitted function compiled ahead of time once per argument signature (shapes, dtypes, shardings), its
    compile timed and logged in :data:`COMPILE_LOG`; ``compile(*args)`` returns the executable, calling runs
    it. On several devices tracing, lowering and compiling happen under :func:`_gspmd` (except for stored
programs, see :meth:`_build`). Serves the programs
    here and the one-program scan of :mod:`urwpg_jax.rollout` (``name`` ``rollout``, ``shard`` None: the
    leading axis of the first argument, logged per compile).

    ``key`` and ``n_out`` (its outputs have the structure of its first ``n_out`` arguments; None: not
    storable) let a program be stored traced (:mod:`urwpg_jax.exported`) while the persistent cache is on: a
    later process then loads it instead of tracing it. Each compile's record says where it came from
    (``source``: ``traced``, ``traced+stored``, ``exported``) and whether XLA's executable came from the
    persistent cache (``xla_cache``: ``hit`` / ``miss`` / ``off``), with its process CPU seconds."""

    def __init__(self, name: str, fn: Any, mission: Any, shard: int | None, devices: int, key: Any = None,
                 n_out: int | None = None, donate: tuple[int, ...] = ()) -> None:
        self.name, self._fn, self.shard, self.devices = name, fn, shard, devices
        self.mission, self.mission_name = mission, mission.name
        self.key, self.n_out, self.donate = key, n_out, donate
        self._compiled: dict[Any, Any] = {}

    def _build(self, args: tuple[Any, ...]) -> tuple[Any, str, str | None]:
        """(the executable, where it came from, why it was not stored or None)."""
        def traced() -> Any:
            with _gspmd() if self.devices > 1 else contextlib.nullcontext():
                return self._fn.lower(*args).compile()

        if self.n_out is None or not exported.enabled():
            return traced(), "traced", exported.why_off() if self.n_out is not None and exported.STORE \
                and exported._folder() is not None else None
        label = f"{self.name} ({self.mission_name}, shard {self.shard}, {self.devices} device(s))"
        try:
            key = exported.artifact_key(self.name, self.key, args, self.donate)
        except exported.UnpinnedError as exc:
            return traced(), "traced", str(exc)
        # A stored program is exported, called and compiled with JAX's default partitioner (Shardy): the call
        # of an exported program does not lower under GSPMD (_gspmd); the results are the same (tested).
        exp = exported.load(key, label)
        source = "exported"
        if exp is None:
            exp, _ = exported.flat_export(self._fn, args, self.n_out)
            source = "traced+stored" if exported.store(key, exp, label) else "traced"
            family = _family(self.key)
            if source == "traced+stored" and family is not None and self.shard is not None:
                exported.note_stored(family, self.shard)
        # the same call in the process that traced it as in the later ones: XLA's cache key is the same
        return exported.caller(exp, args, self.n_out, self.donate).lower(*args).compile(), source, None

    def compile(self, *args: Any) -> Any:
        leaves, tree = jax.tree_util.tree_flatten(args)
        key = (tree, tuple((jax.typeof(a), getattr(a, "sharding", None)) for a in leaves))
        hit = self._compiled.get(key)
        if hit is None:
            t0, c0, h0 = time.perf_counter(), time.process_time(), dict(_XLA_CACHE)
            hit, source, why = self._build(args)
            shard = self.shard if self.shard is not None else (int(leaves[0].shape[0]) if leaves else 0)
            rec = {"program": self.name, "seconds": time.perf_counter() - t0,
                   "cpu_seconds": time.process_time() - c0, "source": source,
                   "xla_cache": _xla_cache_use(h0), "mission": self.mission_name, "shard": shard,
                   "devices": self.devices}
            if why:
                rec["not_stored"] = why
            COMPILE_LOG.append(rec)
            self._compiled[key] = hit
        return hit

    def __call__(self, *args: Any) -> Any:
        return self.compile(*args)(*args)


# Persistent-cache events counted while a program compiles (jax.monitoring; see _xla_cache_use)
_XLA_CACHE: dict[str, int] = {"hits": 0, "misses": 0}


def _count_cache_event(event: str, **_: Any) -> None:
    if event == "/jax/compilation_cache/cache_hits":
        _XLA_CACHE["hits"] += 1
    elif event == "/jax/compilation_cache/cache_misses":
        _XLA_CACHE["misses"] += 1


jax.monitoring.register_event_listener(_count_cache_event)


def _xla_cache_use(before: dict[str, int]) -> str:
    """``hit``: XLA's executable read from the persistent cache; ``miss``: compiled (then stored); ``off``."""
    if _XLA_CACHE["hits"] > before["hits"]:
        return "hit"
    return "miss" if _XLA_CACHE["misses"] > before["misses"] else "off"


@contextlib.contextmanager
def _gspmd() -> Iterator[None]:
    """Partition with GSPMD instead of Shardy, with XLA's C++ warnings muted, for the duration.

    Why: the rollout's shard_map body is all manual (each device plays its own matches), so partitioning has
    nothing to decide, yet Shardy's import/export of the whole module took 2.3 s of a 21 s compile (GSPMD:
    0.3 s; results identical, tested). GSPMD logs a deprecation warning at each propagation, hence the mute.
    Without the (private) switch in some JAX version this does nothing: Shardy, slower, same results.
    """
    try:
        from jax._src import config as jax_config
        from jax._src.lib import utils as jax_utils
        switch = jax_config.use_shardy_partitioner
        mute = jax_utils.absl_set_min_log_level
    except (ImportError, AttributeError):
        yield
        return
    mute(2)  # errors only
    try:
        with switch(False):
            yield
    finally:
        mute(int(os.environ.get("TF_CPP_MIN_LOG_LEVEL", "1")))



def _same_structure(a: Any, b: Any) -> bool:
    la, ta = jax.tree_util.tree_flatten(a)
    lb, tb = jax.tree_util.tree_flatten(b)
    return ta == tb and all(jnp.shape(x) == jnp.shape(y) and jnp.result_type(x) == jnp.result_type(y)
                            for x, y in zip(la, lb, strict=True))



_PROGRAMS: dict[Any, _Program] = {}
_MESHES: dict[int, Any] = {}
_TWINS: dict[Any, Any] = {}


def _value_key(x: Any) -> Any:
    """A hashable stand-in for a mission field: the value where it hashes, else its pytree structure and
    leaf bytes (``Params`` holds its tables as arrays), else its identity."""
    try:
        hash(x)
        return x
    except TypeError:
        pass
    try:
        leaves, tree = jax.tree_util.tree_flatten(x)
        return (tree, tuple((np.asarray(a).dtype.str, np.shape(a), np.asarray(a).tobytes()) for a in leaves))
    except Exception:  # noqa: BLE001  (anything else: no sharing)
        return ("id", id(x))


def physics_twin(mission: Any, keep_length: bool = False) -> Any:
    """The mission that keys the physics and policy programs: equal missions (by field values) that differ
    only in ``total_seconds`` share one. The engine's step reads the match length from the state
    (``remaining_cycles``, ``total_seconds``), never from the mission, so the programs serve every length;
    ``init`` and ``finish`` (the measure's time bonus) are keyed with the length (``keep_length``)."""
    key = (type(mission), keep_length and mission.total_seconds) + tuple(
        (f.name, _value_key(getattr(mission, f.name))) for f in dataclasses.fields(mission)
        if f.name != "total_seconds")
    twin = _TWINS.get(key)
    if twin is None:
        twin = _TWINS[key] = mission
    return twin


def _mesh(devices: int) -> Any:
    if devices not in _MESHES:
        from jax.sharding import Mesh

        _MESHES[devices] = Mesh(np.array(jax.local_devices()[:devices]), ("batch",))
    return _MESHES[devices]


def _spec(batched: bool | tuple[bool, ...]) -> Any:
    """The shard_map spec of an argument (a tuple of flags: one spec per element, e.g. per-slot params)."""
    from jax.sharding import PartitionSpec as P

    if isinstance(batched, tuple):
        return tuple(_spec(b) for b in batched)
    return P("batch") if batched else P()


def _program(key: Any, name: str, fn: Any, mission: Any, shard: int, devices: int,
             in_batched: tuple[bool | tuple[bool, ...], ...], donate: tuple[int, ...] = (),
             n_out: int | None = None) -> _Program:
    """The cached program for ``key``: ``fn`` jitted, under ``shard_map`` over ``devices`` devices when more
    than one (arguments split on their leading axis where ``in_batched``, else replicated; outputs split)."""
    hit = _PROGRAMS.get(key)
    if hit is None:
        if devices == 1:
            jitted = jax.jit(fn, donate_argnums=donate)
        else:
            from jax.sharding import PartitionSpec as P

            specs = tuple(_spec(b) for b in in_batched)
            # check_vma=False: the loops start from replicated constants that become per-match values
            jitted = jax.jit(jax.shard_map(fn, mesh=_mesh(devices), in_specs=specs, out_specs=P("batch"),
                                           check_vma=False), donate_argnums=donate)
        hit = _PROGRAMS[key] = _Program(name, jitted, mission, shard, devices, key, n_out, donate)
    return hit


def _init_program(mission: Any, shard: int, devices: int) -> _Program:
    f, nt = mission.fish_per_team, mission.num_teams

    def init(keys: jax.Array, pad: jax.Array) -> Any:
        split3 = jax.vmap(lambda k: jax.random.split(k, 3))(keys)
        state0 = jax.vmap(mission.init)(split3[:, 0])
        state0 = state0.replace(done=state0.done | pad)  # padding: finished from the start
        b = keys.shape[0]
        rest = jnp.tile(jnp.array([0, 7], I32), (b, nt, f, 1))
        return state0, split3[:, 1], split3[:, 2], rest, jnp.zeros((b,), I32)

    return _program(("init", mission, shard, devices), "init", init, mission, shard, devices, (True, True))


def _physics_fn(mission: Any, capacity: int) -> Any:
    """One server cycle of a shard (the body of the ``physics`` program and of the fused ``loop``)."""
    nt = mission.num_teams

    def physics(state: MatchState, d: jax.Array, k_run: jax.Array, t: jax.Array, goal_cycles: jax.Array,
                goal_slots: jax.Array, n_goals: jax.Array, acc: jax.Array) -> Any:
        # the cycle's key: split(k_run, T)[t], which is fold_in(k_run, t) for any T (threefry, partitionable)
        k = jax.vmap(jax.random.fold_in)(k_run, t)
        kk = jax.vmap(jax.random.split)(k)
        new = engine.step_batch(mission, kk[:, 0], state, d)
        # scoring events in (cycle, slot) order, as rollout._goal_table orders them
        rows = jnp.arange(goal_cycles.shape[0])
        for s in range(nt):
            rose = new.scores[:, s] > state.scores[:, s]
            at = jnp.where(rose, n_goals, capacity)  # past the end: dropped
            goal_cycles = goal_cycles.at[rows, at].set(t + 1, mode="drop")
            goal_slots = goal_slots.at[rows, at].set(jnp.int32(s), mode="drop")
            n_goals = n_goals + rose.astype(I32)
        acc = acc + jax.vmap(mission.progress)(new)
        return new, kk[:, 1], t + 1, goal_cycles, goal_slots, n_goals, acc

    return physics


def _one_trip(fn: Any, n_carried: int) -> Any:
    """``fn`` run inside a while loop whose trip count is an argument (always 1): the same arithmetic, but
    XLA's CPU runtime runs a while body's small ops as compiled loop kernels instead of one thunk per op at
    the top level (``xla_cpu_small_while_loop_byte_threshold``, ``_xla_setup``). ``fn``'s first
    ``n_carried`` arguments are its outputs, in order; the others stay. Measured: the physics step per call
    costs about 10 % less CPU this way (benchmarks/README.md)."""

    def wrapped(*args: Any) -> Any:
        *args, trips = args
        fixed = args[n_carried:]

        def body(_: Any, c: tuple[Any, ...]) -> tuple[Any, ...]:
            return fn(*c, *fixed)

        return jax.lax.fori_loop(0, trips, body, tuple(args[:n_carried]))

    return wrapped


# Wrap each physics call in a one-trip while loop (_one_trip); the trip count is an argument, so XLA keeps it.
ONE_TRIP = True
ONE_TRIP_POLICY = True  # the same for each policy program


def _physics_program(mission: Any, shard: int, devices: int, capacity: int) -> _Program:
    # the state and the bookkeeping are updated in place (donated); the decisions stay for the policies
    physics = _physics_fn(mission, capacity)
    if not ONE_TRIP:
        return _program(_physics_key(mission, shard, devices, capacity), "physics", physics, mission, shard,
                        devices, (True,) * 8, donate=(0, 3, 4, 5, 6, 7))

    def carried(state: MatchState, k_dec: jax.Array, t: jax.Array, goal_cycles: jax.Array,
                goal_slots: jax.Array, n_goals: jax.Array, acc: jax.Array, d: jax.Array, k_run: jax.Array
                ) -> Any:
        return physics(state, d, k_run, t, goal_cycles, goal_slots, n_goals, acc)

    # arguments (state, k_dec, t, goal_cycles, goal_slots, n_goals, acc, d, k_run, trips); k_dec in: any key
    return _program(_physics_key(mission, shard, devices, capacity), "physics",
                    _one_trip(carried, 7), mission, shard, devices, (True,) * 9 + (False,),
                    donate=(0, 2, 3, 4, 5, 6), n_out=7)


def _finish_program(mission: Any, shard: int, devices: int) -> _Program:
    nt = mission.num_teams

    def finish(final: MatchState, t: jax.Array, acc: jax.Array) -> Any:
        b = t.shape[0]
        winner = jax.vmap(mission.winner)(final).astype(I32)
        fouls = getattr(final.rules, "fouls", None)
        fouls = jnp.zeros((b, nt), I32) if fouls is None else fouls
        measure = jax.vmap(mission.measure)(final)
        return winner, fouls, measure, acc / t.astype(jnp.float32)[:, None]

    return _program(("finish", mission, shard, devices), "finish", finish, mission, shard, devices,
                    (True, True, True))


@dataclasses.dataclass(frozen=True)
class _Group:
    """One policy's part of a rollout: the slots it plays (both through one vmapped instance when ``shared``),
    each slot's params (batched: a leading B axis) and which matches it decides for in each slot."""

    policy: Policy
    slots: tuple[int, ...]
    params: tuple[Any, ...]
    batched: tuple[bool, ...]
    use: np.ndarray | None  # (B, S) bool, None: every match in its slots

    def packed(self) -> tuple[tuple[_Layout, ...], tuple[tuple[np.ndarray, ...], ...]]:
        """Each slot's params packed (:class:`_Layout`): the layouts and the arrays."""
        out = [_Layout.of(p, 1 if bt else 0) for p, bt in zip(self.params, self.batched, strict=True)]
        return tuple(o[0] for o in out), tuple(o[1] for o in out)

    @property
    def shared(self) -> bool:
        return len(self.slots) == 2


def _policy_fn(mission: Any, g: _Group, layouts: tuple[_Layout, ...]) -> Any:
    """A group's decisions for a shard (the body of its ``policy`` program and part of the fused ``loop``)."""
    pol, slots, shared = g.policy, g.slots, g.shared
    p_axes = tuple(0 if b else None for b in g.batched)

    def one(packed: tuple[Any, ...], st: MatchState, key: jax.Array, ps: tuple[Any, ...]) -> Any:
        pp = tuple(lay.unpack(pk) for lay, pk in zip(layouts, packed, strict=True))
        keys = jax.random.split(key, 4)  # slot s: observation noise keys[2s], policy keys[2s + 1]
        info = mission.public_info(st)
        obs = [observe(mission.params, st, s, keys[2 * s], info) for s in slots]
        if shared:  # as rollout._decide: one vmapped instance for both slots
            def stack(*xs: Any) -> Any:
                return jax.tree_util.tree_map(lambda a, b: jnp.stack([a, b]), *xs)

            d, new_ps = jax.vmap(pol.decide)(stack(*pp), stack(*obs), keys[1::2], stack(*ps))
            return jnp.asarray(d).astype(I32), (jax.tree_util.tree_map(lambda x: x[0], new_ps),
                                                jax.tree_util.tree_map(lambda x: x[1], new_ps))
        d, new_ps = pol.decide(pp[0], obs[0], keys[2 * slots[0] + 1], ps[0])
        return jnp.asarray(d).astype(I32)[None], (new_ps,)

    def decide(state: MatchState, k_dec: jax.Array, d: jax.Array, use: jax.Array, pp: tuple[Any, ...],
               ps: tuple[Any, ...]) -> Any:
        b = k_dec.shape[0]
        d_new, ps_new = jax.vmap(one, in_axes=(p_axes, 0, 0, 0))(pp, state, k_dec, ps)
        take = use
        if mission.can_abort:  # a cycle that threw calls no strategy: decisions and memory stay
            ab = state.contacts.aborted
            take = take & ~ab[:, None]
            ps_new = jax.tree_util.tree_map(
                lambda o, n_: jnp.where(ab.reshape((b,) + (1,) * (o.ndim - 1)), o, n_), ps, ps_new)
        for i, s in enumerate(slots):
            d = d.at[:, s].set(jnp.where(take[:, s, None, None], d_new[:, i], d[:, s]))
        return d, ps_new

    return decide


def _policy_program(mission: Any, g: _Group, layouts: tuple[_Layout, ...], shard: int, devices: int
                    ) -> _Program:
    name = f"policy:{g.policy.name}"
    key = ("policy", mission, g.policy, g.slots, g.batched, layouts, shard, devices)
    if not ONE_TRIP_POLICY:
        return _program(key, name, _policy_fn(mission, g, layouts), mission, shard, devices,
                        (True, True, True, True, g.batched, True), donate=(2, 5))
    decide = _policy_fn(mission, g, layouts)

    def carried(d: jax.Array, ps: tuple[Any, ...], state: MatchState, k_dec: jax.Array, use: jax.Array,
                pp: tuple[Any, ...]) -> Any:
        return decide(state, k_dec, d, use, pp, ps)

    # arguments (d, ps, state, k_dec, use, pp, trips)
    return _program(key + ("one-trip",), name, _one_trip(carried, 2), mission, shard, devices,
                    (True, True, True, True, True, g.batched, False), donate=(0, 1), n_out=2)


def _loop_program(mission: Any, groups: Sequence[_Group], layouts: Sequence[tuple[_Layout, ...]], shard: int,
                  devices: int, capacity: int, observe_first: bool) -> _Program:
    """The fused design: the physics and every group's policy in one program that loops over the cycles (the
    count is an argument, so any match length runs it). Compiled once per (mission, policies, shard size):
    the whole collision pass compiles again for every new strategy pair, but the cycles run without the
    host loop's per-program dispatch and without a hand-over between the programs each cycle."""
    physics = _physics_fn(mission, capacity)
    decides = [_policy_fn(mission, g, lay) for g, lay in zip(groups, layouts, strict=True)]

    def loop(state: MatchState, d: jax.Array, k_first: jax.Array, k_run: jax.Array, t: jax.Array,
             goal_cycles: jax.Array, goal_slots: jax.Array, n_goals: jax.Array, acc: jax.Array,
             gps: tuple[Any, ...], n_cycles: jax.Array) -> Any:
        def decide_all(st: MatchState, k_dec: jax.Array, d: jax.Array, pss: tuple[Any, ...]) -> Any:
            out = []
            for dec, (use, pp), ps in zip(decides, gps, pss, strict=True):
                d, ps = dec(st, k_dec, d, use, pp, ps)
                out.append(ps)
            return d, tuple(out)

        pss = tuple(ps for _, _, ps in gps)
        gps = tuple((use, pp) for use, pp, _ in gps)
        if observe_first:
            d, pss = decide_all(state, k_first, d, pss)

        def body(_: Any, c: tuple[Any, ...]) -> tuple[Any, ...]:
            state, d, t, gc, gs, ng, acc, pss = c
            state, k_dec, t, gc, gs, ng, acc = physics(state, d, k_run, t, gc, gs, ng, acc)
            d, pss = decide_all(state, k_dec, d, pss)
            return state, d, t, gc, gs, ng, acc, pss

        c = jax.lax.fori_loop(0, n_cycles, body, (state, d, t, goal_cycles, goal_slots, n_goals, acc, pss))
        state, d, t, gc, gs, ng, acc, pss = c
        return state, d, t, gc, gs, ng, acc, pss

    name = "loop:" + "+".join(g.policy.name for g in groups)
    key = ("loop", mission, tuple((g.policy, g.slots, g.batched) for g in groups), tuple(layouts), shard,
           devices, capacity, observe_first)
    gp_batched = tuple((True, g.batched, True) for g in groups)
    return _program(key, name, loop, mission, shard, devices, (True,) * 9 + (gp_batched, False),
                    donate=(0, 1, 4, 5, 6, 7, 8))


# ------------------------------------------------------------------------------------------------ packing
@dataclasses.dataclass(frozen=True)
class _Layout:
    """How a params pytree is packed into one flat array per dtype (``lead`` leading axes kept), so that a
    policy program takes a few arguments instead of one per gain: each call costs per argument."""

    tree: Any
    leaves: tuple[tuple[str, tuple[int, ...], int, int], ...]  # (dtype, shape, offset, size) per leaf
    dtypes: tuple[str, ...]

    @staticmethod
    def of(tree: Any, lead: int) -> tuple[_Layout, tuple[np.ndarray, ...]]:
        leaves, treedef = jax.tree_util.tree_flatten(tree)
        arrs = [np.asarray(x) for x in leaves]
        dtypes = tuple(sorted({a.dtype.str for a in arrs}))
        offs = dict.fromkeys(dtypes, 0)
        spec = []
        for a in arrs:
            size = int(np.prod(a.shape[lead:], dtype=np.int64))
            spec.append((a.dtype.str, a.shape[lead:], offs[a.dtype.str], size))
            offs[a.dtype.str] += size
        packed = tuple(np.concatenate([a.reshape(a.shape[:lead] + (-1,)) for a in arrs if a.dtype.str == dt],
                                      axis=-1) for dt in dtypes)
        return _Layout(treedef, tuple(spec), dtypes), packed

    def unpack(self, packed: tuple[jax.Array, ...]) -> Any:
        """The pytree of one match (no leading axes) from its packed arrays."""
        by = dict(zip(self.dtypes, packed, strict=True))
        leaves = [by[dt][off:off + size].reshape(shape) for dt, shape, off, size in self.leaves]
        return jax.tree_util.tree_unflatten(self.tree, leaves)


# ------------------------------------------------------------------------------------------------ groups
def _members(policy: Policy, params: Any, batch: int) -> list[tuple[Policy, Any, np.ndarray | None]]:
    """A slot's (member policy, its params, which matches play it or None for all) entries: a multi-policy
    (``Policy.members``, params ``(idx, (params_k, ...))``) splits into its members."""
    if policy.members is None:
        return [(policy, params, None)]
    idx, sub = params
    idx = np.broadcast_to(np.asarray(idx), (batch,))
    return [(m, sub[k], idx == k) for k, m in enumerate(policy.members)]


def _groups(mission: Any, policies: tuple[Policy, ...], params: tuple[Any, ...], batched: tuple[bool, ...],
            batch: int) -> list[_Group]:
    """The policy programs a rollout runs each cycle: one per distinct policy, deciding both slots in one
    vmapped instance where it plays both with params of the same structure (as :func:`rollout._decide`)."""
    nt = mission.num_teams
    by: dict[int, list[tuple[int, Policy, Any, bool, np.ndarray | None]]] = {}
    order: list[int] = []
    for s in range(nt):
        for pol, pp, mask in _members(policies[s], params[s], batch):
            if id(pol) not in by:
                by[id(pol)] = []
                order.append(id(pol))
            by[id(pol)].append((s, pol, pp, batched[s], mask))
    out = []
    for pid in order:
        entries = by[pid]
        pol = entries[0][1]

        def use_of(chosen: list[Any]) -> np.ndarray | None:
            if all(e[4] is None for e in chosen) and {e[0] for e in chosen} == set(range(nt)):
                return None
            u = np.zeros((batch, nt), bool)
            for s, _, _, _, mask in chosen:
                u[:, s] = True if mask is None else mask
            return u

        if (len(entries) == 2 and entries[0][3] == entries[1][3]
                and _same_structure(entries[0][2], entries[1][2])):
            out.append(_Group(pol, (0, 1), (entries[0][2], entries[1][2]), (entries[0][3], entries[1][3]),
                              use_of(entries)))
        else:
            for e in entries:
                out.append(_Group(pol, (e[0],), (e[2],), (e[3],), use_of([e])))
    return out


# ------------------------------------------------------------------------------------------------ running
def _put(x: Any, batched: bool, devices: int) -> Any:
    if devices == 1:
        return jax.device_put(x)
    from jax.sharding import NamedSharding

    return jax.device_put(x, NamedSharding(_mesh(devices), _spec(batched)))


def _physics_key(mission: Any, shard: int, devices: int, capacity: int) -> tuple[Any, ...]:
    return ("physics", mission, shard, devices, capacity) + (("one-trip",) if ONE_TRIP else ())


def _family(key: Any) -> str | None:
    """The stored-shards index name of a physics program key (the key without its shard size), or None."""
    if not (isinstance(key, tuple) and key and key[0] == "physics"):
        return None
    try:
        return exported.artifact_key("physics-shards", key[:2] + key[3:], (), ())
    except exported.UnpinnedError:
        return None


def built_shards(mission: Any, devices: int, goal_capacity: int = 32, stored: bool = True) -> list[int]:
    """The shard sizes whose physics program for ``mission`` is compiled in this process, and (``stored``,
    while stored programs are on: :mod:`urwpg_jax.exported`) those stored on disk by any process."""
    twin = physics_twin(mission)
    out = {p.shard for k, p in _PROGRAMS.items() if k[0] == "physics" and k[1] is twin and k[3] == devices
           and k[4] == goal_capacity and p._compiled}
    if stored and exported.enabled():
        family = _family(_physics_key(twin, 0, devices, goal_capacity))
        out |= set(exported.stored_shards(family)) if family else set()
    return sorted(out)


def run(mission: Any, policies: tuple[Policy, ...], params: tuple[Any, ...], batched: tuple[bool, ...],
        keys: Any, num_cycles: int, initial_decisions: str = "rest", goal_capacity: int = 32,
        devices: int = 1, progress: bool = False, reuse_shards: bool = True, fused: bool | None = None,
        layout: Sequence[int] | None = None) -> tuple[Any, ...]:
    """Play ``len(keys)`` matches for ``num_cycles`` cycles (see the module docstring); the same arguments
    and outputs as :func:`urwpg_jax.rollout._run_batch` without the trajectory: (scores, winner,
    goal_cycles, goal_slots, fouls, done, final, None, measure, progress or None). The shards are laid out
    by :func:`plan_shards` on the :data:`LADDER`, counting the sizes built in this process or stored on disk
    as available where ``reuse_shards`` (False: the layout of least play cost, as ``urwpg bench`` measures
    each B). ``fused``: run each shard's cycles as one ``loop`` program
    (:func:`_loop_program`; None: :data:`FUSED`), the same results bit for bit. ``layout``: the shard
    sizes to play on, in order (each a multiple of ``devices``, together at least ``len(keys)``; sizes may
    differ), instead of choosing them; every match's result is the same whatever the layout."""
    keys = jnp.asarray(keys)
    b = int(keys.shape[0])
    twin = physics_twin(mission)
    if layout is None:
        built = built_shards(mission, devices, goal_capacity) if reuse_shards else ()
        sizes = plan_shards(b, devices, built, int(num_cycles) if reuse_shards else 0)
    else:
        sizes = [int(x) for x in layout]
        if not sizes or any(x <= 0 or x % devices for x in sizes) or sum(sizes) < b:
            raise ValueError(f"layout {list(layout)!r}: give positive shard sizes, each a multiple of "
                             f"devices={devices}, that hold the batch of {b} matches together")
    n_shards = len(sizes)
    starts = np.cumsum([0] + sizes)
    total = int(starts[-1])
    groups = _groups(mission, policies, params, batched, b)
    order = np.arange(b)
    if n_shards > 1 and any(g.use is not None for g in groups):
        # several policies share a slot: sort the matches by who plays each slot, so that each shard runs
        # the programs of few policies (a shard skips a policy none of its matches plays)
        picks = [np.broadcast_to(np.asarray(params[s][0]), (b,)) if policies[s].members is not None
                 else np.zeros(b, np.int64) for s in range(mission.num_teams)]
        order = np.lexsort(picks[::-1])
    rows = order[np.minimum(np.arange(total), b - 1)]  # padding repeats the last match (then starts finished)
    pad = np.arange(total) >= b
    keys_np = np.asarray(jax.random.key_data(keys)) if jnp.issubdtype(keys.dtype, jax.dtypes.prng_key) \
        else np.asarray(keys)
    typed = jnp.issubdtype(keys.dtype, jax.dtypes.prng_key)
    impl = jax.random.key_impl(keys) if typed else None
    f = mission.fish_per_team

    same = physics_twin(mission, keep_length=True)
    packs = [g.packed() for g in groups]
    progs = {}  # shard size -> (init, physics, finish, [policy per group])
    for size in sorted(set(sizes)):
        pols = [_policy_program(twin, g, lay, size, devices) for g, (lay, _) in
                zip(groups, packs, strict=True)]
        phys = _physics_program(twin, size, devices, goal_capacity)
        progs[size] = (_init_program(same, size, devices), phys, _finish_program(same, size, devices), pols)

    shards = []
    for i in range(n_shards):
        shard = sizes[i]
        init_p = progs[shard][0]
        sl = rows[starts[i]:starts[i + 1]]
        k = keys_np[sl]
        k_dev = _put(jax.random.wrap_key_data(k, impl=impl) if typed else k, True, devices)
        state, k_first, k_run, d, t = init_p(k_dev, _put(pad[starts[i]:starts[i + 1]], True, devices))
        gp: list[Any] = []
        for g, (_, packed) in zip(groups, packs, strict=True):
            if g.use is not None and not g.use[sl].any():
                gp.append(None)  # no match of this shard plays it
                continue
            pp = tuple(_put(tuple(a[sl] for a in p) if bt else p, bt, devices) for p, bt in
                       zip(packed, g.batched, strict=True))
            use = np.ones((shard, mission.num_teams), bool) if g.use is None else g.use[sl]
            ps = tuple(jax.tree_util.tree_map(
                lambda x, n=shard: np.broadcast_to(np.asarray(x), (n, *np.shape(x))), g.policy.init_state(f))
                for _ in g.slots)
            gp.append((_put(use, True, devices), pp, _put(ps, True, devices)))
        goal = (_put(np.full((shard, goal_capacity), -1, np.int32), True, devices),
                _put(np.full((shard, goal_capacity), -1, np.int32), True, devices))
        n_goals = _put(np.zeros((shard,), np.int32), True, devices)
        acc = _put(np.zeros((shard, mission.num_teams), np.float32), True, devices)
        shards.append([state, k_first, k_run, d, t, goal, n_goals, acc, gp])

    exes: dict[Any, Any] = {}  # (shard, program) -> executable: resolved once, then called directly

    def call(i: int, prog: _Program, *args: Any) -> Any:
        exe = exes.get((i, prog))
        if exe is None:
            exe = exes[(i, prog)] = prog.compile(*args)
        return exe(*args)

    def decide_all(i: int, sh: list[Any], state: Any, k_dec: Any) -> None:
        d = sh[3]
        for j, prog in enumerate(progs[sizes[i]][3]):
            if sh[8][j] is None:
                continue
            use, pp, ps = sh[8][j]
            if ONE_TRIP_POLICY:
                d, ps = call(i, prog, d, ps, state, k_dec, use, pp, one)
            else:
                d, ps = call(i, prog, state, k_dec, d, use, pp, ps)
            sh[8][j] = (use, pp, ps)
        sh[3] = d

    one = _put(np.int32(1), False, devices)  # the trip count of the one-trip programs
    if fused is None:
        fused = FUSED
    if fused and all(gp is not None for sh in shards for gp in sh[8]):
        n_cyc = _put(np.int32(num_cycles), False, devices)
        for i, sh in enumerate(shards):
            loop_p = _loop_program(twin, groups, [lay for lay, _ in packs], sizes[i], devices, goal_capacity,
                                   initial_decisions == "observe")
            state, k_first, k_run, d, t, goal, n_goals, acc, gp = sh
            state, d, t, gc, gs, n_goals, acc, pss = loop_p(state, d, k_first, k_run, t, goal[0], goal[1],
                                                            n_goals, acc, tuple(gp), n_cyc)
            sh[:] = [state, k_first, k_run, d, t, (gc, gs), n_goals, acc,
                     [(use, pp, ps) for (use, pp, _), ps in zip(gp, pss, strict=True)]]
        num_cycles = 0
    elif initial_decisions == "observe":
        for i, sh in enumerate(shards):
            decide_all(i, sh, sh[0], sh[1])
    for _ in range(int(num_cycles)):
        for i, sh in enumerate(shards):
            phys_p = progs[sizes[i]][1]
            if ONE_TRIP:
                state, k_dec, sh[4], gc, gs, sh[6], sh[7] = call(i, phys_p, sh[0], sh[2], sh[4], sh[5][0],
                                                                 sh[5][1], sh[6], sh[7], sh[3], sh[2], one)
            else:
                state, k_dec, sh[4], gc, gs, sh[6], sh[7] = call(i, phys_p, sh[0], sh[3], sh[2], sh[4],
                                                                 sh[5][0], sh[5][1], sh[6], sh[7])
            sh[0], sh[5] = state, (gc, gs)
            decide_all(i, sh, state, k_dec)
    outs = []
    for i, sh in enumerate(shards):
        winner, fouls, measure, prog = progs[sizes[i]][2](sh[0], sh[4], sh[7])
        final = sh[0]
        outs.append((final.scores, winner, sh[5][0], sh[5][1], fouls, final.done, final, measure, prog))
    if n_shards == 1 and total == b:
        s, w, gc, gs, fouls, done, final, measure, prog = outs[0]
    else:  # concatenate the shards, drop the padding, undo the sorting: on the host (no compile per B)
        back = np.argsort(order)
        host = jax.device_get(outs)
        cat = jax.tree_util.tree_map(lambda *xs: jnp.asarray(np.concatenate(xs)[:b][back]), *host)
        s, w, gc, gs, fouls, done, final, measure, prog = cat
    return s, w, gc, gs, fouls, done, final, None, measure, (prog if progress else None)


def executables(mission: Any, shard: int, devices: int) -> list[Any]:
    """The compiled executables built so far for ``mission`` at this shard size (for memory analysis)."""
    ours = (physics_twin(mission), physics_twin(mission, keep_length=True))
    return [c for p in _PROGRAMS.values() if any(p.mission is m for m in ours) and p.shard == shard
            and p.devices == devices for c in p._compiled.values()]


def warm(mission: Any, policies: tuple[Policy, ...], params: tuple[Any, ...], batched: tuple[bool, ...],
         keys: Any, devices: int = 1, goal_capacity: int = 32, reuse_shards: bool = True,
         fused: bool | None = None, layout: Sequence[int] | None = None) -> list[dict[str, Any]]:
    """Compile every program a rollout of these arguments runs (by running it for one cycle); returns the
    compiles this caused (see :data:`COMPILE_LOG`), for callers that time compiles apart (``urwpg bench``)."""
    n0 = len(COMPILE_LOG)
    out = run(mission, policies, params, batched, keys, 1, goal_capacity=goal_capacity, devices=devices,
              reuse_shards=reuse_shards, fused=fused, layout=layout)
    jax.block_until_ready(out[0])
    return compile_log(n0)
