"""生存挑战 (``Match/MatchTransfer.cs``): two teams of 4 fish; a hunter catches the other team's fish 1-3.

Field: the 4500 x 3000 pool without goal blocks (:data:`~urwpg_jax.params.FIELD_4500_NO_GOALS`), no balls,
three green 400 x 400 square obstacles at (0, 0), (0, -700), (0, +700)::

    x=-2250                         0                         +2250
     +------------------------------------------------------------+ z=-1500
     |                          +------+  obs2 (z -900..-500)      |
     |                          |      |            o Y1 (1600,-800)
     |  H (-1770, 0)            +------+                           |
     |  >                       |      |  obs1        o Y2 (1600, 0)
     |                D (450,0) +------+                           |
     |                       <  |      |  obs3        o Y3 (1600, 800)
     |                          +------+  (z 500..900)             |
     +------------------------------------------------------------+ z=+1500
       R1 R2 R3 parked at (-2115/-1715/-1315, 1591)       caught fish at (2115/1815/1515, 1591)

Placement (``ResetTeamsAndFishes``, by ``TeamsRef``): the LEFT team's fish 0 (the hunter) at (Left + 3 BL, 0)
= (-1770, 0) facing 0 and its fish 1-3 parked outside the pool at (-2115 / -1715 / -1315, 1591); the RIGHT
team's fish 0 (the defender) at (450, 0) and fish 1-3 (the prey) at (1600, -800 / 0 / +800), facing pi.
Strategy slot 0 (``Teams[0]``, red, HtMissionVariables "Red") hunts in the first half, slot 1 (yellow) after the
half-court exchange, which re-places everybody so (``TeamsRef.Reverse()``).

Decisions (``Mission.SetDecisionsToFishes`` for the mission named 生存挑战): fish 0 clamped to 0..15 as usual,
fish 1-3 with VCode capped at 8 (TCode 0..15).

Rules (``ProcessControlRules``, in order):

1. ``GoalHandler``: the hunter (``Teams[0]`` fish 0, ``Teams[1]`` fish 0 after the exchange) is tested against
   the prey fish 1, 2, 3 in turn with ``DetectCollisionBetweenTwoFishes`` (the fish-fish SAT of the collision
   pass, on the polygons the fish hold, with its side effects: both fish are moved by MTV/2 per part-pair hit,
   their polygons rebuilt, ``FISH_FISH`` added to both; also against fish already caught). A hit on a fish not
   yet caught scores 1 for the hunter, marks it caught (``gool``/``goor``) and records the catch time
   ``ltime`` = TotalSeconds*1000 - RemainingCycles*ms (first half) or ``rtime`` = TotalSeconds*1000/2 -
   RemainingCycles*ms (second half); a message box is shown. Then a first-half hunter score of 3 sets
   ``RemainingCycles`` to the half-way mark (the half ends now) and a second-half hunter score of 3 sets it to 0.
2. ``GameOverHandler`` at ``RemainingCycles <= 0``: the match ends (``IsRunning`` false) with a message box. The
   higher score wins; equal scores go to the faster side, ``ltime < rtime`` for ``Teams[0]`` (slot 0),
   ``ltime > rtime`` for slot 1, a tie when equal (:meth:`MatchTransfer.winner`).
3. ``HalfCourtExchangeHandler`` at ``RemainingCycles == TotalSeconds*1000/ms/2``: exchange, message box,
   re-placement and ``ResetSomeLocomotionPara``. The caught flags are kept (the original's swap is commented
   out); each half uses its own prey's flags.
4. Every cycle: the hunting team's fish 1-3 are put back at their parking spots and every caught fish at
   (2415 - 300 j, 1591), heading 0, ``VelocityMmPs`` and ``AngularVelocityRadPs`` 0 (gears and ``VelocityDirectionRad``
   untouched, so they keep trying to swim and the wall test pulls them back in each cycle).

HtMissionVariables: ``"IsYellowFish2Caught"``, ``"IsYellowFish3Caught"``, ``"IsYellowFish4Caught"`` (slot 1's fish
1-3) and ``"IsRedFish2Caught"`` .. ``"IsRedFish4Caught"`` (slot 0's), C# ints: "0" / "1".
:meth:`MatchTransfer.public_info` gives them as a (2, 3) int32 array by slot.

Exceptions: none of the original's step throws in this mission (no ``can_abort``; no exception in the
recorded runs).

Measure per slot: catches (its score), plus a tie-break in [0, 0.5) when it caught any: 0.5 x the fraction of a
half left at its last catch, so equal catches rank by the original's ``ltime``/``rtime`` rule.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from ..collisions import Obstacles, RectSpec, detect_fish_fish
from ..fish import set_decisions as clamp_decisions
from ..match_state import MatchState
from ..ops import where
from ..params import FIELD_4500_NO_GOALS, FieldGeometry
from ..rules import shaping
from ..rules.common import PI_F, fish_is_left, fish_j, message_box, reset_locomotion, team_of
from ..state import F32, I32, FishState
from .base import Mission

PREY = 3  # fish 1-3 of each team can be caught
PARK_Z = 1591.0
HUNTER_PARK_X = (-2115.0, -1715.0, -1315.0)  # the hunting team's fish 1-3
RIGHT_START = ((450.0, 0.0), (1600.0, -800.0), (1600.0, 0.0), (1600.0, 800.0))  # the RIGHT team (TeamsRef[1])
HELPER_VCODE_CAP = 8  # SetDecisionsToFishes caps VCode of fish 1-3 in this mission
OBSTACLES = (RectSpec("obs1", 0.0, 0.0, 400, 400, 0.0, "#008000"),
             RectSpec("obs2", 0.0, -700.0, 400, 400, 0.0, "#008000"),
             RectSpec("obs3", 0.0, 700.0, 400, 400, 0.0, "#008000"))


def caught_park_x(j: jax.Array) -> jax.Array:
    """x [mm] of caught fish j (1..3): 2415 - 300 j."""
    return (2415 - 300 * j).astype(F32)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class SurvivalRules:
    """The referee's fields (``MatchTransfer`` private fields).

    Attributes:
      caught: (2, 3) int32 [slot, j - 1]: fish j of that slot has been caught (slot 0 = ``goor``, "Red";
        slot 1 = ``gool``, "Yellow").
      catch_ms: (2,) int32 [ms] per slot the time of its last catch into its hunting half (``ltime``,
        ``rtime``; 0 before).
    """

    caught: jax.Array
    catch_ms: jax.Array

    def replace(self, **changes: jax.Array) -> SurvivalRules:
        return dataclasses.replace(self, **changes)

    @staticmethod
    def zeros() -> SurvivalRules:
        return SurvivalRules(caught=jnp.zeros((2, PREY), I32), catch_ms=jnp.zeros((2,), I32))


@dataclasses.dataclass(frozen=True, eq=False)
class MatchTransfer(Mission):
    """生存挑战 (see the module docstring). Two teams of 4 fish, no balls, three square obstacles."""

    class_name: ClassVar[str] = "MatchTransfer"
    menu_name: ClassVar[str] = "生存挑战"
    default_field: ClassVar[FieldGeometry] = FIELD_4500_NO_GOALS
    measure_name: ClassVar[str] = "catches"

    @property
    def obstacles(self) -> Obstacles:
        return Obstacles.from_specs(OBSTACLES)

    def layout(self) -> tuple[np.ndarray, np.ndarray]:
        """((4, 2), (4, 2)) float32 [mm]: the LEFT (hunting) and RIGHT (hunted) teams' spots."""
        x0 = self.field.left + 3 * self.params.fish.body_length
        left = np.array([[x0, 0.0]] + [[x, PARK_Z] for x in HUNTER_PARK_X], np.float32)
        return left, np.array(RIGHT_START, np.float32)

    def init(self, key: jax.Array) -> MatchState:
        """``SetMission``: slot 0 hunts from the left, slot 1 defends on the right; scores 0."""
        del key  # deterministic placement
        left, right = self.layout()
        theta = np.concatenate([np.zeros(4, np.float32), np.full(4, PI_F, np.float32)])
        return self.initial_state(np.concatenate([left, right]), theta, SurvivalRules.zeros())

    def set_decisions(self, state: MatchState, decisions: jax.Array, key: jax.Array) -> FishState:
        """Clamp to 0..15, with VCode of fish 1-3 capped at 8 (the original's rule for this mission)."""
        del key
        fish = clamp_decisions(state.fish, decisions)
        j = fish_j(self.num_fish, self.fish_per_team)
        return fish.replace(target_vcode=where(j >= 1, jnp.minimum(fish.target_vcode, HELPER_VCODE_CAP),
                                               fish.target_vcode).astype(I32))

    # ------------------------------------------------------------------------------------------ the rules
    def _catches(self, state: MatchState) -> MatchState:
        """``GoalHandler``: the hunter against prey 1, 2, 3 in turn (detection with its side effects)."""
        params, f = self.params, self.fish_per_team
        ex = state.exchanged
        hunter_slot = where(ex, 1, 0).astype(I32)
        prey_slot = (1 - hunter_slot).astype(I32)
        h = hunter_slot * f
        c = state.contacts
        ms = params.ms_per_cycle
        total_ms = state.total_seconds * 1000
        now_ms = where(ex, total_ms // 2, total_ms) - state.remaining_cycles * ms

        def body(j: jax.Array, carry: tuple) -> tuple:
            pos, gpos, gth, ffl, caught, scores, catch_ms, shown = carry
            p = prey_slot * f + j
            p1, p2, res, g1, t1, g2, t2 = detect_fish_fish(
                params, pos[h], state.fish.theta[h], c.polygon_tail[h], pos[p], state.fish.theta[p],
                c.polygon_tail[p], gpos[h], gth[h], gpos[p], gth[p])
            pos = pos.at[h].set(p1).at[p].set(p2)
            gpos = gpos.at[h].set(g1).at[p].set(g2)
            gth = gth.at[h].set(t1).at[p].set(t2)
            ffl = ffl.at[h].set(ffl[h] | res.hit).at[p].set(ffl[p] | res.hit)
            new = res.hit & (caught[prey_slot, j - 1] == 0)
            caught = caught.at[prey_slot, j - 1].set(where(new, 1, caught[prey_slot, j - 1]))
            scores = scores.at[hunter_slot].add(new.astype(I32))
            catch_ms = catch_ms.at[hunter_slot].set(where(new, now_ms, catch_ms[hunter_slot]))
            return pos, gpos, gth, ffl, caught, scores, catch_ms, shown | new

        r = state.rules
        init = (state.fish.pos, c.polygon_pos, c.polygon_theta, c.fish_fish, r.caught, state.scores,
                r.catch_ms, jnp.zeros((), bool))
        pos, gpos, gth, ffl, caught, scores, catch_ms, shown = jax.lax.fori_loop(1, PREY + 1, body, init)
        half = state.total_seconds * 1000 // ms // 2
        rem = where(~ex & (scores[0] == PREY), half,
                    where(ex & (scores[1] == PREY), 0, state.remaining_cycles)).astype(I32)
        state = state.replace(
            fish=state.fish.replace(pos=pos), scores=scores.astype(I32), remaining_cycles=rem,
            contacts=c.replace(polygon_pos=gpos, polygon_theta=gth, fish_fish=ffl),
            rules=r.replace(caught=caught.astype(I32), catch_ms=catch_ms.astype(I32)))
        return message_box(state, shown)

    def _exchange(self, state: MatchState) -> MatchState:
        """``HalfCourtExchangeHandler``: at half time exchange, re-place everybody, locomotion reset."""
        half = state.total_seconds * 1000 // self.params.ms_per_cycle // 2
        fire = state.remaining_cycles == half
        after = message_box(state.replace(exchanged=~state.exchanged))
        left, right = self.layout()
        n, f = self.num_fish, self.fish_per_team
        j = fish_j(n, f)
        is_left = fish_is_left(after, f)
        pos = where(is_left[:, None], jnp.asarray(left)[j], jnp.asarray(right)[j])
        theta = where(is_left, F32(0), PI_F)
        after = reset_locomotion(after.replace(fish=after.fish.replace(pos=pos, theta=theta)))
        return jax.tree_util.tree_map(lambda a, b: where(fire, a, b), after, state)

    def _park(self, state: MatchState) -> MatchState:
        """The hunting team's fish 1-3 and every caught fish out of the pool, at rest, heading 0."""
        n, f = self.num_fish, self.fish_per_team
        j, slot = fish_j(n, f), team_of(n, f)
        hunter_slot = where(state.exchanged, 1, 0)
        caught = state.rules.caught[slot, jnp.maximum(j - 1, 0)] == 1
        helper = (slot == hunter_slot) & (j >= 1)
        prey = (slot != hunter_slot) & (j >= 1) & caught
        hx = jnp.asarray((0.0,) + HUNTER_PARK_X, F32)[j]
        x = where(helper, hx, caught_park_x(j))
        park = helper | prey
        fish = state.fish
        pos = where(park[:, None], jnp.stack([x, jnp.full((n,), PARK_Z, F32)], -1), fish.pos)
        fish = fish.replace(pos=pos, theta=where(park, F32(0), fish.theta), v=where(park, F32(0), fish.v),
                            omega=where(park, F32(0), fish.omega))
        return state.replace(fish=fish)

    def apply_rules(self, state: MatchState) -> MatchState:
        """``GoalHandler`` -> ``GameOverHandler`` -> ``HalfCourtExchangeHandler`` -> parking (module docstring)."""
        state = self._catches(state)
        over = state.remaining_cycles <= 0
        state = message_box(state.replace(done=state.done | over), over)
        state = self._exchange(state)
        return self._park(state)

    # ---------------------------------------------------------------------------------- what others read
    def mission_variables(self, state: MatchState) -> dict[str, str]:
        c = np.asarray(state.rules.caught)
        out = {f"IsYellowFish{j + 2}Caught": str(int(c[1, j])) for j in range(PREY)}
        out.update({f"IsRedFish{j + 2}Caught": str(int(c[0, j])) for j in range(PREY)})
        return out

    def public_info(self, state: MatchState) -> jax.Array:
        """(2, 3) int32 [slot, j - 1]: fish j of that slot caught (``IsRedFish{j+1}Caught`` for slot 0,
        ``IsYellowFish{j+1}Caught`` for slot 1)."""
        return state.rules.caught

    def info_from_variables(self, variables: dict[str, str]) -> jax.Array:
        return jnp.asarray([[int(variables[f"Is{c}Fish{j + 2}Caught"]) for j in range(PREY)]
                            for c in ("Red", "Yellow")], I32)

    def winner(self, state: MatchState) -> jax.Array:
        """() int32 the winning slot by the original's ``GameOverHandler`` (score, then the faster last catch),
        -1 for a tie."""
        s, t = state.scores, state.rules.catch_ms
        by_time = where(t[0] < t[1], 0, where(t[0] > t[1], 1, -1))
        return where(s[0] > s[1], 0, where(s[1] > s[0], 1, by_time)).astype(I32)

    def progress(self, state: MatchState) -> jax.Array:
        """(2,) float32 in [-1, 1] per slot (:mod:`urwpg_jax.rules.shaping`): the hunter's closeness to the
        nearest prey not yet caught, for the hunting slot, and its negative for the hunted one."""
        scale = shaping.diagonal(self.field)
        f = self.fish_per_team
        hunter_slot = where(state.exchanged, 1, 0).astype(I32)
        pos = state.fish.pos.reshape(2, f, 2)
        prey = pos[1 - hunter_slot, 1:]
        open_ = state.rules.caught[1 - hunter_slot] == 0
        value = shaping.approach(pos[hunter_slot, :1], prey, open_, scale)
        return jnp.where(jnp.arange(2) == hunter_slot, value, -value).astype(F32)

    def measure(self, state: MatchState) -> jax.Array:
        """(2,) float32 catches per slot, + 0.5 x the fraction of a half left at the last catch."""
        s = state.scores.astype(F32)
        half_ms = F32(self.total_seconds * 1000 // 2 + 1)
        left = F32(0.5) * (F32(1) - state.rules.catch_ms.astype(F32) / half_ms)
        return s + where(s > 0, left, F32(0))
