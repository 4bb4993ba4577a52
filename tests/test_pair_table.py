"""Shipped pair table and its interpolation against the exact solver (docs/model.md §3, §8)."""

import functools

import numpy as np
import pytest

import dipsim
from dipsim.errors import InputError
from dipsim.mechanisms import MECHANISMS, far_field_pair_functions
from dipsim.pair.solver import FIELDS, pair_problems, solve_pair
from dipsim.pair.stress import (
    FUNCTIONS,
    far_field_force_functions,
    far_field_stress_functions,
    pair_stress,
)
from dipsim.pair.table import (
    _STRESS_POWERS,
    R_MAX,
    R_MIN,
    TABLE_TOL,
    PairInterpolant,
    StressInterpolant,
    force_functions,
    load_table,
    pair_force,
    pair_function_sums,
    pair_functions,
    pair_moment,
    radial_velocity,
    stress_functions,
)


@functools.cache
def problems(r):
    """The solvers at r, shared by the pair-function and stress checks (one factorization)."""
    return pair_problems(r, TABLE_TOL)


@functools.cache
def exact(r):
    return solve_pair(r, TABLE_TOL, problems=problems(r))


def assert_close_to_solver(r):
    sol = exact(r)
    for name in MECHANISMS:
        got = np.array(pair_functions(r, name))
        want = np.array(sol.mechanism(name))
        # stated accuracy: 1e-6 relative or 1e-9 absolute; the solver itself carries ~TABLE_TOL
        assert np.all(np.abs(got - want) <= np.maximum(1e-6 * np.abs(want), 1e-9 + TABLE_TOL))


def midpoint_near(r):
    """Midpoint in s = log(r - 2) of the table interval holding r: the farthest from nodes."""
    s = np.log(load_table()["r"] - 2.0)
    i = np.searchsorted(s, np.log(r - 2.0))
    return float(2.0 + np.exp(0.5 * (s[i - 1] + s[i])))


# between 2.001 and 2.01, near contact, mid range, and near the table end
@pytest.mark.parametrize("r", [2.0015, 2.007, 2.14, 3.3, 7.8, 61.0])
def test_table_matches_solver_off_grid(r):
    assert_close_to_solver(midpoint_near(r))


@pytest.mark.validate
def test_table_matches_solver_at_every_midpoint():
    nodes = load_table()["r"]
    for r in 2.0 + np.sqrt((nodes[1:] - 2.0) * (nodes[:-1] - 2.0)):
        assert_close_to_solver(float(r))


def test_table_provenance_and_range():
    table = load_table()
    meta = table["metadata"]
    for key in ("dipsim_version", "tolerance", "created", "solver_version", "build_seconds"):
        assert key in meta
    assert meta["tolerance"] == TABLE_TOL
    assert table["r"][0] == pytest.approx(R_MIN) and table["r"][-1] == pytest.approx(R_MAX)
    assert table["orders"].shape == (len(table["r"]), 2)
    assert np.all(np.diff(table["orders"][:, 0]) <= 0)  # more terms nearer contact


def test_seam_with_far_field_within_stated_accuracy():
    interp = PairInterpolant(load_table())
    for name in MECHANISMS:
        at_end = interp(np.array([R_MAX]), name)[0]
        assert np.max(np.abs(at_end - far_field_pair_functions(R_MAX, name))) < 1e-9
        beyond = np.array([R_MAX * 1.0001, 300.0, 1e4])
        got = np.array(pair_functions(beyond, name))
        assert np.array_equal(got, np.array(far_field_pair_functions(beyond, name)))


def test_far_field_flag_and_dip_sum(rng):
    r = rng.uniform(2.0, 30.0, 50)
    for name in MECHANISMS:
        got = pair_functions(r, name, far_field=True)
        assert np.array_equal(np.array(got), np.array(far_field_pair_functions(r, name)))
    dip = np.array(pair_functions(r, "dip"))
    parts = np.array(pair_functions(r, "icep")) + np.array(pair_functions(r, "dep"))
    # dip has its own spline (of the summed, differently scaled data): equal to interpolation
    # accuracy, not to round-off
    assert np.all(np.abs(dip - parts) <= np.maximum(1e-6 * np.abs(dip), 1e-9))


