"""The C# export of the learned policies (``strategies/learned.py``): ``learned.cs.in`` with the network's
weights as float32 array constants, the mission's feature constants and the family's decision filled in.

The features are the generic columns of :mod:`urwpg_jax.features` with the mission's ``policy_targets``, for
every mission whose features are the generic ones (no ``policy_features`` override) and whose targets depend
on nothing but the half the team plays (the water-polo goal mouths, or the default's goal mouths and static
scene points: holes, pockets, zones, obstacles): both target sets are constants of the file. The public-info
columns (``info[i]``) are read from ``HtMissionVariables`` in the leaf order of the mission's
``info_from_variables``, which :func:`info_keys` finds by probing it key by key (an int key gives its value, a
bool key 1 for "true"); one-team missions have the ``score`` column. Both are ``symlog`` of integers, which
the file takes from a table of the JAX side's own values for |n| < :data:`SYMLOG_TABLE` (beyond it the double
``Math.Log(1 + |n|)``, rounded: not guaranteed to be log1p's last bit). ``mlp-pose`` calls the original's
``Helpers.PoseToPose`` / ``Helpers.Dribble`` (its arguments are the original's: whole VCodes and cycles, the
original's internal constants), with the policy memory (PoseToPose ``times``, the last targets) kept in the
instance."""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import numpy as np

from urwpg_jax import features as FT
from urwpg_jax.csharp.export import CSharpExport, float_array, float_literal
from urwpg_jax.missions.base import Mission

from .. import learned as L
from . import fill, template

_DECIDE_MLP = """                decisions[i].VCode = ToCode(o[0]);
                int tcode = ToCode(o[1]);
                decisions[i].TCode = fr < 0 ? 14 - tcode : tcode;   // team-frame turn code back to the world's"""

_DECIDE_POSE = """                // the anchor (balls, targets, the fish itself), the target point, its direction, mode and VCode
                int a = NumBalls + nt + 1;
                int pick = ArgMaxFirst(o, 0, a);
                float baseX, baseZ;
                if (pick < NumBalls) { baseX = bx[pick]; baseZ = bz[pick]; }
                else if (pick < NumBalls + nt) { baseX = tx[pick - NumBalls]; baseZ = tz[pick - NumBalls]; }
                else { baseX = px[i]; baseZ = cz[i]; }
                float offX = Clip(o[a], -OffsetClip, OffsetClip) * OffsetMm;
                float offZ = Clip(o[a + 1], -OffsetClip, OffsetClip) * OffsetMm;
                float goX = fr * Clip(baseX + offX, -TargetMaxX, TargetMaxX);   // world
                float goZ = Clip(baseZ + offZ, -TargetMaxZ, TargetMaxZ);
                float dirRad = Helpers.GetAngleDegree(new xna.Vector3(fr * o[a + 2], 0f, o[a + 3])) * DegToRad;
                int mode = ArgMaxFirst(o, a + 4, 3);
                int vcode = ToCode(o[a + 7]);
                float mdx = goX - lastX[i], mdz = goZ - lastZ[i];
                if (mode != 0 || Sqrt(mdx * mdx + mdz * mdz) > ResetMm)
                {
                    times[i] = 0;
                }
                xna.Vector3 go = new xna.Vector3(goX, 0f, goZ);
                if (mode == 0)
                {
                    Helpers.PoseToPose(ref decisions[i], fish, go, dirRad, PoseAngleDeg, PoseDisMm, MsPerCycle, ref times[i]);
                }
                else if (mode == 1)
                {
                    Helpers.Dribble(ref decisions[i], fish, go, dirRad, DribbleTheta1, DribbleTheta2, DribbleDisMm,
                                    vcode, vcode, DribbleCycles, MsPerCycle, true);
                }
                else
                {
                    Steer(ref decisions[i], cx[i], cz[i], hx[i], hz[i], goX, goZ, vcode);
                }
                lastX[i] = goX;
                lastZ[i] = goZ;"""

_EXECUTE_POSE = """        const float OffsetClip = {clip};
        const float OffsetMm = {off};
        const float ResetMm = {reset};
        const float DegToRad = 0.0174532924f;   // XNA MathHelper.ToRadians
        const float PoseAngleDeg = {pang};
        const float PoseDisMm = {pdis};
        const float DribbleTheta1 = {th1};
        const float DribbleTheta2 = {th2};
        const float DribbleDisMm = {ddis};
        const int DribbleCycles = {dcyc};
        static readonly float[] SteerCos = {{ {cos} }};   // cos of 0.05, 0.15, 0.4, 0.8 rad
        static readonly int[] SteerMags = {{ 1, 3, 5, 7 }};
        const float SteerSlowCos = {slow};   // cos 60 degrees

        // turn the hull heading (hx, hz) of the fish at (cx, cz) towards (gx, gz); thresholds as cosines
        static void Steer(ref Decision d, float cx, float cz, float hx, float hz, float gx, float gz, int vcode)
        {{
            float dx = gx - cx, dz = gz - cz;
            float dist = Sqrt(dx * dx + dz * dz);
            float dot = hx * dx + hz * dz;
            float cross = hx * dz - hz * dx;
            int mag = 0;
            for (int k = 0; k < SteerCos.Length; k++)
            {{
                if (dot < SteerCos[k] * dist) mag = SteerMags[k];
            }}
            d.TCode = cross > 0 ? 7 + mag : 7 - mag;
            d.VCode = dot < SteerSlowCos * dist ? 1 : vcode;
        }}
"""


