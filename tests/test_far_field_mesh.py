"""Particle-mesh Fourier sum: its pieces against brute force, the whole against the explicit
mode sum it approximates, and the properties it must keep exactly (adjointness, grid shifts).

The accuracy of the complete far field against the direct Ewald sum is in test_far_field_plan.py."""

import numpy as np
import pytest

from dipsim.far_field.kernels import fourier
from dipsim.far_field.mesh import (
    SINGLE_FFT_ERROR,
    FourierMesh,
    _fold,
    _hermitian_pair,
    _interpolate,
    _pad_fields,
    _spread,
    _window_weights,
    fft_size,
    padded_width,
    window,
    window_error,
    window_polynomials,
    window_transform,
)
from dipsim.far_field.parameters import (
    far_field_parameters,
    fourier_part_rms,
    fourier_rms,
    strengths,
)
from standins import box_side


def five_smooth(n):
    for f in (2, 3, 5):
        while n % f == 0:
            n //= f
    return n == 1


@pytest.mark.parametrize("n_min", [1, 2, 7, 29, 31, 97, 121, 250, 1001])
def test_fft_size_is_the_smallest_even_five_smooth_size(n_min):
    n = fft_size(n_min)
    assert n >= n_min and n % 2 == 0 and five_smooth(n)
    assert not any(m % 2 == 0 and five_smooth(m) for m in range(max(2, n_min), n))


def mesh_window(tol):
    """(w, beta) of the far field at accuracy tol (N = 1000, phi = 0.3)."""
    p = far_field_parameters(1000, box_side(1000, 0.3), "dip", tol)
    return p.window_width, p.window_beta


@pytest.mark.parametrize("error", [1e-2, 1e-5, 3.3e-9, 1e-12])
def test_window_is_the_narrowest_that_meets_the_error(error):
    w, beta = window(error)
    assert window_error(w) <= error and (w == 4 or error < window_error(w - 1))
    assert beta == 2.1 * w


def es(z, w, beta):
    s = 1.0 - (2.0 * z / w) ** 2
    return np.where(s > 0, np.exp(beta * (np.sqrt(np.maximum(s, 0.0)) - 1.0)), 0.0)


@pytest.mark.parametrize("tol", [1e-3, 1e-6, 1e-8, 1e-10])
def test_window_polynomials_reproduce_the_window(tol):
    """Horner weights vs exp(beta (sqrt(1 - t^2) - 1)), relative to the peak weight 1: within
    1.5 exp(-beta), the window's value at the edge where it is cut off (the sqrt edge limits
    the fit; both are part of the window's measured error, `window_error`)."""
    w, beta = mesh_window(tol)
    delta = np.linspace(0.0, 1.0, 2001, endpoint=False)
    g = np.stack([0.5 * w - delta] * 3, axis=1) + 5.0  # j = ceil(g - w/2) = 5 (delta > 0)
    start = np.empty((len(g), 3), np.int64)
    weights = np.empty((len(g), 3, w))
    _window_weights(g, window_polynomials(w, beta), w, start, weights)
    exact = es(start[:, :1] + np.arange(w)[None, :] - g[:, :1], w, beta)
    assert np.abs(weights[:, 0] - exact).max() < max(1.5 * np.exp(-beta), 1e-13)
    assert np.array_equal(start[:, 0], np.ceil(g[:, 0] - 0.5 * w).astype(np.int64))


def test_window_transform_matches_a_fine_riemann_sum():
    """phi_hat(m) = int phi(z) exp(-2 pi i m z / n) dz; the midpoint rule on 2^16 points of a
    window whose ends vanish like exp(-beta) converges to ~1e-9 of phi_hat(0)."""
    n, (w, beta) = 32, mesh_window(1e-6)
    z = (np.arange(2**16) + 0.5) / 2**16 * w - 0.5 * w
    m = np.fft.fftfreq(n, 1.0 / n)
    ref = (np.cos(2 * np.pi * np.outer(m, z) / n) * es(z, w, beta)).sum(axis=1) * (w / 2**16)
    got = window_transform(n, w, beta)
    assert np.abs(got - ref).max() < 1e-9 * ref[0]


def mesh_pieces(rng, n_grid=24, tol=1e-6, n=40):
    w, beta = mesh_window(tol)
    pad = w // 2 + 1
    m = n_grid + 2 * pad + w
    g = rng.uniform(0, n_grid, (n, 3))
    start = np.empty((n, 3), np.int64)
    weights = np.full((n, 3, padded_width(w)), np.nan)  # the padding must be set to zero
    _window_weights(g, window_polynomials(w, beta, padded_width(w)), w, start, weights)
    return n_grid, w, pad, m, g, start, weights


