"""The tuned striker gains shipped in strategies/tuned/ load as strategies, inside the search bounds."""

from __future__ import annotations

import pathlib

import urwpg_jax  # noqa: F401  (XLA flags before jax)

import jax
import numpy as np
import pytest

from search.loading import load_strategy
from strategies import striker as S

TUNED = pathlib.Path(__file__).resolve().parents[1] / "strategies" / "tuned"


@pytest.mark.parametrize("name", ["striker_v3.json", "striker_v4.json", "striker_v6.json"])
def test_shipped_tuned_gains_load_within_bounds(name: str) -> None:
    c = load_strategy(str(TUNED / name))
    assert c.base == "striker"
    lo, hi = S.bounds()
    for got, a, b in zip(jax.tree.leaves(c.params), jax.tree.leaves(lo), jax.tree.leaves(hi)):
        assert float(a) <= float(got) <= float(b)
    # a search result, not the defaults again
    moved = [abs(float(g) - float(d)) for g, d in zip(jax.tree.leaves(c.params), jax.tree.leaves(S.default_gains()))]
    assert np.count_nonzero(np.asarray(moved) > 1e-3) > 10


TRAINED = TUNED.parent / "trained"


@pytest.mark.parametrize(("name", "mission"), [("mlp_pose_match3v3.npz", "match3v3"),
                                               ("mlp_pose_ball_moving.npz", "ball_moving"),
                                               ("mlp_pose_rainbow_ball_race.npz", "rainbow_ball_race")])
def test_shipped_trained_policies_load_for_their_mission_and_refuse_another(name: str, mission: str) -> None:
    from urwpg_jax.missions import make

    c = load_strategy(str(TRAINED / name), mission=make(mission))
    assert c.base == "mlp-pose"
    assert all(np.all(np.isfinite(np.asarray(a))) for a in jax.tree.leaves(c.params))
    other = "match1v1" if mission != "match1v1" else "match3v3"
    with pytest.raises(ValueError, match="mission|features"):
        load_strategy(str(TRAINED / name), mission=make(other))
