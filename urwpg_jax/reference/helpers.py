"""``URWPGSim2D.StrategyHelper.Helpers`` for IStrategy ports: PoseToPose and Dribble, original signatures.

The computation is :mod:`urwpg_jax.helpers` (the JAX version the batch policies use), so an IStrategy that
calls these and its JAX twin that calls :func:`urwpg_jax.helpers.pose_to_pose` get the same gears.

``ref`` arguments: the C# ``ref Decision decision`` is a :class:`~urwpg_jax.reference.model.Decision` object,
updated **in place** (so ``Helpers.Dribble(decisions[i], fish, ...)`` fills ``decisions[i]`` as in C#) and
also
returned. ``ref int times`` cannot be updated in place (a Python int is immutable), so it is **returned**:

    C#:      StrategyHelper.Helpers.PoseToPose(ref decisions[i], fish, pt, dir, 30f, 8 * b.RadiusMm, ms, ref
    times); Python:  _, self.times = Helpers.PoseToPose(decisions[i], fish, pt, dir, 30, 8 * b.RadiusMm, ms,
    self.times)
"""
# The names below are the C# names of the original on purpose (line-by-line ports).
# ruff: noqa: N802, N803

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from .model import Decision, RoboFish, Vector3

F32 = np.float32


@functools.cache
def _jitted() -> tuple[Any, Any]:
    import jax

    from .. import helpers as jh

    def p2p(fish: Any, dest: Any, dest_dir: Any, ang: Any, dis: Any, times: Any, ms: int) -> Any:
        return jh.pose_to_pose(fish, dest, dest_dir, ang, dis, times, ms_per_cycle=ms)

    def drb(fish: Any, dest: Any, dest_dir: Any, t1: Any, t2: Any, dis: Any, v1: Any, v2: Any, cyc: Any,
            flag: Any, ms: int) -> Any:
        return jh.dribble(fish, dest, dest_dir, t1, t2, dis, v1, v2, cyc, flag=flag, ms_per_cycle=ms)

    return jax.jit(p2p, static_argnums=6), jax.jit(drb, static_argnums=10)


def _fish_view(fish: RoboFish) -> Any:
    from ..observe import TeamView

    hull = np.zeros((7, 2), np.float32)
    for k, v in enumerate(fish.PolygonVertices[:7]):
        hull[k] = (v.X, v.Z)
    return TeamView(
        pos=np.array([fish.PositionMm.X, fish.PositionMm.Z], np.float32),
        theta=F32(fish.BodyDirectionRad), v=F32(fish.VelocityMmPs), vdir=F32(fish.VelocityDirectionRad),
        omega=F32(fish.AngularVelocityRadPs), hull=hull,
    )


def _xz(p: Vector3) -> np.ndarray:
    return np.array([p.X, p.Z], np.float32)


def _ms(ms: Any) -> int:
    if isinstance(ms, bool) or int(ms) != ms or not 1 <= int(ms) <= 10_000:
        raise ValueError(f"msPerCycle={ms!r} must be an int in 1..10000 (mission.CommonPara.MsPerCycle)")
    return int(ms)


class Helpers:
    """``StrategyHelper.Helpers`` (static methods)."""

    @staticmethod
    def PoseToPose(decision: Decision | None, fish: RoboFish, destPtMm: Vector3, destDirRad: Any,
                   angThreshold: Any, disThreshold: Any, msPerCycle: int, times: int) -> tuple[Decision, int]:
        """Steer ``fish`` to the pose (``destPtMm``, ``destDirRad``) (developer guide 5.1, spec 7).

        Args:
          decision: the ``ref Decision``: updated in place (a new Decision if None). fish: a RoboFish of the
            mission handed to GetDecision. destPtMm: target point [mm]. destDirRad: target heading [rad].
          angThreshold: [deg] (30 advised). disThreshold: [mm] distance of the temporary point behind the
            target (``8 * b.RadiusMm`` advised). msPerCycle: ``mission.CommonPara.MsPerCycle``.
          times: the ``ref int times`` counter (0 to start; the caller resets it once the pose is reached).
        Returns:
          (decision, times): the updated decision (the same object) and the new ``times``.
        """
        p2p, _ = _jitted()
        vc, tc, t = p2p(_fish_view(fish), _xz(destPtMm), F32(destDirRad), F32(angThreshold),
                        F32(disThreshold), np.int32(times), _ms(msPerCycle))
        d = decision if decision is not None else Decision()
        d.VCode, d.TCode = int(vc), int(tc)
        return d, int(t)

    @staticmethod
    def Dribble(decision: Decision | None, fish: RoboFish, destPtMm: Vector3, destDirRad: Any,
                angleTheta1: Any, angleTheta2: Any, disThreshold: Any, VCode1: int, VCode2: int, cycles: int,
                msPerCycle: int, flag: bool) -> Decision:
        """Dribble: steer ``fish`` (and the ball it pushes) at ``destPtMm`` (developer guide 5.2, spec 7).

        Args:
          decision: the ``ref Decision``: updated in place (a new Decision if None). fish, destPtMm,
            destDirRad: as PoseToPose. angleTheta1, angleTheta2: [deg] heading-error thresholds (5, 10
            advised). disThreshold: [mm] (150). VCode1, VCode2: far / near speed gears (6, 4). cycles:
            gear-switch estimate in cycles (15). msPerCycle: ``CommonPara.MsPerCycle``. flag: True measures
            from ``PositionMm``, False from the head ``PolygonVertices[0]``.
        Returns:
          the updated decision (the same object).
        """
        _, drb = _jitted()
        vc, tc = drb(_fish_view(fish), _xz(destPtMm), F32(destDirRad), F32(angleTheta1), F32(angleTheta2),
                     F32(disThreshold), F32(VCode1), F32(VCode2), F32(cycles), np.bool_(flag),
                     _ms(msPerCycle))
        d = decision if decision is not None else Decision()
        d.VCode, d.TCode = int(vc), int(tc)
        return d

    @staticmethod
    def GetAngleDegree(v: Vector3) -> np.float32:
        """Direction of ``v`` (X, Z) in degrees in (-180, 180]; 0 for the zero vector (the helpers' own)."""
        x, y = F32(v.X), F32(v.Z)
        if x == 0:  # |x| < float.Epsilon holds only for 0
            return F32(90.0) if y > 0 else F32(-90.0) if y < 0 else F32(0.0)
        base = F32(180 * math.atan(float(y / x)) / math.pi)
        if x < 0:
            return base + F32(180.0) if y >= 0 else base - F32(180.0)
        return base


class StrategyHelper:
    """The namespace ``URWPGSim2D.StrategyHelper``: ``StrategyHelper.Helpers.PoseToPose(...)`` ports as is."""

    Helpers = Helpers
