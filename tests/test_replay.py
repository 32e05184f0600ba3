"""Replay files: round trip, and clear errors for foreign, malformed and newer-version files."""

from __future__ import annotations

import json
import zipfile

import jax
import numpy as np
import pytest

import urwpg_jax  # noqa: F401  (before jax)
from urwpg_jax.match_state import MatchState
from urwpg_jax.params import FIELD_4500, Params
from urwpg_jax.replay import (
    FORMAT,
    VERSION,
    Replay,
    ReplayError,
    from_trajectory,
    load_replay,
    match_of,
    save_replay,
    write_replay,
)
from urwpg_jax.state import BallState, Contacts, FishState


def _state(c: int, n_per_team: int = 3) -> MatchState:
    """A hand-built 3v3 state after cycle ``c``: fish drift right, the ball drifts down, slot 1 scores at 2"""
    n = 2 * n_per_team
    pos = np.stack([np.linspace(-1000, 1000, n) + 10 * c, np.linspace(-300, 300, n)], -1).astype(np.float32)
    theta = np.linspace(-3, 3, n).astype(np.float32)
    fish = FishState.at_rest(pos, theta, init_phase=np.zeros(n, np.float32))
    fish = fish.replace(tail=np.full((n, 3), 0.01 * c, np.float32))
    balls = BallState.at_rest(np.array([[0.0, 5.0 * c]], np.float32))
    return MatchState(
        fish=fish,
        balls=balls,
        remaining_cycles=np.int32(600 - c),
        total_seconds=np.int32(60),
        exchanged=np.bool_(c >= 3),
        period=np.int32(0),
        scores=np.array([0, int(c >= 2)], np.int32),
        done=np.bool_(c == 4),
        pause_needed=np.bool_(False),
        contacts=Contacts.none(fish, 1),
        rules=(),
    )


def _trajectory(rows: int = 5) -> MatchState:
    states = [_state(c) for c in range(rows)]
    return jax.tree_util.tree_map(lambda *xs: np.stack([np.asarray(x) for x in xs]), *states)


META = {
    "mission": "match3v3",
    "strategies": ["Dribble", "PoseToPose"],
    "seed": 7,
    "overrides": {"minutes": 1},
    "extra": {"round": 3},
}


@pytest.fixture
def saved(tmp_path):
    params = Params.default(pose_noise=False, physics="clean")
    path = save_replay(tmp_path / "m.npz", params, _trajectory(), META)
    return path, params


