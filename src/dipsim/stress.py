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
