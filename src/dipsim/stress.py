"""The particle stress of the suspension, by contribution (docs/model.md §5, "Contact stress").

Units eps E0^2 = eta U0 / a; sign convention Sigma = -p I + 2 eta E + Sigma^p, so a repulsive
interparticle force makes Sigma^p_ii negative and the particle pressure Pi = -tr(Sigma^p) / 3
positive.

Contact stress. The excluded-volume pushes are the displacements of the forces that keep the
spheres apart, through the drag of a lone sphere: the potential-free scheme's k (d_c - R),
k = 3 pi eta a / dt, moves each sphere of a pair d = (d_c - R)/2 along the line of centres, so
the force on i from j is F_ij = 6 pi eta a d / dt (the mobility 1 / (6 pi eta a) of an isolated
sphere: the scheme's own, hydrodynamic interactions left out as they are in the pushes). Their
stress is the interparticle-force virial (Batchelor 1977; Brady & Morris, J. Fluid Mech. 348,
103, 1997):

    Sigma^c = -(1/V) sum_pairs R_ij F_ij = -(6 pi eta a / (V dt)) sum_pushes R (x) d,

R = x_i - x_j at the push; the sum over pushes is the step's `push_moment` (excluded_volume),
summed over the steps a frame covers into the trajectory's ``contact_moment``.
"""

from __future__ import annotations

import math

import numpy as np

CONTACT_DRAG = 6.0 * math.pi  # the drag of a lone sphere, units eta a (the pushes' mobility)


def contact_stress(push_moment, dt: float, volume: float, steps=1) -> np.ndarray:
    """Sigma^c (..., 3, 3), units eta U0 / a, from the push moments (..., 3, 3) summed over
    ``steps`` steps of length dt (a/U0) in a box of volume V (a^3): their mean per step."""
    moment = np.asarray(push_moment, np.float64)
    steps = np.asarray(steps, np.float64)[..., None, None]
    return -CONTACT_DRAG * moment / (volume * dt * steps)


def normal_stress_difference(stress) -> np.ndarray:
    """N = Sigma_zz - (Sigma_xx + Sigma_yy) / 2 (z the field axis)."""
    s = np.asarray(stress, np.float64)
    return s[..., 2, 2] - 0.5 * (s[..., 0, 0] + s[..., 1, 1])


def particle_pressure(stress) -> np.ndarray:
    """Pi = -tr(Sigma) / 3."""
    return -np.trace(np.asarray(stress, np.float64), axis1=-2, axis2=-1) / 3.0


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
    sums' real-space cut-off r_cut >= r_nf. The virial is symmetrised: its antisymmetric part,
    the torque of the non-central dipole forces, is the field's (docs/model.md §3.4). Mechanism
    "icep" or "dep" leaves the other's contributions zero."""

    def __init__(
        self,
        n_particles: int,
        box_length: float,
        mechanism: str = "dip",
        tol: float = 1e-6,
        near_field_cutoff: float = 4.0,
    ):
        from dipsim.far_field.moment_sums import MomentSumPlan
        from dipsim.mechanisms import check_mechanism

        self.mechanism = check_mechanism(mechanism)
        self.n_particles = int(n_particles)
        self.box_length = float(box_length)
        self.near_field_cutoff = float(near_field_cutoff)
        self.sums = MomentSumPlan(n_particles, box_length, tol, r_min=self.near_field_cutoff)

    def evaluate(self, x) -> np.ndarray:
        """The contributions (len(MOMENT_CONTRIBUTIONS), 3, 3) at positions x (N, 3), units a."""
        from dipsim.cell_list import neighbor_pairs
        from dipsim.pair.stress import isolated_moment
        from dipsim.pair.table import R_MIN, force_functions, pair_function_sums, stress_functions

        x = np.asarray(x, np.float64)
        L, r_nf = self.box_length, self.near_field_cutoff
        _, _, dx, r = neighbor_pairs(x, L, self.sums.parameters.r_cut, return_distances=True)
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
            out[1] = (2 * moment + far.dep_moment) / L**3
            w = far.virial + 2 * correction
            out[2] = -(w + w.T) / (4 * L**3)
        return out
