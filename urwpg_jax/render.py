"""Headless matplotlib rendering of a match: PNG frames and GIF animations (Pillow; no ffmpeg, no display).

What is drawn, in pool millimetres (+X right, +Z down, as the original's screen): the pool walls, the centre
line and circle, and the replay's scene (:mod:`urwpg_jax.scene`: goal mouths and blocks, zones such as the
forbidden zones, holes and pockets, channels, rectangular and round obstacles, each ball by its radius and
colour), every fish as its real part polygons (body, pectoral fins, the three tail segments and the caudal
fins of :func:`urwpg_jax.shapes.fish_shape`, with the tail angles of that cycle) in its team's colour, the
score and the clock.

Team colours come from the scene (by default those of ``ResetColorFishAndId``: strategy slot 0 red, slot 1
yellow); a slot keeps its colour and its place in the score line after the half-court exchange, and the score
line says which half each slot defends at that moment.

matplotlib is imported inside the functions (it is an optional dependency, the ``viz`` extra), with the Agg
canvas directly, so no pyplot state or display backend is involved.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .fonts import matplotlib_text
from .replay import Replay, from_trajectory, load_replay
from .scene import SLOT_COLOURS, has_goals

SLOT_COLOUR_NAMES: tuple[str, ...] = ("red", "yellow", "blue", "green", "purple", "orange", "grey", "teal")
WATER = "#bfe3f2"
LINES = "#ffffff"
BLOCK = "#5a6a78"
BALL = "#ff7ab6"
PERIOD_NAMES = {0: "", 1: "extra time", 2: "penalty kicks", 3: "clutch shot", 4: "shootout"}
MAX_GIF_FRAMES = 2400  # a GIF keeps every frame in memory while it is written (W*H bytes each)


def as_replay(source: Any, mission_or_params: Any = None, names: Sequence[str] | None = None) -> Replay:
    """Turn what the render functions accept into a :class:`Replay`.

    Args:
      source: a :class:`Replay`, a replay file path, or one match's trajectory (a ``MatchState`` with a
        leading
        T+1 axis, or a single state).
      mission_or_params: for a trajectory, the mission object, its ``Params`` or a mission name (ignored for a
        replay, which carries its own geometry).
      names: strategy names per slot (shown in the score line) for a trajectory.
    """
    if isinstance(source, Replay):
        return source
    if isinstance(source, (str, os.PathLike)):
        return load_replay(source)
    if mission_or_params is None:
        raise ValueError(
            "rendering a trajectory needs the mission (or its Params) for the field and fish geometry"
        )
    meta: dict[str, Any] = {}
    if names is not None:
        meta["strategies"] = list(names)
    return from_trajectory(source, mission_or_params, meta, events=False)


_CHUNK = 256  # frames per polygon computation (a fixed size, so the jitted shape function compiles once)


@functools.cache
def _jitted_shape() -> Any:
    import jax

    from .shapes import fish_shape

    return jax.jit(fish_shape, static_argnums=0)


def _fish_polygons(replay: Replay, rows: np.ndarray) -> np.ndarray:
    """(len(rows), N, 8, 5, 2) float32 [mm] part polygons of every fish at the given rows."""
    import jax.numpy as jnp

    geom = replay.params().fish
    r, n = len(rows), replay.fish_pos.shape[1]
    size = max(-(-r // _CHUNK) * _CHUNK, _CHUNK) if r > 1 else 1
    padded = np.concatenate([rows, np.full(size - r, rows[-1], rows.dtype)])
    shape = _jitted_shape()(
        geom,
        jnp.asarray(replay.fish_pos[padded].reshape(size * n, 2)),
        jnp.asarray(replay.fish_theta[padded].reshape(-1)),
        jnp.asarray(replay.fish_tail[padded].reshape(size * n, 3)),
    )
    return np.asarray(shape.parts).reshape(size, n, 8, 5, 2)[:r]


def _clock(remaining: int, ms_per_cycle: int) -> str:
    secs = max(int(remaining), 0) * ms_per_cycle // 1000
    return f"{secs // 60:02d}:{secs % 60:02d}"


def score_line(replay: Replay, row: int, with_cycle: bool = True) -> str:
    """The text above the pool at ``row``: teams (slot order), sides and scores, then clock, cycle, period."""
    from .match_state import slot_is_left

    names = replay.team_names
    sc = replay.scores[row]
    ex = bool(replay.exchanged[row])
    parts = []
    for s, name in enumerate(names):
        side = ("L" if bool(slot_is_left(ex, s)) else "R") if len(names) == 2 else ""
        colour = SLOT_COLOUR_NAMES[s % len(SLOT_COLOUR_NAMES)]
        parts.append(f"{name} ({colour}{', ' + side if side else ''}) {int(sc[s])}")
    text = "  :  ".join(parts)
    clock = _clock(int(replay.remaining[row]), replay.ms_per_cycle)
    period = PERIOD_NAMES.get(int(replay.period[row]), f"period {int(replay.period[row])}")
    tail = f"   {clock}" + (f"   cycle {row}" if with_cycle else "") + (f"   {period}" if period else "")
    if bool(replay.done[row]):
        tail += "   FULL TIME"
    return text + tail


class _Scene:
    """A figure with the static field drawn once and artists for the moving parts, updated per frame.

    With ``blit`` the static field is rendered once and cached, and each frame redraws only the moving artists
    (about 3x faster for GIFs); without it the figure draws normally (``savefig``, notebooks).
    """

    def __init__(
        self, replay: Replay, dpi: int = 80, obstacles: Any = None, scale: float = 1.0, blit: bool = False
    ) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.collections import PolyCollection
        from matplotlib.figure import Figure
        from matplotlib.patches import Circle

        from .shapes import PART_SIZES

        self.replay = replay
        params = replay.params()
        fld = params.field
        lx, lz = fld.length_x / 2, fld.length_z / 2
        margin = 0.12 * max(lx, lz)
        w_mm, h_mm = 2 * (lx + margin), 2 * (lz + margin)
        width_in = 8.0 * scale
        band = 0.45 * scale  # inches above the pool for the score line
        height_in = width_in * h_mm / w_mm + band
        self.fig = Figure(figsize=(width_in, height_in), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        top = 1 - band / height_in
        ax = self.fig.add_axes((0, 0, 1, top))
        ax.set_xlim(-lx - margin, lx + margin)
        ax.set_ylim(lz + margin, -lz - margin)  # +Z points down, as on the original's screen
        ax.set_aspect("equal")
        ax.axis("off")
        self.ax = ax
        scene = replay.scene
        draw_field(ax, params, obstacles, scene=scene)

        n = replay.fish_pos.shape[1]
        f = replay.fish_per_team
        team_colours = [t["color"] for t in scene["teams"]] or list(SLOT_COLOURS)
        self.part_sizes = PART_SIZES
        faces = []
        for i in range(n):
            colour = team_colours[(i // f) % len(team_colours)]
            # body and pectoral fins in the team colour, tail segments and caudal fins a shade darker
            faces += [colour if p in (0, 1, 2) else _shade(colour, 0.75) for p in range(len(PART_SIZES))]
        self.fish = PolyCollection(
            [np.zeros((k, 2)) for _ in range(n) for k in PART_SIZES],
            facecolors=faces,
            edgecolors="#222222",
            linewidths=0.5,
            zorder=5,
            animated=blit,
        )
        ax.add_collection(self.fish)
        # fish numbers as glyph markers (one path collection per number: much faster to draw than text)
        self.labels = [
            ax.scatter(
                np.zeros(n // f),
                np.zeros(n // f),
                s=(6 * scale) ** 2,
                marker=f"${j}$",
                c="black",
                linewidths=0,
                zorder=6,
                animated=blit,
            )
            for j in range(f)
        ]
        self.balls = []
        for b in range(replay.ball_pos.shape[1]):
            spec = scene["balls"][b] if b < len(scene["balls"]) else {}
            r, colour = float(spec.get("radius", params.ball_radius)), spec.get("color", BALL)
            c = Circle((0, 0), r, facecolor=colour, edgecolor="#3a2a30", linewidth=0.8, zorder=7, animated=blit)
            ax.add_patch(c)
            self.balls.append(c)
        # the score line is part of the cached background in blit mode (it changes about once a second, and
        # text is the slowest thing to draw), so GIF frames leave out the cycle number
        self.title = self.fig.text(
            0.5, 1 - 0.5 * (1 - top), "", ha="center", va="center", fontsize=9 * scale, family="monospace"
        )
        self.blit = blit
        self._background: Any = None

    def update(self, row: int, polys: np.ndarray) -> None:
        """Move the artists to ``row``; polys: (N, 8, 5, 2) part polygons of that row."""
        rp = self.replay
        self.fish.set_verts(
            [polys[i, p, :k] for i in range(polys.shape[0]) for p, k in enumerate(self.part_sizes)]
        )
        f = rp.fish_per_team
        centres = polys[:, 0, :5].mean(axis=1)  # (N, 2) body centres
        for j, label in enumerate(self.labels):
            label.set_offsets(centres[j::f])
        for b, c in enumerate(self.balls):
            c.center = (float(rp.ball_pos[row, b, 0]), float(rp.ball_pos[row, b, 1]))
        text, family = matplotlib_text(score_line(rp, row, with_cycle=not self.blit), "monospace")
        self.title.set_text(text)  # CJK team names: a fallback font that has them, else '?' (one warning)
        self.title.set_fontfamily(family)

    def rgb(self) -> np.ndarray:
        """(H, W, 3) uint8 of the current frame."""
        if not self.blit:
            self.canvas.draw()
        else:
            text = self.title.get_text()
            if self._background is None or self._background[0] != text:
                self.canvas.draw()  # the field and the score line only: the moving artists are animated
                self._background = (text, self.canvas.copy_from_bbox(self.fig.bbox))
            self.canvas.restore_region(self._background[1])
            for a in (self.fish, *self.labels, *self.balls):
                self.ax.draw_artist(a)
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()


def _shade(colour: str, k: float) -> tuple[float, float, float]:
    from matplotlib.colors import to_rgb

    r, g, b = to_rgb(colour)
    return (r * k, g * k, b * k)


_has_goals = has_goals


def draw_field(ax: Any, params: Any, obstacles: Any = None, scene: dict[str, Any] | None = None) -> None:
    """Draw the static pool on a matplotlib ``Axes``: water, walls, lines, goals, blocks, zones, obstacles.

    Args:
      params: :class:`~urwpg_jax.params.Params` (its ``field``).
      obstacles: optional extra obstacles; an object with ``rect`` (K, 4, 2) vertices [mm] and/or
        ``round_center`` (K, 2) and ``round_radius`` (K,) [mm], or a dict with those keys.
      scene: a checked scene (:mod:`urwpg_jax.scene`): its zones, channels and obstacles are drawn too.
    """
    from matplotlib.patches import Circle, Polygon, Rectangle

    fld = params.field
    lx, lz = fld.length_x / 2, fld.length_z / 2
    ax.add_patch(
        Rectangle((-lx, -lz), 2 * lx, 2 * lz, facecolor=WATER, edgecolor="#1d3b52", linewidth=2.0, zorder=0)
    )
    ax.plot([0, 0], [-lz, lz], color=LINES, linewidth=1.2, zorder=1)
    ax.add_patch(
        Circle((0, 0), fld.center_circle_radius, fill=False, edgecolor=LINES, linewidth=1.2, zorder=1)
    )
    if _has_goals(params):
        d, gw = fld.goal_depth, fld.goal_width / 2
        fzx, fzz = fld.forbidden_zone_x, fld.forbidden_zone_z / 2
        for sgn in (-1, 1):
            # forbidden zone: from the goal line x = +-(L/2 - depth) to the centre, |z| <= zone_z/2 (spec 4)
            x0 = sgn * (lx - d)
            ax.add_patch(
                Rectangle(
                    (min(x0, x0 - sgn * fzx), -fzz),
                    fzx,
                    2 * fzz,
                    facecolor="#f6c7c7",
                    alpha=0.45,
                    edgecolor="#c04040",
                    linewidth=1.0,
                    linestyle="--",
                    zorder=1,
                )
            )
            # goal mouth
            ax.add_patch(
                Rectangle(
                    (min(sgn * lx, x0), -gw),
                    d,
                    2 * gw,
                    facecolor="#ffffff",
                    alpha=0.6,
                    edgecolor="#1d3b52",
                    linewidth=1.0,
                    hatch="..",
                    zorder=1,
                )
            )
        for blk in fld.goal_blocks_array():
            ax.add_patch(
                Polygon(blk, closed=True, facecolor=BLOCK, edgecolor="#26323c", linewidth=1.0, zorder=2)
            )
    if scene is not None:
        _draw_scene_objects(ax, scene, skip_water_polo_zones=_has_goals(params))
    if obstacles is not None:
        get = obstacles.get if isinstance(obstacles, dict) else (lambda k, d=None: getattr(obstacles, k, d))
        rect = get("rect")
        if rect is not None:
            for verts in np.asarray(rect, np.float32).reshape(-1, 4, 2):
                ax.add_patch(Polygon(verts, closed=True, facecolor="#8a6f4e", edgecolor="#3f2f1c", zorder=3))
        centres, radii = get("round_center"), get("round_radius")
        if centres is not None and radii is not None:
            for c, r in zip(
                np.asarray(centres).reshape(-1, 2),
                np.broadcast_to(np.asarray(radii).reshape(-1), (len(np.asarray(centres).reshape(-1, 2)),)),
                strict=True,
            ):
                ax.add_patch(
                    Circle(
                        (float(c[0]), float(c[1])),
                        float(r),
                        facecolor="#8a6f4e",
                        edgecolor="#3f2f1c",
                        zorder=3,
                    )
                )


def _draw_scene_objects(ax: Any, scene: dict[str, Any], skip_water_polo_zones: bool) -> None:
    """Zones, channels and obstacles of a scene (the water-polo zones are drawn by :func:`draw_field`)."""
    from matplotlib.patches import Circle, Polygon

    for z in scene.get("zones", []):
        if skip_water_polo_zones and z.get("label", "").endswith(("forbidden zone", "goal")):
            continue
        style = dict(facecolor=z["color"], alpha=0.45, edgecolor=_shade(z["color"], 0.6), linewidth=1.0,
                     zorder=1)
        if z["kind"] == "circle":
            ax.add_patch(Circle(tuple(z["center"]), z["radius"], **style))
        else:
            ax.add_patch(Polygon(np.asarray(z["vertices"]), closed=True, **style))
    for c in scene.get("channels", []):
        ax.add_patch(Polygon(np.asarray(c["vertices"]), closed=True, facecolor=c["color"], alpha=0.35,
                             edgecolor=_shade(c["color"], 0.6), zorder=1))
    for o in scene.get("rect_obstacles", []):
        ax.add_patch(Polygon(np.asarray(o["vertices"]), closed=True, facecolor=o["color"],
                             edgecolor=_shade(o["color"], 0.5), zorder=3))
    for o in scene.get("round_obstacles", []):
        ax.add_patch(Circle(tuple(o["center"]), o["radius"], facecolor=o["color"], edgecolor=_shade(o["color"], 0.5),
                            zorder=3))


def _rows(replay: Replay, every: int, start: int, stop: int | None) -> np.ndarray:
    if not (isinstance(every, (int, np.integer)) and every >= 1):
        raise ValueError(f"every={every!r} must be an int >= 1 (render every k-th cycle)")
    t = replay.cycles
    stop = t + 1 if stop is None else min(int(stop), t + 1)
    if not (0 <= start < stop):
        raise ValueError(
            f"start={start} and stop={stop} must satisfy 0 <= start < stop <= {t + 1} (rows recorded)"
        )
    rows = np.arange(start, stop, every)
    if rows[-1] != stop - 1:  # always show the final state
        rows = np.append(rows, stop - 1)
    return rows


def _cycle_row(replay: Replay, cycle: int) -> int:
    t = replay.cycles
    row = t + 1 + cycle if cycle < 0 else cycle
    if not (0 <= row <= t):
        raise ValueError(f"cycle={cycle} is outside the recording: 0..{t} (or -1 for the last)")
    return int(row)


def figure(
    source: Any,
    mission_or_params: Any = None,
    cycle: int = -1,
    *,
    names: Sequence[str] | None = None,
    obstacles: Any = None,
    dpi: int = 80,
    scale: float = 1.0,
) -> Any:
    """A matplotlib ``Figure`` of one cycle (for notebooks: display it, or ``fig.savefig``)."""
    replay = as_replay(source, mission_or_params, names)
    row = _cycle_row(replay, cycle)
    scene = _Scene(replay, dpi=dpi, obstacles=obstacles, scale=scale)
    scene.update(row, _fish_polygons(replay, np.array([row]))[0])
    return scene.fig


def render_frame(
    source: Any,
    mission_or_params: Any = None,
    cycle: int = -1,
    path: str | os.PathLike[str] = "frame.png",
    *,
    names: Sequence[str] | None = None,
    obstacles: Any = None,
    dpi: int = 80,
    scale: float = 1.0,
) -> Path:
    """Render the state after ``cycle`` (row ``cycle``; row 0 is the kick-off, -1 the last) to a PNG file.

    Args:
      source: a :class:`Replay`, a replay path, or one match's trajectory (see :func:`as_replay`).
      mission_or_params: mission, Params or mission name (needed for a trajectory).
      cycle: the row to draw. path: output ``.png``. names: strategy names per slot (trajectory only).
      obstacles: optional obstacles to draw (see :func:`draw_field`). dpi, scale: image size.
    Returns: the written path.
    """
    fig = figure(source, mission_or_params, cycle, names=names, obstacles=obstacles, dpi=dpi, scale=scale)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png", dpi=dpi)
    return path


def frames(
    source: Any,
    mission_or_params: Any = None,
    every: int = 1,
    *,
    start: int = 0,
    stop: int | None = None,
    names: Sequence[str] | None = None,
    obstacles: Any = None,
    dpi: int = 80,
    scale: float = 1.0,
    chunk: int = _CHUNK,
) -> Any:
    """Yield ``(row, (H, W, 3) uint8 image)`` for rows ``start, start+every, ...`` and always the last one."""
    replay = as_replay(source, mission_or_params, names)
    rows = _rows(replay, every, start, stop)
    scene = _Scene(replay, dpi=dpi, obstacles=obstacles, scale=scale, blit=True)
    for k in range(0, len(rows), chunk):  # polygons in chunks: one JAX call per chunk of frames
        sub = rows[k : k + chunk]
        polys = _fish_polygons(replay, sub)
        for j, row in enumerate(sub):
            scene.update(int(row), polys[j])
            yield int(row), scene.rgb()


def render_gif(
    source: Any,
    mission_or_params: Any = None,
    path: str | os.PathLike[str] = "match.gif",
    fps: float = 10,
    every: int = 1,
    *,
    start: int = 0,
    stop: int | None = None,
    names: Sequence[str] | None = None,
    obstacles: Any = None,
    dpi: int = 64,
    scale: float = 1.0,
    max_frames: int = MAX_GIF_FRAMES,
) -> Path:
    """Render a match to an animated GIF with Pillow (one frame per ``every`` cycles, looping).

    At ``fps = 10`` and ``every = 1`` the GIF plays in the original's real time (10 cycles per second).

    Args:
      source: a :class:`Replay`, a replay path, or one match's trajectory (see :func:`as_replay`).
      mission_or_params: mission, Params or mission name (needed for a trajectory).
      path: output ``.gif``. fps: frames per second of the GIF (0 < fps <= 100). every: keep every k-th cycle.
      start, stop: row range. max_frames: refuse to build a larger GIF (memory), saying which ``every`` fits.
    Returns: the written path.
    """
    from PIL import Image

    if not (0 < float(fps) <= 100):
        raise ValueError(f"fps={fps!r} must be in (0, 100] frames per second")
    replay = as_replay(source, mission_or_params, names)
    n_frames = len(_rows(replay, every, start, stop))
    if n_frames > max_frames:
        span = (replay.cycles + 1 if stop is None else min(stop, replay.cycles + 1)) - start
        need = -(-span // max_frames)
        raise ValueError(
            f"the GIF would have {n_frames} frames (more than max_frames={max_frames}); "
            f"pass every={need} or more "
            "(urwpg: --render-every), or a shorter start/stop range"
        )
    images = []
    palette = None
    for _, rgb in frames(
        replay, None, every, start=start, stop=stop, obstacles=obstacles, dpi=dpi, scale=scale
    ):
        im = Image.fromarray(rgb, "RGB")
        # one palette for the whole GIF, so colours do not flicker between frames
        if palette is None:
            palette = im.quantize(colors=64, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
            images.append(palette)
        else:
            images.append(im.quantize(palette=palette, dither=Image.Dither.NONE))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    duration = max(int(round(1000 / float(fps))), 10)
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:], duration=duration, loop=0)
    return path
