"""花样游泳 (``Match/MatchSynchronisedSwimming.cs``): one team of 10 fish, 4500 x 3000 pool, no balls.

Field: the 4500 x 3000 pool without goal blocks (:data:`~urwpg_jax.params.FIELD_4500_NO_GOALS`).

Placement (``ResetTeamsAndFishes``): every fish at random, ``x = random.Next(minX, maxX)``,
``z = random.Next(minZ, maxZ)`` (upper bounds exclusive), ``BodyDirectionRad = ToRadians(random.Next(0, 360))``
(float32 ``deg * 0.0174532924f``, in [0, 2 pi), not wrapped), with minX = Left + GoalDepth + R = -1916,
maxX = 1916, minZ = Top + R = -1316, maxZ = 1316 (R = ``CollisionModelRadiusMm`` = 184). Here the draws come
from the match key; fish may overlap, as in the original. ``InitPhase = 5 j``.

Fish 0 is driven by the server (``Mission.SetDecisionsToFishes``, where the mission name is 花样游泳): its
strategy decision is ignored and, each cycle, with ``count`` the static counter of ``Mission``
(initially 400; decremented at the start of every ``SetDecisionsToFishes`` and set back to 400 after it once
it is below 0, so it runs 399, 398, ..., 0, -1, 399, ...):

- fish 0 inside the box Left+400 <= x <= Right-400, Top+400 <= z <= Bottom-400 (its position before this
  cycle's locomotion): ``VCode = random.Next(0, 10)`` and ``TCode = random.Next(0, 7)`` while count < 200, else
  ``random.Next(8, 15)`` (it turns one way for 200 cycles, the other way for 201);
- outside the box: V4/T1 (a slow left turn, back towards the inside).

The original draws from a fresh ``System.Random()`` (seeded by the clock) in every call; here the draws come from
the key ``set_decisions`` is given (a key of its own per cycle, :func:`urwpg_jax.engine.before_collisions`).
``server_drive=False`` turns this off: fish 0 then follows its strategy's decision like the others, so a recorded
run replays exactly from its ``TargetTactic`` codes. The other fish are clamped to 0..15 as usual.

Rules (``ProcessControlRules`` = ``GameOverHandler``): at ``RemainingCycles <= 0`` the "Time Over!" message box.
The original never sets ``IsRunning`` false: its server's loop plays one more cycle, at RemainingCycles -1,
and stops (the engine does the same, as in 带球接力). The box's ``IsPauseNeeded`` makes ``Draw`` straighten
the tails (recorded in mission_synchro_600, at RemainingCycles 0). ``Para.Score`` is -1 (not shown). No HtMissionVariables.

Exceptions: none of the original's step throws in this mission (no ``can_abort``; no exception in the
recorded runs).

Measure (ours; the original's routine is judged by referees): "clean swimming", the fraction of the fish-cycles
of fish 1-9 in which the fish swam (``VelocityMmPs`` >= 50 mm/s) without touching another fish or the wall
(no ``FISH_FISH``/``FISH_POOL`` this cycle). A team that holds a formation in motion scores near 1, an idle or
colliding one near 0. Kept in ``rules.clean_swim`` (fish-cycles) and ``rules.cycles``.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from ..fish import set_decisions as clamp_decisions
from ..match_state import MatchState
from ..ops import where
from ..params import FIELD_4500_NO_GOALS, FieldGeometry
from ..rules.common import message_box
from ..state import F32, I32, FishState
from .base import Mission

COUNT_START = 400  # Mission.count's initial value (a static field of Common/Mission.cs)
COUNT_SWITCH = 200  # count < 200: left turns (TCode 0..6), else right turns (8..14)
EDGE_MM = 400  # fish 0 is driven at random only this far inside the walls
OUTSIDE_CODES = (4, 1)  # V4/T1 outside that box
DEG_TO_RAD_F = np.float32(0.0174532924)  # XNA MathHelper.ToRadians
SWIM_MMPS = 50.0  # "swimming" for the clean-swimming measure


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class SynchroRules:
    """The mission's counters.

    Attributes:
      count: () int32 ``Mission.count`` after this cycle's ``SetDecisionsToFishes`` (400 at the start).
      clean_swim: () int32 fish-cycles of fish 1-9 swimming without contact (the measure; not in the original).
      cycles: () int32 cycles played (the measure's denominator).
    """

    count: jax.Array
    clean_swim: jax.Array
    cycles: jax.Array

    def replace(self, **changes: jax.Array) -> SynchroRules:
        return dataclasses.replace(self, **changes)

    @staticmethod
    def start() -> SynchroRules:
        return SynchroRules(count=jnp.asarray(COUNT_START, I32), clean_swim=jnp.zeros((), I32),
                            cycles=jnp.zeros((), I32))


def next_count(count: jax.Array) -> jax.Array:
    """() int32 ``count`` as ``SetDecisionsToFishes`` uses it this cycle (decremented first)."""
    return (count - 1).astype(I32)


def server_codes(key: jax.Array, pos0: jax.Array, count: jax.Array, field: FieldGeometry) -> jax.Array:
    """(2,) int32 fish 0's TargetTactic as the server sets it.

    Args: key: this cycle's server key; pos0: (2,) fish 0's position before the locomotion [mm]; count: ()
      int32 the decremented counter; field: the pool.
    """
    kv, kt = jax.random.split(key)
    v = jax.random.randint(kv, (), 0, 10, I32)
    t = jnp.where(count < COUNT_SWITCH, jax.random.randint(kt, (), 0, 7, I32),
                  jax.random.randint(kt, (), 8, 15, I32))
    x, z = pos0[0], pos0[1]
    inside = ((x >= F32(field.left + EDGE_MM)) & (x <= F32(field.right - EDGE_MM))
              & (z >= F32(field.top + EDGE_MM)) & (z <= F32(field.bottom - EDGE_MM)))
    return jnp.stack([where(inside, v, OUTSIDE_CODES[0]), where(inside, t, OUTSIDE_CODES[1])]).astype(I32)


@dataclasses.dataclass(frozen=True, eq=False)
class MatchSynchronisedSwimming(Mission):
    """花样游泳 (see the module docstring). One team of 10 fish, no balls.

    Attributes: server_drive: the server drives fish 0 at random (the original); False: fish 0 follows its
    strategy's decisions.
    """

    class_name: ClassVar[str] = "MatchSynchronisedSwimming"
    menu_name: ClassVar[str] = "花样游泳"
    default_field: ClassVar[FieldGeometry] = FIELD_4500_NO_GOALS
    measure_name: ClassVar[str] = "clean swimming"
    plays_past_time_up: ClassVar[bool] = True  # time-up leaves IsRunning set (module docstring)

    num_teams: int = 1
    server_drive: bool = True

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.server_drive, bool):
            raise ValueError(f"{self.name}: server_drive={self.server_drive!r} must be True (the server "
                             "drives fish 0 at random, as the original) or False (fish 0 follows its strategy)")

    def placement_bounds(self) -> tuple[int, int, int, int]:
        """(minX, maxX, minZ, maxZ) [mm] of the random placement (maxima exclusive)."""
        fd, r = self.field, self.params.fish.root_radius
        return fd.left + fd.goal_depth + r, fd.right - fd.goal_depth - r, fd.top + r, fd.bottom - r

    def init(self, key: jax.Array) -> MatchState:
        """``SetMission``: every fish at a random integer position and whole-degree heading; score -1."""
        n = self.num_fish
        x0, x1, z0, z1 = self.placement_bounds()
        kx, kz, kd = jax.random.split(key, 3)
        x = jax.random.randint(kx, (n,), x0, x1, I32).astype(F32)
        z = jax.random.randint(kz, (n,), z0, z1, I32).astype(F32)
        theta = jax.random.randint(kd, (n,), 0, 360, I32).astype(F32) * DEG_TO_RAD_F
        s = self.initial_state(jnp.stack([x, z], -1), theta, SynchroRules.start())
        return s.replace(scores=jnp.full((1,), -1, I32))

    def set_decisions(self, state: MatchState, decisions: jax.Array, key: jax.Array) -> FishState:
        """Clamp every decision to 0..15, then (``server_drive``) fish 0 gets the server's random codes."""
        fish = clamp_decisions(state.fish, decisions)
        if not self.server_drive:
            return fish
        codes = server_codes(key, state.fish.pos[0], next_count(state.rules.count), self.field)
        return fish.replace(target_vcode=fish.target_vcode.at[0].set(codes[0]),
                            target_tcode=fish.target_tcode.at[0].set(codes[1]))

    def apply_rules(self, state: MatchState) -> MatchState:
        """The counter's reset, the clean-swimming tally, then ``GameOverHandler``."""
        r = state.rules
        c = next_count(r.count)
        c = where(c < 0, COUNT_START, c).astype(I32)
        ct = state.contacts
        clean = (state.fish.v >= F32(SWIM_MMPS)) & ~ct.fish_fish & ~ct.fish_pool
        r = r.replace(count=c, clean_swim=r.clean_swim + jnp.sum(clean[1:]).astype(I32), cycles=r.cycles + 1)
        # The box leaves IsRunning set: the engine plays the server's one cycle at RemainingCycles -1, and the
        # box's IsPauseNeeded straightens the tails in Draw.
        return message_box(state.replace(rules=r), state.remaining_cycles <= 0)

    def measure(self, state: MatchState) -> jax.Array:
        """(1,) float32 the clean-swimming fraction of fish 1-9 (0 before the first cycle)."""
        r = state.rules
        denom = jnp.maximum(r.cycles * (self.num_fish - 1), 1).astype(F32)
        return (r.clean_swim.astype(F32) / denom)[None]

    def scene(self) -> dict[str, Any]:
        s = super().scene()
        fd = self.field
        x0, x1, z0, z1 = fd.left + EDGE_MM, fd.right - EDGE_MM, fd.top + EDGE_MM, fd.bottom - EDGE_MM
        s["zones"] = [{"kind": "polygon", "label": "fish 0 random-drive box", "color": "#d9ead3",
                       "vertices": [[x0, z0], [x1, z0], [x1, z1], [x0, z1]]}]
        return s
