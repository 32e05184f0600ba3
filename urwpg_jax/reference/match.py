"""One match between IStrategy objects, stepped as the original server steps it (spec 2.1 step 8, spec 8).

Each :meth:`Match.step` is one ``NextStepProcessDetail``: the mission's JAX step (the same physics and rules
as the batch simulator, unbatched and jitted once) with the decisions in force, then one ``GetDecision`` call
per team in ``TeamsRef`` order on a *noisy clone* of the mission. What a strategy returns takes effect in the
**next** cycle. Before the first cycle every fish holds V0/T7 (``Mission`` initialises ``DecisionRef`` so).

Decisions are kept as the original's ``DecisionRef``: indexed by TeamsRef index, not by strategy. After the
half-court exchange the TeamsRef order flips, and the strategy of strategy slot ``s`` is called with
``teamId = 1 - s`` (``strategyId = (teamId + 1) % 2``). The noise on the clone is drawn from the same keys
as the batch rollout (:func:`cycle_keys` mirrors :mod:`urwpg_jax.rollout`), so an IStrategy and its JAX twin
see the same noisy mission on the same seed.

Faults (spec 8; ``MissionSvr.GetLocalDecision``):
  * ``GetDecision`` raises: the original catches it, shows a message box and leaves ``DecisionRef``
    unchanged, so the team's fish keep their previous decisions. Here too, and the fault (team, cycle,
    message) is recorded in :attr:`MatchResult.errors` and issued as a ``RuntimeWarning``.
  * ``GetDecision`` returns None: the original keeps the previous decisions (no fault is recorded).
  * a gear outside 0..15: clamped, as ``SetDecisionsToFishes`` does.
  * a wrong number of decisions, or a non-integer, NaN or non-numeric gear: the original has no treatment,
    so :class:`StrategyError` (a ValueError) is raised naming the team, the cycle and the problem; its
    ``record`` holds the result and trajectory of the cycles played, and the match can go on (the faulty
    team keeps its previous decisions).
  * ``GetDecision`` raises :class:`~urwpg_jax.reference.faults.StrategyAbort` (a C# strategy's process hung
    past its cycle timeout or died): :class:`StrategyError` as above.

The strategies a Match loads itself (from files, names or classes) and that hold resources (a C# strategy
runs in its own process) are closed by :meth:`Match.close`, also on ``with Match(...) as m:``; strategy
objects passed in stay the caller's to close.
"""

from __future__ import annotations

import dataclasses
import os
import warnings
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ..match_state import MatchState
from ..shapes import fish_shape
from ..validate import InvalidInputError, check_decisions
from .faults import StrategyAbort
from .loader import load_strategy, team_name
from .model import (
    Ball,
    Decision,
    Field,
    HalfCourt,
    IStrategy,
    Mission,
    MissionCommonPara,
    RectangularObstacle,
    RoboFish,
    RoundedObstacle,
    SimEnvironment,
    Team,
    TeamCommonPara,
    Vector3,
    decisions_array,
)

F32 = np.float32
_INIT_DECISION = (0, 7)  # Mission initialises DecisionRef to V0/T7


@dataclasses.dataclass(frozen=True)
class StrategyFault:
    """A strategy call that failed. ``slot``: strategy slot (0 = first given); ``team_id``: its TeamsRef index
    at that call; ``cycle``: the cycle after which it was called (its decisions were meant for cycle + 1)."""

    slot: int
    team_name: str
    team_id: int
    cycle: int
    message: str

    def __str__(self) -> str:
        return (f"team {self.slot} ({self.team_name!r}, teamId {self.team_id}) at cycle {self.cycle}: "
                f"{self.message}")


@dataclasses.dataclass(frozen=True)
class Goal:
    """A goal scored by strategy ``slot`` in ``cycle``."""

    cycle: int
    slot: int


@dataclasses.dataclass(frozen=True)
class Foul:
    """A foul against fish ``fish`` of strategy ``slot`` in ``cycle``; ``kind`` 1, 2 or 3 (FOUL1..3)."""

    cycle: int
    slot: int
    fish: int
    kind: int


