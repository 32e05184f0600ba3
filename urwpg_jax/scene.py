"""What a viewer draws of a mission besides the moving fish: the replay header's ``scene`` entry.

A scene is a JSON dict (all lengths in mm, pool coordinates: origin at the centre, +X right, +Z down)::

    {"field": {"length_x": 3000, "length_z": 2000, "goal_blocks": [[[x, z] x4] x4] or [],
               # optional markings (water polo): "goal_depth", "goal_width", "center_circle_radius"},
     "balls": [{"radius": 58, "color": "#ff7ab6"}, ...],                 # one per ball, in ball order
     "rect_obstacles": [{"vertices": [[x, z] x4], "color": "#8a6f4e", "name": "..."}],
     "round_obstacles": [{"center": [x, z], "radius": 80, "color": "#8a6f4e"}],
     "channels": [{"vertices": [[x, z] x4], "color": "#..."}],
     "zones": [{"kind": "circle", "center": [x, z], "radius": r, "label": "...", "color": "#..."},
               {"kind": "polygon", "vertices": [[x, z], ...], "label": "...", "color": "#..."}],
     "teams": [{"color": "#e0262b", "name": "..."}, ...]}                 # one per strategy slot

A mission may provide it (``mission.scene()`` returning this dict); :func:`scene_of` falls back to one derived
from the mission's ``params`` (field, goal blocks, forbidden zones and goal mouths as zones) and
``obstacles``. Zones are drawn only; they take no part in the physics. :func:`check_scene` validates one.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .validate import InvalidInputError

SLOT_COLOURS: tuple[str, ...] = (
    "#e0262b",
    "#f5d000",
    "#2a7de1",
    "#2eb84b",
    "#a04cc9",
    "#ff8c1a",
    "#888888",
    "#00b3b3",
)
BALL_COLOUR = "#ff7ab6"
OBSTACLE_COLOUR = "#8a6f4e"
FORBIDDEN_ZONE_COLOUR = "#f6c7c7"
GOAL_MOUTH_COLOUR = "#ffffff"
_HEX = re.compile(r"^#[0-9a-fA-F]{6}$")


class SceneError(InvalidInputError):
    """A scene dict that a viewer cannot draw (names the entry, what was found and what is allowed)."""


def has_goals(params: Any) -> bool:
    """Missions without goals put the blocks off the field (pixel 5000, spec 4): draw no goals then."""
    blocks = params.field.goal_blocks_array()
    fld = params.field
    return bool(
        np.all(np.abs(blocks[..., 0]) <= fld.length_x / 2 + 1)
        and np.all(np.abs(blocks[..., 1]) <= fld.length_z / 2 + 1)
    )


def _pts(a: Any) -> list[list[float]]:
    return [[float(x), float(z)] for x, z in np.asarray(a, np.float64).reshape(-1, 2)]


def obstacles_scene(obstacles: Any) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(rect_obstacles, round_obstacles) entries from an obstacles object or dict with ``rect`` (K, 4, 2),
    ``round_center`` (L, 2) and ``round_radius`` (L,) [mm] (the form ``Mission.obstacles`` and replay
    version 1 use)."""
    if obstacles is None:
        return [], []
    get = obstacles.get if isinstance(obstacles, Mapping) else (lambda k: getattr(obstacles, k, None))
    rects, rounds = [], []
    rect = get("rect")
    if rect is not None:
        for k, verts in enumerate(np.asarray(rect, np.float64).reshape(-1, 4, 2)):
            rects.append({"vertices": _pts(verts), "color": OBSTACLE_COLOUR, "name": f"obstacle {k}"})
    centres, radii = get("round_center"), get("round_radius")
    if centres is not None and radii is not None:
        c = np.asarray(centres, np.float64).reshape(-1, 2)
        r = np.broadcast_to(np.asarray(radii, np.float64).reshape(-1), (len(c),))
        for k in range(len(c)):
            rounds.append({"center": [float(c[k, 0]), float(c[k, 1])], "radius": float(r[k]),
                           "color": OBSTACLE_COLOUR, "name": f"round obstacle {k}"})
    return rects, rounds


