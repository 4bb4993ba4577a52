"""Cell list against a brute-force all-pairs minimum-image search (numpy)."""

import re

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from dipsim import cell_list
from dipsim.cell_list import (
    VerletList,
    add_pair,
    cell_pairs,
    cells_per_side,
    check_distinct,
    neighbor_pairs,
)
from dipsim.errors import InputError


def brute_force(x, L, r_cut):
    """{(i, j): dx} for all i < j with |minimum-image x_i - x_j| < r_cut."""
    i, j = np.triu_indices(len(x), k=1)
    dx = x[i] - x[j]
    dx -= L * np.round(dx / L)
    keep = np.einsum("ij,ij->i", dx, dx) < r_cut**2
    return {(a, b): d for a, b, d in zip(i[keep], j[keep], dx[keep], strict=True)}


def assert_same_pairs(x, L, r_cut):
    i, j, dx, r = neighbor_pairs(x, L, r_cut, return_distances=True)
    want = brute_force(x, L, r_cut)
    got = list(zip(i.tolist(), j.tolist(), strict=True))
    assert len(got) == len(set(got)), "a pair was reported twice"
    assert set(got) == set(want)
    assert np.all(i < j)
    if got:
        # dx is computed from wrapped positions: equal to the brute force up to round-off in L
        np.testing.assert_allclose(dx, np.array([want[p] for p in got]), rtol=0, atol=1e-12 * L)
        np.testing.assert_allclose(r, np.linalg.norm(dx, axis=1), rtol=1e-15)
    return len(got)


@pytest.mark.parametrize(
    ("n", "L", "r_cut"),
    [
        (500, 20.0, 4.0),  # 5 cells per side
        (300, 9.0, 3.0),  # exactly 3 cells per side
        (200, 10.0, 4.0),  # 2 cells per side: all-pairs fallback
        (50, 5.0, 2.5),  # r_cut = L/2
        (2, 4.0, 2.0),
        (1, 4.0, 1.0),
    ],
)
def test_matches_brute_force(n, L, r_cut, rng):
    x = rng.uniform(0, L, (n, 3))
    assert_same_pairs(x, L, r_cut)


def test_boundary_straddling_pairs(rng):
    """Particles packed against the faces, edges and corners pair up across the boundary."""
    L, r_cut = 12.0, 2.5
    near = rng.uniform(-1.0, 1.0, (400, 3))  # within 1 of the corner (0, 0, 0) and its images
    x = np.mod(near, L)
    x[:50] = near[:50]  # some given outside [0, L): wrapped internally
    x[50:60] += 5 * L
    count = assert_same_pairs(x, L, r_cut)
    assert count > 1000  # most pairs straddle a boundary


def test_positions_on_the_box_edges():
    L = 6.0
    x = np.array([[0.0, 0.0, 0.0], [L - 1e-15, 0.0, 0.0], [-1e-17, 3.0, 3.0], [L, 3.0, 1.0]])
    assert_same_pairs(x, L, 3.0)


