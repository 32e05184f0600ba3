"""The fourteen missions of the original's menu, by every name (issue #13's table; water polo from spec 6.1).

The expected names, team and fish counts and ball counts are the original's (``Match/*.cs``, the server's
mission menu), written here from the spec, not read from the registry under test.
"""

from __future__ import annotations

import urwpg_jax  # noqa: F401  (XLA flags before jax)

import pytest

from urwpg_jax import missions

# registry name, the original's class, menu name, teams, fish per team, balls
MENU = [
    ("match1v1", "Match1V1", "水球1VS1", 2, 1, 1),
    ("match3v3", "Match3V3", "水球3VS3", 2, 3, 1),
    ("match5v5", "Match5V5", "水球5VS5", 2, 5, 1),
    ("ball_race", "NewMatch2V2BallRace", "抢球大作战", 2, 2, 9),
    ("rainbow_ball_race", "TheNewMatch2V2BallRace", "抢球博弈", 2, 2, 9),
    ("survival", "MatchTransfer", "生存挑战", 2, 4, 0),
    ("rescue", "MatchRescue", "急速救援", 2, 2, 2),
    ("obstacle_race", "MatchObstacleRacing", "障碍越野", 1, 1, 2),
    ("ball_moving", "Match1V1Moving", "水中搬运", 1, 2, 6),
    ("snooker", "MatchSnooker", "水球斯诺克", 1, 1, 10),
    ("channel_push", "TwoFishPushBallViaChannel", "协作过孔", 1, 2, 1),
    ("synchronised_swimming", "MatchSynchronisedSwimming", "花样游泳", 1, 10, 0),
    ("relay", "SpeedRelayWithBallIn12Meter", "带球接力", 1, 2, 1),
    ("obstacle_dribble", "SingleFishPushBallAvoidObstacles", "带球避障", 1, 1, 1),
]


def test_names__all_fourteen_in_menu_order():
    """names() lists the fourteen missions, water polo first, in the original's menu order."""
    assert missions.names() == [row[0] for row in MENU]


@pytest.mark.parametrize(("name", "cls", "menu", "teams", "fish", "balls"), MENU, ids=[r[0] for r in MENU])
def test_make__every_name_gives_the_same_mission(name, cls, menu, teams, fish, balls):
    """make() takes the registry name, the class name, the menu name and the versioned alias; the mission has
    the original's teams, fish and balls."""
    built = [urwpg_jax.make(n) for n in (name, cls, menu, f"{name}-v0")]
    assert {type(m) for m in built} == {type(built[0])}
    assert {m.name for m in built} == {name}
    m = built[0]
    assert (m.num_teams, m.fish_per_team, m.num_balls) == (teams, fish, balls)
    i = missions.info(menu)
    assert (i.name, i.class_name, i.menu_name) == (name, cls, menu)


def test_unknown_name__lists_every_mission_with_its_names():
    """An unknown name is refused with every mission's three names, so the user can pick one."""
    with pytest.raises(ValueError) as err:
        urwpg_jax.make("水球7VS7")
    for name, cls, menu, *_ in MENU:
        assert f"{name} ({cls}, {menu})" in str(err.value)
