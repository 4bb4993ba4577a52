"""Run configuration: strict TOML (docs/model.md §8) -> frozen dataclasses.

Every key is checked: unknown keys, wrong types and values out of range raise
:class:`~dipsim.errors.InputError` with one line naming the key ("run.dt: must be > 0, got -0.1").
Units: length a, time a/U0. The *resolved* configuration has every default filled in and both
``n_particles`` and ``box_length`` set, with volume_fraction = N (4/3) pi / L^3 to round-off;
it round-trips through :meth:`RunConfig.to_toml` and :func:`parse_config`. With box_length
given, N = round(phi L^3 / (4/3 pi)) and the resolved volume_fraction is the actual
N (4/3) pi / L^3. Both ``n_particles`` and ``box_length`` are accepted only in that
consistent, resolved form.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass
from pathlib import Path

import tomli_w

from dipsim.errors import InputError
from dipsim.excluded_volume import EV_SCHEMES
from dipsim.integrators import INTEGRATORS
from dipsim.mechanisms import MECHANISMS

PHI_MAX = 0.64  # random close packing: no disordered state above it
PHI_RANDOM = (0.005, 0.60)  # range of the Lubachevsky-Stillinger initial states (docs/model.md §1)
_SPHERE_VOLUME = 4.0 / 3.0 * math.pi  # units a^3
_CONSISTENT = 1e-12  # relative mismatch allowed between phi and N (4/3) pi / L^3 (round-off)
# physics.tolerance: far_field.parameters refuses tol > 0.1 (its error models are fitted below);
# below ~1.6e-11 the mesh window is at its widest (mesh._W_MAX) and the error no longer follows
# tol, so 1e-10 is the smallest tolerance the far field honours.
TOLERANCE_RANGE = (1e-10, 0.1)
# run.dt: a step moves a sphere about dt a (|u| ~ U0); below 1e-6 a the float32 positions of the
# trajectory (resolution ~1e-7 L) no longer resolve it. The paper uses 0.01.
DT_MIN = 1e-6
# run.t_total / run.dt: at most 1e9 steps, ~10 days at the 1000 steps/s of the smallest runs (a
# paper run is 6e5 steps); beyond that a run never ends in practice.
MAX_STEPS = 10**9
# physics.ev_tolerance: separations are computed to a few eps L (~1e-13 at the largest boxes, L ~
# 100-1000 a); a tolerance below that can never be met and every step would end at
# ev_max_iterations.
EV_TOLERANCE_MIN = 1e-12


@dataclass(frozen=True)
class SystemConfig:
    """[system]: N spheres of radius a in a periodic cube of side L (units a)."""

    n_particles: int
    box_length: float
    volume_fraction: float
    seed: int
    initial: str = "random"


@dataclass(frozen=True)
class PhysicsConfig:
    """[physics]: mechanism, contact distance d_c and cut-offs (units a), tolerances."""

    mechanism: str = "dip"
    contact_distance: float = 2.005
    near_field_cutoff: float = 4.0
    tolerance: float = 1e-6
    ev_tolerance: float = 1e-6
    ev_max_iterations: int = 1000
    excluded_volume: str = "potential-free"


@dataclass(frozen=True)
class TimeConfig:
    """[run]: time step, total time and discarded start (units a/U0); checkpoint wall seconds."""

    t_total: float
    dt: float = 0.01
    t_discard: float = 100.0
    integrator: str = "ab2"
    checkpoint_interval: float = 300.0

    @property
    def n_steps(self) -> int:
        return round(self.t_total / self.dt)


@dataclass(frozen=True)
class OutputConfig:
    """[output]: a trajectory frame every `every` time steps (the first at step 0); the
    particle stress of the sphere moments (`particle_stress.ParticleStress`) at every
    `stress_every`-th frame (0: never). The defaults sample it every 0.5 a/U0 at dt = 0.01:
    stress values that far apart are nearly independent, and at N = 1000 the evaluation then
    costs ~8 % of the steps (at every frame ~40 %; docs/benchmarks.md)."""

    every: int = 10
    stress_every: int = 5


@dataclass(frozen=True)
class RunConfig:
    """A resolved run configuration (all defaults filled, N and L both set)."""

    system: SystemConfig
    physics: PhysicsConfig
    run: TimeConfig
    output: OutputConfig

    def to_dict(self) -> dict:
        """JSON-able nested dict with the TOML table names as keys."""
        return asdict(self)

    def to_toml(self) -> str:
        return tomli_w.dumps(self.to_dict())


def _typed(table: str, key: str, value, kind):
    """Check the TOML type of one value (ints are accepted where floats are expected)."""
    name = f"{table}.{key}"
    ok = {
        int: isinstance(value, int) and not isinstance(value, bool),
        float: isinstance(value, int | float) and not isinstance(value, bool),
        str: isinstance(value, str),
    }[kind]
    if not ok:
        raise InputError(f"{name}: expected {kind.__name__}, got {type(value).__name__} {value!r}")
    if kind is float:
        value = float(value)
        if not math.isfinite(value):
            raise InputError(f"{name}: must be finite, got {value}")
    return value


_KINDS = {
    "system": {
        "n_particles": int,
        "box_length": float,
        "volume_fraction": float,
        "seed": int,
        "initial": str,
    },
    "physics": {
        "mechanism": str,
        "contact_distance": float,
        "near_field_cutoff": float,
        "tolerance": float,
        "ev_tolerance": float,
        "ev_max_iterations": int,
        "excluded_volume": str,
    },
    "run": {
        "t_total": float,
        "dt": float,
        "t_discard": float,
        "integrator": str,
        "checkpoint_interval": float,
    },
    "output": {"every": int, "stress_every": int},
}
_REQUIRED = {"system": ("volume_fraction", "seed"), "run": ("t_total",)}


def _tables(raw: dict) -> dict[str, dict]:
    for table in raw:
        if table not in _KINDS:
            raise InputError(f"{table}: unknown table; allowed: {', '.join(_KINDS)}")
    out = {}
    for table, kinds in _KINDS.items():
        given = raw.get(table, {})
        if not isinstance(given, dict):
            raise InputError(f"{table}: must be a table, got {type(given).__name__}")
        values = {}
        for key, value in given.items():
            if key not in kinds:
                raise InputError(f"{table}.{key}: unknown key; allowed: {', '.join(kinds)}")
            values[key] = _typed(table, key, value, kinds[key])
        for key in _REQUIRED.get(table, ()):
            if key not in values:
                raise InputError(f"{table}.{key}: required key is missing")
        out[table] = values
    return out


def _positive(name: str, value, strict: bool = True):
    if value <= 0 if strict else value < 0:
        raise InputError(f"{name}: must be {'>' if strict else '>='} 0, got {value}")


def _resolve_system(s: dict, base_dir: Path | None) -> SystemConfig:
    phi = s["volume_fraction"]
    if not 0.0 < phi < PHI_MAX:
        raise InputError(f"system.volume_fraction: must lie in (0, {PHI_MAX}), got {phi}")
    has_n, has_l = "n_particles" in s, "box_length" in s
    if has_n and has_l:
        n, L = s["n_particles"], s["box_length"]
        if L > 0 and abs(n * _SPHERE_VOLUME / L**3 - phi) > _CONSISTENT * phi:
            raise InputError(
                "system: give n_particles or box_length, not both "
                "(both only when volume_fraction = N (4/3) pi / L^3, as in a resolved config)"
            )
    elif has_n:
        n = s["n_particles"]
        if n < 2:
            raise InputError(f"system.n_particles: must be >= 2, got {n}")
        L = (n * _SPHERE_VOLUME / phi) ** (1.0 / 3.0)
    elif has_l:
        L = s["box_length"]
        _positive("system.box_length", L)
        n = round(phi * L**3 / _SPHERE_VOLUME)
    else:
        raise InputError("system: give exactly one of n_particles, box_length")
    if n < 2:
        raise InputError(f"system.n_particles: must be >= 2, got {n} (from box_length {L})")
    _positive("system.box_length", L)
    initial = s.get("initial", "random")
    if initial != "random":
        path = Path(initial)
        if base_dir is not None and not path.is_absolute():
            path = base_dir / path
        if not path.is_file():
            raise InputError(f"system.initial: {initial!r} is neither 'random' nor a GSD file")
        initial = str(path.resolve())
    if has_l and not has_n:
        phi = n * _SPHERE_VOLUME / L**3  # the N rounded from phi L^3 / (4/3 pi)
    if initial == "random" and not PHI_RANDOM[0] <= phi <= PHI_RANDOM[1]:
        raise InputError(
            f"system.volume_fraction: random initial states need {PHI_RANDOM[0]} <= phi <= "
            f"{PHI_RANDOM[1]}, got {phi:.6g}"
        )
    if s["seed"] < 0:
        raise InputError(f"system.seed: must be >= 0, got {s['seed']}")
    return SystemConfig(n, float(L), phi, s["seed"], initial)


def _check_physics(p: PhysicsConfig, L: float) -> None:
    if p.mechanism not in MECHANISMS:
        allowed = ", ".join(MECHANISMS)
        raise InputError(f"physics.mechanism: {p.mechanism!r} is not one of {allowed}")
    if p.contact_distance < 2.0:
        raise InputError(f"physics.contact_distance: must be >= 2 (a), got {p.contact_distance}")
    if p.excluded_volume not in EV_SCHEMES:
        allowed = ", ".join(EV_SCHEMES)
        raise InputError(f"physics.excluded_volume: {p.excluded_volume!r} is not one of {allowed}")
    if p.near_field_cutoff != 0 and p.near_field_cutoff <= p.contact_distance:
        raise InputError(
            f"physics.near_field_cutoff: must be 0 (far field only) or > contact_distance "
            f"{p.contact_distance}, got {p.near_field_cutoff}"
        )
    reach = max(p.near_field_cutoff, p.contact_distance)
    if L < 2.0 * reach:
        raise InputError(
            f"system.box_length: must be >= {2 * reach:g} (minimum image within "
            f"near_field_cutoff and contact_distance), got {L:.6g}; use more particles"
        )
    low, high = TOLERANCE_RANGE
    if not low <= p.tolerance <= high:
        raise InputError(f"physics.tolerance: must lie in [{low:g}, {high:g}], got {p.tolerance:g}")
    if not p.ev_tolerance >= EV_TOLERANCE_MIN:
        raise InputError(
            f"physics.ev_tolerance: must be >= {EV_TOLERANCE_MIN:g}, got {p.ev_tolerance:g}"
        )
    if p.ev_tolerance >= p.contact_distance - 2.0 and p.contact_distance > 2.0:
        raise InputError(
            f"physics.ev_tolerance: must be < contact_distance - 2 = {p.contact_distance - 2:.6g}"
            f", got {p.ev_tolerance}"
        )
    if p.ev_max_iterations < 1:
        raise InputError(f"physics.ev_max_iterations: must be >= 1, got {p.ev_max_iterations}")


def _check_run(r: TimeConfig) -> None:
    if r.dt < DT_MIN:
        raise InputError(f"run.dt: must be >= {DT_MIN:g} (a/U0), got {r.dt:g}")
    _positive("run.t_total", r.t_total)
    if r.t_total / r.dt > MAX_STEPS:
        raise InputError(
            f"run.t_total: t_total / dt must be at most {MAX_STEPS:.0e} steps, got "
            f"{r.t_total:g} / {r.dt:g} = {r.t_total / r.dt:.3g}"
        )
    _positive("run.t_discard", r.t_discard, strict=False)
    if r.t_discard >= r.t_total:
        raise InputError(f"run.t_discard: must be < run.t_total = {r.t_total}, got {r.t_discard}")
    if abs(r.n_steps * r.dt - r.t_total) > 1e-9 * r.t_total or r.n_steps < 1:
        raise InputError(f"run.t_total: must be a whole number of steps {r.dt}, got {r.t_total}")
    if r.integrator not in INTEGRATORS:
        raise InputError(f"run.integrator: {r.integrator!r} is not one of {', '.join(INTEGRATORS)}")
    _positive("run.checkpoint_interval", r.checkpoint_interval, strict=False)


def parse_config(raw: dict, base_dir: Path | None = None) -> RunConfig:
    """Check and resolve a configuration given as nested dicts (parsed TOML).

    Relative GSD paths in system.initial are taken relative to ``base_dir``.
    """
    t = _tables(raw)
    system = _resolve_system(t["system"], base_dir)
    physics = PhysicsConfig(**t["physics"])
    _check_physics(physics, system.box_length)
    run = TimeConfig(**t["run"])
    _check_run(run)
    output = OutputConfig(**t["output"])
    if output.every < 1:
        raise InputError(f"output.every: must be >= 1, got {output.every}")
    if output.stress_every < 0:
        raise InputError(f"output.stress_every: must be >= 0 (0: never), got {output.stress_every}")
    return RunConfig(system, physics, run, output)


def read_toml(path: Path, label: str) -> dict:
    """The tables of a TOML file; an unreadable or invalid file is an InputError naming `label`."""
    try:
        text = path.read_text(encoding="utf-8")  # TOML is UTF-8 whatever the locale
    except OSError as err:
        raise InputError(f"{label}: cannot read {str(path)!r} ({err.strerror})") from None
    except UnicodeDecodeError as err:
        raise InputError(
            f"{label}: {path.name} is not UTF-8 text (byte {err.object[err.start]:#04x} at "
            f"offset {err.start}); TOML files must be UTF-8"
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"{label}: {path.name} is not valid TOML ({err})") from None


def load_config(path) -> RunConfig:
    """Read and resolve a TOML run configuration file."""
    path = Path(path)
    return parse_config(read_toml(path, "config"), base_dir=path.parent)
