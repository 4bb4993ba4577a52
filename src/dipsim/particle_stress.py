"""The particle stress of the sphere moments and of the DEP force virial at one configuration
(docs/model.md §3.4 "Suspension level"): the isolated moments, exact pair corrections below the
near-field cut-off and periodic sums of the far field (`far_field.moment_sums`), as the
velocities are the far field plus exact near-field corrections (`velocities`). The contact
stress and the derived N and Pi are in `stress`."""

from __future__ import annotations

import math

import numpy as np

from dipsim.cell_list import neighbor_pairs
from dipsim.far_field.moment_sums import MomentSumPlan
from dipsim.mechanisms import check_mechanism
from dipsim.pair.stress import isolated_moment
from dipsim.pair.table import R_MIN, force_functions, pair_function_sums, stress_functions

# the DEP moments of the pairs beyond r_cut per N (N - 1)/(V^2 r_cut^3), times ee - I/3
# (g(r) = 1 there)
DEP_MOMENT_TAIL = -4.0 * math.pi**2

#: The per-frame contributions `ParticleStress.evaluate` gives, in its order: the ICEP
#: hydrodynamic moments (stresslet with the slip term and pressure moment), the DEP ones (the
#: mobility problem's), and the virial of the DEP (Maxwell) forces.
MOMENT_CONTRIBUTIONS = ("icep_moment", "dep_moment", "dep_virial")


class ParticleStress:
    """The particle stress of the sphere moments and of the DEP force virial at one
    configuration (docs/model.md §3.4 "Suspension level"), units eps E0^2, as a plan: the
    periodic sums' wave vectors are set up once.

        icep_moment = (1/V) [N S0 + sum_far + sum_(pairs, r < r_nf) 2 (M_exact - M_far)(R)]
        dep_moment  = (1/V) sum_(pairs, r < r_cut) 2 M_DEP(R)
        dep_virial  = -(1/V) sym[sum_far W + sum_(pairs, r < r_nf) R (x) (F_exact - F_dipole)]

    S0 = 9 pi (ee - I/3) the lone sphere's; M and F the pair table's (`pair.table.pair_moment`,
    `pair_force`: exact to r = 120, the far field beyond); sum_far the periodic sums of the
    O(r^-3) far-field moments and of the point-dipole virial (`far_field.moment_sums`, k = 0 left
    out: mean field E0, zero mean strain). The DEP moments fall as r^-6 and are summed to the
    sums' real-space cut-off r_cut >= r_nf, the pairs beyond with g(r) = 1: the tail
    (N (N - 1)/V^2) int_(r > r_cut) M_DEP d^3r = -4 pi^2 (N (N - 1)/V^2) (ee - I/3)/r_cut^3
    (M_DEP = 6 pi (1/2 - (3/2) c^2) r^-6 [(5/2) dd - I/2]). The virial is symmetrised: its
    antisymmetric part, the torque of the non-central dipole forces, is the field's
    (docs/model.md §3.4). Mechanism "icep" or "dep" leaves the other's contributions zero."""

    def __init__(
        self,
        n_particles: int,
        box_length: float,
        mechanism: str = "dip",
        tol: float = 1e-6,
        near_field_cutoff: float = 4.0,
    ):
        self.mechanism = check_mechanism(mechanism)
        self.n_particles = int(n_particles)
        self.box_length = float(box_length)
        self.near_field_cutoff = float(near_field_cutoff)
        self.sums = MomentSumPlan(n_particles, box_length, tol, r_min=self.near_field_cutoff)

    def evaluate(self, x) -> np.ndarray:
        """The contributions (len(MOMENT_CONTRIBUTIONS), 3, 3) at positions x (N, 3), units a."""
        x = np.asarray(x, np.float64)
        L, r_nf, r_cut = self.box_length, self.near_field_cutoff, self.sums.parameters.r_cut
        _, _, dx, r = neighbor_pairs(x, L, r_cut, return_distances=True)
        near = dx[r < r_nf] if r_nf else dx[:0]
        out = np.zeros((len(MOMENT_CONTRIBUTIONS), 3, 3))
        far = self.sums.evaluate(x, dx, r, r_nf)
        # overlapping pairs (soft or no excluded volume) as at the table's end, as the velocities
        rn = np.maximum(np.sqrt(np.einsum("ki,ki->k", near, near)), R_MIN)
        if self.mechanism in ("icep", "dip"):
            f = stress_functions(rn, "icep") - stress_functions(rn, "icep", far_field=True)
            exact = pair_function_sums(near, np.concatenate([f, np.zeros((3, len(rn)))]))[0]
            m = len(x) * isolated_moment(mechanism="icep") + far.moment + 2 * exact
            out[0] = m / L**3
        if self.mechanism in ("dep", "dip"):
            forces = force_functions(rn) - force_functions(rn, far_field=True)
            f = np.concatenate([stress_functions(rn, "dep"), forces])
            moment, correction = pair_function_sums(near, f)
            n = len(x)
            ee_dev = np.diag([-1.0, -1.0, 2.0]) / 3.0  # ee - I/3
            tail = DEP_MOMENT_TAIL * n * (n - 1) / (L**6 * r_cut**3) * ee_dev
            out[1] = (2 * moment + far.dep_moment) / L**3 + tail
            w = far.virial + 2 * correction
            out[2] = -(w + w.T) / (4 * L**3)
        return out
