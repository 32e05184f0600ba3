"""Tournaments (search/tournament.py), batched play (search/evaluate.py), specs (search/loading.py).

Batched play is checked with a stand-in for the rollout that calls the real policies' ``decide`` under
``vmap`` with the per-match parameters, so the gathering of mixed fields into one batched call, the
multi-policy and the side bookkeeping are exercised without compiling a whole match.
"""

from __future__ import annotations

import json
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import search.evaluate as ev
import urwpg_jax  # noqa: F401  (XLA flags before jax)
from search.evaluate import EvalStats, MatchEvaluator, multi_policy, play, slot_inputs
from search.gains import GainSpace, save_tuned
from search.loading import Contestant, gain_space, load_strategy
from search.tournament import run_tournament, schedule
from urwpg_jax.policy import Policy


# ---------------------------------------------------------------------------------------------- stand-ins
def _gear_decide(params, obs, key, state):  # noqa: ANN001, ANN202
    return jnp.full((1, 2), params["gear"], jnp.int32), state + 1


def _const_decide(params, obs, key, state):  # noqa: ANN001, ANN202
    return jnp.full((1, 2), 5, jnp.int32), state


GEAR = Policy(name="gear", decide=_gear_decide, default_params={"gear": jnp.int32(3)})
CONST = Policy(name="const5", decide=_const_decide)


def fake_rollout_scores(mission, policies, params, keys, num_cycles):  # noqa: ANN001, ANN201
    """Goals of a slot = the VCode its policy decides with its per-match params (one call per match)."""
    keys = np.asarray(keys)
    fake_rollout_scores.keys.append(keys)
    out = []
    for pol, pp in zip(policies, params, strict=True):
        d, _ = jax.vmap(lambda p, k, pol=pol: pol.decide(p, None, k, pol.init_state(1)), in_axes=(0, 0))(
            pp, jnp.asarray(keys)
        )
        out.append(np.asarray(d)[:, 0, 0])
    return np.stack(out, axis=1).astype(np.int64)


fake_rollout_scores.keys = []


@pytest.fixture()
def fake_rollout(monkeypatch):  # noqa: ANN001, ANN201
    fake_rollout_scores.keys.clear()
    monkeypatch.setattr(ev, "rollout_scores", fake_rollout_scores)
    return fake_rollout_scores


def _gear(label: str, g: int) -> Contestant:
    return Contestant(label=label, base="gear", policy=GEAR, params={"gear": jnp.int32(g)}, spec=label)


CONST_C = Contestant(label="const", base="const5", policy=CONST, params=(), spec="const")


# ---------------------------------------------------------------------------------------------- batching
def test_slot_inputs__mixed_field_becomes_one_multi_policy() -> None:
    """Two policies in one slot become one multi-policy picking each match's contestant."""
    field = [_gear("g7", 7), CONST_C, _gear("g2", 2)]
    pol, (idx, sub) = slot_inputs(field, np.array([2, 1, 0, 1]))
    assert pol is multi_policy((GEAR, CONST)) and idx.tolist() == [0, 1, 0, 1]
    assert sub[0]["gear"].tolist()[0] == 2 and sub[0]["gear"].tolist()[2] == 7
    single, params = slot_inputs(field, np.array([2, 0, 2]))
    assert single is GEAR and params["gear"].tolist() == [2, 7, 2]


def test_play__mixed_field_in_one_call_with_padding(fake_rollout) -> None:  # noqa: ANN001
    """Each match plays the contestants it names in each slot; chunked calls pad and drop the padding."""
    field = [_gear("g7", 7), CONST_C, _gear("g2", 2)]
    a, b = np.array([0, 1, 2, 1, 0]), np.array([1, 0, 1, 2, 2])
    keys = np.asarray(jax.random.split(jax.random.PRNGKey(0), 5))
    want = [[7, 5], [5, 7], [2, 5], [5, 2], [7, 2]]
    assert play(None, field, a, b, keys, 10).tolist() == want
    assert len(fake_rollout.keys) == 1  # one batched call
    assert play(None, field, a, b, keys, 10, chunk=2).tolist() == want
    assert [k.shape[0] for k in fake_rollout.keys[1:]] == [2, 2, 2]  # the last chunk padded to 2


