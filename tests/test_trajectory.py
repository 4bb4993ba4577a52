"""GSD schema round trip, HOOMD conventions, and checkpoint restore after damage."""

import dataclasses
import os
import shutil

import gsd.hoomd
import numpy as np
import pytest

from dipsim.trajectory import (
    Contacts,
    FrameData,
    TrajectoryWriter,
    read_frame,
    read_metadata,
    read_trajectory,
    restore_trajectory,
    wrap,
)

L = 7.5


def _frames(rng, n=20, count=6):
    x = rng.uniform(-3 * L, 3 * L, (n, 3))  # unwrapped, several images away
    out = []
    for k in range(count):
        x = x + rng.normal(0, 0.5, x.shape)
        m = int(rng.integers(0, 4))
        contacts = Contacts(
            step=np.full(m, 10 * k, np.int64),
            i=rng.integers(0, n, m).astype(np.uint32),
            j=rng.integers(0, n, m).astype(np.uint32),
            R=rng.uniform(1.99, 2.005, m),
            theta=rng.uniform(0, np.pi / 2, m),
        )
        out.append(
            FrameData(
                step=10 * k,
                time=0.1 * k,
                positions=x.copy(),
                velocities=rng.normal(size=x.shape),
                min_separation=2.0 + k,
                ev_iterations=k,
                steps_covered=10 if k else 0,
                contacts=contacts,
            )
        )
    return out


def _write(path, frames, **meta):
    with TrajectoryWriter(path, L, metadata=meta) as w:
        for fr in frames:
            w.append(fr)


def test_wrap_is_exact_inverse(rng):
    x = rng.uniform(-100, 100, (1000, 3))
    w, image = wrap(x, L)
    assert np.all((w >= 0) & (w < L))
    np.testing.assert_allclose(w + image * L, x, rtol=0, atol=1e-12)
    w, image = wrap(np.array([[-1e-18, 0.0, L]]), L)
    assert np.all(w < L) and np.all(w >= 0)


def test_round_trip(tmp_path, rng):
    frames = _frames(rng)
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
    allc = Contacts.concatenate([f.contacts for f in frames])
    for name in ("step", "i", "j", "R", "theta"):
        np.testing.assert_array_equal(getattr(traj.contacts, name), getattr(allc, name))
    np.testing.assert_array_equal(traj.ev_iterations, np.arange(6))
    assert traj.t_discard == 0.2
    assert read_metadata(path)["seed"] == 3
    assert read_metadata(path)["schema_version"] == 1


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
    keep = (whole.contacts.step >= 20) & (whole.contacts.step <= 40)
    np.testing.assert_array_equal(part.contacts.theta, whole.contacts.theta[keep])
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
    with TrajectoryWriter(killed, L, append=True) as w2:
        w2.append(frames[4])
    np.testing.assert_array_equal(read_trajectory(killed).step, [f.step for f in frames[:5]])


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
