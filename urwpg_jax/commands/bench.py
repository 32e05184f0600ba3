"""``urwpg bench``: throughput of full batched rollouts with real strategies, against the reference adapter.

What is measured, per batch size B: a jitted rollout of B matches of T cycles from kick-off. Every team
plays the given strategies; by default the mission's parametric baseline (``strategies.parametric_for``) in
every slot: ``striker`` in the matches (PoseToPose/Dribble strikers, supporters and a defender, so play is
crowded around the ball), the pusher, racer, rescuer... of the other missions, so their obstacles, balls and
rules are exercised. One-team missions have one slot. ``--mission all`` measures every registered mission
in one run and adds a table of fish-steps/s per mission next to match3v3's (``vs 3v3``). The batch is split across the host's CPU devices (``--devices``): XLA
is asked for that many host devices before JAX starts, and each runs its share under ``shard_map``.

* ``compile_seconds``: trace + lower + XLA compile of what this B needed (``compile_seconds_per_program``:
  ``init``, ``physics``, ``policy:NAME`` each, ``finish``; :mod:`urwpg_jax.programs`), plus one cycle; a B
  whose shard size an earlier B already compiled needs nothing. ``--one-program`` also times the whole rollout
  as one scan program (kind ``jax:one``, compiled per strategies, B and T, as before issue 19); ``--fused``
  the cycles of each shard as one ``loop`` program (kind ``jax:fused``: :data:`urwpg_jax.programs.FUSED`,
  what ``urwpg tune`` and ``urwpg train`` play; compiled per strategies and shard size, any T). For the
  reference row, its first cycle (the adapter's one-off JIT of its per-cycle function).
  ``compile_cpu_seconds_per_program``: the same in process CPU seconds (steadier than wall seconds on a
  shared machine); ``compile_sources``: per program and shard size, where it came from (``source``:
  ``traced``, ``traced+stored``, ``exported`` = loaded traced from disk, :mod:`urwpg_jax.exported`) and
  whether XLA's executable came from the persistent cache (``xla_cache``: ``hit``, ``miss``, ``off``);
  ``shard_layout``: the shard sizes the batch played on (:func:`urwpg_jax.programs.plan_shards`).
  ``--warm-start`` uses the caches as the other commands do (bench alone is cold by default).
* ``match_steps_per_second`` = B * T / run time (median of ``--repeats`` runs after compiling);
  ``fish_steps_per_second`` = that times the fish per match.
* ``realtime_factor``: match-steps per second / the original's 10 cycles per second (``1000 / MsPerCycle``):
  how many matches run at the original's real-time speed.
* ``vs_reference``: fish-steps/s over the reference adapter's (``urwpg_jax.reference.Match``, one match,
  object model, stepped as the original server does), measured on the same mission and strategies
  (their IStrategy form; :class:`PushersStrategy`, PoseToPose/Dribble through ``reference.Helpers``, for a
  strategy that exists only as a batch policy, such as ``striker``).
* ``cores_used``: process CPU time / wall time during the runs (2.0 = both cores busy).
* ``peak_bytes_per_match``: XLA's memory analysis (arguments + outputs + temporaries, aliased buffers
  counted once) of the largest program of the rollout (the physics; for ``jax:one`` the whole scan, which
  also holds the per-cycle scores) over B: the device memory one match needs at that batch size.
* ``--plot FILE``: fish-steps/s and peak memory per match against B (log axes, one line per mission), via
  matplotlib (a PNG or SVG by the file's suffix).
* ``--csharp [FILE.cs]``: a reference match with a C# strategy (default ``strategies/csharp/pushers.cs``) in
  both slots, each in its own Mono process: ``csharp_roundtrip_ms`` (mean; also ``_median_ms``, ``_p95_ms``)
  is one GetDecision as the Match sees it
  (Mission view to bytes, the pipe both ways, the C# Mission built, the strategy's GetDecision, the reply),
  per team per cycle; ``csharp_in_strategy_ms`` the part inside the C# GetDecision; ``csharp_encode_ms`` the
  view-to-bytes part (on fresh views, which build their lazy polygon lists); ``compile_seconds`` the
  compilation (cached by content hash) and process start.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from ._options import add_mission, add_no_noise, add_physics

NAME = "bench"
HELP = (
    "Measure batched rollout throughput (match-steps/s, fish-steps/s, compile time) against the reference "
    "adapter; print a table, --json FILE for records."
)

USES_COMPILE_CACHE = False  # compile_seconds must be cold compiles
MANAGES_DEVICES = True  # --devices asks XLA for its own host device count
DEFAULT_BATCHES = (64, 256, 1024)
QUICK = {"batch": [4], "cycles": 8, "repeats": 1, "reference_cycles": 3}
_CHILD_ENV = "URWPG_BENCH_CHILD"


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_mission(p)
    p.add_argument(
        "--strategies",
        nargs="+",
        default=None,
        metavar="SLOT",
        help="one name per team slot (one name: every slot plays it): built-in strategy names "
        "(strategies.names()) or learned policies (mlp, mlp-pose, a .npz); default the mission's "
        "parametric baseline (strategies.parametric_for: striker in the matches)",
    )
    p.add_argument("--batch", type=int, nargs="+", default=list(DEFAULT_BATCHES), help="batch sizes B")
    p.add_argument("--cycles", type=int, default=200, help="cycles T per rollout (from kick-off)")
    p.add_argument(
        "--repeats", type=int, default=3, help="timed runs per batch size (the median is reported)"
    )
    p.add_argument(
        "--devices",
        type=int,
        default=None,
        help="host CPU devices to split the batch across (default: the number of CPU cores)",
    )
    add_physics(p)
    add_no_noise(p)
    p.add_argument(
        "--reference-cycles",
        type=int,
        default=30,
        help="cycles of the reference adapter to time (0 skips it)",
    )
    p.add_argument("--seed", type=int, default=0, help="PRNG seed of the matches")
    p.add_argument(
        "--quick",
        action="store_true",
        help=f"tiny smoke run (B={QUICK['batch']}, T={QUICK['cycles']}), e.g. for tests",
    )
    p.add_argument("--json", metavar="FILE", help="also write the records as a JSON list")
    p.add_argument("--plot", metavar="FILE",
                   help="also plot fish-steps/s and peak memory per match against B (matplotlib; .png/.svg)")
    p.add_argument(
        "--viewer",
        action="store_true",
        help="measure the HTML replay viewer instead: write a synthetic --viewer-cycles 5v5 page, open it in "
        "headless Chromium, report its load time and playback frame rate at 16x",
    )
    p.add_argument("--viewer-cycles", type=int, default=6000,
                   help="cycles of the --viewer match (6000 = 10 min)")
    p.add_argument(
        "--one-program",
        action="store_true",
        help="also time, at each batch size, the rollout compiled as one scan program per (strategies, B, T) "
        "(the design before separately compiled physics and policies; kind jax:one), for a before/after in "
        "one run",
    )
    p.add_argument(
        "--fused",
        action="store_true",
        help="also time, at each batch size, the rollout with its cycles as one fused loop program per "
        "(strategies, shard size) (urwpg_jax.programs.FUSED, as urwpg tune and train play; kind jax:fused)",
    )
    p.add_argument(
        "--breakdown",
        action="store_true",
        help="also time, at the largest batch, the same rollout without the collision pass, with "
        "constant-gear policies instead of the strategies, without each kind of collision stage and without "
        "the noise, and print the cost of each stage (where the time goes)",
    )
    p.add_argument(
        "--csharp",
        nargs="?",
        const="pushers",
        default=None,
        metavar="FILE.cs",
        help="also time a reference match with this C# strategy in both slots (default: the shipped "
        "strategies/csharp/pushers.cs): the per-team, per-cycle round trip to its Mono process",
    )
    p.add_argument("--csharp-cycles", type=int, default=200, help="cycles of the --csharp match to time")
    p.add_argument(
        "--warm-start",
        action="store_true",
        help="use the persistent compile cache and the stored traced programs (URWPG_CACHE_DIR, as the other "
        "commands do) instead of cold compiles: run it twice, the second run's compile_seconds are a new "
        "process's with warm caches; each program's record says where it came from",
    )


# --------------------------------------------------------------------------------------------------------
# Process setup: the XLA host device count must be set before JAX creates its CPU client
# --------------------------------------------------------------------------------------------------------


def _backend_started() -> bool:
    if "jax" not in sys.modules:
        return False
    try:
        from jax._src import xla_bridge

        return bool(getattr(xla_bridge, "_backends", {}))
    except Exception:  # pragma: no cover - private API moved: assume started, re-exec to be safe
        return True


def _ensure_devices(n: int) -> bool:
    """Ask XLA for ``n`` host devices. False if JAX already started with fewer (the caller re-executes)."""
    from .._xla_setup import set_host_device_count

    if not _backend_started():
        set_host_device_count(n, replace=True)
        return True
    import jax

    return len(jax.devices("cpu")) >= n


def _reexec(argv: list[str], n: int) -> int:
    """Run the bench again in a fresh interpreter whose XLA has ``n`` host devices."""
    env = dict(os.environ)
    flags = " ".join(
        f for f in env.get("XLA_FLAGS", "").split() if "xla_force_host_platform_device_count" not in f
    )
    env["XLA_FLAGS"] = (flags + f" --xla_force_host_platform_device_count={n}").strip()
    env[_CHILD_ENV] = "1"
    root = str(Path(__file__).resolve().parents[2])  # the checkout holding urwpg_jax/ and strategies/
    env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
    return subprocess.run(
        [sys.executable, "-m", "urwpg_jax.cli", "bench", *argv], env=env, check=False
    ).returncode


def machine() -> dict[str, Any]:
    """The CPU model (from /proc/cpuinfo), core count, OS and library versions."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import jax

    return {
        "cpu": cpu,
        "cores": os.cpu_count() or 1,
        "os": platform.platform(terse=True),
        "python": platform.python_version(),
        "jax": jax.__version__,
    }