def _rewrite(path, tmp_path, **changes):
    """Copy a replay with some archive entries replaced (header as a dict, or arrays)."""
    with np.load(path) as z:
        files = {k: z[k] for k in z.files}
    header = json.loads(files["header"].tobytes())
    if "header" in changes:
        header.update(changes.pop("header"))
    files["header"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
    for k, v in changes.items():
        if v is None:
            files.pop(k)
        else:
            files[k] = v
    out = tmp_path / "bad.npz"
    np.savez(out, **files)
    return out


def test_save_replay__round_trip_is_exact(saved):
    """Every per-cycle array and the header come back exactly as written."""
    path, params = saved
    rp = load_replay(path)
    traj = _trajectory()
    np.testing.assert_array_equal(rp.fish_pos, np.asarray(traj.fish.pos))
    np.testing.assert_array_equal(rp.fish_theta, np.asarray(traj.fish.theta))
    np.testing.assert_array_equal(rp.fish_tail, np.asarray(traj.fish.tail))
    np.testing.assert_array_equal(rp.ball_pos, np.asarray(traj.balls.pos))
    np.testing.assert_array_equal(rp.scores, [[0, 0], [0, 0], [0, 1], [0, 1], [0, 1]])
    np.testing.assert_array_equal(rp.remaining, [600, 599, 598, 597, 596])
    np.testing.assert_array_equal(rp.exchanged, [False, False, False, True, True])
    np.testing.assert_array_equal(rp.done, [False, False, False, False, True])
    assert rp.fish_pos.dtype == np.float32 and rp.scores.dtype == np.int32 and rp.exchanged.dtype == np.bool_
    h = rp.header
    assert (h["format"], h["version"], h["mission"]) == (FORMAT, VERSION, "match3v3")
    assert (
        h["strategies"] == ["Dribble", "PoseToPose"] and h["seed"] == 7 and h["overrides"] == {"minutes": 1}
    )
    assert (h["physics"], h["pose_noise"], h["obs_noise"], h["ms_per_cycle"]) == ("clean", False, True, 100)
    assert (h["cycles"], h["fish_per_team"], h["num_slots"], h["num_balls"]) == (4, 3, 2, 1)
    assert h["extra"] == {"round": 3} and rp.cycles == 4 and rp.final_scores() == (0, 1)


def test_replay_params__geometry_survives_the_file(tmp_path):
    """A replay of a 4500x3000 match rebuilds that field, the fish sizes, timing, noise and physics."""
    params = Params.default(field=FIELD_4500, ball_radius=78, ms_per_cycle=50, obs_noise=False)
    rp = load_replay(save_replay(tmp_path / "big.npz", params, _trajectory(2), META))
    p2 = rp.params()
    assert p2.field == FIELD_4500 and p2.fish == params.fish
    assert (p2.ball_radius, p2.ms_per_cycle, p2.obs_noise, p2.physics) == (78, 50, False, "urwpg")


def test_from_trajectory__batched_trajectory_refused_with_hint():
    """A (B, T+1) trajectory is refused, naming match_of; match_of picks one match."""
    batched = jax.tree_util.tree_map(lambda x: np.stack([x, x]), _trajectory(3))
    with pytest.raises(ValueError, match="match_of"):
        from_trajectory(batched, Params.default(), META)
    rp = from_trajectory(match_of(batched, 1), Params.default(), META)
    assert rp.cycles == 2


def test_from_trajectory__single_state_is_one_row():
    """A state without a time axis becomes a replay of zero cycles (one row)."""
    rp = from_trajectory(_state(2), Params.default(), META)
    assert rp.cycles == 0 and rp.fish_pos.shape == (1, 6, 2) and rp.final_scores() == (0, 1)


def test_from_trajectory__wrong_number_of_names_refused():
    """Strategy names must match the slots."""
    with pytest.raises(ValueError, match="2 slots"):
        from_trajectory(_trajectory(2), Params.default(), {"strategies": ["only one"]})


def test_load_replay__missing_file_says_so(tmp_path):
    """A path that does not exist gives FileNotFoundError naming it."""
    with pytest.raises(FileNotFoundError, match="nope.npz"):
        load_replay(tmp_path / "nope.npz")


def test_load_replay__text_file_is_foreign(tmp_path):
    """A file that is not an archive is refused as not a urwpg replay."""
    p = tmp_path / "notes.npz"
    p.write_text("hello")
    with pytest.raises(ReplayError, match="not a urwpg replay .*not an .npz archive"):
        load_replay(p)


def test_load_replay__npz_without_header_is_foreign(tmp_path):
    """Some other program's .npz is refused as foreign."""
    p = tmp_path / "other.npz"
    np.savez(p, weights=np.zeros(3))
    with pytest.raises(ReplayError, match="without a 'header'"):
        load_replay(p)


def test_load_replay__other_format_name_is_foreign(saved, tmp_path):
    """A header whose format is not urwpg-replay is refused, naming the format found."""
    bad = _rewrite(saved[0], tmp_path, header={"format": "gym-episode"})
    with pytest.raises(ReplayError, match="'gym-episode'"):
        load_replay(bad)


def test_load_replay__newer_version_asks_for_upgrade(saved, tmp_path):
    """A replay of a newer format version says to upgrade urwpg-jax."""
    bad = _rewrite(saved[0], tmp_path, header={"version": VERSION + 1})
    with pytest.raises(ReplayError, match="newer .*upgrade urwpg-jax"):
        load_replay(bad)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"header": {"version": "1"}}, "'version'"),
        ({"header": {"cycles": 9}}, "'fish_pos' has shape"),
        ({"header": {"strategies": ["a"]}}, "1 strategy names for 2 slots"),
        ({"header": {"ms_per_cycle": 0}}, "ms_per_cycle=0"),
        ({"scores": None}, "'scores' is missing"),
        ({"fish_theta": np.zeros((5, 5), np.float32)}, "'fish_theta' has shape"),
        ({"remaining": np.zeros(5, np.float64)}, "'remaining' has dtype float64"),
        ({"ball_pos": np.full((5, 1, 2), np.nan, np.float32)}, r"'ball_pos'\[0, 0, 0\] is nan"),
    ],
)
def test_load_replay__malformed_fields_named(saved, tmp_path, changes, message):
    """Inconsistent header fields or arrays are refused as malformed, naming the field."""
    bad = _rewrite(saved[0], tmp_path, **changes)
    with pytest.raises(ReplayError, match="malformed urwpg replay") as exc:
        load_replay(bad)
    assert exc.match(message)


