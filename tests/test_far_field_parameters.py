"""The far-field accuracy budget, the error models and the parameters they resolve: the budget adds
up, each rms model matches a brute-force route (lattice mode sums, a Monte Carlo tail sum), the
choice is monotone in tol and pure (the measured error against the direct sum is in
test_far_field_plan.py), and the plan is built from exactly these parameters."""

import json
import math
import time

import numpy as np
import pytest

from dipsim.errors import InputError
from dipsim.far_field.kernels import fourier, real_space
from dipsim.far_field.mesh import grid_size
from dipsim.far_field.parameters import (
    cheapest,
    error_budget,
    far_field_parameters,
    fourier_part_rms,
    fourier_rms,
    modelled_cost,
    predicted_errors,
    real_rms,
    strengths,
)
from dipsim.far_field.plan import FarFieldPlan
from dipsim.far_field.real_space import kernel_degree
from standins import box_side


@pytest.mark.parametrize("tol", [1e-3, 1e-6, 1e-7, 1e-9])
def test_the_budget_shares_out_less_than_tol(tol):
    b = error_budget(tol)
    assert b.tol == tol
    assert b.fourier + b.real + b.window + b.kernel < 0.92 * tol
    assert "0.3 tol" in b.reasons and "tol/100" in b.reasons


def test_the_short_kernel_is_used_from_tol_1e_7():
    """The budget gives the kernel tol/100; degree 9 (error ~1e-10) from 1e-9 on."""
    degree = [kernel_degree(error_budget(tol).kernel) for tol in (1e-6, 1e-7, 9e-8)]
    assert degree == [9, 9, 12] and kernel_degree(None) == 12


def lattice_modes(bound):
    r = np.arange(-bound, bound + 1)
    return np.stack(np.meshgrid(r, r, r, indexing="ij"), axis=-1).reshape(-1, 3)


@pytest.mark.parametrize(("mechanism", "xi", "m_max"), [("dip", 0.5, 12), ("dep", 0.8, 16)])
def test_fourier_rms_is_the_lattice_sum_beyond_the_cube(mechanism, xi, m_max):
    """(n / V^2) sum over every mode outside |m_i| <= m_max of |M|^2, summed by brute force
    (modes to |m_i| <= m_max + 8: the rest is below exp(-100)), against the model's face
    layers and quadrature; they differ by the neglected edges and the quadrature, ~1e-3."""
    n, L = 500, 20.0
    q, c = strengths(mechanism)
    m = lattice_modes(m_max + 8)
    m = m[np.abs(m).max(axis=1) > m_max]
    total = (np.abs(fourier(2 * np.pi / L * m, xi, q, c)) ** 2).sum()
    brute = math.sqrt(n / L**6 * total)
    assert fourier_rms(n, L, xi, m_max, q, c) == pytest.approx(brute, rel=1e-2)


def test_fourier_part_rms_is_the_lattice_sum_in_the_ball():
    """The Fourier part's rms for uncorrelated positions: the mode sum over |k| < k_max by brute
    force against the model's integral: the sum is carried by the lowest modes (|M|^2 k^2 is
    flat down to k = 0), only a few hundred of them below xi, so the two differ by ~5 %."""
    n, L, xi, m_max = 300, 15.0, 0.7, 12
    q, c = strengths("icep")
    m = lattice_modes(m_max)
    m = m[(np.einsum("ij,ij->i", m, m) < m_max**2) & np.any(m != 0, axis=1)]
    brute = math.sqrt(n / L**6 * (np.abs(fourier(2 * np.pi / L * m, xi, q, c)) ** 2).sum())
    assert fourier_part_rms(n, L, xi, m_max, q, c) == pytest.approx(brute, rel=0.1)


def test_real_rms_is_the_spread_of_the_tail_sum_over_random_points(rng):
    """rho int_(r > r_cut) |K|^2 d^3r is the variance of sum_b K(x - x_b) over Poisson points
    beyond r_cut (to xi r = 6): 400 independent sets of points (the rms to ~5 %: 3.5 sigma 18 %)."""
    q, c = strengths("dip")
    density, xi, r_cut, r_out = 0.05, 0.6, 4.0, 10.0
    sums = []
    for _ in range(400):
        x = rng.uniform(-r_out, r_out, (rng.poisson(density * (2 * r_out) ** 3), 3))
        r = np.linalg.norm(x, axis=1)
        x = x[(r > r_cut) & (r < r_out)]
        sums.append(real_space(x, xi, q, c).sum(axis=0))
    measured = math.sqrt(np.mean(np.sum(np.square(sums), axis=1)))
    assert real_rms(density, xi, r_cut, q, c) == pytest.approx(measured, rel=0.18)


