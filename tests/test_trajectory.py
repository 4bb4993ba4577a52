"""GSD schema round trip, HOOMD conventions, and checkpoint restore after damage."""

import dataclasses
import os
import shutil
from pathlib import Path

import gsd.hoomd
import numpy as np
import pytest

from dipsim.contact_log import ContactLog, Contacts
from dipsim.records import FrameData
from dipsim.trajectory import (
    SCHEMA_VERSION,
    TrajectoryReader,
    TrajectoryWriter,
    read_frame,
    read_metadata,
    read_trajectory,
    restore_trajectory,
    trajectory_token,
)

L = 7.5


def _records(rng, steps, n):
    """Contact records of consecutive steps: pairs that persist for a while (each stays with
    probability 0.7 per step), some recorded twice in a step, Theta drifting."""
    on = {}
    out = []
    for s in steps:
        on = {p: t + rng.normal(0, 0.01) for p, t in on.items() if rng.random() < 0.7}
        for _ in range(int(rng.integers(0, 3))):
            a, b = rng.choice(n, 2, replace=False)
            on.setdefault((int(a), int(b)), rng.uniform(0, np.pi / 2))
        pairs = list(on) + list(on)[:1]  # the first pair twice: one contact
        for a, b in pairs:
            out.append(
                (s, a, b, rng.uniform(1.99, 2.005), float(np.clip(on[(a, b)], 0, np.pi / 2)))
            )
    step, i, j, R, theta = (np.array(c) for c in zip(*out, strict=True)) if out else [[]] * 5
    return Contacts(
        step=np.asarray(step, np.int64),
        i=np.asarray(i, np.uint32),
        j=np.asarray(j, np.uint32),
        R=np.asarray(R, np.float64),
        theta=np.asarray(theta, np.float64),
    )


def _frames(rng, n=20, count=6, every=10):
    x = rng.uniform(-3 * L, 3 * L, (n, 3))  # unwrapped, several images away
    records = _records(rng, range(1, every * (count - 1) + 1), n)
    out = []
    for k in range(count):
        x = x + rng.normal(0, 0.5, x.shape)
        mine = (records.step > every * (k - 1)) & (records.step <= every * k)
        contacts = Contacts(*(getattr(records, f)[mine] for f in ("step", "i", "j", "R", "theta")))
        out.append(
            FrameData(
                step=every * k,
                time=0.1 * k,
                positions=x.copy(),
                velocities=rng.normal(size=x.shape),
                min_separation=2.0 + k,
                ev_iterations=k,
                steps_covered=every if k else 0,
                contacts=contacts,
            )
        )
    return out


def _log_fields(log):
    """A ContactLog as {field: array}, events flattened."""
    out = {"first_step": np.array(log.first_step), "count": log.count}
    out |= {k: getattr(log, k) for k in ("class_count", "classes", "multiplicity")}
    for kind in ("onsets", "ends"):
        for name in ("step", "i", "j", "theta", "R"):
            out[f"{kind}.{name}"] = getattr(getattr(log, kind), name)
    return out


def assert_same_log(a, b):
    fa, fb = _log_fields(a), _log_fields(b)
    for key in fa:
        np.testing.assert_array_equal(fa[key], fb[key], err_msg=key)
        assert fa[key].dtype == fb[key].dtype, key


def _write(path, frames, **meta):
    with TrajectoryWriter(path, L, metadata=meta) as w:
        for fr in frames:
            w.append(fr)


