"""Time-averaged minimum separation: each particle's nearest-neighbour distance (docs/model.md §6).

d_min = < min_{j != i} |x_i - x_j| >, minimum image, averaged over particles and frames. The
per-frame particle average is blocked (Flyvbjerg–Petersen) for the standard error. Frames may be
a subsample (dipsim.analysis.frames.subsample): thinning a stationary series leaves the mean
unbiased and blocking takes care of what correlation remains.
"""

from __future__ import annotations

import copy

import numpy as np
from scipy.spatial import cKDTree

from dipsim.analysis.base import Analysis
from dipsim.analysis.blocking import BlockAverage
from dipsim.errors import InputError
from dipsim.periodic_box import wrap


def nearest_neighbor_distances(x, box_length: float) -> np.ndarray:
    """Distance from each particle to its nearest neighbour (periodic cube, minimum image)."""
    x = wrap(x, box_length)
    if x.shape[0] < 2:
        raise InputError(f"positions: {x.shape[0]} particle(s); need at least 2")
    d, _ = cKDTree(x, boxsize=box_length).query(x, k=2)
    return d[:, 1]


class MinimumSeparation(Analysis):
    """Mean nearest-neighbour distance over particles and frames (F, N, 3), with its error."""

    def __init__(self, blocking: BlockAverage | None = None):
        self.blocking = blocking or BlockAverage()

    def compute(self, positions, box_length: float) -> MinimumSeparation:
        x = np.asarray(positions, dtype=np.float64)
        if x.ndim != 3 or x.shape[2] != 3 or x.shape[0] < 2:
            raise InputError(f"positions of shape {x.shape}: need (F >= 2, N, 3)")
        self.per_frame = np.array([nearest_neighbor_distances(f, box_length).mean() for f in x])
        self.block = copy.copy(self.blocking).compute(self.per_frame)
        self.mean = self.block.mean
        self.error = self.block.error
        return self
