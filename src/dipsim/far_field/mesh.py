"""Fourier-space Ewald sum by a particle mesh with an exponential-of-semicircle window.

The Fourier part of the far field (docs/model.md §4, `far_field.kernels.fourier`),

    u(x_a) = (1/V) sum_(k != 0, |m_i| <= m_max) M(k) S(k) exp(i k.x_a),  S(k) = sum_b exp(-i k.x_b),

is evaluated as in a type-1 / type-2 NUFFT pair (Barnett, Magland & af Klinteberg, SIAM J. Sci.
Comput. 41, C479 (2019)), with the Ewald sum's own structure used to shrink the grid:

1. spread unit strengths onto a P^3 grid with the separable window
   phi(z) = exp(beta (sqrt(1 - (2z/w)^2) - 1)), |z| < w/2 grid spacings;
2. one real-to-complex FFT gives S(k) phi_hat(k) (plus aliases);
3. multiply by M(k) / (V phi_hat(k)^2) for |m_i| <= m_max, zero elsewhere;
4. inverse FFTs give the velocity components on the grid (components 0 and 1 as the real and
   imaginary parts of one complex FFT of F_0 + i F_1, component 2 by a complex-to-real FFT),
   interpolated back to the particles with the same window (so spreading and interpolation
   are adjoint: the velocity sum is sum_k M(k) |S~(k)|^2 = 0 to round-off, M being odd).

The FFTs and the spectrum run in single precision where the accuracy budget allows it
(`FFT_PRECISIONS`; chosen by `far_field.parameters`): 1.5x faster transforms (pocketfft, 32^3:
0.71 against 1.09 ms for the three) and half their memory, for a round-off of
``SINGLE_FFT_ERROR`` of the Fourier part's rms. Spreading, window weights and interpolation stay
in double precision; the mean of the interpolated velocities (zero exactly, M being odd) is
taken out, so the velocity sum still vanishes to double round-off.

phi_hat is the window's Fourier transform (Gauss-Legendre quadrature). A general NUFFT must be
accurate for every mode and so needs an upsampled grid (P >= 1.25 (2 m_max + 1)); here the
multiplier M(k) decays like exp(-k^2 / 4 xi^2), so aliasing into modes near m_max is damped by
the sum itself and P = 2 m_max + 2 suffices (rounded up to a 5-smooth size). The window width w
and its shape beta come from its error model (`window_error`), measured against the explicit
mode sum (tests/test_far_field_mesh.py, benchmarks/far_field_error.py).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.fft
from numba import prange

from dipsim.cell_list import cell_sort
from dipsim.far_field.kernels import fourier
from dipsim.far_field.simd import axpy_rows, dot_rows, horner_rows
from dipsim.jit import jit
from dipsim.threads import use_threads


def fft_size(n_min: int) -> int:
    """Smallest even 5-smooth integer (2^a 3^b 5^c, a >= 1) >= n_min: sizes pocketfft is fast on."""
    n = max(2, int(n_min) + int(n_min) % 2)
    while True:
        m = n
        for f in (2, 3, 5):
            while m % f == 0:
                m //= f
        if m == 1:
            return n
        n += 2


# The window's own error (its aliases of modes below m_max), relative to the rms of the Fourier
# part for uncorrelated positions (`far_field.parameters.fourier_part_rms`): 10^(A - B w) for
# beta = _BETA_PER_POINT w. Measured against the explicit mode sum with the modes cut off
# where the kernel is negligible (k_max / 2 xi = 6; N = 200 and 1000, phi 0.05, 0.3, 0.59,
# w = 4 .. 16): 10^(0.62 - 0.91 w) within 0.7-1; A raised to 0.8 (x 1.5) because at the far
# field's own cut-off (k_max / 2 xi ~ 4-4.5) more of the part sits in the top modes, where the
# window errs most (tests/test_far_field_mesh.py; benchmarks/far_field_error.py). beta/w = 2.1
# needed the smallest w (1.9, 2.3, 2.5 were worse; docs/notes/particle-mesh.md); upsampling the
# grid (1.25x-2x) did not lower w.
_BETA_PER_POINT = 2.1
_LOG_ERROR_AT_0, _LOG_ERROR_PER_POINT = 0.8, 0.91
_W_MIN, _W_MAX = 4, 16


def window_error(w: int) -> float:
    """The window's error relative to the Fourier part's rms, for width w (`window`)."""
    return 10.0 ** (_LOG_ERROR_AT_0 - _LOG_ERROR_PER_POINT * w)


def window(error: float) -> tuple[int, float]:
    """(w, beta): the narrowest exponential-of-semicircle window (4 <= w <= 16) whose error,
    relative to the Fourier part's rms (`window_error`), is at most ``error``."""
    w = _W_MIN
    while w < _W_MAX and window_error(w) > error:
        w += 1
    return w, _BETA_PER_POINT * w