def test_match_evaluator__common_random_numbers_and_sides(fake_rollout) -> None:  # noqa: ANN001
    """Every candidate plays the same keys in both slots; stats are from the candidate's side."""
    space = GainSpace.from_pytrees({"gear": np.int32(3)}, {"gear": np.int32(0)}, {"gear": np.int32(14)})
    evaluator = MatchEvaluator(None, _gear("cand", 3), space, [CONST_C], num_cycles=10, seed=4)
    st = evaluator(np.array([[1.0], [9.0], [5.0]]), stream=2, num_seeds=3)
    np.testing.assert_allclose(st.goal_diff, [-4.0, 4.0, 0.0])
    np.testing.assert_allclose(st.win_rate, [0.0, 1.0, 0.0])
    np.testing.assert_allclose(st.draw_rate, [0.0, 0.0, 1.0])
    assert st.n_matches == 6
    keys = fake_rollout.keys[0].reshape(3, 1, 3, 2, 2)  # (candidate, opponent, seed, side, key)
    assert (keys == keys[:1]).all() and (keys == keys[:, :, :, :1]).all()  # same for candidates and sides
    assert len({tuple(k) for k in keys[0, 0, :, 0]}) == 3  # distinct seeds
    again = fake_rollout.keys[0]
    evaluator(np.array([[1.0], [9.0], [5.0]]), stream=3, num_seeds=3)
    assert not np.array_equal(fake_rollout.keys[-1], again)  # a new generation draws fresh seeds


# ---------------------------------------------------------------------------------------------- tournaments
def test_schedule__round_robin_league_and_bad_fields() -> None:
    """Round robin meets every pair once; a league pairs only with anchors; bad fields fail."""
    assert schedule(["a", "b", "c"]) == [(0, 1), (0, 2), (1, 2)]
    assert schedule(["a", "b", "c", "d"], anchors=["b"]) == [(0, 1), (1, 2), (1, 3)]
    with pytest.raises(ValueError, match="empty"):
        schedule([])
    with pytest.raises(ValueError, match="only one strategy"):
        schedule(["a"])
    with pytest.raises(ValueError, match="anchor 'z' is not in the field"):
        schedule(["a", "b"], anchors=["z"])


def _strength_play_fn(strength: np.ndarray, seed: int = 0):  # noqa: ANN202
    """Synthetic matches: goals ~ Poisson(strength) with a per-seed common factor (CRN across pairs)."""

    def play_fn(a: np.ndarray, b: np.ndarray, seed_index: np.ndarray) -> np.ndarray:
        rng = np.random.default_rng([seed, a.size])
        common = np.random.default_rng([seed, 1]).uniform(0.5, 1.5, size=seed_index.max() + 1)[seed_index]
        return np.stack([rng.poisson(strength[a] * common), rng.poisson(strength[b] * common)], axis=1)

    return play_fn


def test_run_tournament__cross_table_ratings_and_files(tmp_path) -> None:
    """A round robin of strategies of known strength: consistent table, ratings in true order, files."""
    strength = np.array([0.3, 1.0, 2.5, 0.6])
    labels = ["weak", "mid", "strong", "low"]
    r = run_tournament(labels, _strength_play_fn(strength), seeds=40, bootstrap=50)
    assert r.a.size == 6 * 2 * 40
    for i in range(4):
        for j in range(4):
            if i != j:
                assert r.games[i, j] == 80
                assert r.wdl[i, j].tolist() == r.wdl[j, i][::-1].tolist()
                assert r.goal_diff[i, j] == pytest.approx(-r.goal_diff[j, i])
    # sides swapped: every pair appears once per seed in each slot order
    pairs = {(int(x), int(y), int(s)) for x, y, s in zip(r.a, r.b, r.seed_index, strict=True)}
    assert all((y, x, s) in pairs for x, y, s in pairs)
    assert r.ratings.order() == ["strong", "mid", "low", "weak"]
    r.save(str(tmp_path))
    for name in ("tournament.json", "matches.csv", "crosstable.csv", "report.txt", "heatmap.png"):
        assert os.path.getsize(tmp_path / name) > 0
    doc = json.loads((tmp_path / "tournament.json").read_text())
    assert doc["labels"] == labels and doc["crosstable"]["games"][0][1] == 80
    assert [x["label"] for x in doc["ratings"]["ratings"]] == labels
    assert doc["crosstable"]["goal_diff_per_game"][0][0] is None  # no self-play


