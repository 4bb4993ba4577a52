"""Run directories: one simulation, resumable after any interruption (docs/model.md §5, §8).

    RUN_DIR/config.toml      the resolved configuration (every default filled in)
    RUN_DIR/trajectory.gsd   frames every output.every steps (schema: ARCHITECTURE.md)
    RUN_DIR/checkpoint.npz   full state + trajectory token, replaced atomically
    RUN_DIR/log.txt          human-readable log (appended)

Checkpoints are taken right after a frame (so no contact record is pending): after frame 0,
then whenever ``run.checkpoint_interval`` wall seconds have passed, and at the end. They hold
the step, the unwrapped positions, the previous velocity (AB2), the velocity at the current
positions (so a restart evaluates nothing twice) and ``TrajectoryWriter.checkpoint_token()``.
Resuming restores the trajectory to its checkpoint state first (``restore_trajectory``), so the
resumed run is bitwise equal to an uninterrupted one, whatever happened to the file after the
checkpoint. The time loop uses no random numbers: the seed only enters the initial state.

The files must prove they belong together, or nothing is touched (one line, exit 2): every
checkpoint holds the configuration it was written under, which config.toml must equal (but for
run.t_total, which must reach the checkpoint's step, and be it if the run finished), and a
digest of the trajectory's first and last frame at the checkpoint (the first holds the
metadata, with the seed; ``trajectory.check_trajectory``, which also checks the gsd file-layer
version). A run directory whose trajectory has frames past frame 0 but no checkpoint cannot
resume and is refused, not started over: only --force deletes what cannot be restored.
Checkpoints of version 1 (without the configuration and the digest) are read, with the checks
they allow.

A finished run is *extended* by running it again with a larger ``run.t_total`` and nothing else
changed: the checkpoint is marked unfinished, config.toml rewritten, and the run resumes from
its last step, so the longer trajectory is bitwise that of a run to the new t_total from the
start (the trajectory's metadata keeps the configuration it started with; the log says when
it was extended). A run cannot be shortened.
"""

from __future__ import annotations

import contextlib
import json
import sys
import time
import zipfile
import zlib
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
from tqdm import tqdm

from dipsim.config import RunConfig, load_config, parse_config
from dipsim.contact_log import Contacts
from dipsim.errors import DamagedRunError, InputError
from dipsim.excluded_volume import SKIN, min_separation
from dipsim.far_field.parameters import far_field_parameters
from dipsim.integrators import SimulationState
from dipsim.layout import (
    CHECKPOINT,
    CONFIG,
    LOG,
    TRAJECTORY,
    atomic_write,
    locked,
    remove_stale_temporaries,
)
from dipsim.memory import check_memory
from dipsim.packing import frame_state, random_packing
from dipsim.provenance import metadata, version_string
from dipsim.records import FrameData
from dipsim.simulation import StepParameters, run_steps
from dipsim.trajectory import (
    SCHEMA_VERSION,
    TrajectoryWriter,
    check_trajectory,
    frame_count,
    read_metadata,
    restore_trajectory,
)

_TOKEN = "token_"
_LOGGED_FAILURES = 20  # excluded-volume failures logged one by one; later ones only counted


def _plan_args(config: RunConfig) -> tuple:
    """(N, L, mechanism, tol, r_nf): what the velocity model and the stress plan are built of."""
    p = config.physics
    s = config.system
    return s.n_particles, s.box_length, p.mechanism, p.tolerance, p.near_field_cutoff


def default_model(config: RunConfig, nthreads: int = 1):
    """The production velocity model: far field (on nthreads threads; results do not depend on
    it) + near-field corrections."""
    from dipsim.velocities import VelocityModel

    return VelocityModel(*_plan_args(config), nthreads=nthreads)


def particle_stress_plan(config: RunConfig):
    """The run's `particle_stress.ParticleStress` (its sums at the far field's tolerance)."""
    from dipsim.particle_stress import ParticleStress

    return ParticleStress(*_plan_args(config))