# every padded window width (4, 8, 12, 16: each vector count of simd.dot_rows), on a large
# grid and on the smallest one FourierMesh makes (w + 1, rounded up), where windows wrap
# around and the padding entries fold onto both ends
PIECES = [(tol, big) for tol in (0.1, 1e-3, 1e-6, 1e-8) for big in (False, True)]


def grid_for(tol, big):
    return 24 if big else fft_size(mesh_window(tol)[0] + 1)


@pytest.mark.parametrize(("tol", "big"), PIECES)
def test_spreading_matches_a_brute_force_periodic_sum(tol, big, rng):
    """grid[j] = sum_a prod_d phi(j_d - g_ad + n l_d) over images l (the window is shorter
    than the grid, so one image at most contributes)."""
    n_grid, w, pad, m, g, start, weights = mesh_pieces(rng, grid_for(tol, big), tol)
    padded = np.zeros((3, n_grid, n_grid, m))  # three spreading chunks
    _spread(start, weights, n_grid, m, pad, w, padded.reshape(3, -1))
    grid = np.empty((n_grid,) * 3)
    _fold(padded, n_grid, pad, grid)
    beta = mesh_window(tol)[1]
    j = np.arange(n_grid)
    ref = np.zeros_like(grid)
    for a in range(len(g)):
        phi = []
        for d in range(3):
            z = (j[:, None] - g[a, d] + n_grid * np.arange(-1, 2)[None, :]).ravel()
            phi.append(es(z, w, beta).reshape(n_grid, 3).sum(axis=1))
        ref += np.einsum("i,j,k->ijk", *phi)
    # each weight is within 1.5 exp(-beta) of exact (previous test); a product of three
    assert np.abs(grid - ref).max() < max(5 * np.exp(-beta), 1e-12) * ref.max()


@pytest.mark.parametrize(("tol", "big"), PIECES)
def test_interpolation_is_the_adjoint_of_spreading(tol, big, rng):
    """sum_a (I f)_a = <f, S 1>: what makes the far-field velocity sum vanish exactly."""
    n_grid, w, pad, m, g, start, weights = mesh_pieces(rng, grid_for(tol, big), tol)
    padded = np.zeros((3, n_grid, n_grid, m))  # three spreading chunks
    _spread(start, weights, n_grid, m, pad, w, padded.reshape(3, -1))
    grid = np.empty((n_grid,) * 3)
    _fold(padded, n_grid, pad, grid)
    f = rng.normal(size=(3, n_grid, n_grid, n_grid))
    fields = np.empty((n_grid, n_grid, m, 3))
    _pad_fields(*f, pad, fields)
    u = np.empty((len(g), 3))
    _interpolate(start, weights, n_grid, m, pad, w, fields.reshape(-1), u)
    lhs = u.sum(axis=0)
    rhs = np.einsum("dijk,ijk->d", f, grid)
    np.testing.assert_allclose(lhs, rhs, rtol=1e-12)


def explicit_mode_sum(x, L, xi, q, c, m_max):
    """(1/V) sum_(k != 0, |m_i| <= m_max) M(k) S(k) exp(i k.x_a), term by term."""
    r = np.arange(-m_max, m_max + 1)
    k = 2 * np.pi / L * np.stack(np.meshgrid(r, r, r, indexing="ij"), -1).reshape(-1, 3)
    mult = fourier(k, xi, q, c)
    phase = np.exp(1j * x @ k.T)  # (N, K)
    s = phase.conj().sum(axis=0)
    return ((phase * s) @ mult).real / L**3


@pytest.mark.parametrize("n", [6, 8, 36])
def test_hermitian_pair_gives_two_real_fields_from_one_complex_fft(n, rng):
    """One inverse c2c FFT of the full F_0 + i F_1 is u_0 + i u_1, for F_d the r2c halves of
    real fields u_d (here spectrum * m_d with m_0 = 1, m_1 = rfft(u_1) / spectrum)."""
    u0, u1 = rng.normal(size=(2, n, n, n))
    spectrum = np.fft.rfftn(u0)
    m0, m1 = np.ones_like(spectrum), np.fft.rfftn(u1) / spectrum
    full = np.empty((n, n, n), np.complex128)
    _hermitian_pair(spectrum, m0, m1, full)
    pair = np.fft.ifftn(full)
    # FFT round-off: a few eps times log2(n^3) of the field scale (~1 here); 1e-13 is loose
    np.testing.assert_allclose(pair.real, u0, rtol=0, atol=1e-13)
    np.testing.assert_allclose(pair.imag, u1, rtol=0, atol=1e-13)