@dataclasses.dataclass
class MatchResult:
    """The record of a match (so far). S = strategy slots (teams) of the mission, 1 or 2.

    Attributes:
      mission: registry name. team_names: (S,) by strategy slot. scores: (S,) ``Para.Score`` by slot.
      winner: the winning slot, or None for a tie, an unfinished match or a one-team mission.
      done: the match is over. cycles: cycles played. period: ``CompetitionPeriod`` now.
      goals: scoring events (a slot's score rose) in cycle order. fouls: in cycle order.
      errors: strategy faults (raised GetDecision calls, a failing GetTeamName).
      measure: (S,) the mission's own result per slot (``Mission.measure``), named ``measure_name``.
      aborted_cycles: cycles in which the original's step threw (the rest of the cycle was skipped).
    """

    mission: str
    team_names: tuple[str, ...]
    scores: tuple[int, ...]
    winner: int | None
    done: bool
    cycles: int
    period: int
    goals: list[Goal]
    fouls: list[Foul]
    errors: list[StrategyFault]
    measure: tuple[float, ...] = ()
    measure_name: str = "score"
    aborted_cycles: list[int] = dataclasses.field(default_factory=list)

    def labels(self) -> tuple[str, ...]:
        """Team names, with the slot added when both teams have the same name."""
        if len(self.team_names) == 2 and self.team_names[0] == self.team_names[1]:
            a, b = self.team_names
            return (f"{a} [slot 0]", f"{b} [slot 1]")
        return tuple(self.team_names)

    def summary(self) -> str:
        """A few human-readable lines: score, winner, scoring events, fouls, strategy errors."""
        names = self.labels()
        state = "" if self.done else " (not finished)"
        if len(names) == 2:
            score = f"{names[0]} {self.scores[0]} : {self.scores[1]} {names[1]}"
        else:
            score = f"{names[0]} score {self.scores[0]}"
        lines = [f"{self.mission}: {score} after {self.cycles} cycles{state}"]
        if self.measure_name != "score" and self.measure:
            lines.append(f"{self.measure_name}: " + ", ".join(f"{n} {m:g}" for n, m in zip(names, self.measure,
                                                                                         strict=True)))
        if len(names) == 2:
            if self.done:
                lines.append("winner: " + ("none (tie)" if self.winner is None else names[self.winner]))
            else:
                lines.append("winner: (match not finished)")
        what = "goals" if len(names) == 2 else "scored"
        lines.append(f"{what}: " + (", ".join(f"{names[g.slot]} at cycle {g.cycle}" for g in self.goals)
                                    if self.goals else "none"))
        if self.fouls or len(names) == 2:
            per = [sum(1 for f in self.fouls if f.slot == s) for s in range(len(names))]
            detail = ", ".join(f"FOUL{f.kind} {names[f.slot]} fish {f.fish} at cycle {f.cycle}"
                               for f in self.fouls)
            lines.append("fouls: " + ", ".join(f"{n} {k}" for n, k in zip(names, per, strict=True))
                         + (f" ({detail})" if detail else ""))
        if self.aborted_cycles:
            lines.append(f"the original's step threw in {len(self.aborted_cycles)} cycle(s) (rest of the "
                         f"cycle skipped, as its server does), first at cycle {self.aborted_cycles[0]}")
        lines.extend(f"strategy error: {e}" for e in self.errors)
        return "\n".join(lines)


@dataclasses.dataclass
class Trajectory:
    """Per-cycle record on the host. T = cycles played; row 0 of ``states`` is the kick-off.

    Attributes:
      states: MatchState pytree of numpy arrays with a leading (T + 1) axis (row c = after cycle c).
      decisions: (T, S, F, 2) int32 the decisions in force in cycle c + 1 (row c), by strategy slot.
      issued: (T, S, F, 2) int32 the decisions the strategies returned after cycle c + 1, by strategy slot,
        after clamping (row = the previous decisions where a call failed or was skipped).
    """

    states: Any
    decisions: np.ndarray
    issued: np.ndarray


class StrategyError(InvalidInputError):
    """A strategy returned decisions the original has no treatment for. ``fault`` names the team, the cycle
    and the problem; ``record`` is ``(MatchResult, Trajectory)`` of the cycles played."""

    def __init__(self, fault: StrategyFault, record: tuple[MatchResult, Trajectory] | None = None) -> None:
        super().__init__(str(fault))
        self.fault = fault
        self.record = record


def resolve_mission(mission: Any, noise: bool | None = None, physics: str | None = None,
                    total_seconds: int | None = None, **overrides: Any) -> Any:
    """A mission object from a name or a mission object, with the given settings applied.

    ``None`` keeps a mission object's own setting; for a name, None means noise on, physics "urwpg" and the
    mission's default length. ``overrides`` are other mission fields (e.g. ``server_drive=False``).
    """
    if isinstance(mission, str):
        from .. import missions as _missions

        return _missions.make(mission, noise=True if noise is None else bool(noise),
                              physics="urwpg" if physics is None else physics, total_seconds=total_seconds,
                              **overrides)
    if not all(hasattr(mission, a) for a in ("step", "init", "params", "replace")):
        raise ValueError(f"mission: expected a mission name (e.g. 'match3v3') or a mission object "
                         f"(urwpg_jax.make(name)), got a {type(mission).__name__}")
    # Only what differs is changed, so an unchanged mission keeps its identity (and its compiled functions).
    params, p = mission.params, {}
    if noise is not None and (params.pose_noise, params.obs_noise) != (bool(noise), bool(noise)):
        p.update(pose_noise=bool(noise), obs_noise=bool(noise))
    if physics is not None and params.physics != physics:
        p["physics"] = physics
    changes: dict[str, Any] = {"params": params.replace(**p)} if p else {}
    if total_seconds is not None and total_seconds != mission.total_seconds:
        changes["total_seconds"] = total_seconds
    changes.update({k: v for k, v in overrides.items() if getattr(mission, k) != v})
    return mission.replace(**changes) if changes else mission


