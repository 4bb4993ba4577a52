"""GSD trajectories of dipsim runs (schema 4; schemas 1-3 are read too: ARCHITECTURE.md).

HOOMD conventions, so OVITO, freud and MDAnalysis read the files: box [L, L, L, 0, 0, 0],
float32 positions wrapped into [-L/2, L/2) with int32 image flags, one particle type "A" of
diameter 2 (radius a = 1). dipsim's own per-frame records live under ``log/dipsim/``.

Checkpointing: a GSD file that is killed mid-write cannot be opened again. ``checkpoint_token``
records, right after a flush, the bytes the GSD file layer rewrites in place (the 256-byte
header, the chunk index and the name list, GSD file layer v2) and the file size;
``restore_trajectory`` puts those bytes back and truncates the appended tail, which returns
the file to exactly its state at the checkpoint however it was damaged after it. The token also
holds the writer's contact tracker (schemas 2-4 record contact events across frames) and a
digest of the first and the last frame's chunks (data chunks are never rewritten, so they can be
checked in a damaged file too): ``check_trajectory`` refuses a file that is not the one the
token was taken of (another run's, replaced, truncated) or of another file-layer version, before
anything is written, at a cost that does not grow with the trajectory.

Contacts: schema 1 stored every excluded-volume record (step, i, j, R, Theta: 32 bytes per
contact per step); schema 2 the angle class of each (a byte per contact per step, plus onset and
end events); schema 3 the compact :class:`~dipsim.contact_log.ContactLog` (per step a sparse
histogram of the classes: at most ~500 bytes per step whatever the number of contacts, plus the
events; schema 4 the same contacts). All read back as a ContactLog, schema 1 through the same
:class:`~dipsim.contact_log.ContactTracker` the writer uses, schema 2 through
:func:`~dipsim.contact_log.sparse_histogram`, so every contact statistic is the same from any.

Stress: schema 3 added each frame's summed excluded-volume push moment (``contact_moment``,
3 x 3), schema 4 the particle stress of the sphere moments and DEP virial at the frame
(``particle_stress``, `particle_stress.MOMENT_CONTRIBUTIONS` x 3 x 3; NaN at frames between the
``output.stress_every`` steps).
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import struct
from pathlib import Path

import gsd.fl
import gsd.hoomd
import numpy as np

from dipsim.contact_log import (
    CONTACT_DTYPES,
    CONTACT_FIELDS,
    ContactLog,
    Contacts,
    ContactTracker,
    sparse_histogram,
)
from dipsim.errors import InputError
from dipsim.particle_stress import MOMENT_CONTRIBUTIONS
from dipsim.periodic_box import wrap, wrap_with_images
from dipsim.records import FrameData, Trajectory

SCHEMA_VERSION = 4
READABLE_SCHEMAS = (1, 2, 3, 4)
_LOG = "dipsim/"
_LOG_CHUNK = "log/" + _LOG  # the chunk names of gsd.hoomd's frame.log entries
_FRAME_LOGS = ("time", "min_separation", "ev_iterations", "steps_covered")
_NO_STEP, _NO_RECORDS = np.zeros(1, np.uint64), np.empty(0)  # defaults: step 0, no contacts
# magic, index location/entries, namelist location/entries, schema version, file-layer version
_HEADER = struct.Struct("<QQQQQII")
_HEADER_BYTES = 256
_INDEX_ENTRY = np.dtype(
    [("frame", "<u8"), ("N", "<u8"), ("location", "<i8"), ("M", "<u4"), ("id", "<u2")]
    + [("type", "u1"), ("flags", "u1")]
)
_TYPE_BYTES = (0, 1, 2, 4, 8, 1, 2, 4, 8, 4, 8, 1)  # by gsd type id: uint8 .. double, character
_NAME_BYTES = 64
FILE_LAYER = 2  # the gsd file-layer (major) version whose header and index the token rewrites


_EVENT_CHUNKS = ("onset", "end")
_STRESS_SHAPE = (len(MOMENT_CONTRIBUTIONS), 3, 3)  # particle_stress per frame
_STRESS_SIZE = math.prod(_STRESS_SHAPE)
# per-frame logs of later schemas: (name, first schema, shape per frame)
_OPTIONAL_LOGS = (
    ("displacement_sq", 2, (3,)),
    ("contact_moment", 3, (3, 3)),
    ("particle_stress", 4, _STRESS_SHAPE),
)


class TrajectoryWriter:
    """Append frames to a GSD trajectory; ``metadata`` (JSON-able) goes into frame 0.

    ``append=True`` goes on with a file at its checkpoint; ``token`` is that checkpoint's
    :meth:`checkpoint_token` (its contact tracker). Writes schema SCHEMA_VERSION only (schema 1
    is read: tests/data holds files of it)."""

    def __init__(
        self,
        path,
        box_length: float,
        metadata: dict | None = None,
        append=False,
        token: dict | None = None,
    ):
        self.path = Path(path)
        self.box_length = float(box_length)
        self._tracker_state = token
        self._tracker = None
        self._file = gsd.hoomd.open(self.path, mode="a" if append else "w")
        self._metadata = None if append else {"schema_version": SCHEMA_VERSION, **(metadata or {})}

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __len__(self) -> int:
        return len(self._file)

    def append(self, data: FrameData) -> None:
        L = self.box_length
        x, image = wrap_with_images(np.asarray(data.positions, dtype=np.float64), L)
        n = x.shape[0]
        frame = gsd.hoomd.Frame()
        frame.configuration.step = int(data.step)
        frame.configuration.box = [L, L, L, 0.0, 0.0, 0.0]
        frame.particles.N = n
        frame.particles.types = ["A"]
        frame.particles.typeid = np.zeros(n, np.uint32)
        frame.particles.diameter = np.full(n, 2.0, np.float32)
        frame.particles.position = (x - 0.5 * L).astype(np.float32)
        frame.particles.image = image.astype(np.int32)
        frame.particles.velocity = np.asarray(data.velocities, dtype=np.float32)
        log = frame.log
        log[_LOG + "time"] = np.array([data.time], np.float64)
        log[_LOG + "min_separation"] = np.array([data.min_separation], np.float64)
        log[_LOG + "ev_iterations"] = np.array([data.ev_iterations], np.int32)
        log[_LOG + "steps_covered"] = np.array([data.steps_covered], np.int64)
        for name, values in self._compact(data, n).items():
            log[_LOG + name] = values
        log[_LOG + "displacement_sq"] = np.asarray(data.displacement_sq, np.float64)
        log[_LOG + "contact_moment"] = np.asarray(data.contact_moment, np.float64).reshape(9)
        stress = data.particle_stress
        log[_LOG + "particle_stress"] = (
            np.full(_STRESS_SIZE, np.nan)
            if stress is None
            else np.asarray(stress, np.float64).reshape(_STRESS_SIZE)
        )
        if self._metadata is not None:
            blob = json.dumps(self._metadata, sort_keys=True).encode()
            log[_LOG + "metadata_json"] = np.frombuffer(blob, np.uint8)
            self._metadata = None
        self._file.append(frame)

    def _compact(self, data: FrameData, n: int) -> dict[str, np.ndarray]:
        """Schema-3 contact chunks of a frame: counts and class histograms of its steps, events."""
        if self._tracker is None:
            self._tracker = ContactTracker(n, self._tracker_state)
            if self._tracker_state is None:
                self._tracker.step = int(data.step) - int(data.steps_covered)
        c = data.contacts
        t = self._tracker.add(int(data.step), c.step, c.i, c.j, c.theta, c.R)
        class_count, classes, multiplicity = t.histogram
        chunks = {
            "contact_count": t.count.astype(np.uint32),
            "contact_class_count": class_count,
            "contact_classes": classes,
            "contact_multiplicity": multiplicity,
        }
        for kind, events in zip(_EVENT_CHUNKS, (t.onsets, t.ends), strict=True):
            for name, dtype in zip(CONTACT_FIELDS, CONTACT_DTYPES, strict=True):
                chunks[f"{kind}_{name}"] = np.asarray(getattr(events, name), dtype)
        return chunks

    def flush(self) -> None:
        self._file.flush()

    def checkpoint_token(self) -> dict[str, np.ndarray]:
        """Flush, then snapshot what ``restore_trajectory`` needs (see the module doc) and the
        contact tracker's state."""
        self.flush()
        fd = os.open(self.path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        tracker = {} if self._tracker is None else self._tracker.state()
        if self._tracker is None and self._tracker_state is not None:
            tracker = {k: v for k, v in self._tracker_state.items() if k.startswith("contact_")}
        return {**trajectory_token(self.path), **tracker}

    def close(self) -> None:
        self._file.close()


def _blocks(header: bytes) -> list[tuple[int, int]]:
    _, index_loc, index_n, names_loc, names_n, *_ = _HEADER.unpack_from(header)
    return [(index_loc, index_n * _INDEX_ENTRY.itemsize), (names_loc, names_n * _NAME_BYTES)]


def _file_layer(header: bytes) -> str:
    """The gsd file-layer version a GSD header records ("2.0")."""
    version = _HEADER.unpack_from(header)[-1]
    return f"{version >> 16}.{version & 0xFFFF}"


def _frames_digest(fh, index: np.ndarray) -> np.ndarray:
    """SHA-256 of the index entries and data of the first and the last frame's chunks in
    ``index`` (a token's chunk index), read from the open file ``fh``."""
    entries = np.frombuffer(np.asarray(index, np.uint8).tobytes(), _INDEX_ENTRY)
    entries = entries[entries["location"] > 0]  # unused entries are zero
    digest = hashlib.sha256()
    if len(entries):
        ends = (entries["frame"] == 0) | (entries["frame"] == entries["frame"].max())
        for entry in entries[ends]:
            fh.seek(int(entry["location"]))
            size = int(entry["N"]) * int(entry["M"]) * _TYPE_BYTES[int(entry["type"])]
            digest.update(entry.tobytes())
            digest.update(fh.read(size))
    return np.frombuffer(digest.digest(), np.uint8)


def trajectory_token(path) -> dict[str, np.ndarray]:
    """Snapshot of a flushed GSD file: size, header, chunk index and name list bytes, and the
    digest of its first and last frame. RuntimeError for a file layer the token cannot
    restore."""
    with open(path, "rb") as fh:
        header = fh.read(_HEADER_BYTES)
        if not _file_layer(header).startswith(f"{FILE_LAYER}."):
            raise RuntimeError(
                f"{path}: gsd file layer {_file_layer(header)}; dipsim checkpoints {FILE_LAYER}.x"
            )
        blocks = []
        for loc, size in _blocks(header):
            fh.seek(loc)
            blocks.append(np.frombuffer(fh.read(size), np.uint8))
        frames_digest = _frames_digest(fh, blocks[0])
    n_frames = frame_count(path)
    return {
        "size": np.array(os.path.getsize(path), np.int64),
        "n_frames": np.array(n_frames, np.int64),
        "header": np.frombuffer(header, np.uint8),
        "index": blocks[0],
        "names": blocks[1],
        "frames_digest": frames_digest,
    }


def check_trajectory(path, token: dict[str, np.ndarray]) -> None:
    """RuntimeError unless ``restore_trajectory(path, token)`` would give back the file the
    token was taken of: as long at least, the same file-layer version, the same first and last
    frame (tokens without a frames digest, of checkpoint version 1: the first two checks
    only). Reads the header and two frames; touches nothing."""
    if os.path.getsize(path) < int(token["size"]):
        raise RuntimeError(f"{path}: shorter than at its checkpoint; cannot recover it")
    then = _file_layer(np.asarray(token["header"], np.uint8).tobytes())
    with open(path, "rb") as fh:
        now = _file_layer(fh.read(_HEADER_BYTES))
        if now != then or not then.startswith(f"{FILE_LAYER}."):
            raise RuntimeError(
                f"{path}: gsd file layer {now}, {then} at its checkpoint; dipsim restores "
                f"file layer {FILE_LAYER}.x, to the version of the checkpoint only"
            )
        if "frames_digest" in token and not np.array_equal(
            _frames_digest(fh, token["index"]), token["frames_digest"]
        ):
            raise RuntimeError(
                f"{path}: its first or last frame is not the one its checkpoint was taken "
                "after (a checkpoint or trajectory of another run?)"
            )


def frame_count(path) -> int:
    """Frames of a GSD file; RuntimeError or OSError if it cannot be opened."""
    with gsd.fl.open(path, "r") as f:
        return f.nframes


def restore_trajectory(path, token: dict[str, np.ndarray]) -> int:
    """Return a GSD file to its state when ``token`` was taken; returns the frame count.

    Raises RuntimeError, touching nothing, if :func:`check_trajectory` refuses the file (it was
    damaged before the checkpoint, or is not the checkpoint's).
    """
    check_trajectory(path, token)
    size = int(token["size"])
    header = np.asarray(token["header"], np.uint8).tobytes()
    with open(path, "r+b") as fh:
        fh.truncate(size)
        fh.seek(0)
        fh.write(header)
        for (loc, _), block in zip(_blocks(header), (token["index"], token["names"]), strict=True):
            fh.seek(loc)
            fh.write(np.asarray(block, np.uint8).tobytes())
        fh.flush()
        os.fsync(fh.fileno())
    n_frames = frame_count(path)
    if n_frames != int(token["n_frames"]):
        raise RuntimeError(f"{path}: restored {n_frames} frames, expected {int(token['n_frames'])}")
    return n_frames


def read_metadata(path) -> dict:
    """The JSON metadata of frame 0 (schema, version, commit, seed, config, t_discard)."""
    with gsd.hoomd.open(path, mode="r") as f:
        return json.loads(f[0].log[_LOG + "metadata_json"].tobytes().decode())


def read_trajectory(path, start: int = 0, stop: int | None = None) -> Trajectory:
    """Read frames [start, stop) of a dipsim GSD trajectory (schema 1, 2 or 3) into arrays
    (:meth:`TrajectoryReader.read`). An unknown schema version is an InputError."""
    with TrajectoryReader(path) as reader:
        return reader.read(start, stop)


class TrajectoryReader:
    """A dipsim GSD trajectory open for reading in pieces, so that an analysis holds a bounded
    number of frames at a time: the per-frame scalars of every frame (``step``, ``time``,
    ``steps_covered``, ``displacement_sq``, read once, on first use) and :meth:`read` of any
    frames. The same attributes as a :class:`~dipsim.records.Trajectory`, less its arrays of
    particles; an unknown schema version is an InputError."""

    def __init__(self, path):
        self.path = path
        self._file = gsd.fl.open(str(path), mode="r")
        try:
            blob = self._file.read_chunk(0, _LOG_CHUNK + "metadata_json")
            self.metadata = json.loads(blob.tobytes().decode())
            self.schema = self.metadata.get("schema_version")
            if self.schema not in READABLE_SCHEMAS:
                readable = ", ".join(map(str, READABLE_SCHEMAS))
                raise InputError(
                    f"{path}: trajectory schema version {self.schema!r}; this dipsim "
                    f"(schema {SCHEMA_VERSION}) reads versions {readable}"
                )
            self.n_frames = self._file.nframes
            self.box_length, self.n_particles = self._shape(0)
        except BaseException:
            self._file.close()
            raise

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        self._file.close()

    @property
    def t_discard(self) -> float:
        return float(self.metadata.get("t_discard", 0.0))

    def _chunk(self, frame, name, default=None):
        """HOOMD schema: a chunk a frame lacks is frame 0's, or ``default`` where frame 0 lacks
        it too."""
        for k in (frame, 0):
            if self._file.chunk_exists(k, name):
                return self._file.read_chunk(k, name)
        if default is None:
            raise KeyError(f"{self.path}: no chunk {name} in frame {frame} or frame 0")
        return default

    def _shape(self, frame: int) -> tuple[float, int]:
        if frame >= self.n_frames:
            return float("nan"), 0
        L = float(self._chunk(frame, "configuration/box")[0])
        return L, len(self._chunk(frame, "particles/position"))

    def _logs(self, frames: range) -> dict[str, np.ndarray]:
        """step, the _FRAME_LOGS, displacement_sq (schema >= 2), contact_moment (>= 3) and
        particle_stress (>= 4)."""
        logs = {name: np.empty(len(frames)) for name in _FRAME_LOGS}
        step = np.empty(len(frames), np.int64)
        for t, k in enumerate(frames):
            step[t] = self._chunk(k, "configuration/step", _NO_STEP)[0]
            for name, values in logs.items():
                values[t] = self._chunk(k, _LOG_CHUNK + name)[0]
        logs["step"] = step
        logs["steps_covered"] = logs["steps_covered"].astype(np.int64)
        logs["ev_iterations"] = logs["ev_iterations"].astype(np.int64)
        for name, since, shape in _OPTIONAL_LOGS:
            logs[name] = None
            if self.schema >= since:
                values = [self._chunk(k, _LOG_CHUNK + name) for k in frames]
                logs[name] = np.array(values, np.float64).reshape(len(frames), *shape)
        return logs

    @functools.cached_property
    def _all_logs(self) -> dict[str, np.ndarray]:
        return self._logs(range(self.n_frames))

    @property
    def step(self) -> np.ndarray:
        return self._all_logs["step"]

    @property
    def time(self) -> np.ndarray:
        return self._all_logs["time"]

    @property
    def steps_covered(self) -> np.ndarray:
        return self._all_logs["steps_covered"]

    @property
    def displacement_sq(self) -> np.ndarray | None:
        return self._all_logs["displacement_sq"]

    @property
    def contact_moment(self) -> np.ndarray | None:
        return self._all_logs["contact_moment"]

    @property
    def particle_stress(self) -> np.ndarray | None:
        return self._all_logs["particle_stress"]

    def read(self, start: int = 0, stop: int | None = None) -> Trajectory:
        """Frames [start, stop) into arrays of the final size (peak memory about the result's
        size), with the contacts of the steps the frames cover, as a ContactLog (schema 1:
        rebuilt by a ContactTracker, primed with the frame before ``start``)."""
        frames = range(self.n_frames)[start:stop]
        L, n = self._shape(frames[0] if frames else self.n_frames)
        pos = np.empty((len(frames), n, 3))
        vel = np.empty((len(frames), n, 3))
        zeros = np.zeros((n, 3))  # schema defaults: image, velocity
        for t, k in enumerate(frames):
            image = self._chunk(k, "particles/image", zeros)
            pos[t] = self._chunk(k, "particles/position") + 0.5 * L + image * L
            vel[t] = self._chunk(k, "particles/velocity", zeros)
        logs = self._logs(frames)
        step, covered = logs["step"], logs["steps_covered"]
        first_step = int(step[0] - covered[0]) if frames else 0
        read = {1: _tracked_records, 2: _classed_contacts}.get(self.schema, _compact_contacts)
        return Trajectory(
            step=step,
            time=logs["time"],
            box_length=L,
            positions=pos,
            velocities=vel,
            min_separation=logs["min_separation"],
            ev_iterations=logs["ev_iterations"],
            steps_covered=covered,
            contacts=read(self._chunk, frames, n, first_step, step),
            metadata=self.metadata,
            displacement_sq=logs["displacement_sq"],
            contact_moment=logs["contact_moment"],
            particle_stress=logs["particle_stress"],
        )


def _fill(chunk, frames, prefix: str, names, dtypes) -> dict[str, np.ndarray]:
    """{name: the frames' chunks log/dipsim/<prefix><name> concatenated}, into arrays of the
    final size (a first pass reads the first name's chunks for the length they all share)."""
    sizes = [len(chunk(k, _LOG_CHUNK + prefix + names[0], _NO_RECORDS)) for k in frames]
    ends = np.cumsum([0, *sizes])
    out = {name: np.empty(ends[-1], dtype) for name, dtype in zip(names, dtypes, strict=True)}
    for t, k in enumerate(frames):
        for name, values in out.items():
            values[ends[t] : ends[t + 1]] = chunk(k, _LOG_CHUNK + prefix + name, _NO_RECORDS)
    return out


def _events(chunk, frames) -> tuple[Contacts, Contacts]:
    return tuple(
        Contacts(**_fill(chunk, frames, f"{kind}_", CONTACT_FIELDS, CONTACT_DTYPES))
        for kind in _EVENT_CHUNKS
    )


def _compact_contacts(chunk, frames, n, first_step, step) -> ContactLog:
    """Schema 3: the stored counts, class histograms and events."""
    per_step = _fill(chunk, frames, "contact_", ("count", "class_count"), (np.int64, np.uint8))
    histogram = _fill(chunk, frames, "contact_", ("classes", "multiplicity"), (np.uint8, np.uint32))
    return ContactLog(
        first_step,
        per_step["count"],
        per_step["class_count"],
        histogram["classes"],
        histogram["multiplicity"],
        *_events(chunk, frames),
    )


def _classed_contacts(chunk, frames, n, first_step, step) -> ContactLog:
    """Schema 2: the class of every contact of every step, made a histogram per step."""
    count = _fill(chunk, frames, "contact_", ("count",), (np.int64,))["count"]
    bins = _fill(chunk, frames, "contact_", ("bin",), (np.uint8,))["bin"]  # other lengths
    return ContactLog(first_step, count, *sparse_histogram(count, bins), *_events(chunk, frames))


def _tracked_records(chunk, frames, n, first_step, step) -> ContactLog:
    """Schema 1: the per-step records of each frame through a ContactTracker."""
    tracker = ContactTracker(n)
    tracker.step = first_step

    def records(k):
        return [chunk(k, _LOG_CHUNK + "contact_" + name, _NO_RECORDS) for name in CONTACT_FIELDS]

    if frames and frames[0] > 0:  # the contacts of the step before the first: from its frame
        prime = frames[0] - 1
        s, i, j, R, theta = records(prime)
        last = s == first_step
        tracker.step = first_step - 1
        tracker.add(first_step, s[last], i[last], j[last], theta[last], R[last])
    parts = []
    for t, k in enumerate(frames):
        s, i, j, R, theta = records(k)
        parts.append(tracker.add(int(step[t]), s, i, j, theta, R))
    if not parts:
        return ContactLog(first_step)
    return ContactLog(
        first_step,
        np.concatenate([p.count for p in parts]),
        *(np.concatenate([p.histogram[k] for p in parts]) for k in range(3)),
        Contacts.concatenate([p.onsets for p in parts]),
        Contacts.concatenate([p.ends for p in parts]),
    )


def read_frame(path, frame: int = -1) -> tuple[np.ndarray, float]:
    """Positions in [0, L) and box length of one frame of any HOOMD-schema GSD file."""
    with gsd.hoomd.open(path, mode="r") as f:
        if len(f) == 0:
            raise ValueError(f"{path}: the GSD file has no frames")
        snap = f[frame]
    box = np.asarray(snap.configuration.box, np.float64)
    if not (np.allclose(box[:3], box[0]) and np.allclose(box[3:], 0.0)):
        raise ValueError(f"{path}: box {box.tolist()} is not cubic; dipsim needs a cubic box")
    L = float(box[0])
    x = np.asarray(snap.particles.position, np.float64) + 0.5 * L
    return wrap(x, L), L
