"""What a strategy sees: a noisy copy of the match from one team's point of view (spec 2.6, 8).

The original clones the mission, adds ``ImageProcessInterference`` to every fish's ``PositionMm`` and
``BodyDirectionRad`` and every ball's ``PositionMm`` (the polygon vertices, speeds and codes are copied
unchanged), and calls the strategy with ``teamId`` = its index in ``TeamsRef``. Coordinates are absolute for
both teams. The noise is drawn from a JAX key here (the original's ``System.Random`` cannot be seeded).

Which polygons the clone holds: the server takes the clone on a worker thread right after the rules while the
UI thread runs ``Draw`` (which rebuilds the polygons at the final pose with the new tail angles), and the
clone almost always comes first. Its ``PolygonVertices`` are therefore those of the last pose computation
(``state.contacts.polygon_*``: after the locomotion or a collision detector), which lag the final pose after a
wall clamp, a response nudge or a re-placement by the rules. ``params.clone_point = "draw"`` gives the
post-``Draw`` view instead. The Python adapter, the C# bridge and these observations all use the same view.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .match_state import MatchState, slot_is_left, teams_ref_index
from .params import Params
from .shapes import fish_shape
from .state import F32, I32

OBS_POS_NOISE_MM = 30.0  # +-U(0,1)*30 mm on X and on Z
OBS_HEADING_NOISE_RAD = float(np.deg2rad(5.0))  # +-U(0,1)*5 degrees


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class TeamView:
    """One team's fish as a strategy sees them; F = fish per team, in fish order (0 fish for the missing
    opponent of a one-team mission).

    Attributes:
      pos: (F, 2) float32 [mm] ``PositionMm`` (noisy). theta: (F,) float32 [rad] ``BodyDirectionRad`` (noisy).
      v: (F,) float32 [mm/s]. vdir: (F,) float32 [rad]. omega: (F,) float32 [rad/s].
      hull: (F, 7, 2) float32 [mm] ``PolygonVertices`` (exact, as the clone holds them: see the module
        docstring); ``hull[:, 0]`` is the head point.
    """

    pos: jax.Array
    theta: jax.Array
    v: jax.Array
    vdir: jax.Array
    omega: jax.Array
    hull: jax.Array

    @property
    def head(self) -> jax.Array:
        return self.hull[:, 0]


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Observation:
    """The mission as handed to ``GetDecision(mission, teamId)``, from team ``team_id``'s side.

    Attributes:
      own: TeamView of the deciding team. opp: TeamView of the other team (0 fish in one-team missions).
      ball_pos: (M, 2) float32 [mm] (noisy). ball_v: (M,) float32 [mm/s]. ball_vdir: (M,) float32 [rad].
      team_id: () int32 index into ``TeamsRef`` (what the original passes as ``teamId``).
      is_left: () bool ``Para.MyHalfCourt == LEFT``.
      exchanged: () bool ``IsExchangedHalfCourt``.
      remaining_cycles: () int32. total_seconds: () int32. period: () int32 ``CompetitionPeriod``.
      own_score, opp_score: () int32 (``opp_score`` 0 in one-team missions).
      info: the mission's :meth:`~urwpg_jax.missions.base.Mission.public_info` (what ``HtMissionVariables``
        says, as arrays; ``()`` for missions with none).
    """

    own: TeamView
    opp: TeamView
    ball_pos: jax.Array
    ball_v: jax.Array
    ball_vdir: jax.Array
    team_id: jax.Array
    is_left: jax.Array
    exchanged: jax.Array
    remaining_cycles: jax.Array
    total_seconds: jax.Array
    period: jax.Array
    own_score: jax.Array
    opp_score: jax.Array
    info: Any = ()


def image_noise(key: jax.Array, n: int) -> tuple[jax.Array, jax.Array]:
    """``ImageProcessInterference`` for n objects: ((n, 2) [mm] position offsets, (n,) [rad] heading offsets)."""
    k1, k2 = jax.random.split(key)
    u = jax.random.uniform(k1, (n, 3), F32)
    sign = jnp.where(jax.random.bernoulli(k2, 0.5, (n, 3)), F32(1), F32(-1))
    pos = (sign[:, :2] * u[:, :2] * F32(OBS_POS_NOISE_MM)).astype(F32)
    head = (sign[:, 2] * u[:, 2] * F32(OBS_HEADING_NOISE_RAD)).astype(F32)
    return pos, head


def view_hull(params: Params, state: MatchState) -> jax.Array:
    """(N, 7, 2) float32 [mm] the ``PolygonVertices`` of every fish in the strategies' clone."""
    fish = state.fish
    if params.clone_point == "draw":
        return fish_shape(params.fish, fish.pos, fish.theta, fish.tail).hull
    c = state.contacts
    return fish_shape(params.fish, c.polygon_pos, c.polygon_theta, c.polygon_tail).hull


def observe(params: Params, state: MatchState, slot: int, key: jax.Array, info: Any = ()) -> Observation:
    """The observation of strategy slot ``slot`` after this cycle.

    Args:
      slot: static strategy slot (0 .. T-1). key: PRNG key for the image noise (ignored when
        ``params.obs_noise`` is off). info: the mission's public info of this state.
    """
    fish, balls = state.fish, state.balls
    n, m = fish.pos.shape[0], balls.pos.shape[0]
    t = state.scores.shape[0]
    f = n // t
    pos, theta, bpos = fish.pos, fish.theta, balls.pos
    if params.obs_noise:
        kf, kb = jax.random.split(key)
        dpos, dth = image_noise(kf, n)
        pos, theta = pos + dpos, theta + dth
        bpos = bpos + image_noise(kb, m)[0]
    hull = view_hull(params, state)

    def view(s: int | None) -> TeamView:
        sl = slice(s * f, (s + 1) * f) if s is not None else slice(0, 0)
        return TeamView(pos=pos[sl], theta=theta[sl], v=fish.v[sl], vdir=fish.vdir[sl], omega=fish.omega[sl],
                        hull=hull[sl])

    other = 1 - slot if t == 2 else None
    return Observation(
        own=view(slot), opp=view(other), ball_pos=bpos, ball_v=balls.v, ball_vdir=balls.vdir,
        team_id=teams_ref_index(state.exchanged, slot, t), is_left=slot_is_left(state.exchanged, slot),
        exchanged=state.exchanged, remaining_cycles=state.remaining_cycles.astype(I32),
        total_seconds=state.total_seconds.astype(I32), period=state.period.astype(I32),
        own_score=state.scores[slot], opp_score=state.scores[other] if other is not None else jnp.zeros((), I32),
        info=info,
    )