def test_dense_near_contact_search_goes_on_where_its_buffers_filled_up(rng, monkeypatch):
    # a jittered simple cubic lattice at spacing 2.01: 3 pairs per sphere within 2.1, more
    # than the mean-density estimate the buffers start from holds, so they grow mid-pass
    side, a, r_cut = 10, 2.01, 2.1
    L = side * a
    grid = np.stack(np.meshgrid(*[np.arange(side)] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = a * grid + rng.uniform(-0.004, 0.004, grid.shape)
    calls = []
    kernel = cell_list._pairs
    monkeypatch.setattr(
        cell_list, "_pairs", lambda *args: calls.append(int(args[-2])) or kernel(*args)
    )
    n = len(x)
    estimate = 0.5 * n * (n - 1) * 4 / 3 * np.pi * r_cut**3 / L**3
    count = assert_same_pairs(x, L, r_cut)
    assert count == 3 * n and count > 1.2 * estimate + 64
    # the buffers filled up once and the search went on with the pairs found so far
    assert len(calls) == 2 and calls[0] == 0 and 0 < calls[1] < count
    i, j, dx = neighbor_pairs(x, L, r_cut)  # without distances: same pairs
    i_r, j_r, dx_r, _ = neighbor_pairs(x, L, r_cut, return_distances=True)
    np.testing.assert_array_equal(np.stack([i, j]), np.stack([i_r, j_r]))
    np.testing.assert_array_equal(dx, dx_r)


@given(
    n=st.integers(1, 60),
    L=st.floats(3.0, 15.0),
    frac=st.floats(0.05, 0.5),
    seed=st.integers(0, 2**32 - 1),
)
def test_property_random_configurations(n, L, frac, seed):
    x = np.random.default_rng(seed).uniform(-L, 2 * L, (n, 3))
    assert_same_pairs(x, L, frac * L)


@pytest.mark.parametrize(("m", "reach"), [(1, 1), (3, 1), (4, 1), (5, 2), (6, 2)])
def test_each_nearby_cell_pair_once(m, reach):
    pairs, shifts = cell_pairs(m, reach)
    unordered = {tuple(sorted(p)) for p in pairs.tolist()}
    width = (2 * reach + 1) ** 3 if m > 1 else 1
    assert len(unordered) == len(pairs) == (width + 1) // 2 * m**3
    for c in range(m**3):  # every cell meets all its neighbours within reach, and itself
        assert sum(c in p for p in unordered) == width
    assert set(np.unique(shifts)) <= {-1.0, 0.0, 1.0}


def test_cells_per_side():
    assert cells_per_side(21.0, 4.0) == 5
    assert cells_per_side(20.0, 4.0) == 4  # never exactly r_cut wide: safe against round-off
    assert cells_per_side(12.1, 4.0) == 3
    assert cells_per_side(11.9, 4.0) == 1  # 2 cells would repeat neighbours: all pairs
    assert cells_per_side(11.9, 4.0, reach=2) == 5
    assert cells_per_side(9.9, 4.0, reach=2) == 1


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((np.zeros((3, 3)), 10.0, 6.0), "r_cut"),
        ((np.zeros((3, 3)), 10.0, 0.0), "r_cut"),
        ((np.zeros((3, 3)), (10.0, 10.0, 11.0), 2.0), "cubic"),
        ((np.zeros((3, 2)), 10.0, 2.0), "x"),
        ((np.zeros((0, 3)), 10.0, 2.0), "x"),
        ((np.full((2, 3), np.nan), 10.0, 2.0), "x"),
        ((np.zeros((2, 3)), -1.0, 2.0), "L"),
    ],
)
def test_bad_input(args, match):
    with pytest.raises(InputError, match=match):
        neighbor_pairs(*args)


def test_verlet_list_is_sorted_kept_for_small_moves_and_rebuilt_for_large(rng):
    n, L, r_list, max_move = 300, 12.0, 3.0, 0.2
    x = rng.uniform(0, L, (n, 3))
    verlet = VerletList(L, r_list)
    i, j = verlet.pairs(x, max_move)
    want = sorted(brute_force(x, L, r_list))
    assert list(zip(i.tolist(), j.tolist(), strict=True)) == want
    # moved less than max_move (and wrapped across the boundary): the same list, which holds
    # every pair now closer than r_list - 2 max_move
    y = np.mod(x + rng.uniform(-0.11, 0.11, (n, 3)), L)
    i2, j2 = verlet.pairs(y, max_move)
    assert verlet.builds == 1 and i2 is i
    held = set(zip(i.tolist(), j.tolist(), strict=True))
    assert set(brute_force(y, L, r_list - 2 * max_move)) <= held
    # one sphere beyond max_move: rebuilt, for the new positions
    y[7] += 0.25
    i3, j3 = verlet.pairs(y, max_move)
    assert verlet.builds == 2
    assert list(zip(i3.tolist(), j3.tolist(), strict=True)) == sorted(brute_force(y, L, r_list))


def test_add_pair_is_antisymmetric():
    a = np.arange(12.0).reshape(4, 3)
    before = a.copy()
    add_pair(a, 1, 3, 0.5, -2.0, 4.0)
    np.testing.assert_array_equal(a[1] - before[1], [0.5, -2.0, 4.0])
    np.testing.assert_array_equal(a[3] - before[3], [-0.5, 2.0, -4.0])
    np.testing.assert_array_equal(a[[0, 2]], before[[0, 2]])


@pytest.mark.parametrize("seed", range(8))
def test_check_distinct_names_a_coincident_pair_iff_brute_force_finds_one(seed):
    """Points on a coarse grid (so that some coincide, modulo L): check_distinct raises, naming
    a pair at distance 0, exactly when the all-pairs search finds one."""
    rng = np.random.default_rng(seed)
    L = 4.0
    x = rng.integers(-4, 8, (10, 3)) * 1.0  # integers: x and x + L wrap to the same point
    d = x[:, None] - x[None]
    zero = np.all(d - L * np.rint(d / L) == 0.0, axis=-1)
    coincide = {(i, j) for i, j in zip(*np.nonzero(zero), strict=True) if i < j}
    if not coincide:
        check_distinct(x, L)
        return
    with pytest.raises(InputError, match=r"spheres \d+ and \d+ coincide") as err:
        check_distinct(x, L)
    assert tuple(map(int, re.search(r"(\d+) and (\d+)", str(err.value)).groups())) in coincide
