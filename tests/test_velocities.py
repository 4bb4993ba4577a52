"""Far field + near-field corrections: conservation, symmetry, and the isolated-pair limit."""

import numpy as np
import pytest

import dipsim
from dipsim.errors import InputError
from dipsim.far_field.kernels import real_space
from dipsim.mechanisms import far_field_pair_functions, lambda4_strength, stokes_dipole_strength
from dipsim.packing import random_packing
from dipsim.velocities import (
    NearField,
    VelocityModel,
    far_field_coefficients,
    near_field_correction,
    pair_velocity,
)
from standins import brute_pairs


def _pair(r, theta, L):
    """Two spheres at separation r, angle theta to the field, centred in a box of side L."""
    d = np.array([np.sin(theta), 0.0, np.cos(theta)])
    c = np.full(3, L / 2)
    return np.array([c + 0.5 * r * d, c - 0.5 * r * d]), d


def _suspension(rng, n, phi):
    """Overlap-free random configuration by random sequential addition (jams near phi = 0.38)."""
    L = (n * 4 / 3 * np.pi / phi) ** (1 / 3)
    x = []
    while len(x) < n:
        p = rng.uniform(0, L, 3)
        dx = np.array(x) - p if x else np.empty((0, 3))
        dx -= L * np.rint(dx / L)
        if not len(x) or np.min(np.einsum("ij,ij->i", dx, dx)) > 2.01**2:
            x.append(p)
    return np.array(x), L


