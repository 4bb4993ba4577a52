"""Real-space part of the periodic Ewald far field, as a SIMD-friendly pair sum (SPEC section 4).

    u_alpha = sum_(beta, n; 0 < |x_alpha - x_beta + n L| < r_cut) K_xi(x_alpha - x_beta + n L)

with K_xi the real-space kernel of `ewald_kernels` (`pair_velocity`, the erfc form). Design
(measured in benchmarks/far_field.py, notes in docs/notes/realspace.md):

- Kernel without tables or library calls, so that LLVM vectorizes it (4 doubles per AVX2
  instruction): exp(-x^2) from a degree-12 polynomial for exp(-x^2/64) squared six times;
  erfc(x) = exp(-x^2) erfcx(x), erfcx(x) (K + x) a degree-12 polynomial in z = (K - x)/(K + x),
  K = 4 (the rational variable of Weideman, SIAM J. Numer. Anal. 31, 1497 (1994)), fitted on
  0 <= x <= 8 (erfc to 7e-15 absolute; tests/test_ewald_real.py checks both against math).
  One square root and one division per pair.
- Positions sorted by cell (cells of side >= r_cut/k, z fastest) in structure-of-arrays form.
  Every cell visits "segments": runs of consecutive cells of one column (the same x, y cell
  index, consecutive z) of the half-stencil of cells closer than r_cut, so each unordered pair
  is visited once and the inner loop runs over one contiguous range of particles. The segments
  wrap around the box as often as needed (image shifts), so any r_cut <= L/2 works; for dense
  all-pairs cases a minimum-image loop over b > a is used instead. The cell size (k) or
  all-pairs is chosen by a cost model (candidate pairs + a per-segment overhead).
- Per particle a, the pairs closer than r_cut are first collected (branch-free) into buffers
  of separations, then evaluated in one vectorized loop; each is added to u_a and subtracted
  from u_b (exactly antisymmetric, so sum u = 0 to round-off).

The result depends on x alone (no state is kept between calls), bitwise for a given machine and
build: the sort, the segment order and the loop order are fixed by x.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from dipsim.cell_list import cell_sort, check_box, check_positions
from dipsim.errors import InputError

# Reassociation (vectorized reductions) and contraction (FMA), no assumptions about NaN/inf.
_FAST = {"reassoc", "contract", "arcp", "nsz", "nnan"}

_SQRT_PI = math.sqrt(math.pi)
_ERFCX_K = 4.0
_X_MAX = 8.0  # the fit range of erfcx; beyond it exp(-x^2) < 1e-27
# erfcx(x) (K + x) = sum_k a_k z^k, z = (K - x)/(K + x), 0 <= x <= 8, highest degree first:
# least squares in Chebyshev polynomials of z (80001 points, degree 12) weighted by
# exp(-x^2)/(K + x) against scipy.special.erfcx, converted to monomials; the resulting erfc
# has absolute error 7e-15 (relative 1e-13 for x < 2), below float64 round-off of the sums.
_ERFCX = (
    5.812669238192819e-05,
    -0.00014125706147155245,
    -0.0009113444887309077,
    0.0013380763779743373,
    0.004718374917201432,
    0.02759339912226575,
    0.07562791554271096,
    0.17434204738264353,
    0.33074839197460704,
    0.5408760622966392,
    0.773205567816793,
    0.9765489878394991,
    1.0959956515875129,
)
# exp(-y) on 0 <= y <= 1: Chebyshev least squares (degree 12, relative error 2e-15),
# monomial coefficients, highest degree first.
_EXP = (
    1.6311514970734432e-09,
    -2.4698913010548026e-08,
    2.7574431097804276e-07,
    -2.7556150909170117e-06,
    2.480014034561702e-05,
    -0.00019841048027582255,
    0.0013888872255022994,
    -0.008333332621841218,
    0.04166666649075915,
    -0.16666666664307506,
    0.49999999999853895,
    -0.9999999999999697,
    0.9999999999999998,
)


@njit(cache=True, inline="always", fastmath=_FAST, error_model="numpy")
def _poly12(z, a):
    """sum_k a[12 - k] z^k (a highest degree first), Horner with constant indices (unrolled)."""
    p = a[0] * z + a[1]
    p = p * z + a[2]
    p = p * z + a[3]
    p = p * z + a[4]
    p = p * z + a[5]
    p = p * z + a[6]
    p = p * z + a[7]
    p = p * z + a[8]
    p = p * z + a[9]
    p = p * z + a[10]
    p = p * z + a[11]
    return p * z + a[12]


@njit(cache=True, inline="always", fastmath=_FAST, error_model="numpy")
def exp_neg(u):
    """exp(-u) for 0 <= u <= 64 (relative error ~1e-13 up to u = 50): exp(-u/64)^64."""
    p = _poly12(u * (1.0 / 64.0), _EXP)
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    return p * p


@njit(cache=True, inline="always", fastmath=_FAST, error_model="numpy")
def fast_pair_velocity(d0, d1, d2, r2, xi, q, c):
    """`ewald_kernels.pair_velocity` at separation d, r2 = |d|^2 > 0, with the erfc and exp of
    this module (vectorizable); same radial functions (F1, F2, F3) as `radial_functions`."""
    r = np.sqrt(r2)
    xr = xi * r
    xc = min(xr, _X_MAX)
    w = 1.0 / (r2 * (_ERFCX_K + xc))
    inv_r2 = w * (_ERFCX_K + xc)
    t = w * r2  # 1 / (K + x)
    z = (_ERFCX_K - xc) * t
    p = _poly12(z, _ERFCX)
    e = exp_neg(min(xr * xr, 64.0))
    erfc = e * p * t
    gauss = e * (1.0 / _SQRT_PI)
    inv_r = r * inv_r2
    x2 = xr * xr
    a1 = -3.0 * erfc * inv_r2 + gauss * xi * ((8.0 * x2 - 4.0) * x2 - 6.0) * inv_r
    a2 = 8.0 * xi * x2 * (2.0 - x2) * gauss * inv_r
    b0 = erfc * inv_r
    b1 = (b0 + 2.0 * xi * gauss) * inv_r2
    b2 = (3.0 * b1 + 4.0 * xi * xi * xi * gauss) * inv_r2
    b3 = (5.0 * b2 + 8.0 * xi * xi * xi * xi * xi * gauss) * inv_r2
    f1 = -q * (a1 + a2) * (1.0 / 3.0) * inv_r + c * b2
    f2 = q * a1 * inv_r2 * inv_r - c * b3
    f3 = q * a2 * inv_r + 2.0 * c * b2
    radial = f1 + f2 * d2 * d2
    return radial * d0, radial * d1, radial * d2 + f3 * d2


@njit(cache=True, inline="always", fastmath=_FAST, error_model="numpy")
def _collect(xa0, xa1, xa2, x0, x1, x2, b0, b1, L, min_image, rc2, k, bi, bd0, bd1, bd2, br2):
    """Append the pairs (a, b), b0 <= b < b1, closer than r_cut to the buffers at k (branch-free:
    every candidate is written, the count advances only for pairs inside); return the count.
    Separation xa - x_b, xa being a's position (image-shifted), or its minimum image."""
    inv_L = 1.0 / L
    for j in range(b1 - b0):
        b = np.uint64(b0 + j)  # unsigned: no wrap-around checks
        d0 = xa0 - x0[b]
        d1 = xa1 - x1[b]
        d2 = xa2 - x2[b]
        if min_image:
            d0 -= L * np.rint(d0 * inv_L)
            d1 -= L * np.rint(d1 * inv_L)
            d2 -= L * np.rint(d2 * inv_L)
        r2 = d0 * d0 + d1 * d1 + d2 * d2
        bi[k] = b
        bd0[k] = d0
        bd1[k] = d1
        bd2[k] = d2
        br2[k] = r2
        k += np.uint64(r2 < rc2)
    return k


