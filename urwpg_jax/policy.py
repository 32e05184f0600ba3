"""Batch policies: pure functions from one team's observation to its decisions.

A :class:`Policy` is what the batch simulator calls each cycle for one team of one match (vmap adds the
batch). ``decide(policy_params, obs, key, policy_state) -> (decisions, policy_state)`` with decisions
(F, 2) int32 ``[VCode, TCode]`` in fish order; ``policy_state`` carries memory across cycles (for example
PoseToPose's ``times`` counter). Policy parameters are a pytree of arrays so CMA-ES can batch over them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp

from .observe import Observation
from .state import I32

DecideFn = Callable[[Any, Observation, jax.Array, Any], tuple[jax.Array, Any]]


def _no_state(fish_per_team: int) -> Any:
    return jnp.zeros((fish_per_team,), I32)


@dataclasses.dataclass(frozen=True)
class Policy:
    """A named batch policy.

    Attributes:
      name: short identifier (used in tournaments and replays).
      decide: the pure decision function (see module docstring).
      init_state: ``fish_per_team -> policy_state`` at kick-off (a pytree of arrays with fixed shapes).
      default_params: the policy's default parameter pytree (arrays; ``()`` when it has none).
      members: for a policy that plays one of several policies per match (``search.evaluate.multi_policy``:
        params ``(idx, (params_0, ...))``, state the tuple of the members' states), the members; rollouts
        then run each member's own program on the matches that pick it (:mod:`urwpg_jax.programs`).
    """

    name: str
    decide: DecideFn
    init_state: Callable[[int], Any] = _no_state
    default_params: Any = ()
    members: tuple[Policy, ...] | None = None

    def __hash__(self) -> int:  # identity hash: policies are static arguments of jitted rollouts
        return id(self)

    def __eq__(self, other: object) -> bool:
        return self is other


def constant_policy(vcode: int, tcode: int, name: str | None = None) -> Policy:
    """Every fish swims with the same gears every cycle (useful for tests and baselines)."""
    if not (0 <= vcode <= 15 and 0 <= tcode <= 15):
        raise ValueError(f"constant_policy: VCode={vcode} and TCode={tcode} must be in 0..15")

    def decide(params: Any, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
        f = obs.own.pos.shape[0]
        return jnp.tile(jnp.array([[vcode, tcode]], I32), (f, 1)), state

    return Policy(name=name or f"constant_V{vcode}_T{tcode}", decide=decide)