# --------------------------------------------------------------------------------------------------------
# Measurements
# --------------------------------------------------------------------------------------------------------


def _mission(args: argparse.Namespace, name: str | None = None) -> Any:
    from .. import make

    kw: dict[str, Any] = {"physics": args.physics}
    if args.no_noise:
        kw["noise"] = False
    return make(name or args.mission, **kw)


def mission_names(spec: str) -> list[str]:
    """``--mission``: one name (any alias), several separated by commas, or ``all``: every registered mission
    in the original's menu order."""
    from ..missions import names, resolve_name

    if spec == "all":
        return names()
    out = []
    for one in spec.split(","):
        try:
            out.append(resolve_name(one.strip()))
        except KeyError as exc:
            raise ValueError(f"--mission {one!r}: unknown mission; give one of {', '.join(names())} or all"
                             ) from exc
    return out


def slot_strategies(mission: Any, given: list[str] | None) -> list[str]:
    """The strategy name of each team slot: ``given`` (one name fills every slot), else the mission's
    parametric baseline in every slot."""
    import strategies

    nt = mission.num_teams
    if not given:
        base = strategies.parametric_for(mission.name)
        if base is None:
            raise ValueError(f"--strategies: {mission.name} has no parametric baseline; name its strategies "
                             f"({', '.join(strategies.names(mission.name))})")
        return [base] * nt
    if len(given) == 1:
        return list(given) * nt
    if len(given) != nt:
        raise ValueError(f"--strategies: {len(given)} names for {mission.name}, which has {nt} team slot(s); "
                         f"give {nt} (or one for every slot)")
    return list(given)


