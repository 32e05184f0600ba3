"""Backends (search/backend.py): the hook where batched chunks are dispatched, without a cluster.

The chunks a backend receives and the results it hands back are checked with the stand-in rollout of
test_tournament.py (real policies' ``decide`` under ``vmap``, no whole-match compile). The Ray backend itself
is tested on a local cluster in test_cluster.py.
"""

from __future__ import annotations

import json
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import search.evaluate as ev
import urwpg_jax  # noqa: F401  (XLA flags before jax)
from search.backend import LocalBackend, make_backend
from search.evaluate import play, run_chunks
from search.loading import Contestant
from search.solo import play_solo
from urwpg_jax.policy import Policy

GEAR = Policy(name="gear", decide=lambda p, obs, key, st: (jnp.full((1, 2), p["gear"], jnp.int32), st),
              default_params={"gear": jnp.int32(3)})


def _gear(label: str, g: int) -> Contestant:
    return Contestant(label=label, base="gear", policy=GEAR, params={"gear": jnp.int32(g)}, spec=label)


def _goals_are_gears(mission, policies, params, keys, num_cycles):  # noqa: ANN001, ANN202
    """Stand-in rollout: a slot's goals are the VCode its policy decides with each match's params."""
    keys = jnp.asarray(keys)
    cols = [np.asarray(jax.vmap(lambda p, k, pol=pol: pol.decide(p, None, k, 0)[0])(pp, keys))[:, 0, 0]
            for pol, pp in zip(policies, params, strict=True)]
    return np.stack(cols, axis=1).astype(np.int64)


