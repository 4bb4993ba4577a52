"""Cell list for a cubic periodic box: all minimum-image pairs closer than a cut-off.

The box [0, L)^3 is cut into m^3 cubic cells of side L/m >= r_cut, so every pair closer than
r_cut lies in the same or in adjacent cells. Each unordered pair of adjacent cells is visited
once (the cell itself plus 13 "half-shell" neighbours; Allen & Tildesley, Computer Simulation of
Liquids, 2nd ed., section 5.3). With fewer than 3 cells per side the neighbours would repeat, so
the box becomes a single cell and every pair is tested (the all-pairs fallback). Separations are
minimum-image: with r_cut <= L/2 a pair closer than r_cut has exactly one such image.

`cell_sort` is shared with the real-space Ewald sum (`far_field.real_space`) and the particle mesh;
`VerletList` keeps a sorted pair list across time steps (excluded volume, near field).
"""

from __future__ import annotations

import functools

import numpy as np

from dipsim.errors import InputError
from dipsim.jit import jit
from dipsim.periodic_box import minimum_image, wrap, wrap_coordinate


@jit(inline="always")
def add_pair(a, i, j, v0, v1, v2):
    """a[i] += v, a[j] -= v: the antisymmetric update of one pair (rows of an (N, 3) array)."""
    a[i, 0] += v0
    a[i, 1] += v1
    a[i, 2] += v2
    a[j, 0] -= v0
    a[j, 1] -= v1
    a[j, 2] -= v2


def check_box(L) -> float:
    """Side of a cubic box from a scalar or a length-3 sequence of equal sides."""
    sides = np.atleast_1d(np.asarray(L, dtype=float))
    if sides.ndim != 1 or sides.size not in (1, 3):
        raise InputError(f"L: expected a box side or 3 equal sides, got shape {sides.shape}")
    if not np.all(np.isfinite(sides)) or np.any(sides <= 0):
        raise InputError(f"L: box sides must be finite and positive, got {sides.tolist()}")
    if np.any(sides != sides[0]):
        raise InputError(f"L: only cubic boxes are supported, got sides {sides.tolist()}")
    return float(sides[0])


