"""Throughput of the batched collision pass (urwpg_jax.collisions_fast) in crowded 3v3 play.

Usage:
  python benchmarks/bench_collisions.py [--quick] [--devices 1|2] [--ref] [--batches 64,256,...] [--kernels]
                                        [--scenes crowd|play] [--mission NAME] [--stages [--kinds K,...]]
                                        [--rounds N]

Reports, per batch size B and design variant: compile seconds and fish-steps/s of one collision pass
(``resolve_batch_fast`` on scenes where all six fish pile on the ball, near walls and goal blocks too),
the fraction of live (gated-in) columns, and with ``--ref`` the vmapped reference (``collisions.resolve``)
at a small B. ``--devices 2`` shards the batch over two host CPU devices (a fresh process is needed:
XLA's device count is fixed when JAX starts). ``--kernels`` times each stage kernel alone (fish-fish,
fish-ball, fish-border) on C gathered columns: microseconds per column per stage, the profile that says
which stage to work on. ``--scenes play`` times the pass on recorded striker-vs-striker play instead of the
synthetic crowds (the states just before the collision pass, sampled from 60-s matches with noise; its mix of
live stages is the one a rollout sees: about 0.14 of the fish pairs root-gated against 0.31 in the crowds);
``--mission NAME`` records that mission's play with its parametric baseline (its obstacles and balls in the
pass). ``--stages`` also times the pass with each kind of stage's gates shut (``collisions_fast.PROFILE_SKIP``):
a stage's cost is the difference. ``--rounds`` repeats the variants interleaved. Each row gives the process CPU
time of the fastest call too (on a shared machine, compare that).
Timings: best of a few calls, machine shared, +-10 % or worse.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np


def _cpu() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip() + f" x{os.cpu_count()}"
    except OSError:
        pass
    return platform.processor()


def crowd(seed: int, b: int, f: int = 3):  # noqa: ANN201
    """B crowded scenes: fish piled on the ball in open water, at walls and at goal-block corners."""
    import jax.numpy as jnp

    from urwpg_jax.state import BallState, FishState

    rng = np.random.default_rng(seed)
    n = 2 * f
    kind = rng.integers(0, 4, b)
    cx = rng.uniform(-1200, 1200, b)
    cz = rng.uniform(-700, 700, b)
    wall = kind == 1
    cx[wall] = np.where(rng.random(wall.sum()) < .5, -1, 1) * rng.uniform(1240, 1440, wall.sum())
    corner = kind == 2
    cx[corner] = np.where(rng.random(corner.sum()) < .5, -1, 1) * rng.uniform(1180, 1400, corner.sum())
    cz[corner] = np.where(rng.random(corner.sum()) < .5, -1, 1) * rng.uniform(150, 450, corner.sum())
    spread = np.where(kind == 3, 150.0, 320.0)[:, None, None]
    c = np.stack([cx, cz], -1)[:, None, :]
    bpos = c + rng.normal(0, 30, (b, 1, 2))
    pos = c + rng.normal(0, 1, (b, n, 2)) * spread
    to_ball = np.arctan2(cz[:, None] - pos[..., 1], cx[:, None] - pos[..., 0])
    theta = (to_ball + rng.normal(0, 0.6, (b, n)) + np.pi) % (2 * np.pi) - np.pi
    f32 = lambda a: jnp.asarray(np.asarray(a, np.float32))  # noqa: E731
    zi = jnp.zeros((b, n), jnp.int32)
    fish = FishState(pos=f32(pos), prev_pos=f32(pos), theta=f32(theta), prev_theta=f32(theta),
                     v=f32(rng.uniform(0, 350, (b, n))), vdir=f32(theta + rng.normal(0, 0.1, (b, n))),
                     omega=f32(np.zeros((b, n))), vcode=zi, tcode=zi, pre_vcode=zi, pre_tcode=zi, target_vcode=zi,
                     target_tcode=zi, tail=f32(rng.uniform(-0.6, 0.6, (b, n, 3))), init_phase=f32(np.zeros((b, n))))
    balls = BallState(pos=f32(bpos), v=f32(rng.uniform(0, 400, (b, 1))), vdir=f32(rng.uniform(-np.pi, np.pi, (b, 1))))
    order = np.tile(np.arange(n, dtype=np.int32), (b, 1))
    ex = rng.random(b) < 0.5
    order[ex] = np.concatenate([np.arange(f, n), np.arange(f)]).astype(np.int32)
    return fish, balls, jnp.asarray(order)


def recorded_play(b: int, seed: int = 3, mission: str = "match3v3"):  # noqa: ANN201
    """B pre-collision states of play: 32 60-s matches with noise are recorded (striker vs striker in 3v3,
    else the mission's parametric baseline in every slot), states are sampled every few cycles after
    kick-off, and each is advanced to just before its collision pass (decisions from the next recorded
    cycle, ``engine.before_collisions``). Returns (fish, balls, order)."""
    import jax
    import jax.numpy as jnp

    import strategies
    import urwpg_jax
    from urwpg_jax import engine
    from urwpg_jax.rollout import rollout

    m = urwpg_jax.make(mission, total_seconds=60)
    name = "striker" if mission == "match3v3" else strategies.parametric_for(m.name)
    p = strategies.get(name, mission=m)
    n, t = 32, 340
    tr = rollout(m, (p,) * m.num_teams, keys=jax.random.split(jax.random.PRNGKey(seed), n), num_cycles=t,
                 record=True, devices=1).trajectory
    ts = np.linspace(20, t - 1, -(-b // n)).astype(int)

    def take(a, shift: int = 0):  # noqa: ANN001, ANN202
        a = np.asarray(a)[:, ts + shift]
        return jnp.asarray(a.reshape((-1,) + a.shape[2:])[:b])

    states = jax.tree_util.tree_map(take, tr)
    dec = jnp.stack([take(tr.fish.target_vcode, 1), take(tr.fish.target_tcode, 1)], -1).reshape(
        b, m.num_teams, m.fish_per_team, 2)
    keys = jax.random.split(jax.random.PRNGKey(seed + 1), b)
    s, order = jax.vmap(lambda k, st, d: engine.before_collisions(m, k, st, d))(keys, states, dec)
    return s.fish, s.balls, order


def _time(fn, args, reps: int) -> tuple[float, float]:  # noqa: ANN001
    import jax

    t = time.perf_counter()
    jax.block_until_ready(fn(*args))
    compile_s = time.perf_counter() - t
    best, cpu = np.inf, np.inf
    for _ in range(reps):
        t, c = time.perf_counter(), time.process_time()
        jax.block_until_ready(fn(*args))
        best, cpu = min(best, time.perf_counter() - t), min(cpu, time.process_time() - c)
    _time.cpu = cpu  # the process CPU seconds of the fastest call (a shared machine: compare these)
    return compile_s, best


def live_fraction(params, fish, balls, order) -> dict[str, float]:  # noqa: ANN001
    """Share of (match, stage) columns whose gate passes, from the input poses (a crowd indicator)."""
    import jax.numpy as jnp

    from urwpg_jax.shapes import fish_shape

    b, n = fish.pos.shape[:2]
    shp = fish_shape(params.fish, fish.pos.reshape(-1, 2), fish.theta.reshape(-1), fish.tail.reshape(-1, 3))
    root = shp.root_center.reshape(b, n, 2)
    d = jnp.linalg.norm(root[:, :, None] - root[:, None], axis=-1)
    iu = np.triu_indices(n, 1)
    pair = float(jnp.mean(d[:, iu[0], iu[1]] <= 2 * params.fish.root_radius))
    db = jnp.linalg.norm(root - balls.pos[:, :1], axis=-1)
    ball = float(jnp.mean(db <= params.fish.root_radius + params.ball_radius))
    return {"pair": pair, "ball": ball}


def kernel_profile(params, c: int = 256) -> None:  # noqa: ANN001
    """Time the fish-fish, fish-ball and fish-border stage kernels alone on c crowded columns."""
    import jax

    from urwpg_jax import collisions_fast as CF

    fish, balls, _ = crowd(0, c)
    p, t, th, vd = fish.pos, fish.tail, fish.theta, fish.vdir

    def fa(i: int) -> list:  # x, z, th, vd, held x, z, th, three tail angles of fish i
        return [p[:, i, 0], p[:, i, 1], th[:, i], vd[:, i], p[:, i, 0], p[:, i, 1], th[:, i],
                t[:, i, 0], t[:, i, 1], t[:, i, 2]]

    v1x, v1z = CF._vel(fish.v[:, 0], vd[:, 0])
    b = fa(1)
    cases = {
        "fish-fish": (CF._pair_kernel, fa(0) + [v1x, v1z] + b[:4] + [fish.v[:, 1]] + b[4:]),
        "fish-ball": (CF._ball_kernel, fa(0) + [v1x, v1z, balls.pos[:, 0, 0], balls.pos[:, 0, 1], balls.v[:, 0],
                                                balls.vdir[:, 0]]),
        "fish-border": (CF._border_kernel, [fa(0)[k] for k in (0, 1, 2, 4, 5, 6, 7, 8, 9)]),
    }
    print(f"| stage kernel | C | compile s | ms/call | us per column-stage |")
    print("|---|---|---|---|---|")
    for name, (k, args) in cases.items():
        fn = jax.jit(lambda *a, k=k: k(params, *a))
        comp, dt = _time(fn, args, 7)
        print(f"| {name} | {c} | {comp:.1f} | {dt * 1e3:.2f} | {dt * 1e6 / c:.1f} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="B = 64, 256 and the default variant only")
    ap.add_argument("--devices", type=int, default=1, help="host CPU devices to shard the batch over (1 or 2)")
    ap.add_argument("--ref", action="store_true", help="also time the vmapped reference at B=32 (slow compile)")
    ap.add_argument("--batches", default=None, help="comma-separated batch sizes")
    ap.add_argument("--variants", default=None, help="comma-separated: compact, compact-root (root-circle gates only), "
                    "compact/4, select, cond")
    ap.add_argument("--kernels", action="store_true", help="also time each stage kernel alone (C=256 columns)")
    ap.add_argument("--scenes", choices=("crowd", "play"), default="crowd",
                    help="synthetic crowded scenes, or states recorded from striker-vs-striker play")
    ap.add_argument("--mission", default="match3v3",
                    help="with --scenes play: the mission played (its parametric baseline in every slot), its "
                         "obstacles and balls in the pass")
    ap.add_argument("--stages", action="store_true",
                    help="per stage kind: the pass with that kind's gates shut (collisions_fast.PROFILE_SKIP), "
                         "and with every gate shut (the fixed cost of gates, compaction and loops)")
    ap.add_argument("--kinds", default=None, help="with --stages: comma-separated stage kinds (default all)")
    ap.add_argument("--rounds", type=int, default=1, help="repeat the variants this many times, interleaved")
    args = ap.parse_args()
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
    from urwpg_jax import _xla_setup

    if args.devices > 1:
        _xla_setup.set_host_device_count(args.devices)
    import urwpg_jax  # noqa: F401  (XLA flags before jax)
    import jax
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    from urwpg_jax import collisions as R
    from urwpg_jax import collisions_fast as CF
    from urwpg_jax.params import Params

    params = Params.default(pose_noise=False, obs_noise=False)
    obstacles, radii = None, None
    if args.mission != "match3v3":
        if args.scenes != "play":
            ap.error("--mission needs --scenes play")
        m = urwpg_jax.make(args.mission)
        params, obstacles, radii = m.params, m.obstacles, m.ball_radii
    if args.kernels:
        kernel_profile(params)
    batches = [int(x) for x in args.batches.split(",")] if args.batches else (
        [64, 256] if args.quick else [64, 256, 1024, 4096])
    variants = args.variants.split(",") if args.variants else (
        ["compact"] if args.quick or args.stages else ["compact", "compact-root", "compact/2", "cond", "select"])
    kinds = ("pair", "pair2", "ball", "border", "rect", "round", "ball_obst", "ball_ball", "ball_border")
    some = tuple(args.kinds.split(",")) if args.kinds else kinds
    # every gate shut at once ("all", only without --kinds): XLA folds the shut stages away, so this is the
    # pass's floor (the state's layout changes, the loops), not the cost of the gates and the compaction
    skips = [frozenset()] + ([frozenset([k]) for k in some] + ([] if args.kinds else [frozenset(kinds)])
                             if args.stages else [])
    print(f"machine: {_cpu()}; jax {jax.__version__}; devices {jax.device_count()}; "
          f"XLA_FLAGS={os.environ.get('XLA_FLAGS', '')}")
    print(f"scenes: {args.scenes} ({args.mission})")
    print("| B | variant | skipped | devices | compile s | ms/call | CPU ms/call | fish-steps/s | live pair / ball gates |")
    print("|---|---|---|---|---|---|---|---|---|")
    fns: dict = {}
    for b in batches:
        fish, balls, order = crowd(0, b) if args.scenes == "crowd" else recorded_play(b, mission=args.mission)
        nf = fish.pos.shape[1]
        live = live_fraction(params, fish, balls, order)
        if args.devices > 1:
            mesh = Mesh(np.array(jax.devices()[: args.devices]), ("b",))
            shard = NamedSharding(mesh, PartitionSpec("b"))
            fish, balls, order = jax.device_put((fish, balls, order), shard)
        for rnd, var, skip in [(r, v, k) for r in range(args.rounds) for v in variants for k in skips]:
            gating, _, div = var.partition("/")
            sub = not gating.endswith("-root")  # "compact-root": gate on the root circles only
            gating = gating.removesuffix("-root")
            cap = CF.default_capacity(b) // int(div) if div else None
            CF.PROFILE_SKIP = skip  # read when the pass is traced: every variant compiles its own
            key = (b, var, skip)
            if key in fns:
                fn, comp = fns[key], 0.0
            elif args.devices > 1:
                # Each device runs the pass on its own half of the batch (no cross-device work).
                fn = jax.jit(jax.shard_map(
                    lambda f, bl, o, g=gating, c=cap, sg=sub: CF.resolve_batch_fast(
                        params, f, bl, o, obstacles, radii, gating=g,
                        capacity=None if c is None else c // args.devices, sub_gates=sg),
                    mesh=mesh, in_specs=PartitionSpec("b"), out_specs=PartitionSpec("b")))
            else:
                fn = jax.jit(lambda f, bl, o, g=gating, c=cap, sg=sub: CF.resolve_batch_fast(
                    params, f, bl, o, obstacles, radii, gating=g, capacity=c, sub_gates=sg))
            reps = 3 if b >= 1024 else 5
            c0, dt = _time(fn, (fish, balls, order), reps)
            if key not in fns:
                fns[key], comp = fn, c0
            CF.PROFILE_SKIP = frozenset()
            what = "all" if len(skip) > 1 else ",".join(skip) or "-"
            print(f"| {b} | {var} | {what} | {args.devices} | {comp:.1f} | {dt * 1e3:.2f} | {_time.cpu * 1e3:.2f} | "
                  f"{b * nf / dt:,.0f} | "
                  f"{live['pair']:.2f} / {live['ball']:.2f} |", flush=True)
    if args.ref:
        b = 32
        fish, balls, order = crowd(0, b)
        fn = jax.jit(jax.vmap(lambda f, bl, o: R.resolve(params, f, bl, o)))
        comp, dt = _time(fn, (fish, balls, order), 3)
        print(f"| {b} | reference vmap(resolve) | 1 | {comp:.1f} | {dt * 1e3:.2f} | {b * 6 / dt:,.0f} | |")


if __name__ == "__main__":
    main()
