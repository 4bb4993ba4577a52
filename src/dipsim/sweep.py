"""Sweeps of run configurations over dask.distributed (docs/model.md §7, §8): ``dipsim sweep``.

A sweep file is a run configuration (the tables and keys of ``dipsim run``, checked as strictly
by :mod:`dipsim.config`) plus a ``[sweep]`` table with the values to sweep and an optional
``[analysis]`` table with parameters of ``dipsim analyze``::

    [sweep]
    volume_fraction = [0.1, 0.3, 0.5]   # required: system.volume_fraction of each point
    seed = [1, 2]                        # optional (else system.seed, one value)
    n_particles = [500, 1000]            # optional; or box_length = [...], not both
    dt = [0.01, 0.02]                    # optional: run.dt; also physics.contact_distance,
                                         #   physics.near_field_cutoff, physics.excluded_volume,
                                         #   physics.tolerance
    [analysis]
    msd_max_lag_fraction = 0.1           # optional: msd_max_lag_fraction, msd_slope_tolerance,
                                         #           msd_window = [t1, t2]

An optional ``[extend]`` table runs points on whose MSD has no diffusive window::

    [extend]
    max_t_total = 6100.0                 # a/U0: such a point's steady state (t_total - t_discard)
                                         #   is doubled, run (extended, bitwise the longer run)
                                         #   and analysed again, until a window is found or
                                         #   run.t_total would pass max_t_total

Each point's run.t_total is then in its run directory's config.toml (configs/NAME.toml keeps
the sweep's). The decision uses only the trajectory, so a rerun makes the same one.

The points are the Cartesian product of the lists. A swept key must not also appear in its own
table (``[system]``, ``[run]`` or ``[physics]``); every point's configuration is resolved and
checked before anything is written, so one bad value is a one-line
:class:`~dipsim.errors.InputError` naming the point.

Sweep directory::

    SWEEP_DIR/sweep.toml          the sweep as resolved (system.initial made absolute)
    SWEEP_DIR/configs/NAME.toml   each point's resolved run configuration (and NAME.lock)
    SWEEP_DIR/NAME/               the point's run directory (dipsim run) with analysis/
                                  (summary.json and figures of dipsim analyze, curves.npz)
    SWEEP_DIR/status.json         outcome of the last dipsim sweep, per point

NAME joins the swept values: ``phi0.3``, ``phi0.3_N1000_seed2``, ``phi0.3_dt0.02``. The report
draws one series per combination of the swept keys other than phi and seed (seeds averaged). A
point is *done* when its run is finished and ``analysis/curves.npz`` is newer than its
trajectory; done points are skipped, interrupted ones resume from their checkpoints
(:func:`dipsim.rundir.execute`), finished ones are extended when the sweep file's run.t_total
has grown (and nothing else changed), finished but unanalysed ones are only analysed
(``--analyze-only`` analyses every finished point again and runs nothing). Each pending
point is one dask task (run, then analyse) on a ``LocalCluster`` of one worker process per
``threads`` cores (at most one per pending point), or on an existing cluster (``scheduler``: its
address, or a scheduler file ``*.json`` written by ``dask scheduler --scheduler-file``). A
worker that dies takes its task with it and dask reschedules it on another worker, where it
resumes from the last checkpoint; a per-point file lock keeps two copies of a task from ever
writing the same run directory at once.
A point whose task raises is reported with its error and does not stop the others.
``model_factory(config)`` builds the velocity model of each run (default: the production model,
:func:`dipsim.rundir.default_model`), called as ``model_factory(config, nthreads=threads)`` when
``threads`` > 1 (the far field's threads per point: the trajectories are bitwise the same for
any count); it is pickled to the workers, so it must be a module-level function that the worker
processes can import.
"""

from __future__ import annotations

import contextlib
import copy
import ctypes
import functools
import itertools
import json
import logging
import math
import os
import sys
import time
import tomllib
import traceback
import uuid
from dataclasses import dataclass, field, replace
from pathlib import Path

import tomli_w
from tqdm import tqdm

