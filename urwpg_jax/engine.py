"""One server cycle of the original (``MissionSvr.NextStepProcessDetail``, spec 2.1), for one match.

Order: ``RemainingCycles--`` -> ``SetDecisionsToFishes`` (clamped 0..15; a mission may override fish, as
花样游泳's server-driven fish 0 and 生存挑战's speed cap) -> fish locomotion (pose, then speeds, with
``GlobalInterference`` pose noise) -> ball locomotion -> collisions (``collisions.resolve``, fish in
TeamsRef order) -> the mission's control rules -> the tail animation that ``RoboFish.Draw`` would run
(``DeflectionAngleOfJoint1`` of the TargetTactic at the post-rules clock, straightened when a message box was
shown), after which ``pause_needed`` is cleared as the server does. A finished match (``done``) is an absorbing
no-op; a match also finishes after a cycle that leaves ``RemainingCycles < 0`` (the server's loop stops then).
The strategies' next decisions are not part of the step (see :mod:`urwpg_jax.rollout`).

Exceptions of the original: where the original's step throws (a mission's collision routine or rule indexing
past a list), its server catches the exception and skips the rest of the cycle. The collision pass or the
rules then set ``contacts.aborted``: the work after the throw point is discarded (the rules when the pass
threw), ``Draw`` does not animate the tails, ``IsPauseNeeded`` is not cleared, and the strategies are not
called (so the decisions in force stay, :mod:`urwpg_jax.rollout`).

Noise: one ``GlobalInterference`` draw per fish and per ball from ``key`` (the original shares one
tick-seeded draw between everything computed in the same millisecond; a seeded port cannot reproduce that).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import jax
import jax.numpy as jnp

from .ball import update_ball
from .fish import locomotion, pose_noise
from .match_state import MatchState, teams_ref_order
from .shapes import tail_angles
from .params import Params
from .state import F32, Contacts, FishState


class Mission(Protocol):
    """What the engine needs of a mission (:class:`urwpg_jax.missions.base.Mission` implements it; the
    engine does not import the missions, which build on it)."""

    name: str
    params: Params
    num_teams: int
    fish_per_team: int
    collide: Any
    can_abort: bool

    @property
    def obstacles(self) -> Any: ...

    @property
    def ball_radii(self) -> tuple[int, ...]: ...

    def set_decisions(self, state: MatchState, decisions: jax.Array, key: jax.Array) -> FishState: ...

    def apply_rules(self, state: MatchState) -> MatchState: ...

# (params, fish, balls, order, obstacles, ball_radii) -> (fish, balls, Contacts)
CollideFn = Callable[..., tuple[Any, Any, Contacts]]

USE_FAST_COLLISIONS = True  # the batch-last kernel (collisions_fast): bit-identical, tests/test_collisions_fast.py


def no_collisions(params: Any, fish: Any, balls: Any, order: jax.Array, obstacles: Any = None,
                  ball_radii: Any = None) -> tuple[Any, Any, Contacts]:
    """An identity collision pass (for rule tests where collisions are irrelevant)."""
    return fish, balls, Contacts.none(fish, balls.pos.shape[-2])


def default_collide() -> CollideFn:
    """``urwpg_jax.collisions.resolve`` (imported lazily so the engine loads without it)."""
    from . import collisions  # noqa: PLC0415

    return collisions.resolve


def _check_decisions(mission: Mission, decisions: jax.Array, batch: tuple[int, ...] = ()) -> jax.Array:
    t, f = mission.num_teams, mission.fish_per_team
    decisions = jnp.asarray(decisions)
    if decisions.shape != (*batch, t, f, 2):
        raise ValueError(f"decisions: expected shape {(*batch, t, f, 2)} [slot, fish, VCode/TCode] for "
                         f"{mission.name} ({t} team(s) of {f}), got {decisions.shape}; pass one [VCode, TCode] "
                         "per fish of every strategy slot")
    return decisions


def before_collisions(mission: Mission, key: jax.Array, state: MatchState, decisions: jax.Array
                      ) -> tuple[MatchState, jax.Array]:
    """Clock, decisions, fish and ball locomotion of one match; returns (state, TeamsRef fish order (N,))."""
    params = mission.params
    t, f = mission.num_teams, mission.fish_per_team
    k_fish, k_ball = jax.random.split(key)
    s = state.replace(remaining_cycles=state.remaining_cycles - 1)
    # The server-side draws (花样游泳's fish 0) get a key of their own, leaving the pose-noise stream as is.
    fish = mission.set_decisions(s, decisions.reshape(t * f, 2), jax.random.fold_in(key, 2))
    fish = locomotion(params, fish, pose_noise(params, k_fish, fish.v, fish.omega))
    m = s.balls.pos.shape[0]
    zero_m = jnp.zeros((m,), F32)
    balls = update_ball(params, s.balls, pose_noise(params, k_ball, zero_m, zero_m)[:, 2])
    return s.replace(fish=fish, balls=balls), teams_ref_order(s.exchanged, f, t)


def _select(cond: jax.Array, a: Any, b: Any) -> Any:
    return jax.tree_util.tree_map(lambda x, y: jnp.where(cond, x, y), a, b)


def after_collisions(mission: Mission, state: MatchState, contacts: Contacts) -> MatchState:
    """The mission's rules, then the tail animation, for one match after its collision pass."""
    params = mission.params
    s = state.replace(contacts=contacts)
    ruled = mission.apply_rules(s)
    if mission.can_abort:  # the pass threw: ProcessControlRules never ran
        ruled = _select(contacts.aborted, s, ruled)
    fs = ruled.fish
    tail = tail_angles(fs.target_vcode, fs.target_tcode, ruled.cycle(params.ms_per_cycle), params.ms_per_cycle,
                       fs.init_phase, clear=ruled.pause_needed)
    # RoboFish.Draw animates the tail only while the mission runs: the cycle that ends the match keeps the
    # previous angles (recorded in match3v3_goal_600 and match3v3_rules_clutch).
    keep = ruled.done
    pause = jnp.zeros((), bool)
    if mission.can_abort:  # a cycle that threw skips Draw and the server's pause click
        keep = keep | ruled.contacts.aborted
        pause = ruled.contacts.aborted & ruled.pause_needed
    tail = jnp.where(keep, fs.tail, tail)
    # The server's SimulationLoop stops before a cycle once RemainingCycles < 0 (missions whose time-up
    # handler leaves IsRunning set, e.g. 带球接力 and 水球斯诺克, play one cycle at RemainingCycles -1).
    done = ruled.done | (ruled.remaining_cycles < 0)
    return ruled.replace(fish=fs.replace(tail=tail), pause_needed=pause, done=done)


