"""``dipsim run CONFIG.toml``: one simulation into a run directory; resumes if interrupted."""

from __future__ import annotations

import functools
import sys

from dipsim.errors import EXIT_INTERRUPTED, InputError
from dipsim.rundir import default_model, execute

NAME = "run"
HELP = "run one simulation (or resume an interrupted one) into a run directory"


def configure(parser):
    parser.add_argument("config", help="run configuration (TOML; see docs for the keys)")
    parser.add_argument("--out", help="run directory (default: ./CONFIG_STEM)")
    parser.add_argument(
        "--force", action="store_true", help="start over even if the run is finished"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument(
        "--threads",
        type=int,
        default=1,
        help="threads for the far field (default 1; the trajectory is bitwise the same for any "
        "number, so a run may resume with another)",
    )


def run(args) -> int:
    if args.threads < 1:
        raise InputError(f"--threads: must be a positive integer, got {args.threads}")
    model = functools.partial(default_model, nthreads=args.threads)
    try:
        return execute(
            args.config, args.out, force=args.force, quiet=args.quiet, model_factory=model
        )
    except KeyboardInterrupt:
        print("dipsim run: interrupted; the same command resumes the run", file=sys.stderr)
        return EXIT_INTERRUPTED