def fallback_scene(params: Any, num_slots: int, num_balls: int, obstacles: Any = None,
                   team_names: Sequence[str] | None = None) -> dict[str, Any]:
    """The scene of a water-polo style mission from its ``Params`` (and obstacles), for missions without
    ``scene()`` and for version-1 replays.

    Args:
      params: :class:`~urwpg_jax.params.Params` (its ``field`` and ``ball_radius``).
      num_slots, num_balls: teams and balls recorded. obstacles: see :func:`obstacles_scene`.
      team_names: one per slot (default "slot 0", ...).
    """
    fld = params.field
    goals = has_goals(params)
    field: dict[str, Any] = {
        "length_x": float(fld.length_x),
        "length_z": float(fld.length_z),
        "goal_blocks": [_pts(b) for b in fld.goal_blocks_array()] if goals else [],
    }
    zones: list[dict[str, Any]] = []
    if goals:
        field.update(goal_depth=float(fld.goal_depth), goal_width=float(fld.goal_width),
                     center_circle_radius=float(fld.center_circle_radius))
        lx, d, gw = fld.length_x / 2, fld.goal_depth, fld.goal_width / 2
        fzx, fzz = fld.forbidden_zone_x, fld.forbidden_zone_z / 2
        for sgn, side in ((-1, "left"), (1, "right")):
            x0 = sgn * (lx - d)  # goal line; the forbidden zone reaches fzx towards the centre (spec 4)
            x1 = x0 - sgn * fzx
            zones.append({"kind": "polygon", "vertices": _pts([[x0, -fzz], [x1, -fzz], [x1, fzz], [x0, fzz]]),
                          "label": f"{side} forbidden zone", "color": FORBIDDEN_ZONE_COLOUR})
            zones.append({"kind": "polygon",
                          "vertices": _pts([[sgn * lx, -gw], [x0, -gw], [x0, gw], [sgn * lx, gw]]),
                          "label": f"{side} goal", "color": GOAL_MOUTH_COLOUR})
    rects, rounds = obstacles_scene(obstacles)
    names = list(team_names) if team_names is not None else [f"slot {s}" for s in range(num_slots)]
    return {
        "field": field,
        "balls": [{"radius": float(params.ball_radius), "color": BALL_COLOUR} for _ in range(num_balls)],
        "rect_obstacles": rects,
        "round_obstacles": rounds,
        "channels": [],
        "zones": zones,
        "teams": [{"color": SLOT_COLOURS[s % len(SLOT_COLOURS)], "name": str(names[s])}
                  for s in range(num_slots)],
    }


def scene_of(mission: Any, params: Any, num_slots: int, num_balls: int,
             team_names: Sequence[str] | None = None) -> dict[str, Any]:
    """The mission's own ``scene()`` when it has one, else :func:`fallback_scene`; team names given here
    replace the mission's (they are the strategies' ``GetTeamName``), and the result is checked."""
    own = getattr(mission, "scene", None)
    if callable(own):
        scene = dict(own())
        teams = [dict(t) for t in scene.get("teams", [])]
        if team_names is not None and len(teams) == len(team_names):
            for t, name in zip(teams, team_names, strict=True):
                t["name"] = str(name)
            scene["teams"] = teams
    else:
        scene = fallback_scene(params, num_slots, num_balls, getattr(mission, "obstacles", None), team_names)
    return check_scene(scene, num_slots, num_balls)


# -------------------------------------------------------------------------------------------- validation
def _err(where: str, msg: str) -> SceneError:
    return SceneError(f"{where}: {msg}")


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and bool(np.isfinite(v))


def _check_points(val: Any, where: str, n: int | None = None, min_n: int = 3) -> list[list[float]]:
    ok = isinstance(val, list) and all(
        isinstance(p, (list, tuple)) and len(p) == 2 and all(_finite(c) for c in p) for p in val
    )
    if not ok or (n is not None and len(val) != n) or len(val) < min_n:
        want = f"{n}" if n is not None else f">= {min_n}"
        raise _err(where, f"expected a list of {want} [x, z] points in mm, got {str(val)[:80]}")
    return [[float(x), float(z)] for x, z in val]


def _check_colour(item: Mapping[str, Any], where: str, default: str) -> str:
    c = item.get("color", default)
    if not (isinstance(c, str) and _HEX.match(c)):
        raise _err(where + ".color", f"{c!r} is not a colour '#rrggbb'")
    return c


def _check_list(scene: Mapping[str, Any], key: str, where: str) -> list[Any]:
    val = scene.get(key, [])
    if not isinstance(val, list) or not all(isinstance(v, Mapping) for v in val):
        raise _err(f"{where}.{key}", f"expected a list of objects, got {type(val).__name__}")
    return val


