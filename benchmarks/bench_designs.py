"""Closed-loop rollout designs compared in one process, their runs interleaved (issue 19).

``one``: the whole rollout as one scan program (``urwpg_jax.rollout.compiled_rollout``); ``prog``: the
separately compiled programs in a host loop (``urwpg_jax.programs``, as ``rollout`` plays); ``prog0``: the
same without the one-trip while loops (``programs.ONE_TRIP = ONE_TRIP_POLICY = False``, round 3's programs);
``fused``: the cycles as one fused loop program (``programs.FUSED``).

Prints per run the wall and process CPU seconds and fish-steps per CPU-second, and the medians. On a shared
machine only interleaved runs in one process compare designs (benchmarks/README.md).

    .venv/bin/python benchmarks/bench_designs.py --batch 4096 --cycles 30 --repeats 3 --devices 2
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--batch", type=int, default=4096)
    p.add_argument("--cycles", type=int, default=30)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--devices", type=int, default=2)
    p.add_argument("--designs", default="one,prog,prog0", help="comma list of one, prog, prog0, fused")
    p.add_argument("--strategy", default="striker")
    a = p.parse_args()
    from urwpg_jax._xla_setup import set_host_device_count

    set_host_device_count(a.devices, replace=True)
    import jax

    import strategies
    from urwpg_jax import make, programs
    from urwpg_jax.rollout import compiled_rollout

    m = make("match3v3", physics="urwpg")
    s = strategies.get(a.strategy, mission=m)
    pols, params, batched = (s, s), (s.default_params, s.default_params), (False, False)
    keys = jax.random.split(jax.random.PRNGKey(0), a.batch)
    plays: dict[str, Any] = {}

    def programs_play(one_trip: bool, fused: bool) -> Any:
        def play() -> Any:
            programs.ONE_TRIP = programs.ONE_TRIP_POLICY = one_trip
            try:
                return programs.run(m, pols, params, batched, keys, a.cycles, devices=a.devices,
                                    reuse_shards=False, fused=fused)[0]
            finally:
                programs.ONE_TRIP = programs.ONE_TRIP_POLICY = True
        return play

    for name in a.designs.split(","):
        t0 = time.perf_counter()
        if name == "one":
            fn, sh = compiled_rollout(m, pols, a.cycles, a.devices)
            args = (keys, *params)
            if sh is not None:
                args = tuple(jax.device_put(x, y) for x, y in zip(args, sh, strict=True))
            exe = fn.compile(*args)
            plays[name] = lambda exe=exe, args=args: exe(*args)[0]
        elif name in ("prog", "prog0", "fused"):
            plays[name] = programs_play(name != "prog0", name == "fused")
            programs.ONE_TRIP = programs.ONE_TRIP_POLICY = name != "prog0"
            programs.warm(m, pols, params, batched, keys, a.devices, reuse_shards=False,
                          fused=name == "fused")
            programs.ONE_TRIP = programs.ONE_TRIP_POLICY = True
        else:
            raise ValueError(f"--designs: unknown design {name!r}; give one, prog, prog0 or fused")
        print(f"{name}: compile {time.perf_counter() - t0:.1f} s", flush=True)
    per_cpu: dict[str, list[float]] = {k: [] for k in plays}
    n_fish = a.batch * a.cycles * m.num_teams * m.fish_per_team
    for _ in range(a.repeats):
        for name, play in plays.items():
            c0, t0 = os.times(), time.perf_counter()
            jax.block_until_ready(play())
            wall, c1 = time.perf_counter() - t0, os.times()
            cpu = max((c1.user + c1.system) - (c0.user + c0.system), 0.01)  # os.times ticks: 10 ms
            per_cpu[name].append(n_fish / cpu)
            print(f"{name}: wall {wall:.2f} s, cpu {cpu:.2f} s, {n_fish / wall:,.0f} fish-steps/s, "
                  f"{n_fish / cpu:,.0f} per CPU-s", flush=True)
    for name, v in per_cpu.items():
        print(f"{name}: median {statistics.median(v):,.0f} fish-steps per CPU-s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
