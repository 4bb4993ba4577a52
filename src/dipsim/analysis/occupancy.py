"""Particle occupancy of random cubic cells: P(N), sigma_N vs <N> (docs/model.md §6, paper fig. 6).

A cube of volume V = <N> V_p / phi = <N> L^3 / N_total (V_p = 4/3 pi a^3, phi = N_total V_p / L^3)
holds <N> particles on average. ``n_cells`` cubes per frame are placed uniformly at random in
the periodic box (they wrap), the same centres for every <N>, from a generator seeded with
``seed`` (so repeated analyses agree exactly). A particle is inside when its minimum-image
Chebyshev distance to the centre is at most half the side (periodic k-d tree, p = inf).

Reported for each <N>: the occupancy distribution P(N), the standard deviation sigma_N over all
cells and frames, and the power law sigma_N = A <N>^beta fitted by least squares in
(ln <N>, ln sigma_N). An uncorrelated (Poisson) configuration gives beta = 1/2; with N_total
fixed it is exactly binomial, sigma_N^2 = <N> (1 - <N>/N_total), so keep <N> << N_total.
Errors of sigma_N and beta: jackknife over ``n_groups`` groups of consecutive frames (leaving
each group out in turn), which accounts for the correlation between the <N> values that share
frames.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree
from scipy.stats import poisson

from dipsim.analysis.base import Analysis
from dipsim.errors import InputError
from dipsim.periodic_box import wrap

REPORTED_MEAN_COUNTS = (5.0, 10.0, 15.0, 20.0)


def default_mean_counts(n_values: int = 12, largest: float = 20.0) -> np.ndarray:
    """Log-spaced <N> from 1 to ``largest`` together with the reported 5, 10, 15, 20."""
    grid = np.geomspace(1.0, largest, n_values)
    return np.unique(np.concatenate([grid, [c for c in REPORTED_MEAN_COUNTS if c <= largest]]))


def cell_counts(x, box_length: float, centers, sides) -> np.ndarray:
    """Particles in periodic cubes centred at ``centers`` (C, 3), one row per side in ``sides``.

    One periodic k-d tree query (Chebyshev metric) up to the largest half side gives every
    (cell, particle) distance; a particle at distance d is inside the cubes with side/2 >= d.
    """
    half = 0.5 * np.asarray(sides, dtype=np.float64)
    order = np.argsort(half)
    tree_x = cKDTree(wrap(x, box_length), boxsize=box_length)
    tree_c = cKDTree(wrap(centers, box_length), boxsize=box_length)
    pairs = tree_c.sparse_distance_matrix(tree_x, half.max(), p=np.inf, output_type="ndarray")
    n_cells = len(centers)
    first = np.searchsorted(half[order], pairs["v"], side="left")
    hist = np.bincount(first * n_cells + pairs["i"], minlength=(half.size + 1) * n_cells)
    counts = np.cumsum(hist.reshape(half.size + 1, n_cells)[:-1], axis=0)
    out = np.empty_like(counts)
    out[order] = counts
    return out


def _fit_exponent(mean_counts, sigma):
    beta, log_a = np.polyfit(np.log(mean_counts), np.log(sigma), 1)
    return beta, np.exp(log_a)


class Occupancy(Analysis):
    """Occupancy statistics of random cubic cells in frames (F, N, 3)."""

    def __init__(self, mean_counts=None, n_cells: int = 1000, seed: int = 0, n_groups: int = 10):
        counts = default_mean_counts() if mean_counts is None else np.asarray(mean_counts, float)
        if counts.ndim != 1 or counts.size < 2 or np.any(counts <= 0):
            raise InputError(f"mean_counts = {mean_counts}: need >= 2 positive values")
        if n_cells < 1 or n_groups < 2:
            raise InputError(f"n_cells = {n_cells}, n_groups = {n_groups}: need >= 1 and >= 2")
        self.mean_counts = np.sort(counts)
        self.n_cells = int(n_cells)
        self.seed = int(seed)
        self.n_groups = int(n_groups)

    def compute(self, positions, box_length: float) -> Occupancy:
        x = np.asarray(positions, dtype=np.float64)
        if x.ndim == 2:
            x = x[None]
        if x.ndim != 3 or x.shape[2] != 3:
            raise InputError(f"positions of shape {x.shape}: need (F, N, 3)")
        F, N = x.shape[:2]
        self.side = (self.mean_counts * box_length**3 / N) ** (1.0 / 3.0)
        if self.side[-1] > box_length:
            raise InputError(
                f"mean_counts: largest {self.mean_counts[-1]:g} needs a cell wider than the "
                f"box; at most N = {N}"
            )
        rng = np.random.default_rng(self.seed)
        counts = np.empty((len(self.mean_counts), F, self.n_cells), np.int64)
        for f in range(F):
            centers = rng.uniform(0.0, box_length, (self.n_cells, 3))
            counts[:, f] = cell_counts(x[f], box_length, centers, self.side)
        self.distributions = [np.bincount(c.ravel()) / c.size for c in counts]
        self.sigma = counts.reshape(len(self.mean_counts), -1).std(axis=1)
        self.exponent, self.prefactor = _fit_exponent(self.mean_counts, self.sigma)
        # jackknife over groups of frames: sums of n and n^2 per group
        groups = np.array_split(np.arange(F), min(self.n_groups, F))
        s1 = np.stack([counts[:, g].sum(axis=(1, 2)) for g in groups], axis=1).astype(float)
        s2 = np.stack([(counts[:, g] ** 2).sum(axis=(1, 2)) for g in groups], axis=1).astype(float)
        n = np.array([len(g) * self.n_cells for g in groups], float)
        if len(groups) > 1:
            n_out = n.sum() - n
            mean = (s1.sum(axis=1, keepdims=True) - s1) / n_out
            var = (s2.sum(axis=1, keepdims=True) - s2) / n_out - mean**2
            sig = np.sqrt(np.maximum(var, 0.0))  # (M, G)
            beta = np.array(
                [_fit_exponent(self.mean_counts, sig[:, g])[0] for g in range(sig.shape[1])]
            )
            G = len(groups)
            self.sigma_error = np.sqrt(
                (G - 1) / G * np.sum((sig - sig.mean(axis=1, keepdims=True)) ** 2, axis=1)
            )
            self.exponent_error = float(np.sqrt((G - 1) / G * np.sum((beta - beta.mean()) ** 2)))
        else:
            self.sigma_error = np.full_like(self.sigma, np.nan)
            self.exponent_error = float("nan")
        return self

    def sigma_at(self, mean_count: float) -> tuple[float, float]:
        """sigma_N and its error at one of the computed <N>."""
        k = int(np.argmin(np.abs(self.mean_counts - mean_count)))
        if not np.isclose(self.mean_counts[k], mean_count):
            raise InputError(f"mean_count = {mean_count}: not among {self.mean_counts.tolist()}")
        return float(self.sigma[k]), float(self.sigma_error[k])

    def distribution_at(self, mean_count: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(N, P(N), Poisson(N; <N>)) at one of the computed <N>."""
        k = int(np.argmin(np.abs(self.mean_counts - mean_count)))
        if not np.isclose(self.mean_counts[k], mean_count):
            raise InputError(f"mean_count = {mean_count}: not among {self.mean_counts.tolist()}")
        p = self.distributions[k]
        n = np.arange(p.size)
        return n, p, poisson.pmf(n, self.mean_counts[k])

    def plot(self, ax, mean_count: float = 15.0):
        """P(N) with the Poisson law (dipsim.plotting.plot_occupancy)."""
        from dipsim.plotting import plot_occupancy

        return plot_occupancy(ax, *self.distribution_at(mean_count), mean_count)

    def plot_fluctuations(self, ax):
        """sigma_N versus <N> with the fit (dipsim.plotting.plot_number_fluctuations)."""
        from dipsim.plotting import plot_number_fluctuations

        return plot_number_fluctuations(
            ax, self.mean_counts, self.sigma, self.sigma_error, self.exponent, self.prefactor
        )