def test_run_tournament__duplicate_labels_made_unique_and_bad_seeds() -> None:
    """Two entries with one label get distinct names; zero seeds is refused."""
    r = run_tournament(["x", "x"], _strength_play_fn(np.array([1.0, 1.0])), seeds=4, bootstrap=0)
    assert r.labels == ("x", "x#2")
    with pytest.raises(ValueError, match="seeds = 0"):
        run_tournament(["a", "b"], _strength_play_fn(np.array([1.0, 1.0])), seeds=0)


# ---------------------------------------------------------------------------------------------- specs
def test_load_strategy__names_aliases_and_unknown() -> None:
    """Names and the demo/parametric aliases resolve; an unknown name lists the known strategies."""
    assert load_strategy("demo", fish_per_team=3).base == "demo_3v3"
    assert load_strategy("parametric").base == "striker"
    lab = load_strategy("champ=striker")
    assert lab.label == "champ" and lab.base == "striker"
    with pytest.raises(ValueError, match=r"unknown strategy 'nosuch'; known strategies: .*striker"):
        load_strategy("nosuch")
    with pytest.raises(ValueError, match="empty"):
        load_strategy("  ")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_strategy("runs/missing/mean.json")


def test_load_strategy__tuned_file_loads_back_as_strategy(tmp_path) -> None:
    """Gains written by the tuner load back as the base strategy's policy with exactly those gains."""
    space = gain_space("striker")
    x = space.default.copy()
    free = np.flatnonzero(space.free)[:2]
    x[free] = space.lower[free] + 0.25 * (space.upper[free] - space.lower[free])
    save_tuned(tmp_path / "mean.json", "striker", space, x)
    c = load_strategy(str(tmp_path / "mean.json"))
    assert c.base == "striker" and c.policy is load_strategy("striker").policy
    np.testing.assert_allclose(space.from_params(c.params), x.astype(np.float32), rtol=1e-6)
    c2 = load_strategy(f"tuned=striker@{tmp_path / 'mean.json'}")
    assert c2.label == "tuned"
    bad = json.loads((tmp_path / "mean.json").read_text())
    bad["gains"].pop(space.names[0])
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    with pytest.raises(ValueError, match="missing"):
        load_strategy(str(tmp_path / "bad.json"))
    (tmp_path / "junk.json").write_text("{}")
    with pytest.raises(ValueError, match="format"):
        load_strategy(str(tmp_path / "junk.json"))


def test_eval_stats__from_goals() -> None:
    """Goal difference, its standard error and W/D/L rates from per-match goals."""
    st = EvalStats.from_goals(np.array([[2, 0, 1, 1]]), np.array([[0, 1, 1, 0]]))
    assert st.goal_diff[0] == pytest.approx(0.5)
    assert st.goal_diff_se[0] == pytest.approx(np.std([2, -1, 0, 1], ddof=1) / 2)
    assert (st.win_rate[0], st.draw_rate[0], st.loss_rate[0]) == (0.5, 0.25, 0.25)


def test_water_polo_progress__ball_advance_follows_the_side_each_slot_attacks() -> None:
    """Ball advance: +x over half the pool for the LEFT slot, flipped after the half-court exchange."""
    import jax
    import jax.numpy as jnp

    import urwpg_jax

    m = urwpg_jax.make("match3v3")
    s = m.init(jax.random.key(0))

    def at(x: float, exchanged: bool):  # noqa: ANN202
        return s.replace(balls=s.balls.replace(pos=s.balls.pos.at[0, 0].set(x)), exchanged=jnp.asarray(exchanged))

    assert np.asarray(m.progress(at(750.0, False))).tolist() == [0.5, -0.5]
    assert np.asarray(m.progress(at(-1500.0, True))).tolist() == [1.0, -1.0]  # slot 0 now attacks -x


def test_rollout_scores__progress_is_the_mean_over_the_cycles() -> None:
    """rollout(progress=True) averages Mission.progress over the T states after each cycle, per slot."""
    import jax

    import urwpg_jax
    from urwpg_jax import engine
    from urwpg_jax.policy import constant_policy
    from urwpg_jax.rollout import rollout

    m = urwpg_jax.make("match1v1", noise=False, total_seconds=2, collide=engine.no_collisions)
    pol = constant_policy(14, 7)
    keys = jax.random.split(jax.random.key(0), 2)
    res = rollout(m, (pol, pol), keys=keys, num_cycles=24, record=True, progress=True)
    rows = jax.tree_util.tree_map(lambda a: a[:, 1:], res.trajectory)  # the states after cycles 1..T
    per = jax.vmap(jax.vmap(m.progress))(rows)  # (B, T, 2)
    np.testing.assert_allclose(np.asarray(res.progress), np.asarray(per).mean(axis=1), rtol=1e-6)
    out = ev.rollout_scores(m, (pol, pol), ((), ()), keys, 24, ball_advance=True)
    assert out.shape == (2, 4)