def test_round_trip(tmp_path, rng):
    frames = [
        dataclasses.replace(
            f,
            contact_moment=rng.normal(size=(3, 3)),
            particle_stress=rng.normal(size=(3, 3, 3)) if k % 2 else None,
        )
        for k, f in enumerate(_frames(rng))
    ]
    path = tmp_path / "t.gsd"
    _write(path, frames, seed=3, t_discard=0.2)
    traj = read_trajectory(path)
    assert traj.box_length == L and traj.n_particles == 20
    np.testing.assert_array_equal(traj.step, [f.step for f in frames])
    np.testing.assert_array_equal(traj.time, [f.time for f in frames])
    # float32 storage of wrapped positions: error ~ 2^-24 * L/2 per coordinate
    want = np.array([f.positions for f in frames])
    np.testing.assert_allclose(traj.positions, want, rtol=0, atol=4 * L * 2.0**-24)
    np.testing.assert_allclose(
        traj.velocities, [f.velocities for f in frames], rtol=2.0**-23, atol=1e-30
    )
    c = Contacts.concatenate([f.contacts for f in frames])
    assert_same_log(traj.contacts, ContactLog.of_records(20, 0, 50, c.step, c.i, c.j, c.theta, c.R))
    assert len(traj.contacts.onsets) > 0 and len(traj.contacts.ends) > 0
    np.testing.assert_array_equal(traj.ev_iterations, np.arange(6))
    assert traj.t_discard == 0.2
    assert read_metadata(path)["seed"] == 3
    assert read_metadata(path)["schema_version"] == SCHEMA_VERSION == 4
    np.testing.assert_array_equal(traj.contact_moment, [f.contact_moment for f in frames])
    np.testing.assert_array_equal(traj.read(2, 4).contact_moment, traj.contact_moment[2:4])
    # the frames without a stress evaluation hold NaN, the others their values exactly
    stress = [
        np.full((3, 3, 3), np.nan) if f.particle_stress is None else f.particle_stress
        for f in frames
    ]
    np.testing.assert_array_equal(traj.particle_stress, stress)
    np.testing.assert_array_equal(traj.read(1, 3).particle_stress, traj.particle_stress[1:3])
    for schema in (1, 2):  # written before the contact stress
        assert read_trajectory(DATA / f"schema{schema}_records.gsd").contact_moment is None
    for schema in (1, 2, 3):  # written before the particle stress
        assert read_trajectory(DATA / f"schema{schema}_records.gsd").particle_stress is None


DATA = Path(__file__).parent / "data"  # the schema-1, -2, -3 files, their provenance: README.md


@pytest.mark.parametrize("schema", [1, 2, 3])
@pytest.mark.parametrize(("start", "stop"), [(0, None), (2, 5), (1, 2), (3, None)])
def test_every_schema_gives_the_same_contact_log(tmp_path, rng, schema, start, stop):
    """The frames of the schema-1, -2 and -3 fixtures, written now in schema 4, read back as
    the same ContactLog, whole or in slices (schema 1 rebuilt through the tracker, primed with
    the frame before the slice; schema 2's class per contact made a histogram per step)."""
    _write(tmp_path / "3.gsd", _frames(rng, count=8))
    old = read_trajectory(DATA / f"schema{schema}_records.gsd", start, stop)
    new = read_trajectory(tmp_path / "3.gsd", start, stop)
    assert old.metadata["schema_version"] == schema
    assert new.metadata["schema_version"] == SCHEMA_VERSION
    assert_same_log(old.contacts, new.contacts)
    assert old.contacts.first_step == 10 * max(start - 1, 0)
    assert new.contacts.last_step == old.step[-1]
    assert new.contacts.multiplicity.sum() == new.contacts.count.sum() > 0


@pytest.mark.parametrize(
    "name",
    [f"schema{k}_{kind}.gsd" for k in (1, 2) for kind in ("records", "synthetic")]
    + ["schema3_records.gsd", "schema 4"],
)
@pytest.mark.parametrize("size", [1, 3])
def test_a_reader_in_chunks_gives_the_whole_trajectory(tmp_path, rng, name, size):
    """Chunks of frames read one after another (and slices of the trajectory read whole) hold
    its positions, velocities, per-frame records, contact counts, angle classes and onsets:
    what the streaming analyses read (a chunk's ends are those its frames record)."""
    path = DATA / name
    if name == "schema 4":
        path = tmp_path / "4.gsd"
        _write(path, _frames(rng, count=8))
    whole = read_trajectory(path)
    with TrajectoryReader(path) as reader:
        for key in ("step", "time", "steps_covered", "displacement_sq", "contact_moment"):
            np.testing.assert_array_equal(getattr(reader, key), getattr(whole, key), err_msg=key)
        assert (reader.n_particles, reader.box_length) == (whole.n_particles, whole.box_length)
        for pieces in (
            [reader.read(a, a + size) for a in range(0, reader.n_frames, size)],
            [whole.read(a, a + size) for a in range(0, len(whole.step), size)],
        ):
            for key in ("positions", "velocities", "step", "time", "steps_covered"):
                got = np.concatenate([getattr(p, key) for p in pieces])
                np.testing.assert_array_equal(got, getattr(whole, key), err_msg=key)
            logs = [p.contacts for p in pieces]
            assert [g.first_step for g in logs[1:]] == [g.last_step for g in logs[:-1]]
            assert logs[0].first_step == whole.contacts.first_step
            np.testing.assert_array_equal(
                np.concatenate([g.count for g in logs]), whole.contacts.count
            )
            for key in ("class_count", "classes", "multiplicity"):
                got = np.concatenate([getattr(g, key) for g in logs])
                np.testing.assert_array_equal(got, getattr(whole.contacts, key), err_msg=key)
            onsets = Contacts.concatenate([g.onsets for g in logs])
            for key in ("step", "i", "j", "theta", "R"):
                want = getattr(whole.contacts.onsets, key)
                np.testing.assert_array_equal(getattr(onsets, key), want, err_msg=key)
    assert len(whole.contacts.onsets) > 0


