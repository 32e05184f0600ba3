"""Learned strategies: neural policies on the mission's features, and their small versioned file format.

Two families, each a :class:`~urwpg_jax.policy.Policy` whose parameters are an MLP's weights
(:mod:`urwpg_jax.nn`), one network shared by the team's fish (each fish sees its own row of
:meth:`Mission.policy_features <urwpg_jax.missions.base.Mission.policy_features>`, which includes its index):

* ``mlp``: two outputs per fish, the VCode and the TCode (:func:`urwpg_jax.nn.to_code`; the TCode in the team
  frame, mirrored back to the world's when the team plays on the right half).
* ``mlp-pose``: the tactics, not the gears. Per fish the network picks an anchor (argmax over the features'
  anchors, the balls then the mission's targets, and the fish itself), a target point = anchor + offset
  (two outputs clipped to +-1.5, x 1000 mm, in the team frame, kept 100 mm inside the pool), a direction (two
  outputs, a team-frame vector, its angle by ``GetAngleDegree``/``ToRadians``), a mode (argmax of three:
  PoseToPose to the target pose, Dribble at the target, or a straight steer at it) and a VCode for Dribble
  and the steer. ``pose_to_pose``/``dribble`` (:mod:`urwpg_jax.helpers`, the original's StrategyHelper) get
  the fish as the observation hands it; the steer turns the hull heading at the target (TCode 7 +- 0/1/3/5/7
  above heading errors of 0.05/0.15/0.4/0.8 rad, compared as cosines; VCode 1 above 60 degrees). The policy
  state keeps PoseToPose's ``times`` (reset when the fish leaves PoseToPose or its target moves 300 mm) and
  the last target.

Every arithmetic step is float32 in a fixed order (see :mod:`urwpg_jax.nn` and :mod:`urwpg_jax.features`), so
a C# port can take the same decisions. Argmax ties go to the first index.

Policy file (``.npz``, numpy's zip of arrays, read without pickle): ``meta`` is the UTF-8 JSON
``{"format": "urwpg-learned-policy", "version": 1, "family", "architecture": {"hidden", "activation",
"inputs", "outputs"}, "features": <urwpg_jax.features.feature_signature>, "mission": {"name", ...},
"training": {...}}``, and ``w0, b0, w1, b1, ...`` are the float32 weights (``w`` is (inputs, outputs):
``y[j] = b[j] + sum_i x[i] w[i, j]`` summed in order i = 0, 1, ...). Loading refuses another format, a newer
version, an unknown family, or features other than the mission's (a different mission, team size, ball
count, or feature version), naming what differs.
"""

from __future__ import annotations

import dataclasses
import functools
import io
import json
import os
import zipfile
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from urwpg_jax import nn
from urwpg_jax.features import feature_signature, frame_sign, hull_pose, world_tcode
from urwpg_jax.helpers import dribble, get_angle_degree, pose_to_pose, to_radians
from urwpg_jax.observe import Observation
from urwpg_jax.policy import Policy
from urwpg_jax.state import F32, I32

FAMILIES = ("mlp", "mlp-pose")
FILE_FORMAT = "urwpg-learned-policy"
FILE_VERSION = 1
DEFAULT_HIDDEN = (64, 64)

OFFSET_CLIP = 1.5  # pose targets: offset outputs clipped to +-this ...
OFFSET_MM = 1000.0  # ... times this [mm]
WALL_MARGIN_MM = 100.0
POSE_ANGLE_DEG = 30.0  # PoseToPose angThreshold
POSE_DIS_MM = 150.0  # PoseToPose disThreshold
RESET_MM = 300.0  # a target that moves this far resets PoseToPose's times
DRIBBLE_ARGS = (10.0, 60.0, 300.0, 10.0)  # angleTheta1 [deg], angleTheta2 [deg], disThreshold [mm], cycles
STEER_STEPS_RAD = (0.05, 0.15, 0.4, 0.8)
STEER_MAGS = (1, 3, 5, 7)
STEER_SLOW_RAD = float(np.deg2rad(60.0))
MODES = ("pose", "dribble", "steer")