from dipsim.analysis.msd import MeanSquaredDisplacement
from dipsim.analysis.run import run_analysis
from dipsim.analysis.summary import AnalysisParameters
from dipsim.config import RunConfig, load_config, parse_config, read_toml
from dipsim.errors import DamagedRunError, InputError
from dipsim.layout import (
    ANALYSIS_DIR,
    CONFIG,
    CONFIGS,
    CURVES_FILE,
    STATUS_FILE,
    SUMMARY_FILE,
    SWEEP_FILE,
    TRAJECTORY,
    atomic_write,
    locked,
)
from dipsim.rundir import default_model, execute_config, inspect, same_but_length

CURVES = CURVES_FILE  # written last by the analysis: its presence marks a point analysed

# swept key -> (its table in a run configuration, label in point names, type); the order of
# the labels in a name
SWEPT = {
    "volume_fraction": ("system", "phi", float),
    "n_particles": ("system", "N", int),
    "box_length": ("system", "L", float),
    "dt": ("run", "dt", float),
    "contact_distance": ("physics", "dc", float),
    "near_field_cutoff": ("physics", "rnf", float),
    "excluded_volume": ("physics", "ev", str),
    "tolerance": ("physics", "tol", float),
    "seed": ("system", "seed", int),
}
REPLICA_KEYS = ("volume_fraction", "seed")  # the other swept keys make separate series
SIZE_KEYS = ("n_particles", "box_length")
_ANALYSIS_KEYS = ("msd_max_lag_fraction", "msd_slope_tolerance", "msd_window")


@dataclass(frozen=True)
class SweepPoint:
    """One run of a sweep: its name, its swept values and its resolved configuration."""

    name: str
    values: dict
    config: RunConfig


@dataclass(frozen=True)
class Sweep:
    """A checked sweep: the base run tables, the swept lists, [analysis], every point and
    [extend].max_t_total (None: points are run to run.t_total only)."""

    base: dict
    axes: dict
    analysis: dict
    points: tuple[SweepPoint, ...]
    max_t_total: float | None = None

    @property
    def analysis_parameters(self) -> AnalysisParameters:
        a = dict(self.analysis)
        if "msd_window" in a:
            a["msd_window"] = tuple(a["msd_window"])
        return AnalysisParameters(**a)

    @property
    def series_keys(self) -> tuple[str, ...]:
        """The swept keys that make separate series (not phi, not the seed replicas)."""
        return tuple(k for k in self.axes if k not in REPLICA_KEYS)

    @property
    def size_key(self) -> str | None:
        """The swept system-size key (n_particles or box_length), if any."""
        return next((k for k in SIZE_KEYS if k in self.axes), None)

    def to_dict(self) -> dict:
        return (
            {**self.base, "sweep": {k: list(v) for k, v in self.axes.items()}}
            | ({"analysis": dict(self.analysis)} if self.analysis else {})
            | ({"extend": {"max_t_total": self.max_t_total}} if self.max_t_total else {})
        )

    def to_toml(self) -> str:
        return tomli_w.dumps(self.to_dict())


@dataclass
class PointOutcome:
    """What dipsim sweep did with one point: status "done", "skipped" (was done) or "failed"."""

    name: str
    status: str
    seconds: float | None = None
    error: str | None = None
    traceback: str | None = field(default=None, repr=False)


@dataclass(frozen=True)
class SweepResult:
    """The sweep directory and one outcome per point, in the sweep's order."""

    directory: Path
    outcomes: list[PointOutcome]

    def count(self, status: str) -> int:
        return sum(o.status == status for o in self.outcomes)


def _value(name: str, value, kind):
    if kind is str:
        if not isinstance(value, str):
            raise InputError(f"{name}: expected str, got {type(value).__name__} {value!r}")
        return value
    ok = isinstance(value, int | float) if kind is float else isinstance(value, int)
    if isinstance(value, bool) or not ok:
        raise InputError(f"{name}: expected {kind.__name__}, got {type(value).__name__} {value!r}")
    if kind is float and not math.isfinite(value):
        raise InputError(f"{name}: must be finite, got {value}")
    return kind(value)


def point_name(values: dict) -> str:
    """``phi0.3_N1000_seed2`` from the swept values (keys of SWEPT, in SWEPT's order)."""
    parts = []
    for key, (_, label, kind) in SWEPT.items():
        if key in values:
            v = values[key]
            parts.append(f"{label}{v:g}" if kind is float else f"{label}{v}")
    return "_".join(parts)


