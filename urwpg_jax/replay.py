"""Replay files: a compact, versioned per-cycle record of one match, enough to render and inspect it again.

Format ``urwpg-replay`` version 2 (this writer; version 1 files are still read) is a NumPy ``.npz`` archive
(``allow_pickle`` never needed) holding

* ``header``: a UTF-8 JSON document as a uint8 array, with ``format`` = "urwpg-replay", ``version``,
  ``mission`` (registry name), ``overrides`` (the mission overrides, JSON values), ``strategies`` (one name
  per strategy slot), ``seed``, ``physics`` ("urwpg" or "clean"), ``pose_noise``, ``obs_noise``,
  ``ms_per_cycle``, ``cycles`` (cycles recorded, T; there are T + 1 rows, row 0 being the kick-off state),
  ``fish_per_team``, ``num_slots`` (strategy slots = teams, 1 or 2 in the original's missions),
  ``num_balls``, ``geometry`` (field, fish and ball sizes, so a replay renders without the mission registry;
  with ``obstacles`` when the mission has any), ``urwpg_jax`` (the writer's version) and ``extra``
  (free-form JSON, e.g. tournament round). Version 2 adds

  - ``scene`` (required): what a viewer draws besides the fish, see :mod:`urwpg_jax.scene` (from
    ``mission.scene()`` when the mission has one, else derived from ``geometry``);
  - ``events`` (optional): markers derived from the arrays when the file was written, see
    :mod:`urwpg_jax.events` (goals, fouls, dead balls, the exchange, period changes, the original's quirks);
  - ``contacts_known`` (optional): which bits of ``fish_contact`` were recorded (names of ``CONTACT_BITS``);

* per-row arrays, rows = T + 1 (row c = the state after cycle c); always present:

  ========================  ====================  =======  ================================================
  name                      shape                 dtype    meaning
  ========================  ====================  =======  ================================================
  ``fish_pos``              (T+1, N, 2)           float32  fish ``PositionMm`` [x, z] [mm], N = slots * F
  ``fish_theta``            (T+1, N)              float32  ``BodyDirectionRad`` [rad]
  ``fish_tail``             (T+1, N, 3)           float32  ``TailToBodyAngle1..3`` [rad]
  ``ball_pos``              (T+1, M, 2)           float32  ball ``PositionMm`` [mm]
  ``scores``                (T+1, S)              int32    goals per strategy slot
  ``remaining``             (T+1,)                int32    ``RemainingCycles``
  ``total_seconds``         (T+1,)                int32    ``TotalSeconds`` (changes in clutch time)
  ``exchanged``             (T+1,)                bool     ``IsExchangedHalfCourt``
  ``period``                (T+1,)                int32    ``CompetitionPeriod``
  ``done``                  (T+1,)                bool     the match was over at this row
  ========================  ====================  =======  ================================================

* optional per-row arrays (version 2; readers must cope with any of them missing):

  ========================  ====================  =======  ================================================
  ``fish_v``                (T+1, N)              float32  ``VelocityMmPs`` [mm/s]
  ``fish_vdir``             (T+1, N)              float32  ``VelocityDirectionRad`` [rad]
  ``fish_omega``            (T+1, N)              float32  ``AngularVelocityRadPs`` [rad/s]
  ``fish_gear``             (T+1, N, 2)           int8     [VCode, TCode] in force (internal ``Tactic``)
  ``fish_target``           (T+1, N, 2)           int8     [VCode, TCode] decided (``TargetTactic``)
  ``fish_decision``         (T+1, N, 2)           int8     decision the strategy returned after this cycle
                                                           (clamped; -1 where none was issued, e.g. row 0)
  ``fish_contact``          (T+1, N)              uint8    contact bits of this cycle (``CONTACT_BITS``)
  ``foul_flag``             (T+1, N)              int8     ``FoulFlag`` (0 none, 1..3 the foul served)
  ``ball_v``                (T+1, M)              float32  ball ``VelocityMmPs`` [mm/s]
  ``ball_vdir``             (T+1, M)              float32  ball ``VelocityDirectionRad`` [rad]
  ``fouls``                 (T+1, S)              int32    fouls called against each slot so far
  ``dead_balls``            (T+1,)                int32    dead balls called so far
  ========================  ====================  =======  ================================================

Fish index = slot * F + j, as in :class:`urwpg_jax.state.FishState`. A reader refuses foreign files, malformed
files and files of a newer format version with a :class:`ReplayError` that says which and what to do;
arrays it does not know are ignored.
"""