@dataclasses.dataclass(frozen=True)
class Architecture:
    """A learned policy's network.

    Attributes:
      family: ``mlp`` or ``mlp-pose``. hidden: hidden layer widths. activation: ``relu`` or ``tanh``.
    """

    family: str = "mlp"
    hidden: tuple[int, ...] = DEFAULT_HIDDEN
    activation: str = "relu"

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise ValueError(f"policy family {self.family!r} must be one of {', '.join(FAMILIES)}")
        if self.activation not in nn.ACTIVATIONS:
            raise ValueError(f"activation {self.activation!r} must be one of {', '.join(nn.ACTIVATIONS)}")
        if not all(isinstance(h, int) and 1 <= h <= 4096 for h in self.hidden):
            raise ValueError(f"hidden layer widths {self.hidden} must be ints in 1..4096")

    def outputs(self, n_anchors: int) -> int:
        """Network outputs per fish: 2 (mlp) or anchors + self + offset 2 + direction 2 + modes 3 + VCode."""
        return 2 if self.family == "mlp" else n_anchors + 1 + 2 + 2 + len(MODES) + 1

    def as_dict(self) -> dict[str, Any]:
        return {"hidden": list(self.hidden), "activation": self.activation}


@dataclasses.dataclass(frozen=True)
class LearnedSpec:
    """A learned policy bound to a mission: what the trainer perturbs and a file stores.

    Attributes:
      arch: the architecture. mission: the mission (its features). policy: the batch policy. layout: where
      each weight array sits in the flat vector. signature: the mission's feature signature.
    """

    arch: Architecture
    mission: Any
    policy: Policy
    layout: nn.ParamLayout
    signature: dict[str, Any]

    @property
    def num_params(self) -> int:
        return self.layout.size

    def params(self, flat: Any) -> dict[str, Any]:
        """(..., D) flat vector(s) -> the policy's parameter dict (float32 arrays)."""
        return {
            k: jnp.asarray(v, F32) for k, v in self.layout.unflatten(np.asarray(flat, np.float32)).items()
        }

    def init(self, seed: int = 0) -> np.ndarray:
        """(D,) float32 initial parameters (:func:`urwpg_jax.nn.init_mlp`)."""
        return nn.init_mlp(self.layout, seed)


def learned(arch: Architecture, mission: Any) -> LearnedSpec:
    """The learned policy of architecture ``arch`` for ``mission``: the same policy object for missions equal
    but for their length (:func:`urwpg_jax.programs.physics_twin`; its features read the length from the
    observation), so rollouts compile its program once per architecture and mission."""
    return _learned_for(arch, mission)


@functools.lru_cache(maxsize=256)
def _learned_for(arch: Architecture, mission: Any) -> LearnedSpec:
    """One spec per (architecture, mission object), sharing the policy of the mission's physics twin; cached so
    the same arguments give the same object even when an equal mission was seen first."""
    from urwpg_jax.programs import physics_twin

    shared = _learned(arch, physics_twin(mission))
    return shared if shared.mission is mission else dataclasses.replace(shared, mission=mission)


@functools.lru_cache(maxsize=64)
def _learned(arch: Architecture, mission: Any) -> LearnedSpec:
    sig = feature_signature(mission)
    n_in = len(sig["names"])
    layout = nn.ParamLayout.for_mlp((n_in, *arch.hidden, arch.outputs(sig["anchors"])))
    default = {k: jnp.asarray(v) for k, v in layout.unflatten(nn.init_mlp(layout, 0)).items()}
    if arch.family == "mlp":
        policy = Policy(name="mlp", decide=_mlp_decide(arch, mission), default_params=default)
    else:
        policy = Policy(
            name="mlp-pose",
            decide=_pose_decide(arch, mission),
            init_state=_pose_state,
            default_params=default,
        )
    return LearnedSpec(arch=arch, mission=mission, policy=policy, layout=layout, signature=sig)


