"""The mission plug-in interface (``IMission`` / ``Mission`` of the original's ``Common`` and ``Match`` dlls).

A mission owns its field (``params.field``), its teams (1 or 2) and fish per team, its balls (with their
radii), its static obstacles, its initial placement and its rules. Missions are frozen and compared by
identity, so a mission can be a static argument of ``jax.jit`` (changing anything means making a new mission
with :func:`urwpg_jax.make`, which compiles anew).

What a plug-in provides (see each method): :meth:`Mission.init` (``SetMission``), :meth:`Mission.apply_rules`
(``ProcessControlRules``), and where the mission departs from the defaults :meth:`Mission.set_decisions`
(``SetDecisionsToFishes``), :attr:`Mission.obstacles`, :attr:`Mission.ball_radii`,
:meth:`Mission.mission_variables` (``HtMissionVariables``), :meth:`Mission.public_info` (the same for JAX
policies), :meth:`Mission.measure` (its result), :meth:`Mission.scene` (what to draw),
:meth:`Mission.place` (start from a given placement), and for learned policies :meth:`Mission.policy_targets`
and :meth:`Mission.policy_features` (with ``feature_version``).
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Sequence
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from .. import engine
from ..fish import set_decisions as clamp_decisions
from ..match_state import MatchState
from ..params import FIELD_3000, FieldGeometry, Params
from ..state import F32, I32, BallState, Contacts, FishState

MATCH_MINUTES: tuple[int, ...] = (10, 5, 3, 1)  # the original's UI choices (cmbCompetitionTime)

# Team colours of the original (ResetColorFishAndId): TeamsRef[0] red, TeamsRef[1] yellow.
TEAM_COLORS: tuple[str, str] = ("#ff0000", "#ffff00")

@dataclasses.dataclass(frozen=True, eq=False)
class Mission(abc.ABC):
    """A mission (``IMission``): static description plus pure ``init``/``step``/``apply_rules``.

    Attributes:
      name: registry name. fish_per_team: F. num_balls: M. params: physics/field constants.
      total_seconds: match length [s] (``CommonPara.TotalSeconds``; the original offers 600/300/180/60).
      collide: collision function ``(params, fish, balls, order, obstacles, ball_radii) -> (fish, balls,
        Contacts)``; None means :func:`urwpg_jax.collisions.resolve` (and the batch kernel in rollouts).
      num_teams: T, 1 or 2 (``CommonPara.TeamCount``).

    Class attributes: ``class_name`` (the original's class), ``menu_name`` (its menu entry),
    ``default_field`` (the pool its ``ResetField`` sets), ``measure_name`` (what :meth:`measure` counts).
    """

    name: str
    fish_per_team: int
    num_balls: int
    params: Params
    total_seconds: int = 600
    collide: Any = None
    num_teams: int = 2

    class_name: ClassVar[str] = ""
    menu_name: ClassVar[str] = ""
    default_field: ClassVar[FieldGeometry] = FIELD_3000
    measure_name: ClassVar[str] = "score"
    feature_version: ClassVar[int] = 0  # of this mission's policy_targets / policy_features overrides
    can_abort: ClassVar[bool] = False  # the original's step can throw in this mission (engine docstring)
    # The time-up handler leaves IsRunning set, so the server's loop plays one more cycle at RemainingCycles -1
    # (带球接力, 水球斯诺克, 水中搬运, 花样游泳; engine.after_collisions ends the match after it).
    plays_past_time_up: ClassVar[bool] = False

    def __post_init__(self) -> None:
        if not (isinstance(self.total_seconds, int) and self.total_seconds > 0
                and (self.total_seconds * 1000) % (self.params.ms_per_cycle * 2) == 0):
            raise ValueError(
                f"{self.name}: total_seconds={self.total_seconds!r} must be a positive int whose cycle count is "
                f"even (the original offers {[m * 60 for m in MATCH_MINUTES]}); pass e.g. total_seconds=60"
            )
        if self.num_teams not in (1, 2):
            raise ValueError(f"{self.name}: num_teams={self.num_teams!r} must be 1 or 2")

    # ------------------------------------------------------------------------------------------- geometry
    @property
    def field(self) -> FieldGeometry:
        """The pool geometry (:class:`~urwpg_jax.params.FieldGeometry`)."""
        return self.params.field

    @property
    def num_fish(self) -> int:
        """N = T * F."""
        return self.num_teams * self.fish_per_team

    @property
    def obstacles(self) -> Any:
        """Static obstacles (:class:`urwpg_jax.collisions.Obstacles`) handed to the collision pass, or None."""
        return None

    @property
    def ball_radii(self) -> tuple[int, ...]:
        """(M,) ``RadiusMm`` of each ball (static ints; default ``params.ball_radius``)."""
        return (int(self.params.ball_radius),) * self.num_balls

    @property
    def total_cycles(self) -> int:
        """Cycles of normal time: ``TotalSeconds * 1000 / MsPerCycle`` (the start's RemainingCycles)."""
        return self.total_seconds * 1000 // self.params.ms_per_cycle

    @property
    def match_cycles(self) -> int:
        """The most cycles a match plays before the clock ends it: :attr:`total_cycles`, plus the server's cycle
        at RemainingCycles -1 where the mission's time-up handler leaves IsRunning set
        (:attr:`plays_past_time_up`) or a cycle that throws skips the time-up test (:attr:`can_abort`).

        The default length of :func:`urwpg_jax.rollout.rollout` and of the ``urwpg`` commands, so a batch plays
        the cycles ``reference.Match`` plays (a match the rules ended earlier stays frozen). Clutch-shot time
        (water polo, 抢球大作战) starts a new clock and is not counted: the batch stops at the whistle.
        """
        return self.total_cycles + int(self.plays_past_time_up or self.can_abort)

    # ------------------------------------------------------------------------------------------ the cycle
    @abc.abstractmethod
    def init(self, key: jax.Array) -> MatchState:
        """The state after ``SetMission`` (cycle 0); ``key`` draws the random placements of the original."""

    @abc.abstractmethod
    def apply_rules(self, state: MatchState) -> MatchState:
        """``ProcessControlRules`` (called by the engine after collisions)."""

    def set_decisions(self, state: MatchState, decisions: jax.Array, key: jax.Array) -> FishState:
        """``SetDecisionsToFishes``: TargetTactic = decision clamped to 0..15 (the default).

        Args: decisions (N, 2) int by fish index (slot * F + j); key: for server-side draws (花样游泳).
        """
        del key
        return clamp_decisions(state.fish, decisions)

    def step(self, key: jax.Array, state: MatchState, decisions: jax.Array) -> MatchState:
        """One cycle (:func:`urwpg_jax.engine.step`); decisions (T, F, 2) by strategy slot."""
        return engine.step(self, key, state, decisions)

    # --------------------------------------------------------------------------------- what others read
    def mission_variables(self, state: MatchState) -> dict[str, str]:
        """``HtMissionVariables`` (keys and string values as the original's) of a concrete (unbatched) state."""
        return {}

    def public_info(self, state: MatchState) -> Any:
        """What ``HtMissionVariables`` tells a strategy, as a pytree of arrays for JAX policies (``obs.info``;
        default: nothing). Must equal ``info_from_variables(mission_variables(state))``."""
        return ()

    def info_from_variables(self, variables: dict[str, str]) -> Any:
        """:meth:`public_info` rebuilt from a Mission view's ``HtMissionVariables`` (the strings a strategy is
        handed), so a JAX policy run as an IStrategy sees what it sees in a rollout."""
        return ()

    def winner(self, state: MatchState) -> jax.Array:
        """() int32 the slot the mission's rules put ahead in ``state`` (the winner once it is ``done``), -1 when
        level or with one team. Default: the higher score; missions with a tie-break (抢球博弈, 急速救援)
        override it."""
        if self.num_teams != 2:
            return jnp.asarray(-1, I32)
        s = state.scores
        return jnp.where(s[0] > s[1], 0, jnp.where(s[1] > s[0], 1, -1)).astype(I32)

    def measure(self, state: MatchState) -> jax.Array:
        """(T,) float32 the mission's own result per strategy slot, higher is better (default: the scores)."""
        return state.scores.astype(F32)

    def progress(self, state: MatchState) -> jax.Array:
        """(T,) float32 in [-1, 1]: a dense sign of progress per slot in this state, for shaped search losses
        (averaged over a match; e.g. the ball's advance towards the goal a team attacks). Default: 0."""
        return jnp.zeros((self.num_teams,), F32)

    def policy_targets(self, obs: Any) -> jax.Array:
        """(K, 2) float32 [mm] world points of interest for learned policies, from one team's observation
        (``obs``: :class:`urwpg_jax.observe.Observation`): goals, holes, gates. Default
        (:func:`urwpg_jax.features.default_targets`): the attacked and the own goal mouth when the pool has
        goals, then the scene's zone and obstacle centres. Override it (and bump ``feature_version``) to give
        policies the mission's real targets."""
        from ..features import default_targets  # noqa: PLC0415

        return default_targets(self, obs)

    def policy_features(self, obs: Any) -> Any:
        """The :class:`urwpg_jax.features.PolicyFeatures` learned policies see (per-fish egocentric columns
        and aim anchors), from one team's observation. Default: the generic columns of
        :mod:`urwpg_jax.features` with :meth:`policy_targets`; bump ``feature_version`` when overriding."""
        from ..features import default_policy_features  # noqa: PLC0415

        return default_policy_features(self, obs)

    def scene(self) -> dict[str, Any]:
        """Static drawing description (``urwpg_jax.scene``: field, goal blocks, balls by radius and colour,
        obstacles, zones, teams), the ``scene`` entry of replay files; JSON-ready. The default derives it from
        the pool, the ball radii and the obstacles; missions add their colours, holes and target zones."""
        from ..scene import fallback_scene  # noqa: PLC0415

        s = fallback_scene(self.params, self.num_teams, self.num_balls, self.obstacles,
                           [f"Team{t + 1}" for t in range(self.num_teams)])
        for b, r in zip(s["balls"], self.ball_radii, strict=True):
            b["radius"] = float(r)
        obst = self.obstacles
        if obst is not None:
            for kind, names, colours in (("rect_obstacles", obst.rect_names, obst.rect_colors),
                                         ("round_obstacles", obst.round_names, obst.round_colors)):
                for i, o in enumerate(s[kind]):
                    if i < len(names):
                        o["name"] = names[i]
                    if i < len(colours) and colours[i]:
                        o["color"] = colours[i]
        return s

    # ---------------------------------------------------------------------------------------- placement
    def place(self, state: MatchState, fish: Sequence[Sequence[float]] | None = None,
              balls: Sequence[Sequence[float]] | None = None) -> MatchState:
        """Start from a given placement (a recorded run of a mission that places at random).

        Args:
          fish: (N, 3) [x, z, heading] [mm, rad] in TeamsRef order (slot order before the exchange), or None.
          balls: (M, 2) [x, z] [mm], or None.
        Raises: ValueError naming the field and the shape expected.
        """
        fs, bs = state.fish, state.balls
        if fish is not None:
            arr = np.asarray(fish, np.float32)
            if arr.shape != (self.num_fish, 3) or not np.all(np.isfinite(arr)):
                raise ValueError(f"initial['fish'] must be {self.num_fish} finite [x, z, heading] rows "
                                 f"({self.num_teams} team(s) x {self.fish_per_team}), got shape {arr.shape}")
            pos, th = jnp.asarray(arr[:, :2]), jnp.asarray(arr[:, 2])
            fs = fs.replace(pos=pos, prev_pos=pos, theta=th, prev_theta=th)
        if balls is not None:
            arr = np.asarray(balls, np.float32)
            if arr.shape != (self.num_balls, 2) or not np.all(np.isfinite(arr)):
                raise ValueError(f"initial['balls'] must be {self.num_balls} finite [x, z] rows, got shape "
                                 f"{arr.shape}")
            bs = bs.replace(pos=jnp.asarray(arr))
        return state.replace(fish=fs, balls=bs, contacts=Contacts.none(fs, self.num_balls))

    def replace(self, **changes: Any) -> Mission:
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------------------------- building the state
    def initial_state(self, pos: Any, theta: Any, rules: Any, ball_pos: Any | None = None,
                      init_phase: Any | None = None) -> MatchState:
        """The state ``SetMission`` leaves: fish at rest (VDir 0, V0/T7), balls at rest, scores 0.

        Args: pos (N, 2) [mm]; theta (N,) [rad]; rules: the mission's counters; ball_pos (M, 2) [mm] (None:
          all at the origin); init_phase (N,) (None: ``InitPhase = i*5 + j*5``, team i, fish j).
        """
        n, f = self.num_fish, self.fish_per_team
        if init_phase is None:
            idx = np.arange(n)
            init_phase = ((idx // f) * 5 + (idx % f) * 5).astype(np.float32)
        fish = FishState.at_rest(jnp.asarray(pos, F32), jnp.asarray(theta, F32), jnp.asarray(init_phase, F32))
        fish = fish.replace(vdir=jnp.zeros((n,), F32))  # ResetSomeLocomotionPara zeroes VDir
        bp = jnp.zeros((self.num_balls, 2), F32) if ball_pos is None else jnp.asarray(ball_pos, F32)
        return MatchState(
            fish=fish, balls=BallState.at_rest(bp),
            remaining_cycles=jnp.asarray(self.total_cycles, I32),
            total_seconds=jnp.asarray(self.total_seconds, I32),
            exchanged=jnp.zeros((), bool), period=jnp.zeros((), I32), scores=jnp.zeros((self.num_teams,), I32),
            done=jnp.zeros((), bool), pause_needed=jnp.zeros((), bool),
            contacts=Contacts.none(fish, self.num_balls), rules=rules,
        )


def line_up(x0: float, zs: list[float]) -> np.ndarray:
    """(F, 2) float32 positions at x0 with the given z values."""
    return np.array([[x0, z] for z in zs], np.float32)