@pytest.mark.parametrize(("n", "phi", "nthreads"), [(64, 0.35, 1), (1000, 0.1, 2), (300, 0.59, 1)])
def test_parameters_are_consistent_and_build_the_plan(n, phi, nthreads):
    L = box_side(n, phi)
    p = far_field_parameters(n, L, "dip", 1e-6)
    assert p.xi * p.r_cut == pytest.approx(p.s_real, rel=1e-15)
    assert 2 * np.pi * p.m_max / L == pytest.approx(2 * p.xi * p.s_fourier, rel=1e-15)
    assert p.grid == grid_size(p.m_max, p.window_width) == 2 * p.m_max + 2  # Nyquist = m_max + 1
    assert min(4.0, L / 2) <= p.r_cut <= L / 2
    plan = FarFieldPlan(far_field_parameters(n, L, "dip", 1e-6), nthreads=nthreads)
    assert plan.parameters == p
    assert (plan.mesh.grid_size, plan.mesh.m_max, plan.mesh.w) == (p.grid, p.m_max, p.window_width)
    assert (plan.r_cut, plan.xi, plan._real.m) == (p.r_cut, p.xi, p.cells)
    record = json.loads(json.dumps(p.as_dict()))
    assert record["budget"]["window"] == p.budget.window and record["grid"] == p.grid


@pytest.mark.parametrize(("n", "phi"), [(1000, 0.1), (1000, 0.59), (5000, 0.3)])
def test_the_thread_count_changes_only_the_thread_count(n, phi):
    """One configuration, one trajectory: the cut-off and the mesh must not follow the threads
    (before, the cost model's two-thread branch chose r_cut 17.07 instead of 14.06 at phi 0.1)."""
    L = box_side(n, phi)
    one, two = (FarFieldPlan(far_field_parameters(n, L, "dip", 1e-6), nthreads=t) for t in (1, 2))
    assert one.parameters == two.parameters and (one.nthreads, two.nthreads) == (1, 2)


@pytest.mark.parametrize("tol", [1e-3, 1e-6])
@pytest.mark.parametrize(("n", "phi", "mechanism"), [(200, 0.05, "dip"), (5000, 0.5, "dep")])
def test_each_modelled_part_fits_its_share(n, phi, mechanism, tol):
    p = far_field_parameters(n, box_side(n, phi), mechanism, tol)
    e, b = predicted_errors(p), p.budget
    assert e["real"] <= b.real and e["fourier"] <= b.fourier and e["window"] <= b.window
    assert e["rounding"] <= b.rounding


TOLS = (1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 1e-7)


@pytest.mark.parametrize(("n", "phi"), [(200, 0.05), (1000, 0.59), (20000, 0.45)])
def test_single_precision_ffts_where_their_round_off_fits(n, phi):
    """Single precision at the study's tol and looser (its modelled round-off, 1.5 float32 eps
    of the Fourier part's rms, ~0.03-0.06 tol at 1e-4, fits the rounding share), double
    where it would not (1e-5: the round-off would be ~0.3-0.6 tol against a share of 0.09);
    never single at a tighter tol than double."""
    L = box_side(n, phi)
    precision = {tol: far_field_parameters(n, L, "dip", tol).fft_precision for tol in TOLS}
    assert precision[1e-3] == precision[1e-4] == "single"
    assert precision[1e-5] == precision[1e-6] == "double"
    single = [tol for tol in TOLS if precision[tol] == "single"]
    double = [tol for tol in TOLS if precision[tol] == "double"]
    assert min(single) > max(double)


@pytest.mark.parametrize("r_cut", [4.5, 6.0, 9.0])
def test_a_given_cut_is_kept_and_the_rest_fits_the_shares(r_cut):
    """A shorter cut than the cost model's needs a larger xi, so a finer grid; each part still
    fits its share."""
    L = box_side(1000, 0.3)
    p = far_field_parameters(1000, L, "dip", 1e-6, r_cut=r_cut)
    e, b = predicted_errors(p), p.budget
    assert p.r_cut == r_cut and p.xi * r_cut == pytest.approx(p.s_real, rel=1e-15)
    assert e["real"] <= b.real and e["fourier"] <= b.fourier and e["window"] <= b.window


@pytest.mark.parametrize(("n", "phi"), [(200, 0.05), (1000, 0.59), (20000, 0.45)])
def test_a_looser_tol_is_never_modelled_slower(n, phi):
    """Monotone in tol on a grid (1e-8 .. 0.1, 4 per decade): every configuration that
    meets a tol meets any looser one, and each grid's parameters only relax."""
    L = box_side(n, phi)
    costs = []
    for tol in np.geomspace(1e-8, 0.1, 29):
        p = far_field_parameters(n, L, "dip", tol)
        costs.append(modelled_cost(n, L, p.r_cut, p.grid, p.window_width))
    assert all(b <= a for a, b in zip(costs, costs[1:], strict=False))


def test_the_choice_is_a_pure_function(monkeypatch):
    """Same parameters twice (the cache cleared between), and no clock is read."""
    L = box_side(800, 0.3)
    first = far_field_parameters(800, L, "icep", 1e-5)
    cheapest.cache_clear()

    def no_clock(*args):
        raise AssertionError("the parameter choice read a clock")

    for name in ("time", "perf_counter", "monotonic", "process_time"):
        monkeypatch.setattr(time, name, no_clock)
    assert far_field_parameters(800, L, "icep", 1e-5) == first


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(n=0, L=10.0), "n"),
        (dict(n=5, L=-1.0), "L"),
        (dict(n=5, L=10.0, tol=0.0), "tol"),
        (dict(n=5, L=10.0, mechanism="x"), "mechanism"),
        (dict(n=5, L=10.0, r_cut=6.0), "r_cut"),
    ],
)
def test_bad_input_names_the_parameter(kwargs, name):
    with pytest.raises(InputError, match=name):
        far_field_parameters(**kwargs)
