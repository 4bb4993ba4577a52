"""Mean-square displacement per axis and the diffusivities D_ii = slope / 2 (docs/model.md §6).

MSD over all time origins by FFT (Kneller et al., Comput. Phys. Commun. 91, 191 (1995);
Calandrini et al., Collection SFN 12, 201 (2011)): for a series r(t), t = 0..T-1,

    MSD(m) = 1/(T - m) sum_{t=0}^{T-1-m} (r(t+m) - r(t))^2 = S1(m) - 2 S2(m),
    S2(m) = 1/(T - m) sum_t r(t) r(t+m)           (autocorrelation, by zero-padded FFT)
    S1(m) = 1/(T - m) sum_{t=0}^{T-1-m} [r(t)^2 + r(t+m)^2]   (cumulative sums),

averaged over particles, O(N T log T). The columns come in batches of ``fft_columns(T)``
(within frames.CHUNK_BYTES); ``compute_columns`` takes them from anywhere, e.g. a scratch file
(:class:`~dipsim.analysis.columns.ColumnFile`) when the positions of a run do not fit in memory.

Diffusive window (unless given): the local slope alpha = d ln MSD / d ln t is taken between
successive lags of a log-spaced grid (6 per decade). The window ends at the largest lag used,
``max_lag_fraction`` of the steady-state duration, and starts at the smallest grid lag from which
|alpha - 1| <= ``slope_tolerance`` holds at every larger grid lag, for all three axes. If no such
start exists at or below half the end lag, ``window_found`` is False and the upper half
[end/2, end] is used (the diffusivities are then not diffusive and must not be trusted).

Diffusivity and its error. The slope is the least-squares slope of MSD(tau) against tau over the
lags tau_k in the window, weights w_k = (tau_k - <tau>) / sum_j (tau_j - <tau>)^2 (sum_k w_k = 0),
evaluated with the time origins common to all those lags:

    slope = < s(t0) >_{t0},   s(t0) = sum_k w_k < (r(t0 + tau_k) - r(t0))^2 >_particles.

This mean of the per-origin estimator s(t0) is the estimator of D = slope / 2, and s(t0) is a
stationary series correlated over about the window length plus the velocity correlation time, so
its block-averaged (Flyvbjerg–Petersen) standard error is the standard error of the diffusivity:
blocking the series of per-origin estimates accounts for the overlap of displacements from
nearby origins, which a naive error over origins or lags ignores. Because sum_k w_k = 0,
s(t0) = sum_k w_k <r^2>(t0 + tau_k) - 2 <r(t0) sum_k w_k r(t0 + tau_k)>, a correlation with the
weights done by FFT in O(N T log T). Blocking needs the steady state to be many window lengths
long; keep ``max_lag_fraction`` small.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Iterable, Iterator

import numpy as np
import scipy.fft
from scipy.signal import fftconvolve

from dipsim.analysis import frames
from dipsim.analysis.base import Analysis
from dipsim.analysis.blocking import BlockAverage
from dipsim.errors import InputError

_GRID_PER_DECADE = 6
# Working bytes of an FFT batch per value of its (T, n) block: the block and its centred copy,
# the zero-padded (2T) spectrum and its power, the 2T-long correlation (measured peak ~100 B)
FFT_BYTES_PER_VALUE = 128


def fft_columns(n_frames: int) -> int:
    """Columns of ``n_frames`` values an FFT batch takes within CHUNK_BYTES."""
    return max(1, int(frames.CHUNK_BYTES // (FFT_BYTES_PER_VALUE * max(n_frames, 1))))


def column_batches(r) -> Iterator[np.ndarray]:
    """The columns of r (T, N) in batches of fft_columns(T)."""
    r = np.asarray(r, dtype=np.float64)
    width = fft_columns(r.shape[0])
    for c in range(0, r.shape[1], width):
        yield r[:, c : c + width]


def msd_fft(r) -> np.ndarray:
    """MSD(m), m = 0..T-1, of series r (T, N) averaged over the N columns, all origins."""
    r = np.asarray(r, dtype=np.float64)
    return msd_of_columns(column_batches(r), r.shape[0])


def msd_of_columns(batches, T: int) -> np.ndarray:
    """:func:`msd_fft` of the columns of ``batches``, (T, n) arrays."""
    nfft = scipy.fft.next_fast_len(2 * T, real=True)
    count = T - np.arange(T)
    s2 = np.zeros(T)
    sq = np.zeros(T)
    n = 0
    for block in batches:
        n += block.shape[1]
        block = block - block.mean(axis=0)
        f = scipy.fft.rfft(block, n=nfft, axis=0)
        s2 += scipy.fft.irfft(f.real**2 + f.imag**2, n=nfft, axis=0)[:T].sum(axis=1)
        sq += np.einsum("tn,tn->t", block, block)
    csum = np.concatenate([[0.0], np.cumsum(sq)])
    # sum_{t=0}^{T-1-m} sq(t) + sum_{t=m}^{T-1} sq(t)
    s1 = csum[T - np.arange(T)] + (csum[T] - csum[np.arange(T)])
    return (s1 - 2.0 * s2) / (count * n)


def per_origin_slope(r, weights) -> np.ndarray:
    """s(t0) = sum_k w_k <(r(t0+k) - r(t0))^2>_columns for t0 = 0..T-K (K = len(weights)).

    ``weights`` (K,) must sum to zero; r is (T, N).
    """
    r = np.asarray(r, dtype=np.float64)
    return per_origin_slope_of_columns(column_batches(r), weights, r.shape[0])


def per_origin_slope_of_columns(batches, weights, T: int) -> np.ndarray:
    """:func:`per_origin_slope` of the columns of ``batches``, (T, n) arrays."""
    w = np.asarray(weights, dtype=np.float64)
    K = w.size
    h = w[::-1]
    mean_sq = np.zeros(T)
    cross = np.zeros(T - K + 1)
    n = 0
    for block in batches:
        n += block.shape[1]
        block = block - block.mean(axis=0)
        mean_sq += np.einsum("tn,tn->t", block, block)
        corr = fftconvolve(block, h[:, None], mode="valid", axes=0)  # sum_k w_k r(t0 + k)
        cross += np.einsum("tn,tn->t", block[: cross.size], corr)
    lead = fftconvolve(mean_sq, h, mode="valid")
    return (lead - 2.0 * cross) / n


def local_slopes(lag_time, msd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grid lags (indices), their times and d ln MSD / d ln t between successive grid lags.

    ``msd`` is (T,) or (T, n_axes); the slope at grid point g is taken from g-1 to g.
    """
    T = len(lag_time)
    grid = np.unique(np.geomspace(1, T - 1, int(_GRID_PER_DECADE * np.log10(T - 1)) + 2).round())
    grid = grid.astype(np.int64)
    logt = np.log(np.asarray(lag_time)[grid])
    with np.errstate(divide="ignore", invalid="ignore"):  # particles at rest: MSD 0, slope NaN
        logm = np.log(np.asarray(msd)[grid])
        slope = np.diff(logm, axis=0) / np.diff(logt).reshape((-1,) + (1,) * (logm.ndim - 1))
    return grid[1:], np.asarray(lag_time)[grid[1:]], slope