def check_scene(scene: Any, num_slots: int, num_balls: int, where: str = "scene") -> dict[str, Any]:
    """Validate a scene dict against the replay's sizes; return a normalised copy (floats, colours filled).

    Raises:
      SceneError: naming the entry, the value found and what is allowed.
    """
    if not isinstance(scene, Mapping):
        raise _err(where, f"expected an object, got {type(scene).__name__}")
    fld = scene.get("field")
    if not isinstance(fld, Mapping):
        raise _err(where + ".field", "missing; expected {'length_x', 'length_z', 'goal_blocks'}")
    out_field: dict[str, Any] = {}
    for k in ("length_x", "length_z"):
        v = fld.get(k)
        if not (_finite(v) and 0 < v <= 1e6):
            raise _err(f"{where}.field.{k}", f"{v!r} must be a length in mm in (0, 1e6]")
        out_field[k] = float(v)
    blocks = fld.get("goal_blocks", [])
    if not isinstance(blocks, list) or len(blocks) not in (0, 4):
        raise _err(where + ".field.goal_blocks",
                   f"expected [] or 4 blocks of 4 [x, z] points, got {str(blocks)[:80]}")
    out_field["goal_blocks"] = [_check_points(b, f"{where}.field.goal_blocks[{i}]", 4) for i, b in
                                enumerate(blocks)]
    for k in ("goal_depth", "goal_width", "center_circle_radius"):
        if k in fld:
            if not (_finite(fld[k]) and fld[k] >= 0):
                raise _err(f"{where}.field.{k}", f"{fld[k]!r} must be a length >= 0 in mm")
            out_field[k] = float(fld[k])
    balls = _check_list(scene, "balls", where)
    if len(balls) != num_balls:
        raise _err(where + ".balls",
                   f"{len(balls)} entries for {num_balls} balls recorded; give one per ball")
    out_balls = []
    for i, b in enumerate(balls):
        r = b.get("radius")
        if not (_finite(r) and 0 < r <= 1e4):
            raise _err(f"{where}.balls[{i}].radius", f"{r!r} must be in (0, 1e4] mm")
        out_balls.append({"radius": float(r), "color": _check_colour(b, f"{where}.balls[{i}]", BALL_COLOUR)})
    rects = []
    for i, o in enumerate(_check_list(scene, "rect_obstacles", where)):
        w = f"{where}.rect_obstacles[{i}]"
        rects.append({"vertices": _check_points(o.get("vertices"), w + ".vertices", 4),
                      "color": _check_colour(o, w, OBSTACLE_COLOUR), "name": str(o.get("name", ""))})
    rounds = []
    for i, o in enumerate(_check_list(scene, "round_obstacles", where)):
        w = f"{where}.round_obstacles[{i}]"
        c = _check_points([o.get("center")], w + ".center", 1, 1)[0]
        r = o.get("radius")
        if not (_finite(r) and r > 0):
            raise _err(w + ".radius", f"{r!r} must be > 0 mm")
        rounds.append({"center": c, "radius": float(r), "color": _check_colour(o, w, OBSTACLE_COLOUR),
                       "name": str(o.get("name", ""))})
    channels = []
    for i, o in enumerate(_check_list(scene, "channels", where)):
        w = f"{where}.channels[{i}]"
        channels.append({"vertices": _check_points(o.get("vertices"), w + ".vertices"),
                         "color": _check_colour(o, w, "#9fc6d8"), "name": str(o.get("name", ""))})
    zones = []
    for i, z in enumerate(_check_list(scene, "zones", where)):
        w = f"{where}.zones[{i}]"
        kind = z.get("kind")
        entry: dict[str, Any] = {"kind": kind, "label": str(z.get("label", "")),
                                 "color": _check_colour(z, w, "#ffe08a")}
        if kind == "circle":
            entry["center"] = _check_points([z.get("center")], w + ".center", 1, 1)[0]
            r = z.get("radius")
            if not (_finite(r) and r > 0):
                raise _err(w + ".radius", f"{r!r} must be > 0 mm")
            entry["radius"] = float(r)
        elif kind == "polygon":
            entry["vertices"] = _check_points(z.get("vertices"), w + ".vertices")
        else:
            raise _err(w + ".kind", f"{kind!r} must be 'circle' or 'polygon'")
        zones.append(entry)
    teams = _check_list(scene, "teams", where)
    if len(teams) != num_slots:
        raise _err(where + ".teams",
                   f"{len(teams)} entries for {num_slots} strategy slots; give one per slot")
    out_teams = [{"color": _check_colour(t, f"{where}.teams[{i}]", SLOT_COLOURS[i % len(SLOT_COLOURS)]),
                  "name": str(t.get("name", f"slot {i}"))} for i, t in enumerate(teams)]
    return {"field": out_field, "balls": out_balls, "rect_obstacles": rects, "round_obstacles": rounds,
            "channels": channels, "zones": zones, "teams": out_teams}