def test_load_replay__header_not_json_is_malformed(saved, tmp_path):
    """A header that is not JSON is refused as malformed."""
    with np.load(saved[0]) as z:
        files = {k: z[k] for k in z.files}
    files["header"] = np.frombuffer(b"\xff{not json", np.uint8)
    p = tmp_path / "bad.npz"
    np.savez(p, **files)
    with pytest.raises(ReplayError, match="not UTF-8 JSON"):
        load_replay(p)


def test_load_replay__pickled_arrays_refused(saved, tmp_path):
    """An archive whose arrays need pickle (possible code execution) is refused, not unpickled."""
    with np.load(saved[0]) as z:
        files = {k: z[k] for k in z.files}
    files["fish_pos"] = np.array([{"evil": 1}], dtype=object)
    p = tmp_path / "pickled.npz"
    np.savez(p, **files)
    with pytest.raises(ReplayError, match="cannot be read"):
        load_replay(p)


def test_write_replay__writes_exact_path_and_is_a_zip(saved, tmp_path):
    """write_replay writes the path given (no extension added), as a zip with one entry per array."""
    rp = load_replay(saved[0])
    out = write_replay(tmp_path / "copy.replay", rp)
    assert out.name == "copy.replay" and zipfile.is_zipfile(out)
    rp2 = load_replay(out)
    assert isinstance(rp2, Replay) and rp2.header == rp.header
    for k in rp.arrays:
        np.testing.assert_array_equal(rp2.arrays[k], rp.arrays[k])


def test_replay_summary__names_mission_slots_and_result(saved):
    """The summary shows the mission, the strategies in slot order and the final score."""
    s = load_replay(saved[0]).summary()
    assert "match3v3" in s and "Dribble vs PoseToPose" in s and "0 : 1" in s and "seed 7" in s


def test_from_trajectory__mission_length_and_obstacles_recorded():
    """A mission object's name, non-default match length and obstacles go into the header."""

    class FakeMission:
        name = "obstacle_course"
        params = Params.default()
        total_seconds = 60
        obstacles = type(
            "Obs",
            (),
            {
                "rect": np.zeros((1, 4, 2), np.float32),
                "round_center": np.array([[100.0, 200.0]]),
                "round_radius": np.array([80]),
            },
        )()

    rp = from_trajectory(_trajectory(2), FakeMission(), {"strategies": ["a", "b"]})
    assert rp.header["mission"] == "obstacle_course" and rp.header["overrides"] == {"total_seconds": 60}
    obs = rp.header["geometry"]["obstacles"]
    assert obs["round_center"] == [[100.0, 200.0]] and obs["round_radius"] == [80.0] and len(obs["rect"]) == 1


# ------------------------------------------------------------------------------------------------ version 2
def _full_trajectory(rows: int = 5):
    """_trajectory with speeds, gears, contacts and rule counters set (values that can be told apart)."""
    from urwpg_jax.rules.water_polo import RulesState

    traj = _trajectory(rows)
    n = traj.fish.pos.shape[1]
    c = np.arange(rows)[:, None]
    fish = traj.fish.replace(
        v=(c * 10.0 + np.arange(n)).astype(np.float32), vdir=np.full((rows, n), 0.5, np.float32),
        omega=np.full((rows, n), -0.1, np.float32),
        vcode=np.full((rows, n), 3, np.int32), tcode=np.full((rows, n), 9, np.int32),
        target_vcode=np.full((rows, n), 14, np.int32), target_tcode=np.full((rows, n), 2, np.int32))
    balls = traj.balls.replace(v=np.full((rows, 1), 123.0, np.float32),
                               vdir=np.full((rows, 1), -1.0, np.float32))
    contact = np.zeros((rows, n), bool)
    contact[3, 1] = True
    rules = jax.tree_util.tree_map(lambda x: np.broadcast_to(np.asarray(x), (rows, *np.shape(x))).copy(),
                                   RulesState.zeros(n))
    flag = np.zeros((rows, n), np.int32)
    flag[4, 2] = 2
    rules = rules.replace(foul_flag=flag)
    ff = np.zeros((rows, n), bool)
    ff[3, 1] = ff[3, 2] = True
    return traj.replace(fish=fish, balls=balls, contacts=traj.contacts.replace(fish_ball=contact, fish_fish=ff),
                        rules=rules)


