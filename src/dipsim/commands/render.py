"""``dipsim render RUN_DIR``: a PNG snapshot of one frame and, with --movie, an MP4 movie."""

from __future__ import annotations

from dipsim.render import COLORS, render_movie, render_png

NAME = "render"
HELP = "draw a snapshot (PNG) or a movie (MP4, through imageio-ffmpeg) of a run"


def configure(parser):
    parser.add_argument("run_dir", metavar="RUN_DIR", help="run directory with trajectory.gsd")
    parser.add_argument(
        "--frame", type=int, default=-1, help="frame index, negative from the end (default -1)"
    )
    parser.add_argument(
        "--color", choices=tuple(COLORS), default="height", help="colour by height z or speed"
    )
    parser.add_argument("--movie", action="store_true", help="an MP4 of all frames instead")
    parser.add_argument("--stride", type=int, default=1, help="movie: every STRIDE-th frame")
    parser.add_argument("--fps", type=int, default=20, help="movie: frames per second")
    parser.add_argument("--out", help="output file (default: RUN_DIR/render/...)")


def run(args) -> int:
    if args.movie:
        path = render_movie(args.run_dir, args.color, args.out, args.stride, args.fps)
    else:
        path = render_png(args.run_dir, args.frame, args.color, args.out)
    print(f"written: {path}")
    return 0