def test_loss_from_stats__shaping_breaks_goal_ties_only() -> None:
    """With shaping, ball advance orders candidates of equal goal difference; a goal outweighs it."""
    from search.tune import loss_from_stats, loss_name

    st = EvalStats.from_goals(
        np.array([[0], [0], [1]]), np.array([[0], [0], [0]]), advance=np.array([[0.9], [-0.2], [-1.0]])
    )
    loss = loss_from_stats(st, shaping=0.1)
    np.testing.assert_allclose(loss, [-0.09, 0.02, -0.9])
    assert np.argsort(loss).tolist() == [2, 0, 1]
    assert (
        loss_name(0.1) == "loss_minus_goal_diff_and_0.1_ball_advance"
        and loss_name() == "loss_minus_goal_diff"
    )


def test_load_strategy__python_file_with_a_batch_policy(tmp_path):
    """A .py strategy file that defines a module-level batch `policy` loads as a contestant."""
    from search.loading import load_strategy

    f = tmp_path / "cruise.py"
    f.write_text("from urwpg_jax.policy import constant_policy\npolicy = constant_policy(9, 7, name='cruise')\n")
    c = load_strategy(str(f))
    assert c.label == "cruise" and c.policy.name == "cruise"


def test_load_strategy__istrategy_only_file_says_where_it_runs(tmp_path):
    """A file holding only an IStrategy class is refused for batched play, naming play/compat instead."""
    import pytest as _pytest

    from search.loading import load_strategy

    f = tmp_path / "mine.py"
    f.write_text("class Strategy:\n    def GetTeamName(self):\n        return 'x'\n"
                 "    def GetDecision(self, mission, teamId):\n        return []\n")
    with _pytest.raises(ValueError, match="urwpg play / compat"):
        load_strategy(str(f))


def test_record_matches__chosen_matches_replayed_with_their_keys_and_sides() -> None:
    """record_matches plays rows k of matches.csv again, recorded: slot 0 is result.a[k] (its gear shows in
    the recording), the tournament's score is reproduced, and an index outside the table is refused."""
    from search.tournament import record_matches, simulator_play_fn
    from urwpg_jax.engine import no_collisions

    mission = urwpg_jax.make("match1v1", total_seconds=2, collide=no_collisions)  # no collision pass: cheap
    field = [_gear("slow", 3), _gear("fast", 9)]
    play_fn = simulator_play_fn(mission, field, 2, mission.total_cycles, seed=5, progress=False)
    result = run_tournament(["slow", "fast"], play_fn, 2, bootstrap=0, settings={"seed": 5})
    reps = record_matches(mission, field, result, [1, 2], seed=5, num_cycles=mission.total_cycles)
    assert [r.header["extra"]["tournament_match"] for r in reps] == [1, 2]
    assert reps[0].strategies == ["slow", "fast"] and reps[1].strategies == ["fast", "slow"]
    assert reps[0].fish_target[5, 0, 0] == 3 and reps[1].fish_target[5, 0, 0] == 9  # who plays slot 0
    assert [r.header["extra"]["seed_index"] for r in reps] == [1, 0] and reps[0].cycles == 20
    with pytest.raises(ValueError, match=r"match 8 does not exist; matches are 0\.\.3"):
        record_matches(mission, field, result, [8], seed=5)


def test_tournament_cli__html_match_out_of_range_refused_before_playing(tmp_path, capsys) -> None:
    """`urwpg tournament ... --html-match K` with K past the schedule is refused at once, naming the range."""
    from urwpg_jax.cli import main

    rc = main(["tournament", "demo", "parametric", "--seeds", "2", "--html-match", "12",
               "--out", str(tmp_path)])
    assert rc != 0 and not os.listdir(tmp_path)
    assert "--html-match 12 does not exist; this tournament plays matches 0..3" in capsys.readouterr().err
