"""Physics and field constants of URWPGSim2D, as pytrees separate from the state.

Everything here is a *constant of the original*, read from its shipped binaries and ``config.xml``
(``../shared/spec/behaviour.md`` sections 2-4). Arrays are traced leaves (so a batch can vmap over, say, a
perturbed speed table); integers that fix shapes or that the original uses as C# ``int`` are static metadata.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import jax
import jax.numpy as jnp
import numpy as np

PhysicsVariant = Literal["urwpg", "clean"]
PHYSICS_VARIANTS: tuple[str, ...] = ("urwpg", "clean")
# Where the strategies' clone of the mission is taken (spec 2.1 step 8): "rules" right after
# ProcessControlRules, before Draw rebuilds the collision polygons (the original server's usual order, so the
# clone's PolygonVertices lag the final pose after a push or a re-placement); "draw" after Draw.
CLONE_POINTS: tuple[str, ...] = ("rules", "draw")

# Core.DataBasedOnExperiment (spec 2.2): float32 values of the shipped DLL.
V_TABLE_MMPS = np.array(
    [0, 10, 35, 67, 98, 112, 135, 154, 175, 227, 273, 291, 298, 294, 307, 317], dtype=np.float32
)
T_TABLE_RADPS = np.array(
    [-0.394, -0.297, -0.244, -0.192, -0.137, -0.087, -0.052, 0, 0.052, 0.087, 0.137, 0.192, 0.244, 0.297,
     0.349, 0.349],
    dtype=np.float32,
)
SWITCH_CYCLES = np.where(np.eye(16, dtype=bool), 0, 10).astype(np.int32)  # 16x16, all 10 off the diagonal
BALL_ACCEL_MMPS2 = np.array([-250, -100, -25, -6.25], dtype=np.float32)

# 1920x1080 screen, 4 mm/px (spec 4, 11): the goal blocks the original computes from pixels.
GOAL_BLOCKS_3000 = np.array(
    [
        [[-1348, -1000], [-1348, -200], [-1500, -200], [-1500, -1000]],  # left-top
        [[-1348, 1000], [-1348, 200], [-1500, 200], [-1500, 1000]],  # left-bottom
        [[1348, -1000], [1348, -200], [1500, -200], [1500, -1000]],  # right-top
        [[1348, 1000], [1348, 200], [1500, 200], [1500, 1000]],  # right-bottom
    ],
    dtype=np.float32,
)


def _static(default: object = dataclasses.MISSING) -> dataclasses.Field:  # type: ignore[type-arg]
    return dataclasses.field(default=default, metadata={"static": True})


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Tables:
    """Gear tables of ``Core.DataBasedOnExperiment``.

    Attributes:
      v_table: (16,) float32 [mm/s] steady speed of each VCode.
      t_table: (16,) float32 [rad/s] angular speed of each TCode (negative turns left on screen).
      v_switch: (16, 16) int32 [cycles] ramp length from VCode i to j.
      t_switch: (16, 16) int32 [cycles] ramp length from TCode i to j.
      ball_accel: (4,) float32 [mm/s^2] piecewise ball friction for V >= 100, 50, 25, else.
    """

    v_table: jax.Array
    t_table: jax.Array
    v_switch: jax.Array
    t_switch: jax.Array
    ball_accel: jax.Array

    @staticmethod
    def default() -> Tables:
        return Tables(
            v_table=jnp.asarray(V_TABLE_MMPS),
            t_table=jnp.asarray(T_TABLE_RADPS),
            v_switch=jnp.asarray(SWITCH_CYCLES),
            t_switch=jnp.asarray(SWITCH_CYCLES),
            ball_accel=jnp.asarray(BALL_ACCEL_MMPS2),
        )


@dataclasses.dataclass(frozen=True)
class FishGeometry:
    """Fish dimensions of ``config.xml`` (C# ints, so static). Units: mm.

    The derived collision radii use C# integer division, as ``RoboFish.SetFish`` does.
    """

    body_length: int = 160
    body_width: int = 45
    head_length: int = 30
    tail_joint_lengths: tuple[int, int, int] = (88, 66, 55)

    @property
    def root_radius(self) -> int:
        """``CollisionModelRadiusMm`` = (BL + T1 + T2 + T3) // 2 = 184."""
        return (self.body_length + sum(self.tail_joint_lengths)) // 2

    @property
    def body_radius(self) -> int:
        """``CollisionModelBodyRadiusMm`` = BL // 2 = 80."""
        return self.body_length // 2

    @property
    def tail_radius(self) -> int:
        """``CollisionModelTailRadiusMm`` = (T1 + T2 + T3) // 2 = 104."""
        return sum(self.tail_joint_lengths) // 2


@dataclasses.dataclass(frozen=True)
class FieldGeometry:
    """The pool: origin at the centre, +X right, +Z down. Units: mm (static ints of ``config.xml``).

    ``goal_blocks`` holds the four goal-block rectangles (left-top, left-bottom, right-top, right-bottom),
    each (4, 2) [x, z]; by default the vertices the original computes on a 1920x1080 screen (inner edge at
    x = +-1348 on the 3000 mm field, not the nominal +-1350). Stored as a tuple so the dataclass hashes.
    """

    length_x: int = 3000
    length_z: int = 2000
    goal_depth: int = 150
    goal_width: int = 400
    forbidden_zone_x: int = 400
    forbidden_zone_z: int = 1000
    center_circle_radius: int = 500
    goal_blocks: tuple[tuple[tuple[float, float], ...], ...] = tuple(
        tuple((float(x), float(z)) for x, z in blk) for blk in GOAL_BLOCKS_3000
    )

    @property
    def left(self) -> int:
        return -self.length_x // 2

    @property
    def right(self) -> int:
        return self.length_x // 2

    @property
    def top(self) -> int:
        return -self.length_z // 2

    @property
    def bottom(self) -> int:
        return self.length_z // 2

    def goal_blocks_array(self) -> np.ndarray:
        """(4, 4, 2) float32 [mm] goal-block vertices."""
        return np.asarray(self.goal_blocks, dtype=np.float32)

    @staticmethod
    def nominal(length_x: int = 3000, length_z: int = 2000, goal_depth: int = 150,
                goal_width: int = 400, **kw: int) -> FieldGeometry:
        """A field whose goal blocks sit at the nominal millimetre positions (not the screen-derived ones)."""
        lx, lz, d, w = length_x / 2, length_z / 2, goal_depth, goal_width / 2
        blocks = (
            ((-lx + d, -lz), (-lx + d, -w), (-lx, -w), (-lx, -lz)),
            ((-lx + d, lz), (-lx + d, w), (-lx, w), (-lx, lz)),
            ((lx - d, -lz), (lx - d, -w), (lx, -w), (lx, -lz)),
            ((lx - d, lz), (lx - d, w), (lx, w), (lx, lz)),
        )
        return FieldGeometry(length_x=length_x, length_z=length_z, goal_depth=goal_depth,
                             goal_width=goal_width, goal_blocks=blocks, **kw)


# The 4500x3000 field of 5v5 as drawn at 6 mm/px on a 1920x1080 screen (spec 11): inner edge +-2100,
# mouth edges at z = +-204.
FIELD_4500 = FieldGeometry(
    length_x=4500,
    length_z=3000,
    goal_blocks=(
        ((-2100.0, -1500.0), (-2100.0, -204.0), (-2250.0, -204.0), (-2250.0, -1500.0)),
        ((-2100.0, 1500.0), (-2100.0, 204.0), (-2250.0, 204.0), (-2250.0, 1500.0)),
        ((2100.0, -1500.0), (2100.0, -204.0), (2250.0, -204.0), (2250.0, -1500.0)),
        ((2100.0, 1500.0), (2100.0, 204.0), (2250.0, 204.0), (2250.0, 1500.0)),
    ),
)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Params:
    """Everything constant during a match.

    Attributes:
      tables: gear and friction tables (traced).
      fish: fish dimensions (static).
      field: pool geometry (static).
      ball_radius: ball radius [mm] (static; 58).
      ms_per_cycle: cycle length [ms] (static; 100 in every mission).
      pose_noise: apply ``GlobalInterference`` to poses (static).
      obs_noise: apply ``ImageProcessInterference`` to what strategies see (static).
      physics: "urwpg" (the original, quirks included) or "clean" (quirks fixed; see docs/physics.md).
      clone_point: "rules" (default) or "draw": which pose the strategies' ``PolygonVertices`` are built at
        (see ``CLONE_POINTS``; static).
    """

    tables: Tables
    fish: FishGeometry = _static(FishGeometry())
    field: FieldGeometry = _static(FieldGeometry())
    ball_radius: int = _static(58)
    ms_per_cycle: int = _static(100)
    pose_noise: bool = _static(True)
    obs_noise: bool = _static(True)
    physics: str = _static("urwpg")
    clone_point: str = _static("rules")

    def __post_init__(self) -> None:
        if self.clone_point not in CLONE_POINTS:
            raise ValueError(f"clone_point={self.clone_point!r} must be one of {CLONE_POINTS} (where the "
                             "strategies' mission clone is taken: after the rules, or after Draw)")
        if self.physics not in PHYSICS_VARIANTS:
            raise ValueError(
                f"physics={self.physics!r} is not a physics variant; choose one of {PHYSICS_VARIANTS}"
            )
        if not (isinstance(self.ms_per_cycle, int) and 1 <= self.ms_per_cycle <= 10_000):
            raise ValueError(f"ms_per_cycle={self.ms_per_cycle!r} must be an int in 1..10000 (the original: 100)")

    @property
    def dt(self) -> np.float32:
        """``ms/1000f`` [s] as the original computes it, in float32."""
        return np.float32(self.ms_per_cycle) / np.float32(1000)

    def replace(self, **changes: object) -> Params:
        return dataclasses.replace(self, **changes)

    @staticmethod
    def default(**overrides: object) -> Params:
        return Params(tables=Tables.default(), **overrides)  # type: ignore[arg-type]

# The 3000x2000 pool of 1v1/3v3 (goal blocks at 4 mm/px, inner edge +-1348).
FIELD_3000 = FieldGeometry()

# Missions without goals (IsGoalBlockNeeded false) draw the goal blocks at pixel (5000, 5000), far off the
# pool; the vertices below are what the original computes from that on a 1920x1080 screen (recorded by the
# oracle in every such mission). The quadrant logic of the border tests still runs, and never hits them.
FIELD_3000_NO_GOALS = FieldGeometry(
    goal_blocks=(
        ((18400.0, 18900.0), (18400.0, 19700.0), (18248.0, 19700.0), (18248.0, 18900.0)),
        ((18400.0, 18900.0), (18400.0, 18100.0), (18248.0, 18100.0), (18248.0, 18900.0)),
        ((18400.0, 18900.0), (18400.0, 19700.0), (18552.0, 19700.0), (18552.0, 18900.0)),
        ((18400.0, 18900.0), (18400.0, 18100.0), (18552.0, 18100.0), (18552.0, 18900.0)),
    ),
)
FIELD_4500_NO_GOALS = FieldGeometry(
    length_x=4500,
    length_z=3000,
    goal_blocks=(
        ((27600.0, 28350.0), (27600.0, 29646.0), (27450.0, 29646.0), (27450.0, 28350.0)),
        ((27600.0, 28350.0), (27600.0, 27054.0), (27450.0, 27054.0), (27450.0, 28350.0)),
        ((27600.0, 28350.0), (27600.0, 29646.0), (27750.0, 29646.0), (27750.0, 28350.0)),
        ((27600.0, 28350.0), (27600.0, 27054.0), (27750.0, 27054.0), (27750.0, 28350.0)),
    ),
)
