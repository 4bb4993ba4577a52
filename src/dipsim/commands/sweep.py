"""``dipsim sweep SWEEP.toml``: many runs (local processes or a Dask cluster) + their analyses."""

from __future__ import annotations

import sys

from dipsim.errors import EXIT_INTERRUPTED
from dipsim.sweep import run_sweep

NAME = "sweep"
HELP = "run and analyse every point of a sweep file (resumable; local processes or a cluster)"


def configure(parser):
    parser.add_argument("sweep", metavar="SWEEP.toml", help="sweep file: a run config + [sweep]")
    parser.add_argument("--out", help="sweep directory (default: ./SWEEP_STEM)")
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="a running Dask scheduler: its address (tcp://host:8786) or its scheduler file "
        "(*.json); default: a local cluster",
    )
    parser.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="worker processes of the local cluster (default: one per core, at most one per run)",
    )
    parser.add_argument(
        "--threads",
        type=int,
        default=1,
        metavar="N",
        help="far-field threads of each point (default 1; the local cluster then has one worker "
        "per N cores; the trajectories are bitwise the same for any N)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument(
        "--analyze-only",
        action="store_true",
        help="analyse every finished point again with this dipsim (a new or changed analysis); "
        "run nothing",
    )


def run(args) -> int:
    """Exit status 0 when every point is done, 1 when any failed (each failure listed)."""
    try:
        result = run_sweep(
            args.sweep,
            args.out,
            scheduler=args.scheduler,
            workers=args.workers,
            quiet=args.quiet,
            analyze_only=args.analyze_only,
            threads=args.threads,
        )
    except KeyboardInterrupt:
        print(
            "dipsim sweep: interrupted; the same command resumes the sweep (finished points are "
            "kept, interrupted ones resume from their checkpoints)",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    done, skipped = ("analysed", "not finished") if args.analyze_only else ("run", "already done")
    print(
        f"sweep {result.directory}: {len(result.outcomes)} points: {result.count('done')} {done}, "
        f"{result.count('skipped')} {skipped}, {result.count('failed')} failed"
    )
    for o in result.outcomes:
        if o.status == "failed":
            print(f"  {o.name} failed: {o.error}", file=sys.stderr)
    return 1 if result.count("failed") else 0