def test_vectorized_shapes_and_public_api(rng):
    r = rng.uniform(2.0, 200.0, (4, 5))
    A, B, C = dipsim.pair_functions(r)
    assert A.shape == B.shape == C.shape == (4, 5)
    scalar = pair_functions(2.5, "icep")
    assert all(np.ndim(v) == 0 for v in scalar)
    assert np.allclose(
        np.array(pair_functions(r.ravel(), "icep"))[:, 3],
        np.array(pair_functions(r.ravel()[3], "icep")),
    )
    theta = rng.uniform(0, np.pi, (4, 5))
    assert np.allclose(dipsim.radial_velocity(r, theta), 2 * (A * np.cos(theta) ** 2 + B))


def test_contact_values_clamped():
    at_contact = np.array(pair_functions(np.array([2.0, 2.0005]), "dip"))
    first = np.array(pair_functions(R_MIN, "dip"))
    assert np.allclose(at_contact, first[:, None], rtol=1e-14, atol=0)


def test_bad_input_raises():
    for r in (1.999, np.array([3.0, 1.0]), float("nan"), np.array([2.5, np.nan])):
        with pytest.raises(InputError, match="r:"):
            pair_functions(r)
        with pytest.raises(ValueError):  # InputError is a ValueError
            radial_velocity(r, 0.3)
    with pytest.raises(InputError, match="mechanism"):
        pair_functions(3.0, "stokes")
    with pytest.raises(InputError, match="theta:"):
        radial_velocity(3.0, np.nan)


# --- the stress functions (docs/model.md §3.4) -------------------------------------------------


@functools.cache
def exact_stress(r):
    return pair_stress(r, TABLE_TOL, problems=problems(r))


def assert_stress_close_to_solver(r):
    """Stated accuracy: with the far-field decay r^p scaled out (as interpolated), the error is
    below 1e-7 of the mechanism's largest scaled function (measured <= 1e-8)."""
    for name in MECHANISMS:
        scale = np.asarray(r) ** np.array(_STRESS_POWERS[name], float)
        got = stress_functions(r, name) * scale
        want = exact_stress(r).mechanism(name) * scale
        assert np.all(np.abs(got - want) <= 1e-7 * np.max(np.abs(want))), (r, name, got - want)


@pytest.mark.parametrize("r", [2.0015, 2.007, 2.14, 3.3, 7.8, 61.0])
def test_stress_table_matches_solver_off_grid(r):
    assert_stress_close_to_solver(midpoint_near(r))


@pytest.mark.validate
def test_stress_table_matches_solver_at_every_midpoint():
    nodes = load_table()["r"]
    for r in 2.0 + np.sqrt((nodes[1:] - 2.0) * (nodes[:-1] - 2.0)):
        assert_stress_close_to_solver(float(r))


def test_stress_seam_with_far_field():
    """Beyond R_MAX the far field, whose error is O(r^-5) (ICEP) there: below 1e-7 absolute
    at the seam (units eps E0^2 a^3; the partner terms are ~2e-4)."""
    for name in MECHANISMS:
        at_end = stress_functions(np.array([R_MAX]), name)[:, 0]
        assert np.max(np.abs(at_end - far_field_stress_functions(R_MAX, name))) < 1e-7
        beyond = np.array([R_MAX * 1.0001, 300.0, 1e4])
        assert np.array_equal(
            stress_functions(beyond, name), far_field_stress_functions(beyond, name)
        )
        assert np.array_equal(
            stress_functions(beyond, name, far_field=True), far_field_stress_functions(beyond, name)
        )
    contact = stress_functions(np.array([2.0, 2.0005]), "dip")
    assert np.array_equal(contact, np.repeat(stress_functions(np.array([R_MIN]), "dip"), 2, 1))


def test_pair_moment_is_the_solved_moment_rotated(rng):
    """At a node (the splines pass through the nodes) the moment for any pair vector and field
    direction is the solver's pair-frame moment, rotated: Q M Q^T for x = Q r z', e = Q e'."""
    table = load_table()
    r = float(table["r"][30])
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    for name in ("icep", "dep"):
        for key, e in FIELDS.items():
            want = q @ exact_stress(r).moments[name][key][0] @ q.T
            x = q @ np.array([0.0, 0.0, r])
            got = pair_moment(np.stack([x, -x]), q @ e, name)  # either sign of the pair vector
            scale = np.max(np.abs(want))
            np.testing.assert_allclose(got[0], want, atol=1e-9 * scale)
            np.testing.assert_array_equal(got[0], got[1])
    dip = pair_moment(np.array([[3.0, 0.0, 1.0]]), mechanism="dip")
    parts = pair_moment(np.array([[3.0, 0.0, 1.0]]), mechanism="icep") + pair_moment(
        np.array([[3.0, 0.0, 1.0]]), mechanism="dep"
    )
    np.testing.assert_allclose(dip, parts, rtol=1e-7, atol=1e-9)  # separate splines
    assert pair_moment(np.zeros((4, 5, 3)) + [2.5, 0, 0]).shape == (4, 5, 3, 3)


