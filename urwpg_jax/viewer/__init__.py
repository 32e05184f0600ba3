"""The browser replay viewer: one self-contained HTML file per match (no server, no network).

:func:`write_html` inlines the viewer's script and style (``viewer.js``, ``viewer.css`` beside this file), the
match data and, when a team name needs it, a subset of an installed CJK font (:mod:`urwpg_jax.fonts`). The
data is one JSON object in a ``<script type="application/json">`` element::

    {"meta": {...header fields, "fish_geometry": {...}},
     "scene": {...},                      # urwpg_jax.scene
     "events": [...],                     # urwpg_jax.events
     "arrays": {name: {"dtype": "f32" | "i32" | "i8" | "u8", "shape": [...], "b64": "..."}}}

Each array is the replay array's little-endian bytes in base64 (booleans as u8), so a 6000-cycle 5v5 match is
a few MB and decodes in milliseconds. The page draws on a ``<canvas>``; ``window.urwpg`` exposes the viewer's
state for tests. The drawn region is :func:`viewport` (the same rule as ``viewer.js``).
"""

from __future__ import annotations

import base64
import json
import os
import warnings
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..replay import Replay, load_replay

# Arrays the page uses (the others stay in the .npz).
EMBEDDED = ("fish_pos", "fish_theta", "fish_tail", "ball_pos", "scores", "remaining", "period", "exchanged",
            "done", "fish_v", "fish_vdir", "fish_omega", "fish_gear", "fish_target", "fish_decision",
            "fish_contact", "foul_flag", "ball_v", "ball_vdir")
_DTYPES = {np.dtype(np.float32): "f32", np.dtype(np.int32): "i32", np.dtype(np.int8): "i8",
           np.dtype(np.uint8): "u8", np.dtype(np.bool_): "u8"}
VIEW_GROW_LIMIT = 1.5  # the view widens to recorded objects up to 1.5x the field's half sizes
VIEW_PAD = 0.03  # margin: 3 % of the larger side


def _asset(name: str) -> str:
    return resources.files(__package__).joinpath(name).read_text(encoding="utf-8")


def _b64(arr: np.ndarray) -> dict[str, Any]:
    arr = np.asarray(arr)
    kind = _DTYPES.get(arr.dtype)
    if kind is None:
        raise TypeError(f"viewer: array of dtype {arr.dtype} cannot be embedded")
    out = arr.astype(np.uint8) if arr.dtype == np.bool_ else arr
    data = np.ascontiguousarray(out).astype(out.dtype.newbyteorder("<"), copy=False).tobytes()
    return {"dtype": kind, "shape": list(arr.shape), "b64": base64.b64encode(data).decode("ascii")}


def viewport(replay: Replay) -> dict[str, float]:
    """The drawn region [mm] {x0, x1, z0, z1}: the field, widened to every recorded fish (position +- its
    root collision radius), ball (+- radius) and obstacle, at most ``VIEW_GROW_LIMIT`` x the field's half
    sizes, plus a margin of ``VIEW_PAD`` x the larger side. ``viewer.js`` computes the same."""
    sc = replay.scene
    hx, hz = sc["field"]["length_x"] / 2, sc["field"]["length_z"] / 2
    fish = replay.header["geometry"]["fish"]
    rr = (int(fish["body_length"]) + sum(int(t) for t in fish["tail_joint_lengths"])) // 2
    fp = replay.fish_pos.reshape(-1, 2).astype(np.float64)
    lo = [min(-hx, float(fp[:, 0].min()) - rr), min(-hz, float(fp[:, 1].min()) - rr)]
    hi = [max(hx, float(fp[:, 0].max()) + rr), max(hz, float(fp[:, 1].max()) + rr)]
    if replay.ball_pos.size:
        radii = np.array([b["radius"] for b in sc["balls"]], np.float64)
        bp = replay.ball_pos.astype(np.float64)  # (T+1, M, 2)
        for k in (0, 1):
            lo[k] = min(lo[k], float((bp[..., k] - radii).min()))
            hi[k] = max(hi[k], float((bp[..., k] + radii).max()))
    for o in sc["rect_obstacles"]:
        for x, z in o["vertices"]:
            lo, hi = [min(lo[0], x), min(lo[1], z)], [max(hi[0], x), max(hi[1], z)]
    for o in sc["round_obstacles"]:
        (x, z), r = o["center"], o["radius"]
        lo, hi = [min(lo[0], x - r), min(lo[1], z - r)], [max(hi[0], x + r), max(hi[1], z + r)]
    lim = (VIEW_GROW_LIMIT * hx, VIEW_GROW_LIMIT * hz)
    lo = [max(lo[0], -lim[0]), max(lo[1], -lim[1])]
    hi = [min(hi[0], lim[0]), min(hi[1], lim[1])]
    pad = VIEW_PAD * max(hi[0] - lo[0], hi[1] - lo[1])
    return {"x0": lo[0] - pad, "x1": hi[0] + pad, "z0": lo[1] - pad, "z1": hi[1] + pad}