def _mlp_decide(arch: Architecture, mission: Any) -> Any:
    def decide(
        params: dict[str, jax.Array], obs: Observation, key: jax.Array, state: Any
    ) -> tuple[jax.Array, Any]:
        feats = mission.policy_features(obs)
        out = nn.mlp(params, feats.fish, arch.activation)  # (F, 2)
        v = nn.to_code(out[:, 0])
        t = world_tcode(nn.to_code(out[:, 1]), feats.frame)
        return jnp.stack([v, t], -1).astype(I32), state

    return decide


def _pose_state(fish_per_team: int) -> tuple[jax.Array, jax.Array]:
    """(F,) int32 PoseToPose ``times``, (F, 2) float32 [mm] the last targets (world)."""
    return jnp.zeros((fish_per_team,), I32), jnp.zeros((fish_per_team, 2), F32)


def _argmax_first(x: jax.Array) -> jax.Array:
    """(F, K) -> (F,) int32 index of the largest entry, the first on ties (a sequential scan, as in C#)."""
    best, idx = x[:, 0], jnp.zeros(x.shape[:1], I32)
    for k in range(1, x.shape[1]):
        better = x[:, k] > best
        best, idx = jnp.where(better, x[:, k], best), jnp.where(better, I32(k), idx)
    return idx


def steer(
    centre: jax.Array, head: jax.Array, dest: jax.Array, vcode: jax.Array
) -> tuple[jax.Array, jax.Array]:
    """((F,) VCode, (F,) TCode): turn the heading ``head`` (F, 2) (unit) of fish at ``centre`` (F, 2) towards
    ``dest`` (F, 2), world frame, with thresholds compared as cosines (no arctan)."""
    dx, dz = dest[:, 0] - centre[:, 0], dest[:, 1] - centre[:, 1]
    dist = jnp.sqrt(dx * dx + dz * dz)
    dot = head[:, 0] * dx + head[:, 1] * dz  # |d| cos(err)
    cross = head[:, 0] * dz - head[:, 1] * dx  # |d| sin(err), > 0: dest at larger angles
    mag = jnp.zeros(dx.shape, I32)
    for step, m in zip(STEER_STEPS_RAD, STEER_MAGS, strict=True):
        mag = jnp.where(dot < F32(np.cos(step)) * dist, I32(m), mag)
    tc = jnp.where(cross > 0, I32(7) + mag, I32(7) - mag)
    vc = jnp.where(dot < F32(np.cos(STEER_SLOW_RAD)) * dist, I32(1), vcode)
    return vc.astype(I32), tc.astype(I32)


