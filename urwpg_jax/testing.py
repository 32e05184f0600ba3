"""Conformance checker that every mission must pass (shipped as library code so plug-ins can use it)."""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .match_state import MatchState
from .missions.base import Mission


def _leaves_spec(tree: Any) -> list[tuple[tuple[int, ...], Any]]:
    return [(tuple(x.shape), x.dtype) for x in jax.tree_util.tree_leaves(tree)]


def _assert_equal_trees(a: Any, b: Any, what: str) -> None:
    la, lb = jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)
    if jax.tree_util.tree_structure(a) != jax.tree_util.tree_structure(b):
        raise AssertionError(f"{what}: tree structures differ")
    for i, (x, y) in enumerate(zip(la, lb, strict=True)):
        if not np.array_equal(np.asarray(x), np.asarray(y)):
            raise AssertionError(f"{what}: leaf {i} differs")


def _assert_finite(state: MatchState, what: str) -> None:
    for i, x in enumerate(jax.tree_util.tree_leaves(state)):
        a = np.asarray(x)
        if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            raise AssertionError(f"{what}: leaf {i} has non-finite values")


def check_mission(mission: Mission, num_cycles: int = 6, batch: int = 2, seed: int = 0) -> None:
    """Raise AssertionError unless ``mission`` behaves as a mission must (any number of teams, balls and
    obstacles).

    Checks: ``init`` and ``step`` jit; every leaf keeps its shape and dtype (float32/int32/bool only) and stays
    finite over random decisions (including out-of-range gears, which must be clamped); ``vmap(step)`` equals a
    Python loop over matches; a ``done`` match absorbs further steps; the same key gives the same state; and,
    with pose noise on, different keys give different states.
    """
    f = mission.fish_per_team
    key = jax.random.key(seed)
    init = jax.jit(mission.init)
    step = jax.jit(mission.step)
    s0 = init(key)
    spec = _leaves_spec(s0)
    for shape, dtype in spec:
        if dtype not in (jnp.float32, jnp.int32, jnp.bool_):
            raise AssertionError(f"{mission.name}: state leaf of shape {shape} has dtype {dtype}; use float32/int32/bool")
    n, t = mission.num_fish, mission.num_teams
    if s0.scores.shape != (t,):
        raise AssertionError(f"{mission.name}: init has scores of shape {s0.scores.shape}, expected ({t},)")
    if s0.fish.pos.shape != (n, 2) or s0.balls.pos.shape != (mission.num_balls, 2):
        raise AssertionError(f"{mission.name}: init has {s0.fish.pos.shape} fish / {s0.balls.pos.shape} balls")
    kd, ks = jax.random.split(jax.random.key(seed + 1))
    decs = jax.random.randint(kd, (num_cycles, batch, t, f, 2), -2, 18, jnp.int32)
    skeys = jax.random.split(ks, num_cycles * batch).reshape(num_cycles, batch)

    # a Python loop over matches, every state checked
    looped = []
    for b in range(batch):
        s = init(jax.random.key(seed + 10 + b))
        for t in range(num_cycles):
            s = step(skeys[t, b], s, decs[t, b])
            if _leaves_spec(s) != spec:
                raise AssertionError(f"{mission.name}: step changed leaf shapes/dtypes at cycle {t + 1}")
            _assert_finite(s, f"{mission.name} cycle {t + 1}")
            gear = np.asarray(s.fish.target_vcode), np.asarray(s.fish.target_tcode)
            if any(g.min() < 0 or g.max() > 15 for g in gear):
                raise AssertionError(f"{mission.name}: decisions were not clamped to 0..15")
        looped.append(s)

    # vmap equals the loop
    vinit = jax.jit(jax.vmap(mission.init))
    vstep = jax.jit(jax.vmap(mission.step))
    sb = vinit(jnp.stack([jax.random.key(seed + 10 + b) for b in range(batch)]))
    for t in range(num_cycles):
        sb = vstep(skeys[t], sb, decs[t])
    for b in range(batch):
        _assert_equal_trees(jax.tree_util.tree_map(lambda x, i=b: x[i], sb), looped[b],
                            f"{mission.name}: vmap(step) vs loop, match {b}")

    # a finished match absorbs further steps
    finished = looped[0].replace(done=jnp.asarray(True))
    _assert_equal_trees(step(skeys[0, 0], finished, decs[0, 0]), finished, f"{mission.name}: done absorbs")

    # same key, same result; different keys differ when there is noise
    a = step(skeys[0, 1], looped[0], decs[0, 1])
    b2 = step(skeys[0, 1], looped[0], decs[0, 1])
    _assert_equal_trees(a, b2, f"{mission.name}: same key")
    if mission.params.pose_noise:
        moving = looped[0].replace(fish=looped[0].fish.replace(v=looped[0].fish.v + 100.0,
                                                               omega=looped[0].fish.omega + 0.1))
        c1 = step(skeys[1, 0], moving, decs[0, 1])
        c2 = step(skeys[1, 1], moving, decs[0, 1])
        if np.array_equal(np.asarray(c1.fish.pos), np.asarray(c2.fish.pos)):
            raise AssertionError(f"{mission.name}: different keys gave the same noisy poses")