@njit(cache=True, inline="always", fastmath=_FAST, error_model="numpy")
def _flush(a, k, xi, q, c, bi, bd0, bd1, bd2, br2, v0, v1, v2, u0, u1, u2):
    """Evaluate the k buffered pairs of particle a (vectorized loop), add them to u_a and
    subtract each from its u_b."""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    for j in range(k):
        w0, w1, w2 = fast_pair_velocity(bd0[j], bd1[j], bd2[j], br2[j], xi, q, c)
        v0[j] = w0
        v1[j] = w1
        v2[j] = w2
        s0 += w0
        s1 += w1
        s2 += w2
    for j in range(k):
        b = bi[j]
        u0[b] -= v0[j]
        u1[b] -= v1[j]
        u2[b] -= v2[j]
    u0[a] += s0
    u1[a] += s1
    u2[a] += s2


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def _sum(x0, x1, x2, start, segments, all_pairs, L, rc2, xi, q, c):
    """Half-stencil sum over the segments, or (all_pairs) the minimum-image loop over b > a.
    Returns (u0, u1, u2) in sorted order."""
    seg_ptr, seg_lo, seg_hi, seg_shift, seg_self = segments
    n = x0.shape[0]
    u0, u1, u2 = np.zeros(n), np.zeros(n), np.zeros(n)
    bi = np.empty(n + 1, dtype=np.uint64)  # unsigned indices: no wrap-around checks
    bd0, bd1, bd2, br2 = np.empty(n + 1), np.empty(n + 1), np.empty(n + 1), np.empty(n + 1)
    v0, v1, v2 = np.empty(n + 1), np.empty(n + 1), np.empty(n + 1)
    for c1 in range(start.shape[0] - 1):
        for a in range(start[c1], start[c1 + 1]):
            k = np.uint64(0)
            if all_pairs:
                k = _collect(x0[a], x1[a], x2[a], x0, x1, x2, a + 1, n, L, True, rc2, k,
                             bi, bd0, bd1, bd2, br2)  # fmt: skip
            else:
                for g in range(seg_ptr[c1], seg_ptr[c1 + 1]):
                    b0 = a + 1 if seg_self[g] else start[seg_lo[g]]
                    b1 = start[seg_hi[g] + 1]
                    xa0 = x0[a] - seg_shift[g, 0]
                    xa1 = x1[a] - seg_shift[g, 1]
                    xa2 = x2[a] - seg_shift[g, 2]
                    k = _collect(xa0, xa1, xa2, x0, x1, x2, b0, b1, L, False, rc2, k,
                                 bi, bd0, bd1, bd2, br2)  # fmt: skip
            _flush(a, k, xi, q, c, bi, bd0, bd1, bd2, br2, v0, v1, v2, u0, u1, u2)
    return u0, u1, u2