def _policies(mission: Any, names: list[str]) -> tuple[Any, ...]:
    """The two slots' policies: built-in names, or any strategy spec the search loads (a learned policy family
    such as ``mlp`` or a policy / tuned gains file), whose parameters become the policy's defaults."""
    import dataclasses

    import strategies

    known = strategies.names()
    out = []
    for n in names:
        if n in known:
            try:
                out.append(strategies.get(n, mission=mission))
            except KeyError as exc:  # a strategy of another mission: its name and the mission's own
                raise ValueError(f"--strategies: {exc.args[0]}") from exc
            continue
        try:
            from search.loading import load_strategy

            c = load_strategy(n, mission=mission)
        except (ImportError, ValueError, FileNotFoundError) as exc:
            raise ValueError(f"--strategies: unknown strategy {n!r} ({exc}); built-in strategies: "
                             f"{', '.join(known)}, or a learned policy (mlp, mlp-pose, runs/NAME/policy.npz)"
                             ) from exc
        out.append(c.policy if c.params is c.policy.default_params else
                   dataclasses.replace(c.policy, default_params=c.params))
    return tuple(out)


def _cpu_seconds() -> float:
    t = os.times()
    return t.user + t.system


def _peak_bytes(compiled: Any) -> int | None:
    """Arguments + outputs + temporaries of a compiled executable (XLA's memory analysis; aliased buffers
    once), or None where the backend does not report it."""
    try:
        m = compiled.memory_analysis()
        total = (m.argument_size_in_bytes + m.output_size_in_bytes + m.temp_size_in_bytes
                 - m.alias_size_in_bytes)
    except (AttributeError, NotImplementedError, TypeError, RuntimeError):
        return None
    return int(total) if total > 0 else None


def measure_batch(
    mission: Any,
    policies: tuple[Any, ...],
    batch: int,
    cycles: int,
    devices: int,
    repeats: int = 3,
    seed: int = 0,
    one_program: bool = False,
    fused: bool = False,
) -> dict[str, Any]:
    """Compile once and time ``repeats`` rollouts of ``batch`` matches x ``cycles`` cycles.

    The rollout is what :func:`urwpg_jax.rollout.rollout` runs: separately compiled programs
    (:mod:`urwpg_jax.programs`; ``compile_seconds_per_program`` says what this batch size compiled, nothing
    for a program an earlier batch size of the same shard size already built), or with ``one_program`` the
    whole rollout as one scan program per (strategies, B, T) (the design before issue 19; kind ``jax:one``),
    or with ``fused`` each shard's cycles as one ``loop`` program (kind ``jax:fused``).
    """
    import jax

    from .. import programs
    from ..rollout import compiled_rollout, split_devices

    if batch % devices:
        raise ValueError(
            f"--batch {batch} is not a multiple of --devices {devices}; use e.g. "
            f"{-(-batch // devices) * devices}"
        )
    split_devices(batch, devices)  # refuses more devices than JAX has
    keys = jax.random.split(jax.random.PRNGKey(seed), batch)
    params = tuple(p.default_params for p in policies)
    per_program: dict[str, float] = {}
    per_program_cpu: dict[str, float] = {}
    sources: dict[str, list[dict[str, Any]]] = {}
    layout = programs.plan_shards(batch, devices)
    if one_program:
        fn, shardings = compiled_rollout(mission, policies, cycles, devices)
        args = (keys, *params)
        if shardings is not None:
            args = tuple(jax.device_put(a, sh) for a, sh in zip(args, shardings, strict=True))
        t0 = time.perf_counter()
        compiled = fn.compile(*args)
        compile_s = time.perf_counter() - t0
        per_program["rollout"] = compile_s
        layout = [batch]

        def play() -> Any:
            return compiled(*args)
    else:
        batched = (False,) * len(policies)
        t0 = time.perf_counter()
        logged = programs.warm(mission, policies, params, batched, keys, devices, reuse_shards=False,
                               fused=fused, layout=layout)
        compile_s = time.perf_counter() - t0  # trace + lower + compile of every program, and one cycle
        per_program = {k: v for k, v in programs.compile_summary(logged).items() if k != "total"}
        per_program_cpu = {k: v for k, v in programs.compile_summary(logged, "cpu_seconds").items()
                           if k != "total"}
        sources = {}
        for r in logged:  # where each program came from (programs._Program._build)
            sources.setdefault(r["program"], []).append(
                {"shard": r["shard"], "source": r.get("source"), "xla_cache": r.get("xla_cache")})
        compiled = None

        def play() -> Any:
            return programs.run(mission, policies, params, batched, keys, cycles, devices=devices,
                                reuse_shards=False, fused=fused, layout=layout)
    times = []
    cpu0, wall0 = _cpu_seconds(), time.perf_counter()
    for _ in range(max(1, repeats)):
        t = time.perf_counter()
        out = play()
        scores, done = out[0], out[5]
        jax.block_until_ready((scores, done))
        times.append(time.perf_counter() - t)
    cores = (_cpu_seconds() - cpu0) / max(time.perf_counter() - wall0, 1e-9)
    run_s = statistics.median(times)
    n_fish = mission.num_teams * mission.fish_per_team
    msps = batch * cycles / run_s
    if compiled is None:  # the largest program of the shard (the physics: the state in and out, temporaries)
        shard = max(layout)
        sizes = [_peak_bytes(c) for c in programs.executables(mission, shard, devices)]
        sizes = [x for x in sizes if x]
        peak = max(sizes) * batch / shard if sizes else None
    else:
        peak = _peak_bytes(compiled)
    return {
        "kind": "jax:one" if one_program else ("jax:fused" if fused else "jax"),
        "batch": batch,
        "cycles": cycles,
        "devices": devices,
        "compile_seconds": compile_s,
        "compile_seconds_per_program": per_program,
        "compile_cpu_seconds_per_program": per_program_cpu,
        "compile_sources": sources,
        "shard_layout": layout,
        "run_seconds": run_s,
        "match_steps_per_second": msps,
        "fish_steps_per_second": msps * n_fish,
        "realtime_factor": msps * mission.params.ms_per_cycle / 1000.0,
        "cores_used": cores,
        "goals_per_match": float(jax.numpy.sum(scores)) / batch,
        "peak_bytes_per_match": None if peak is None else peak / batch,
    }


