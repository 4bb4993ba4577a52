"""The far-field accuracy budget and the parameters it resolves: the budget adds up, each part's
rule delivers its share (checked against the direct sum in test_far_field_plan.py), and the plan is
built from exactly these parameters."""

import json
import math

import numpy as np
import pytest

from dipsim.errors import InputError
from dipsim.far_field.mesh import fft_size, grid_size, window
from dipsim.far_field.parameters import (
    balanced_cut,
    error_budget,
    far_field_parameters,
    gaussian_tail_root,
    mode_limit,
)
from dipsim.far_field.plan import FarFieldPlan
from dipsim.far_field.real_space import kernel_degree
from standins import box_side


@pytest.mark.parametrize("tol", [1e-3, 1e-6, 1e-7, 1e-9])
def test_the_budget_shares_out_less_than_tol(tol):
    b = error_budget(tol)
    assert b.tol == tol
    assert b.fourier + b.real + b.window + b.kernel < 0.5 * tol
    assert "tol/10" in b.reasons and "tol/30" in b.reasons and "tol/100" in b.reasons


def test_the_short_kernel_is_used_from_tol_1e_7():
    """The budget gives the kernel tol/100; degree 9 (error ~1e-10) from 1e-9 on."""
    degree = [kernel_degree(error_budget(tol).kernel) for tol in (1e-6, 1e-7, 9e-8)]
    assert degree == [9, 9, 12] and kernel_degree(None) == 12


@pytest.mark.parametrize("tol", [1e-3, 1e-6, 1e-8])
def test_window_width_grows_with_the_digits_asked(tol):
    """w = ceil(1.25 digits + 2.5) for the far-field tol (the window error is tol/3), not
    moved by the round-off of tol/3 * 3."""
    w, beta = window(error_budget(tol).window)
    assert w == math.ceil(round(1.25 * -math.log10(tol) + 2.5, 9))
    assert beta == 2.1 * w


def test_tail_roots_solve_their_model():
    for amplitude, target in [(1.7, 1e-8 / 3), (0.07, 1e-7)]:
        s = gaussian_tail_root(amplitude, target)
        assert amplitude * s**4 * math.exp(-s * s) == pytest.approx(target, rel=1e-12)


@pytest.mark.parametrize(("n", "phi", "nthreads"), [(64, 0.35, 1), (1000, 0.1, 2), (300, 0.59, 1)])
def test_parameters_are_consistent_and_build_the_plan(n, phi, nthreads):
    L = box_side(n, phi)
    p = far_field_parameters(n, L, "dip", 1e-6)
    assert p.xi * p.r_cut == pytest.approx(p.s_real, rel=1e-15)
    assert 2 * np.pi * p.m_max / L >= 2 * p.xi * p.s_fourier  # k_max covers the Fourier tail
    assert p.grid == grid_size(p.m_max, p.window_width) >= 2 * p.m_max + 2
    assert min(L / 2, 4 * (L**3 / n) ** (1 / 3)) <= p.r_cut * (1 + 1e-9) <= L / 2 * (1 + 1e-9)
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


def test_the_cost_model_takes_the_cheapest_grid_it_lists():
    """Each FFT size is taken with the smallest r_cut that holds it: the chosen r_cut puts
    m_max exactly at the largest mode of its grid, or sits at a bound."""
    n, L = 1000, 25.0
    p = far_field_parameters(n, L)
    low = 4 * (L**3 / n) ** (1 / 3)
    top = (fft_size(2 * p.m_max + 2) - 2) // 2
    at_grid_edge = mode_limit(p.xi, p.s_fourier, L) == top
    assert at_grid_edge or math.isclose(p.r_cut, low) or math.isclose(p.r_cut, L / 2)
    assert balanced_cut(n, L, p.s_real, p.s_fourier, p.window_width) == p.r_cut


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