@pytest.fixture()
def fake_rollout(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(ev, "rollout_scores", _goals_are_gears)


class Recorder:
    """A backend that plays the chunks here, like the local one, and records what it was handed."""

    name = "recorder"

    def __init__(self, share: int | None = None) -> None:
        self.share, self.calls, self.asked = share, [], []

    def default_chunk(self, n: int) -> int | None:
        self.asked.append(n)
        return self.share

    def run_chunks(self, mission, contestants, chunks, num_cycles, ball_advance=False, progress=None):  # noqa: ANN001, ANN201
        self.calls.append([(tuple(s.tolist() for s in slots), size) for slots, _, size in chunks])
        return run_chunks(mission, contestants, chunks, num_cycles, ball_advance, progress)

    def describe(self) -> dict:
        return {"backend": self.name}

    def close(self) -> None:
        pass

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        pass


FIELD = [_gear("g7", 7), _gear("g5", 5), _gear("g2", 2)]
A, B = np.array([0, 1, 2, 1, 0]), np.array([1, 0, 1, 2, 2])
KEYS = np.asarray(jax.random.split(jax.random.PRNGKey(0), 5))


def test_play__backend_gets_the_chunks_and_its_results_are_the_local_ones(fake_rollout) -> None:  # noqa: ANN001
    """A backend receives every chunk (slots padded to one batch size) and play() returns what it returns."""
    here = play(None, FIELD, A, B, KEYS, 10, chunk=2)
    rec = Recorder()
    seen = []
    got = play(None, FIELD, A, B, KEYS, 10, chunk=2, backend=rec, progress=seen.append)
    assert got.tolist() == here.tolist()
    assert rec.calls == [[(([0, 1], [1, 0]), 2), (([2, 1], [1, 2]), 2), (([0, 0], [2, 2]), 1)]]  # last padded
    assert seen == [2, 2, 1] and rec.asked == []  # the caller's chunk wins
    assert play(None, FIELD, A, B, KEYS, 10, chunk=2, backend=LocalBackend()).tolist() == here.tolist()


def test_play__without_a_chunk_the_backend_cuts_the_matches(fake_rollout) -> None:  # noqa: ANN001
    rec = Recorder(share=3)
    out = play(None, FIELD, A, B, KEYS, 10, backend=rec)
    assert rec.asked == [5] and [size for _, size in rec.calls[0]] == [3, 2]
    assert out.tolist() == play(None, FIELD, A, B, KEYS, 10).tolist()
    assert len(LocalBackend().run_chunks(None, FIELD, [((A, B), KEYS, 5)], 10)) == 1
    assert LocalBackend().default_chunk(5) is None  # local: everything in one call, as without a backend


def test_local_backend__rollout_calls_in_order(fake_rollout) -> None:  # noqa: ANN001
    """run_rollouts (an ES trainer's own batches): each call's rollout_scores, in order, progress by size."""
    calls = [((GEAR, GEAR), ({"gear": np.array([1, 2])}, {"gear": np.array([3, 4])}), KEYS[:2], 2),
             ((GEAR, GEAR), ({"gear": np.array([5, 6])}, {"gear": np.array([7, 8])}), KEYS[2:4], 1)]
    seen = []
    out = LocalBackend().run_rollouts(None, calls, 10, progress=seen.append)
    assert [o.tolist() for o in out] == [[[1, 3], [2, 4]], [[5, 7], [6, 8]]] and seen == [2, 1]


def test_play_solo__backend_gets_one_slot_per_chunk(fake_rollout) -> None:  # noqa: ANN001
    class Solo:
        num_teams = 1

    rec = Recorder(share=2)
    idx = np.array([0, 2, 1])
    out = play_solo(Solo(), FIELD, idx, KEYS[:3], 10, backend=rec)
    assert rec.calls == [[(([0, 2],), 2), (([1, 1],), 1)]]
    np.testing.assert_array_equal(out, play_solo(Solo(), FIELD, idx, KEYS[:3], 10))
    np.testing.assert_array_equal(out, [7, 2, 5])


def test_make_backend__names_and_the_install_hint(monkeypatch: pytest.MonkeyPatch) -> None:
    assert isinstance(make_backend("local"), LocalBackend)
    with pytest.raises(ValueError, match="local, ray"):
        make_backend("dask")
    with pytest.raises(ValueError, match="--backend ray only"):
        make_backend("local", address="auto")
    monkeypatch.setitem(sys.modules, "ray", None)  # as if Ray were not installed
    monkeypatch.setitem(sys.modules, "search.ray_backend", None)
    with pytest.raises(ValueError, match=r"pip install 'urwpg-jax\[cluster\]'"):
        make_backend("ray")


def test_cli__backend_options_and_their_errors(capsys, monkeypatch, tmp_path) -> None:  # noqa: ANN001
    from urwpg_jax.cli import build_parser, main

    for cmd in (["tune", "--out", "x"], ["tournament", "demo", "demo", "--out", "x"]):
        args = build_parser().parse_args([*cmd, "--backend", "ray", "--address", "10.0.0.1:6379",
                                          "--workers", "3"])
        assert (args.backend, args.address, args.workers) == ("ray", "10.0.0.1:6379", 3)
        assert build_parser().parse_args(cmd).backend == "local"
    assert main(["tournament", "demo", "demo", "--out", str(tmp_path), "--address", "auto"]) == 2
    assert "--backend ray only" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "ray", None)
    monkeypatch.setitem(sys.modules, "search.ray_backend", None)
    assert main(["tune", "--out", str(tmp_path), "--backend", "ray"]) == 2
    assert "urwpg-jax[cluster]" in capsys.readouterr().err


def test_tournament_cli__plays_its_matches_on_the_backend(monkeypatch, tmp_path) -> None:  # noqa: ANN001
    """`urwpg tournament --backend X` hands every match to the backend, cut by its default_chunk."""
    import search.backend

    class Scripted(Recorder):
        def run_chunks(self, mission, contestants, chunks, num_cycles, ball_advance=False, progress=None):  # noqa: ANN001, ANN201
            self.calls.append([(tuple(s.tolist() for s in slots), size) for slots, _, size in chunks])
            return [np.stack([s[0] == 0, s[1] == 0], axis=1).astype(np.int64) for s, _, _ in chunks]  # 0 wins

    rec = Scripted(share=4)
    monkeypatch.setattr(search.backend, "make_backend", lambda *a, **k: rec)
    from urwpg_jax.cli import main

    out = tmp_path / "tour"
    assert main(["tournament", "striker", "demo", "--mission", "match1v1", "--seconds", "2", "--seeds", "3",
                 "--bootstrap", "0", "--no-progress", "--no-plots", "--out", str(out)]) == 0
    assert rec.asked == [6] and [size for _, size in rec.calls[0]] == [4, 2]
    doc = json.loads((out / "tournament.json").read_text())
    assert doc["crosstable"]["wins"][0][1] == 6 and doc["matches"] == 6  # striker (index 0) won every match