def _pose_decide(arch: Architecture, mission: Any) -> Any:
    fd = mission.field
    lx, lz = F32(fd.length_x / 2 - WALL_MARGIN_MM), F32(fd.length_z / 2 - WALL_MARGIN_MM)
    ms = mission.params.ms_per_cycle
    th1, th2, ddis, dcyc = (F32(a) for a in DRIBBLE_ARGS)

    def decide(
        params: dict[str, jax.Array], obs: Observation, key: jax.Array, state: Any
    ) -> tuple[jax.Array, Any]:
        times, last = state
        feats = mission.policy_features(obs)
        f = feats.fish.shape[0]
        a = feats.anchors.shape[0] + 1
        out = nn.mlp(params, feats.fish, arch.activation)
        fr = frame_sign(obs)
        centre, head = hull_pose(obs.own.hull)  # world
        centre_t = jnp.stack([fr * centre[:, 0], centre[:, 1]], -1)
        anchors = jnp.concatenate([jnp.broadcast_to(feats.anchors, (f, a - 1, 2)), centre_t[:, None]], 1)
        pick = _argmax_first(out[:, :a])
        base = jnp.take_along_axis(anchors, pick[:, None, None], 1)[:, 0]
        off = jnp.clip(out[:, a : a + 2], F32(-OFFSET_CLIP), F32(OFFSET_CLIP)) * F32(OFFSET_MM)
        tx = jnp.clip(base[:, 0] + off[:, 0], -lx, lx)
        tz = jnp.clip(base[:, 1] + off[:, 1], -lz, lz)
        target = jnp.stack([fr * tx, tz], -1)  # world
        dvec = jnp.stack([fr * out[:, a + 2], out[:, a + 3]], -1)
        direction = to_radians(get_angle_degree(dvec))
        mode = _argmax_first(out[:, a + 4 : a + 4 + len(MODES)])
        vcode = nn.to_code(out[:, a + 4 + len(MODES)])
        # computed once for the three executors below (XLA would fuse a copy into each)
        target, direction, mode, vcode = jax.lax.optimization_barrier((target, direction, mode, vcode))
        moved = jnp.sqrt((target[:, 0] - last[:, 0]) ** 2 + (target[:, 1] - last[:, 1]) ** 2) > F32(RESET_MM)
        times_in = jnp.where((mode != 0) | moved, I32(0), times)
        pv, pt, times_out = jax.vmap(
            lambda fish, d, r, t: pose_to_pose(
                fish, d, r, F32(POSE_ANGLE_DEG), F32(POSE_DIS_MM), t, ms_per_cycle=ms
            )
        )(obs.own, target, direction, times_in)
        dv, dt = jax.vmap(
            lambda fish, d, r, v: dribble(fish, d, r, th1, th2, ddis, v, v, dcyc, ms_per_cycle=ms)
        )(obs.own, target, direction, vcode)
        sv, st = steer(centre, head, target, vcode)
        v = jnp.where(mode == 0, pv, jnp.where(mode == 1, dv, sv))
        t = jnp.where(mode == 0, pt, jnp.where(mode == 1, dt, st))
        return jnp.stack([v, t], -1).astype(I32), (jnp.where(mode == 0, times_out, I32(0)), target)

    return decide


# ------------------------------------------------------------------------------------------------ files
def save_policy(
    path: str, spec: LearnedSpec, flat: np.ndarray, training: dict[str, Any] | None = None
) -> str:
    """Write a policy file (see the module docstring) atomically; returns the path."""
    flat = np.asarray(flat, np.float32)
    if flat.shape != (spec.num_params,):
        raise ValueError(
            f"save_policy: parameter vector of shape {flat.shape}, expected ({spec.num_params},)"
        )
    m = spec.mission
    meta = {
        "format": FILE_FORMAT,
        "version": FILE_VERSION,
        "family": spec.arch.family,
        "architecture": {
            **spec.arch.as_dict(),
            "inputs": len(spec.signature["names"]),
            "outputs": spec.arch.outputs(spec.signature["anchors"]),
            "num_params": spec.num_params,
        },
        "features": spec.signature,
        "mission": {
            "name": m.name,
            "fish_per_team": m.fish_per_team,
            "num_balls": m.num_balls,
            "num_teams": m.num_teams,
            "field": [m.field.length_x, m.field.length_z],
        },
        "training": training or {},
    }
    arrays = {k: np.asarray(v, np.float32) for k, v in spec.layout.unflatten(flat).items()}
    buf = io.BytesIO()
    np.savez(buf, meta=np.frombuffer(json.dumps(meta).encode("utf-8"), np.uint8), **arrays)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = f"{path}.tmp"
    with open(tmp, "wb") as fh:
        fh.write(buf.getvalue())
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    return path