from __future__ import annotations

import dataclasses
import json
import os
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .validate import InvalidInputError

FORMAT = "urwpg-replay"
VERSION = 2
CONTACT_BITS: dict[str, int] = {"FISH_BALL": 1, "FISH_FISH": 2, "FISH_POOL": 4, "FISH_OBSTACLE": 8}

# name -> (dtype, trailing shape builder from header sizes (N, M, S)), in file order.
_ARRAYS: dict[str, tuple[type, Any]] = {
    "fish_pos": (np.float32, lambda n, m, s: (n, 2)),
    "fish_theta": (np.float32, lambda n, m, s: (n,)),
    "fish_tail": (np.float32, lambda n, m, s: (n, 3)),
    "ball_pos": (np.float32, lambda n, m, s: (m, 2)),
    "scores": (np.int32, lambda n, m, s: (s,)),
    "remaining": (np.int32, lambda n, m, s: ()),
    "total_seconds": (np.int32, lambda n, m, s: ()),
    "exchanged": (np.bool_, lambda n, m, s: ()),
    "period": (np.int32, lambda n, m, s: ()),
    "done": (np.bool_, lambda n, m, s: ()),
}
OPTIONAL_ARRAYS: dict[str, tuple[type, Any]] = {
    "fish_v": (np.float32, lambda n, m, s: (n,)),
    "fish_vdir": (np.float32, lambda n, m, s: (n,)),
    "fish_omega": (np.float32, lambda n, m, s: (n,)),
    "fish_gear": (np.int8, lambda n, m, s: (n, 2)),
    "fish_target": (np.int8, lambda n, m, s: (n, 2)),
    "fish_decision": (np.int8, lambda n, m, s: (n, 2)),
    "fish_contact": (np.uint8, lambda n, m, s: (n,)),
    "foul_flag": (np.int8, lambda n, m, s: (n,)),
    "ball_v": (np.float32, lambda n, m, s: (m,)),
    "ball_vdir": (np.float32, lambda n, m, s: (m,)),
    "fouls": (np.int32, lambda n, m, s: (s,)),
    "dead_balls": (np.int32, lambda n, m, s: ()),
}
_HEADER_TYPES: dict[str, tuple[type, ...]] = {
    "format": (str,),
    "version": (int,),
    "mission": (str,),
    "overrides": (dict,),
    "strategies": (list,),
    "seed": (int, type(None)),
    "physics": (str,),
    "pose_noise": (bool,),
    "obs_noise": (bool,),
    "ms_per_cycle": (int,),
    "cycles": (int,),
    "fish_per_team": (int,),
    "num_slots": (int,),
    "num_balls": (int,),
    "geometry": (dict,),
    "urwpg_jax": (str,),
    "extra": (dict,),
}


class ReplayError(InvalidInputError):
    """A file that is not a readable urwpg replay (foreign, malformed, or from a newer version)."""