def _axes(table) -> dict:
    if not isinstance(table, dict):
        raise InputError(f"sweep: must be a table, got {type(table).__name__}")
    axes = {}
    for key, values in table.items():
        if key not in SWEPT:
            raise InputError(f"sweep.{key}: unknown key; allowed: {', '.join(SWEPT)}")
        if not isinstance(values, list) or not values:
            raise InputError(f"sweep.{key}: expected a non-empty list, got {values!r}")
        values = [_value(f"sweep.{key}", v, SWEPT[key][2]) for v in values]
        if len(set(values)) != len(values):
            raise InputError(f"sweep.{key}: values must be distinct, got {values}")
        axes[key] = tuple(values)
    if "volume_fraction" not in axes:
        raise InputError("sweep.volume_fraction: required key is missing (the list to sweep)")
    if all(k in axes for k in SIZE_KEYS):
        raise InputError("sweep: give n_particles or box_length, not both")
    return {k: axes[k] for k in SWEPT if k in axes}


_MSD_ARGUMENTS = {  # sweep [analysis] key -> MeanSquaredDisplacement argument
    "msd_max_lag_fraction": "max_lag_fraction",
    "msd_slope_tolerance": "slope_tolerance",
    "msd_window": "window",
}


def _analysis(table) -> dict:
    """The [analysis] table, each value checked by the analysis itself (the same rule as
    ``dipsim analyze``), so that no point fails after its simulation on a value known bad now."""
    if not isinstance(table, dict):
        raise InputError(f"analysis: must be a table, got {type(table).__name__}")
    out = {}
    for key, value in table.items():
        if key not in _ANALYSIS_KEYS:
            raise InputError(f"analysis.{key}: unknown key; allowed: {', '.join(_ANALYSIS_KEYS)}")
        name = f"analysis.{key}"
        if key == "msd_window":
            if not isinstance(value, list) or len(value) != 2:
                raise InputError(f"{name}: expected [t_start, t_end] with 0 < t_start < t_end")
            v = [_value(name, x, float) for x in value]
        else:
            v = _value(name, value, float)
        try:
            MeanSquaredDisplacement(**{_MSD_ARGUMENTS[key]: tuple(v) if key == "msd_window" else v})
        except InputError as err:
            raise InputError(f"{name}: {err}") from None
        out[key] = v
    return out


def _max_t_total(table, points) -> float | None:
    """[extend].max_t_total, longer than every point's run.t_total."""
    if table is None:
        return None
    if not isinstance(table, dict):
        raise InputError(f"extend: must be a table, got {type(table).__name__}")
    for key in table:
        if key != "max_t_total":
            raise InputError(f"extend.{key}: unknown key; allowed: max_t_total")
    if "max_t_total" not in table:
        raise InputError("extend.max_t_total: required key is missing (a/U0)")
    value = _value("extend.max_t_total", table["max_t_total"], float)
    longest = max(p.config.run.t_total for p in points)
    if value <= longest:
        raise InputError(f"extend.max_t_total: must be > run.t_total = {longest:g}, got {value:g}")
    return value


def parse_sweep(raw: dict, base_dir: Path | None = None) -> Sweep:
    """Check and resolve a sweep given as nested dicts (parsed TOML); see the module doc."""
    raw = copy.deepcopy(raw)
    if "sweep" not in raw:
        raise InputError("sweep: required table is missing (the values to sweep)")
    axes = _axes(raw.pop("sweep"))
    analysis = _analysis(raw.pop("analysis", {}))
    extend = raw.pop("extend", None)
    for key in axes:
        table = SWEPT[key][0]
        if isinstance(raw.get(table), dict) and key in raw[table]:
            raise InputError(f"{table}.{key}: swept in [sweep]; remove it here")
    system = raw.get("system", {})
    if isinstance(system, dict):
        size = next((k for k in SIZE_KEYS if k in axes), None)
        other = next((k for k in SIZE_KEYS if k != size and k in system), None)
        if size is not None and other is not None:
            raise InputError(f"system.{other}: cannot be combined with sweep.{size}")
    points, names = [], set()
    for combo in itertools.product(*axes.values()):
        values = dict(zip(axes, combo, strict=True))
        name = point_name(values)
        if name in names:
            raise InputError(f"sweep: two points are both named {name}; make the values differ")
        names.add(name)
        point_raw = copy.deepcopy(raw)
        for key, value in values.items():
            point_raw.setdefault(SWEPT[key][0], {})[key] = value
        try:
            config = parse_config(point_raw, base_dir)
        except InputError as err:
            raise InputError(f"sweep point {name}: {err}") from None
        points.append(SweepPoint(name, values, config))
    initial = points[0].config.system.initial
    if initial != "random":
        raw["system"]["initial"] = initial  # absolute, so the stored sweep works anywhere
    return Sweep(raw, axes, analysis, tuple(points), _max_t_total(extend, points))


