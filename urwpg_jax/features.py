"""What a learned policy sees: egocentric, normalised features of one team's observation, per fish.

Every mission gets these by default (:meth:`urwpg_jax.missions.base.Mission.policy_features` calls
:func:`default_policy_features`); a mission refines them by overriding ``policy_targets`` (its points of
interest: goals, holes, gates) or ``policy_features`` itself, and bumps its ``feature_version`` when it
does, so policy files trained on the old features are refused.

**Team frame.** Everything is first mirrored so that the team attacks +x: x_team = frame * x_world with
frame = +1 on the LEFT half (``MyHalfCourt``), -1 on the right; z is unchanged. A policy therefore plays the
same on both halves and across the half-court exchange (the frame itself is not a column, so a mirrored scene
gives the same features and mirrored decisions); a turn to larger angles in the team frame is a turn to
smaller angles in the world when frame = -1 (:func:`world_tcode`).

**Poses from hulls.** Fish positions and headings come from the hull polygons (``TeamView.hull``), which the
platform hands out without the observation noise: the head-base midpoint m = (hull[1] + hull[6]) / 2, the
unit heading h = (hull[0] - m) / |hull[0] - m| and the centre m - 80 h (the construction of
``strategies.striker.hull_pose``, without its arctan).

**Columns** (per fish j; P = point, d = P - centre_j in the team frame; S = 1000 mm):
``self.x, self.z`` centre / half pool length; ``self.cos, self.sin`` heading; ``self.v`` speed / 300 mm/s;
``self.omega`` turn rate (team frame) / 0.4 rad/s; ``self.id[k]`` one-hot fish index (F > 1); per ball k:
``ball{k}.fwd, .lat`` = (d . h, d . h_perp) / S with h_perp = (-h_z, h_x), ``.dist`` |d| / S, ``.x, .z``
its position / half pool length, ``.v`` speed / 300; per target k (``Mission.policy_targets``):
``target{k}.fwd, .lat, .dist``; per team-mate m (the others, in fish order) and per opponent o:
``.fwd, .lat`` and the heading relative to fish j, ``.cos, .sin``; ``time_left`` remaining
cycles / total cycles; ``score_diff`` (two teams; clipped to +-3, / 3) or ``score`` (one team; symlog);
``info[i]`` the mission's public info leaves, flattened, symlog. Each column is clipped to +-8.

**Arithmetic** is float32 operation by operation, in the order written (``d.h = dx*hx + dz*hz``), so a C#
port reproduces it; the only transcendental is symlog, computed in double and rounded
(``sign(x) * log(1 + |x|)``). ``anchors`` are the points a pose-output policy may aim relative to: the balls,
then the targets, in the team frame.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .observe import Observation
from .state import F32

FEATURE_VERSION = 1  # of the generic columns below; bump when they change
DIST_SCALE_MM = 1000.0
SPEED_SCALE = 300.0  # mm/s, about the top speed (VCode 14: 307 mm/s)
OMEGA_SCALE = 0.4  # rad/s, about the sharpest turn (TCode 0: -0.394 rad/s)
FEATURE_CLIP = 8.0
HULL_CENTRE_MM = 80.0  # centre behind the head-base midpoint (shapes: body 30 mm head ahead of it)


@dataclasses.dataclass(frozen=True)
class PolicyFeatures:
    """A team's features for learned policies.

    Attributes:
      fish: (F, D) float32 one row per own fish (the columns of the module docstring).
      anchors: (A, 2) float32 [mm] points in the team frame (balls, then targets) a pose policy aims from.
      frame: () float32 +1 (team frame = world) or -1 (x mirrored).
      names: (D,) static column names (pytree metadata: part of the policy file's feature signature).
    """

    fish: jax.Array
    anchors: jax.Array
    frame: jax.Array
    names: tuple[str, ...] = ()


jax.tree_util.register_dataclass(
    PolicyFeatures, data_fields=["fish", "anchors", "frame"], meta_fields=["names"]
)


def frame_sign(obs: Observation) -> jax.Array:
    """() float32 +1 when the team plays on the LEFT half (attacks +x), else -1."""
    return jnp.where(obs.is_left, F32(1), F32(-1))


def hull_pose(hull: jax.Array) -> tuple[jax.Array, jax.Array]:
    """((F, 2) centre [mm], (F, 2) unit heading) from (F, 7, 2) hulls (see the module docstring)."""
    mid_x = F32(0.5) * (hull[:, 1, 0] + hull[:, 6, 0])
    mid_z = F32(0.5) * (hull[:, 1, 1] + hull[:, 6, 1])
    dx, dz = hull[:, 0, 0] - mid_x, hull[:, 0, 1] - mid_z
    n = jnp.sqrt(dx * dx + dz * dz)
    n = jnp.where(n > F32(0), n, F32(1))
    hx, hz = dx / n, dz / n
    return (
        jnp.stack([mid_x - F32(HULL_CENTRE_MM) * hx, mid_z - F32(HULL_CENTRE_MM) * hz], -1),
        jnp.stack([hx, hz], -1),
    )


def symlog(x: jax.Array) -> jax.Array:
    """sign(x) * log(1 + |x|), in double, rounded to float32."""
    d = jnp.asarray(x).astype(jnp.float64)
    return (jnp.sign(d) * jnp.log1p(jnp.abs(d))).astype(F32)


def flat_info(info: Any) -> jax.Array:
    """(I,) float32 the leaves of a public-info pytree, flattened in tree order (bools as 0/1)."""
    leaves = [jnp.asarray(a).astype(F32).reshape(-1) for a in jax.tree_util.tree_leaves(info)]
    return jnp.concatenate(leaves) if leaves else jnp.zeros((0,), F32)


def _ego(pos: jax.Array, head: jax.Array, p: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Point(s) p (..., 2) seen from each fish (pos (F, 2), head (F, 2)): (fwd, lat, dist) [mm], (F, ...)."""
    px, pz = p[..., 0], p[..., 1]
    ex = (Ellipsis,) + (None,) * (p.ndim - 1)
    cx, cz, hx, hz = pos[:, 0][ex], pos[:, 1][ex], head[:, 0][ex], head[:, 1][ex]
    dx, dz = px - cx, pz - cz
    return dx * hx + dz * hz, dz * hx - dx * hz, jnp.sqrt(dx * dx + dz * dz)


def scene_points(mission: Any) -> tuple[bool, np.ndarray]:
    """(whether the pool has goal blocks, (K, 2) float32 [mm] the scene's static points of interest): the
    centres of its zones (polygon centroids or circle centres), then of the round and rectangular obstacles.

    The scene is built from concrete values even when called while tracing (a policy's features are traced in
    every rollout; the obstacles' vertices are computed with jnp), so it is plain numpy here."""
    with jax.ensure_compile_time_eval():
        scene = mission.scene()
    static: list[list[float]] = []
    for z in scene.get("zones", []):
        if "center" in z:
            static.append([float(z["center"][0]), float(z["center"][1])])
        elif "vertices" in z:
            static.append(np.asarray(z["vertices"], np.float64).mean(0).tolist())
    static += [list(map(float, o["center"])) for o in scene.get("round_obstacles", [])]
    static += [
        np.asarray(o["vertices"], np.float64).mean(0).tolist() for o in scene.get("rect_obstacles", [])
    ]
    return bool(scene["field"].get("goal_blocks")), np.asarray(static, np.float32).reshape(-1, 2)


def default_targets(mission: Any, obs: Observation) -> jax.Array:
    """(K, 2) float32 [mm] world points of interest from the mission's static scene: the mouths of the goal
    the team attacks and of its own goal when the pool has goal blocks, then :func:`scene_points`."""
    goals, static = scene_points(mission)
    pts: list[Any] = []
    if goals:
        lx = F32(mission.field.length_x / 2)
        side = frame_sign(obs)
        pts += [jnp.stack([side * lx, F32(0)]), jnp.stack([-side * lx, F32(0)])]
    pts += [jnp.asarray(p, F32) for p in static]
    return jnp.stack(pts) if pts else jnp.zeros((0, 2), F32)


def default_policy_features(
    mission: Any, obs: Observation, targets: jax.Array | None = None
) -> PolicyFeatures:
    """The generic features of the module docstring for ``obs`` (one team, one match).

    Args:
      mission: the mission (its pool size, team count and, unless ``targets`` is given, ``policy_targets``).
      obs: the team's observation. targets: (K, 2) [mm] world points (default: ``mission.policy_targets``).
    """
    f = obs.own.pos.shape[0]
    fd = mission.field
    sx, sz = F32(2.0 / fd.length_x), F32(2.0 / fd.length_z)
    inv_s, inv_v, inv_w = F32(1.0 / DIST_SCALE_MM), F32(1.0 / SPEED_SCALE), F32(1.0 / OMEGA_SCALE)
    fr = frame_sign(obs)

    def team(p: jax.Array) -> jax.Array:  # world -> team frame (x mirrored when fr = -1)
        return jnp.stack([fr * p[..., 0], p[..., 1]], -1)

    pos, head = hull_pose(obs.own.hull)
    pos, head = team(pos), team(head)
    opp_pos, opp_head = hull_pose(obs.opp.hull)
    opp_pos, opp_head = team(opp_pos), team(opp_head)
    balls = team(obs.ball_pos)
    tg = mission.policy_targets(obs) if targets is None else targets
    tg = team(jnp.asarray(tg, F32).reshape(-1, 2))
    cols: list[tuple[str, jax.Array]] = [
        ("self.x", pos[:, 0] * sx),
        ("self.z", pos[:, 1] * sz),
        ("self.cos", head[:, 0]),
        ("self.sin", head[:, 1]),
        ("self.v", obs.own.v * inv_v),
        ("self.omega", fr * obs.own.omega * inv_w),
    ]
    if f > 1:
        cols += [(f"self.id[{k}]", jnp.asarray(np.eye(f, dtype=np.float32)[k])) for k in range(f)]
    bf, bl, bd = _ego(pos, head, balls)  # (F, M)
    for k in range(balls.shape[0]):
        one = lambda a: jnp.broadcast_to(a, (f,))  # noqa: E731
        cols += [
            (f"ball{k}.fwd", bf[:, k] * inv_s),
            (f"ball{k}.lat", bl[:, k] * inv_s),
            (f"ball{k}.dist", bd[:, k] * inv_s),
            (f"ball{k}.x", one(balls[k, 0] * sx)),
            (f"ball{k}.z", one(balls[k, 1] * sz)),
            (f"ball{k}.v", one(obs.ball_v[k] * inv_v)),
        ]
    tf, tl, td = _ego(pos, head, tg)
    for k in range(tg.shape[0]):
        cols += [
            (f"target{k}.fwd", tf[:, k] * inv_s),
            (f"target{k}.lat", tl[:, k] * inv_s),
            (f"target{k}.dist", td[:, k] * inv_s),
        ]

    def others(prefix: str, o_pos: jax.Array, o_head: jax.Array, table: np.ndarray) -> None:
        """Columns for the fish o_pos[table[j, m]] seen from fish j (m = 0 .. table.shape[1] - 1)."""
        of, ol, _ = _ego(pos, head, o_pos)  # (F, n)
        rows = np.arange(f)[:, None]
        of, ol = of[rows, table], ol[rows, table]
        ohx, ohz = o_head[:, 0][table], o_head[:, 1][table]  # (F, m)
        hx, hz = head[:, 0:1], head[:, 1:2]
        rc, rs = ohx * hx + ohz * hz, ohz * hx - ohx * hz  # cos, sin of (their heading - fish j's)
        for m in range(table.shape[1]):
            cols.extend(
                [
                    (f"{prefix}{m}.fwd", of[:, m] * inv_s),
                    (f"{prefix}{m}.lat", ol[:, m] * inv_s),
                    (f"{prefix}{m}.cos", rc[:, m]),
                    (f"{prefix}{m}.sin", rs[:, m]),
                ]
            )

    if f > 1:
        others("mate", pos, head, np.array([[i for i in range(f) if i != j] for j in range(f)], np.int32))
    n_opp = opp_pos.shape[0]
    if n_opp:
        others("opp", opp_pos, opp_head, np.tile(np.arange(n_opp, dtype=np.int32), (f, 1)))
    total = obs.total_seconds.astype(F32) * F32(1000.0 / mission.params.ms_per_cycle)
    glob = [("time_left", jnp.clip(obs.remaining_cycles.astype(F32) / total, F32(-1), F32(1)))]
    if mission.num_teams == 2:
        glob.append(
            (
                "score_diff",
                jnp.clip((obs.own_score - obs.opp_score).astype(F32), F32(-3), F32(3)) * F32(1.0 / 3.0),
            )
        )
    else:
        glob.append(("score", symlog(obs.own_score)))
    info = symlog(flat_info(obs.info))
    glob += [(f"info[{i}]", info[i]) for i in range(info.shape[0])]
    cols += [(n, jnp.broadcast_to(v, (f,))) for n, v in glob]
    x = jnp.stack([c.astype(F32) for _, c in cols], -1)
    x = jnp.clip(x, F32(-FEATURE_CLIP), F32(FEATURE_CLIP))
    anchors = jnp.concatenate([balls, tg], 0)
    return PolicyFeatures(fish=x, anchors=anchors, frame=fr, names=tuple(n for n, _ in cols))


def world_tcode(tcode_team: jax.Array, frame: jax.Array) -> jax.Array:
    """A team-frame turn code as the world's: mirrored (14 - t) when the frame is mirrored."""
    return jnp.where(frame < 0, jnp.int32(14) - tcode_team, tcode_team).astype(jnp.int32)


def example_observation(mission: Any) -> Observation:
    """An observation of slot 0 at kick-off (for shapes and names; no noise)."""
    from .observe import observe  # noqa: PLC0415

    state = mission.init(jax.random.key(0))
    return observe(
        mission.params.replace(obs_noise=False), state, 0, jax.random.key(0), mission.public_info(state)
    )


def feature_signature(mission: Any) -> dict[str, Any]:
    """What a policy file records of the features it was trained on (checked when it is loaded):
    generic and mission feature versions, the column names, the anchor count, F, M and T."""
    shapes = jax.eval_shape(lambda: mission.policy_features(example_observation(mission)))
    return {
        "generic_version": FEATURE_VERSION,
        "mission_version": int(getattr(mission, "feature_version", 0)),
        "names": list(shapes.names),
        "anchors": int(shapes.anchors.shape[0]),
        "fish_per_team": int(mission.fish_per_team),
        "num_balls": int(mission.num_balls),
        "num_teams": int(mission.num_teams),
    }