def check_positions(x) -> np.ndarray:
    """Positions as a C-contiguous (N, 3) float64 array with N >= 1 and finite entries."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3 or x.shape[0] < 1:
        raise InputError(f"x: expected an (N, 3) array with N >= 1, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError("x: positions must be finite")
    return x


def check_distinct(x, L: float) -> None:
    """InputError naming two spheres at the same position (modulo L): every pair kernel is
    singular there. O(N log N) (a sort), so callers may run it where the O(N^2) pair search
    would cost too much."""
    x = wrap(x, L)
    order = np.lexsort(x.T)
    same = np.flatnonzero(np.all(x[order[1:]] == x[order[:-1]], axis=1))
    if same.size:
        i, j = sorted(int(k) for k in order[same[0] : same[0] + 2])
        raise InputError(
            f"x: spheres {i} and {j} coincide (the same position modulo L); the pair "
            "velocities are singular there"
        )


def cells_per_side(L: float, r_cut: float, reach: int = 1) -> int:
    """m cells per side, of width L/m >= r_cut/reach, so that pairs closer than r_cut lie within
    `reach` cells of each other; 1 (all pairs, minimum image) when fewer than 2 reach + 1 fit
    (the neighbours would repeat)."""
    m = int(L * reach / r_cut * (1.0 - 1e-12))  # margin: cells never too narrow by round-off
    return m if m >= 2 * reach + 1 else 1


@jit(nogil=True)
def _cell_sort(x, L, m):
    """Wrap x into [0, L)^3 and sort by cell: (positions in cell order, order, cell starts)."""
    n = x.shape[0]
    ncell = m * m * m
    cell = np.empty(n, dtype=np.int64)
    xw = np.empty((n, 3))
    for p in range(n):
        c = 0
        for d in range(3):
            v = wrap_coordinate(x[p, d], L)
            xw[p, d] = v
            k = int(v * m / L)
            c = c * m + min(k, m - 1)
        cell[p] = c
    start = np.zeros(ncell + 1, dtype=np.int64)
    for p in range(n):
        start[cell[p] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for p in range(n):
        order[fill[cell[p]]] = p
        fill[cell[p]] += 1
    xs = np.empty((n, 3))
    for a in range(n):
        xs[a] = xw[order[a]]
    return xs, order, start


def cell_sort(x: np.ndarray, L: float, m: int):
    """(xs, order, start): positions wrapped and sorted by cell, xs[a] = x[order[a]] mod L;
    cell c holds sorted indices start[c] .. start[c + 1] - 1."""
    return _cell_sort(x, float(L), int(m))


@functools.lru_cache(maxsize=8)
def cell_pairs(m: int, reach: int = 1):
    """Cell pairs to visit, (P, 2) int64, and the image shift of the second cell, (P, 3) in units
    of L: each cell with itself and with the half of its neighbours within `reach` cells (per
    axis) whose offset is lexicographically positive (13 for reach 1), so every unordered pair
    of nearby cells appears once. The shift puts the second cell next to the first across the
    periodic boundary. m = 1 gives the single cell with itself. Cached (read-only arrays)."""
    w = 2 * reach + 1
    offsets = np.array([o for o in np.ndindex(w, w, w) if o >= (reach,) * 3], dtype=np.int64)
    offsets = offsets[:1] - reach if m == 1 else offsets - reach
    c = np.arange(m**3)
    cxyz = np.stack([c // (m * m), (c // m) % m, c % m], axis=1)
    raw = cxyz[:, None, :] + offsets[None, :, :]  # (C, O, 3) unwrapped neighbour coordinates
    wrapped = raw % m
    second = (wrapped[..., 0] * m + wrapped[..., 1]) * m + wrapped[..., 2]
    first = np.broadcast_to(c[:, None], second.shape)
    shift = (raw - wrapped) // m
    pairs = np.stack([first.ravel(), second.ravel()], axis=1).astype(np.int64)
    shift = shift.reshape(-1, 3).astype(np.float64)
    pairs.flags.writeable = shift.flags.writeable = False
    return pairs, shift


@jit()
def _pairs(xs, order, start, cpairs, shifts, L, rc2, ii, jj, dd, rr, count, resume):
    """Append pairs closer than sqrt(rc2) (distances too if rr is not empty) from pair number
    ``count`` on, until the buffers are full; return the new count. ``resume`` = (cell pair,
    a, b) where the search goes on, updated when it stops early (cell pair = len(cpairs) when
    done). One cell (m = 1) takes the minimum image pair by pair."""
    cap = ii.shape[0]
    one_cell = cpairs.shape[0] == 1
    half = 0.5 * L
    want_r = rr.shape[0] > 0
    q0, a0, b0 = resume[0], resume[1], resume[2]
    for q in range(q0, cpairs.shape[0]):
        c1 = cpairs[q, 0]
        c2 = cpairs[q, 1]
        s0 = shifts[q, 0] * L
        s1 = shifts[q, 1] * L
        s2 = shifts[q, 2] * L
        for a in range(a0 if q == q0 else start[c1], start[c1 + 1]):
            xa0 = xs[a, 0] - s0
            xa1 = xs[a, 1] - s1
            xa2 = xs[a, 2] - s2
            b_first = a + 1 if c1 == c2 else start[c2]
            if q == q0 and a == a0 and b0 >= 0:
                b_first = b0
            for b in range(b_first, start[c2 + 1]):
                d0 = xa0 - xs[b, 0]
                d1 = xa1 - xs[b, 1]
                d2 = xa2 - xs[b, 2]
                if one_cell:  # minimum image of |d| < L, branch-free
                    d0 -= L * ((d0 > half) - (d0 < -half))
                    d1 -= L * ((d1 > half) - (d1 < -half))
                    d2 -= L * ((d2 > half) - (d2 < -half))
                r2 = d0 * d0 + d1 * d1 + d2 * d2
                if r2 >= rc2:
                    continue
                if count == cap:
                    resume[0], resume[1], resume[2] = q, a, b
                    return count
                i = order[a]
                j = order[b]
                if i > j:
                    i, j = j, i
                    d0, d1, d2 = -d0, -d1, -d2
                ii[count] = i
                jj[count] = j
                dd[count, 0] = d0
                dd[count, 1] = d1
                dd[count, 2] = d2
                if want_r:
                    rr[count] = np.sqrt(r2)
                count += 1
    resume[0] = cpairs.shape[0]
    return count


def neighbor_pairs(x, L, r_cut: float, return_distances: bool = False):
    """All pairs i < j whose minimum-image separation dx = x_i - x_j has |dx| < r_cut.

    x: (N, 3) positions anywhere (wrapped into [0, L) internally); L: side of the cubic box;
    r_cut <= L/2. Returns (i, j, dx) with i, j int64 (K,) and dx float64 (K, 3), plus the
    distances r = |dx| (K,) when return_distances is true. Pairs come in cell order.
    """
    x = check_positions(x)
    L = check_box(L)
    r_cut = float(r_cut)
    if not (np.isfinite(r_cut) and 0.0 < r_cut <= L / 2):
        raise InputError(f"r_cut: must lie in (0, L/2] = (0, {L / 2}], got {r_cut}")
    m = cells_per_side(L, r_cut)
    xs, order, start = cell_sort(x, L, m)
    cpairs, shifts = cell_pairs(m)
    n = x.shape[0]
    # Buffers sized from the mean density's pair count; when they fill up (a dense
    # near-contact search), they grow and the search goes on where it stopped.
    mean = 0.5 * n * (n - 1) * min(1.0, 4.0 / 3.0 * np.pi * r_cut**3 / L**3)
    cap = int(1.2 * mean) + 64
    bufs = [np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty((cap, 3))]
    bufs.append(np.empty(cap if return_distances else 0))
    resume = np.array([0, 0, -1], np.int64)
    count = 0
    while True:
        count = _pairs(xs, order, start, cpairs, shifts, L, r_cut * r_cut, *bufs, count, resume)
        if resume[0] == len(cpairs):
            break
        grow = cap // 2 + 64
        bufs = [
            np.concatenate([b, np.empty((grow if len(b) else 0,) + b.shape[1:], b.dtype)])
            for b in bufs
        ]
        cap += grow
    out = (bufs[0][:count], bufs[1][:count], bufs[2][:count])
    return (*out, bufs[3][:count]) if return_distances else out


@jit()
def _max_move2(x, ref, L):
    """Largest squared minimum-image displacement x - ref."""
    inv_l = 1.0 / L
    worst = 0.0
    for p in range(x.shape[0]):
        m2 = 0.0
        for d in range(3):
            v = minimum_image(x[p, d] - ref[p, d], L, inv_l)
            m2 += v * v
        worst = max(worst, m2)
    return worst


class VerletList:
    """Verlet list: the pairs i < j closer than ``r_list``, sorted by (i, j), built by
    :func:`neighbor_pairs` and kept while no sphere has moved more than the caller's
    ``max_move`` since (then it holds every pair closer than r_list - 2 max_move).
    ``builds`` counts the builds."""

    def __init__(self, box_length: float, r_list: float):
        self.L = check_box(box_length)
        self.r_list = float(r_list)
        self.builds = 0
        self._ref = None

    def pairs(self, x: np.ndarray, max_move: float):
        """(i, j) int64 arrays, the list for positions x (rebuilt first if needed)."""
        stale = self._ref is None or self._ref.shape != x.shape
        if stale or _max_move2(x, self._ref, self.L) > max_move * max_move:
            i, j, _ = neighbor_pairs(x, self.L, self.r_list)
            order = np.argsort(i * len(x) + j)  # the keys are distinct
            self._i = np.ascontiguousarray(i[order])
            self._j = np.ascontiguousarray(j[order])
            self._ref = np.array(x, dtype=np.float64)
            self.builds += 1
        return self._i, self._j