SYMLOG_TABLE = 1024  # symlog(n) for |n| below this comes from the JAX side (bit for bit)


class _Recorder(dict):  # type: ignore[type-arg]
    """HtMissionVariables stand-in: every key reads ``default`` (or its set value) and is recorded."""

    def __init__(self, default: str, values: dict[str, str] | None = None) -> None:
        super().__init__()
        self.default, self.values, self.keys_read = default, dict(values or {}), []

    def __getitem__(self, key: str) -> str:
        if key not in self.keys_read:
            self.keys_read.append(key)
        return self.values.get(key, self.default)

    def __contains__(self, key: object) -> bool:
        return True

    def get(self, key: str, default: Any = None) -> str:  # type: ignore[override]
        return self[key]


def _flat(mission: Any, variables: dict[str, str]) -> np.ndarray:
    return np.asarray(FT.flat_info(mission.info_from_variables(variables)), np.float32)


def info_keys(mission: Any) -> list[tuple[str, str]]:
    """The ``HtMissionVariables`` keys behind the mission's public-info leaves, in leaf order: (key, "int" or
    "bool") per leaf, found by probing ``info_from_variables`` one key at a time.

    Raises: ValueError when a leaf is not one key's int or bool value (the C# file could not compute it)."""
    rec = _Recorder("0")
    base = _flat(mission, rec)
    n = base.shape[0]
    if n == 0:
        return []
    if np.any(base != 0):
        raise ValueError(f"the C# export of learned policies cannot read {mission.name}'s public info "
                         "(it is not zero for zero HtMissionVariables)")
    out: list[tuple[str, str] | None] = [None] * n
    for key in rec.keys_read:
        for kind, one, five in (("int", "1", "5"), ("bool", "True", "true")):
            try:
                a = _flat(mission, _Recorder("0", {key: one}))
                b = _flat(mission, _Recorder("0", {key: five}))
            except ValueError:
                continue
            hit = np.flatnonzero(a != 0)
            want = 5.0 if kind == "int" else 1.0
            if hit.size == 1 and a[hit[0]] == 1 and b[hit[0]] == want and np.count_nonzero(b) == 1:
                if out[hit[0]] is not None:
                    raise ValueError(f"the C# export of learned policies cannot read {mission.name}'s public info "
                                     f"(its leaf {hit[0]} reads two HtMissionVariables keys)")
                out[hit[0]] = (key, kind)
                break
    if any(k is None for k in out):
        raise ValueError(f"the C# export of learned policies cannot read {mission.name}'s public info (leaves "
                         f"{[i for i, k in enumerate(out) if k is None]} are not one HtMissionVariables int or "
                         "bool each)")
    return [k for k in out if k is not None]


def check_mission(mission: Any) -> None:
    """Raise ValueError unless the learned export covers ``mission`` (see the module docstring), naming why."""
    cls = type(mission)
    if cls.policy_features is not Mission.policy_features:
        raise ValueError(f"the C# export of learned policies does not cover {mission.name}: its policy features "
                         "are its own (a policy_features override)")
    # the targets may depend on the half only: compare them on a scene moved about
    obs = FT.example_observation(mission)
    moved = dataclasses.replace(
        obs, ball_pos=obs.ball_pos + 123.0, remaining_cycles=obs.remaining_cycles // 2 + 1,
        own=dataclasses.replace(obs.own, pos=obs.own.pos - 77.0, hull=obs.own.hull - 77.0),
        own_score=obs.own_score + 1)
    for left in (True, False):
        a = np.asarray(mission.policy_targets(dataclasses.replace(obs, is_left=jax.numpy.asarray(left))))
        b = np.asarray(mission.policy_targets(dataclasses.replace(moved, is_left=jax.numpy.asarray(left))))
        if a.shape != b.shape or not np.array_equal(a, b):
            raise ValueError(f"the C# export of learned policies does not cover {mission.name}: its policy "
                             "targets depend on the observation, not only on the half")
    info_keys(mission)


def _targets(mission: Any, left: bool) -> np.ndarray:
    obs = FT.example_observation(mission)
    obs = dataclasses.replace(obs, is_left=jax.numpy.asarray(left))
    return np.asarray(mission.policy_targets(obs), np.float32).reshape(-1, 2)