def test_replay_v2__optional_arrays_recorded_and_round_trip(tmp_path):
    """Speeds, gears in force and decided, contacts, foul flags and ball speeds are recorded from the state,
    survive the file exactly, and the header holds the scene and the derived events."""
    rp = load_replay(save_replay(tmp_path / "m.npz", Params.default(), _full_trajectory(), META))
    assert rp.header["version"] == VERSION == 2
    assert rp.fish_v[2, 4] == np.float32(24.0) and rp.fish_v.dtype == np.float32
    assert rp.fish_gear.dtype == np.int8 and rp.fish_gear[1, 0].tolist() == [3, 9]
    assert rp.fish_target[1, 0].tolist() == [14, 2]
    assert rp.fish_contact[3].tolist() == [0, 3, 2, 0, 0, 0]  # FISH_BALL = 1, FISH_FISH = 2
    assert rp.header["contacts_known"] == ["FISH_BALL", "FISH_FISH", "FISH_POOL", "FISH_OBSTACLE"]
    assert rp.ball_v[0, 0] == 123.0 and rp.ball_vdir[0, 0] == np.float32(-1.0)
    assert rp.foul_flag[4, 2] == 2 and rp.fouls.shape == (5, 2) and rp.dead_balls.shape == (5,)
    assert not rp.has("fish_decision")
    assert [t["name"] for t in rp.scene["teams"]] == ["Dribble", "PoseToPose"]
    assert rp.scene["field"]["length_x"] == 3000 and len(rp.scene["zones"]) == 4
    kinds = [(e["cycle"], e["kind"]) for e in rp.events]
    assert kinds == [(2, "goal"), (3, "exchange"), (4, "foul"), (4, "full_time")]
    assert "recorded  fish_v" in rp.summary() and "events    goal 1" in rp.summary()


def test_replay_v2__decisions_issued_stored_from_row_one():
    """Decisions issued after cycles 1..T go to rows 1..T of fish_decision (clamped); row 0 holds -1."""
    dec = np.arange(4 * 2 * 3 * 2).reshape(4, 2, 3, 2) % 20
    rp = from_trajectory(_trajectory(), Params.default(), META, decisions=dec)
    assert (rp.fish_decision[0] == -1).all()
    np.testing.assert_array_equal(rp.fish_decision[1:], np.clip(dec, 0, 15).reshape(4, 6, 2))
    with pytest.raises(ValueError, match=r"expected \(T, S, F, 2\)"):
        from_trajectory(_trajectory(), Params.default(), META, decisions=dec[:3])


def test_replay_v2__mission_scene_used_with_team_names():
    """A mission's own scene() is stored (checked), with the team names of the match replacing its own."""

    class Scened:
        name = "match_with_scene"
        params = Params.default()

        def scene(self):
            return {"field": {"length_x": 3000, "length_z": 2000, "goal_blocks": []},
                    "balls": [{"radius": 40, "color": "#00ff00"}],
                    "rect_obstacles": [{"vertices": [[0, 0], [100, 0], [100, 50], [0, 50]],
                                        "color": "#123456", "name": "box"}],
                    "round_obstacles": [{"center": [500, 500], "radius": 80}],
                    "channels": [{"vertices": [[-300, -100], [300, -100], [300, 100], [-300, 100]],
                                  "color": "#aabbcc"}],
                    "zones": [{"kind": "circle", "center": [900, 0], "radius": 150, "label": "hole 1",
                               "color": "#000000"}],
                    "teams": [{"color": "#ff0000", "name": "red"}, {"color": "#0000ff", "name": "blue"}]}

    meta = {**META, "extra": {"team_names": ["水中蛟龙", "Blue Fins"]}}
    rp = from_trajectory(_trajectory(2), Scened(), meta)
    sc = rp.scene
    assert [t["name"] for t in sc["teams"]] == ["水中蛟龙", "Blue Fins"]
    assert sc["teams"][1]["color"] == "#0000ff"
    assert sc["balls"] == [{"radius": 40.0, "color": "#00ff00"}] and sc["field"]["goal_blocks"] == []
    assert sc["round_obstacles"][0]["color"] == "#8a6f4e" and sc["zones"][0]["label"] == "hole 1"


