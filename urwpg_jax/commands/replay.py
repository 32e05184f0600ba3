"""``urwpg replay FILE``: describe a recorded match; render it to a GIF, one cycle to a PNG, or write the
browser viewer (one self-contained HTML file: play, pause, scrub, step, inspect)."""

from __future__ import annotations

import argparse

NAME = "replay"
HELP = (
    "Show a replay file's summary; write the browser viewer with --html out.html, render a GIF with --render "
    "out.gif or one cycle with --frame C --png out.png."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="replay file written by `urwpg play --replay` or a tournament (.npz)")
    p.add_argument("--html", metavar="HTML",
                   help="write the match as one self-contained HTML viewer page (open it in any browser)")
    p.add_argument("--render", metavar="GIF", help="write the match as an animated GIF")
    p.add_argument(
        "--fps", type=float, default=10.0, help="GIF frames per second (10 = real time at every=1)"
    )
    p.add_argument("--every", type=int, default=1, help="keep every k-th cycle in the GIF")
    p.add_argument("--start", type=int, default=0, help="first cycle (row) to render")
    p.add_argument("--stop", type=int, default=None, help="render rows before this one (default: to the end)")
    p.add_argument(
        "--frame",
        type=int,
        default=None,
        metavar="CYCLE",
        help="render the state after this cycle to --png (-1 = the last)",
    )
    p.add_argument("--png", default=None, help="PNG path for --frame (default: FILE with .png)")
    p.add_argument(
        "--dpi", type=int, default=64, help="image resolution (dots per inch of an 8-inch-wide figure)"
    )


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..replay import load_replay

    replay = load_replay(args.file)
    print(replay.summary())
    if args.html:
        from ..viewer import write_html

        print(f"wrote {write_html(replay, args.html)} (open it in a browser)")
    if args.frame is not None:
        from ..render import render_frame

        png = Path(args.png) if args.png else Path(args.file).with_suffix(".png")
        render_frame(replay, None, args.frame, png, dpi=args.dpi)
        print(f"wrote {png} (cycle {args.frame})")
    if args.render:
        from ..render import render_gif

        out = render_gif(
            replay,
            None,
            args.render,
            fps=args.fps,
            every=args.every,
            start=args.start,
            stop=args.stop,
            dpi=args.dpi,
        )
        print(f"wrote {out}")
    return 0