# --breakdown: (label, what is removed: "collisions", "policy", skipped collision stages, noise switched off).
BREAKDOWN_VARIANTS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("no_collisions", ("collisions",)),
    ("constant_policy", ("policy",)),
    ("neither", ("collisions", "policy")),
    ("no_fish_fish", ("skip:pair",)),
    ("no_second_detection", ("skip:pair2",)),
    ("no_fish_ball", ("skip:ball",)),
    ("no_fish_border", ("skip:border",)),
    ("no_collisions_no_obs_noise", ("collisions", "obs_noise")),
    ("neither_no_pose_noise", ("collisions", "policy", "pose_noise")),
)


def breakdown(
    mission: Any, policies: tuple[Any, ...], batch: int, cycles: int, devices: int, repeats: int, seed: int
) -> list[dict[str, Any]]:
    """The same rollout with parts removed (:data:`BREAKDOWN_VARIANTS`): no collision pass; constant gears
    instead of the strategies; both; one kind of collision stage skipped (fish-fish, only its second
    detection and response, fish-ball, fish-border: ``collisions_fast.PROFILE_SKIP``); the observation or
    pose noise off. :func:`stage_table` turns the differences into a cost per stage.

    A removed part changes the play (fish that do not collide swim elsewhere), so a difference is the cost of
    the part in this kind of play, not an exact share; the ratios come from one process, one after another.
    """
    from .. import collisions_fast, programs
    from .. import rollout as rollout_mod
    from ..engine import no_collisions
    from ..policy import constant_policy

    const = (constant_policy(10, 7, "const_a"), constant_policy(10, 7, "const_b"))[:mission.num_teams]
    out = []
    for label, parts in BREAKDOWN_VARIANTS:
        m, pols = mission, policies
        skip = frozenset(p[5:] for p in parts if p.startswith("skip:"))
        if "collisions" in parts:
            m = m.replace(collide=no_collisions)
        if "policy" in parts:
            pols = const
        if "obs_noise" in parts:
            m = m.replace(params=m.params.replace(obs_noise=False))
        if "pose_noise" in parts:
            m = m.replace(params=m.params.replace(pose_noise=False))
        collisions_fast.PROFILE_SKIP = skip
        # PROFILE_SKIP is read when a program is traced: every variant compiles its own
        rollout_mod._CACHE.clear()
        programs._PROGRAMS.clear()
        try:
            rec = measure_batch(m, pols, batch, cycles, devices, repeats, seed)
        finally:
            collisions_fast.PROFILE_SKIP = frozenset()
            rollout_mod._CACHE.clear()
            programs._PROGRAMS.clear()
        rec["kind"] = f"jax:{label}"
        print(
            f"  breakdown {label}: compile {rec['compile_seconds']:.1f} s, "
            f"{rec['fish_steps_per_second']:,.0f} fish-steps/s",
            file=sys.stderr,
            flush=True,
        )
        out.append(rec)
    return out


def stage_table(records: list[dict[str, Any]], batch: int) -> str:
    """A Markdown table of where a fish-step's time goes, from the full record at ``batch`` and the
    :func:`breakdown` records: per stage, the difference of two variants' wall-clock ns per fish-step and its
    share of the full step, then the same in CPU ns per fish-step (time per fish-step x ``cores_used``: on a
    machine shared with other jobs the CPU time a fish-step takes varies far less than its wall time)."""
    recs = {r["kind"].removeprefix("jax").removeprefix(":") or "full": r
            for r in records if r["kind"].startswith("jax") and r["batch"] == batch}
    if any(k not in recs for k in ["full"] + [v for v, _ in BREAKDOWN_VARIANTS]):
        return ""

    def rows(ns: dict[str, float]) -> list[tuple[str, float]]:
        full, nocol, neither = ns["full"], ns["no_collisions"], ns["neither"]
        ff, second = full - ns["no_fish_fish"], full - ns["no_second_detection"]
        fb, border = full - ns["no_fish_ball"], full - ns["no_fish_border"]
        coll = full - nocol
        return [
            ("collision pass", coll),
            ("fish-fish, first detection", ff - second),
            ("fish-fish, rollback + second detection + response", second),
            ("fish-ball", fb),
            ("fish-border", border),
            ("rest of the pass (gates, compaction, ball-border)", coll - ff - fb - border),
            ("policy + observation", nocol - neither),
            ("of which observation noise", nocol - ns["no_collisions_no_obs_noise"]),
            ("kinematics, pose noise, rules, tails, loop", neither),
            ("of which pose noise", neither - ns["neither_no_pose_noise"]),
            ("full step", full),
        ]

    wall = rows({k: 1e9 / r["fish_steps_per_second"] for k, r in recs.items()})
    cores = {k: r.get("cores_used") for k, r in recs.items()}
    cpu = rows({k: 1e9 * cores[k] / r["fish_steps_per_second"] for k, r in recs.items()}) \
        if all(cores.values()) else None
    lines = ["| stage | ns per fish-step | share | CPU ns per fish-step | share |", "|---|---|---|---|---|"]
    for i, (name, v) in enumerate(wall):
        c = f"{cpu[i][1]:.0f} | {cpu[i][1] / cpu[-1][1]:.1%}" if cpu else "- | -"
        lines.append(f"| {name} | {v:.0f} | {v / wall[-1][1]:.1%} | {c} |")
    return "\n".join(lines)