def far_field_record(config: RunConfig) -> dict:
    """The far-field parameters this configuration gets (`far_field.parameters`), for the
    trajectory's metadata: the same for any thread count."""
    p = config.physics
    n, L = config.system.n_particles, config.system.box_length
    return far_field_parameters(n, L, p.mechanism, p.tolerance).as_dict()


def _comparable(config: RunConfig) -> dict:
    """The configuration minus what does not change the result (the checkpoint interval)."""
    return replace(config, run=replace(config.run, checkpoint_interval=0.0)).to_dict()


def _identity(config: RunConfig) -> dict:
    """What a run's files must agree on: :func:`_comparable` without run.t_total (a run's
    length is checked against its checkpoint's step instead; extending changes it)."""
    d = _comparable(config)
    del d["run"]["t_total"]
    return d


def _first_difference(a: dict, b: dict, prefix: str = "") -> str:
    for key in a:
        if a[key] != b.get(key):
            if isinstance(a[key], dict):
                return _first_difference(a[key], b[key], f"{prefix}{key}.")
            return f"{prefix}{key} = {b.get(key)!r} there, {a[key]!r} here"
    return ""


CHECKPOINT_VERSION = 2  # 2: + config_json and the token's frames_digest (module doc)
READABLE_CHECKPOINTS = (1, 2)
_STATE_KEYS = ("step", "positions", "velocity", "has_previous_velocity", "previous_velocity")
_CONFIG_KEY = "config_json"  # in the stats: the configuration the checkpoint was written under


def write_checkpoint(
    path: Path, state: SimulationState, velocity: np.ndarray, token: dict, stats: dict
) -> None:
    """Atomically store everything a resumed run needs (see the module doc)."""
    prev = state.previous_velocity
    arrays = {
        **{k: np.asarray(v) for k, v in stats.items()},
        "checkpoint_version": np.array(CHECKPOINT_VERSION, np.int64),
        "step": np.array(state.step, np.int64),
        "positions": state.positions,
        "velocity": velocity,
        "has_previous_velocity": np.array(prev is not None),
        "previous_velocity": np.zeros((0, 3)) if prev is None else prev,
        **{_TOKEN + k: v for k, v in token.items()},
    }
    atomic_write(path, lambda fh: np.savez(fh, **arrays))


def _unreadable(path: Path, why: str) -> DamagedRunError:
    return DamagedRunError(f"{path}: unreadable checkpoint ({why}); the run cannot resume from it")


