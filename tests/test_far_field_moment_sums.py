"""The periodic sums of the far-field moment kernels (far_field.moment_sums, docs/model.md §3.4
"Suspension level"): the free-space kernels against the pair table's far-field functions, the
independence of the Ewald split, the k = 0 convention against brute-force spherical image
sums, the Lorentz field of a cubic lattice, bad input."""

import math

import numpy as np
import pytest

from dipsim.cell_list import neighbor_pairs
from dipsim.errors import InputError
from dipsim.far_field.moment_sums import S0, MomentSumPlan, real_space_sums
from dipsim.pair.stress import isolated_moment
from dipsim.pair.table import pair_force, pair_moment

FIELDS = ("field", "strain", "trace", "virial", "dep_moment")
E = np.array([0.0, 0.0, 1.0])


def random_separations(rng, n, r_lo=2.5, r_hi=8.0):
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    return d * rng.uniform(r_lo, r_hi, n)[:, None]


def test_free_space_kernels_are_the_far_field_pair_moments_and_force(rng):
    """xi = 0, one pair (both spheres): the ICEP moment = 2 (far-field pair moment - the lone
    sphere's), the DEP moment = 2 far-field DEP pair moment, the virial = 2 x (x) F_dipole: an
    independent route (the reflections' S1..T2 and force functions of pair.stress), so
    round-off agreement (1e-12 of the largest component)."""
    iso = isolated_moment(mechanism="icep")
    for x in random_separations(rng, 20):
        r = np.linalg.norm(x)
        k = real_space_sums(x[None], np.array([r]), 0.0, r_near=0.0)
        checks = (
            (k.moment, 2 * (pair_moment(x, far_field=True, mechanism="icep") - iso)),
            (k.dep_moment, 2 * pair_moment(x, far_field=True, mechanism="dep")),
            (k.virial, 2 * np.outer(x, pair_force(x, far_field=True))),
        )
        for got, want in checks:
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.max(np.abs(want)))


def test_pairs_closer_than_r_near_have_no_dep_moment():
    x = np.array([[0.0, 0.0, 3.0], [4.0, 0.0, 0.0]])
    r = np.linalg.norm(x, axis=1)
    both = real_space_sums(x, r, 0.0, r_near=0.0).dep_moment
    far = real_space_sums(x, r, 0.0, r_near=3.5).dep_moment
    np.testing.assert_allclose(far, real_space_sums(x[1:], r[1:], 0.0, 0.0).dep_moment)
    assert np.max(np.abs(both - far)) > 1e-3  # the polar pair's moment is not negligible


def per_pair_scale(dx, r):
    """The scale of each sum: the sum over the pairs of the largest component of their
    free-space kernel (what the sum's relative accuracy ~tol refers to)."""
    scale = dict.fromkeys(FIELDS[:-1], 0.0)
    for x, rr in zip(dx, r, strict=True):
        k = real_space_sums(x[None], np.array([rr]), 0.0)
        for f in scale:
            scale[f] += np.max(np.abs(getattr(k, f)))
    return scale


def test_sums_do_not_depend_on_the_ewald_split(rng):
    """N = 150 uniform in L = 13: the sums at tol 1e-4 and 1e-6 (other xi, r_cut, grids) agree
    with tol 1e-10 to tol of the scale: the sum over the pairs within L/2 of their free-space
    kernel's largest component, what the parameters' relative error ~exp(-s^2) <~ tol refers
    to (measured here: <= 0.12 tol; of the sums' own largest components, <= 0.4 tol)."""
    n, L = 150, 13.0
    x = rng.uniform(0.0, L, (n, 3))
    _, _, dx, r = neighbor_pairs(x, L, L / 2, return_distances=True)
    scale = per_pair_scale(dx, r)

    def sums(tol):
        plan = MomentSumPlan(n, L, tol)
        return plan, plan.evaluate(x, dx, r)

    _, ref = sums(1e-10)
    xis = set()
    for tol in (1e-4, 1e-6):
        plan, got = sums(tol)
        xis.add(plan.parameters.xi)
        for f in scale:
            err = np.max(np.abs(np.asarray(getattr(got, f) - getattr(ref, f))))
            assert err < tol * scale[f], (tol, f, err / scale[f])
    assert len(xis) == 2  # the two tolerances split differently


