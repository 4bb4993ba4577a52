"""Pair distribution p(r, z) in cylindrical coordinates about each particle (docs/model.md §6;
paper fig. 5).

For every particle (probe) and every other particle at minimum-image separation (x, y, z),
r = sqrt(x^2 + y^2), z along the field. With counts n_bin per bin over F frames,

    p(r, z) = n_bin / (F N rho V_bin),   rho = (N - 1) / L^3,   V_bin = pi (r_2^2 - r_1^2) dz,

so an uncorrelated configuration gives 1 (each of the N probes sees N - 1 others spread over the
box). The cylinder must fit the minimum-image cell: extent <= L/2 in r and |z| (then each image
of a pair is counted once). Errors: the frames are split into ``n_groups`` consecutive groups,
p is computed per group, and the error is the standard deviation of the group values over
sqrt(n_groups) (one level of block averaging; groups of well-separated frames).
Frames may be a subsample: pair statistics of frames a few a/U0 apart are nearly independent.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from dipsim.analysis.base import Analysis
from dipsim.errors import InputError
from dipsim.periodic_box import minimum_image_vectors, wrap


def minimum_image_pairs(x, box_length: float, r_cut: float):
    """All pairs i < j closer than r_cut: (i, j, dx = x_i - x_j minimum image)."""
    x = wrap(x, box_length)
    pairs = cKDTree(x, boxsize=box_length).query_pairs(r_cut, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    dx = x[i] - x[j]
    return i, j, minimum_image_vectors(dx, box_length)


class PairDistribution(Analysis):
    """p(r, z) on a grid 0 <= r < extent, -extent <= z < extent with square bins."""

    def __init__(self, extent: float = 5.0, bin_width: float = 0.1, n_groups: int = 10):
        if extent <= 0 or bin_width <= 0 or bin_width > extent:
            raise InputError(f"extent = {extent}, bin_width = {bin_width}: need 0 < bin <= extent")
        if n_groups < 2:
            raise InputError(f"n_groups = {n_groups}: need at least 2")
        self.extent = float(extent)
        self.bin_width = float(bin_width)
        self.n_groups = int(n_groups)
        n_r = int(round(extent / bin_width))
        self.r_edges = np.linspace(0.0, n_r * bin_width, n_r + 1)
        self.z_edges = np.linspace(-n_r * bin_width, n_r * bin_width, 2 * n_r + 1)

    @property
    def r_centers(self):
        return 0.5 * (self.r_edges[1:] + self.r_edges[:-1])

    @property
    def z_centers(self):
        return 0.5 * (self.z_edges[1:] + self.z_edges[:-1])

    @property
    def bin_volume(self) -> np.ndarray:
        """pi (r_2^2 - r_1^2) dz, shape (n_r, 1)."""
        return (np.pi * np.diff(self.r_edges**2) * np.diff(self.z_edges)[0])[:, None]

    def _frame_counts(self, x, box_length):
        _, _, dx = minimum_image_pairs(x, box_length, np.sqrt(2.0) * self.r_edges[-1])
        n_r, n_z = self.r_edges.size - 1, self.z_edges.size - 1
        ir = np.floor(np.hypot(dx[:, 0], dx[:, 1]) / self.bin_width).astype(np.int64)
        counts = np.zeros(n_r * n_z, np.int64)
        # probe i sees j at +dx, probe j sees i at -dx
        for z in (dx[:, 2], -dx[:, 2]):
            iz = np.floor((z - self.z_edges[0]) / self.bin_width).astype(np.int64)
            ok = (ir < n_r) & (iz >= 0) & (iz < n_z)
            counts += np.bincount(ir[ok] * n_z + iz[ok], minlength=n_r * n_z)
        return counts.reshape(n_r, n_z)

    def compute(self, positions, box_length: float) -> PairDistribution:
        """positions: (F, N, 3), any images; box_length L."""
        x = np.asarray(positions, dtype=np.float64)
        if x.ndim == 2:
            x = x[None]
        if x.ndim != 3 or x.shape[2] != 3 or x.shape[1] < 2:
            raise InputError(f"positions of shape {x.shape}: need (F, N >= 2, 3)")
        if self.r_edges[-1] > 0.5 * box_length * (1.0 + 1e-9):
            raise InputError(f"extent = {self.extent}: must be at most L/2 = {0.5 * box_length:g}")
        F, N = x.shape[:2]
        counts = np.stack([self._frame_counts(f, box_length) for f in x])
        norm = N * (N - 1) / box_length**3 * self.bin_volume
        self.counts = counts.sum(axis=0)
        self.n_frames = F
        self.p = self.counts / (F * norm)
        groups = np.array_split(np.arange(F), min(self.n_groups, F))
        if len(groups) > 1:
            per_group = np.stack([counts[g].sum(axis=0) / (len(g) * norm) for g in groups])
            self.p_error = per_group.std(axis=0, ddof=1) / np.sqrt(len(groups))
        else:
            self.p_error = np.full_like(self.p, np.nan)
        return self

    def isotropic_average(self, edges) -> np.ndarray:
        """g(R) on spherical shells ``edges``: volume-weighted mean of p over the (r, z) bins
        whose centre lies in each shell (compare with a radial distribution function)."""
        edges = np.asarray(edges, dtype=np.float64)
        R = np.hypot(self.r_centers[:, None], self.z_centers[None, :])
        vol = np.broadcast_to(self.bin_volume, self.p.shape)
        shell = np.digitize(R, edges) - 1
        inside = (shell >= 0) & (shell < edges.size - 1)
        num = np.bincount(shell[inside], (self.p * vol)[inside], minlength=edges.size - 1)
        den = np.bincount(shell[inside], vol[inside], minlength=edges.size - 1)
        return num / den

    def plot(self, ax, **kwargs):
        """Colour map of p(r, z) (dipsim.plotting.plot_pair_distribution)."""
        from dipsim.plotting import plot_pair_distribution

        return plot_pair_distribution(ax, self.r_edges, self.z_edges, self.p, **kwargs)
