"""Version-2 replays built from the original's recorded traces (tests/golden), with every optional array."""

from __future__ import annotations

from typing import Any

import numpy as np
from _golden import f32, load

import urwpg_jax
from urwpg_jax.params import FIELD_4500, Params
from urwpg_jax.replay import CONTACT_BITS, Replay, _geometry, _validated
from urwpg_jax.scene import fallback_scene

SLOT = {"Team1": 0, "Team2": 1}
FOUL = {"NONE": 0, "FOUl1": 1, "FOUL1": 1, "FOUl2": 2, "FOUL2": 2, "FOUl3": 3, "FOUL3": 3}


def golden_flags(name: str) -> dict[str, np.ndarray]:
    """(T+1, N) bool per contact name of the original's ``fish.col`` lists, by slot order."""
    trace = load(name)["trace"]
    f = len(trace[0]["teams"][0]["fish"])
    out = {k: np.zeros((len(trace), 2 * f), bool) for k in CONTACT_BITS}
    for c, row in enumerate(trace):
        for t in row["teams"]:
            for j, fish in enumerate(t["fish"]):
                for k in fish["col"]:
                    if k in out:
                        out[k][c, SLOT[t["name"]] * f + j] = True
    return out


def golden_v2(name: str, contacts_known: tuple[str, ...] = ("FISH_BALL",),
              team_names: tuple[str, str] | None = None, events: bool = True) -> Replay:
    """The original's recorded match ``name`` as a version-2 Replay (teams followed by name).

    Args:
      contacts_known: the contact kinds to record in ``fish_contact`` (the simulator records FISH_BALL only).
      team_names: names for the scene (default the trace's Team1/Team2).
    """
    g = load(name)
    trace = g["trace"]
    f = len(trace[0]["teams"][0]["fish"])
    names = ["Team1", "Team2"]
    rows = len(trace)
    cols: dict[str, list[Any]] = {k: [] for k in (
        "fish_pos", "fish_theta", "fish_tail", "ball_pos", "scores", "remaining", "total_seconds",
        "exchanged", "period", "done", "fish_v", "fish_vdir", "fish_omega", "fish_gear", "fish_target",
        "fish_decision", "foul_flag", "ball_v", "ball_vdir")}
    dead = np.zeros(rows, np.int32)
    for c, row in enumerate(trace):
        teams = {t["name"]: t for t in row["teams"]}
        fish = [x for n in names for x in teams[n]["fish"]]
        cols["fish_pos"].append([[x["X"], x["Z"]] for x in fish])
        cols["fish_theta"].append([x["th"] for x in fish])
        cols["fish_tail"].append([x["tail"] for x in fish])
        cols["fish_v"].append([x["V"] for x in fish])
        cols["fish_vdir"].append([x["VDir"] for x in fish])
        cols["fish_omega"].append([x["W"] for x in fish])
        cols["fish_gear"].append([[x["VC"], x["TC"]] for x in fish])
        cols["fish_target"].append([[x["tV"], x["tT"]] for x in fish])
        cols["fish_decision"].append([x["dec"] for x in fish])
        cols["foul_flag"].append([FOUL[x["foul"]["FoulFlag"]] if "foul" in x else 0 for x in fish])
        b = row["ball"]
        cols["ball_pos"].append([[b["X"], b["Z"]]])
        cols["ball_v"].append([b["V"]])
        cols["ball_vdir"].append([b["VDir"]])
        cols["scores"].append([teams[n]["score"] for n in names])
        cols["remaining"].append(row["remaining"])
        cols["total_seconds"].append(g["inputs"]["TotalSeconds"])
        cols["exchanged"].append(row["exchanged"])
        cols["period"].append(int(row["period"]))
        cols["done"].append(row["cycle"] > 0 and not row["running"])
        r = row.get("rules", {})
        full = r.get("DurationTimeDeadBall", 0) >= r.get("MaxDurationTimeDeadBall", 1)
        called = bool(row.get("pause")) and full
        dead[c] = (dead[c - 1] if c else 0) + int(called)
    # clutch time: the original resets TotalSeconds to 300 when a tie goes on (period 3)
    per = np.asarray(cols["period"])
    cols["total_seconds"] = [300 if p == 3 else t for p, t in zip(per, cols["total_seconds"], strict=True)]
    arrays: dict[str, np.ndarray] = {}
    for k, v in cols.items():
        if k in ("fish_pos", "fish_theta", "fish_tail", "ball_pos", "fish_v", "fish_vdir", "fish_omega",
                 "ball_v", "ball_vdir"):
            arrays[k] = f32(v)
        elif k in ("fish_gear", "fish_target", "fish_decision", "foul_flag"):
            arrays[k] = np.asarray(v, np.int8)
        elif k in ("exchanged", "done"):
            arrays[k] = np.asarray(v, np.bool_)
        else:
            arrays[k] = np.asarray(v, np.int32)
    arrays["dead_balls"] = dead
    flags = golden_flags(name)
    bits = np.zeros((rows, 2 * f), np.uint8)
    for k in contacts_known:
        bits |= flags[k].astype(np.uint8) * np.uint8(CONTACT_BITS[k])
    arrays["fish_contact"] = bits
    big = f == 5
    params = Params.default(field=FIELD_4500 if big else Params.default().field, pose_noise=False,
                            obs_noise=False)
    mission = "match5v5" if big else ("match1v1" if f == 1 else "match3v3")
    header = {
        "format": "urwpg-replay", "version": 2, "mission": mission, "overrides": {}, "strategies": names,
        "seed": None, "physics": "urwpg", "pose_noise": False, "obs_noise": False, "ms_per_cycle": 100,
        "cycles": rows - 1, "fish_per_team": f, "num_slots": 2, "num_balls": 1, "geometry": _geometry(params),
        "urwpg_jax": urwpg_jax.__version__, "extra": {"source": name},
        "contacts_known": list(contacts_known),
        "scene": fallback_scene(params, 2, 1, None, list(team_names or names)),
    }
    rp = _validated(header, arrays, where=name)
    if events:
        from urwpg_jax.events import derive

        rp.header["events"] = derive(rp)
    return rp
