"""Particle velocities: periodic far field plus exact near-field corrections (docs/model.md §2, §4).

    u_alpha = [periodic O(lambda^4) far-field sum]_alpha
              + sum_{beta: r < r_nf} ([M_exact - M_far](R_alpha_beta) : E0E0)

with M : E0E0 = [A cos^2 Theta + B] d + C cos Theta (e - cos Theta d), R the minimum-image
separation, and M_far the free-space O(lambda^4) kernel, i.e. the (A, B, C) of
:func:`dipsim.mechanisms.far_field_pair_functions`, which is the xi = 0 real-space kernel
that the Ewald sum carries for that pair (tests/test_far_field_kernels.py checks they agree; Park &
Saintillan, JFM 662, 2010, section 3). The correction is odd in d, so it moves the two spheres
of a pair in opposite directions and the sum of all velocities stays zero.

The corrections come from a Verlet list of the pairs within r_nf + skin (kept by
:class:`NearField` until a sphere has moved skin/2), sorted by (i, j) and summed in that order:
the result depends on the positions only, not on when the list was built.
"""

from __future__ import annotations

import numpy as np

from dipsim.cell_list import VerletList, add_pair
from dipsim.errors import InputError
from dipsim.far_field.parameters import far_field_parameters
from dipsim.far_field.plan import FarFieldPlan
from dipsim.jit import jit
from dipsim.mechanisms import check_mechanism, far_field_pair_functions
from dipsim.pair.table import R_MIN, pair_functions, pair_splines, spline_piece, spline_value
from dipsim.periodic_box import minimum_image_separation

NEAR_FIELD_SKIN = 0.3  # units a: Verlet shell of the near-field pair list


@jit(inline="always")
def _pair_velocity(d0, d1, d2, r, a, b, c):
    """[a cos^2 + b] d + c cos (e - cos d) for the separation (d0, d1, d2) of length r."""
    inv_r = 1.0 / r
    cos = d2 * inv_r
    radial = ((a - c) * cos * cos + b) * inv_r
    return radial * d0, radial * d1, radial * d2 + c * cos


@jit()
def _pair_velocities(dx, r, a, b, c, out):
    for k in range(dx.shape[0]):
        out[k, 0], out[k, 1], out[k, 2] = _pair_velocity(
            dx[k, 0], dx[k, 1], dx[k, 2], r[k], a[k], b[k], c[k]
        )


def pair_velocity(dx: np.ndarray, A, B, C) -> np.ndarray:
    """Velocity of alpha due to beta, [A cos^2 + B] d + C cos (e - cos d), for R = dx (K, 3)."""
    dx = np.ascontiguousarray(dx, dtype=np.float64)
    out = np.empty_like(dx)
    r = np.sqrt(np.einsum("kd,kd->k", dx, dx))
    args = (np.ascontiguousarray(np.broadcast_to(v, r.shape), dtype=np.float64) for v in (A, B, C))
    _pair_velocities(dx, r, *args, out)
    return out


def near_field_correction(dx: np.ndarray, mechanism: str) -> np.ndarray:
    """[exact - far field] pair velocity of alpha for separations dx = x_alpha - x_beta (K, 3)."""
    r = np.linalg.norm(dx, axis=1)
    exact = pair_functions(r, mechanism=mechanism)
    far = far_field_pair_functions(r, mechanism)
    return pair_velocity(dx, *(e - f for e, f in zip(exact, far, strict=True)))


def far_field_coefficients(mechanism: str) -> np.ndarray:
    """(2, 3) array k with far-field (A, B, C) = k[0] r^-2 + k[1] r^-4, read off
    :func:`dipsim.mechanisms.far_field_pair_functions` at r = 1 and 2 (exact in binary for
    its coefficients, multiples of 1/8)."""
    f1, f2 = np.array(far_field_pair_functions(np.array([1.0, 2.0]), mechanism)).T
    k4 = (f1 - 4.0 * f2) / 3.0 * 4.0
    return np.array([f1 - k4, k4])