def load_sweep(path) -> Sweep:
    """Read and resolve a sweep file (relative system.initial paths: from its directory)."""
    path = Path(path)
    return parse_sweep(read_toml(path, "sweep file"), base_dir=path.parent)


def point_config(run_dir: Path, config: RunConfig, max_t_total: float | None) -> RunConfig:
    """The configuration a point runs under: the sweep's, or its run directory's own when an
    [extend] made the run longer (up to ``max_t_total``; nothing else may differ)."""
    path = run_dir / CONFIG
    if max_t_total is None or not path.is_file():
        return config
    try:
        own = load_config(path)
    except InputError:
        return config  # point_state says what is wrong with it
    longer = config.run.t_total < own.run.t_total <= max_t_total
    return own if longer and same_but_length(own, config) else config


def doubled_run(config: RunConfig, max_t_total: float) -> RunConfig | None:
    """``config`` with its steady state (t_total - t_discard) doubled, at most ``max_t_total``,
    ending on a frame (so that it can be extended again); None if it cannot grow."""
    r, every = config.run, config.output.every
    n_discard = round(r.t_discard / r.dt)
    n = min(n_discard + 2 * (r.n_steps - n_discard), math.floor(max_t_total / r.dt + 1e-9))
    n -= n % every
    return replace(config, run=replace(r, t_total=n * r.dt)) if n > r.n_steps else None


def _longer_run(run_dir: Path, config: RunConfig, max_t_total: float | None) -> RunConfig | None:
    """The next length of an analysed point whose MSD has no diffusive window, or None."""
    if max_t_total is None or not (run_dir / ANALYSIS_DIR / SUMMARY_FILE).is_file():
        return None
    summary = json.loads((run_dir / ANALYSIS_DIR / SUMMARY_FILE).read_text())
    found = summary.get("diffusive_window", {}).get("found", True)  # unknown: leave it
    return None if found else doubled_run(config, max_t_total)


def point_state(run_dir: Path, config: RunConfig) -> str:
    """ "done", "analyse" (finished, not analysed), "resume", "extend" (finished to a smaller
    run.t_total) or "fresh"; touches nothing.

    InputError if ``run_dir`` holds a run of another configuration.
    """
    action = inspect(run_dir, config, force=False)
    if action != "finished":
        return action
    return "done" if _analysed(run_dir) else "analyse"


def _analysed(run_dir: Path) -> bool:
    """``curves.npz`` is there and not older than the trajectory (if there is one: exported
    results have none)."""
    curves, trajectory = run_dir / ANALYSIS_DIR / CURVES, run_dir / TRAJECTORY
    if not curves.is_file():
        return False
    return not trajectory.is_file() or curves.stat().st_mtime_ns >= trajectory.stat().st_mtime_ns


def analyse_point(run_dir, params: AnalysisParameters | None = None) -> dict:
    """``dipsim analyze`` of one run (:func:`dipsim.analysis.run_analysis`): summary.json,
    figures and ``analysis/curves.npz``; returns the summary."""
    summary, _ = run_analysis(run_dir, params)
    return summary


def _starting_over(err: DamagedRunError, run_dir: Path) -> DamagedRunError:
    """A damaged point's error with advice that works for a sweep (which has no --force)."""
    return err.starting_over(f"move {run_dir} away to run the point again")


_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc mallopt parameters (malloc.h)