def grid_size(m_max: int, w: int) -> int:
    """Mesh points per axis: 2 m_max + 2 (see the module doc), at least w + 1, 5-smooth."""
    return fft_size(max(2 * int(m_max) + 2, w + 1))


def window_transform(n: int, w: int, beta: float) -> np.ndarray:
    """phi_hat(m) = int phi(z) exp(-2 pi i m z / n) dz for the FFT frequencies m of an n-grid
    (real and even; Gauss-Legendre quadrature, exact to round-off for this smooth window)."""
    t, g = np.polynomial.legendre.leggauss(2 * w + 40)
    z = 0.5 * w * t
    phi = np.exp(beta * (np.sqrt(1.0 - t * t) - 1.0))
    m = np.fft.fftfreq(n, 1.0 / n)
    return np.cos(2.0 * np.pi * np.outer(m, z) / n) @ (0.5 * w * g * phi)


def window_polynomials(w: int, beta: float, width: int | None = None) -> np.ndarray:
    """coef (D + 1, width): phi(k + delta - w/2) = sum_i coef[i, k] x^i with x = 2 delta - 1,
    for delta in [0, 1) and grid points k < w (Chebyshev interpolation of degree D = w + 6, the
    piecewise-polynomial window evaluation of FINUFFT), zero columns for w <= k < width
    (default w); max error within 1 % of tol (tested)."""
    degree = w + 6
    x = np.cos(np.pi * (np.arange(degree + 1) + 0.5) / (degree + 1))
    z = np.arange(w)[None, :] + 0.5 * (x[:, None] + 1.0) - 0.5 * w
    phi = np.exp(beta * (np.sqrt(np.maximum(1.0 - (2.0 * z / w) ** 2, 0.0)) - 1.0))
    cheb = np.polynomial.chebyshev.chebfit(x, phi, degree)
    coef = np.zeros((degree + 1, w if width is None else width))
    for k in range(w):
        power = np.polynomial.chebyshev.cheb2poly(cheb[:, k])
        coef[: len(power), k] = power
    return coef