def step(mission: Mission, key: jax.Array, state: MatchState, decisions: jax.Array) -> MatchState:
    """Advance one match by one cycle.

    Args:
      mission: the (static) mission; supplies params, rules, obstacles and the collision function.
      key: PRNG key for this cycle's pose noise (unused when ``params.pose_noise`` is off).
      state: the match.
      decisions: (T, F, 2) integer [VCode, TCode] by strategy slot, the decisions in force this cycle
        (out-of-range gears are clamped to 0..15 as ``SetDecisionsToFishes`` does).
    Returns: the state after the cycle (unchanged if ``state.done``).
    """
    decisions = _check_decisions(mission, decisions)
    collide = mission.collide if mission.collide is not None else default_collide()

    def live(s: MatchState) -> MatchState:
        s, order = before_collisions(mission, key, s, decisions)
        fish, balls, contacts = collide(mission.params, s.fish, s.balls, order, mission.obstacles,
                                        mission.ball_radii)
        return after_collisions(mission, s.replace(fish=fish, balls=balls), contacts)

    return jax.lax.cond(state.done, lambda s: s, live, state)


def default_collide_batch() -> CollideFn:
    """The batched collision pass: the fast batch-last kernel when present, else ``vmap(collisions.resolve)``."""
    if USE_FAST_COLLISIONS:
        from .collisions_fast import resolve_batch_fast  # noqa: PLC0415

        return resolve_batch_fast
    from . import collisions  # noqa: PLC0415

    return collisions.resolve_batch


def step_batch(mission: Mission, keys: jax.Array, states: MatchState, decisions: jax.Array) -> MatchState:
    """Advance B matches by one cycle: ``vmap`` of :func:`step` with the collision pass batched as a whole.

    The collision narrow phase dominates a faithful step, and runs far faster written across the batch than
    vmapped per match (spec/performance.md), so the step is split around it. Results equal ``vmap(step)``.

    Args: keys: (B,) keys. states: MatchState with leading axis B. decisions: (B, T, F, 2).
    """
    b = keys.shape[0]
    decisions = _check_decisions(mission, decisions, (b,))
    if mission.collide is not None:  # a custom per-match collision function: plain vmap
        return jax.vmap(lambda k, s, d: step(mission, k, s, d))(keys, states, decisions)
    collide = default_collide_batch()
    s, order = jax.vmap(lambda k, st, d: before_collisions(mission, k, st, d))(keys, states, decisions)
    fish, balls, contacts = collide(mission.params, s.fish, s.balls, order, mission.obstacles,
                                    mission.ball_radii)
    new = jax.vmap(lambda st, c: after_collisions(mission, st, c))(s.replace(fish=fish, balls=balls), contacts)
    done = states.done

    def keep(old: jax.Array, nw: jax.Array) -> jax.Array:  # a finished match absorbs the step
        return jnp.where(done.reshape((b,) + (1,) * (old.ndim - 1)), old, nw)

    return jax.tree_util.tree_map(keep, states, new)
