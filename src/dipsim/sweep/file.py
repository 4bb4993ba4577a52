"""Sweep files (docs/model.md §7, §8): a run configuration and the values to sweep.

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

An optional ``[extend]`` table runs points on whose MSD has no diffusive window
(:mod:`dipsim.sweep.point`)::

    [extend]
    max_t_total = 6100.0                 # a/U0: such a point's steady state (t_total - t_discard)
                                         #   is doubled, run (extended, bitwise the longer run)
                                         #   and analysed again, until a window is found or
                                         #   run.t_total would pass max_t_total

The points are the Cartesian product of the lists. A swept key must not also appear in its own
table (``[system]``, ``[run]`` or ``[physics]``); every point's configuration is resolved and
checked before anything is written, so one bad value is a one-line
:class:`~dipsim.errors.InputError` naming the point.

A point's NAME joins the swept values: ``phi0.3``, ``phi0.3_N1000_seed2``, ``phi0.3_dt0.02``. The
report draws one series per combination of the swept keys other than phi and seed (seeds
averaged).
"""

from __future__ import annotations

import copy
import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import tomli_w

from dipsim.analysis.msd import MeanSquaredDisplacement
from dipsim.analysis.summary import AnalysisParameters
from dipsim.config import RunConfig, parse_config, read_toml
from dipsim.errors import InputError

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