def measure_reference(mission: Any, names: list[str], cycles: int, seed: int = 0) -> dict[str, Any] | None:
    """Time the reference adapter (``urwpg_jax.reference.Match``): one match, same mission and strategies.

    Returns None (with a note on stderr) when the adapter or a strategy's reference form is unavailable.
    """
    try:
        from ..reference import Match
    except (ImportError, AttributeError) as exc:
        print(f"bench: reference adapter unavailable ({exc}); skipped", file=sys.stderr)
        return None
    try:
        match = _reference_match(Match, mission, names, seed)
    except Exception as exc:  # the adapter is someone else's; report, do not fail the whole bench
        print(
            f"bench: could not build the reference match ({type(exc).__name__}: {exc}); skipped",
            file=sys.stderr,
        )
        return None
    try:
        t0 = time.perf_counter()
        match.step()  # first cycle: one-off JIT of the helpers and shapes
        first = time.perf_counter() - t0
        t0 = time.perf_counter()
        for _ in range(cycles):
            match.step()
        run_s = time.perf_counter() - t0
    except Exception as exc:  # e.g. a stand-in strategy that does not fit the mission's objects
        print(f"bench: the reference match failed ({type(exc).__name__}: {exc}); skipped", file=sys.stderr)
        return None
    msps = cycles / run_s
    return {
        "kind": "reference",
        "batch": 1,
        "cycles": cycles,
        "devices": 1,
        "compile_seconds": first,
        "run_seconds": run_s,
        "match_steps_per_second": msps,
        "fish_steps_per_second": msps * mission.num_teams * mission.fish_per_team,
        "realtime_factor": msps * mission.params.ms_per_cycle / 1000.0,
        "cores_used": None,
        "reference_strategies": [
            type(s).__name__ if isinstance(s, PushersStrategy) else n
            for s, n in zip(match.strategies, names, strict=True)
        ],
    }


def _csharp_source(spec: str) -> str:
    """The file of ``--csharp``: a path, or the name of a strategy shipped in strategies/csharp/."""
    if os.path.exists(spec):
        return spec
    import strategies

    shipped = Path(strategies.__file__).resolve().parent / "csharp" / f"{spec}.cs"
    if shipped.is_file():
        return str(shipped)
    raise ValueError(f"--csharp {spec!r}: no such file (give a .cs file or folder, or a strategy of "
                     f"strategies/csharp/: {', '.join(p.stem for p in shipped.parent.glob('*.cs'))})")


def measure_csharp(mission: Any, spec: str, cycles: int, seed: int = 0) -> dict[str, Any] | None:
    """Time a reference match with the C# strategy ``spec`` in both slots (see the module docstring).

    Returns None (with a note on stderr) when Mono is not installed.
    """
    from ..csharp import unavailable_reason

    reason = unavailable_reason()
    if reason is not None:
        print(f"bench: --csharp skipped: {reason}", file=sys.stderr)
        return None
    from ..csharp import protocol
    from ..csharp.bridge import CSharpStrategy
    from ..reference import Match

    source = _csharp_source(spec)
    t0 = time.perf_counter()
    strats = [CSharpStrategy(source), CSharpStrategy(source)]
    load_s = time.perf_counter() - t0
    calls: list[float] = []
    inside: list[float] = []

    def timed(s: Any) -> Any:
        call = s.GetDecision

        def get_decision(mission_view: Any, team_id: int) -> Any:
            t = time.perf_counter()
            out = call(mission_view, team_id)
            calls.append(time.perf_counter() - t)
            inside.append(s.last_micros * 1e-6)
            return out

        return get_decision

    with strats[0], strats[1], Match(mission, strats, seed=seed) as match:
        match.step()  # the one-off JIT of the match's step
        for s in strats:
            s.GetDecision = timed(s)  # type: ignore[method-assign]
        t0 = time.perf_counter()
        for _ in range(cycles):
            if match.done:
                break
            match.step()
        run_s = time.perf_counter() - t0
        played = len(calls) // 2
        enc = []
        for _ in range(20):  # fresh views: their lazy polygon lists are built by the encoder, as in a match
            view = match.observed_mission(0)
            t = time.perf_counter()
            protocol.encode_mission(view)
            enc.append(time.perf_counter() - t)
    rt = sorted(calls)
    mean_rt = statistics.fmean(calls) if calls else float("nan")
    msps = played / run_s if run_s > 0 else float("nan")
    rec = {
        "kind": "csharp",
        "batch": 1,
        "cycles": played,
        "devices": 1,
        "compile_seconds": load_s,
        "run_seconds": run_s,
        "match_steps_per_second": msps,
        "fish_steps_per_second": msps * mission.num_teams * mission.fish_per_team,
        "realtime_factor": msps * mission.params.ms_per_cycle / 1000.0,
        "cores_used": None,
        "csharp_strategy": source,
        "csharp_roundtrip_ms": mean_rt * 1e3,
        "csharp_roundtrip_median_ms": statistics.median(calls) * 1e3 if calls else float("nan"),
        "csharp_roundtrip_p95_ms": rt[int(0.95 * (len(rt) - 1))] * 1e3 if rt else float("nan"),
        "csharp_in_strategy_ms": statistics.fmean(inside) * 1e3 if inside else float("nan"),
        "csharp_encode_ms": statistics.median(enc) * 1e3,
        "csharp_10min_match_strategy_seconds": 6000 * 2 * mean_rt,
    }
    print(
        f"  C# {Path(source).name}: {rec['csharp_roundtrip_ms']:.3f} ms per team per cycle (median "
        f"{rec['csharp_roundtrip_median_ms']:.3f}, p95 {rec['csharp_roundtrip_p95_ms']:.3f}; encoding the "
        f"view {rec['csharp_encode_ms']:.3f}, inside "
        f"GetDecision {rec['csharp_in_strategy_ms']:.3f}); a 10-minute match with two C# teams spends "
        f"{rec['csharp_10min_match_strategy_seconds']:.1f} s in strategy calls",
        file=sys.stderr,
        flush=True,
    )
    return rec


