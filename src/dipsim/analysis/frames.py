"""Choosing the frames an analysis uses: the steady state after t_discard, even subsamples, and
how many frames it holds at a time."""

from __future__ import annotations

import numpy as np

from dipsim.errors import InputError

# The memory budget every chunk size of the analyses derives from: the frames read at a time
# (positions and velocities, 48 B per sphere and frame), the look-back of the approach angles
# and the particle columns of the MSD's FFT each take about this much.
CHUNK_BYTES = 64 * 2**20
BYTES_PER_SPHERE_FRAME = 48  # positions and velocities, float64


def chunk_frames(n_particles: int) -> int:
    """Frames of ``n_particles`` spheres held at a time within CHUNK_BYTES."""
    return max(1, int(CHUNK_BYTES // (BYTES_PER_SPHERE_FRAME * max(n_particles, 1))))


def steady_state_start(time, t_discard: float, min_frames: int = 2) -> int:
    """Index of the first frame with time >= t_discard; InputError if < min_frames remain."""
    if not t_discard >= 0:  # a negative (or NaN) t_discard would silently mean "keep every frame"
        raise InputError(f"t_discard = {t_discard:g}: must be >= 0 (a/U0)")
    time = np.asarray(time, dtype=np.float64)
    # frame times are multiples of dt: allow for their rounding
    start = int(np.searchsorted(time, t_discard - 1e-9 * max(1.0, abs(t_discard))))
    if time.size - start < min_frames:
        end = time[-1] if time.size else float("nan")
        raise InputError(
            f"t_discard = {t_discard:g}: the run ends at t = {end:g} and leaves "
            f"{time.size - start} frames after it; need at least {min_frames}"
        )
    return start


def frame_interval(time) -> float:
    """The constant time between frames; InputError if frames are not evenly spaced."""
    dt = np.diff(np.asarray(time, dtype=np.float64))
    if dt.size == 0 or dt[0] <= 0 or not np.allclose(dt, dt[0], rtol=1e-6, atol=0.0):
        raise InputError("trajectory time: frames must be evenly spaced and increasing")
    return float(dt[0])


def subsample(n_frames: int, max_frames: int) -> np.ndarray:
    """At most max_frames frame indices spread evenly over range(n_frames)."""
    if max_frames < 1:
        raise InputError(f"max_frames = {max_frames}: must be at least 1")
    if n_frames <= max_frames:
        return np.arange(n_frames)
    return np.unique(np.linspace(0, n_frames - 1, max_frames).round().astype(np.int64))