def payload(replay: Replay) -> dict[str, Any]:
    """The JSON object the page reads (see the module docstring)."""
    h = replay.header
    meta = {k: h[k] for k in ("mission", "strategies", "seed", "physics", "pose_noise", "obs_noise",
                              "ms_per_cycle", "cycles", "fish_per_team", "num_slots", "num_balls", "version",
                              "urwpg_jax", "extra")}
    meta["contacts_known"] = list(h.get("contacts_known", []))
    fish = h["geometry"]["fish"]
    meta["fish_geometry"] = {"body_length": int(fish["body_length"]), "body_width": int(fish["body_width"]),
                             "head_length": int(fish["head_length"]),
                             "tail_joint_lengths": [int(t) for t in fish["tail_joint_lengths"]]}
    arrays = {name: _b64(replay.arrays[name]) for name in EMBEDDED if name in replay.arrays}
    return {"meta": meta, "scene": replay.scene, "events": replay.events, "arrays": arrays}


def _font_face(replay: Replay) -> str:
    """An @font-face rule with the subset of a CJK font that the names need ("" when ASCII suffices)."""
    from .. import fonts

    sc = replay.scene
    text = " ".join([t["name"] for t in sc["teams"]] + list(replay.strategies) + [replay.header["mission"]])
    chars = fonts.needs_font(text)
    if not chars:
        return ""
    font = fonts.find_font(chars)
    if font is None:
        warnings.warn(
            f"viewer: no installed font has the characters {chars!r}; the page relies on the reader's fonts "
            "for them (Debian: apt-get install fonts-noto-cjk, then write the page again)",
            RuntimeWarning,
            stacklevel=3,
        )
        return ""
    data, fmt = fonts.subset_font(font, chars)
    mime = "font/otf" if fmt == "opentype" else "font/ttf"
    return ("/* team-name glyphs: a subset of " + os.path.basename(font.path).replace("*/", "")
            + f" ({font.family}); licence in its name table */\n@font-face {{ font-family: \"urwpg-names\"; "
            f"src: url(data:{mime};base64,{base64.b64encode(data).decode('ascii')}) format(\"{fmt}\"); }}")


def html_document(replay: Replay, embed_font: bool = True) -> str:
    """The viewer page for ``replay`` as one HTML string (scripts, style, data and font inline)."""
    from .. import __version__

    data = json.dumps(payload(replay), ensure_ascii=False, separators=(",", ":"), allow_nan=False)
    data = data.replace("<", "\\u003c")  # nothing in the data can close the script element
    page = _asset("template.html")
    font = _font_face(replay) if embed_font else ""
    for key, val in (("__VERSION__", __version__), ("__FONT_FACE__", font), ("__CSS__", _asset("viewer.css")),
                     ("__JS__", _asset("viewer.js"))):
        page = page.replace(key, val)
    return page.replace("__DATA__", data)  # last: the data may contain the other markers' text


def write_html(source: Replay | str | os.PathLike[str], path: str | os.PathLike[str],
               embed_font: bool = True) -> Path:
    """Write the viewer page of a :class:`Replay` (or a replay file) to ``path``; returns the path.

    Args:
      source: a Replay or a replay file written by ``save_replay`` (version 1 or 2).
      path: output ``.html``. embed_font: inline a CJK font subset when the team names need one.
    """
    replay = source if isinstance(source, Replay) else load_replay(source)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html_document(replay, embed_font=embed_font), encoding="utf-8")
    return path