def _reference_match(match_cls: Any, mission: Any, names: list[str], seed: int) -> Any:
    """A reference Match on the same mission: each built-in strategy's IStrategy form where it has one, else
    :class:`PushersStrategy` (an IStrategy of PoseToPose/Dribble calls through ``reference.Helpers``, the way
    a
    ported C# strategy would play the striker's game)."""
    import strategies

    picks = [strategies.istrategy(n) or PushersStrategy for n in names]
    return match_cls(mission, picks, seed=seed)


class PushersStrategy:
    """A reference-model IStrategy: fish 0 dribbles the ball at the opponent goal (``Helpers.Dribble``), the
    others swim to points behind the ball facing the goal (``Helpers.PoseToPose``), so play is crowded."""

    def __init__(self) -> None:
        self.times: list[int] = []

    def GetTeamName(self) -> str:  # noqa: N802  (IStrategy member name)
        return "bench pushers"

    def GetDecision(self, mission: Any, teamId: int) -> list[Any]:  # noqa: N802, N803
        import math

        from ..reference import Decision, HalfCourt, Helpers, Vector3

        team = mission.TeamsRef[teamId]
        ball = mission.EnvRef.Balls[0]
        fld = mission.EnvRef.FieldInfo
        ms = mission.CommonPara.MsPerCycle
        sign = 1 if team.Para.MyHalfCourt == HalfCourt.LEFT else -1
        goal = Vector3(sign * fld.FieldLengthXMm / 2, 0, 0)
        bx, bz = float(ball.PositionMm.X), float(ball.PositionMm.Z)
        to_goal = math.atan2(float(goal.Z) - bz, float(goal.X) - bx)
        if len(self.times) != len(team.Fishes):
            self.times = [0] * len(team.Fishes)
        out = []
        for j, fish in enumerate(team.Fishes):
            d = Decision(0, 7)
            if j == 0:
                Helpers.Dribble(d, fish, goal, to_goal, 5, 10, 150, 6, 4, 15, ms, True)
            else:
                back = 150.0 + 120.0 * j
                side = (j % 2 * 2 - 1) * 150.0
                pt = Vector3(
                    bx - back * math.cos(to_goal) - side * math.sin(to_goal),
                    0,
                    bz - back * math.sin(to_goal) + side * math.cos(to_goal),
                )
                d, self.times[j] = Helpers.PoseToPose(
                    d, fish, pt, to_goal, 30, 8 * ball.RadiusMm, ms, self.times[j]
                )
            out.append(d)
        return out


# --------------------------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------------------------


def _fmt(x: float | None, digits: int = 0) -> str:
    if x is None:
        return "-"
    return f"{x:,.{digits}f}".replace(",", " ")


