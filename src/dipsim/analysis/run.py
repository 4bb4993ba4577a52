"""Analyses of a finished run directory -> analysis/summary.json, curves.npz and figures.

Reads RUN_DIR/trajectory.gsd (and, from the checkpoint, whether the run finished, and its
config.toml, which has the longer t_total of an extended run; nothing is rerun). Every number
is deterministic (the random occupancy cells come from a fixed seed), so analysing again gives
the same summary. Nothing is written unless every analysis succeeded;
files are replaced atomically, ``curves.npz`` last (the sweep takes a ``curves.npz`` newer than
the trajectory to mean "analysed").
"""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import numpy as np

from dipsim.analysis.curves import curve_arrays
from dipsim.analysis.summary import AnalysisParameters, summarize
from dipsim.config import RunConfig, load_config, parse_config
from dipsim.errors import InputError
from dipsim.layout import (
    ANALYSIS_DIR,
    CHECKPOINT,
    CONFIG,
    CURVES_FILE,
    SUMMARY_FILE,
    TRAJECTORY,
    atomic_write,
    replacing,
)
from dipsim.records import Trajectory
from dipsim.rundir import read_checkpoint
from dipsim.schema import CURVES_VERSION, SUMMARY_VERSION, VERSION_KEY
from dipsim.trajectory import read_trajectory


def load(run_dir) -> Trajectory:
    """The run's trajectory; InputError for a missing or unreadable run."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise InputError(f"RUN_DIR = {run_dir}: not a directory")
    path = run_dir / TRAJECTORY
    if not path.is_file():
        raise InputError(f"RUN_DIR = {run_dir}: has no {TRAJECTORY}")
    try:
        return read_trajectory(path)
    except (OSError, RuntimeError, KeyError, IndexError, ValueError) as err:
        raise InputError(f"{path}: cannot be read ({err})") from err


def run_finished(run_dir) -> bool | None:
    """Whether the run in ``run_dir`` finished (its checkpoint says so); None when there is no
    readable checkpoint (a trajectory not written by dipsim run)."""
    path = Path(run_dir) / CHECKPOINT
    if not path.is_file():
        return None
    try:
        *_, stats = read_checkpoint(path, 1.0)
    except InputError:
        return None
    return bool(stats["finished"])


def _figures(results, out: Path) -> None:
    # matplotlib (Agg, set by dipsim.plotting) only when figures are asked for, as in the analyses
    from dipsim.plotting import plt, save_figure

    def save(name, draw, size=(5, 4)):
        fig, ax = plt.subplots(figsize=size)
        draw(ax)
        with replacing(out / name) as tmp:
            save_figure(fig, tmp)

    occ = results["occupancy"]
    save("msd.png", results["msd"].plot)
    save("pair_distribution.png", results["pair_distribution"].plot, (6, 5))
    if (occ.mean_counts == 15.0).any():
        save("occupancy.png", lambda ax: occ.plot(ax, 15.0))
    save("number_fluctuations.png", occ.plot_fluctuations)
    save("contact_angles.png", results["contact_angles"].plot)


def analysed_config(summary: dict) -> RunConfig:
    """The run configuration a summary was made from: ``provenance.run_config`` (the run
    directory's, with an extended run's longer t_total), else, for summaries before it, the
    one the trajectory started with (``provenance.run.config``)."""
    provenance = summary["provenance"]
    return parse_config(provenance.get("run_config") or provenance["run"]["config"])


def run_analysis(run_dir, params: AnalysisParameters | None = None, figures: bool = True):
    """Analyse RUN_DIR -> (summary, results) of :func:`summarize`.

    Writes RUN_DIR/analysis/: the figures (unless ``figures`` is False), ``summary.json`` and
    ``curves.npz`` (:func:`dipsim.analysis.curves.curve_arrays`), each with its schema version
    (`dipsim.schema`).
    """
    summary, results = summarize(load(run_dir), params)
    if (Path(run_dir) / CONFIG).is_file():  # differs from provenance.run.config if extended
        summary["provenance"]["run_config"] = load_config(Path(run_dir) / CONFIG).to_dict()
    summary["run_finished"] = finished = run_finished(run_dir)
    if finished is False:
        print(
            f"dipsim analyze: warning: the run in {run_dir} is unfinished; these are the "
            "statistics of what it has written so far",
            file=sys.stderr,
        )
    out = Path(run_dir) / ANALYSIS_DIR
    out.mkdir(exist_ok=True)
    if figures:
        _figures(results, out)
    summary[VERSION_KEY] = list(SUMMARY_VERSION)
    text = json.dumps(summary, indent=2, sort_keys=True) + "\n"
    atomic_write(out / SUMMARY_FILE, text.encode())
    buffer = io.BytesIO()
    np.savez(buffer, **curve_arrays(results), **{VERSION_KEY: np.array(CURVES_VERSION)})
    atomic_write(out / CURVES_FILE, buffer.getvalue())
    return summary, results
