"""Dynamic state of fish and balls: arrays only, one match (vmap adds the batch axis in front).

Fish are stored flat, ``team * fish_per_team + j``, where ``team`` is the *strategy slot* (0 or 1), fixed for the
whole match. The original's ``TeamsRef`` order flips at the half-court exchange; missions map between the two.
Positions are [x, z] in mm (the original's Y is always 0 and is dropped).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

F32 = jnp.float32
I32 = jnp.int32


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class FishState:
    """All fish of one match; N = total fish.

    Attributes:
      pos: (N, 2) float32 [mm] ``PositionMm`` (centre of the body rectangle).
      prev_pos: (N, 2) float32 [mm] ``PrePositionMm``.
      theta: (N,) float32 [rad] ``BodyDirectionRad`` in (-pi, pi].
      prev_theta: (N,) float32 [rad] ``PreBodyDirectionRad``.
      v: (N,) float32 [mm/s] ``VelocityMmPs``.
      vdir: (N,) float32 [rad] ``VelocityDirectionRad``.
      omega: (N,) float32 [rad/s] ``AngularVelocityRadPs``.
      vcode, tcode: (N,) int32 in 0..15, internal ``Tactic`` (the gear the ramp is at).
      pre_vcode, pre_tcode: (N,) int32, ``PreTactic``.
      target_vcode, target_tcode: (N,) int32, ``TargetTactic`` (the decision in force).
      tail: (N, 3) float32 [rad] ``TailToBodyAngle1..3`` (set by the tail animation each cycle).
      init_phase: (N,) float32 [rad] tail-wave initial phase (``InitPhase``).
    """

    pos: jax.Array
    prev_pos: jax.Array
    theta: jax.Array
    prev_theta: jax.Array
    v: jax.Array
    vdir: jax.Array
    omega: jax.Array
    vcode: jax.Array
    tcode: jax.Array
    pre_vcode: jax.Array
    pre_tcode: jax.Array
    target_vcode: jax.Array
    target_tcode: jax.Array
    tail: jax.Array
    init_phase: jax.Array

    @property
    def num(self) -> int:
        return int(self.pos.shape[-2])

    def replace(self, **changes: jax.Array) -> FishState:
        return dataclasses.replace(self, **changes)

    @staticmethod
    def at_rest(pos: jax.Array, theta: jax.Array, init_phase: jax.Array | None = None) -> FishState:
        """Fish at rest (``ResetSomeLocomotionPara``): V = omega = 0, directions = heading, gears V0/T7.

        Args:
          pos: (N, 2) [mm]. theta: (N,) [rad]. init_phase: (N,) [rad] or None for zeros.
        """
        pos = jnp.asarray(pos, F32)
        n = pos.shape[0]
        theta = jnp.asarray(theta, F32)
        zeros = jnp.zeros((n,), F32)
        v0 = jnp.zeros((n,), I32)
        t7 = jnp.full((n,), 7, I32)
        return FishState(
            pos=pos, prev_pos=pos, theta=theta, prev_theta=theta, v=zeros, vdir=theta, omega=zeros,
            vcode=v0, tcode=t7, pre_vcode=v0, pre_tcode=t7, target_vcode=v0, target_tcode=t7,
            tail=jnp.zeros((n, 3), F32),
            init_phase=zeros if init_phase is None else jnp.asarray(init_phase, F32),
        )


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class BallState:
    """All balls of one match; M = number of balls.

    Attributes:
      pos: (M, 2) float32 [mm] ``PositionMm``.
      v: (M,) float32 [mm/s] ``VelocityMmPs`` (>= 0).
      vdir: (M,) float32 [rad] ``VelocityDirectionRad``.
    """

    pos: jax.Array
    v: jax.Array
    vdir: jax.Array

    def replace(self, **changes: jax.Array) -> BallState:
        return dataclasses.replace(self, **changes)

    @staticmethod
    def at_rest(pos: jax.Array) -> BallState:
        pos = jnp.asarray(pos, F32)
        m = pos.shape[0]
        return BallState(pos=pos, v=jnp.zeros((m,), F32), vdir=jnp.zeros((m,), F32))


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Contacts:
    """What one collision pass leaves besides the moved fish and balls (``RoboFish.Collision`` flags and more).

    Attributes:
      fish_ball, fish_fish, fish_pool, fish_obstacle: (N,) bool ``FISH_BALL``, ``FISH_FISH``, ``FISH_POOL``
        (walls and goal blocks), ``FISH_OBSTACLE`` set this cycle.
      ball_fish: (M,) bool the ball was hit by a fish this cycle.
      ball_obstacle: (M,) bool ``Ball.Collision == BALL_OBSTACLE`` after the pass: every ball-obstacle
        detection sets it (hit) or clears it (miss) and a fish-ball hit clears it, so with obstacles the
        pass's last ball-obstacle detection decides (missions test it, e.g. 带球避障's ball foul).
      polygon_pos: (N, 2) float32 [mm], polygon_theta: (N,) float32 [rad], polygon_tail: (N, 3) float32
        [rad]: the pose and tail angles each fish's collision polygons (``PolygonVertices`` and the part
        polygons) were last built with. The pass rebuilds them only in its detectors, so they can lag the
        final pose (a wall clamp, a response nudge, a re-placement by the rules); the strategies' clone of
        the mission is taken before ``Draw`` rebuilds them (spec 2.1, :mod:`urwpg_jax.observe`).
      aborted: () bool the original's pass threw an exception this cycle (its server skips the rest of the
        cycle: later collision stages, the rules, ``Draw`` and the strategy calls).
    """

    fish_ball: jax.Array
    fish_fish: jax.Array
    fish_pool: jax.Array
    fish_obstacle: jax.Array
    ball_fish: jax.Array
    ball_obstacle: jax.Array
    polygon_pos: jax.Array
    polygon_theta: jax.Array
    polygon_tail: jax.Array
    aborted: jax.Array

    def replace(self, **changes: jax.Array) -> Contacts:
        return dataclasses.replace(self, **changes)

    @staticmethod
    def none(fish: FishState, num_balls: int) -> Contacts:
        """No contact; polygons at the current pose (what an identity collision pass leaves)."""
        n = fish.pos.shape[-2]
        lead = fish.pos.shape[:-2]
        zn = jnp.zeros(lead + (n,), bool)
        return Contacts(fish_ball=zn, fish_fish=zn, fish_pool=zn, fish_obstacle=zn,
                        ball_fish=jnp.zeros(lead + (num_balls,), bool),
                        ball_obstacle=jnp.zeros(lead + (num_balls,), bool), polygon_pos=fish.pos.astype(F32),
                        polygon_theta=fish.theta.astype(F32), polygon_tail=fish.tail.astype(F32),
                        aborted=jnp.zeros(lead, bool))
