"""Run a batch :class:`~urwpg_jax.policy.Policy` as an ``IStrategy``, so any JAX strategy (built-in, or tuned
gains loaded from a search) can play in the reference :class:`~urwpg_jax.reference.Match`.

``GetDecision(mission, teamId)`` turns the (noisy) ``Mission`` view it is handed into the
:class:`~urwpg_jax.observe.Observation` the batch simulator would give the same team, and calls the jitted
policy on it. The policy's own state (e.g. PoseToPose's ``times``) is kept between calls, as a C# strategy
keeps its fields. The policy's PRNG key is derived from a counter (``seed`` + call number): deterministic
policies (all built-ins) decide exactly as in a batch rollout.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ..observe import Observation, TeamView
from ..policy import Policy
from .model import Decision, HalfCourt, Mission, Team

F32 = np.float32


def _team_view(team: Team) -> TeamView:
    fishes = team.Fishes
    return TeamView(
        pos=jnp.asarray(np.array([[f.PositionMm.X, f.PositionMm.Z] for f in fishes], F32)),
        theta=jnp.asarray(np.array([f.BodyDirectionRad for f in fishes], F32)),
        v=jnp.asarray(np.array([f.VelocityMmPs for f in fishes], F32)),
        vdir=jnp.asarray(np.array([f.VelocityDirectionRad for f in fishes], F32)),
        omega=jnp.asarray(np.array([f.AngularVelocityRadPs for f in fishes], F32)),
        hull=jnp.asarray(np.array([[[p.X, p.Z] for p in f.PolygonVertices] for f in fishes], F32)),
    )


def _empty_view() -> TeamView:
    z = jnp.zeros((0,), jnp.float32)
    return TeamView(pos=jnp.zeros((0, 2), jnp.float32), theta=z, v=z, vdir=z, omega=z,
                    hull=jnp.zeros((0, 7, 2), jnp.float32))


@functools.cache
def _simulator_mission(menu_name: str) -> Any:
    """The simulator's mission for a Mission view's ``CommonPara.Name`` (any of the mission's names)."""
    from .. import missions  # noqa: PLC0415

    return missions.make(menu_name)


def observation_from_mission(mission: Mission, team_id: int, sim: Any = None) -> Observation:
    """The :class:`Observation` of team ``TeamsRef[team_id]`` from a ``Mission`` view (no noise is added).

    ``sim`` (the simulator's mission; default: the one named by ``CommonPara.Name``) turns the view's
    ``HtMissionVariables`` into the policy's ``obs.info``.
    """
    own = mission.TeamsRef[team_id]
    opp_view = _team_view(mission.TeamsRef[1 - team_id]) if len(mission.TeamsRef) == 2 else _empty_view()
    opp_score = mission.TeamsRef[1 - team_id].Para.Score if len(mission.TeamsRef) == 2 else 0
    balls = mission.EnvRef.Balls
    cp = mission.CommonPara
    sim = _simulator_mission(cp.Name) if sim is None else sim
    return Observation(
        own=_team_view(own), opp=opp_view,
        ball_pos=jnp.asarray(np.array([[b.PositionMm.X, b.PositionMm.Z] for b in balls], F32).reshape(-1, 2)),
        ball_v=jnp.asarray(np.array([b.VelocityMmPs for b in balls], F32)),
        ball_vdir=jnp.asarray(np.array([b.VelocityDirectionRad for b in balls], F32)),
        team_id=jnp.asarray(team_id, jnp.int32),
        is_left=jnp.asarray(own.Para.MyHalfCourt == HalfCourt.LEFT),
        exchanged=jnp.asarray(bool(cp.IsExchangedHalfCourt)),
        remaining_cycles=jnp.asarray(cp.RemainingCycles, jnp.int32),
        total_seconds=jnp.asarray(cp.TotalSeconds, jnp.int32),
        period=jnp.asarray(int(mission.HtMissionVariables.get("CompetitionPeriod", "0")), jnp.int32),
        own_score=jnp.asarray(own.Para.Score, jnp.int32), opp_score=jnp.asarray(opp_score, jnp.int32),
        info=sim.info_from_variables(dict(mission.HtMissionVariables)),
    )


class PolicyStrategy:
    """An ``IStrategy`` driven by a batch :class:`Policy`.

    Args:
      policy: the policy, or None to bind one at the first call with ``binder``.
      params: its parameter pytree (default: ``policy.default_params``).
      name: the team name ``GetTeamName`` returns (default: the policy's name, or the spec). seed: policy key
        seed. spec: the strategy spec it came from (for messages).
      binder: ``binder(sim_mission) -> (policy, params, label)``, called at the first ``GetDecision`` with the
        simulator's mission the view names (strategies close over the mission's constants).
    """

    def __init__(self, policy: Policy | None, params: Any = None, name: str | None = None, seed: int = 0,
                 spec: str | None = None, binder: Callable[[Any], tuple[Policy, Any, str]] | None = None) -> None:
        if policy is None and binder is None:
            raise ValueError("PolicyStrategy needs a policy or a binder")
        self.spec = spec
        self._binder = binder
        self._seed = int(seed)
        self._calls = 0
        self._state: Any = None
        self._sim: Any = None
        self.name = name or (policy.name if policy is not None else str(spec))
        self.policy: Policy | None = None
        if policy is not None:
            self._bind(policy, params)

    def _bind(self, policy: Policy, params: Any) -> None:
        self.policy = policy
        self.params = policy.default_params if params is None else params
        self._decide = jax.jit(lambda p, o, k, s: policy.decide(p, o, k, s))

    def bind(self, sim_mission: Any) -> tuple[Policy, Any]:
        """(policy, params) this strategy plays in ``sim_mission`` (binding it now if it has a binder): what a
        batch rollout needs to play the same strategy (``urwpg compat``, for tuned and learned files)."""
        if self.policy is None:
            assert self._binder is not None
            policy, params, _ = self._binder(sim_mission)
            self._bind(policy, params)
        assert self.policy is not None
        return self.policy, self.params

    def GetTeamName(self) -> str:  # noqa: N802 (the original's name)
        return self.name

    def GetDecision(self, mission: Mission, teamId: int) -> list[Decision]:  # noqa: N802, N803
        if self._sim is None:
            self._sim = _simulator_mission(mission.CommonPara.Name)
        if self.policy is None:
            assert self._binder is not None
            policy, params, _ = self._binder(self._sim)
            self._bind(policy, params)
        assert self.policy is not None
        obs = observation_from_mission(mission, teamId, self._sim)
        if self._state is None:
            self._state = self.policy.init_state(mission.CommonPara.FishCntPerTeam)
        key = jax.random.fold_in(jax.random.key(self._seed), self._calls)
        self._calls += 1
        dec, self._state = self._decide(self.params, obs, key, self._state)
        return [Decision(int(v), int(t)) for v, t in np.asarray(dec)]