# ---- The key schedule of urwpg_jax.rollout (``_one_match`` / ``_decide``), so that a Match and a rollout on
# the same root key draw the same pose and observation noise:
#   k_init, k_first, k_run = split(root, 3); cycle t (1-based) uses split(k_run, T)[t - 1] -> (k_step, k_dec);
#   the observation of slot s uses split(k_dec, 4)[2 * s].
# With JAX's partitionable threefry (the default), split(k, T)[i] == fold_in(k, i) for every T, so the
# schedule does not depend on the rollout length T.
def split_root(root: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(init key, run key) of a match's root key."""
    k_init, _k_first, k_run = jax.random.split(root, 3)
    return k_init, k_run


def cycle_keys(run_key: jax.Array, cycle: int | jax.Array) -> tuple[jax.Array, jax.Array]:
    """(step key, decision key) of cycle ``cycle`` (1-based)."""
    if not jax.config.jax_threefry_partitionable:
        raise RuntimeError("urwpg_jax.reference.Match needs jax_threefry_partitionable=True (JAX's default) "
                           "to draw the same noise as a rollout of any length")
    k = jax.random.fold_in(run_key, cycle - 1)
    k_step, k_dec = jax.random.split(k)
    return k_step, k_dec


def observation_keys(dec_key: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Observation key of strategy slot 0 and slot 1."""
    keys = jax.random.split(dec_key, 4)
    return keys[0], keys[2]


_ZERO = F32(0)
_new = object.__new__
_set_x, _set_y, _set_z = (Vector3.__dict__[c].__set__ for c in "XYZ")  # slot setters, bypassing the coercion


def _v3(x: np.float32, z: np.float32) -> Vector3:
    """Vector3(x, 0, z) from float32 scalars (a fast path: a view builds a few hundred per call)."""
    v = _new(Vector3)
    _set_x(v, x)
    _set_y(v, _ZERO)
    _set_z(v, z)
    return v


def _vlist(arr: np.ndarray) -> list[Vector3]:
    """(n, 2) float32 array -> list of n Vector3."""
    return [_v3(x, z) for x, z in arr]


class _ViewFish(RoboFish):
    """A RoboFish of a Mission view whose rarely used part polygons are built on first access (a view is built
    twice per cycle; most strategies read only the pose and ``PolygonVertices[0]``)."""

    def __getattr__(self, name: str) -> Any:  # only called for attributes not set yet
        build = _LAZY_FISH.get(name)
        src = self.__dict__.get("_src")
        if build is None or src is None:
            raise AttributeError(name)
        value = build(*src)
        self.__dict__[name] = value
        return value


_LAZY_FISH: dict[str, Any] = {
    "BodyPolygonVertices": lambda parts, c: _vlist(parts[0, :5]),
    "LeftPectoralPolygonVertices": lambda parts, c: _vlist(parts[1, :4]),
    "RightPectoralPolygonVertices": lambda parts, c: _vlist(parts[2, :4]),
    "Tail1PolygonVertices": lambda parts, c: _vlist(parts[3, :4]),
    "Tail2PolygonVertices": lambda parts, c: _vlist(parts[4, :4]),
    "Tail3PolygonVertices": lambda parts, c: _vlist(parts[5, :4]),
    "LeftCaudalFinVertices": lambda parts, c: _vlist(parts[6, :3]),
    "RightCaudalFinVertices": lambda parts, c: _vlist(parts[7, :3]),
    "CollisionModelCenterPositionMm": lambda parts, c: _v3(*c[0]),
    "CollisionModelBodyCenterPositionMm": lambda parts, c: _v3(*c[1]),
    "CollisionModelTailCenterPositionMm": lambda parts, c: _v3(*c[2]),
    "PrePositionMm": lambda parts, c: Vector3(),
    "Tactic": lambda parts, c: Decision(0, 7),
    "PreTactic": lambda parts, c: Decision(0, 7),
    "TargetTactic": lambda parts, c: Decision(0, 7),
    "Collision": lambda parts, c: [],
    "HtFishVariables": lambda parts, c: {},
}
_FISH_DEFAULTS = {f.name: f.default for f in dataclasses.fields(RoboFish)
                  if f.default is not dataclasses.MISSING}


class Match:
    """One match, stepped cycle by cycle as the original server does.

    Args:
      mission: a mission name (``"match3v3"``, ``"Match3V3"`` or ``"水球3VS3"``) or a mission object
        (``urwpg_jax.make(...)``).
      strategies: one per strategy slot (slot 0 starts on the LEFT half; a one-team mission takes one, given
        alone or in a list): an IStrategy object, a strategy class, the path of a strategy file (holding a
        class ``Strategy``) or a built-in strategy name.
      seed: PRNG seed of the match (pose noise, observation noise, the original's random draws); the same
        seed gives the same match, and the same noise as ``rollout(mission, ..., keys=jax.random.key(seed)[None],
        initial_decisions="rest")``.
      noise: pose noise (``GlobalInterference``) and observation noise (``ImageProcessInterference``) on/off;
        None: on for a mission name, the mission object's own setting for an object.
      physics: "urwpg" (the original, quirks included) or "clean"; None: "urwpg" for a name, the object's own.
      total_seconds: match length [s]; None keeps the mission's (600 s for a name).
      initial: start from a given placement instead of the mission's own (to replay a recorded run of a
        mission that places at random): ``{"fish": [[x, z, heading], ...] (TeamsRef order), "balls": [[x, z],
        ...]}``, either key optional.
      overrides: other mission fields, e.g. ``server_drive=False`` for 花样游泳.
      key: the match's root PRNG key instead of ``seed`` (a tournament passes its batched rollouts' keys, so
        both kinds of match draw the same noise); typed or raw (uint32 (2,)).
      cycle_timeout: seconds a C# strategy's GetDecision may take before its process is killed (None: 10 s).

    Attributes:
      mission: the current :class:`~urwpg_jax.reference.model.Mission` view (exact, without noise).
      state: the current :class:`~urwpg_jax.match_state.MatchState` (JAX arrays).
      cycle: cycles played so far. done: the match is over. team_names: by strategy slot.
      errors: the strategy faults so far.
    """

    def __init__(self, mission: Any, strategies: Any, *, seed: int = 0, noise: bool | None = None,
                 physics: str | None = None, total_seconds: int | None = None, key: Any = None,
                 cycle_timeout: float | None = None, initial: dict[str, Any] | None = None,
                 **overrides: Any) -> None:
        self.sim = resolve_mission(mission, noise, physics, total_seconds, **overrides)
        self.params = self.sim.params
        self.num_teams = int(self.sim.num_teams)
        self.fish_per_team = int(self.sim.fish_per_team)
        strategies = _as_list(strategies, self.num_teams, self.sim.name)
        self.seed = int(seed)
        self.strategies: list[IStrategy] = []
        self._owned: list[Any] = []  # loaded here (not passed in as objects): closed by close()
        try:
            for s in strategies:
                strat = load_strategy(s, cycle_timeout=cycle_timeout)
                self.strategies.append(strat)
                if strat is not s:
                    self._owned.append(strat)
        except BaseException:
            self.close()
            raise
        self.errors: list[StrategyFault] = []
        names = []
        for s, strat in enumerate(self.strategies):
            name, err = team_name(strat, f"Team{s + 1}")
            names.append(name)
            if err:
                self._fault(StrategyFault(s, name, s, 0, err))
        self.team_names: tuple[str, ...] = tuple(names)
        self._fns = _compiled(self.sim)
        root = jax.random.key(self.seed) if key is None else _typed_key(key)
        init_key, self._run_key = split_root(root)
        self.state: MatchState = self.sim.init(init_key)
        if initial is not None:
            unknown = set(initial) - {"fish", "balls"}
            if unknown:
                raise ValueError(f"initial: unknown keys {sorted(unknown)}; give 'fish' ([[x, z, heading], ...]) "
                                 "and/or 'balls' ([[x, z], ...])")
            self.state = self.sim.place(self.state, initial.get("fish"), initial.get("balls"))
        f = self.fish_per_team
        # DecisionRef: indexed by TeamsRef index, as the original's (see the module docstring).
        self._decision_ref = np.tile(np.array(_INIT_DECISION, np.int32), (self.num_teams, f, 1))
        self.cycle = 0
        # The trajectory, packed (see _Packer): one int32 vector per row.
        self._rows: list[np.ndarray] = [np.asarray(self._fns.pack_state(self.state))]
        # The views of the current state (shapes, speeds; noisy poses after a cycle), as numpy arrays. At
        # kick-off they are computed eagerly (no observation noise yet: no strategy has been called).
        self._info, self._views = jax.device_get(self._fns.view(self.state, None))
        self._applied: list[np.ndarray] = []
        self._issued: list[np.ndarray] = []
        self._goals: list[Goal] = []
        self._fouls: list[Foul] = []
        self._aborted: list[int] = []
        self._geometry = _static_geometry(self.sim)

    # ---------------------------------------------------------------------------------------------- stepping
    @property
    def done(self) -> bool:
        return bool(self._info["done"])

    @property
    def exchanged(self) -> bool:
        """``IsExchangedHalfCourt`` now."""
        return bool(self._info["exchanged"])

    def _slot_of(self, team_id: int, exchanged: bool) -> int:
        if self.num_teams == 1:
            return 0
        return 1 - team_id if exchanged else team_id  # strategyId = (teamId + 1) % 2 after the exchange

    def decisions_by_slot(self) -> np.ndarray:
        """(S, F, 2) int32 the decisions that take effect in the next cycle, by strategy slot."""
        ex = self.exchanged
        return np.stack([self._decision_ref[self._slot_of(s, ex)] for s in range(self.num_teams)])

    def step(self) -> None:
        """Advance one cycle (a no-op once the match is over), then ask the strategies for their decisions.

        In a cycle where the original's step threw (its server catches the exception and skips the rest of
        the cycle) no strategy is called and the decisions in force stay. The cycle that ends the match still
        calls the strategies, as the original's server does (``NextStepProcess`` posts ``GetLocalDecision``
        after every ``ProcessControlRules``; it unloads the strategies only at the next loop): their decisions
        are recorded in ``issued`` and never applied.

        Raises:
          StrategyError: a strategy returned decisions the original has no treatment for (see module doc).
        """
        if self.done:
            return
        self.cycle += 1
        applied = self.decisions_by_slot()
        prev = self._info
        self.state, packed = self._fns.cycle(self.state, self._run_key, np.int32(self.cycle), applied)
        packed = np.asarray(packed)
        _, (info, views) = self._fns.cycle_packer.unpack(packed)
        self._info, self._views = info, views
        self._rows.append(packed[: self._fns.state_packer.offsets[-1]].copy())
        self._applied.append(applied)
        self._record_events(prev, info)
        pending: StrategyError | None = None
        aborted = bool(info["aborted"])
        if aborted:
            self._aborted.append(self.cycle)
        if not aborted:
            variables = self._variables()
            for team_id in range(self.num_teams):  # GetLocalDecision(i) for i in TeamsRef order
                slot = self._slot_of(team_id, self.exchanged)
                mission = self._mission_view(info, views, slot, variables, noisy=True)
                err = self._call(slot, team_id, mission)
                if err is not None and pending is None:
                    pending = err
        self._issued.append(self.decisions_by_slot())
        if pending is not None:
            pending.record = self.record()
            raise pending

    def run(self, cycles: int | None = None) -> tuple[MatchResult, Trajectory]:
        """Play ``cycles`` more cycles (None: to the end of the match) and return ``(result, trajectory)``.

        Raises:
          StrategyError: as :meth:`step`; its ``record`` holds the cycles played.
        """
        if cycles is not None and (isinstance(cycles, bool) or not isinstance(cycles, int) or cycles < 0):
            raise ValueError(f"cycles={cycles!r} must be a non-negative int or None (play to the end)")
        # A match that never ends (the original replays 5v5 shoot-outs after a tie) stops at a generous cap.
        cap = cycles if cycles is not None else 50 * int(self.sim.total_cycles)
        n = 0
        while not self.done and n < cap:
            self.step()
            n += 1
        return self.record()

    def close(self) -> None:
        """Close the strategies this Match loaded that hold resources (a C# strategy's process)."""
        for strat in getattr(self, "_owned", []):
            close = getattr(strat, "close", None)
            if callable(close):
                close()

    def __enter__(self) -> Match:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------------------------------- strategies
    def _fault(self, fault: StrategyFault) -> None:
        self.errors.append(fault)
        warnings.warn(f"strategy error: {fault}", RuntimeWarning, stacklevel=4)

    def _call(self, slot: int, team_id: int, mission: Mission) -> StrategyError | None:
        name = self.team_names[slot]
        try:
            out = self.strategies[slot].GetDecision(mission, team_id)
        except StrategyAbort as exc:  # the strategy cannot go on (its process hung or died): no treatment
            return StrategyError(StrategyFault(slot, name, team_id, self.cycle, str(exc)))
        except Exception as exc:  # the original catches everything here and keeps DecisionRef
            self._fault(StrategyFault(slot, name, team_id, self.cycle,
                                      f"GetDecision raised {type(exc).__name__}: {exc}; its fish keep their "
                                      "previous decisions (as the original)"))
            return None
        if out is None:  # the original: `if (decisions == null) return;`
            return None
        try:
            arr = check_decisions(decisions_array(out), self.fish_per_team, where="decisions")
        except (TypeError, InvalidInputError) as exc:
            return StrategyError(StrategyFault(slot, name, team_id, self.cycle,
                                               f"GetDecision returned unusable decisions: {exc}"))
        self._decision_ref[team_id] = np.clip(arr, 0, 15)  # SetDecisionsToFishes clamps to 0..15
        return None

    # ----------------------------------------------------------------------------------------------- views
    @property
    def mission(self) -> Mission:
        """The current Mission view, without observation noise (``teamId`` = index in ``TeamsRef``)."""
        host = self._fns.state_packer.unpack(self._rows[-1])
        exact = dict(self._views, pos=host.fish.pos[None], theta=host.fish.theta[None],
                     ball_pos=host.balls.pos[None])
        return self._mission_view(self._info, exact, 0, self._variables(), noisy=False)

    def observed_mission(self, slot: int) -> Mission:
        """The noisy Mission the strategy of ``slot`` was handed after the last cycle (the same draw)."""
        if self.cycle == 0:
            raise ValueError("no strategy has been called yet; call step() first")
        return self._mission_view(self._info, self._views, slot, self._variables(), noisy=True)

    def _variables(self) -> dict[str, str]:
        return {str(k): str(v) for k, v in self.sim.mission_variables(self.state).items()}

    def _mission_view(self, info: dict[str, Any], views: dict[str, Any], slot: int, variables: dict[str, str],
                      noisy: bool) -> Mission:
        f = self.fish_per_team
        g = self._geometry
        exchanged = bool(info["exchanged"])
        k = slot if noisy else 0
        pos, theta, bpos = views["pos"][k], views["theta"][k], views["ball_pos"][k]
        fish_f, ball_f = views["fish_f"], views["ball_f"]
        parts, hull, centers = views["parts"], views["hull"], views["centers"]
        scores = info["scores"]
        teams = []
        for t in range(self.num_teams):
            s = self._slot_of(t, exchanged)
            left = (s == 0) != exchanged
            para = TeamCommonPara(FishCount=f, MyHalfCourt=HalfCourt.LEFT if left else HalfCourt.RIGHT,
                                  Score=int(scores[s]), Name=self.team_names[s])
            fishes = []
            for j in range(f):
                i = s * f + j
                rf = _new(_ViewFish)
                d = rf.__dict__
                d.update(_FISH_DEFAULTS)
                d.update(g["fish"])
                v, vdir, omega, t1, t2, t3 = fish_f[i]
                d.update(PositionMm=_v3(*pos[i]), BodyDirectionRad=theta[i], VelocityMmPs=v,
                         VelocityDirectionRad=vdir, AngularVelocityRadPs=omega, TailToBodyAngle1=t1,
                         TailToBodyAngle2=t2, TailToBodyAngle3=t3, PolygonVertices=_vlist(hull[i]),
                         _src=(parts[i], centers[i]))
                fishes.append(rf)
            teams.append(Team(Para=para, Fishes=fishes))
        env = SimEnvironment(
            FieldInfo=Field(**g["field_ints"], **{name: _vlist(v) for name, v in g["field_blocks"].items()}),
            Balls=[Ball(PositionMm=_v3(*bpos[m]), RadiusMm=g["ball_radii"][m], VelocityMmPs=ball_f[m, 0],
                        VelocityDirectionRad=ball_f[m, 1]) for m in range(bpos.shape[0])],
            ObstaclesRect=[RectangularObstacle(**o) for o in g["rects"]],
            ObstaclesRound=[RoundedObstacle(**o) for o in g["rounds"]],
        )
        common = MissionCommonPara(
            Name=g["menu_name"], TeamCount=self.num_teams, FishCntPerTeam=f,
            TotalSeconds=int(info["total_seconds"]), MsPerCycle=int(self.params.ms_per_cycle),
            RemainingCycles=int(info["remaining_cycles"]), IsRunning=not bool(info["done"]),
            IsExchangedHalfCourt=exchanged,
        )
        return Mission(CommonPara=common, TeamsRef=teams, EnvRef=env, HtMissionVariables=dict(variables))

    # ---------------------------------------------------------------------------------------------- record
    def _record_events(self, prev: dict[str, Any], info: dict[str, Any]) -> None:
        for s in range(self.num_teams):
            if int(info["scores"][s]) > int(prev["scores"][s]):
                self._goals.append(Goal(self.cycle, s))
        before, now = prev.get("foul_flag"), info.get("foul_flag")
        if now is not None and before is not None:
            f = self.fish_per_team
            for i in np.flatnonzero((now != 0) & (before != now)):  # a new foul starts being served
                self._fouls.append(Foul(self.cycle, int(i) // f, int(i) % f, int(now[i])))

    def result(self) -> MatchResult:
        """The :class:`MatchResult` of the cycles played so far."""
        info = self._info
        scores = tuple(int(x) for x in info["scores"])
        done = bool(info["done"])
        winner = None
        if done and self.num_teams == 2 and hasattr(self.sim, "winner"):  # the score, or the mission's tie-break
            w = int(self.sim.winner(self.state))
            winner = None if w < 0 else w
        elif done and self.num_teams == 2 and scores[0] != scores[1]:
            winner = int(scores[1] > scores[0])
        return MatchResult(
            mission=str(self.sim.name), team_names=self.team_names, scores=scores, winner=winner, done=done,
            cycles=self.cycle, period=int(info["period"]), goals=list(self._goals), fouls=list(self._fouls),
            errors=list(self.errors), measure=tuple(float(x) for x in info["measure"]),
            measure_name=str(self.sim.measure_name), aborted_cycles=list(self._aborted),
        )

    def record(self) -> tuple[MatchResult, Trajectory]:
        """``(MatchResult, Trajectory)`` of the cycles played so far."""
        f = self.fish_per_team
        empty = np.zeros((0, self.num_teams, f, 2), np.int32)
        states = self._fns.state_packer.unpack(np.stack(self._rows))
        traj = Trajectory(states=states,
                          decisions=np.stack(self._applied).astype(np.int32) if self._applied else empty,
                          issued=np.stack(self._issued).astype(np.int32) if self._issued else empty)
        return self.result(), traj


def _as_list(strategies: Any, num_teams: int, mission: str) -> list[Any]:
    """The strategies as a list of one per slot (a one-team mission also takes a single spec)."""
    if isinstance(strategies, (str, os.PathLike)) or not isinstance(strategies, (list, tuple)):
        strategies = [strategies]
    strategies = list(strategies)
    if len(strategies) != num_teams:
        example = "'strategies/templates/strategy3v3.py', 'my_strategy.py'" if num_teams == 2 else "'my_strategy.py'"
        raise ValueError(f"strategies: {mission} has {num_teams} team(s); give exactly {num_teams} "
                         f"strateg{'ies' if num_teams > 1 else 'y'} (one per team), e.g. [{example}], "
                         f"got {len(strategies)}")
    return strategies


def _typed_key(key: Any) -> jax.Array:
    """A typed PRNG key from a typed or raw (uint32 (2,)) key."""
    k = jnp.asarray(key)
    return k if jnp.issubdtype(k.dtype, jax.dtypes.prng_key) else jax.random.wrap_key_data(k)


def _info(sim: Any, state: MatchState) -> dict[str, Any]:
    """The few scalars of a state the host needs every cycle."""
    out = {"scores": state.scores, "remaining_cycles": state.remaining_cycles,
           "total_seconds": state.total_seconds, "exchanged": state.exchanged, "period": state.period,
           "done": state.done, "aborted": state.contacts.aborted, "measure": sim.measure(state)}
    flag = getattr(state.rules, "foul_flag", None)
    if flag is not None:
        out["foul_flag"] = flag
    return out


class _Packer:
    """Packs a pytree of float32/int32/bool arrays into one int32 vector inside jit (float32 bit-cast, so
    exact), and unpacks it on the host: one device-to-host transfer per cycle instead of one per leaf."""

    def __init__(self, template: Any) -> None:
        leaves, self.treedef = jax.tree_util.tree_flatten(template)
        self.shapes = [tuple(np.shape(x)) for x in leaves]
        self.dtypes = [np.dtype(x.dtype) for x in leaves]
        for dt in self.dtypes:
            if dt not in (np.float32, np.int32, np.bool_):
                raise TypeError(f"cannot pack a {dt} leaf (only float32, int32 and bool)")
        sizes = [int(np.prod(sh)) for sh in self.shapes]
        self.offsets = np.cumsum([0, *sizes])

    def pack(self, tree: Any) -> jax.Array:
        leaves = jax.tree_util.tree_leaves(tree)
        flat = [jax.lax.bitcast_convert_type(x, jnp.int32) if x.dtype == jnp.float32 else x.astype(jnp.int32)
                for x in leaves]
        return jnp.concatenate([x.reshape(-1) for x in flat])

    def unpack(self, packed: np.ndarray) -> Any:
        """(..., L) int32 -> the pytree with leading axes ``...`` on every leaf."""
        lead = packed.shape[:-1]
        out = []
        for k, (sh, dt) in enumerate(zip(self.shapes, self.dtypes, strict=True)):
            seg = packed[..., self.offsets[k]:self.offsets[k + 1]]
            if dt == np.float32:
                arr = np.ascontiguousarray(seg).view(np.float32)
            elif dt == np.bool_:
                arr = seg != 0
            else:
                arr = seg.copy()
            out.append(arr.reshape(lead + sh))
        return jax.tree_util.tree_unflatten(self.treedef, out)


# --------------------------------------------------------------------------------------------- compilation
@dataclasses.dataclass(frozen=True)
class _Compiled:
    cycle: Any  # (state, run_key, cycle_no, decisions) -> (new state, packed (new state, (info, views)))
    view: Any  # (state, key or None) -> (info, views), not jitted (used once, at kick-off)
    cycle_packer: _Packer
    state_packer: _Packer
    pack_state: Any


_CACHE: dict[int, tuple[Any, _Compiled]] = {}


def _compiled(sim: Any) -> _Compiled:
    """The jitted cycle and view functions of a mission (cached per mission object)."""
    hit = _CACHE.get(id(sim))
    if hit is not None and hit[0] is sim:
        return hit[1]
    from ..observe import observe

    params = sim.params

    def view(state: MatchState, key: jax.Array | None) -> tuple[dict[str, Any], dict[str, Any]]:
        """(info, views): what the host needs to build the Mission views, in few arrays (one transfer)."""
        fs, bs = state.fish, state.balls
        if params.clone_point == "draw":
            shape = fish_shape(params.fish, fs.pos, fs.theta, fs.tail)
        else:  # the clone holds the polygons of the last pose computation (urwpg_jax.observe)
            c = state.contacts
            shape = fish_shape(params.fish, c.polygon_pos, c.polygon_theta, c.polygon_tail)
        if key is None:  # the exact view
            pos, theta, bpos = fs.pos[None], fs.theta[None], bs.pos[None]
        else:
            keys = observation_keys(key)
            obs = [observe(params, state, s, keys[s]) for s in range(sim.num_teams)]
            # observe(slot) gives (own, opp) team views; put them back in slot order (fish index slot*F + j).
            if sim.num_teams == 2:
                pos = jnp.stack([jnp.concatenate([obs[0].own.pos, obs[0].opp.pos]),
                                 jnp.concatenate([obs[1].opp.pos, obs[1].own.pos])])
                theta = jnp.stack([jnp.concatenate([obs[0].own.theta, obs[0].opp.theta]),
                                   jnp.concatenate([obs[1].opp.theta, obs[1].own.theta])])
            else:
                pos, theta = obs[0].own.pos[None], obs[0].own.theta[None]
            bpos = jnp.stack([o.ball_pos for o in obs])
        views = {
            "pos": pos, "theta": theta, "ball_pos": bpos,
            "fish_f": jnp.concatenate([jnp.stack([fs.v, fs.vdir, fs.omega], -1), fs.tail], -1),
            "ball_f": jnp.stack([bs.v, bs.vdir], -1),
            "parts": shape.parts, "hull": shape.hull,
            "centers": jnp.stack([shape.root_center, shape.body_center, shape.tail_center], 1),
        }
        return _info(sim, state), views

    def cycle(state: MatchState, run_key: jax.Array, cycle_no: jax.Array, decisions: jax.Array
              ) -> tuple[MatchState, Any]:
        k_step, k_dec = cycle_keys(run_key, cycle_no)
        new = sim.step(k_step, state, decisions)
        return new, view(new, k_dec)

    # Pack (new state, info, noisy views) of a cycle, and (info, exact views) of a view, into one vector each.
    state0 = jax.eval_shape(sim.init, jax.random.key(0))
    dummy_key = jax.random.key(0)
    cyc_packer = _Packer(jax.eval_shape(lambda st: (st, view(st, dummy_key)), state0))
    state_packer = _Packer(state0)

    def cycle_packed(state: MatchState, run_key: jax.Array, cycle_no: jax.Array, decisions: jax.Array
                     ) -> tuple[MatchState, jax.Array]:
        new, out = cycle(state, run_key, cycle_no, decisions)
        return new, cyc_packer.pack((new, out))

    jcycle = jax.jit(cycle_packed)
    fns = _Compiled(jcycle, view, cyc_packer, state_packer, jax.jit(state_packer.pack))
    _CACHE[id(sim)] = (sim, fns)
    return fns


def _static_geometry(sim: Any) -> dict[str, Any]:
    """What the Mission views take from the mission, not the state: sizes, field, ball radii, obstacles."""
    p = sim.params
    fg, fd = p.fish, p.field
    t1, t2, t3 = fg.tail_joint_lengths
    fish = dict(BodyLength=fg.body_length, BodyWidth=fg.body_width, HeadLength=fg.head_length,
                TailJointLength1=t1, TailJointLength2=t2, TailJointLength3=t3,
                CollisionModelRadiusMm=fg.root_radius, CollisionModelBodyRadiusMm=fg.body_radius,
                CollisionModelTailRadiusMm=fg.tail_radius,
                FishBodyRadiusMm=int(np.sqrt(fg.body_length ** 2 + fg.body_width ** 2)) // 2)
    field_ints = dict(FieldLengthXMm=fd.length_x, FieldLengthZMm=fd.length_z, GoalDepthMm=fd.goal_depth,
                      GoalWidthMm=fd.goal_width, ForbiddenZoneLengthXMm=fd.forbidden_zone_x,
                      ForbiddenZoneLengthZMm=fd.forbidden_zone_z,
                      CenterCircleRadiusMm=fd.center_circle_radius,
                      LeftMm=fd.left, RightMm=fd.right, TopMm=fd.top, BottomMm=fd.bottom)
    blocks = fd.goal_blocks_array()
    field_blocks = {"BorderLeftTopVertices": blocks[0], "BorderLeftBottomVertices": blocks[1],
                    "BorderRightTopVertices": blocks[2], "BorderRightBottomVertices": blocks[3]}
    return dict(fish=fish, field_ints=field_ints, field_blocks=field_blocks,
                ball_radii=[int(r) for r in sim.ball_radii], menu_name=str(getattr(sim, "menu_name", "") or sim.name),
                rects=obstacle_views(sim.obstacles)[0], rounds=obstacle_views(sim.obstacles)[1])


def obstacle_views(obstacles: Any) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Keyword arguments of the clone's ``RectangularObstacle`` and ``RoundedObstacle`` views.

    The original clones an obstacle through ``new RectangularObstacle()`` + ``CopyTo``, which copies the name,
    centre, length, width and directions but not the collision data: the clone's ``PolygonVertices`` are four
    zero vectors and its ``CircumcircleRadiusMm`` is 0 (a strategy that needs the corners computes them).
    """
    if obstacles is None:
        return [], []
    rects = []
    for i in range(int(obstacles.rect.shape[0])):
        c = np.asarray(obstacles.rect_center[i], np.float32)
        rects.append(dict(PositionMm=_v3(c[0], c[1]), LengthMm=int(obstacles.rect_length[i]),
                          WidthMm=int(obstacles.rect_width[i]),
                          DirectionRad=F32(obstacles.rect_direction[i]), Name=obstacles.rect_names[i]))
    rounds = [dict(PositionMm=_v3(*np.asarray(obstacles.round_center[i], np.float32)),
                   RadiusMm=int(obstacles.round_radius[i]), Name=obstacles.round_names[i])
              for i in range(int(obstacles.round_center.shape[0]))]
    return rects, rounds


__all__ = ["Decision", "Foul", "Goal", "Match", "MatchResult", "StrategyError", "StrategyFault", "Trajectory",
           "cycle_keys", "split_root"]