def read_checkpoint(path: Path, dt: float):
    """(state, velocity, token, stats) from a checkpoint file; InputError if it is damaged."""
    try:
        with np.load(path, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except ValueError as err:  # not an npz, or one holding Python objects
        why = "not a checkpoint file" if "pickle" in str(err) else str(err)
        raise _unreadable(path, why) from None
    except (OSError, EOFError, zipfile.BadZipFile, zlib.error) as err:
        raise _unreadable(path, f"{type(err).__name__}: {err}" if str(err) else "empty") from None
    version = int(data.pop("checkpoint_version", 1))  # the first version had no such key
    if version not in READABLE_CHECKPOINTS:
        raise InputError(
            f"{path}: checkpoint version {version}, this dipsim reads versions "
            f"{', '.join(map(str, READABLE_CHECKPOINTS))}; resume it with the dipsim that wrote it"
        )
    new = (_CONFIG_KEY, _TOKEN + "frames_digest") if version >= 2 else ()
    missing = [k for k in (*_STATE_KEYS, "finished", *new) if k not in data]
    if missing or not any(k.startswith(_TOKEN) for k in data):
        raise _unreadable(path, f"missing {', '.join(missing) or 'the trajectory token'}")
    step = int(data.pop("step"))
    has_previous = bool(data.pop("has_previous_velocity"))
    previous = data.pop("previous_velocity")
    state = SimulationState(
        step, step * dt, data.pop("positions"), previous if has_previous else None
    )
    velocity = data.pop("velocity")
    token = {k[len(_TOKEN) :]: data.pop(k) for k in list(data) if k.startswith(_TOKEN)}
    return state, velocity, token, data


class _Log:
    def __init__(self, path: Path):
        self._fh = open(path, "a")  # noqa: SIM115 - closed by close()

    def __call__(self, message: str) -> None:
        stamp = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
        self._fh.write(f"{stamp} {message}\n")
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()


def same_but_length(config: RunConfig, existing: RunConfig) -> bool:
    """``config`` is ``existing`` with another run.t_total and nothing else that matters."""
    same_length = replace(config, run=replace(config.run, t_total=existing.run.t_total))
    return _comparable(same_length) == _comparable(existing)


def inspect(out: Path, config: RunConfig, force: bool) -> str:
    """What to do with run directory ``out``: "fresh", "resume", "extend" or "finished".
    Touches nothing.

    An existing directory must hold a run of the same configuration (the checkpoint interval
    may differ), or of the same one with a smaller run.t_total ("extend": module doc). --force
    makes "fresh" of a finished or interrupted run.
    """
    if not out.exists() or (out.is_dir() and not any(out.iterdir())):
        return "fresh"
    if not out.is_dir():
        raise InputError(f"--out: {out} exists and is not a directory")
    if not (out / CONFIG).is_file():
        raise InputError(f"--out: {out} is not empty and holds no {CONFIG}; choose another")
    try:
        existing = load_config(out / CONFIG)
    except InputError as err:
        raise InputError(f"--out: {out / CONFIG} is not a valid configuration ({err})") from None
    mine, theirs = _comparable(config), _comparable(existing)
    extend = mine != theirs and same_but_length(config, existing)
    if extend and config.run.t_total < existing.run.t_total:
        raise InputError(
            f"run.t_total: {out} holds a run to {existing.run.t_total:g} a/U0; a run can be "
            f"extended (a larger t_total), not shortened, got {config.run.t_total:g}"
        )
    if mine != theirs and not extend:
        diff = _first_difference(mine, theirs)
        raise InputError(f"--out: {out} holds a run of another configuration ({diff})")
    if force:
        return "fresh"
    if not (out / CHECKPOINT).is_file():
        _nothing_to_lose(out)
        return "fresh"
    checkpoint = read_checkpoint(out / CHECKPOINT, config.run.dt)
    _check_belongs(out, existing, checkpoint)
    state, _, _, stats = checkpoint
    finished = bool(stats["finished"])
    if finished and not extend:
        return "finished"
    _check_writable_schema(out / TRAJECTORY)
    if not extend:
        return "resume"
    if finished and state.step % config.output.every:
        raise InputError(
            f"run.t_total: {out} cannot be extended: its last step {state.step} is not a frame "
            f"(output.every = {config.output.every}), so its last contact records were not kept"
        )
    return "extend"


def _check_writable_schema(path: Path, metadata: dict | None = None) -> None:
    """InputError unless the trajectory is in the schema this dipsim writes: a run goes on only
    in the schema it began in (schemas 1 and 2 are read and analysed, no longer written).
    ``metadata``: the trajectory's, else read from it; a file that gsd cannot open yet (a damaged
    tail, which resuming cuts off) is checked again once restored, by :func:`_drive`."""
    if metadata is None:
        try:
            metadata = read_metadata(path)
        except (OSError, RuntimeError):
            return
    schema = metadata.get("schema_version")
    if schema != SCHEMA_VERSION:
        raise InputError(
            f"{path}: trajectory schema {schema}, this dipsim writes schema {SCHEMA_VERSION} and "
            "cannot go on with it; analyse the run as it is, or --force to start it over"
        )


def _nothing_to_lose(out: Path) -> None:
    """DamagedRunError if a fresh start would delete frames no checkpoint can restore: a
    trajectory past frame 0 (a run killed before its first checkpoint has at most frame 0,
    which starting over writes again) or one that cannot be opened."""
    path = out / TRAJECTORY
    if not path.is_file():
        return
    try:
        frames = frame_count(path)
    except (OSError, RuntimeError) as err:
        frames = f"unreadable: {err}"
    if frames in (0, 1):
        return
    what = f"{frames} frames" if isinstance(frames, int) else frames
    raise DamagedRunError(
        f"{out / CHECKPOINT}: missing, so the run cannot resume; {path} ({what}) was left as it is"
    )


def _check_belongs(out: Path, existing: RunConfig, checkpoint) -> None:
    """DamagedRunError unless config.toml (``existing``), the checkpoint and the trajectory
    are one run's (module doc); touches nothing."""
    state, _, token, stats = checkpoint
    if _CONFIG_KEY in stats:
        ran = _identity(parse_config(json.loads(str(stats[_CONFIG_KEY]))))
        if _identity(existing) != ran:
            raise DamagedRunError(
                f"{out / CONFIG}: not the configuration of its checkpoint "
                f"({_first_difference(_identity(existing), ran)})",
                fix="put the file back as the run wrote it",
            )
    n_steps, finished = existing.run.n_steps, bool(stats["finished"])
    if state.step > n_steps or (finished and state.step != n_steps):
        raise DamagedRunError(
            f"{out / CONFIG}: run.t_total = {existing.run.t_total:g} a/U0 ({n_steps} steps), "
            f"but its run {'finished' if finished else 'is'} at step {state.step}",
            fix=f"put back run.t_total = {state.step * existing.run.dt:g} there (to extend the "
            "run, raise run.t_total in your configuration file only)",
        )
    path = out / TRAJECTORY
    try:
        if not path.is_file():
            raise RuntimeError("it is missing")
        check_trajectory(path, token)
    except PermissionError:
        raise  # not damage: the CLI says the directory is not readable
    except (OSError, RuntimeError) as err:
        raise DamagedRunError(f"{path}: cannot resume ({err})") from None


def ran_config(out) -> RunConfig | None:
    """The configuration the run in ``out`` ran (or runs) to: its checkpoint's, which
    config.toml must agree with (DamagedRunError, via :func:`_check_belongs`); config.toml's
    for a checkpoint of version 1, or none; None without either."""
    out = Path(out)
    existing = load_config(out / CONFIG) if (out / CONFIG).is_file() else None
    if not (out / CHECKPOINT).is_file():
        return existing
    checkpoint = read_checkpoint(out / CHECKPOINT, 1.0)
    stats = checkpoint[3]
    ran = parse_config(json.loads(str(stats[_CONFIG_KEY]))) if _CONFIG_KEY in stats else None
    if existing is not None:
        _check_belongs(out, existing, checkpoint)
    return ran or existing


def _config_json(config: RunConfig) -> np.ndarray:
    return np.array(json.dumps(config.to_dict(), sort_keys=True))


def _reopen(out: Path, config: RunConfig) -> None:
    """Make the finished run in ``out`` resumable to ``config``'s longer t_total: the
    checkpoint marked unfinished first, then config.toml rewritten (each atomic)."""
    state, velocity, token, stats = read_checkpoint(out / CHECKPOINT, config.run.dt)
    stats = {**stats, "finished": False, _CONFIG_KEY: _config_json(config)}
    write_checkpoint(out / CHECKPOINT, state, velocity, token, stats)
    atomic_write(out / CONFIG, lambda fh: fh.write(config.to_toml().encode()))


def execute(
    config_path,
    out=None,
    force: bool = False,
    quiet: bool = False,
    model_factory=default_model,
) -> int:
    """``dipsim run``: run (or resume) the simulation of a configuration file into ``out``.

    ``out`` defaults to ./<config stem>. ``model_factory(config)`` builds the velocity model
    (``.evaluate(x) -> (N, 3)``). Returns the exit status; bad input raises InputError before
    anything is written.
    """
    config = load_config(config_path)
    out = Path(out) if out is not None else Path.cwd() / Path(config_path).stem
    return execute_config(config, out, force, quiet, model_factory)


def execute_config(
    config: RunConfig,
    out: Path,
    force: bool = False,
    quiet: bool = False,
    model_factory=default_model,
) -> int:
    """:func:`execute` of a configuration already loaded (a sweep extending a point)."""
    out = Path(out)
    action = inspect(out, config, force)
    if action == "finished":
        print(f"dipsim run: {out} is finished; --force runs it again", file=sys.stderr)
        return 0
    check_memory(config)  # a run that cannot fit is refused, not killed by the kernel later
    model = model_factory(config)  # may reject the configuration: before anything is written
    initial = _initial_state(config) if action == "fresh" else None  # may reject system.initial
    out.mkdir(parents=True, exist_ok=True)
    with locked(out, wait=False) as mine:
        if not mine:
            raise InputError(
                f"--out: {out} is in use by another dipsim run; wait for it or choose another"
            )
        if inspect(out, config, force) != action:
            raise InputError(f"--out: {out} changed while this run started; run it again")
        remove_stale_temporaries(out)
        checkpoint = None
        if action == "extend":
            before = load_config(out / CONFIG).run.t_total
            with contextlib.closing(_Log(out / LOG)) as log:
                log(f"extending: run.t_total {before:g} -> {config.run.t_total:g} a/U0")
            _reopen(out, config)
            action = "resume"
        if action == "resume":
            checkpoint = read_checkpoint(out / CHECKPOINT, config.run.dt)
            try:
                restore_trajectory(out / TRAJECTORY, checkpoint[2])
            except PermissionError:
                raise  # not damage: the CLI says the directory is not writable
            except (OSError, RuntimeError) as err:
                raise DamagedRunError(f"{out / TRAJECTORY}: cannot resume ({err})") from None
        else:
            for name in (CHECKPOINT, TRAJECTORY, LOG):
                (out / name).unlink(missing_ok=True)
            atomic_write(out / CONFIG, lambda fh: fh.write(config.to_toml().encode()))
        log = _Log(out / LOG)
        try:
            _drive(config, out, model, quiet, log, checkpoint, initial)
        except KeyboardInterrupt:
            log("interrupted; run again to resume from the last checkpoint")
            raise
        finally:
            log.close()
    return 0


def initial_positions(config: RunConfig) -> tuple[np.ndarray, dict]:
    """Initial positions in [0, L) for a resolved configuration, plus the record of them."""
    s, p = config.system, config.physics
    if s.initial == "random":
        return random_packing(s.n_particles, s.box_length, p.contact_distance, s.seed)
    return frame_state(
        s.initial,
        s.n_particles,
        s.box_length,
        p.contact_distance,
        p.ev_tolerance,
        p.ev_max_iterations,
    )


def _initial_state(config: RunConfig) -> tuple[np.ndarray, dict, float]:
    """The initial positions, their description and the seconds they took."""
    wall0 = time.monotonic()
    x0, info = initial_positions(config)
    return x0, info, time.monotonic() - wall0


def _log_ev_failure(log, record, count: int) -> None:
    if count <= _LOGGED_FAILURES:
        log(
            f"step {record.step}: excluded volume did not converge in "
            f"{record.ev_iterations} iterations (min R = {record.min_separation!r})"
        )
    if count == _LOGGED_FAILURES:
        log("further unconverged steps are only counted (total in the last line)")


def _drive(config: RunConfig, out: Path, model, quiet, log, checkpoint, initial) -> None:
    s, r = config.system, config.run
    params = StepParameters.from_config(config)
    n_steps, every = r.n_steps, config.output.every
    stress_every = every * config.output.stress_every  # steps
    stress = particle_stress_plan(config) if stress_every else None
    wall0 = time.monotonic()
    if checkpoint is None:
        log(
            f"fresh run: N = {s.n_particles}, L = {s.box_length:.6g}, phi = {s.volume_fraction:.6g}"
        )
        x0, info, seconds = initial
        log(f"initial state ({seconds:.2f} s): {info}")
        meta = metadata(
            seed=s.seed,
            config=config.to_dict(),
            t_discard=r.t_discard,
            initial_state=info,
            far_field=far_field_record(config),
        )
        writer = TrajectoryWriter(out / TRAJECTORY, s.box_length, meta)
        start, velocity = SimulationState(0, 0.0, x0), None
        stats = {"ev_failures": np.array(0), "max_velocity_sum": np.array(0.0)}
    else:
        start, velocity, token, stats = checkpoint
        stats.pop("finished", None)
        log(f"resumed at step {start.step} of {n_steps} by {version_string()}")
        started = read_metadata(out / TRAJECTORY)
        _check_writable_schema(out / TRAJECTORY, started)
        now = metadata()
        if (started.get("dipsim_version"), started.get("git_commit")) != (
            now["dipsim_version"],
            now["git_commit"],
        ):
            log(
                f"warning: the run was started by dipsim {started.get('dipsim_version')} "
                f"(commit {str(started.get('git_commit'))[:12]}); the steps from here on are "
                "this version's, so the trajectory need not equal an uninterrupted run of either"
            )
        writer = TrajectoryWriter(out / TRAJECTORY, s.box_length, append=True, token=token)
    stats[_CONFIG_KEY] = _config_json(config)
    resumed_step = start.step if checkpoint is not None else -1
    r0 = config.physics.contact_distance + SKIN
    pending: list = []
    last_checkpoint = time.monotonic()
    bar = tqdm(
        total=n_steps,
        initial=start.step,
        unit="step",
        file=sys.stderr,
        disable=quiet or not sys.stderr.isatty(),
        dynamic_ncols=True,
    )

    def save(state, u, finished):
        stats["finished"] = np.array(finished)
        write_checkpoint(out / CHECKPOINT, state, u, writer.checkpoint_token(), stats)

    with writer, bar:
        for state, u, record in run_steps(start, model, params, n_steps, velocity):
            if record is not None:
                pending.append(record)
                bar.update(1)
                stats["max_velocity_sum"] = np.maximum(
                    stats["max_velocity_sum"], record.velocity_sum
                )
                if not record.ev_converged:
                    stats["ev_failures"] = stats["ev_failures"] + 1
                    _log_ev_failure(log, record, int(stats["ev_failures"]))
            if state.step % every or state.step == resumed_step:
                continue
            writer.append(
                FrameData(
                    step=state.step,
                    time=state.time,
                    positions=state.positions,
                    velocities=u,
                    min_separation=min_separation(state.positions, s.box_length, r0),
                    ev_iterations=max((p.ev_iterations for p in pending), default=0),
                    steps_covered=len(pending),
                    contacts=Contacts.concatenate([p.contacts for p in pending]),
                    displacement_sq=sum((p.displacement_sq for p in pending), np.zeros(3)),
                    contact_moment=sum((p.contact_moment for p in pending), np.zeros((3, 3))),
                    particle_stress=(
                        stress.evaluate(state.positions)
                        if stress is not None and state.step % stress_every == 0
                        else None
                    ),
                )
            )
            pending = []
            now = time.monotonic()
            if state.step == 0 or now - last_checkpoint >= r.checkpoint_interval:
                save(state, u, state.step == n_steps)
                last_checkpoint = now
        save(state, u, True)
    wall = max(time.monotonic() - wall0, 1e-9)
    done = n_steps - max(resumed_step, 0)
    log(
        f"finished step {n_steps}: {done} steps in {wall:.1f} s ({done / wall:.3g} steps/s); "
        f"excluded volume unconverged in {int(stats['ev_failures'])} steps; "
        f"max |sum u| = {float(stats['max_velocity_sum']):.3g}"
    )
