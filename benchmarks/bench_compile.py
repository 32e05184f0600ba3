"""Compile seconds of a mission's tournaments (issue 19): one process plays a round robin, then the same field
with more seeds (a new batch size), with longer matches, and a smaller field, and reports what each compiled.

Run it with the persistent compile cache off (a cold start, as in CI or a user's first run)::

    URWPG_CACHE_DIR=off .venv/bin/python benchmarks/bench_compile.py --json benchmarks/compile_latest.json
    URWPG_CACHE_DIR=off .venv/bin/python benchmarks/bench_compile.py --one-program   # the design before

``--one-program`` plays the same tournaments with each rollout compiled as one scan program (per field,
batch size and match length). Like ``urwpg``, it splits the batch across one host CPU device per core.

``--cache DIR`` turns on the persistent compile cache and the stored traced programs in DIR, as the
``urwpg`` commands do (:mod:`urwpg_jax.exported`): run it twice, the second run is a new process with warm
caches. Each run reports wall and process CPU seconds of compile, per program, and where each came from.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

DEFAULT_FIELD = ["striker", "demo", "v3=strategies/tuned/striker_v3.json", "v4=strategies/tuned/striker_v4.json",
                 "v6=strategies/tuned/striker_v6.json", "mlp", "mlp-pose", "striker2=striker"]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("strategies", nargs="*", default=DEFAULT_FIELD, help="the field (tournament specs)")
    p.add_argument("--mission", default="match3v3")
    p.add_argument("--seeds", type=int, default=2, help="seeds per pair of the first tournament")
    p.add_argument("--seconds", type=int, default=60, help="match length of the first tournament")
    p.add_argument("--one-program", action="store_true", help="compile each rollout as one scan program")
    p.add_argument("--json", metavar="FILE")
    p.add_argument("--cache", metavar="DIR", help="persistent compile cache and stored programs in DIR")
    p.add_argument("--extra-seeds", type=int, default=1,
                   help="seeds added for the new-batch-size run (2 more: a second new size after it)")
    args = p.parse_args()

    from urwpg_jax._xla_setup import set_host_device_count

    set_host_device_count(os.cpu_count() or 1)
    import urwpg_jax
    from search.loading import load_strategy
    from search.tournament import run_tournament, simulator_play_fn
    from urwpg_jax import programs
    from urwpg_jax import rollout as ro
    from urwpg_jax.commands.bench import machine

    ro.SPLIT_PROGRAMS = not args.one_program
    if args.cache:
        from urwpg_jax import compile_cache

        compile_cache.enable(args.cache)
    runs = [("round robin", args.strategies, args.seeds, args.seconds),
            ("more seeds (new B)", args.strategies, args.seeds + 1, args.seconds)]
    if args.extra_seeds > 1:
        runs.append(("more seeds again (new B)", args.strategies, args.seeds + args.extra_seeds,
                     args.seconds))
    runs += [("longer matches", args.strategies, args.seeds, 2 * args.seconds),
             ("3 entrants", args.strategies[:3], args.seeds, args.seconds)]
    records = []
    for label, field, seeds, seconds in runs:
        mission = urwpg_jax.make(args.mission, total_seconds=seconds)
        contestants = [load_strategy(s, mission=mission) for s in field]
        n0 = len(programs.COMPILE_LOG)
        t0, c0 = time.perf_counter(), time.process_time()
        play_fn = simulator_play_fn(mission, contestants, seeds, mission.total_cycles, progress=False)
        res = run_tournament([c.label for c in contestants], play_fn, seeds, bootstrap=0)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        compiled = programs.compile_log(n0)
        summary = programs.compile_summary(compiled)
        summary_cpu = programs.compile_summary(compiled, "cpu_seconds")
        rec = {"run": label, "entrants": len(field), "matches": int(res.a.size), "seconds": seconds,
               "compile_seconds": summary.pop("total"), "compile_seconds_per_program": summary,
               "compile_cpu_seconds": summary_cpu.pop("total"),
               "compile_cpu_seconds_per_program": summary_cpu,
               "compiles": compiled, "wall_seconds": wall, "cpu_seconds": cpu,
               "design": "one program" if args.one_program else "programs", "cache": bool(args.cache)}
        records.append(rec)
        parts = ", ".join(
            f"{r['program']}@{r['shard']} {r['seconds']:.1f} s / {r.get('cpu_seconds', 0):.1f} CPU-s "
            f"({r.get('source', '?')}, xla {r.get('xla_cache', '?')})" for r in compiled) or "nothing"
        print(f"{label}: {rec['entrants']} entrants, {rec['matches']} matches of {seconds} s: compile "
              f"{rec['compile_seconds']:.1f} s, {rec['compile_cpu_seconds']:.1f} CPU-s ({parts}); run wall "
              f"{wall:.1f} s, {cpu:.1f} CPU-s", flush=True)
    info = machine()
    print(f"{rec['design']}, {args.mission}, on {info['cpu']}, {info['cores']} cores, jax {info['jax']}; "
          f"total compile {sum(r['compile_seconds'] for r in records):.1f} s, "
          f"{sum(r['compile_cpu_seconds'] for r in records):.1f} CPU-s")
    if args.json:
        Path(args.json).write_text(json.dumps([{**info, **r} for r in records], indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