def steady_heap() -> bool:
    """Keep freed arrays in this process's heap (glibc; elsewhere there is nothing to undo:
    False).

    dask's nanny starts its workers with MALLOC_TRIM_THRESHOLD_=65536, and any explicit malloc
    threshold stops glibc from raising its mmap threshold (128 KiB) as memory is freed: every
    temporary array of a step above that size is then mapped, page-faulted in and unmapped
    again (N = 1000: ~1400 page faults per step, steps 1.4-1.7x slower; docs/benchmarks.md).
    Fixed thresholds at glibc's own dynamic maximum (mmap 32 MiB, trim 64 MiB) give the
    worker the heap of a plain process."""
    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:
        return False
    return bool(
        libc.mallopt(_M_MMAP_THRESHOLD, 32 << 20) and libc.mallopt(_M_TRIM_THRESHOLD, 64 << 20)
    )


def run_point(
    config_path, run_dir, model_factory=default_model, params=None, max_t_total=None
) -> tuple[float, bool]:
    """Run (or resume) one point and analyse it, then extend it while its MSD has no diffusive
    window and ``max_t_total`` allows (module doc); the dask task, in a :func:`steady_heap`.
    Returns its wall seconds and whether it did anything (False: the point was done when its
    lock was had, by another sweep that held it)."""
    t0 = time.monotonic()
    steady_heap()
    config_path, run_dir = Path(config_path), Path(run_dir)
    worked = False
    with locked(config_path.with_suffix(".lock")):
        try:
            config = point_config(run_dir, load_config(config_path), max_t_total)
            state = point_state(run_dir, config)
        except DamagedRunError as err:
            raise _starting_over(err, run_dir) from None
        if state in ("fresh", "resume", "extend"):
            execute_config(config, run_dir, quiet=True, model_factory=model_factory)
        if state != "done":
            analyse_point(run_dir, params)
            worked = True
        while (config := _longer_run(run_dir, config, max_t_total)) is not None:
            execute_config(config, run_dir, quiet=True, model_factory=model_factory)
            analyse_point(run_dir, params)
            worked = True
    return time.monotonic() - t0, worked


EXPORTED = ("config.toml", "log.txt", f"{ANALYSIS_DIR}/summary.json", f"{ANALYSIS_DIR}/{CURVES}")


def export_results(sweep_dir, dest) -> list[str]:
    """Copy a sweep's small results to ``dest``: sweep.toml, status.json and per analysed
    point its config, log (wall time) and analysis/summary.json + curves.npz (no
    trajectories, no checkpoints), so that ``dipsim report DEST`` redraws every figure. Files
    already in ``dest`` are replaced, except those of a point whose analysis is older than its
    trajectory (being extended or rerun: its config would not match its summary); returns the
    names of the points exported."""
    sweep_dir, dest = Path(sweep_dir), Path(dest)
    sweep = load_sweep(sweep_dir / SWEEP_FILE)
    dest.mkdir(parents=True, exist_ok=True)
    for name in (SWEEP_FILE, STATUS_FILE):
        if (sweep_dir / name).is_file():
            atomic_write(dest / name, (sweep_dir / name).read_bytes())
    done = []
    for p in sweep.points:
        src = sweep_dir / p.name
        if not _analysed(src):
            continue
        for rel in EXPORTED:
            if (src / rel).is_file():
                (dest / p.name / rel).parent.mkdir(parents=True, exist_ok=True)
                atomic_write(dest / p.name / rel, (src / rel).read_bytes())
        done.append(p.name)
    return done


