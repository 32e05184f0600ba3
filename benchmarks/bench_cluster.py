"""Speed-up of Ray workers on one machine: the same matches played here, on 1 Ray worker and on 2.

``python benchmarks/bench_cluster.py [--mission match3v3] [--strategies striker demo] [--matches 128]
[--cycles 200] [--chunk 32] [--repeats 3] [--workers 1 2] [--json out.json]``

What is timed: ``search.evaluate.play`` of ``--matches`` matches (the strategies alternate sides, every match
its own key) cut into chunks of ``--chunk`` matches, played

* ``local``: in this process, one chunk after the other (one JAX device);
* ``ray-N``: on N Ray workers of a local Ray instance (one CPU each, at this process's priority: Ray's
  default of 15 niceness levels lower starves them on a shared machine), the chunks shared out by the backend.

``cores used``: CPU time of the processes that played (this one, or the workers, counted inside each chunk)
over wall time: on a machine shared with other work, what each mode got of it (Linux's autogroup scheduling
shares the CPU out per session, so all workers of one local Ray instance share one session's part), and
``CPU s`` the CPU time itself (the work, whatever share the machine gave).

Every mode plays the same batch shape, compiled once (in this process, into a temporary persistent compile
cache that the workers load from) and warmed up before timing. The modes run in turn within each repeat, so
a change of machine load hits them alike; the speed-up is ``ray-1`` time over ``ray-N`` time within one
repeat. Results are checked equal across modes. Run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

# Run from a checkout without installing: the repository root holds urwpg_jax, search and strategies.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import urwpg_jax  # noqa: E402  (the XLA flags, before JAX starts)

# Ray's single-machine mode: its processes bind to 127.0.0.1 (read when Ray is imported).
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--mission", default="match3v3")
    p.add_argument("--strategies", nargs=2, default=["striker", "demo"], metavar=("A", "B"))
    p.add_argument("--matches", type=int, default=128)
    p.add_argument("--cycles", type=int, default=200)
    p.add_argument("--chunk", type=int, default=32, help="matches per batched rollout call")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--json", metavar="FILE")
    args = p.parse_args(argv)

    import jax
    import numpy as np
    import ray

    from search.evaluate import match_keys, play
    from search.loading import load_strategy
    from search.ray_backend import NICENESS_VAR, RayBackend
    from urwpg_jax.commands.bench import machine

    cache = tempfile.mkdtemp(prefix="urwpg-bench-cluster-")
    from urwpg_jax import compile_cache

    compile_cache.enable(cache)
    mission = urwpg_jax.make(args.mission)
    field = [load_strategy(s, mission=mission) for s in args.strategies]
    n = args.matches
    a = np.arange(n) % 2
    b = 1 - a
    keys = np.asarray(match_keys(0, 9, n))

    def run(backend: object | None) -> tuple[float, float, np.ndarray]:
        """(wall s, CPU s of the processes that played, results)."""
        t0, c0 = time.perf_counter(), os.times()
        out = play(mission, field, a, b, keys, args.cycles, args.chunk, backend=backend)
        wall, c1 = time.perf_counter() - t0, os.times()
        cpu = backend.last_run["worker_cpu_seconds"] if backend is not None else (
            (c1.user - c0.user) + (c1.system - c0.system))
        return wall, cpu, out

    t0 = time.perf_counter()
    _, _, reference = run(None)  # compiles here, into the cache the workers read
    print(f"compile + first local run: {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    # One logical CPU per worker of every backend: they stay up side by side (idle ones use no CPU).
    os.environ.setdefault(NICENESS_VAR, "0")  # workers at this process's priority (Ray's default: +15)
    ray.init(num_cpus=sum(args.workers), include_dashboard=False, logging_level="warning")
    backends = {}
    try:
        for w in args.workers:
            be = RayBackend(workers=w, cache_dir=cache).start()
            t0 = time.perf_counter()
            _, _, out = run(be)  # warm-up: each worker traces and loads the compiled rollout
            print(f"ray-{w} warm-up: {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
            if not np.array_equal(out, reference):
                raise SystemExit(f"ray-{w} gave other results than the local run")
            backends[w] = be
        modes = {"local": None, **{f"ray-{w}": be for w, be in backends.items()}}
        times: dict[str, list[float]] = {k: [] for k in modes}
        cores: dict[str, list[float]] = {k: [] for k in modes}
        for r in range(args.repeats):
            for k, be in modes.items():
                wall, cpu, _ = run(be)
                times[k].append(wall)
                cores[k].append(cpu / wall)
            print(f"repeat {r + 1}: " + ", ".join(f"{k} {v[-1]:.2f} s ({cores[k][-1]:.2f} cores)"
                                                  for k, v in times.items()), file=sys.stderr, flush=True)
    finally:
        for be in backends.values():
            be.close()
        ray.shutdown()
    base = f"ray-{args.workers[0]}"
    info = {**machine(), "mission": args.mission, "strategies": args.strategies, "matches": n,
            "cycles": args.cycles, "chunk": args.chunk, "load_average": os.getloadavg(),
            "seconds": times, "cores_used": cores}
    print(f"{args.mission}, {' vs '.join(args.strategies)}, {n} matches x {args.cycles} cycles in chunks of "
          f"{args.chunk}, on {info['cpu']} ({info['cores']} cores), jax {jax.__version__}")
    print(f"| mode | median s | match-steps/s | cores used | CPU s | speed-up over {base} (per repeat) |")
    print("|---|---|---|---|---|---|")
    for k, v in times.items():
        ratios = [x / y for x, y in zip(times[base], v, strict=True)]
        cpu = [t * c for t, c in zip(v, cores[k], strict=True)]
        info.setdefault("speedup", {})[k] = ratios
        info.setdefault("cpu_seconds", {})[k] = cpu
        print(f"| {k} | {statistics.median(v):.2f} | {n * args.cycles / statistics.median(v):,.0f} | "
              f"{statistics.median(cores[k]):.2f} | {statistics.median(cpu):.2f} | "
              + ", ".join(f"{x:.2f}" for x in ratios) + " |")
    print(f"load average (1, 5, 15 min) at the end: {', '.join(f'{x:.1f}' for x in os.getloadavg())}")
    if args.json:
        Path(args.json).write_text(json.dumps(info, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