def test_pair_velocity_matches_definition(rng):
    # M:E0E0 = [A cos^2 + B] d + C cos (e - cos d), written out per component
    dx = rng.normal(size=(50, 3)) * 3
    A, B, C = rng.normal(size=(3, 50))
    r = np.linalg.norm(dx, axis=1)
    d = dx / r[:, None]
    cos = d[:, 2]
    want = (A * cos**2 + B)[:, None] * d + (C * cos)[:, None] * (
        np.array([0, 0, 1.0]) - cos[:, None] * d
    )
    np.testing.assert_allclose(pair_velocity(dx, A, B, C), want, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("mechanism", ["dip", "icep", "dep"])
def test_isolated_pair_moves_with_exact_pair_velocity(mechanism):
    # In a large box the periodic images add O(1/L^2) to the O(1) near-contact velocity; the
    # exact pair velocity comes from the shipped table (docs/model.md §3).
    for r, theta in [(2.01, 0.3), (2.5, 1.2), (3.9, 0.7)]:
        errors = []
        for L in (100.0, 400.0):
            x, d = _pair(r, theta, L)
            u = dipsim.velocities(x, L, mechanism=mechanism, tol=1e-8)
            exact = pair_velocity((r * d)[None], *dipsim.pair_functions(np.array([r]), mechanism))
            np.testing.assert_allclose(u[1], -u[0], atol=1e-12)  # U_1 = -U_2
            errors.append(np.abs(u[0] - exact[0]).max())
        scale = np.abs(exact).max()
        assert errors[1] < 2e-4 * scale + 1e-8  # images at L = 400: (r/L)^2 ~ 1e-4
        assert errors[1] < errors[0] or errors[0] < 1e-8  # converging as the box grows


def test_beyond_cutoff_only_far_field():
    # r > r_nf: no correction, the velocity is the periodic far field alone
    L = 60.0
    x, d = _pair(4.5, 0.4, L)
    u = dipsim.velocities(x, L, near_field_cutoff=4.0)
    np.testing.assert_allclose(u, dipsim.far_field_velocities(x, L), rtol=0, atol=1e-15)
    far = pair_velocity((4.5 * d)[None], *far_field_pair_functions(np.array([4.5]), "dip"))
    np.testing.assert_allclose(u[0], far[0], atol=3e-4)  # images at L = 60


@pytest.mark.parametrize("phi", [0.1, 0.3])
def test_suspension_conservation_and_symmetry(rng, phi):
    x, L = _suspension(rng, 120, phi)
    model = VelocityModel(len(x), L, "dip", 1e-6)
    u = model.evaluate(x)
    scale = np.abs(u).max()
    np.testing.assert_allclose(u.sum(axis=0), 0.0, atol=1e-10 * scale * len(x))
    # translation invariance (positions wrapped back into the box)
    shift = rng.uniform(0, L, 3)
    np.testing.assert_allclose(model.evaluate(np.mod(x + shift, L)), u, atol=1e-6 * scale)
    # permutation: relabelling particles relabels velocities
    perm = rng.permutation(len(x))
    np.testing.assert_allclose(model.evaluate(x[perm]), u[perm], atol=1e-6 * scale)
    # the near field actually contributes at this density
    assert np.abs(model.near_field(x)).max() > 1e-3 * scale


def test_cutoff_zero_is_far_field(rng):
    x, L = _suspension(rng, 60, 0.2)
    u = dipsim.velocities(x, L, near_field_cutoff=0)
    np.testing.assert_allclose(u, dipsim.far_field_velocities(x, L), rtol=0, atol=0)


@pytest.mark.parametrize("cutoff", [4.0, 0.0])
def test_coincident_spheres_are_named(rng, cutoff):
    """Two spheres at one position: an InputError naming them, with or without the near field
    (it raised ZeroDivisionError; the far field alone gave non-finite velocities)."""
    x, L = _suspension(rng, 60, 0.2)
    x[11] = x[4]
    with pytest.raises(InputError, match="spheres 4 and 11 coincide"):
        dipsim.velocities(x, L, near_field_cutoff=cutoff)


@pytest.mark.parametrize("cutoff", [1.5, 2.0, 50.0, -1.0])
def test_bad_cutoff_is_rejected(cutoff):
    with pytest.raises(InputError, match="near_field_cutoff"):
        VelocityModel(10, 20.0, near_field_cutoff=cutoff)


def _brute_near_field(x, L, mechanism, cutoff):
    """sum_beta [exact - far](R_alpha_beta) over all minimum-image pairs closer than cutoff,
    the far field being the xi = 0 Ewald real-space kernel."""
    i, j, dx = brute_pairs(x, L, cutoff)
    exact = pair_velocity(dx, *dipsim.pair_functions(np.linalg.norm(dx, axis=1), mechanism))
    strengths = stokes_dipole_strength(mechanism), lambda4_strength(mechanism)
    du = exact - real_space(dx, 0.0, *strengths)
    np.testing.assert_allclose(near_field_correction(dx, mechanism), du, rtol=1e-12, atol=1e-15)
    u = np.zeros_like(x)
    np.add.at(u, i, du)
    np.add.at(u, j, -du)
    return u


@pytest.mark.parametrize("mechanism", ["dip", "icep", "dep"])
def test_far_field_coefficients_give_the_far_field_pair_functions(rng, mechanism):
    r = rng.uniform(2.0, 50.0, 200)
    k = far_field_coefficients(mechanism)
    want = np.array(far_field_pair_functions(r, mechanism))
    # rtol: a few roundings of r^-2 and r^-4 (the coefficients are exact)
    np.testing.assert_allclose(k[0][:, None] / r**2 + k[1][:, None] / r**4, want, rtol=1e-14)


@pytest.mark.parametrize("phi", [0.1, 0.55])
def test_near_field_plan_matches_the_pairwise_sum(phi):
    n = 150
    L = (n * 4 / 3 * np.pi / phi) ** (1 / 3)
    x, _ = random_packing(n, L, 2.005, seed=3)
    plan = NearField(L, "dip", 4.0)
    u = plan(x)
    want = _brute_near_field(x, L, "dip", 4.0)
    # atol: summation-order round-off of ~10 O(1) terms per sphere
    np.testing.assert_allclose(u, want, rtol=0, atol=1e-13 * np.abs(want).max())
    assert np.abs(want).max() > 1e-3


def test_near_field_plan_does_not_depend_on_its_pair_list(rng):
    # small moves keep the Verlet list, large ones rebuild it; either way the result is that
    # of a fresh plan, bitwise, and the brute-force sum
    x, L = _suspension(rng, 120, 0.3)
    plan = NearField(L, "dip", 4.0)
    plan(x)
    for shift in (0.002, 0.002, 0.3, 0.002):  # 0.3 > skin/2: a rebuild
        # jiggle below the closest gap (no pair closer than 2, as the table needs), then
        # translate all by `shift` (wrapped into the box)
        x = np.mod(x + rng.uniform(-1e-3, 1e-3, x.shape) + shift, L)
        u = plan(x)
        np.testing.assert_array_equal(u, NearField(L, "dip", 4.0)(x))
        want = _brute_near_field(x, L, "dip", 4.0)
        np.testing.assert_allclose(u, want, rtol=0, atol=1e-13 * np.abs(want).max())
    assert plan.verlet.builds == 2


def test_overlapping_pair_moves_as_at_the_end_of_the_table():
    """Under the soft or no excluded volume spheres overlap; the near field then uses the exact
    functions at R = 2.001 (the table's end), along the actual line of centres."""
    from dipsim.velocities import VelocityModel

    L = 40.0
    d = np.array([np.sin(0.3), 0.0, np.cos(0.3)])
    model = VelocityModel(2, L, "dip", 1e-8, 4.0)
    u = {}
    for R in (1.95, 2.001):
        x = np.array([20 + 0.5 * R * d, 20 - 0.5 * R * d])
        u[R] = model.evaluate(x)
    assert np.all(np.isfinite(u[1.95]))
    # the periodic images of the far field differ by O(0.05 / L^3) between the two
    np.testing.assert_allclose(u[1.95], u[2.001], rtol=1e-3, atol=1e-6)


@pytest.mark.parametrize("r", [100.0, 130.0])
def test_near_field_beyond_the_table_is_zero(r):
    """A cut-off past the table's end (R_MAX = 120, in a box of 300): below R_MAX the
    correction of an isolated pair is the table's minus the far field, beyond it zero (the
    exact functions are the far field there)."""
    from dipsim.pair.table import R_MAX

    L = 300.0
    x, d = _pair(r, 0.4, L)
    u = NearField(L, "dip", 140.0)(x)
    want = near_field_correction((x[0] - x[1])[None], "dip")[0] if r <= R_MAX else np.zeros(3)
    # atol: the pair sum and the reference round differently, ~1e-16 of the far-field size r^-2
    np.testing.assert_allclose(u[0], want, rtol=0, atol=1e-15 / r**2)
    np.testing.assert_array_equal(u[1], -u[0])
    if r <= R_MAX:
        assert np.abs(want).max() > 1e-12  # the table's correction is not zero here
