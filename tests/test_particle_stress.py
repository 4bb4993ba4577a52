"""The particle stress of the sphere moments (ParticleStress, docs/model.md §3.4 "Suspension
level"): its dilute and lone-pair limits, by mechanism, against its tolerance, at overlaps."""

import math

import numpy as np
import pytest

from dipsim.cell_list import neighbor_pairs
from dipsim.far_field.moment_sums import real_space_sums
from dipsim.packing import random_packing
from dipsim.pair.stress import isolated_moment
from dipsim.pair.table import R_MIN, pair_force, pair_moment
from dipsim.particle_stress import MOMENT_CONTRIBUTIONS, ParticleStress

ICEP, DEP, VIRIAL = (MOMENT_CONTRIBUTIONS.index(c) for c in MOMENT_CONTRIBUTIONS)


def lone_sphere_stress(n, L):
    """n S0 (ee - I/3): the dilute limit of the ICEP moments (units eps E0^2)."""
    return n / L**3 * isolated_moment(mechanism="icep")


@pytest.mark.parametrize("arrangement", ["lattice", "random"])
def test_dilute_limit_is_the_lone_spheres_stresslet(arrangement, rng):
    """Spheres far apart in L = 200 (8 on a cubic lattice of spacing 100; 20 random ones >= 20
    apart): icep_moment = n S0 (ee - I/3) up to the partners' corrections, each ~ the mean
    field's n (4 pi/3) |p| ~ phi relative to S0 (Lorentz field; the pair parts at r >= 20
    are smaller still); the DEP parts are of order n^2 (virial) and r^-6 (moments), ~phi n S0.
    Tolerance: 10 phi |n S0| (phi ~ 4e-6 and 1e-5; measured 2.8 phi on the lattice)."""
    L = 200.0
    if arrangement == "lattice":
        m = np.arange(2) * 100.0 + 3.0
        x = np.stack(np.meshgrid(m, m, m, indexing="ij"), -1).reshape(-1, 3)
    else:
        x, _ = random_packing(20, L, 20.0, seed=int(rng.integers(1 << 30)))
    n = len(x)
    phi = n * 4 * math.pi / 3 / L**3
    got = ParticleStress(n, L).evaluate(x)
    want = lone_sphere_stress(n, L)
    atol = 10 * phi * np.max(np.abs(want))
    np.testing.assert_allclose(got[ICEP], want, rtol=0, atol=atol)
    assert np.max(np.abs(got[[DEP, VIRIAL]])) < atol


def image_bound(L, n=2):
    """A bound on what the periodic images add to a configuration of n spheres far inside a
    box L: n^2 times the free-space kernels at distance L (their lattice sums and the mean-field
    term are O(1) times that), x 10, for each contribution."""
    worst = np.zeros(3)
    for d in np.eye(3)[[0, 2]].tolist() + [[0.6, 0.0, 0.8]]:
        k = real_space_sums(L * np.array([d]), np.array([L]), 0.0, r_near=0.0)
        worst = np.maximum(worst, [np.max(np.abs(v)) for v in (k.moment, k.dep_moment, k.virial)])
    return 10 * n * n * worst


def dep_tail(plan):
    """V x the DEP moments' tail beyond r_cut for g(r) = 1, 4 pi^2 N (N - 1)/(V r_cut^3): added
    for a suspension, not there for a lone pair."""
    n, r_cut = plan.n_particles, plan.sums.parameters.r_cut
    return 4 * math.pi**2 * n * (n - 1) / (plan.box_length**3 * r_cut**3)


@pytest.mark.parametrize("r", [2.2, 2.7, 3.5])
def test_lone_pair_in_a_big_box_is_the_pair_moment_and_force(r, rng):
    """A pair in L = 60 at several angles: V icep_moment = 2 pair_moment(R, "icep") (each
    sphere its lone + pair part), V dep_moment = 2 pair_moment(R, "dep") (no image within the
    DEP moments' real-space cut-off: round-off and the mean-field tail), V dep_virial =
    -sym(R (x) F(R)), up to the images' part (`image_bound`, ~1e-3 of the moments here)."""
    L = 60.0
    bound = image_bound(L)
    plan = ParticleStress(2, L)
    tail = dep_tail(plan)
    for theta in (0.0, 0.7, math.pi / 2, 2.5):
        d = np.array([math.sin(theta), 0.0, math.cos(theta)])
        q = rng.uniform(0, 2 * math.pi)
        d[:2] = [d[0] * math.cos(q), d[0] * math.sin(q)]
        R = r * d
        x = np.array([[30.0, 30.0, 30.0], [30.0, 30.0, 30.0] - R])
        got = L**3 * plan.evaluate(x)
        rf = np.outer(R, pair_force(R))
        np.testing.assert_allclose(got[ICEP], 2 * pair_moment(R, mechanism="icep"), atol=bound[0])
        want_dep = 2 * pair_moment(R, mechanism="dep")
        np.testing.assert_allclose(got[DEP], want_dep, atol=tail + 1e-12 * np.max(np.abs(want_dep)))
        np.testing.assert_allclose(got[VIRIAL], -(rf + rf.T) / 2, atol=bound[2])