@pytest.mark.parametrize("r", [2.0015, 2.14, 7.8])
def test_pair_force_is_the_maxwell_force_rotated(r, rng):
    """Between nodes, for the three field directions and one more solved directly: Q F(E') for
    x = Q r z', e = Q E' (the force is quadratic in E: the three give every angle), to 1e-7 of
    the largest scaled force (r^4 F: the splines' accuracy, as for the stress)."""
    r = midpoint_near(r)
    es, _ = problems(r)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    x = q @ np.array([0.0, 0.0, r])
    fields = dict(FIELDS, theta=np.array([np.sin(1.1), 0.0, np.cos(1.1)]))
    for key, e in fields.items():
        want = q @ (exact(r).forces[key] if key in FIELDS else es.maxwell_force(1, e))
        got = pair_force(np.stack([x, -x]), q @ e)
        np.testing.assert_allclose(got[0] * r**4, want * r**4, atol=1e-7 * 3.0)  # |r^4 F| <~ 3
        np.testing.assert_array_equal(got[1], -got[0])  # F_ba = -F_ab


def test_force_seam_with_far_field():
    """Beyond R_MAX the point-dipole force (its error ~r^-7, below 1e-12 there)."""
    at_end = force_functions(np.array([R_MAX]))[:, 0]
    assert np.max(np.abs(at_end - far_field_force_functions(R_MAX))) < 1e-12
    beyond = np.array([R_MAX * 1.0001, 1e3])
    assert np.array_equal(force_functions(beyond), far_field_force_functions(beyond))
    assert np.array_equal(
        force_functions(beyond[:1], far_field=True), far_field_force_functions(beyond[:1])
    )


def test_stress_bad_input():
    with pytest.raises(InputError, match="separation"):
        pair_moment(np.ones(4))
    with pytest.raises(InputError, match="e:"):
        pair_moment(np.array([3.0, 0, 0]), e=(1.0, 1.0, 0.0))
    with pytest.raises(InputError, match="r:"):
        pair_moment(np.array([1.0, 0, 0]))
    with pytest.raises(InputError, match="mechanism"):
        stress_functions(3.0, "stokes")
    table = load_table()
    old = {k: v for k, v in table.items() if not k.startswith("stress")}
    with pytest.raises(InputError, match="regenerate"):
        StressInterpolant(old)
    with pytest.raises(InputError, match="stress arrays"):
        StressInterpolant({**table, "stress_icep": table["stress_icep"][:, :5]})
    with pytest.raises(InputError, match="force_xz"):
        StressInterpolant({**table, "force_xz": table["force_xz"][:-1]})
    with pytest.raises(InputError, match="separation"):
        pair_force(np.ones((2, 2)))
    assert tuple(table["stress_functions"]) == FUNCTIONS


@pytest.mark.parametrize("mechanism", MECHANISMS)
def test_pair_function_sums_are_the_sums_of_the_pair_moments_and_virials(mechanism, rng):
    """`pair_function_sums` (one numba pass) of the table's functions against the sums over
    random pairs (r in [2, 12], random directions, either sign) of `pair_moment` and of
    x (x) `pair_force`; exact minus far-field functions against the sums of exact minus far
    field. The same functions, another assembly: round-off
    (1e-12 of the sum of the terms' magnitudes)."""
    d = rng.normal(size=(50, 3))
    x = d / np.linalg.norm(d, axis=1)[:, None] * rng.uniform(2.0, 12.0, 50)[:, None]
    for correction in (False, True):
        moment = pair_moment(x, mechanism=mechanism)
        virial = np.einsum("ki,kj->kij", x, pair_force(x))
        if correction:
            moment = moment - pair_moment(x, mechanism=mechanism, far_field=True)
            virial = virial - np.einsum("ki,kj->kij", x, pair_force(x, far_field=True))
        r = np.linalg.norm(x, axis=1)
        f = np.concatenate([stress_functions(r, mechanism), force_functions(r)])
        if correction:
            f = f - np.concatenate([stress_functions(r, mechanism, True), force_functions(r, True)])
        got = pair_function_sums(x, f)
        for g, terms in zip(got, (moment, virial), strict=True):
            atol = 1e-12 * np.max(np.sum(np.abs(terms), axis=0))
            np.testing.assert_allclose(g, terms.sum(axis=0), rtol=0, atol=atol)
