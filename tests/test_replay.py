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