def test_contact_statistics_equal_from_every_schema(tmp_path):
    """The synthetic frames of the schema-1 and schema-2 fixtures, written now in schema 3:
    every contact statistic of the analysis is the same number."""
    from dipsim.analysis.summary import AnalysisParameters, summarize
    from dipsim.analysis.synthetic import ou_frames

    frames = ou_frames(40, 400, L, every=5, dt=0.01, contact_rate=3.0, seed=2)
    _write(tmp_path / "3.gsd", frames, t_discard=1.0)
    params = AnalysisParameters()
    paths = (DATA / "schema1_synthetic.gsd", DATA / "schema2_synthetic.gsd", tmp_path / "3.gsd")
    one, two, three = (summarize(read_trajectory(path), params)[0] for path in paths)
    keys = [k for k in one if "contact" in k or "fraction" in k]
    assert len(keys) >= 7
    for key in keys:
        assert one[key] == two[key] == three[key], key


def test_a_slice_reads_those_frames_only(tmp_path, rng):
    """read_trajectory(path, 2, 5) is frames 2..4 of the whole read, contacts included; the
    frame-by-frame reader agrees with gsd.hoomd's own frames (a chunk a frame lacks is frame
    0's; the writer leaves out what equals it, e.g. frame 0's step 0)."""
    frames = _frames(rng)
    frames[3] = dataclasses.replace(frames[3], velocities=frames[0].velocities)
    path = tmp_path / "t.gsd"
    _write(path, frames)
    whole, part = read_trajectory(path), read_trajectory(path, 2, 5)
    np.testing.assert_array_equal(part.positions, whole.positions[2:5])
    np.testing.assert_array_equal(part.step, whole.step[2:5])
    w, c = whole.contacts, part.contacts  # frames 2..4 cover steps 11..40
    assert (c.first_step, c.last_step) == (10, 40)
    np.testing.assert_array_equal(c.count, w.count[10:40])
    off = w.offsets()
    np.testing.assert_array_equal(c.classes, w.classes[off[10] : off[40]])
    np.testing.assert_array_equal(c.multiplicity, w.multiplicity[off[10] : off[40]])
    keep = (w.onsets.step > 10) & (w.onsets.step <= 40)
    np.testing.assert_array_equal(c.onsets.theta, w.onsets.theta[keep])
    with gsd.hoomd.open(path) as f:
        for k, snap in enumerate(f):
            np.testing.assert_array_equal(whole.velocities[k], snap.particles.velocity)
            assert whole.step[k] == snap.configuration.step


def test_hoomd_conventions(tmp_path, rng):
    path = tmp_path / "t.gsd"
    _write(path, _frames(rng))
    with gsd.hoomd.open(path, "r") as f:
        snap = f[2]
        assert list(snap.configuration.box) == [L, L, L, 0, 0, 0]
        assert snap.particles.types == ["A"]
        assert np.all(snap.particles.position >= -L / 2) and np.all(snap.particles.position < L / 2)
    x, box = read_frame(path, 2)
    assert box == L and np.all((x >= 0) & (x < L))


def test_read_frame_rejects_non_cubic_box(tmp_path):
    path = tmp_path / "nc.gsd"
    with gsd.hoomd.open(path, "w") as f:
        fr = gsd.hoomd.Frame()
        fr.configuration.box = [5, 6, 5, 0, 0, 0]
        fr.particles.N = 1
        fr.particles.position = np.zeros((1, 3), np.float32)
        f.append(fr)
    with pytest.raises(ValueError, match="not cubic"):
        read_frame(path)