@dataclasses.dataclass(frozen=True)
class Replay:
    """One recorded match, as numpy arrays on the host (see the module docstring for the fields).

    Attributes:
      header: the JSON header (dict).
      arrays: name -> array with T + 1 rows.
    """

    header: dict[str, Any]
    arrays: dict[str, np.ndarray]

    @property
    def cycles(self) -> int:
        """T, the number of cycles recorded (rows - 1)."""
        return int(self.arrays["remaining"].shape[0]) - 1

    @property
    def strategies(self) -> list[str]:
        return list(self.header["strategies"])

    @property
    def fish_per_team(self) -> int:
        return int(self.header["fish_per_team"])

    @property
    def ms_per_cycle(self) -> int:
        return int(self.header["ms_per_cycle"])

    @property
    def num_slots(self) -> int:
        return int(self.header["num_slots"])

    def has(self, name: str) -> bool:
        """Whether the optional per-row array ``name`` was recorded."""
        return name in self.arrays

    @property
    def team_names(self) -> list[str]:
        """One name per slot: the scene's team names (GetTeamName when recorded), else the strategies."""
        return [t["name"] for t in self.scene["teams"]]

    @property
    def scene(self) -> dict[str, Any]:
        """The header's ``scene`` (version 2), or one derived from ``geometry`` (version 1 files)."""
        if "scene" in self.header:
            return self.header["scene"]
        from .scene import fallback_scene

        names = self.header.get("extra", {}).get("team_names")
        if not (isinstance(names, list) and len(names) == self.num_slots):
            names = self.strategies
        return fallback_scene(self.params(), self.num_slots, int(self.header["num_balls"]),
                              self.header["geometry"].get("obstacles"), names)

    @property
    def events(self) -> list[dict[str, Any]]:
        """The header's ``events``, or those :func:`urwpg_jax.events.derive` finds in the arrays."""
        if isinstance(self.header.get("events"), list):
            return list(self.header["events"])
        from .events import derive

        return derive(self)

    def __getattr__(self, name: str) -> np.ndarray:  # replay.fish_pos etc.
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    def params(self) -> Any:
        """A :class:`~urwpg_jax.params.Params` with this replay's geometry, timing, noise and physics."""
        from .params import FieldGeometry, FishGeometry, Params

        g = self.header["geometry"]
        field = dict(g["field"])
        field["goal_blocks"] = tuple(
            tuple((float(x), float(z)) for x, z in blk) for blk in field["goal_blocks"]
        )
        fish = dict(g["fish"])
        fish["tail_joint_lengths"] = tuple(int(x) for x in fish["tail_joint_lengths"])
        return Params.default(
            field=FieldGeometry(**field),
            fish=FishGeometry(**fish),
            ball_radius=int(g["ball_radius"]),
            ms_per_cycle=self.ms_per_cycle,
            pose_noise=bool(self.header["pose_noise"]),
            obs_noise=bool(self.header["obs_noise"]),
            physics=str(self.header["physics"]),
        )

    def final_scores(self) -> tuple[int, ...]:
        return tuple(int(x) for x in self.arrays["scores"][-1])

    def summary(self) -> str:
        """A few human-readable lines: mission, strategies, seed, length and result."""
        h = self.header
        names = self.strategies
        score = " : ".join(str(s) for s in self.final_scores())
        lines = [
            f"{FORMAT} v{h['version']} (written by urwpg-jax {h['urwpg_jax']})",
            f"mission   {h['mission']}"
            + (f"  overrides {json.dumps(h['overrides'])}" if h["overrides"] else ""),
            f"slots     {' vs '.join(names)}",
            f"result    {score}" + ("  (finished)" if bool(self.arrays["done"][-1]) else ""),
            f"cycles    {self.cycles} x {h['ms_per_cycle']} ms  seed {h['seed']}  physics {h['physics']}  "
            f"noise pose={h['pose_noise']} obs={h['obs_noise']}",
        ]
        if h["extra"]:
            lines.append(f"extra     {json.dumps(h['extra'], ensure_ascii=False)}")
        optional = [k for k in OPTIONAL_ARRAYS if k in self.arrays]
        if optional:
            lines.append(f"recorded  {', '.join(optional)}")
        if isinstance(h.get("events"), list) and h["events"]:
            from .events import counts

            lines.append("events    " + ", ".join(f"{k} {n}" for k, n in counts(h["events"]).items()))
        return "\n".join(lines)


def _geometry(params: Any) -> dict[str, Any]:
    f, fi = params.field, params.fish
    field = {k.name: getattr(f, k.name) for k in dataclasses.fields(f)}
    field["goal_blocks"] = [[[float(x), float(z)] for x, z in blk] for blk in f.goal_blocks]
    fish = {k.name: getattr(fi, k.name) for k in dataclasses.fields(fi)}
    fish["tail_joint_lengths"] = [int(x) for x in fi.tail_joint_lengths]
    return {"field": field, "fish": fish, "ball_radius": int(params.ball_radius)}


def _params_and_name(mission: Any, meta: Mapping[str, Any]) -> tuple[Any, str, dict[str, Any]]:
    """Accept a mission object (with ``params``), a :class:`Params`, or a registry name."""
    from .params import Params

    if isinstance(mission, str):
        from . import make

        name = mission
        overrides = dict(meta.get("overrides", {}))
        mission = make(name, **overrides)
        return mission.params, name, overrides
    if isinstance(mission, Params):
        return mission, str(meta.get("mission", "custom")), dict(meta.get("overrides", {}))
    params = getattr(mission, "params", None)
    if not isinstance(params, Params):
        raise TypeError(
            "mission: expected a mission object with .params, a Params, or a mission name; "
            f"got {type(mission)!r}"
        )
    name = str(meta.get("mission") or getattr(mission, "name", None) or type(mission).__name__)
    overrides = dict(meta.get("overrides", getattr(mission, "overrides", None) or {}))
    total = getattr(mission, "total_seconds", None)
    if isinstance(total, int) and total != 600 and not {"total_seconds", "minutes"} & set(overrides):
        overrides["total_seconds"] = total  # so make(name, **overrides) rebuilds the same match length
    return params, name, overrides