def test_mechanisms_select_their_contributions(rng):
    """ "icep" leaves the DEP parts zero, "dep" the ICEP part; "dip" gives each mechanism's own
    (the same sums: round-off)."""
    n, L = 40, 10.0
    x, _ = random_packing(n, L, 2.0, seed=int(rng.integers(1 << 30)))
    parts = {m: ParticleStress(n, L, m).evaluate(x) for m in ("icep", "dep", "dip")}
    assert np.all(parts["icep"][[DEP, VIRIAL]] == 0)
    assert np.all(parts["dep"][ICEP] == 0)
    assert np.max(np.abs(parts["dep"][[DEP, VIRIAL]])) > 0
    scale = np.max(np.abs(parts["dip"]))
    np.testing.assert_allclose(parts["dip"][ICEP], parts["icep"][ICEP], atol=1e-12 * scale)
    np.testing.assert_allclose(
        parts["dip"][[DEP, VIRIAL]], parts["dep"][[DEP, VIRIAL]], atol=1e-12 * scale
    )


def test_stress_does_not_depend_on_the_tolerance():
    """A random packing N = 300, phi = 0.3: tol 1e-4 against 1e-8 within 1e-4 x the scale of
    each contribution's periodic sums, the sum over the pairs within L/2 of the free-space
    kernels' largest components over V (what the sums' relative error refers to; measured
    0.15 and 0.14 of it for the ICEP moment and the virial). The DEP moments are summed to
    r_cut, which tol moves (7.16 to 7.87 here), the rest by g(r) = 1: what is left is g(r) - 1
    between the two cut-offs, 0.58 of the bound (without the tail term 22 bounds)."""
    n, phi = 300, 0.3
    L = (n * 4 * math.pi / 3 / phi) ** (1 / 3)
    x, _ = random_packing(n, L, 2.0, seed=7)
    _, _, dx, r = neighbor_pairs(x, L, L / 2, return_distances=True)
    k = [real_space_sums(p[None], np.array([q]), 0.0, 0.0) for p, q in zip(dx, r, strict=True)]
    scale = [
        sum(np.max(np.abs(getattr(v, f))) for v in k) / L**3
        for f in ("moment", "dep_moment", "virial")
    ]
    ref = ParticleStress(n, L, tol=1e-8).evaluate(x)
    got = ParticleStress(n, L, tol=1e-4).evaluate(x)
    for c in range(3):
        err = np.max(np.abs(got[c] - ref[c]))
        assert err < 1e-4 * scale[c], MOMENT_CONTRIBUTIONS[c]


def test_overlapping_pairs_are_taken_at_the_tables_end():
    """A pair at R = 1.5 (soft excluded volume): no error; its near-field correction is the
    one at R_MIN along the same direction, so V icep_moment = 2 lone + the free-space far
    kernels at 1.5 + 2 (exact - far)(R_MIN d), up to the images (`image_bound`)."""
    L = 60.0
    d = np.array([0.6, 0.0, 0.8])
    x = np.array([[30.0, 30.0, 30.0], [30.0, 30.0, 30.0] - 1.5 * d])
    plan = ParticleStress(2, L)
    got = L**3 * plan.evaluate(x)
    assert np.all(np.isfinite(got))
    at_end = pair_moment(R_MIN * d, mechanism="icep") - pair_moment(
        R_MIN * d, mechanism="icep", far_field=True
    )
    far = real_space_sums(1.5 * d[None], np.array([1.5]), 0.0).moment
    want = 2 * isolated_moment(mechanism="icep") + far + 2 * at_end
    np.testing.assert_allclose(got[ICEP], want, atol=image_bound(L)[0])
    want = 2 * pair_moment(R_MIN * d, mechanism="dep")
    np.testing.assert_allclose(got[DEP], want, atol=dep_tail(plan) + 1e-12 * np.max(np.abs(want)))