@pytest.mark.parametrize("extra_frames", [1, 3, 40])
@pytest.mark.parametrize("damage", ["none", "truncate_tail", "truncate_last_byte"])
def test_restore_after_damage(tmp_path, rng, extra_frames, damage):
    frames = _frames(rng, n=50, count=4 + extra_frames)
    path = tmp_path / "t.gsd"
    w = TrajectoryWriter(path, L)
    for fr in frames[:4]:
        w.append(fr)
    token = w.checkpoint_token()
    for fr in frames[4:]:
        w.append(fr)
    w.flush()
    killed = tmp_path / "killed.gsd"  # the file as a killed process leaves it
    shutil.copy(path, killed)
    w.close()
    size = os.path.getsize(killed)
    if damage == "truncate_tail":
        os.truncate(killed, int(token["size"]) + (size - int(token["size"])) // 2)
    elif damage == "truncate_last_byte":
        os.truncate(killed, size - 1)
    assert restore_trajectory(killed, token) == 4
    back = read_trajectory(killed)
    np.testing.assert_array_equal(back.step, [f.step for f in frames[:4]])
    # appending after the restore continues the file cleanly
    with TrajectoryWriter(killed, L, append=True, token=token) as w2:
        w2.append(frames[4])
    again = read_trajectory(killed)
    np.testing.assert_array_equal(again.step, [f.step for f in frames[:5]])
    # the contacts go on as if never interrupted (the tracker came back with the token)
    _write(tmp_path / "whole.gsd", frames[:5])
    assert_same_log(again.contacts, read_trajectory(tmp_path / "whole.gsd").contacts)


def test_restore_refuses_file_shorter_than_checkpoint(tmp_path, rng):
    path = tmp_path / "t.gsd"
    w = TrajectoryWriter(path, L)
    for fr in _frames(rng, count=3):
        w.append(fr)
    token = w.checkpoint_token()
    w.close()
    os.truncate(path, int(token["size"]) - 10)
    with pytest.raises(RuntimeError, match="cannot recover"):
        restore_trajectory(path, token)


@pytest.mark.parametrize("longer", [False, True])
def test_restore_refuses_another_runs_trajectory_and_touches_nothing(tmp_path, rng, longer):
    mine, other = tmp_path / "mine.gsd", tmp_path / "other.gsd"
    _write(mine, _frames(rng, count=3))
    token = trajectory_token(mine)
    _write(other, _frames(rng, count=6 if longer else 3))  # same N, other frames
    before = other.read_bytes()
    with pytest.raises(RuntimeError, match="not the one its checkpoint was taken after"):
        restore_trajectory(other, token)
    assert other.read_bytes() == before
    assert restore_trajectory(mine, token) == 3


def _set_file_layer(path, major):
    """Write another gsd file-layer version into a GSD header (uint32 at byte 44)."""
    with open(path, "r+b") as fh:
        fh.seek(44)
        fh.write((major << 16).to_bytes(4, "little"))


def test_restore_refuses_another_gsd_file_layer_and_touches_nothing(tmp_path, rng):
    path = tmp_path / "t.gsd"
    _write(path, _frames(rng, count=3))
    token = trajectory_token(path)
    _set_file_layer(path, 3)
    before = path.read_bytes()
    with pytest.raises(RuntimeError, match=r"gsd file layer 3.0, 2\.\d+ at its checkpoint"):
        restore_trajectory(path, token)
    assert path.read_bytes() == before
    with pytest.raises(RuntimeError, match=r"gsd file layer 3.0; dipsim checkpoints 2.x"):
        trajectory_token(path)


def test_a_trajectory_of_an_unknown_schema_is_refused(tmp_path, rng):
    from dipsim.errors import InputError

    path = tmp_path / "future.gsd"
    _write(path, _frames(rng, count=2))
    with TrajectoryWriter(path, L, metadata={}) as w:  # rewrite with a future version
        w._metadata["schema_version"] = 9
        for fr in _frames(rng, count=2):
            w.append(fr)
    with pytest.raises(InputError, match=r"trajectory schema version 9; .* reads versions 1, 2"):
        read_trajectory(path)
