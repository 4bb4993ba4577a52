"""The analysed points of a sweep, grouped into series (docs/model.md §7): what every report
figure reads. No plotting here.

Points sharing every swept value but the seed are averaged: value = mean over seeds, error =
sqrt(sum error^2) / n_seeds (independent runs). One series per combination of the swept keys
other than phi and seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dipsim.analysis.outputs import read_curves, read_json, read_summary
from dipsim.errors import InputError
from dipsim.layout import ANALYSIS_DIR, CURVES_FILE, STATUS_FILE, SUMMARY_FILE, SWEEP_FILE
from dipsim.sweep import Sweep, SweepPoint, load_sweep


@dataclass(frozen=True)
class PointResult:
    """One analysed point: its summary.json and curves.npz."""

    point: SweepPoint
    run_dir: Path
    summary: dict
    curves: dict


def _padded(arrays) -> np.ndarray:
    shape = np.max([a.shape for a in arrays], axis=0)
    out = np.zeros((len(arrays), *shape))
    for k, a in enumerate(arrays):
        out[(k, *(slice(0, n) for n in a.shape))] = a
    return out


def _seed_mean(entries: list[dict]) -> tuple[float, float]:
    """(mean of the entries' values, sqrt(sum error^2) / n); nan where any is undefined."""
    values, errors = [e.get("value") for e in entries], [e.get("error") for e in entries]
    if any(v is None for v in values):
        return math.nan, math.nan
    error = math.nan if any(e is None for e in errors) else math.hypot(*errors) / len(errors)
    return float(np.mean(values)), error


@dataclass(frozen=True)
class Group:
    """The points of one series at one nominal phi (differing only in the seed)."""

    series: str
    results: tuple[PointResult, ...]

    @property
    def phi(self) -> float:
        """Mean resolved volume fraction (box_length sweeps round N, so phi moves a little)."""
        return float(np.mean([r.point.config.system.volume_fraction for r in self.results]))

    @property
    def names(self) -> str:
        return ", ".join(r.point.name for r in self.results)

    def scalar(self, key: str, *path: str) -> tuple[float, float]:
        """(mean over seeds, error) of summary[key][path...]; nan where undefined."""
        entries = []
        for r in self.results:
            e = r.summary.get(key) or {}
            for name in path:
                e = e.get(name, {})
            entries.append(e)
        return _seed_mean(entries)

    def flag(self, key: str, name: str) -> bool:
        """Whether every seed's summary entry ``key`` has ``name`` true (or does not carry it)."""
        return all((r.summary.get(key) or {}).get(name, True) for r in self.results)

    def curve(self, name: str) -> np.ndarray:
        """Mean over seeds of a curves.npz array (zero-padded to a common shape)."""
        return np.mean(_padded([r.curves[name] for r in self.results]), axis=0)

    def curve_error(self, name: str) -> np.ndarray:
        return np.sqrt(np.sum(_padded([r.curves[name] for r in self.results]) ** 2, axis=0)) / len(
            self.results
        )


def _failures(path: Path) -> dict[str, str]:
    """{point name: error} of the failed points in the sweep's status.json."""
    status = read_json(path)
    try:
        return {p["name"]: p["error"] for p in status["points"] if p["status"] == "failed"}
    except (TypeError, KeyError) as err:
        raise InputError(f"{path}: damaged, not a sweep status ({err!r} missing)") from None


def collect(sweep_dir) -> tuple[Sweep, list[PointResult], list[tuple[str, str]]]:
    """(sweep, analysed points, [(name, why not)] for the points without results)."""
    sweep_dir = Path(sweep_dir)
    if not (sweep_dir / SWEEP_FILE).is_file():
        raise InputError(f"SWEEP_DIR = {sweep_dir}: has no {SWEEP_FILE}; run dipsim sweep first")
    sweep = load_sweep(sweep_dir / SWEEP_FILE)
    errors = {}
    if (sweep_dir / STATUS_FILE).is_file():
        errors = _failures(sweep_dir / STATUS_FILE)
    results, missing = [], []
    for p in sweep.points:
        analysis = sweep_dir / p.name / ANALYSIS_DIR
        if not (analysis / CURVES_FILE).is_file() or not (analysis / SUMMARY_FILE).is_file():
            missing.append((p.name, errors.get(p.name, "not analysed (run dipsim sweep)")))
            continue
        summary, curves = read_summary(analysis / SUMMARY_FILE), read_curves(analysis / CURVES_FILE)
        results.append(PointResult(p, sweep_dir / p.name, summary, curves))
    if not results:
        raise InputError(f"SWEEP_DIR = {sweep_dir}: no analysed points; run dipsim sweep first")
    return sweep, results, missing


def series_label(values: dict, keys) -> str:
    """'N = 1000, dt = 0.01' from a point's swept values (names as in the run configuration)."""
    names = {"n_particles": "N", "box_length": "L"}

    def text(v):
        return f"{v:g}" if isinstance(v, float | int) else str(v)

    return ", ".join(f"{names.get(k, k)} = {text(values[k])}" for k in keys)


def group(sweep: Sweep, results: list[PointResult]) -> dict[str, list[Group]]:
    """{series label: groups sorted by phi}, one series per combination of the swept keys
    other than phi and seed (seeds are averaged in a group), the largest values first."""
    keys = sweep.series_keys
    by_key: dict = {}
    for r in results:
        s = tuple(r.point.values[k] for k in keys)
        by_key.setdefault(s, {}).setdefault(r.point.values["volume_fraction"], []).append(r)
    out = {}
    for s in sorted(by_key, reverse=True):
        label = series_label(dict(zip(keys, s, strict=True)), keys)
        out[label] = [Group(label, tuple(by_key[s][phi])) for phi in sorted(by_key[s])]
    return out


def closest(groups: list[Group], targets) -> list[Group]:
    """The groups closest in phi to each target, without repeats, in phi order."""
    chosen = {min(range(len(groups)), key=lambda k: abs(groups[k].phi - t)) for t in targets}
    return [groups[k] for k in sorted(chosen)]


def spread(groups: list[Group], n: int) -> list[Group]:
    """At most n groups evenly spread over phi."""
    if len(groups) <= n:
        return list(groups)
    return [groups[k] for k in np.unique(np.linspace(0, len(groups) - 1, n).round().astype(int))]