@jit()
def _near_field_sum(x, L, ci, cj, r_cut, r_min, r_max, pieces, powers, far, u):
    """u_i += v, u_j -= v over the listed pairs (i, j) with minimum-image R = x_i - x_j shorter
    than r_cut and not beyond the table's r_max (`pieces` of `pair.table.pair_splines`; beyond
    r_max the exact functions are the far field, so the correction is zero), in list
    order; v the pair velocity of (A, B, C) = the table at max(R, r_min) minus the far field
    far[0] R^-2 + far[1] R^-4. In passes (the pairs closer than r_cut, their spline pieces, the
    values), so that the long chain of one pair overlaps the others'."""
    breaks, coef, lookup, cell = pieces
    rc2 = r_cut * r_cut
    inv_l = 1.0 / L
    n = ci.shape[0]
    sel = np.empty(n, np.int64)
    dx = np.empty((n, 3))
    r = np.empty(n)
    count = 0
    for k in range(n):  # every pair is written, the count advances for those inside
        d0, d1, d2 = minimum_image_separation(x, ci[k], cj[k], L, inv_l)
        r2 = d0 * d0 + d1 * d1 + d2 * d2
        dx[count, 0], dx[count, 1], dx[count, 2] = d0, d1, d2
        r[count] = np.sqrt(r2)
        sel[count] = k
        count += (r2 < rc2) & (r[count] <= r_max)
    piece = np.empty(count, np.int64)
    offset = np.empty(count)
    for p in range(count):
        piece[p], offset[p] = spline_piece(max(r[p], r_min), breaks, lookup, cell)
    for p in range(count):
        rr = max(r[p], r_min)
        inv2 = 1.0 / (r[p] * r[p])
        inv4 = inv2 * inv2
        i, ds = piece[p], offset[p]
        a = spline_value(coef, i, 0, ds, rr, powers[0]) - (far[0, 0] * inv2 + far[1, 0] * inv4)
        b = spline_value(coef, i, 1, ds, rr, powers[1]) - (far[0, 1] * inv2 + far[1, 1] * inv4)
        c = spline_value(coef, i, 2, ds, rr, powers[2]) - (far[0, 2] * inv2 + far[1, 2] * inv4)
        v0, v1, v2 = _pair_velocity(dx[p, 0], dx[p, 1], dx[p, 2], r[p], a, b, c)
        add_pair(u, ci[sel[p]], cj[sel[p]], v0, v1, v2)


class NearField:
    """Sum of the near-field corrections on each of N spheres, pairs closer than ``cutoff``.

    Keeps a Verlet list (a cache: results do not depend on it) between calls.
    """

    def __init__(self, box_length: float, mechanism: str, cutoff: float):
        self.L = float(box_length)
        self.mechanism = check_mechanism(mechanism)
        self.cutoff = float(cutoff)
        self.verlet = VerletList(self.L, min(self.cutoff + NEAR_FIELD_SKIN, 0.5 * self.L))
        self._far = far_field_coefficients(self.mechanism)
        self._splines = pair_splines(self.mechanism)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(x, dtype=np.float64)
        ci, cj = self.verlet.pairs(x, 0.5 * (self.verlet.r_list - self.cutoff))
        u = np.zeros_like(x)
        # overlapping pairs (soft or no excluded volume) move as at the table's end, R_MIN
        splines = self._splines
        _near_field_sum(x, self.L, ci, cj, self.cutoff, R_MIN, splines.r_max, splines.pieces,
                        splines.powers, self._far, u)  # fmt: skip
        return u


class VelocityModel:
    """Reusable velocity evaluator for N spheres in a cubic box of side L (units a, U0).

    Holds the far-field plan (Ewald parameters, mesh) so a time step only pays for
    ``evaluate``. ``near_field_cutoff`` = 0 switches the near-field corrections off.
    ``nthreads``: threads of the far field (the velocities are bitwise the same for any). A
    context manager, like its `FarFieldPlan`: leaving it (or `close`) ends the plan's threads.
    """

    def __init__(
        self,
        n_particles: int,
        box_length: float,
        mechanism: str = "dip",
        tol: float = 1e-6,
        near_field_cutoff: float = 4.0,
        *,
        nthreads: int = 1,
    ):
        self.mechanism = check_mechanism(mechanism)
        if not (near_field_cutoff == 0 or 2.0 < near_field_cutoff <= box_length / 2):
            raise InputError(
                f"near_field_cutoff: must be 0 (off) or in (2, L/2 = {box_length / 2:g}], "
                f"got {near_field_cutoff:g}"
            )
        self.n_particles = int(n_particles)
        self.box_length = float(box_length)
        self.near_field_cutoff = float(near_field_cutoff)
        parameters = far_field_parameters(n_particles, box_length, mechanism, tol)
        self.far_field = FarFieldPlan(parameters, nthreads=nthreads)
        if self.near_field_cutoff:
            self._near = NearField(box_length, mechanism, near_field_cutoff)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        """End the far field's pool threads (`FarFieldPlan.close`)."""
        self.far_field.close()

    def near_field(self, x: np.ndarray) -> np.ndarray:
        """Sum of the near-field corrections on each particle (N, 3)."""
        if self.near_field_cutoff == 0:
            return np.zeros_like(x)
        return self._near(x)

    def evaluate(self, x: np.ndarray) -> np.ndarray:
        """Velocities (N, 3) in units U0 for positions x (N, 3) in [0, L)."""
        return self.far_field.evaluate(x) + self.near_field(x)


def velocities(x, L, mechanism: str = "dip", tol: float = 1e-6, near_field_cutoff: float = 4.0):
    """DIP/ICEP/DEP velocities of spheres at x (N, 3) in a periodic cube of side L
    (docs/model.md §8)."""
    x = np.asarray(x, dtype=np.float64)
    return VelocityModel(len(x), L, mechanism, tol, near_field_cutoff).evaluate(x)