def test_replay_v2__one_team_and_ten_balls():
    """A one-team mission with ten balls of different radii records and reads back (num_slots 1)."""
    f, m, rows = 2, 10, 3
    fish = FishState.at_rest(np.zeros((f, 2), np.float32), np.zeros(f, np.float32))
    balls = BallState.at_rest(np.stack([np.linspace(-900, 900, m), np.zeros(m)], -1).astype(np.float32))
    one = MatchState(fish=fish, balls=balls, remaining_cycles=np.int32(100), total_seconds=np.int32(10),
                     exchanged=np.bool_(False), period=np.int32(0), scores=np.zeros(1, np.int32),
                     done=np.bool_(False), pause_needed=np.bool_(False), contacts=Contacts.none(fish, m),
                     rules=())
    traj = jax.tree_util.tree_map(lambda x: np.stack([np.asarray(x)] * rows), one)
    rp = from_trajectory(traj, Params.default(), {"strategies": ["solo"]})
    assert rp.header["num_slots"] == 1 and rp.header["num_balls"] == 10 and rp.scores.shape == (3, 1)
    assert len(rp.scene["teams"]) == 1 and len(rp.scene["balls"]) == 10 and rp.ball_v.shape == (3, 10)


def test_replay_v1__still_read_scene_and_events_derived(saved, tmp_path):
    """A version-1 file (no scene, no optional arrays) reads; its scene comes from the geometry and its
    events from the state arrays."""
    old = _rewrite(saved[0], tmp_path, header={"version": 1}, fish_v=None, fish_vdir=None, fish_omega=None,
                   fish_gear=None, fish_target=None, fish_contact=None, ball_v=None, ball_vdir=None)
    with np.load(old) as z:
        header = json.loads(z["header"].tobytes())
    for k in ("scene", "events", "contacts_known"):
        header.pop(k, None)
    with np.load(old) as z:
        files = {k: z[k] for k in z.files}
    files["header"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
    np.savez(tmp_path / "v1.npz", **files)
    rp = load_replay(tmp_path / "v1.npz")
    assert rp.header["version"] == 1 and "scene" not in rp.header and not rp.has("fish_v")
    assert rp.scene["field"]["goal_blocks"][0][0] == [-1348.0, -1000.0]
    assert [t["name"] for t in rp.scene["teams"]] == ["Dribble", "PoseToPose"]
    assert [e["kind"] for e in rp.events] == ["goal", "exchange", "full_time"]


@pytest.mark.parametrize(
    ("scene_change", "message"),
    [
        ({"balls": []}, r"scene\.balls: 0 entries for 1 balls"),
        ({"teams": [{"name": "x"}]}, r"scene\.teams: 1 entries for 2 strategy slots"),
        ({"zones": [{"kind": "square"}]}, r"scene\.zones\[0\]\.kind: 'square' must be 'circle' or 'polygon'"),
        ({"field": {"length_x": -1, "length_z": 2000}}, r"scene\.field\.length_x: -1 must be a length"),
        ({"rect_obstacles": [{"vertices": [[0, 0], [1, 1]]}]},
         r"rect_obstacles\[0\]\.vertices: expected a list of 4"),
        ({"balls": [{"radius": 58, "color": "pink"}]}, r"scene\.balls\[0\]\.color: 'pink' is not a colour"),
    ],
)
def test_replay_v2__bad_scene_named(saved, tmp_path, scene_change, message):
    """A version-2 header whose scene a viewer cannot draw is refused, naming the entry."""
    with np.load(saved[0]) as z:
        scene = json.loads(z["header"].tobytes())["scene"]
    bad = _rewrite(saved[0], tmp_path, header={"scene": {**scene, **scene_change}})
    with pytest.raises(ReplayError, match="malformed urwpg replay") as exc:
        load_replay(bad)
    assert exc.match(message)


def test_replay_v2__bad_optional_array_named(tmp_path):
    """An optional array of the wrong shape or dtype is refused, naming it; unknown arrays are ignored."""
    path = save_replay(tmp_path / "m.npz", Params.default(), _full_trajectory(), META)
    bad = _rewrite(path, tmp_path, fish_gear=np.zeros((5, 6, 2), np.int32))
    with pytest.raises(ReplayError, match="'fish_gear' has dtype int32, expected int8"):
        load_replay(bad)
    bad = _rewrite(path, tmp_path, ball_v=np.zeros((5, 2), np.float32))
    with pytest.raises(ReplayError, match=r"'ball_v' has shape \(5, 2\), expected \(5, 1\)"):
        load_replay(bad)
    extra = _rewrite(path, tmp_path, future_thing=np.zeros(3))
    assert "future_thing" not in load_replay(extra).arrays