def export(name: str, mission: Any, params: Any = None, origin: str | None = None) -> CSharpExport:
    if name not in L.FAMILIES:
        raise ValueError(f"{name!r} is not a learned family ({', '.join(L.FAMILIES)})")
    check_mission(mission)
    hidden = L.DEFAULT_HIDDEN
    activation = "relu"
    if origin is not None:
        meta, _ = L.read_meta(origin)
        a = meta["architecture"]
        hidden, activation = tuple(int(h) for h in a["hidden"]), a["activation"]
    spec = L.learned(L.Architecture(family=name, hidden=hidden, activation=activation), mission)
    p = spec.policy.default_params if params is None else params
    n = len(spec.layout.names) // 2
    ws = [np.asarray(p[f"w{i}"], np.float32) for i in range(n)]
    bs = [np.asarray(p[f"b{i}"], np.float32) for i in range(n)]
    ind = " " * 12
    blocks = []
    for i, (w, b) in enumerate(zip(ws, bs, strict=True)):
        blocks.append(f"        // layer {i}: {w.shape[0]} inputs x {w.shape[1]} units; W{i}[i * {w.shape[1]} + j] "
                      f"weighs input i into unit j")
        blocks.append(f"        static readonly float[] W{i} = {{\n{ind}{float_array(w, 8, ind)} }};")
        blocks.append(f"        static readonly float[] B{i} = {{\n{ind}{float_array(b, 8, ind)} }};")
    blocks.append(f"        static readonly float[][] Layers = {{ {', '.join(f'W{i}' for i in range(n))} }};")
    blocks.append(f"        static readonly float[][] Biases = {{ {', '.join(f'B{i}' for i in range(n))} }};")
    blocks.append(f"        const int Inputs = {ws[0].shape[0]};   // feature columns: "
                  + ", ".join(spec.signature["names"]))
    fd = mission.field
    ms = mission.params.ms_per_cycle
    if mission.num_teams == 2:
        score = ("                x.Add(Clip((float)(own.Para.Score - opp.Para.Score), -3f, 3f) * "
                 f"{float_literal(np.float32(1.0 / 3.0))});")
    else:
        score = "                x.Add(SymLog(own.Para.Score));"
    for key, kind in info_keys(mission):
        get = f'mission.HtMissionVariables["{key}"]'
        value = (f"Convert.ToInt32({get})" if kind == "int"
                 else f'(Convert.ToString({get}).ToLower() == "true" ? 1 : 0)')
        score += f"\n                x.Add(SymLog({value}));   // info: {key}"
    table = np.asarray(FT.symlog(jax.numpy.arange(SYMLOG_TABLE, dtype=jax.numpy.int32)), np.float32)
    if name == "mlp":
        decide, execute = _DECIDE_MLP, ""
    else:
        th1, th2, ddis, dcyc = L.DRIBBLE_ARGS
        decide = _DECIDE_POSE
        execute = _EXECUTE_POSE.format(
            clip=float_literal(L.OFFSET_CLIP), off=float_literal(L.OFFSET_MM), reset=float_literal(L.RESET_MM),
            pang=float_literal(L.POSE_ANGLE_DEG), pdis=float_literal(L.POSE_DIS_MM), th1=float_literal(th1),
            th2=float_literal(th2), ddis=float_literal(ddis), dcyc=int(dcyc),
            cos=", ".join(float_literal(np.float32(np.cos(s))) for s in L.STEER_STEPS_RAD),
            slow=float_literal(np.float32(np.cos(L.STEER_SLOW_RAD))))
        if float(dcyc) != int(dcyc):  # the original's Dribble takes whole cycles
            raise AssertionError("mlp-pose's Dribble cycles must be whole")
    arch = (f"{ws[0].shape[0]} inputs, hidden {list(hidden)} ({activation}), {ws[-1].shape[1]} outputs, "
            f"{spec.num_params} parameters")
    source = fill(
        template("learned.cs.in"), FAMILY=name, F=str(mission.fish_per_team), M=str(mission.num_balls), MS=str(ms),
        SX=float_literal(np.float32(2.0 / fd.length_x)), SZ=float_literal(np.float32(2.0 / fd.length_z)),
        CPS=float_literal(np.float32(1000.0 / ms)),
        LX=float_literal(np.float32(fd.length_x / 2 - L.WALL_MARGIN_MM)),
        LZ=float_literal(np.float32(fd.length_z / 2 - L.WALL_MARGIN_MM)),
        TARGETS_LEFT=float_array(_targets(mission, True), 8), TARGETS_RIGHT=float_array(_targets(mission, False), 8),
        ARCH=arch, TANH="true" if activation == "tanh" else "false", WEIGHTS="\n".join(blocks),
        TEAM=f"urwpg-jax {name}", SCORE=score, TEAMS=str(mission.num_teams),
        SYMLOG=float_array(table, 8, ind), DECIDE=decide, EXECUTE=execute,
        INV_V=float_literal(np.float32(1.0 / FT.SPEED_SCALE)), INV_W=float_literal(np.float32(1.0 / FT.OMEGA_SCALE)),
        INV_S=float_literal(np.float32(1.0 / FT.DIST_SCALE_MM)))
    desc = (f"family {name}: {arch}",
            "weights: the arrays W0, B0, ... below" + ("" if origin else " (the untrained seed-0 network)"))
    return CSharpExport(source=source, strategy=name, params=desc, origin=origin)