def _obstacles(mission: Any) -> dict[str, Any] | None:
    """The mission's obstacles as JSON lists: rect (K, 4, 2), round_center (L, 2), round_radius (L,)."""
    obs = getattr(mission, "obstacles", None)
    if obs is None:
        return None
    out = {}
    for key in ("rect", "round_center", "round_radius"):
        val = getattr(obs, key, None)
        if val is not None:
            out[key] = np.asarray(val, np.float64).tolist()
    return out or None


def match_of(trajectory: Any, b: int) -> Any:
    """Match ``b`` of a batched trajectory (leaves with leading (B, T+1) axes) -> leaves with leading T+1."""
    import jax

    return jax.tree_util.tree_map(lambda x: x[b], trajectory)


def from_trajectory(trajectory: Any, mission: Any, meta: Mapping[str, Any] | None = None, *,
                    decisions: Any = None, contacts: Mapping[str, Any] | None = None,
                    events: bool = True) -> Replay:
    """Build a :class:`Replay` from the recorded trajectory of one match.

    Args:
      trajectory: a :class:`~urwpg_jax.match_state.MatchState` whose leaves have a leading T+1 axis (one match
        of ``rollout(..., record=True).trajectory``; use :func:`match_of` to pick one), or a single state.
        Speeds, gears, ball speeds, ``fish_ball_contact`` and the rules' ``foul_flag``, ``fouls`` and
        ``dead_balls`` are recorded as the optional arrays when the state has them.
      mission: the mission object (its ``params``, ``name``, ``overrides`` and ``scene()`` are used), a
        ``Params``, or a registry name.
      meta: ``strategies`` (names per slot), ``seed``, ``overrides``, ``mission`` (name), ``extra`` (JSON
        dict; ``extra["team_names"]``, one per slot, names the teams in the scene).
      decisions: optional (T, S, F, 2) integer decisions the strategies returned after cycles 1..T (e.g.
        ``reference.Match``'s ``Trajectory.issued``), stored as ``fish_decision`` rows 1..T (row 0: -1).
      contacts: optional more contact flags, name in ``CONTACT_BITS`` -> (T+1, N) bool.
      events: derive the event markers (:mod:`urwpg_jax.events`) into the header.
    """
    meta = dict(meta or {})
    params, name, overrides = _params_and_name(mission, meta)
    fish, balls = trajectory.fish, trajectory.balls
    pos = np.asarray(fish.pos)
    if pos.ndim == 2:  # a single state: one row
        import jax

        trajectory = jax.tree_util.tree_map(lambda x: np.asarray(x)[None], trajectory)
        fish, balls, pos = trajectory.fish, trajectory.balls, np.asarray(trajectory.fish.pos)
    if pos.ndim != 3:
        raise ValueError(
            f"trajectory.fish.pos has shape {pos.shape}; expected (T+1, N, 2) for one match. For a batched "
            "trajectory (B, T+1, N, 2) pick one match first: replay.match_of(trajectory, b)"
        )
    rows, n = pos.shape[0], pos.shape[1]
    scores = np.asarray(trajectory.scores, np.int32)
    num_slots = int(scores.shape[-1])
    strategies = [str(s) for s in meta.get("strategies", [f"slot{i}" for i in range(num_slots)])]
    if len(strategies) != num_slots:
        raise ValueError(f"meta['strategies'] has {len(strategies)} names; this match has {num_slots} slots")
    if n % num_slots:
        raise ValueError(f"{n} fish do not split into {num_slots} strategy slots")
    arrays = {
        "fish_pos": pos.astype(np.float32),
        "fish_theta": np.asarray(fish.theta, np.float32),
        "fish_tail": np.asarray(fish.tail, np.float32),
        "ball_pos": np.asarray(balls.pos, np.float32),
        "scores": scores,
        "remaining": np.asarray(trajectory.remaining_cycles, np.int32),
        "total_seconds": np.asarray(trajectory.total_seconds, np.int32),
        "exchanged": np.asarray(trajectory.exchanged, np.bool_),
        "period": np.asarray(trajectory.period, np.int32),
        "done": np.asarray(trajectory.done, np.bool_),
    }
    known = _optional_from_state(trajectory, arrays, rows, n, num_slots)
    if decisions is not None:
        dec = np.asarray(decisions)
        if dec.shape != (rows - 1, num_slots, n // num_slots, 2):
            raise ValueError(f"decisions has shape {dec.shape}; expected (T, S, F, 2) = "
                             f"{(rows - 1, num_slots, n // num_slots, 2)} (issued after cycles 1..T)")
        out = np.full((rows, n, 2), -1, np.int8)
        out[1:] = np.clip(dec, 0, 15).reshape(rows - 1, n, 2).astype(np.int8)
        arrays["fish_decision"] = out
    for cname, flags in (contacts or {}).items():
        if cname not in CONTACT_BITS:
            raise ValueError(f"contacts: {cname!r} is not one of {sorted(CONTACT_BITS)}")
        f_arr = np.asarray(flags, bool)
        if f_arr.shape != (rows, n):
            raise ValueError(f"contacts[{cname!r}] has shape {f_arr.shape}; expected (T+1, N) = {(rows, n)}")
        arrays["fish_contact"] = (arrays.get("fish_contact", np.zeros((rows, n), np.uint8))
                                  | (f_arr.astype(np.uint8) * np.uint8(CONTACT_BITS[cname])))
        known.append(cname)
    from . import __version__

    seed = meta.get("seed")
    header = {
        "format": FORMAT,
        "version": VERSION,
        "mission": name,
        "overrides": _jsonable(overrides, "overrides"),
        "strategies": strategies,
        "seed": None if seed is None else int(seed),
        "physics": str(params.physics),
        "pose_noise": bool(params.pose_noise),
        "obs_noise": bool(params.obs_noise),
        "ms_per_cycle": int(params.ms_per_cycle),
        "cycles": rows - 1,
        "fish_per_team": n // num_slots,
        "num_slots": num_slots,
        "num_balls": int(arrays["ball_pos"].shape[1]),
        "geometry": {**_geometry(params), **({"obstacles": obst} if (obst := _obstacles(mission)) else {})},
        "urwpg_jax": __version__,
        "extra": _jsonable(dict(meta.get("extra", {})), "extra"),
    }
    if known:
        header["contacts_known"] = sorted(set(known), key=list(CONTACT_BITS).index)
    from .scene import scene_of

    team_names = header["extra"].get("team_names")
    if not (isinstance(team_names, list) and len(team_names) == num_slots):
        team_names = strategies
    header["scene"] = scene_of(mission, params, num_slots, header["num_balls"], team_names)
    replay = _validated(header, arrays, where="trajectory")
    if events:
        from .events import derive

        replay.header["events"] = derive(replay)
    return replay


def _optional_from_state(trajectory: Any, arrays: dict[str, np.ndarray], rows: int, n: int,
                         num_slots: int) -> list[str]:
    """Fill the optional arrays a state has (speeds, gears, contacts, rule counters) into ``arrays``;
    return the contact names recorded."""
    fish, balls = trajectory.fish, trajectory.balls

    def field(obj: Any, name: str, shape: tuple[int, ...]) -> np.ndarray | None:
        val = getattr(obj, name, None)
        if val is None:
            return None
        arr = np.asarray(val)
        return arr if arr.shape == shape else None

    m = arrays["ball_pos"].shape[1]
    for key, obj, attr, shape in (("fish_v", fish, "v", (rows, n)), ("fish_vdir", fish, "vdir", (rows, n)),
                                  ("fish_omega", fish, "omega", (rows, n)),
                                  ("ball_v", balls, "v", (rows, m)), ("ball_vdir", balls, "vdir", (rows, m))):
        val = field(obj, attr, shape)
        if val is not None:
            arrays[key] = val.astype(np.float32)
    for key, a, b in (("fish_gear", "vcode", "tcode"), ("fish_target", "target_vcode", "target_tcode")):
        va, vb = field(fish, a, (rows, n)), field(fish, b, (rows, n))
        if va is not None and vb is not None:
            arrays[key] = np.stack([va, vb], -1).astype(np.int8)
    known = []
    contacts = getattr(trajectory, "contacts", None)
    bits = np.zeros((rows, n), np.uint8)
    for name, attr in (("FISH_BALL", "fish_ball"), ("FISH_FISH", "fish_fish"), ("FISH_POOL", "fish_pool"),
                       ("FISH_OBSTACLE", "fish_obstacle")):
        flag = field(contacts, attr, (rows, n))
        if flag is not None:
            bits |= flag.astype(bool).astype(np.uint8) * np.uint8(CONTACT_BITS[name])
            known.append(name)
    if known:
        arrays["fish_contact"] = bits
    rules = getattr(trajectory, "rules", None)
    for key, attr, shape, dtype in (("foul_flag", "foul_flag", (rows, n), np.int8),
                                    ("fouls", "fouls", (rows, num_slots), np.int32),
                                    ("dead_balls", "dead_balls", (rows,), np.int32)):
        val = field(rules, attr, shape)
        if val is not None:
            arrays[key] = val.astype(dtype)
    return known


def _jsonable(obj: Any, where: str) -> Any:
    """Round-trip through JSON (numpy scalars become Python numbers); a clear error for anything else."""

    def default(o: Any) -> Any:
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
        raise TypeError(
            f"{where}: {type(o).__name__} value {o!r} cannot be stored in a replay header (JSON only)"
        )

    return json.loads(json.dumps(obj, default=default))


def save_replay(
    path: str | os.PathLike[str], mission: Any, trajectory: Any, meta: Mapping[str, Any] | None = None,
    **kwargs: Any,
) -> Path:
    """Write one match to ``path`` (an ``.npz`` archive, compressed) and return the path.

    Args: as :func:`from_trajectory` (``decisions``, ``contacts`` and ``events`` too); ``trajectory`` may also
      already be a :class:`Replay`.
    """
    replay = (trajectory if isinstance(trajectory, Replay)
              else from_trajectory(trajectory, mission, meta, **kwargs))
    return write_replay(path, replay)


def write_replay(path: str | os.PathLike[str], replay: Replay) -> Path:
    """Write a :class:`Replay` to ``path`` exactly (no extension is added)."""
    path = Path(path)
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
    header = np.frombuffer(json.dumps(replay.header, sort_keys=True).encode("utf-8"), dtype=np.uint8)
    with open(path, "wb") as fh:
        np.savez_compressed(fh, header=header, **replay.arrays)
    return path


def load_replay(path: str | os.PathLike[str]) -> Replay:
    """Read a replay written by :func:`save_replay`.

    Raises:
      FileNotFoundError: no such file.
      ReplayError: the file is not an ``.npz`` archive or has no urwpg header (foreign), its header or arrays
        are inconsistent (malformed), or it was written in a newer format version.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"replay file {str(path)!r} does not exist")
    if not zipfile.is_zipfile(path):
        raise ReplayError(
            f"{path}: not a urwpg replay (it is not an .npz archive); replays are written by "
            "`urwpg play ... --replay FILE` or replay.save_replay"
        )
    try:
        with np.load(path, allow_pickle=False) as z:
            files = {k: z[k] for k in z.files}
    except (ValueError, OSError, zipfile.BadZipFile, EOFError) as exc:
        raise ReplayError(f"{path}: malformed urwpg replay, the archive cannot be read ({exc})") from exc
    if "header" not in files:
        raise ReplayError(
            f"{path}: not a urwpg replay (an .npz archive without a 'header' entry; entries: "
            f"{sorted(files)[:8]})"
        )
    raw = files.pop("header")
    try:
        header = json.loads(np.asarray(raw, np.uint8).tobytes().decode("utf-8"))
    except (ValueError, UnicodeDecodeError, TypeError) as exc:
        raise ReplayError(f"{path}: malformed urwpg replay, the header is not UTF-8 JSON ({exc})") from exc
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        fmt = header.get("format") if isinstance(header, dict) else type(header).__name__
        raise ReplayError(f"{path}: not a urwpg replay (header format is {fmt!r}, expected {FORMAT!r})")
    version = header.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise ReplayError(
            f"{path}: malformed urwpg replay, header 'version' is {version!r} (expected an int >= 1)"
        )
    if version > VERSION:
        raise ReplayError(
            f"{path}: replay format version {version} is newer than this urwpg-jax reads (up to {VERSION}); "
            "upgrade urwpg-jax to read it"
        )
    return _validated(header, files, where=str(path))


def _validated(header: dict[str, Any], arrays: dict[str, np.ndarray], where: str) -> Replay:
    for key, types in _HEADER_TYPES.items():
        if key not in header:
            raise ReplayError(f"{where}: malformed urwpg replay, header field {key!r} is missing")
        val = header[key]
        if not isinstance(val, types) or (isinstance(val, bool) and bool not in types):
            want = " or ".join(t.__name__ for t in types)
            raise ReplayError(
                f"{where}: malformed urwpg replay, header field {key!r} = {val!r} is not {want}"
            )
    for key in ("field", "fish", "ball_radius"):
        if key not in header["geometry"]:
            raise ReplayError(f"{where}: malformed urwpg replay, header geometry has no {key!r}")
    n_slots, f, m = header["num_slots"], header["fish_per_team"], header["num_balls"]
    if not (1 <= n_slots <= 8 and 1 <= f <= 64 and 0 <= m <= 64):
        raise ReplayError(
            f"{where}: malformed urwpg replay, sizes num_slots={n_slots} (1..8), fish_per_team={f} (1..64), "
            f"num_balls={m} (0..64) out of range"
        )
    if len(header["strategies"]) != n_slots:
        raise ReplayError(
            f"{where}: malformed urwpg replay, {len(header['strategies'])} strategy names for {n_slots} slots"
        )
    if header["ms_per_cycle"] < 1:
        raise ReplayError(
            f"{where}: malformed urwpg replay, ms_per_cycle={header['ms_per_cycle']} must be >= 1"
        )
    rows = header["cycles"] + 1
    if rows < 1:
        raise ReplayError(f"{where}: malformed urwpg replay, cycles={header['cycles']} must be >= 0")
    out: dict[str, np.ndarray] = {}
    optional = OPTIONAL_ARRAYS if header["version"] >= 2 else {}
    for name, (dtype, trailing) in {**_ARRAYS, **optional}.items():
        if name not in arrays:
            if name in optional:
                continue
            raise ReplayError(f"{where}: malformed urwpg replay, array {name!r} is missing")
        arr = np.asarray(arrays[name])
        want = (rows, *trailing(n_slots * f, m, n_slots))
        if arr.shape != want:
            raise ReplayError(
                f"{where}: malformed urwpg replay, array {name!r} has shape {arr.shape}, expected {want} "
                f"(cycles={header['cycles']}, slots={n_slots}, fish_per_team={f}, balls={m})"
            )
        if arr.dtype != np.dtype(dtype):
            raise ReplayError(
                f"{where}: malformed urwpg replay, array {name!r} has dtype {arr.dtype}, "
                f"expected {np.dtype(dtype)}"
            )
        if arr.dtype.kind == "f" and not np.isfinite(arr).all():
            idx = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
            raise ReplayError(f"{where}: malformed urwpg replay, array {name!r}{list(idx)} is {arr[idx]}")
        out[name] = arr
    header = dict(header)
    if header["version"] >= 2:
        from .scene import SceneError, check_scene

        if "scene" not in header:
            raise ReplayError(f"{where}: malformed urwpg replay, a version-2 header needs a 'scene' entry")
        try:
            header["scene"] = check_scene(header["scene"], n_slots, m, where=f"{where}: header scene")
        except SceneError as exc:
            raise ReplayError(f"malformed urwpg replay: {exc}") from exc
        if "events" in header and not (isinstance(header["events"], list)
                                       and all(isinstance(e, dict) and isinstance(e.get("cycle"), int)
                                               and isinstance(e.get("kind"), str) for e in header["events"])):
            raise ReplayError(f"{where}: malformed urwpg replay, header 'events' must be a list of "
                              "{'cycle': int, 'kind': str, ...} objects")
        known = header.get("contacts_known", [])
        if not (isinstance(known, list) and all(k in CONTACT_BITS for k in known)):
            raise ReplayError(f"{where}: malformed urwpg replay, header 'contacts_known' = {known!r} must "
                              f"list names of {sorted(CONTACT_BITS)}")
    return Replay(header=header, arrays=out)
