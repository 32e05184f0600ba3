"""协作过孔 (``Match/TwoFishPushBallViaChannel.cs``): two fish push one ball through three walls' gaps and
into the left goal, touching it both in every stage.

Field: the 3000 x 2000 pool with its goals (:data:`~urwpg_jax.params.FIELD_3000`). Three rectangular walls
("channels" in the menu's sense), GoalDepth x (LengthZ - GoalWidth) = 150 x 1600, at
((LengthX - 2 GoalDepth)/4, Bottom - 800) = (675, 200), (0, Top + 800) = (0, -200) and (-675, 200), so the gaps
alternate: z < -600 at x = +-675, z > 600 at x = 0::

    x=-1500   -750 -600   -75  75    600 750      1500
     +---------+----+-----+-----+-----+----+--------+ z=-1000
     |         gap  |     | obs2|     gap  |        |
     |         +----+     |     |     +----+        |  z=-600
     |G        |obs3|     |     |     |obs1|      o | ball (1442, 0)
     |O  0 1   |    |     |     |     |    |        |
     |         |    |     +-----+     |    |        |  z=+600
     |         |    |       gap       |    |        |
     +---------+----+-----------------+----+--------+ z=+1000

Placement (``ResetTeamsAndFishes`` / ``ResetBalls``): fish 0 at (Left + 2 BL + GoalDepth, Bottom - 16 BW) =
(-1030, 280), fish 1 at (-1030, Bottom - 6 BW) = (-1030, 730), each heading ``ToRadians(random.Next(0, 360))``
(whole degrees, drawn from the match key here); ``InitPhase`` 5 and 10 (not the usual 0 and 5). The ball at
(Right - R, 0) = (1442, 0).

Rules (``ProcessControlRules``: ``CooperationHandler``, ``GameOverHandler``, ``UpdateHtMissionVariables``):

- A fish with ``FISH_BALL`` in its collision list this cycle sets its flag of the stage being executed
  (``IsCollidedBallAndFish{i}AtStage{ExecutingTaskNo}``; flags are never cleared).
- Then, in this order, with X the ball's x and R its radius: X + R < obs1's vertex 0 (x = 600) -> stage 1 scores
  (``stageScore[0] = 1``) if both stage-1 flags are set, and ``ExecutingTaskNo = 2``; X + R < obs2's (-75) ->
  stage 2 likewise, task 3; X + R < obs3's (-750) -> stage 3, task 4; X + R < Left + GoalDepth (-1350) -> stage
  4, and the mission is completed. A ball pushed back to the right goes back to the task of its compartment
  (never to task 1); a stage that was passed without both flags can still score later, when the ball is left of
  its wall with both flags set.
- ``Para.Score`` = the sum of the stage scores; ``RemainingMsWhenScored{Score}`` = RemainingCycles * ms, refreshed
  every cycle at that score (so it ends as the time left when the match ended at that score).
- Game over at ``RemainingCycles <= 0`` or once completed: ``IsRunning`` false. Its ``MessageBox.Show`` is a
  plain dialog, not ``MissionMessageBox``: no ``IsPauseNeeded``, the tails keep their angles.

HtMissionVariables: ``"IsCollidedBallAndFish{0,1}AtStage{1..4}"`` and ``"ExecutingTaskNo"``. After ``SetMission``
they read "false" (lower case, strings set by ``ResetInternalVariables``) and "1"; from the first cycle on
``bool.ToString()``, "False" / "True", and the task number. :meth:`TwoFishPushBallViaChannel.public_info` gives
the flags as (4, 2) bool [stage, fish] and the task as an int32.

Exceptions: none of the original's step throws in this mission (no ``can_abort``; no exception in the
recorded runs).

Measure: the score (stages, 0..4) plus a tie-break in [0, 1) when it is above 0: the fraction of the match left
at the end (``RemainingMsWhenScored{Score}``, what the original's final message reports; 0 at a time-out), so
finishing early ranks higher.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from ..collisions import Obstacles, RectSpec, rect_vertices
from ..match_state import MatchState
from ..ops import where
from ..params import FIELD_3000, FieldGeometry
from ..rules import shaping
from ..state import F32, I32
from .base import Mission

STAGES = 4
DEG_TO_RAD_F = np.float32(0.0174532924)  # XNA MathHelper.ToRadians
INIT_PHASE = (5.0, 10.0)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class ChannelRules:
    """The referee's fields (``TwoFishPushBallViaChannel`` public and private fields).

    Attributes:
      touched: (4, 2) bool [stage - 1, fish] ``IsCollidedBallAndFish{fish}AtStage{stage}``.
      task: () int32 ``ExecutingTaskNo`` (1..4).
      completed: () bool ``IsCompleted``.
      stage_score: (4,) int32 ``stageScore``.
      remaining_ms_scored: (4,) int32 ``RemainingMsWhenScored1..4`` (-1 before).
      updated: () bool ``UpdateHtMissionVariables`` has run (the strings switch from "false" to "False").
    """

    touched: jax.Array
    task: jax.Array
    completed: jax.Array
    stage_score: jax.Array
    remaining_ms_scored: jax.Array
    updated: jax.Array

    def replace(self, **changes: jax.Array) -> ChannelRules:
        return dataclasses.replace(self, **changes)

    @staticmethod
    def start() -> ChannelRules:
        return ChannelRules(touched=jnp.zeros((STAGES, 2), bool), task=jnp.ones((), I32),
                            completed=jnp.zeros((), bool), stage_score=jnp.zeros((STAGES,), I32),
                            remaining_ms_scored=jnp.full((STAGES,), -1, I32), updated=jnp.zeros((), bool))


@dataclasses.dataclass(frozen=True, eq=False)
class TwoFishPushBallViaChannel(Mission):
    """协作过孔 (see the module docstring). One team of 2 fish, one ball, three walls."""

    class_name: ClassVar[str] = "TwoFishPushBallViaChannel"
    menu_name: ClassVar[str] = "协作过孔"
    default_field: ClassVar[FieldGeometry] = FIELD_3000
    measure_name: ClassVar[str] = "stages"

    num_teams: int = 1

    def wall_specs(self) -> tuple[RectSpec, ...]:
        """The three walls as ``ResetObstacles`` places them (C# int arithmetic)."""
        fd = self.field
        ln, wd = fd.goal_depth, fd.length_z - fd.goal_width
        x = (fd.length_x - 2 * fd.goal_depth) // 4
        zb, zt = fd.bottom - wd // 2, fd.top + wd // 2
        return tuple(RectSpec(f"obs{i + 1}", float(px), float(pz), ln, wd, 0.0, "#a9a9a9")
                     for i, (px, pz) in enumerate(((x, zb), (0, zt), (-x, zb))))

    @property
    def obstacles(self) -> Obstacles:
        return Obstacles.from_specs(self.wall_specs())

    def stage_lines(self) -> np.ndarray:
        """(4,) float32 [mm] the x the ball's right edge must pass: each wall's vertex 0, then the goal line."""
        xs = [rect_vertices(s)[0][0, 0] for s in self.wall_specs()]
        return np.array(xs + [self.field.left + self.field.goal_depth], np.float32)

    def init(self, key: jax.Array) -> MatchState:
        """``SetMission``: both fish near the left goal with random whole-degree headings, the ball right."""
        fd, g = self.field, self.params.fish
        x = fd.left + 2 * g.body_length + fd.goal_depth
        pos = np.array([[x, fd.bottom - 16 * g.body_width], [x, fd.bottom - 6 * g.body_width]], np.float32)
        theta = jax.random.randint(key, (2,), 0, 360, I32).astype(F32) * DEG_TO_RAD_F
        ball = np.array([[fd.right - self.params.ball_radius, 0]], np.float32)
        return self.initial_state(pos, theta, ChannelRules.start(), ball,
                                  init_phase=np.array(INIT_PHASE, np.float32))

    def apply_rules(self, state: MatchState) -> MatchState:
        """``CooperationHandler`` then ``GameOverHandler`` (see the module docstring)."""
        r = state.rules
        stage = jnp.arange(STAGES, dtype=I32)[:, None]
        touched = r.touched | ((stage == r.task - 1) & state.contacts.fish_ball[None, :])
        edge = state.balls.pos[0, 0] + F32(self.ball_radii[0])
        task, score = r.task, r.stage_score
        lines = self.stage_lines()
        for k in range(STAGES):
            passed = edge < F32(lines[k])
            score = score.at[k].set(where(passed & touched[k, 0] & touched[k, 1], 1, score[k]))
            if k < STAGES - 1:
                task = where(passed, k + 2, task)
        completed = r.completed | (edge < F32(lines[-1]))
        total = jnp.sum(score).astype(I32)
        rem_ms = state.remaining_cycles * self.params.ms_per_cycle
        scored = r.remaining_ms_scored
        scored = where((jnp.arange(STAGES) == total - 1) & (total >= 1), rem_ms, scored).astype(I32)
        completed = completed | (state.remaining_cycles <= 0)
        r = r.replace(touched=touched, task=task.astype(I32), stage_score=score.astype(I32),
                      completed=completed, remaining_ms_scored=scored, updated=jnp.ones((), bool))
        return state.replace(rules=r, scores=total[None], done=state.done | completed)

    # ---------------------------------------------------------------------------------- what others read
    def mission_variables(self, state: MatchState) -> dict[str, str]:
        r = state.rules
        t = np.asarray(r.touched)
        up = bool(r.updated)
        out = {f"IsCollidedBallAndFish{i}AtStage{k + 1}": (str(bool(t[k, i])) if up else "false")
               for k in range(STAGES) for i in range(2)}
        out["ExecutingTaskNo"] = str(int(r.task))
        return out

    def public_info(self, state: MatchState) -> tuple[jax.Array, jax.Array]:
        """((4, 2) bool touched [stage - 1, fish], () int32 ``ExecutingTaskNo``)."""
        return state.rules.touched, state.rules.task

    def info_from_variables(self, variables: dict[str, str]) -> tuple[jax.Array, jax.Array]:
        t = [[variables[f"IsCollidedBallAndFish{i}AtStage{k + 1}"].lower() == "true" for i in range(2)]
             for k in range(STAGES)]
        return jnp.asarray(t, bool), jnp.asarray(int(variables["ExecutingTaskNo"]), I32)

    def measure(self, state: MatchState) -> jax.Array:
        """(1,) float32 stages scored + the fraction of the match left at the end (``RemainingMsWhenScored``)."""
        r = state.rules
        total = jnp.sum(r.stage_score)
        ms = r.remaining_ms_scored[jnp.clip(total - 1, 0, STAGES - 1)]
        frac = jnp.maximum(ms, 0).astype(F32) / F32(self.total_seconds * 1000 + 1)
        return (total.astype(F32) + where(total > 0, frac, F32(0)))[None]

    def waypoints(self) -> np.ndarray:
        """(4, 2) float32 [mm] where the ball heads in each task (``ExecutingTaskNo`` 1..4): just past each
        wall's gap (its passing line, mid-gap in z), then the goal mouth."""
        fd, r = self.field, self.ball_radii[0]
        lines = self.stage_lines()
        pts = []
        for spec, line in zip(self.wall_specs(), lines[:3], strict=True):
            top, bottom = spec.z - spec.width / 2, spec.z + spec.width / 2
            gap_z = (fd.top + top) / 2 if top > fd.top else (bottom + fd.bottom) / 2
            pts.append((line - r, gap_z))
        pts.append((lines[3] - r, 0.0))
        return np.array(pts, np.float32)

    def progress(self, state: MatchState) -> jax.Array:
        """(1,) float32 in [0, 1] (:mod:`urwpg_jax.rules.shaping`): (tasks passed + the current task's
        progress) / 4, the task's being 0.8 x the ball's closeness to the task's waypoint (:meth:`waypoints`)
        + 0.2 x the two fish's approach to the ball (both must touch it in every stage)."""
        scale = shaping.diagonal(self.field)
        r = state.rules
        done = jnp.where(r.completed & (state.balls.pos[0, 0] + F32(self.ball_radii[0])
                                        < F32(self.stage_lines()[-1])), STAGES, r.task - 1)
        ball = state.balls.pos[0]
        target = jnp.asarray(self.waypoints())[jnp.clip(r.task - 1, 0, STAGES - 1)]
        near = jnp.mean(shaping.closeness(state.fish.pos, ball, scale))
        return shaping.staged(done, shaping.blend(shaping.closeness(ball, target, scale), near), STAGES)[None]

    def scene(self) -> dict[str, Any]:
        s = super().scene()
        s["balls"] = [{"radius": self.ball_radii[0], "color": "#ffc0cb"}]
        fd = self.field
        s["zones"] = [{"kind": "polygon", "label": f"stage {k + 1} line", "color": "#fff2cc",
                       "vertices": [[float(x), float(fd.top)], [float(x) + 1.0, float(fd.top)],
                                    [float(x) + 1.0, float(fd.bottom)], [float(x), float(fd.bottom)]]}
                      for k, x in enumerate(self.stage_lines())]
        return s