class MeanSquaredDisplacement(Analysis):
    """MSD per axis, diffusive window, D_xx, D_yy, D_zz with block-averaged standard errors.

    window: (t_start, t_end) in a/U0, or None to find it (module docstring).
    Results: lag_time, msd (T, 3), local_slope on slope_lag_time, window, window_found,
    exponent (log-log slope over the window), D, D_error, D_transverse(_error), and blocks: the
    BlockAverage of the x, y, z and transverse per-origin series (for their blocking curves).
    """

    def __init__(
        self,
        window: tuple[float, float] | None = None,
        slope_tolerance: float = 0.1,
        max_lag_fraction: float = 0.05,
        blocking: BlockAverage | None = None,
    ):
        if window is not None and not (len(window) == 2 and 0 < window[0] < window[1]):
            raise InputError(f"window = {window}: need (t_start, t_end) with 0 < t_start < t_end")
        if not 0 < max_lag_fraction <= 0.5:
            raise InputError(f"max_lag_fraction = {max_lag_fraction}: must lie in (0, 0.5]")
        if not 0 < slope_tolerance < math.inf:  # NaN would find no window and say nothing
            raise InputError(f"slope_tolerance = {slope_tolerance}: must be positive and finite")
        self.window_requested = None if window is None else tuple(float(w) for w in window)
        self.slope_tolerance = float(slope_tolerance)
        self.max_lag_fraction = float(max_lag_fraction)
        self.blocking = blocking or BlockAverage()

    def compute(self, positions, frame_interval: float) -> MeanSquaredDisplacement:
        """positions: unwrapped (T, N, 3), evenly spaced frames ``frame_interval`` apart."""
        x = np.asarray(positions, dtype=np.float64)
        if x.ndim != 3 or x.shape[2] != 3 or x.shape[0] < 8:
            raise InputError(f"positions of shape {x.shape}: need (T >= 8, N, 3)")
        return self.compute_columns(
            lambda axis: column_batches(x[:, :, axis]), x.shape[0], frame_interval
        )

    def compute_columns(
        self, columns: Callable[[int], Iterable[np.ndarray]], n_frames: int, frame_interval: float
    ) -> MeanSquaredDisplacement:
        """``columns(axis)``: the particles' unwrapped positions along axis 0, 1, 2 in batches
        of columns, (n_frames, n) arrays (read twice: the MSD, then the per-origin slopes)."""
        T = int(n_frames)
        if T < 8:
            raise InputError(f"{T} frames: need at least 8")
        dt = float(frame_interval)
        self.lag_time = dt * np.arange(T)
        self.msd = np.stack([msd_of_columns(columns(a), T) for a in range(3)], axis=1)
        grid, grid_time, slopes = local_slopes(self.lag_time, self.msd)
        self.slope_lag_time, self.local_slope = grid_time, slopes
        k_end = max(2, int(self.max_lag_fraction * (T - 1)))
        if self.window_requested is None:
            k_start, self.window_found = self._find_window(grid, slopes, k_end)
        else:
            k_start = int(np.ceil(self.window_requested[0] / dt - 1e-9))
            k_end = int(np.floor(self.window_requested[1] / dt + 1e-9))
            if not 1 <= k_start < k_end <= T - 2:
                raise InputError(
                    f"window = {self.window_requested}: must hold two lags between "
                    f"{dt:g} and {(T - 2) * dt:g} a/U0"
                )
            self.window_found = True
        self.window = (k_start * dt, k_end * dt)
        lags = np.arange(k_start, k_end + 1)
        tau = lags * dt
        w = np.zeros(k_end + 1)
        w[lags] = (tau - tau.mean()) / np.sum((tau - tau.mean()) ** 2)
        with np.errstate(divide="ignore", invalid="ignore"):
            self.exponent = np.array(
                [np.polyfit(np.log(tau), np.log(self.msd[lags, a]), 1)[0] for a in range(3)]
            )
        series = np.stack([per_origin_slope_of_columns(columns(a), w, T) for a in range(3)], axis=1)
        self.blocks = [
            copy.copy(self.blocking).compute(s / 2.0)
            for s in (*series.T, 0.5 * (series[:, 0] + series[:, 1]))
        ]
        self.D = np.array([b.mean for b in self.blocks[:3]])
        self.D_error = np.array([b.error for b in self.blocks[:3]])
        self.D_transverse = self.blocks[3].mean
        self.D_transverse_error = self.blocks[3].error
        return self

    def _find_window(self, grid, slopes, k_end):
        inside = grid <= k_end
        ok = np.all(np.abs(slopes[inside] - 1.0) <= self.slope_tolerance, axis=1)
        # smallest grid index from which every larger grid lag (up to k_end) is diffusive
        bad = np.flatnonzero(~ok)
        first = 0 if bad.size == 0 else bad[-1] + 1
        if first < ok.size:
            # the slope at grid[first] spans (grid[first-1], grid[first]]: start the window there
            k_start = int(grid[first - 1]) if first > 0 else 1
            if k_start <= k_end // 2:
                return k_start, True
        return max(1, k_end // 2), False

    def plot(self, ax):
        """Log-log MSD per axis with t and t^2 guides, the diffusive window shaded when one was
        found (dipsim.plotting.plot_msd)."""
        from dipsim.plotting import plot_msd

        return plot_msd(ax, self.lag_time, self.msd, self.window if self.window_found else None)
