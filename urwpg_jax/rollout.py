"""Batched, fixed-length match rollouts: a loop over cycles, ``vmap`` over matches.

A closed-loop rollout without a trajectory (what search and tournaments play) runs as separately compiled
programs in a host loop (:mod:`urwpg_jax.programs`: the mission's physics compiled once per shard size,
one program per policy, any match length); with ``record=True`` or open-loop ``decisions`` the whole
rollout is one ``lax.scan`` program (:func:`_run_batch`). Both give the same results, bit for bit.

With several local devices (the ``urwpg`` command makes one host CPU device per core) the batch is split
across them with ``shard_map``; the results are the same, since matches never interact.

Each match has its own key. A finished match stops changing (the engine's step is an absorbing no-op once
``done``), so every match of a batch runs the same number of cycles and stays aligned. A mission has one or two
teams (strategy slots); ``policies`` has one per slot. A cycle in which the original's step threw
(``state.aborted``) calls no strategy: the decisions in force and the policy states stay.

Timing of decisions, as in the original's server loop: the decisions computed from the state at the end of
cycle k (after the rules) take effect in cycle k+1. As in the original, the first cycle runs the
``ResetDecision`` values V0/T7 and the strategies are first called after it (``initial_decisions="rest"``, the
default); ``initial_decisions="observe"`` instead takes the first cycle's decisions from the initial state. With ``decisions=`` given (open-loop replay), ``decisions[:, t]`` is
applied in cycle t+1 and no policy is called.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp

from . import engine
from .match_state import MatchState
from .missions.base import Mission
from .observe import observe
from .policy import Policy
from .programs import _gspmd, _Program, _same_structure  # noqa: F401  (_gspmd: tests)
from .state import I32

DEFAULT_GOAL_CAPACITY = 32
# Closed-loop rollouts without a trajectory run as separately compiled programs (urwpg_jax.programs); False:
# everything as one scan program per (policies, B, T), as before (kept for record=True and open-loop replay).
SPLIT_PROGRAMS = True


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class RolloutResult:
    """Outcome of B matches of T cycles; S = strategy slots (teams) of the mission, 1 or 2.

    Attributes:
      scores: (B, S) int32 score per strategy slot at the end (``Para.Score``).
      winner: (B,) int32 slot ahead at the end (``Mission.winner``: the higher score, or the mission's tie-break),
        -1 for a draw, an unfinished tie, or a one-team mission.
      measure: (B, S) float32 the mission's own result per slot (``Mission.measure``; the score by default,
        e.g. balls in holes, catches, trips; higher is better).
      goal_cycles: (B, G) int32 cycle (1..T) of each scoring event in order, -1 padding (events beyond G are
        dropped); an event is a cycle in which a slot's score rose.
      goal_slots: (B, G) int32 slot of each scoring event, -1 padding.
      fouls: (B, S) int32 fouls called against each slot (0 in missions without fouls).
      done: (B,) bool the match finished within T cycles.
      final: MatchState with leading axis B, the last state.
      trajectory: MatchState with leading axes (B, T+1) (initial state, then each cycle), or None.
      progress: (B, S) float32 the mean over the T cycles of ``Mission.progress`` (with ``progress=True``).
    """

    scores: jax.Array
    winner: jax.Array
    goal_cycles: jax.Array
    goal_slots: jax.Array
    fouls: jax.Array
    done: jax.Array
    final: MatchState
    trajectory: MatchState | None = None
    measure: jax.Array | None = None
    progress: jax.Array | None = None


def _goal_table(scores_t: jax.Array, capacity: int, initial: jax.Array | None = None
                ) -> tuple[jax.Array, jax.Array]:
    """From per-cycle scores (T, S) to (goal_cycles (G,), goal_slots (G,)) of the scoring events, -1 padded.

    An event is a (cycle, slot) whose score rose from the previous cycle (from ``initial`` (S,) for cycle 1);
    events are ordered by cycle, then slot.
    """
    prev = jnp.concatenate([(jnp.zeros_like(scores_t[:1]) if initial is None else initial[None]),
                            scores_t[:-1]], axis=0)
    rose = (scores_t > prev).reshape(-1)  # (T * S,) in (cycle, slot) order
    rank = jnp.cumsum(rose.astype(I32)) - 1
    idx = jnp.arange(rose.shape[0], dtype=I32)
    s = scores_t.shape[1]
    slot_of = jnp.where(rose & (rank < capacity), rank, capacity)  # out-of-range rows are dropped
    cycles = jnp.full((capacity + 1,), -1, I32).at[slot_of].set(idx // s + 1, mode="drop")
    slots = jnp.full((capacity + 1,), -1, I32).at[slot_of].set(idx % s, mode="drop")
    return cycles[:capacity], slots[:capacity]


def _decide(mission: Mission, policies: tuple[Policy, ...], pparams: tuple[Any, ...], state: MatchState,
            key: jax.Array, pstate: tuple[Any, ...]) -> tuple[jax.Array, tuple[Any, ...]]:
    keys = jax.random.split(key, 4)  # slot s: observation noise keys[2s], policy keys[2s + 1]
    slots = range(mission.num_teams)
    info = mission.public_info(state)
    obs = [observe(mission.params, state, s, keys[2 * s], info) for s in slots]
    if len(policies) == 2 and policies[0] is policies[1] and _same_structure(pparams[0], pparams[1]) and \
            _same_structure(pstate[0], pstate[1]):
        # One policy in both slots: decide for both with one vmapped instance (half the policy's compile time).
        def stack(*xs: Any) -> Any:
            return jax.tree_util.tree_map(lambda a, b: jnp.stack([a, b]), *xs)

        d, ps = jax.vmap(policies[0].decide)(stack(*pparams), stack(*obs), keys[1::2], stack(*pstate))
        return jnp.asarray(d).astype(I32), (jax.tree_util.tree_map(lambda x: x[0], ps),
                                            jax.tree_util.tree_map(lambda x: x[1], ps))
    out, new_ps = [], []
    for s in slots:
        d, ps = policies[s].decide(pparams[s], obs[s], keys[2 * s + 1], pstate[s])
        out.append(jnp.asarray(d).astype(I32))
        new_ps.append(ps)
    return jnp.stack(out), tuple(new_ps)


def _run_batch(mission: Mission, policies: tuple[Policy, ...] | None, num_cycles: int, record: bool,
               initial_decisions: str, goal_capacity: int, batched: tuple[bool, ...], keys: jax.Array,
               pparams: tuple[Any, ...], dec_seq: jax.Array | None, progress: bool = False
               ) -> tuple[Any, ...]:
    """B matches in lockstep: a scan over cycles of :func:`engine.step_batch` (the collision pass is batched
    as a whole), with the per-match parts vmapped. Keys derive per match exactly as for one match alone."""
    f, nt = mission.fish_per_team, mission.num_teams
    b = keys.shape[0]
    split3 = jax.vmap(lambda k: jax.random.split(k, 3))(keys)
    k_init, k_first, k_run = split3[:, 0], split3[:, 1], split3[:, 2]
    state0 = jax.vmap(mission.init)(k_init)
    rest = jnp.tile(jnp.array([0, 7], I32), (b, nt, f, 1))
    pp_axes = tuple(0 if x else None for x in batched)

    def decide(state: MatchState, key: jax.Array, ps: tuple[Any, ...]) -> tuple[jax.Array, tuple[Any, ...]]:
        return jax.vmap(lambda st, k, p, pp: _decide(mission, policies, pp, st, k, p),  # type: ignore[arg-type]
                        in_axes=(0, 0, 0, pp_axes))(state, key, ps, tuple(pparams))

    if policies is not None:
        one_ps = tuple(p.init_state(f) for p in policies)
        pstate = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (b, *jnp.shape(x))), one_ps)
        d0, pstate = decide(state0, k_first, pstate) if initial_decisions == "observe" else (rest, pstate)
    else:
        pstate, d0 = tuple(() for _ in range(nt)), rest

    def body(carry: tuple[Any, ...], xs: tuple[jax.Array, Any]) -> tuple[tuple[Any, ...], Any]:
        state, d, ps, acc = carry
        k, d_given = xs
        kk = jax.vmap(jax.random.split)(k)
        k_step, k_dec = kk[:, 0], kk[:, 1]
        if dec_seq is not None:
            d = d_given
        new = engine.step_batch(mission, k_step, state, d)
        if policies is not None:
            d_new, ps_new = decide(new, k_dec, ps)
            if mission.can_abort:  # a cycle that threw calls no strategy: decisions and memory stay
                ab = new.contacts.aborted
                d_new = jnp.where(ab[:, None, None, None], d, d_new)
                ps_new = jax.tree_util.tree_map(
                    lambda o, n_: jnp.where(ab.reshape((b,) + (1,) * (o.ndim - 1)), o, n_), ps, ps_new)
            d, ps = d_new, ps_new
        out = (new.scores, new) if record else (new.scores,)
        if progress:
            acc = acc + jax.vmap(mission.progress)(new)
        return (new, d, ps, acc), out

    step_keys = jnp.swapaxes(jax.vmap(lambda k: jax.random.split(k, num_cycles))(k_run), 0, 1)  # (T, B)
    dec_t = jnp.swapaxes(dec_seq, 0, 1) if dec_seq is not None else jnp.zeros((num_cycles, b), I32)
    acc0 = jnp.zeros((b, nt), jnp.float32)
    (final, _, _, acc), outs = jax.lax.scan(body, (state0, d0, pstate, acc0), (step_keys, dec_t))
    scores_bt = jnp.swapaxes(outs[0], 0, 1)  # (B, T, S)
    goal_cycles, goal_slots = jax.vmap(lambda sc, s0: _goal_table(sc, goal_capacity, s0))(scores_bt,
                                                                                           state0.scores)
    traj = None
    if record:
        traj = jax.tree_util.tree_map(lambda a, t: jnp.concatenate([a[:, None], jnp.swapaxes(t, 0, 1)], axis=1),
                                      state0, outs[1])
    s = final.scores
    winner = jax.vmap(mission.winner)(final).astype(I32)  # the higher score, or the mission's tie-break
    fouls = getattr(final.rules, "fouls", None)
    fouls = jnp.zeros((b, nt), I32) if fouls is None else fouls
    measure = jax.vmap(mission.measure)(final)
    prog = acc / jnp.float32(num_cycles) if progress else None
    return s, winner, goal_cycles, goal_slots, fouls, final.done, final, traj, measure, prog


_CACHE: dict[Any, Any] = {}


def split_devices(batch: int, devices: int | None = None) -> int:
    """How many local devices a batch of ``batch`` matches is split across: the most, up to ``devices``
    (None: all of them, e.g. the host CPU devices the ``urwpg`` command asks XLA for, one per core), that
    divide the batch evenly. Matches never interact, so the split changes no result."""
    avail = len(jax.local_devices())
    if devices is not None and not 1 <= int(devices) <= avail:
        raise ValueError(f"rollout: devices={devices} must be in 1..{avail} (the local JAX devices); for more "
                         f"host CPU devices set XLA_FLAGS=--xla_force_host_platform_device_count=N before JAX starts")
    n = avail if devices is None else int(devices)
    while batch % n:
        n -= 1
    return n


def _compiled(mission: Mission, policies: tuple[Policy, ...] | None, num_cycles: int, record: bool,
              initial_decisions: str, goal_capacity: int, batched: tuple[bool, ...], open_loop: bool,
              devices: int, progress: bool = False) -> Any:
    """The jitted rollout, a function of (keys, policy params per slot) plus the decisions when open-loop; with
    devices > 1 each device plays its share of the matches (``shard_map``). Returns (function, the input
    shardings to place its arguments with, or None on one device)."""
    key = (mission, policies, num_cycles, record, initial_decisions, goal_capacity, batched, open_loop, devices,
           progress)
    hit = _CACHE.get(key)
    if hit is None:
        nt = mission.num_teams

        def run(keys: jax.Array, *rest: Any) -> Any:
            pp, dec = rest[:nt], (rest[nt] if open_loop else None)
            return _run_batch(mission, policies, num_cycles, record, initial_decisions, goal_capacity, batched,
                              keys, pp, dec, progress)
        if devices == 1:
            hit = (_Program("rollout", jax.jit(run), mission, None, 1), None)
        else:
            import numpy as np
            from jax.sharding import Mesh, NamedSharding
            from jax.sharding import PartitionSpec as P

            mesh = Mesh(np.array(jax.local_devices()[:devices]), ("batch",))
            specs = (P("batch"),) + tuple(P("batch") if bt else P() for bt in batched)
            specs += (P("batch"),) if open_loop else ()
            # check_vma=False: the loops start from replicated constants that become per-match values
            fn = jax.jit(jax.shard_map(run, mesh=mesh, in_specs=specs, out_specs=P("batch"), check_vma=False))
            hit = (_Program("rollout", fn, mission, None, devices), tuple(NamedSharding(mesh, sp) for sp in specs))
        _CACHE[key] = hit
    return hit


def compiled_rollout(mission: Mission, policies: tuple[Policy, ...], num_cycles: int, devices: int
                     ) -> tuple[Any, tuple[Any, ...] | None]:
    """The closed-loop rollout that :func:`rollout` runs (default options, unbatched policy params), for
    callers that time its compile apart (``urwpg bench``: ``fn.compile(*args)``): ``fn(keys, *params)``
    (one params pytree per slot) returns (scores, winner, goal_cycles, goal_slots, fouls, done, final,
    trajectory, measure, progress); the shardings (None on one device) place its arguments on the devices."""
    pols = tuple(policies)
    return _compiled(mission, pols, int(num_cycles), False, "rest", DEFAULT_GOAL_CAPACITY,
                     (False,) * len(pols), False, int(devices))


def rollout(mission: Mission, policies: tuple[Policy, ...] | None = None,
            policy_params: tuple[Any, ...] | None = None, keys: jax.Array | None = None,
            num_cycles: int | None = None, record: bool = False, decisions: jax.Array | None = None,
            policy_params_batched: tuple[bool, ...] | None = None, initial_decisions: str = "rest",
            goal_capacity: int = DEFAULT_GOAL_CAPACITY, devices: int | None = None,
            progress: bool = False) -> RolloutResult:
    """Play B matches for a fixed number of cycles.

    Args:
      mission: the mission (static; one compile per mission, policies, B, T and flags).
      policies: one policy per strategy slot (two in two-team missions, one in one-team missions; a single
        Policy is accepted for one-team missions); ignored when ``decisions`` is given.
      policy_params: their parameter pytrees (default: each policy's ``default_params``).
      keys: (B,) PRNG keys, one per match (pose noise, observation noise, policy randomness).
      num_cycles: T (default :attr:`Mission.match_cycles`: the normal time, ``total_seconds * 1000 / ms``,
        plus the server's cycle at RemainingCycles -1 in the missions that play it, as ``reference.Match`` does).
      record: also return the (B, T+1) trajectory.
      decisions: (B, T, S, F, 2) integer decisions for open-loop replay (``decisions[:, t]`` acts in cycle
        t+1).
      policy_params_batched: per slot, whether its params have a leading B axis (e.g. a CMA-ES population).
      initial_decisions: "rest" (the first cycle runs V0/T7, as in the original server, whose strategies are
        first called after cycle 1) or "observe" (the first cycle's decisions come from the initial state).
      goal_capacity: G, the number of scoring events kept in ``goal_cycles``/``goal_slots``.
      devices: split the batch across up to this many local devices (None: all; see :func:`split_devices`).
        The ``urwpg`` command gives XLA one host CPU device per core; a plain Python process has one.
      progress: also return the mean of ``Mission.progress`` over the cycles (a shaping signal for search).
    """
    if keys is None:
        raise ValueError("rollout: keys is required, a (B,) array of PRNG keys (e.g. jax.random.split(key, B))")
    keys = jnp.asarray(keys)
    if keys.ndim != 1 and not (keys.ndim == 2 and keys.shape[-1] == 2):
        raise ValueError(f"rollout: keys must have shape (B,) (typed keys) or (B, 2) (raw), got {keys.shape}")
    b = keys.shape[0]
    t = mission.match_cycles if num_cycles is None else int(num_cycles)
    if t < 1:
        raise ValueError(f"rollout: num_cycles={num_cycles} must be >= 1")
    if initial_decisions not in ("observe", "rest"):
        raise ValueError(f"rollout: initial_decisions={initial_decisions!r} must be 'observe' or 'rest'")
    f, nt = mission.fish_per_team, mission.num_teams
    open_loop = decisions is not None
    if open_loop:
        decisions = jnp.asarray(decisions)
        if decisions.shape != (b, t, nt, f, 2):
            raise ValueError(f"rollout: decisions must have shape (B, T, S, F, 2) = {(b, t, nt, f, 2)}, got "
                             f"{decisions.shape}")
        decisions = decisions.astype(I32)
        pols = None
        pp: tuple[Any, ...] = tuple(() for _ in range(nt))
        batched: tuple[bool, ...] = (False,) * nt
    else:
        if isinstance(policies, Policy):
            policies = (policies,)
        if policies is None or len(policies) != nt:
            got = "none" if policies is None else len(policies)
            raise ValueError(f"rollout: {mission.name} has {nt} strategy slot(s); give {nt} policies (got {got}) "
                             "or an open-loop decisions array")
        pols = tuple(policies)
        pp = tuple(policy_params) if policy_params is not None else tuple(p.default_params for p in pols)
        if len(pp) != nt:
            raise ValueError(f"rollout: policy_params has {len(pp)} entries; give one per slot ({nt})")
        batched = (False,) * nt if policy_params_batched is None else tuple(bool(x) for x in policy_params_batched)
        if len(batched) != nt:
            raise ValueError(f"rollout: policy_params_batched has {len(batched)} entries; give one per slot ({nt})")
    if not open_loop and not record and SPLIT_PROGRAMS:
        # closed loop without a trajectory: physics, policies and bookkeeping as separate programs, so a new
        # strategy pair, batch size or match length reuses the mission's compiled physics (urwpg_jax.programs)
        from . import programs

        split_devices(b, devices)  # refuses more devices than JAX has
        n_dev = len(jax.local_devices()) if devices is None else int(devices)
        s, w, gc, gs, fouls, done, final, traj, measure, prog = programs.run(
            mission, pols, pp, batched, keys, t, initial_decisions, goal_capacity, n_dev, bool(progress))
        return RolloutResult(scores=s, winner=w, goal_cycles=gc, goal_slots=gs, fouls=fouls, done=done,
                             final=final, trajectory=None, measure=measure, progress=prog)
    n_dev = split_devices(b, devices)
    fn, shardings = _compiled(mission, pols, t, record, initial_decisions, goal_capacity, batched,
                              open_loop, n_dev, bool(progress))
    args = (keys, *pp) + ((decisions,) if open_loop else ())
    if shardings is not None:  # place each input on the mesh (batched ones split, the rest replicated)
        args = tuple(jax.device_put(a, sh) for a, sh in zip(args, shardings, strict=True))
    s, w, gc, gs, fouls, done, final, traj, measure, prog = fn(*args)
    return RolloutResult(scores=s, winner=w, goal_cycles=gc, goal_slots=gs, fouls=fouls, done=done, final=final,
                         trajectory=traj, measure=measure, progress=prog)
