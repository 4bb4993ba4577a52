"""Velocity fluctuations: per-axis standard deviation and mean of velocities (docs/model.md §6).

sigma_a^2 = < (v_a - <v_a>)^2 > over particles and frames. The time series blocked
(Flyvbjerg–Petersen) is the per-frame particle average m2(t) = <(v_a - <v_a>)^2>_particles, whose
mean is sigma_a^2, made from each frame's own mean and variance (:func:`frame_moments`, m2(t) =
var(t) + (mean(t) - <v_a>)^2) so that frames can be read a chunk at a time; the error of sigma_a
follows by the delta method, err(sigma) = err(m2) / (2 sigma). The mean velocity must vanish
(velocities are pairwise antisymmetric, so the sum over particles is zero at every instant):
``mean`` is reported with its block-averaged error and ``max_frame_mean`` is the largest
|<v_a>_particles| of any single frame.

:meth:`VelocityStatistics.compute_mean_squares` takes the series m2(t) itself: dipsim stores, per
frame, sum over particles and over the steps the frame covers of (dx_a / dt)^2 of the actual
displacements (integrator plus excluded volume), whose mean is zero like the velocity's; divided
by N x steps it is that frame's m2, and sigma_a is the standard deviation of the displacement
velocity over every step (docs/model.md "Velocity statistics").
"""

from __future__ import annotations

import copy

import numpy as np

from dipsim.analysis.base import Analysis
from dipsim.analysis.blocking import BlockAverage
from dipsim.errors import InputError


def frame_moments(velocities) -> tuple[np.ndarray, np.ndarray]:
    """Each frame's particle mean and variance per axis, (F, 3) each, of velocities (F, N, 3)."""
    v = np.asarray(velocities, dtype=np.float64)
    mean = v.mean(axis=1)
    return mean, np.mean((v - mean[:, None]) ** 2, axis=1)


class VelocityStatistics(Analysis):
    """Per-axis mean and standard deviation of velocities (F, N, 3), block-averaged errors."""

    def __init__(self, blocking: BlockAverage | None = None):
        self.blocking = blocking or BlockAverage()

    def compute(self, velocities) -> VelocityStatistics:
        v = np.asarray(velocities, dtype=np.float64)
        if v.ndim != 3 or v.shape[2] != 3 or v.shape[0] < 2:
            raise InputError(f"velocities of shape {v.shape}: need (F >= 2, N, 3)")
        return self.compute_moments(*frame_moments(v))

    def compute_moments(self, frame_mean, frame_var) -> VelocityStatistics:
        """From each frame's particle mean and variance (F, 3) (:func:`frame_moments`)."""
        frame_mean, frame_var = np.asarray(frame_mean), np.asarray(frame_var)
        if frame_mean.ndim != 2 or frame_mean.shape[1] != 3 or frame_mean.shape[0] < 2:
            raise InputError(f"frame means of shape {frame_mean.shape}: need (F >= 2, 3)")
        mean_blocks = [copy.copy(self.blocking).compute(m) for m in frame_mean.T]
        self.mean = np.array([b.mean for b in mean_blocks])
        self.mean_error = np.array([b.error for b in mean_blocks])
        self.max_frame_mean = np.abs(frame_mean).max(axis=0)
        return self._standard_deviation(frame_var + (frame_mean - self.mean) ** 2)

    def compute_mean_squares(self, m2) -> VelocityStatistics:
        """Standard deviations from per-frame mean squares m2 (F, 3) of a zero-mean velocity."""
        m2 = np.asarray(m2, dtype=np.float64)
        if m2.ndim != 2 or m2.shape[1] != 3 or m2.shape[0] < 2:
            raise InputError(f"mean squares of shape {m2.shape}: need (F >= 2, 3)")
        return self._standard_deviation(m2)

    def _standard_deviation(self, m2: np.ndarray) -> VelocityStatistics:
        self.variance_blocks = [copy.copy(self.blocking).compute(m) for m in m2.T]
        var = np.array([b.mean for b in self.variance_blocks])
        self.std = np.sqrt(var)
        with np.errstate(invalid="ignore", divide="ignore"):
            self.std_error = np.array([b.error for b in self.variance_blocks]) / (2.0 * self.std)
        return self
