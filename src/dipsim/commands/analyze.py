"""``dipsim analyze RUN_DIR``: analyses of a finished run -> analysis/summary.json, curves.npz,
figures. A thin front end over :func:`dipsim.analysis.run_analysis` (which documents the outputs).
"""

from __future__ import annotations

from pathlib import Path

from dipsim.analysis.run import run_analysis
from dipsim.analysis.summary import AnalysisParameters
from dipsim.layout import ANALYSIS_DIR, SUMMARY_FILE

NAME = "analyze"
HELP = "analyse a run directory: diffusivities, velocities, p(r, z), occupancy, contacts"


def configure(parser):
    parser.add_argument("run_dir", metavar="RUN_DIR", help="run directory with trajectory.gsd")
    parser.add_argument("--t-discard", type=float, default=None, help="override t_discard (a/U0)")
    parser.add_argument(
        "--window",
        type=float,
        nargs=2,
        metavar=("T_START", "T_END"),
        default=None,
        help="diffusive window for the MSD slope (a/U0); found automatically if omitted",
    )
    parser.add_argument(
        "--max-lag-fraction",
        type=float,
        default=AnalysisParameters.msd_max_lag_fraction,
        help="longest MSD lag used, as a fraction of the steady state (default %(default)s)",
    )
    parser.add_argument(
        "--slope-tolerance",
        type=float,
        default=AnalysisParameters.msd_slope_tolerance,
        help="diffusive window: largest |d ln MSD / d ln t - 1| (default %(default)s)",
    )
    parser.add_argument("--no-figures", action="store_true", help="write summary.json only")


def run(args) -> int:
    params = AnalysisParameters(
        t_discard=args.t_discard,
        msd_window=None if args.window is None else tuple(args.window),
        msd_max_lag_fraction=args.max_lag_fraction,
        msd_slope_tolerance=args.slope_tolerance,
    )
    summary, _ = run_analysis(args.run_dir, params, figures=not args.no_figures)
    for key in (
        "D_xx",
        "D_yy",
        "D_zz",
        "velocity_std_x",
        "velocity_std_z",
        "min_separation",
        "contacts_per_particle",
        "repulsive_fraction",
        "occupancy_exponent",
    ):
        e = summary[key]
        value, error = (f"{v:.6g}" if v is not None else "n/a" for v in (e["value"], e["error"]))
        print(f"{key:24s} {value:>12s} +- {error:<12s} {e['units']}")
    window = summary["diffusive_window"]
    if not window["found"]:
        print(
            "warning: no diffusive regime found: the MSD log-log slope is not within "
            f"{params.msd_slope_tolerance:g} of 1 before the longest lag ({window['end']:.3g} a/U0)"
            f"; D_ii are slopes over [{window['start']:.3g}, {window['end']:.3g}] a/U0 - check "
            "analysis/msd.png, run longer, or give --window / --max-lag-fraction"
        )
    print(f"written: {Path(args.run_dir) / ANALYSIS_DIR / SUMMARY_FILE}")
    return 0