def table(records: list[dict[str, Any]], info: dict[str, Any]) -> str:
    """A Markdown table of the records plus a line naming the machine and the setup."""
    lines = [
        "| kind | B | T | devices | compile s | match-steps/s | fish-steps/s | x real time | x reference "
        "| cores |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in records:
        lines.append(
            f"| {r['kind']} | {r['batch']} | {r['cycles']} | {r['devices']} | "
            f"{_fmt(r['compile_seconds'], 1)} | "
            f"{_fmt(r['match_steps_per_second'])} | {_fmt(r['fish_steps_per_second'])} | "
            f"{_fmt(r['realtime_factor'], 1)} | {_fmt(r.get('vs_reference'), 1)} | "
            f"{_fmt(r.get('cores_used'), 2)} |"
        )
    head = (
        f"{info['mission']} ({' vs '.join(info['strategies'])}, physics={info['physics']}, "
        f"noise={'off' if info['no_noise'] else 'on'}) on {info['cpu']}, {info['cores']} cores, "
        f"jax {info['jax']}"
    )
    return head + "\n\n" + "\n".join(lines)


def per_cpu_second(r: dict[str, Any]) -> float | None:
    """Fish-steps per CPU-second of the process (fish-steps/s over ``cores_used``): on a machine shared with
    other jobs, where the process got only part of the cores, the figure to compare runs by."""
    c = r.get("cores_used")
    return r["fish_steps_per_second"] / c if c else None


def scaling_table(records: list[dict[str, Any]]) -> str:
    """A Markdown table of the batched records: mission, B, fish-steps/s, per CPU-second, cores used, peak
    memory per match [KB]."""
    lines = ["| mission | B | fish-steps/s | fish-steps per CPU-s | cores | peak KB per match |",
             "|---|---|---|---|---|---|"]
    for r in records:
        if r["kind"] != "jax":
            continue
        peak = r.get("peak_bytes_per_match")
        lines.append(f"| {r['mission']} | {r['batch']} | {_fmt(r['fish_steps_per_second'])} | "
                     f"{_fmt(per_cpu_second(r))} | {_fmt(r.get('cores_used'), 2)} | "
                     f"{_fmt(None if peak is None else peak / 1e3, 1)} |")
    return "\n".join(lines)


def missions_table(records: list[dict[str, Any]]) -> str:
    """Per mission (``--mission all``): its slots' strategies, fish, the best fish-steps/s over B and that
    over match3v3's (``vs 3v3``; the issue's bound is 0.5)."""
    best: dict[str, dict[str, Any]] = {}
    for r in records:
        if r["kind"] == "jax" and (r["mission"] not in best or
                                   r["fish_steps_per_second"] > best[r["mission"]]["fish_steps_per_second"]):
            best[r["mission"]] = r
    base = best.get("match3v3", {}).get("fish_steps_per_second")
    base_cpu = per_cpu_second(best["match3v3"]) if "match3v3" in best else None
    lines = ["| mission | strategies | fish | B | compile s | fish-steps/s | vs 3v3 | fish-steps per CPU-s | "
             "vs 3v3 per CPU-s |", "|---|---|---|---|---|---|---|---|---|"]
    for name, r in best.items():
        ratio = r["fish_steps_per_second"] / base if base else None
        cpu = per_cpu_second(r)
        ratio_cpu = cpu / base_cpu if cpu and base_cpu else None
        lines.append(f"| {name} | {' vs '.join(r['strategies'])} | {r['fish']} | {r['batch']} | "
                     f"{_fmt(r['compile_seconds'], 1)} | {_fmt(r['fish_steps_per_second'])} | "
                     f"{_fmt(ratio, 2)} | "
                     f"{_fmt(cpu)} | {_fmt(ratio_cpu, 2)} |")
    return "\n".join(lines)


def plot(records: list[dict[str, Any]], path: str | Path, title: str = "") -> Path:
    """``--plot``: fish-steps/s (left; dashed: per CPU-second, for a machine shared with other jobs) and peak
    memory per match (right) against B, one line per mission."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    by: dict[str, list[dict[str, Any]]] = {}
    for r in records:
        if r["kind"] == "jax":
            by.setdefault(r["mission"], []).append(r)
    for name, rs in by.items():
        rs = sorted(rs, key=lambda r: r["batch"])
        bs = [r["batch"] for r in rs]
        line = ax1.plot(bs, [r["fish_steps_per_second"] for r in rs], marker="o", label=name)[0]
        cpu = [(r["batch"], per_cpu_second(r)) for r in rs if per_cpu_second(r)]
        if cpu:
            ax1.plot(*zip(*cpu, strict=True), marker=".", ls="--", color=line.get_color(),
                     label=f"{name} per CPU-second")
        mem = [(r["batch"], r["peak_bytes_per_match"] / 1e3) for r in rs if r.get("peak_bytes_per_match")]
        if mem:
            ax2.plot(*zip(*mem, strict=True), marker="o", label=name)
    for ax, label in ((ax1, "fish-steps/s"), (ax2, "peak memory per match [KB] (XLA buffers)")):
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xlabel("matches per batch B")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    ax1.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def run_viewer(args: argparse.Namespace) -> int:
    """``--viewer``: the replay viewer's load time and frame rate in headless Chromium."""
    from ..viewer.bench import measure
    from ..viewer.browser import unavailable

    reason = unavailable()
    if reason:
        raise ValueError(f"bench --viewer needs a headless browser: {reason}")
    if args.viewer_cycles < 1:
        raise ValueError(f"--viewer-cycles={args.viewer_cycles} must be >= 1")
    rec = {**machine(), **measure(args.viewer_cycles, play_seconds=1.0 if args.quick else 3.0)}
    print(
        f"viewer, {rec['cycles']}-cycle 5v5 ({rec['html_bytes'] / 1e6:.1f} MB page, written in "
        f"{rec['write_seconds']:.2f} s) on {rec['cpu']}, {rec['browser']}:\n"
        f"  load {rec['load_ms']:.0f} ms (navigation start to first frame; viewer script "
        f"{rec['script_ms']:.0f} ms)\n"
        f"  playback at 16x: {rec['fps']:.0f} frames/s, draw {rec['mean_draw_ms']:.2f} ms mean, "
        f"{rec['max_draw_ms']:.1f} ms max"
        + (f"\n  console: {rec['console_errors']}" if rec["console_errors"] else "")
    )
    if args.json:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps([rec], indent=2) + "\n")
        print(f"wrote {path}")
    return 0


def run(args: argparse.Namespace) -> int:
    if args.viewer:
        return run_viewer(args)
    n_dev = args.devices if args.devices is not None else (os.cpu_count() or 1)
    if n_dev < 1:
        raise ValueError(f"--devices={n_dev} must be >= 1")
    if not _ensure_devices(n_dev):
        if os.environ.get(_CHILD_ENV):
            raise ValueError(f"could not get {n_dev} host devices from XLA")
        return _reexec(_argv_of(args), n_dev)
    if args.quick:
        args.batch = [max(QUICK["batch"][0], n_dev) // n_dev * n_dev]
        args.cycles, args.repeats = QUICK["cycles"], QUICK["repeats"]
        args.reference_cycles = min(args.reference_cycles, QUICK["reference_cycles"])
        args.csharp_cycles = min(getattr(args, "csharp_cycles", 200), QUICK["reference_cycles"])
    if getattr(args, "csharp_cycles", 1) < 1:
        raise ValueError(f"--csharp-cycles={args.csharp_cycles} must be >= 1")
    for b in args.batch:
        if b < 1:
            raise ValueError(f"--batch {b} must be >= 1")
    if args.cycles < 1:
        raise ValueError(f"--cycles={args.cycles} must be >= 1")

    if getattr(args, "warm_start", False):
        from .. import compile_cache

        if compile_cache.enable() is None:
            raise ValueError("--warm-start needs the compile cache: unset URWPG_CACHE_DIR=off or point it "
                             "at a writable folder")
    names = mission_names(args.mission)
    if args.strategies and len(names) > 1:
        raise ValueError("--strategies cannot be given with --mission all (each mission plays its baseline)")
    records: list[dict[str, Any]] = []
    for name in names:
        if len(names) == 1:
            records += _run_mission(args, name, n_dev)
            continue
        records += _run_with_fallback(args, name, n_dev)
    if len(names) > 1:
        print("\nper mission (best B):\n\n" + missions_table(records))
    if len(args.batch) > 1 or len(names) > 1:
        print("\nscaling:\n\n" + scaling_table(records))
    if args.plot:
        rec0 = records[0]
        title = (f"urwpg bench on {rec0['cpu']} ({rec0['cores']} cores, jax {rec0['jax']}), "
                 f"T={args.cycles}, physics={args.physics}")
        print(f"wrote {plot(records, args.plot, title)}")
    if args.json:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(records, indent=2) + "\n")
        print(f"wrote {path}")
    return 0


