"""relay_runner (带球接力's parametric baseline) in whole matches with noise on.

Measured (strategies/relay_runner.py, 10-minute matches, pose and observation noise on, keys
``jax.random.split(jax.random.key(0), 16)``, 2-core Intel Xeon VM): 14 of 16 matches finish trip 1 (in
296-489 s, median 363 s; 346-549 s, median 403 s, before the channel's coarse turn gear; 5 of 16 before the
start-corner kick went along the block's face), none a second trip in the time left, no foul. Trip 2 gets the
ball out of the right pocket (x > 750) in 13-72 s after trip 1, median 20 s, since fish 1 waits inside that
pocket (37 s, 18-97 s and one match never, when it waited outside at (1250, 200)). The thresholds below leave
margin under that; they check that the baseline gets the ball out of its start corner and scores from kick-off
in most noisy matches, and that trip 2 starts promptly, not that it finishes the relay (it does not yet).
"""

from __future__ import annotations

import jax
import numpy as np
import pytest

import strategies
import urwpg_jax
from urwpg_jax.rollout import rollout

SEEDS = 16


@pytest.fixture(scope="module")
def noisy_matches():
    """(mission, result with the trajectory) of 16 noisy 10-minute matches, keys of jax.random.key(0)."""
    m = urwpg_jax.make("relay", noise=True, total_seconds=600)
    keys = jax.random.split(jax.random.key(0), SEEDS)
    res = rollout(m, (strategies.get("relay_runner", mission=m),), keys=keys, num_cycles=m.total_cycles,
                  record=True)
    return m, res


@pytest.mark.slow
def test_relay_runner_finishes_trip_one_with_noise(noisy_matches):
    """From kick-off (the ball in the corner between the centre block and the upper channel wall), at least 10
    of 16 noisy 10-minute matches finish trip 1 (measured 14; 5 with the former corner kick), their median
    trip-1 time at most 400 s (measured 363 s; 403 s with the former fine turn gear along the channel), with
    at most 3 fouls in all (measured 0)."""
    m, res = noisy_matches
    trips = np.asarray(res.final.rules.trips)
    fouls = np.asarray(res.final.rules.fouls)
    assert int((trips >= 1).sum()) >= 10, trips.tolist()
    rem = np.asarray(res.final.rules.trip_remaining)[:, 0]  # RemainingCycles when trip 1 ended
    secs = (m.total_cycles - rem[trips >= 1]) * m.params.ms_per_cycle / 1000
    assert float(np.median(secs)) <= 400.0, np.round(secs).tolist()
    assert int(fouls.sum()) <= 3, fouls.tolist()
    np.testing.assert_array_equal(np.asarray(res.scores[:, 0]), trips)  # a trip is a point


@pytest.mark.slow
def test_relay_runner_trip_two_leaves_the_right_pocket_promptly(noisy_matches):
    """After trip 1 (the ball just inside the right zone) fish 1, waiting inside the right pocket, gets the
    ball out of it (x > 750, towards the lower channel) in all but at most one match that finished trip 1
    (measured: 14 of 14; 13 of 14 when it waited outside the pocket), in a median of at most 28 s (measured
    20 s; 37 s when it waited outside and went round the ball, towards the upper channel)."""
    m, res = noisy_matches
    trips_t = np.asarray(res.trajectory.rules.trips)  # (B, T+1)
    ball_x = np.asarray(res.trajectory.balls.pos[:, :, 0, 0])
    waits = []
    for i in np.flatnonzero(trips_t[:, -1] >= 1):
        t1 = int(np.argmax(trips_t[i] >= 1))  # the first state with trip 1 done
        out = ball_x[i, t1:] > 750.0
        waits.append(int(np.argmax(out)) * m.params.ms_per_cycle / 1000 if out.any() else np.inf)
    assert len(waits) >= 10, waits
    assert int(np.isinf(waits).sum()) <= 1, waits
    assert float(np.median(waits)) <= 28.0, waits
