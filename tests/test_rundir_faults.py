"""Fault injection: one run killed (SIGKILL, no clean-up) at every kind of moment, resumed each
time, ends bitwise equal to an uninterrupted run.

Each segment is a child process with one fault armed by a counter, so the moments are exact and
do not depend on the machine's speed: right after a checkpoint is written, between two
checkpoints, half-way through writing a checkpoint, half-way through writing a frame. Frames
come every 5 steps and a checkpoint follows every frame (checkpoint_interval = 0).
"""

import os
import signal
import subprocess
import sys

import pytest

import test_rundir
from dipsim.config import load_config
from dipsim.errors import InputError
from dipsim.layout import CHECKPOINT, CONFIG, LOG, TRAJECTORY
from dipsim.rundir import read_checkpoint
from test_rundir import (
    RAW,
    TESTS,
    assert_same_frames,
    copy_run,
    interrupted_run,
    run,
    snapshot,
    write_config,
)

_CHILD = """
import io, os, signal, sys
from pathlib import Path
sys.path.insert(0, {tests!r})
import dipsim.rundir as rundir
from dipsim.trajectory import TrajectoryWriter
from standins import FarFieldPairModel

fault, at = {fault!r}, {at}
calls = [0]


def due():
    calls[0] += 1
    return calls[0] == at


def die():
    os.kill(os.getpid(), signal.SIGKILL)


class Model(FarFieldPairModel):
    def evaluate(self, x):
        if fault == "evaluation" and due():
            die()
        return super().evaluate(x)


if fault == "after_checkpoint":
    real_checkpoint = rundir.write_checkpoint

    def write_checkpoint(*args, **kwargs):
        real_checkpoint(*args, **kwargs)
        if due():
            die()

    rundir.write_checkpoint = write_checkpoint
elif fault == "checkpoint_write":
    real_atomic = rundir.atomic_write

    def atomic_write(path, write):
        if Path(path).name == rundir.CHECKPOINT and due():

            def half(fh):
                buffer = io.BytesIO()
                write(buffer)
                fh.write(buffer.getvalue()[: len(buffer.getvalue()) // 2])
                fh.flush()
                die()

            return real_atomic(path, half)
        return real_atomic(path, write)

    rundir.atomic_write = atomic_write
elif fault == "frame_write":
    real_append = TrajectoryWriter.append

    def append(self, data):
        if not due():
            return real_append(self, data)
        self.flush()
        before = os.path.getsize(self.path)
        real_append(self, data)
        self.flush()
        os.truncate(self.path, (before + os.path.getsize(self.path)) // 2)
        die()

    TrajectoryWriter.append = append

rundir.execute({cfg!r}, {out!r}, quiet=True, model_factory=lambda c: Model(c.system.box_length))
"""

# (fault, its counter): the run resumes at the step of the last checkpoint that completed
SEGMENTS = [
    ("after_checkpoint", 1, None),  # killed right after the step-0 checkpoint
    ("evaluation", 23, 0),  # resumed at 0 (no AB2 history), killed at step 22
    ("checkpoint_write", 3, 20),  # the third checkpoint (step 35) is cut half-way
    ("frame_write", 4, 30),  # the fourth frame (step 50) is cut half-way
    (None, 0, 45),  # runs to the end
]


def segment(cfg, out, fault, at):
    code = _CHILD.format(tests=str(TESTS), cfg=str(cfg), out=str(out), fault=fault, at=at)
    return subprocess.run([sys.executable, "-c", code], timeout=300).returncode


def test_run_killed_at_every_kind_of_moment_ends_bitwise_equal(tmp_path):
    cfg = write_config(tmp_path / "c.toml")
    ref, out = tmp_path / "ref", tmp_path / "faulty"
    assert run(cfg, ref) == 0
    for fault, at, resumed in SEGMENTS:
        code = segment(cfg, out, fault, at)
        assert code == (0 if fault is None else -signal.SIGKILL), (fault, code)
        if resumed is not None:
            assert f"resumed at step {resumed} of" in (out / LOG).read_text()
    assert_same_frames(out / TRAJECTORY, ref / TRAJECTORY)
    state, _, _, stats = read_checkpoint(out / CHECKPOINT, 0.02)
    ref_state, _, _, _ = read_checkpoint(ref / CHECKPOINT, 0.02)
    assert bool(stats["finished"]) and state.step == ref_state.step
    assert (state.positions == ref_state.positions).all()
    assert (state.previous_velocity == ref_state.previous_velocity).all()
    # the checkpoint cut half-way left .checkpoint.PID.tmp.npz: the next run (under its lock)
    # removed it, its writer being dead
    assert not list(out.glob(".*.tmp*"))