def _half_stencil(m: int, r_cut: float, h: float):
    """Column offsets (ox, oy) of the half stencil with their z-offset interval [lo, hi]:
    offsets o with (o_x, o_y, o_z) > 0 lexicographically (or o = 0, the cell itself) whose
    cells come closer than r_cut (per axis gap max(|o| - 1, 0) h)."""
    k = math.ceil(r_cut / h)
    cols = []
    for ox in range(0, k + 1):
        for oy in range(-k if ox > 0 else 0, k + 1):
            gap2 = (max(abs(ox) - 1, 0) * h) ** 2 + (max(abs(oy) - 1, 0) * h) ** 2
            if gap2 >= r_cut * r_cut:
                continue
            kz = min(k, 1 + int(math.sqrt(r_cut * r_cut - gap2) / h))
            while kz > 0 and gap2 + ((kz - 1) * h) ** 2 >= r_cut * r_cut:
                kz -= 1
            cols.append((ox, oy, 0 if (ox == 0 and oy == 0) else -kz, kz))
    return cols


def build_segments(m: int, L: float, r_cut: float):
    """Segments of the half stencil for m^3 cells of side L/m: (seg_ptr (m^3 + 1,), lo, hi
    (cell indices, hi inclusive, same column), shift (S, 3) (multiples of L, subtracted from
    the first particle), self (S,) bool: the run that starts at the cell itself)."""
    h = L / m
    cells = np.arange(m**3)
    cx, cy, cz = cells // (m * m), (cells // m) % m, cells % m
    first, lo, hi, shift, self_ = [], [], [], [], []
    for ox, oy, oz_lo, oz_hi in _half_stencil(m, r_cut, h):
        tx, ty = cx + ox, cy + oy
        col = ((tx % m) * m + ty % m) * m
        sx, sy = tx // m, ty // m
        z = cz + oz_lo
        z_end = cz + oz_hi  # inclusive, unwrapped; all cells advance together
        while True:
            active = z <= z_end
            if not active.any():
                break
            zw = z % m
            run_end = np.minimum(z_end, z - zw + m - 1)  # end of this wrap of the column
            sz = z // m
            idx = np.nonzero(active)[0]
            first.append(cells[idx])
            lo.append(col[idx] + zw[idx])
            hi.append(col[idx] + (run_end[idx] % m))
            shift.append(np.stack([sx[idx], sy[idx], sz[idx]], axis=1) * L)
            self_.append((ox == 0) & (oy == 0) & (z[idx] == cz[idx]))
            z = run_end + 1
    first = np.concatenate(first)
    order = np.argsort(first, kind="stable")
    seg_ptr = np.zeros(m**3 + 1, dtype=np.int64)
    np.add.at(seg_ptr, first + 1, 1)
    seg_ptr = np.cumsum(seg_ptr)
    lo = np.concatenate(lo)[order].astype(np.int64)
    hi = np.concatenate(hi)[order].astype(np.int64)
    shift = np.ascontiguousarray(np.concatenate(shift)[order], dtype=np.float64)
    self_ = np.concatenate(self_)[order]
    return seg_ptr, lo, hi, shift, self_