def read_meta(path: str) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(meta, arrays) of a policy file, with the format and version checked.

    Raises: FileNotFoundError; ValueError for a file that is not a learned policy or is too new.
    """
    if not os.path.isfile(path):
        raise FileNotFoundError(f"learned policy file {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, ValueError, OSError) as exc:
        raise ValueError(f"learned policy file {path}: not a readable .npz policy file ({exc})") from exc
    if "meta" not in arrays:
        raise ValueError(
            f"learned policy file {path}: no 'meta' entry; it is not a {FILE_FORMAT} file "
            "(write one with urwpg train)"
        )
    try:
        meta = json.loads(arrays.pop("meta").tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"learned policy file {path}: its meta entry is not JSON ({exc})") from exc
    if meta.get("format") != FILE_FORMAT:
        raise ValueError(
            f"learned policy file {path}: format {meta.get('format')!r}, expected {FILE_FORMAT!r}"
        )
    ver = meta.get("version")
    if not isinstance(ver, int) or not 1 <= ver <= FILE_VERSION:
        raise ValueError(
            f"learned policy file {path}: version {ver!r}; this urwpg-jax reads versions 1.."
            f"{FILE_VERSION} (a newer file needs a newer urwpg-jax)"
        )
    return meta, arrays


def load_policy(
    path: str, mission: Any, family: str | None = None
) -> tuple[LearnedSpec, np.ndarray, dict[str, Any]]:
    """(spec, (D,) float32 flat parameters, meta) of a policy file, for ``mission``.

    Args:
      family: when given (``mlp@file``), the family the file must hold.
    Raises:
      FileNotFoundError; ValueError naming what does not match (format, version, family, mission, features,
      array shapes).
    """
    meta, arrays = read_meta(path)
    fam = meta.get("family")
    if fam not in FAMILIES:
        raise ValueError(f"learned policy file {path}: family {fam!r} is not one of {', '.join(FAMILIES)}")
    if family is not None and family != fam:
        raise ValueError(
            f"learned policy file {path} holds a {fam!r} policy, not {family!r}; use {fam}@{path}"
        )
    want = meta.get("mission", {}).get("name")
    if want != mission.name:
        raise ValueError(
            f"learned policy file {path} was trained for mission {want!r}, not {mission.name!r}; "
            f"play it in --mission {want} or train one for {mission.name}"
        )
    a = meta.get("architecture", {})
    try:
        arch = Architecture(family=fam, hidden=tuple(int(h) for h in a["hidden"]), activation=a["activation"])
    except (KeyError, TypeError) as exc:
        raise ValueError(f"learned policy file {path}: architecture {a!r} lacks hidden/activation") from exc
    spec = learned(arch, mission)
    _check_features(path, meta.get("features", {}), spec.signature)
    for name, shape in zip(spec.layout.names, spec.layout.shapes, strict=True):
        if name not in arrays or arrays[name].shape != shape:
            got = arrays[name].shape if name in arrays else "missing"
            raise ValueError(
                f"learned policy file {path}: weight array {name} is {got}, the architecture needs {shape}"
            )
    flat = spec.layout.flatten(arrays)
    if not np.all(np.isfinite(flat)):
        raise ValueError(f"learned policy file {path}: its weights hold NaN or infinite values")
    return spec, flat, meta


def _check_features(path: str, got: dict[str, Any], want: dict[str, Any]) -> None:
    for key in ("generic_version", "mission_version", "fish_per_team", "num_balls", "num_teams", "anchors"):
        if got.get(key) != want.get(key):
            raise ValueError(
                f"learned policy file {path}: features.{key} = {got.get(key)!r}, but this mission's "
                f"features have {want.get(key)!r}; retrain the policy on the current features"
            )
    g, w = list(got.get("names", [])), list(want["names"])
    if g != w:
        diff = next((i for i, (x, y) in enumerate(zip(g, w, strict=False)) if x != y), min(len(g), len(w)))
        raise ValueError(
            f"learned policy file {path}: its {len(g)} feature columns differ from this mission's "
            f"{len(w)} at column {diff} ({g[diff] if diff < len(g) else 'end'!r} vs "
            f"{w[diff] if diff < len(w) else 'end'!r}); retrain the policy on the current features"
        )
