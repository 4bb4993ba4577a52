"""Unwrapped positions turned particle-major on a scratch file, for the MSD of a run longer than
memory: the FFT over time wants each particle's whole series, the trajectory gives whole frames.

One pass appends the frames a chunk at a time (:meth:`ColumnFile.append`); the file holds, per
axis, the N particle columns in blocks of ``width`` columns, each block time-major (T, width),
so a block reads back as the array the FFT takes (:meth:`ColumnFile.blocks`). Plain
``os.pwrite`` / ``os.preadv`` at offsets, not ``np.memmap``, whose pages would count as resident
memory. The file lives in a temporary directory (beside the run, else TMPDIR) removed on close,
also on error.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

_VALUE = 8  # bytes of a float64


class ColumnFile:
    """T frames of N particles' unwrapped positions, read back axis by axis in blocks of
    ``width`` particle columns (T, width); a context manager that removes the file."""

    def __init__(self, n_frames: int, n_particles: int, width: int, directory=None):
        self.T, self.N, self.width = int(n_frames), int(n_particles), max(1, int(width))
        directory = None if directory is None or not os.access(directory, os.W_OK) else directory
        self._dir = tempfile.TemporaryDirectory(prefix="dipsim-msd-", dir=directory)
        try:
            self.path = Path(self._dir.name) / "columns.f8"
            self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o600)
        except BaseException:
            self._dir.cleanup()
            raise
        self.frames = 0  # appended so far

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        os.close(self._fd)
        self._dir.cleanup()

    def _spans(self):
        """(axis, first column, width) of every block, in file order."""
        for axis in range(3):
            for c in range(0, self.N, self.width):
                yield axis, c, min(self.width, self.N - c)

    def _offset(self, axis: int, column: int) -> int:
        return (axis * self.N + column) * self.T * _VALUE

    def append(self, positions) -> None:
        """The next frames (n, N, 3), after those appended before."""
        x = np.asarray(positions, np.float64)
        n = len(x)
        if self.frames + n > self.T or x.shape[1:] != (self.N, 3):
            raise ValueError(f"frames of shape {x.shape} beyond ({self.T}, {self.N}, 3)")
        for axis, c, w in self._spans():
            block = np.ascontiguousarray(x[:, c : c + w, axis])
            done = os.pwrite(self._fd, block, self._offset(axis, c) + self.frames * w * _VALUE)
            if done != block.nbytes:
                raise OSError(f"{self.path}: wrote {done} of {block.nbytes} bytes")
        self.frames += n

    def blocks(self, axis: int) -> Iterator[np.ndarray]:
        """The columns of one axis, (T, width) blocks in particle order (every frame appended)."""
        if self.frames != self.T:
            raise ValueError(f"{self.frames} of {self.T} frames written")
        for a, c, w in self._spans():
            if a == axis:
                block = np.empty((self.T, w))
                done = os.preadv(self._fd, [memoryview(block).cast("B")], self._offset(a, c))
                if done != block.nbytes:
                    raise OSError(f"{self.path}: read {done} of {block.nbytes} bytes")
                yield block