@pytest.mark.parametrize(("mechanism", "tol"), [("dip", 1e-4), ("icep", 1e-6), ("dep", 1e-8)])
def test_mesh_matches_the_explicit_mode_sum_as_modelled(mechanism, tol, rng):
    """The window's rms error for uniform random points against the explicit sum over the
    mesh's modes: at most its model (`window_error` times the Fourier part's rms, plus 10 times
    the truncation rms of the modes at the grid's Nyquist frequency, which alias onto the
    last kept ones), and within a factor 10 of it."""
    n, L = 60, 12.0
    p = far_field_parameters(n, L, mechanism, tol)
    q, c = strengths(mechanism)
    x = rng.uniform(0, L, (n, 3))
    ref = explicit_mode_sum(x, L, p.xi, q, c, p.m_max)
    u = FourierMesh(L, p.xi, q, c, p.m_max, p.window_width, p.window_beta).evaluate(x)
    measured = np.sqrt(np.mean(np.sum((u - ref) ** 2, axis=1)))
    part = fourier_part_rms(n, L, p.xi, p.m_max, q, c)
    edge = fourier_rms(n, L, p.xi, p.grid // 2 - 1, q, c)
    model = window_error(p.window_width) * part + 10.0 * edge
    assert model / 10 < measured <= model


def test_a_shift_by_whole_grid_spacings_changes_nothing_but_round_off(rng):
    """Moving every particle by whole grid spacings permutes the grid: same velocities."""
    L = 10.0
    mesh = FourierMesh(L, 1.0, 1.125, -0.75, 10, *mesh_window(1e-6))
    h = L / mesh.grid_size
    x = rng.uniform(0, L, (30, 3))
    u = mesh.evaluate(x)
    v = mesh.evaluate(np.mod(x + h * np.array([3, -5, 7]), L))
    np.testing.assert_allclose(v, u, rtol=0, atol=1e-12 * np.abs(u).max())


def test_velocity_sum_vanishes_to_round_off(rng):
    mesh = FourierMesh(15.0, 0.7, 1.125, -0.75, 12, *mesh_window(1e-6))
    u = mesh.evaluate(rng.uniform(0, 15.0, (200, 3)))
    assert np.abs(u.sum(axis=0)).max() < 1e-13 * len(u) * np.abs(u).max()


@pytest.mark.parametrize(("n", "phi", "tol"), [(200, 0.3, 1e-4), (1000, 0.59, 1e-3)])
def test_single_precision_ffts_round_off_as_modelled(n, phi, tol, rng):
    """The FFTs in single precision against double: the rms difference per particle is at
    most SINGLE_FFT_ERROR times the Fourier part's rms (the model the budget uses) and above a
    tenth of it (so it really ran in single precision: double differs by ~1e-16); the velocity
    sum still vanishes to double round-off (its mean is taken out)."""
    L = box_side(n, phi)
    p = far_field_parameters(n, L, "dip", tol)
    x = rng.uniform(0, L, (n, 3))
    args = (L, p.xi, p.q, p.c, p.m_max, p.window_width, p.window_beta)
    double = FourierMesh(*args, precision="double").evaluate(x)
    single = FourierMesh(*args, precision="single").evaluate(x)
    rms = np.sqrt(np.mean(np.sum((single - double) ** 2, axis=1)))
    model = SINGLE_FFT_ERROR * fourier_part_rms(n, L, p.xi, p.m_max, p.q, p.c)
    assert model / 10 < rms <= model
    assert np.abs(single.sum(axis=0)).max() < 1e-14 * n * np.abs(single).max()


def test_an_unknown_precision_is_refused():
    with pytest.raises(ValueError, match="precision"):
        FourierMesh(10.0, 1.0, 1.125, -0.75, 6, *mesh_window(1e-6), precision="half")


@pytest.mark.parametrize("precision", ["double", "single"])
def test_results_do_not_depend_on_the_thread_count(precision, rng):
    """Bitwise: a run resumed with another thread count must continue the same trajectory
    (fixed spreading chunks, one fixed operation sequence per particle)."""
    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread on this machine: no second count to compare")
    x = rng.uniform(0, 15.0, (500, 3))
    args = (15.0, 0.7, 1.125, -0.75, 12, *mesh_window(1e-6))
    u1 = FourierMesh(*args, nthreads=1, precision=precision).evaluate(x)
    assert numba.get_num_threads() == 1
    u2 = FourierMesh(*args, nthreads=2, precision=precision).evaluate(x)
    assert numba.get_num_threads() == 2  # the comparison really was of two thread counts
    assert np.array_equal(u1, u2)