def brute_force_sums(x, L, r_c):
    """Free-space kernels over every ordered pair and image (a sphere's own images included)
    with |R| < r_c: the pairs summed in spherical order."""
    n_max = math.ceil(r_c / L) + 1
    m = np.arange(-n_max, n_max + 1)
    images = np.stack(np.meshgrid(m, m, m, indexing="ij"), -1).reshape(-1, 3) * L
    d = (x[:, None, None, :] - x[None, :, None, :] + images).reshape(-1, 3)
    rd = np.linalg.norm(d, axis=1)
    keep = (rd < r_c) & (rd > 0)
    return real_space_sums(d[keep], rd[keep], 0.0)


def mean_field_terms(n, L):
    """(N^2/V) <K^(k)>, the direction means of the kernels' Fourier transforms (module
    docstring): (2 pi/3) e (field), -S0 (ee - I/3)/5 (strain), 0 (trace), 4 pi^2 (I/5 + 2 ee/5)
    (virial)."""
    ee = np.outer(E, E)
    mean = {
        "field": 2 * math.pi / 3 * E,
        "strain": -S0 * (ee - np.eye(3) / 3) / 5,
        "trace": 0.0,
        "virial": 4 * math.pi**2 * (np.eye(3) / 5 + 0.4 * ee),
    }
    return {f: n * n / L**3 * v for f, v in mean.items()}


def test_k0_convention_is_the_spherical_sum_plus_the_mean_field_term(rng):
    """N = 4 random points in L = 10: the spherical image sums over |R| < R_c (R_c = 40, 60,
    80, averaged: the truncation oscillates with R_c) equal the periodic sums (k = 0 left out,
    tol 1e-10) plus (N^2/V) <K^(k)>. The tolerance is 3 x the spread of the three R_c, and
    leaving the mean-field term out misses by many tolerances (the test can fail). Each sum
    here counts every ordered pair once (real_space_sums counts a pair both ways: halved)."""
    n, L = 4, 10.0
    x = rng.uniform(0.0, L, (n, 3))
    plan = MomentSumPlan(n, L, 1e-10)
    # every image pair closer than r_cut (a few images of each pair, own images too)
    n_max = 1
    m = np.arange(-n_max, n_max + 1)
    images = np.stack(np.meshgrid(m, m, m, indexing="ij"), -1).reshape(-1, 3) * L
    dx = (x[:, None, None, :] - x[None, :, None, :] + images).reshape(-1, 3)
    rx = np.linalg.norm(dx, axis=1)
    near = (rx < plan.parameters.r_cut) & (rx > 0)
    real = real_space_sums(dx[near], rx[near], plan.parameters.xi)
    four = plan.fourier(x)
    periodic = {f: np.asarray(getattr(real, f)) / 2 + getattr(four, f) for f in FIELDS[:-1]}
    spherical = [brute_force_sums(x, L, r_c) for r_c in (40.0, 60.0, 80.0)]
    mean = mean_field_terms(n, L)
    for f in periodic:
        values = np.array([np.asarray(getattr(s, f)) / 2 for s in spherical])
        tol = 3 * np.max(np.ptp(values, axis=0)) + 1e-6
        want = periodic[f] + mean[f]
        np.testing.assert_allclose(values.mean(axis=0), want, rtol=0, atol=tol, err_msg=f)
        if f != "trace":  # the trace's mean field is zero
            assert np.max(np.abs(values.mean(axis=0) - periodic[f])) > 10 * tol, f


def test_lorentz_field_of_a_simple_cubic_lattice():
    """One sphere per box: cubic symmetry kills the l = 2 lattice sums of the field and of the
    trace kernel, so the periodic field at the sphere is the Lorentz term (4 pi/3)(1/V) p,
    p = -e/2, and the trace sum 0. The Fourier sum and the self term are each ~xi^3 and cancel
    to O(1/V); tol 1e-10 of xi^3 (x 10 headroom) is the tolerance."""
    L, tol = 7.0, 1e-10
    plan = MomentSumPlan(1, L, tol)
    x = np.array([[1.0, 2.0, 3.0]])
    sums = plan.evaluate(x, np.zeros((0, 3)), np.zeros(0))  # no other sphere within L/2
    atol = 10 * tol * plan.parameters.xi**3
    want = 4 * math.pi / 3 / L**3 * (-E / 2)
    assert atol < 1e-5 * np.max(np.abs(want))
    np.testing.assert_allclose(sums.field, want, rtol=0, atol=atol)
    assert abs(sums.trace) < atol


def test_bad_input():
    with pytest.raises(InputError, match="tol"):
        MomentSumPlan(10, 10.0, tol=0.0)
    with pytest.raises(InputError, match="tol"):
        MomentSumPlan(10, 10.0, tol=1.0)
    with pytest.raises(InputError, match="box_length"):
        MomentSumPlan(10, 6.0, tol=1e-6, r_min=4.0)