def local_workers(n_tasks: int, threads: int = 1) -> int:
    """Worker processes of a local cluster: one per ``threads`` cores, at most one per task."""
    return max(1, min(local_cores() // threads, n_tasks))


def local_cores() -> int:
    """Cores this process may use (the CPU affinity mask: Slurm and taskset respected)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # macOS
        return os.cpu_count() or 1


@contextlib.contextmanager
def _client(scheduler: str | None, workers: int | None, n_tasks: int, threads: int = 1):
    from distributed import Client, LocalCluster

    if scheduler is not None:
        if scheduler.endswith(".json") and not Path(scheduler).is_file():
            raise InputError(f"--scheduler: scheduler file {scheduler} does not exist")
        where = (
            {"scheduler_file": scheduler} if scheduler.endswith(".json") else {"address": scheduler}
        )
        try:
            client = Client(**where, timeout="30s")
        except (OSError, TimeoutError, ValueError) as err:
            raise InputError(f"--scheduler: cannot connect to {scheduler} ({err})") from None
        with client:
            yield client
        return
    n = workers if workers is not None else local_workers(n_tasks, threads)
    with (
        LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.CRITICAL,  # failures are reported by the sweep itself
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


def _grown_from(new: dict, old: dict) -> bool:
    """Sweep file ``new`` is ``old`` or ``old`` grown: a larger run.t_total (its finished points
    extended: :func:`dipsim.rundir.inspect`), values added to the swept lists (new points; the
    old ones keep their names and configurations), another [extend] table; nothing else."""
    new, old = ({k: v for k, v in d.items() if k != "extend"} for d in (new, old))
    t_new, t_old = new.get("run", {}).get("t_total"), old.get("run", {}).get("t_total")
    if t_new is not None and t_old is not None and t_new > t_old:
        new = {**new, "run": {**new["run"], "t_total": t_old}}
    lists_new, lists_old = new.get("sweep", {}), old.get("sweep", {})
    if lists_new.keys() != lists_old.keys():
        return False
    if any(not set(lists_old[k]) <= set(lists_new[k]) for k in lists_old):
        return False
    return {**new, "sweep": None} == {**old, "sweep": None}


def _check_out(out: Path, sweep: Sweep) -> None:
    """``out`` is new, empty, or holds this sweep or one it grew from (then it resumes)."""
    if out.exists() and not out.is_dir():
        raise InputError(f"--out: {out} exists and is not a directory")
    if out.is_dir() and any(out.iterdir()) and not (out / SWEEP_FILE).is_file():
        raise InputError(f"--out: {out} is not empty and holds no {SWEEP_FILE}; choose another")
    if (out / SWEEP_FILE).is_file():
        try:
            existing = read_toml(out / SWEEP_FILE, "sweep file")
        except InputError as err:
            raise InputError(f"--out: {out / SWEEP_FILE} is unreadable ({err})") from None
        if not _grown_from(tomllib.loads(sweep.to_toml()), existing):
            raise InputError(
                f"--out: {out} holds another sweep ({out / SWEEP_FILE} differs from this one); "
                "choose another --out"
            )


def run_sweep(
    sweep_path,
    out=None,
    scheduler: str | None = None,
    workers: int | None = None,
    model_factory=default_model,
    quiet: bool = False,
    analyze_only: bool = False,
    threads: int = 1,
) -> SweepResult:
    """``dipsim sweep``: run and analyse every pending point of a sweep file into ``out``.

    ``out`` defaults to ./<sweep file stem>. Bad input (the sweep file, a run directory holding
    another configuration, the options) raises InputError before anything is written. The
    outcomes are also written to SWEEP_DIR/status.json. ``analyze_only``: analyse every finished
    point again in this process (:func:`reanalyse`), run nothing. ``threads``: far-field threads
    of each point (module doc).
    """
    sweep = load_sweep(sweep_path)
    out = (Path(out) if out is not None else Path.cwd() / Path(sweep_path).stem).resolve()
    if workers is not None and scheduler is not None:
        raise InputError("--workers: sizes the local cluster; not allowed with --scheduler")
    if workers is not None and workers < 1:
        raise InputError(f"--workers: must be >= 1, got {workers}")
    if threads < 1:
        raise InputError(f"--threads: must be a positive integer, got {threads}")
    if threads > 1:
        model_factory = functools.partial(model_factory, nthreads=threads)
    _check_out(out, sweep)
    if analyze_only:
        return reanalyse(sweep, out, quiet)
    states, outcomes = {}, {p.name: PointOutcome(p.name, "skipped") for p in sweep.points}
    for p in sweep.points:
        try:
            config = point_config(out / p.name, p.config, sweep.max_t_total)
            states[p.name] = point_state(out / p.name, config)
            if states[p.name] == "done" and _longer_run(out / p.name, config, sweep.max_t_total):
                states[p.name] = "extend"
        except DamagedRunError as err:  # this point cannot go on; the others can
            states[p.name] = "damaged"
            err = _starting_over(err, out / p.name)
            outcomes[p.name] = PointOutcome(p.name, "failed", error=str(err))
            print(f"sweep point {p.name} failed: {err}", file=sys.stderr)
        except InputError as err:
            raise InputError(f"sweep point {p.name}: {err}") from None
    pending = [p for p in sweep.points if states[p.name] not in ("done", "damaged")]
    with contextlib.ExitStack() as stack:
        # connect (or start the local cluster) first: a bad --scheduler writes nothing
        cluster = _client(scheduler, workers, len(pending), threads) if pending else None
        client = stack.enter_context(cluster) if cluster is not None else None
        out.mkdir(parents=True, exist_ok=True)
        atomic_write(out / SWEEP_FILE, sweep.to_toml().encode())
        (out / CONFIGS).mkdir(exist_ok=True)
        for p in pending:
            atomic_write(out / CONFIGS / f"{p.name}.toml", p.config.to_toml().encode())
        if client is not None:
            _compute(client, sweep, pending, out, model_factory, outcomes, quiet)
    result = [outcomes[p.name] for p in sweep.points]
    status = {"sweep": str(out), "points": [vars(o) for o in result]}
    atomic_write(out / STATUS_FILE, (json.dumps(status, indent=2) + "\n").encode())
    return SweepResult(out, result)


def reanalyse(sweep: Sweep, out: Path, quiet: bool = False) -> SweepResult:
    """Analyse every finished point of ``out`` again with this dipsim (after an analysis was
    added or changed), one at a time in this process; points not finished (or damaged) are left
    alone ("skipped"), as is a point that a running sweep holds (its lock). Writes no status."""
    if not (out / SWEEP_FILE).is_file():
        raise InputError(f"--analyze-only: {out} holds no sweep to analyse")
    outcomes = []
    for p in sweep.points:
        t0 = time.monotonic()
        with locked(out / CONFIGS / f"{p.name}.lock", wait=False) as mine:
            config = point_config(out / p.name, p.config, sweep.max_t_total)
            try:
                state = point_state(out / p.name, config) if mine else "held"
            except DamagedRunError:  # it cannot resume: not finished either
                state = "damaged"
            if state not in ("done", "analyse"):
                outcomes.append(PointOutcome(p.name, "skipped"))
                continue
            analyse_point(out / p.name, sweep.analysis_parameters)
        outcomes.append(PointOutcome(p.name, "done", seconds=time.monotonic() - t0))
        if not quiet:
            print(f"sweep: analysed {p.name} ({outcomes[-1].seconds:.0f} s)", file=sys.stderr)
    return SweepResult(out, outcomes)


def _compute(client, sweep: Sweep, pending, out: Path, model_factory, outcomes, quiet) -> None:
    """Submit one task per pending point; collect the outcomes as they finish (progress bar on
    a terminal, else one line per finished point)."""
    from distributed import as_completed

    tag = uuid.uuid4().hex[:8]
    futures = {
        client.submit(
            run_point,
            str(out / CONFIGS / f"{p.name}.toml"),
            str(out / p.name),
            model_factory,
            sweep.analysis_parameters,
            sweep.max_t_total,
            key=f"dipsim-point-{p.name}-{tag}",
        ): p.name
        for p in pending
    }
    total, finished, failed = len(sweep.points), len(sweep.points) - len(pending), 0
    bar = tqdm(
        total=total,
        initial=finished,
        unit="point",
        desc="sweep",
        file=sys.stderr,
        disable=quiet or not sys.stderr.isatty(),
        dynamic_ncols=True,
    )
    lines = not quiet and bar.disable
    with bar:
        for future in as_completed(futures):
            name = futures[future]
            if future.status == "finished":
                seconds, worked = future.result()  # not worked: done by another sweep
                outcomes[name] = PointOutcome(name, "done" if worked else "skipped", seconds)
            else:
                err = future.exception()
                tb = "".join(traceback.format_exception(type(err), err, future.traceback()))
                message = " ".join(f"{type(err).__name__}: {err}".split())
                outcomes[name] = PointOutcome(name, "failed", error=message, traceback=tb)
                failed += 1
                bar.set_postfix(failed=failed)
                tqdm.write(f"sweep point {name} failed: {message}", file=sys.stderr)
            bar.update(1)
            finished += 1
            if lines:
                o = outcomes[name]
                what = {"done": f"{o.seconds:.0f} s", "skipped": "done by another sweep"}
                what = what.get(o.status, "failed")
                print(f"sweep: {finished}/{total} points ({name}: {what})", file=sys.stderr)