reference = test_rundir.reference  # the uninterrupted run, a fixture


@pytest.fixture
def interrupted(tmp_path):
    """An interrupted run (checkpoint at step 20 of 200, frames after it) and its config."""
    cfg = write_config(tmp_path / "c.toml")
    out = tmp_path / "run"
    interrupted_run(cfg, out, at=23)
    return cfg, out


def assert_refused(cfg, out, capsys, match, fix="--force"):
    """One line, exit 2, naming the file and the fix; nothing in ``out`` touched."""
    from dipsim.cli import main

    before = snapshot(out)
    with pytest.raises(InputError, match=match):
        run(cfg, out)
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fix in err, err
    assert snapshot(out) == before


@pytest.mark.parametrize("finished", [False, True])
def test_missing_checkpoint_is_refused_and_the_trajectory_kept(
    reference, interrupted, capsys, finished, tmp_path
):
    cfg, out = interrupted
    if finished:
        cfg, out = reference[0], copy_run(reference[1], tmp_path / "finished")
    (out / CHECKPOINT).unlink()
    assert_refused(
        cfg, out, capsys, r"checkpoint.npz: missing, so the run cannot resume; .* frames"
    )
    assert run(cfg, out, force=True) == 0  # --force is the explicit start over
    assert_same_frames(out / TRAJECTORY, reference[1] / TRAJECTORY)


@pytest.mark.parametrize("damage", ["deleted", "truncated"])
def test_finished_run_without_its_whole_trajectory_is_not_finished(
    reference, tmp_path, capsys, damage
):
    cfg, out = reference[0], copy_run(reference[1], tmp_path / "finished")
    if damage == "deleted":
        (out / TRAJECTORY).unlink()
    else:
        os.truncate(out / TRAJECTORY, (out / TRAJECTORY).stat().st_size // 2)
    why = "it is missing" if damage == "deleted" else "shorter than at its checkpoint"
    assert_refused(cfg, out, capsys, rf"trajectory.gsd: cannot resume \(.*{why}")


@pytest.mark.parametrize("swapped", [CHECKPOINT, TRAJECTORY])
def test_file_of_another_run_is_refused_and_nothing_touched(interrupted, tmp_path, capsys, swapped):
    """Seed 8's checkpoint (step 5, of a trajectory shorter than this run's) or trajectory
    (longer than this run's) put into an interrupted run of seed 7 (same N, phi)."""
    cfg, out = interrupted
    other_cfg = write_config(
        tmp_path / "seed8.toml", {**RAW, "system": {**RAW["system"], "seed": 8}}
    )
    other = tmp_path / "seed8"
    interrupted_run(other_cfg, other, at=8 if swapped == CHECKPOINT else 150)
    sizes = [(d / TRAJECTORY).stat().st_size for d in (out, other)]
    assert sizes[0] > sizes[1] if swapped == CHECKPOINT else sizes[0] < sizes[1]
    (out / swapped).write_bytes((other / swapped).read_bytes())
    why = (
        r"system.seed = 8 there, 7 here"
        if swapped == CHECKPOINT
        else "not the one its checkpoint was taken after"
    )
    fix = "put the file back" if swapped == CHECKPOINT else "--force"
    assert_refused(cfg, out, capsys, rf"(config.toml|trajectory.gsd): .*{why}", fix)


def test_edited_run_directory_config_is_refused_by_run_and_analyze(reference, tmp_path, capsys):
    from dipsim.analysis.run import run_analysis

    cfg, out = reference[0], copy_run(reference[1], tmp_path / "finished")
    for key, value, why in [
        ("t_total", 8.0, r"run.t_total = 8 a/U0 \(400 steps\), but its run finished at step 200"),
        ("dt", 0.01, r"run.dt = 0.02 there, 0.01 here"),
    ]:
        raw = {**RAW, "run": {**RAW["run"], key: value}}
        edited = write_config(tmp_path / f"{key}.toml", raw)
        (out / CONFIG).write_bytes(edited.read_bytes())  # in both files
        fix = "put back run.t_total = 4 there" if key == "t_total" else "put the file back"
        assert_refused(edited, out, capsys, why, fix)
        with pytest.raises(InputError, match=why):
            run_analysis(out, figures=False)
        assert not (out / "analysis").exists()
    (out / CONFIG).write_bytes((reference[1] / CONFIG).read_bytes())
    summary, _ = run_analysis(out, figures=False)
    assert summary["run_finished"] is True
    assert summary["provenance"]["run_config"] == load_config(cfg).to_dict()
