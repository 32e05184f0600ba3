"""Every mission's scene (what the GIF renderer, replays and the browser viewer draw) describes its objects.

For each of the fourteen missions: the scene passes the replay format's checker, holds one ball per ball of
the mission with its radius, every rectangular and round obstacle at the collision pass's own vertices and
centres, one team entry per strategy slot; and the matplotlib renderer draws it.
"""

from __future__ import annotations

import urwpg_jax  # noqa: F401  (XLA flags before jax)

import numpy as np
import pytest

from urwpg_jax import missions
from urwpg_jax.scene import check_scene


@pytest.mark.parametrize("name", missions.names())
def test_scene__balls_obstacles_and_teams_of_the_mission(name):
    m = urwpg_jax.make(name)
    sc = check_scene(m.scene(), m.num_teams, m.num_balls, where=f"{name}.scene")
    assert [b["radius"] for b in sc["balls"]] == [float(r) for r in m.ball_radii]
    assert len(sc["teams"]) == m.num_teams
    obst = m.obstacles
    n_rect = 0 if obst is None else obst.rect.shape[0]
    n_round = 0 if obst is None else obst.round_center.shape[0]
    assert len(sc["rect_obstacles"]) == n_rect and len(sc["round_obstacles"]) == n_round
    for k in range(n_rect):
        np.testing.assert_allclose(np.asarray(sc["rect_obstacles"][k]["vertices"]), np.asarray(obst.rect[k]),
                                   atol=1e-3, err_msg=f"{name} rectangle {k}")
    for k in range(n_round):
        assert sc["round_obstacles"][k]["center"] == pytest.approx(np.asarray(obst.round_center[k]).tolist())
        assert sc["round_obstacles"][k]["radius"] == float(obst.round_radius[k])


@pytest.mark.parametrize("name", ["rainbow_ball_race", "obstacle_race", "channel_push", "ball_moving"])
def test_render__draws_the_scene(name):
    """The GIF renderer's static layer draws the mission's zones, channels and obstacles (patches added)."""
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from urwpg_jax.render import draw_field

    m = urwpg_jax.make(name)
    sc = check_scene(m.scene(), m.num_teams, m.num_balls)
    fig, ax = plt.subplots()
    try:
        draw_field(ax, m.params, scene=sc)
        objects = len(sc["rect_obstacles"]) + len(sc["round_obstacles"]) + len(sc["channels"]) + len(sc["zones"])
        assert objects > 0 and len(ax.patches) >= objects
    finally:
        plt.close(fig)