def _run_with_fallback(args: argparse.Namespace, name: str, n_dev: int) -> list[dict[str, Any]]:
    """Several missions: one mission's failure is reported and the others still run; where the mission's
    baseline strategy fails (a broken strategy module), its other strategies are tried in turn (the records
    name the strategies that played)."""
    import strategies

    tries: list[list[str] | None] = [args.strategies]
    if not args.strategies:
        base = strategies.parametric_for(name)
        tries += [[n] for n in strategies.names(name) if n != base]
    for i, given in enumerate(tries):
        try:
            return _run_mission(args, name, n_dev, given)
        except Exception as exc:  # noqa: BLE001
            more = "; trying its next strategy" if i + 1 < len(tries) else "; skipped"
            print(f"bench: {name} with {given or 'its baseline'} failed ({type(exc).__name__}: {exc}){more}",
                  file=sys.stderr, flush=True)
    return []


def _run_mission(args: argparse.Namespace, name: str, n_dev: int, given: list[str] | None = None
                 ) -> list[dict[str, Any]]:
    """The records of one mission: each batch size, the breakdown, C#, the reference; its table printed."""
    mission = _mission(args, name)
    slots = slot_strategies(mission, given if given is not None else args.strategies)
    policies = _policies(mission, slots)
    info = {**machine(), "mission": name, "strategies": slots,
            "physics": args.physics, "no_noise": bool(args.no_noise)}
    records: list[dict[str, Any]] = []
    ref = None
    if args.reference_cycles > 0:
        ref = measure_reference(mission, slots, args.reference_cycles, args.seed)
    for b in args.batch:
        designs = [("", {})]
        if getattr(args, "fused", False):
            designs.append((" (fused)", {"fused": True}))
        if getattr(args, "one_program", False):
            designs.append((" (one program)", {"one_program": True}))
        for label, kw in designs:
            rec = measure_batch(mission, policies, b, args.cycles, n_dev, args.repeats, args.seed, **kw)
            cpu = rec.get("compile_cpu_seconds_per_program", {})
            srcs = rec.get("compile_sources", {})

            def how(k: str, cpu: dict[str, float] = cpu, srcs: dict[str, Any] = srcs) -> str:
                got = sorted({f"{x['source']}, xla {x['xla_cache']}" for x in srcs.get(k, [])})
                return f" ({cpu[k]:.1f} CPU-s, {'/'.join(got)})" if k in cpu else ""

            parts = ", ".join(f"{k} {v:.1f}{how(k)}" for k, v in rec["compile_seconds_per_program"].items())
            print(
                f"  {name} B={b}{label}: compile {rec['compile_seconds']:.1f} s "
                f"({parts or 'nothing new'}), {rec['fish_steps_per_second']:,.0f} fish-steps/s",
                file=sys.stderr,
                flush=True,
            )
            records.append(rec)
    if args.breakdown:
        records += breakdown(mission, policies, max(args.batch), args.cycles, n_dev, args.repeats, args.seed)
        stages = stage_table(records, max(args.batch))
        if stages:
            print(f"\nwhere a fish-step's time goes (B={max(args.batch)}):\n\n{stages}\n")
    if getattr(args, "csharp", None):
        cs = measure_csharp(mission, args.csharp, args.csharp_cycles, args.seed)
        if cs is not None:
            records.append(cs)
    if ref is not None:
        records.append(ref)
        for r in records:
            r["vs_reference"] = r["fish_steps_per_second"] / ref["fish_steps_per_second"]
    common = {
        "mission": name,
        "strategies": slots,
        "fish": mission.num_teams * mission.fish_per_team,
        "physics": args.physics,
        "noise": not args.no_noise,
        "cpu": info["cpu"],
        "cores": info["cores"],
        "jax": info["jax"],
    }
    records = [{**common, **r} for r in records]
    print(table(records, info))
    return records


def _argv_of(args: argparse.Namespace) -> list[str]:
    """The command line that reproduces ``args`` (for the re-executed child)."""
    argv = [
        "--mission",
        args.mission,
        *(["--strategies", *args.strategies] if args.strategies else []),
        "--batch",
        *map(str, args.batch),
        "--cycles",
        str(args.cycles),
        "--repeats",
        str(args.repeats),
        "--physics",
        args.physics,
        "--reference-cycles",
        str(args.reference_cycles),
        "--seed",
        str(args.seed),
    ]
    if args.devices is not None:
        argv += ["--devices", str(args.devices)]
    if args.no_noise:
        argv.append("--no-noise")
    if args.quick:
        argv.append("--quick")
    if args.breakdown:
        argv.append("--breakdown")
    if getattr(args, "one_program", False):
        argv.append("--one-program")
    if getattr(args, "fused", False):
        argv.append("--fused")
    if getattr(args, "warm_start", False):
        argv.append("--warm-start")
    if args.json:
        argv += ["--json", args.json]
    if args.plot:
        argv += ["--plot", args.plot]
    if getattr(args, "csharp", None):
        argv += ["--csharp", args.csharp]
    argv += ["--csharp-cycles", str(getattr(args, "csharp_cycles", 200))]
    return argv