def padded_width(w: int) -> int:
    """Window rows along axis 2 padded to whole 4-double vectors (`simd`): 4 ceil(w / 4)."""
    return 4 * -(-w // 4)


@jit(inline="always")
def _horner(coef, x, out, n_vec):
    """`simd.horner_rows` with its literal vector count n_vec = K / 4, 1 <= n_vec <= 4."""
    if n_vec == 1:
        horner_rows(coef, x, out, 1)
    elif n_vec == 2:
        horner_rows(coef, x, out, 2)
    elif n_vec == 3:
        horner_rows(coef, x, out, 3)
    else:
        horner_rows(coef, x, out, 4)


@jit(parallel=True, nogil=True)
def _window_weights(g, coef, w, start, weights):
    """For each particle a and axis d: start[a, d] = j = ceil(g[a, d] - w/2) and the window
    weights weights[a, d, k] = phi(j + k - g[a, d]), k < w (grid points j .. j + w - 1), by
    Horner's rule in x = 2 delta - 1, delta = j - g[a, d] + w/2. coef (D + 1, K) has a
    column per weight, K = weights.shape[2] >= w (zero columns beyond w give zero weights: the
    padding to whole vectors, `padded_width`); K a multiple of 4 (as the mesh pads) takes the
    columns as K / 4 vectors (`simd.horner_rows`, the same operations), any other K one by
    one."""
    top = coef.shape[0] - 1
    width = coef.shape[1]
    flat = coef.ravel()
    for a in prange(g.shape[0]):
        for d in range(3):
            j = math.ceil(g[a, d] - 0.5 * w)
            start[a, d] = j
            x = 2.0 * (j - g[a, d] + 0.5 * w) - 1.0
            out = weights[a, d]
            if width % 4 == 0:
                _horner(flat, x, out, width // 4)
                continue
            for k in range(width):
                out[k] = coef[top, k]
            for i in range(top - 1, -1, -1):
                for k in range(width):
                    out[k] = out[k] * x + coef[i, k]


@jit(inline="always")
def _window_rows(start, weights, a, n, m, pad, w, stride, offsets, factors):
    """The w^2 grid rows of particle a's window: flat offsets of their first points (axes 0
    and 1 wrapped by index; axis 2 padded: rows of length m, the window from pad +
    start[a, 2]; stride values per grid point) and the products of the axis-0 and axis-1
    weights. The axis-1 part of the offsets is wrapped once per k1 (in offsets[w^2 - w:],
    overwritten last), not once per row."""
    column = offsets[w * w - w :]
    for k1 in range(w):
        i1 = start[a, 1] + k1
        i1 = i1 - n if i1 >= n else (i1 + n if i1 < 0 else i1)  # start > -n, start + w < 2n
        column[k1] = i1 * m + pad + start[a, 2]
    for k0 in range(w):
        i0 = start[a, 0] + k0
        i0 = i0 - n if i0 >= n else (i0 + n if i0 < 0 else i0)
        f0 = weights[a, 0, k0]
        plane = i0 * n * m
        for k1 in range(w):
            offsets[k0 * w + k1] = stride * (plane + column[k1])
            factors[k0 * w + k1] = f0 * weights[a, 1, k1]


@jit(parallel=True, nogil=True)
def _spread(start, weights, n, m, pad, w, grids):
    """grids[c] (flat, rows of length m) = sum of phi phi phi over the particles of chunk c
    (unit strengths; w the window width, weights padded with zeros to whole vectors along
    axis 2). The chunks are fixed (not per thread), so the sum does not depend on the number
    of threads; `_fold` adds them up in order."""
    n_chunks = grids.shape[0]
    n_vec = weights.shape[2] // 4
    for c in prange(n_chunks):
        grid = grids[c]
        grid[:] = 0.0
        offsets = np.empty(w * w, np.int64)
        factors = np.empty(w * w)
        for a in range(c * start.shape[0] // n_chunks, (c + 1) * start.shape[0] // n_chunks):
            _window_rows(start, weights, a, n, m, pad, w, 1, offsets, factors)
            axpy_rows(grid, offsets, factors, weights[a, 2], n_vec)


@jit(parallel=True, nogil=True)
def _fold(grids, n, pad, out):
    """out[..., j] = sum over chunks (in order) of the padded entries at j, j + n, j - n
    (entries from pad + n + pad on are never reached by a window)."""
    for i0 in prange(n):
        for i1 in range(n):
            o = out[i0, i1]
            o[:] = 0.0
            for c in range(grids.shape[0]):
                g = grids[c, i0, i1]
                for j in range(n):
                    o[j] += g[pad + j]
                for j in range(pad):
                    o[n - pad + j] += g[j]
                    o[j] += g[pad + n + j]


@jit(parallel=True, nogil=True)
def _hermitian_pair(spectrum, m0, m1, out):
    """out = F_0 + i F_1 on the whole n^3 grid, F_d = spectrum m_d given on the r2c half
    (last axis 0 .. n/2), the rest from F_d(-k) = conj F_d(k) (the fields are real). One
    complex inverse FFT of out gives u_0 + i u_1: two real fields for the price of ~1.4 c2r
    transforms (the c2c transform of n^3 against two c2r of the half)."""
    n = out.shape[0]
    h = spectrum.shape[2]
    for i0 in prange(n):
        j0 = (n - i0) % n
        for i1 in range(n):
            j1 = (n - i1) % n
            row, s, a, b = out[i0, i1], spectrum[i0, i1], m0[i0, i1], m1[i0, i1]
            for k in range(h):
                row[k] = s[k] * a[k] + 1j * (s[k] * b[k])
            s, a, b = spectrum[j0, j1], m0[j0, j1], m1[j0, j1]
            for k in range(h, n):
                row[k] = (s[n - k] * a[n - k]).conjugate() + 1j * (s[n - k] * b[n - k]).conjugate()


@jit(parallel=True, nogil=True)
def _pad_fields(f0, f1, f2, pad, out):
    """out[i0, i1, j] = (f0, f1, f2)[i0, i1, (j - pad) mod n] over the padded rows
    (m - pad <= 2n): the three components interleaved."""
    n = f0.shape[0]
    m = out.shape[2]
    for i0 in prange(n):
        for i1 in range(n):
            row = out[i0, i1]
            a0, a1, a2 = f0[i0, i1], f1[i0, i1], f2[i0, i1]
            # three straight runs, j - pad wrapped by +n, 0, -n (no branch per entry)
            for lo, hi, shift in ((0, pad, n - pad), (pad, pad + n, -pad), (pad + n, m, -pad - n)):
                for j in range(lo, hi):
                    k = j + shift
                    row[j, 0] = a0[k]
                    row[j, 1] = a1[k]
                    row[j, 2] = a2[k]


@jit(inline="always")
def _contract(fields, offsets, factors, sums, n_vec):
    """`simd.dot_rows` with its literal vector count n_vec = ceil(3 w / 4), 3 <= n_vec <= 12
    (w = 4 .. 16): the 3 w values of each window row and up to 3 more. Spelled out: with
    numba's literal_unroll instead, the prange of `_interpolate` no longer runs in parallel."""
    if n_vec == 3:
        dot_rows(fields, offsets, factors, sums, 3)
    elif n_vec == 4:
        dot_rows(fields, offsets, factors, sums, 4)
    elif n_vec == 5:
        dot_rows(fields, offsets, factors, sums, 5)
    elif n_vec == 6:
        dot_rows(fields, offsets, factors, sums, 6)
    elif n_vec == 7:
        dot_rows(fields, offsets, factors, sums, 7)
    elif n_vec == 8:
        dot_rows(fields, offsets, factors, sums, 8)
    elif n_vec == 9:
        dot_rows(fields, offsets, factors, sums, 9)
    elif n_vec == 10:
        dot_rows(fields, offsets, factors, sums, 10)
    elif n_vec == 11:
        dot_rows(fields, offsets, factors, sums, 11)
    else:
        dot_rows(fields, offsets, factors, sums, 12)


@jit(parallel=True, nogil=True, fastmath=True)
def _interpolate(start, weights, n, m, pad, w, fields, out):
    """out[a, d] = sum over the window of phi phi phi fields[..., d]: the adjoint of `_spread`
    (fields flat, rows of length m, the three components interleaved). Per particle the first
    4 ceil(3 w / 4) values of its w^2 window rows are summed with the axis-0/1 weights in vector
    registers, then weighted along axis 2: one fixed sequence of operations per particle,
    whatever the number of threads."""
    n_part = start.shape[0]
    n_vec = (3 * w + 3) // 4
    n_blocks = (n_part + 63) // 64
    for blk in prange(n_blocks):
        offsets = np.empty(w * w, np.int64)
        factors = np.empty(w * w)
        sums = np.empty(4 * n_vec)
        for a in range(64 * blk, min(64 * blk + 64, n_part)):
            _window_rows(start, weights, a, n, m, pad, w, 3, offsets, factors)
            _contract(fields, offsets, factors, sums, n_vec)
            w2 = weights[a, 2]
            s0 = 0.0
            s1 = 0.0
            s2 = 0.0
            for k2 in range(w):
                s0 += w2[k2] * sums[3 * k2]
                s1 += w2[k2] * sums[3 * k2 + 1]
                s2 += w2[k2] * sums[3 * k2 + 2]
            out[a, 0] = s0
            out[a, 1] = s1
            out[a, 2] = s2


_FFT_THREADS_MIN = 64

# Precisions of the FFTs and the spectrum: their real and complex dtypes.
FFT_PRECISIONS = {
    "double": (np.float64, np.complex128),
    "single": (np.float32, np.complex64),
}
# rms velocity error of single-precision FFTs per unit rms of the Fourier part: measured 0.26-0.9
# float32 eps (N = 200-10^4, phi 0.1-0.59, grids 24-80, against double precision;
# tests/test_far_field_mesh.py), modelled as 1.5 eps.
SINGLE_FFT_ERROR = 1.5 * float(np.finfo(np.float32).eps)

# Spreading chunks: fixed, so results are bitwise the same for any number of threads (up to
# this many threads share the spreading; each chunk has its own padded grid).
SPREAD_CHUNKS = 4


class FourierMesh:
    """Reusable particle-mesh plan for the Fourier part in a cubic box of side L.

    xi: Ewald splitting parameter; (q, c): kernel strengths (`far_field.parameters.strengths`);
    m_max: largest mode index kept per axis; (w, beta): the window (`window`); nthreads:
    threads for the window work and the FFTs (results do not depend on it); precision: of the
    FFTs and the spectrum (`FFT_PRECISIONS`). Memory: about SPREAD_CHUNKS + 9 grids of P^3
    doubles (P = grid_size; 5 of them halved in single precision)."""

    def __init__(
        self,
        L: float,
        xi: float,
        q: float,
        c: float,
        m_max: int,
        w: int,
        beta: float,
        nthreads: int = 1,
        precision: str = "double",
    ):
        if precision not in FFT_PRECISIONS:
            raise ValueError(f"precision: {precision!r} is not one of {', '.join(FFT_PRECISIONS)}")
        self.precision = precision
        real, complex_ = FFT_PRECISIONS[precision]
        self.L = float(L)
        self.m_max = int(m_max)
        self.nthreads = int(nthreads)
        self.w, self.beta = int(w), float(beta)
        n = self.grid_size = grid_size(self.m_max, self.w)
        self._pad = self.w // 2 + 1
        # FFT threads only pay on large grids (docs/benchmarks.md "Cost model")
        self._fft_workers = self.nthreads if n >= _FFT_THREADS_MIN else 1
        m = np.fft.fftfreq(n, 1.0 / n)
        mr = m[: n // 2 + 1]
        inv = 1.0 / window_transform(n, self.w, self.beta) ** 2
        k = (2.0 * np.pi / self.L) * np.stack(np.meshgrid(m, m, mr, indexing="ij"), axis=-1)
        keep = np.abs(k).max(axis=-1) <= (2.0 * np.pi / self.L) * (self.m_max + 0.5)
        deconvolve = inv[:, None, None] * inv[None, :, None] * inv[None, None, : n // 2 + 1]
        scale = np.where(keep, deconvolve, 0.0) * n**3 / self.L**3  # irfftn carries 1/n^3
        mult = fourier(k, xi, q, c)  # (n, n, n/2 + 1, 3), purely imaginary
        self._mult = [np.ascontiguousarray(mult[..., d] * scale, complex_) for d in range(3)]
        self._product = np.empty(self._mult[0].shape, complex_)
        self._full = np.empty((n, n, n), complex_)
        m = n + 2 * self._pad + self.w  # padded length of axis 2
        self._grids = np.empty((SPREAD_CHUNKS, n, n, m))
        self._folded = np.empty((n, n, n))  # the chunks are added in double precision
        self._density = self._folded if real is np.float64 else np.empty((n, n, n), real)
        self._fields = np.empty((n, n, m, 3))
        self._coef = window_polynomials(self.w, self.beta, padded_width(self.w))

    def evaluate(self, x) -> np.ndarray:
        """Fourier-part velocities (N, 3) at positions x (N, 3) (wrapped into [0, L)^3).

        The particles are visited in cell order (cells of about one window width), so that
        consecutive windows share grid rows in cache (docs/benchmarks.md, "Cost model")."""
        use_threads(self.nthreads)
        n, w, pad, m = self.grid_size, self.w, self._pad, self._grids.shape[3]
        xs, order, _ = cell_sort(np.asarray(x, dtype=np.float64), self.L, max(1, n // w))
        g = xs * (n / self.L)
        start = np.empty((g.shape[0], 3), np.int64)
        weights = np.empty((g.shape[0], 3, padded_width(w)))
        _window_weights(g, self._coef, w, start, weights)
        _spread(start, weights, n, m, pad, w, self._grids.reshape(SPREAD_CHUNKS, -1))
        _fold(self._grids, n, pad, self._folded)
        if self._density is not self._folded:
            np.copyto(self._density, self._folded)  # rounded to the FFTs' precision
        spectrum = scipy.fft.rfftn(self._density, workers=self._fft_workers)
        # u_0 + i u_1 from one complex FFT of the full spectrum F_0 + i F_1 (u_0, u_1 real)
        _hermitian_pair(spectrum, self._mult[0], self._mult[1], self._full)
        pair = scipy.fft.ifftn(self._full, workers=self._fft_workers, overwrite_x=True)
        np.multiply(spectrum, self._mult[2], out=self._product)  # may be overwritten: no copy
        u2 = scipy.fft.irfftn(self._product, s=(n, n, n), workers=self._fft_workers,
                              overwrite_x=True)  # fmt: skip
        _pad_fields(pair.real, pair.imag, u2, pad, self._fields)
        u = np.empty((g.shape[0], 3))
        _interpolate(start, weights, n, m, pad, w, self._fields.reshape(-1), u)
        if self.precision != "double":  # the sum is zero exactly: take out the FFTs' round-off
            u -= u.mean(axis=0)
        out = np.empty_like(u)
        out[order] = u
        return out