# Cost of a segment (loop set-up, vector remainder) in units of one candidate pair (measured,
# see docs/notes/realspace.md); used to choose the cell size.
_SEGMENT_COST = 6.0
_MAX_REACH = 6


def choose_cells(n: int, L: float, r_cut: float) -> int:
    """Cells per side m for the cheapest expected sum (uniform density): candidates plus
    _SEGMENT_COST per segment and particle, over cells of side L/m >= r_cut/k, k <= 6;
    m = 0 means the minimum-image all-pairs loop."""
    best_m, best = 0, 0.5 * n * (n - 1) + _SEGMENT_COST * n
    for k in range(1, _MAX_REACH + 1):
        m = int(L * k / r_cut * (1.0 - 1e-12))
        if m < 1 or m**3 > 4 * n + 64:
            continue
        h = L / m
        cells_per, segs = 0.0, 0
        for _, _, lo, hi in _half_stencil(m, r_cut, h):
            cells_per += hi - lo + 1
            segs += 1 + (hi - lo) // m + 1  # runs: at most one more per wrap
        cand = n * (n / m**3) * (cells_per - 0.5)
        cost = cand + _SEGMENT_COST * n * segs
        if cost < best:
            best_m, best = m, cost
    return best_m


class RealSpaceSum:
    """Reusable set-up of the real-space Ewald sum for n particles in a cubic box of side L.

    Pairs closer than r_cut (0 < r_cut <= L/2), splitting parameter xi, strengths q (lambda^2)
    and c (lambda^4), see `ewald_kernels`. `evaluate(x)` takes positions (N, 3) anywhere
    (wrapped into [0, L)) and returns the velocities (N, 3) in the caller's order. tol is
    accepted for the interface (the kernel is accurate to ~1e-13 relative at any tol).
    nthreads: only 1 is implemented.
    """

    def __init__(
        self,
        n: int,
        L,
        r_cut: float,
        xi: float,
        q: float,
        c: float,
        tol=None,
        *,
        nthreads: int = 1,
        cells: int | None = None,
    ):
        self.n = int(n)
        if self.n < 1:
            raise InputError(f"n: need at least 1 particle, got {n}")
        self.L = check_box(L)
        r_cut = float(r_cut)
        if not (np.isfinite(r_cut) and 0.0 < r_cut <= self.L / 2):
            raise InputError(f"r_cut: must lie in (0, L/2] = (0, {self.L / 2}], got {r_cut}")
        if int(nthreads) != 1:
            raise InputError(f"nthreads: only 1 is supported, got {nthreads}")
        self.r_cut, self.xi, self.q, self.c = r_cut, float(xi), float(q), float(c)
        self.m = choose_cells(self.n, self.L, r_cut) if cells is None else int(cells)
        self._segments = build_segments(max(self.m, 1), self.L, r_cut)

    def evaluate(self, x) -> np.ndarray:
        """Real-space velocities (N, 3) at positions x (N, 3)."""
        x = check_positions(x)
        if x.shape[0] != self.n:
            raise InputError(f"x: plan made for {self.n} particles, got {x.shape[0]}")
        rc2 = self.r_cut * self.r_cut
        xs, order, start = cell_sort(x, self.L, max(self.m, 1))
        x0, x1, x2 = (np.ascontiguousarray(xs[:, d]) for d in range(3))
        args = (self.L, rc2, self.xi, self.q, self.c)
        u = _sum(x0, x1, x2, start, self._segments, self.m == 0, *args)
        out = np.empty((self.n, 3))
        out[order] = np.stack(u, axis=1)
        return out
