"""Hasimoto–Ewald split of the periodic far-field kernels (docs/model.md §4), units a = U0 = 1.

Velocity of a particle at separation x from a source (x = x_alpha - x_beta, r = |x|, e = z):

- lambda^2 family (Stokes dipole): u_i = Q_jk d_k G_ij(x), Q = q (e e - I/3),
  G_ij = delta_ij/r + x_i x_j / r^3; free space u = -3 x^ (x^.Q.x^) / r^2.
- lambda^4 family: u_i = c d_i d_j d_k (1/r) e_j e_k.

Ewald split with parameter xi (Hasimoto, J. Fluid Mech. 5, 317 (1959), with the screening
function (1 + k^2/4xi^2 + k^4/8xi^4) exp(-k^2/4xi^2) of Beenakker, J. Chem. Phys. 85, 1581 (1986)
for the Oseen part; erf/erfc split of 1/r for the lambda^4 part):

    real space  lambda^2: a1(r) x^ (x^.Q.x^) + a2(r) Q.x^,
                a1 = -3 erfc(xi r)/r^2 + exp(-xi^2 r^2)/sqrt(pi) (8 xi^5 r^3 - 4 xi^3 r - 6 xi/r),
                a2 = (8 xi^3 r / sqrt(pi)) (2 - xi^2 r^2) exp(-xi^2 r^2)
                lambda^4: c d_i d_j d_k [erfc(xi r)/r] e_j e_k
                        = c [(x + 2 (x.e) e) B2(r) - x (x.e)^2 B3(r)],
                B0 = erfc(xi r)/r,
                B_l = [(2l - 1) B_(l-1) + (2 xi^2)^l exp(-xi^2 r^2) / (xi sqrt(pi))] / r^2
                (W. Smith, CCP5 Newsletter 46, 18 (1998); xi -> 0 gives (2l - 1)!!/r^(2l+1))
    Fourier     u(x) = (1/V) sum_(k != 0) M(k) sum_beta exp(i k.(x - x_beta)),
                M(k) = (4 pi i k_z / k^2) [2 q phi(k) (e - k k_z/k^2) - c k k_z exp(-k^2/4xi^2)],
                phi(k) = (1 + k^2/4xi^2 + k^4/8xi^4) exp(-k^2/4xi^2).

(The trace of Q is a pure gradient and drops out of M.) Both parts are odd in x and k, so the
self terms cancel. The sum of the two parts does not depend on xi (tests/test_far_field_plan.py).
"""

from __future__ import annotations

import math

import numpy as np

from dipsim.jit import jit

_SQRT_PI = math.sqrt(math.pi)


@jit(inline="always")
def radial_functions(r, xi, q, c):
    """(F1, F2, F3) of the real-space kernel u = x (F1 + F2 x_z^2) + e x_z F3 at |x| = r > 0.

    From the forms above with Q.x^ = q (x^_z e - x^/3), x^.Q.x^ = q (x^_z^2 - 1/3):
    F1 = -q (a1 + a2)/(3 r) + c B2, F2 = q a1/r^3 - c B3, F3 = q a2/r + 2 c B2."""
    xr = xi * r
    gauss = math.exp(-xr * xr) / _SQRT_PI
    erfc = math.erfc(xr)
    inv_r = 1.0 / r
    inv_r2 = inv_r * inv_r
    a1 = -3.0 * erfc * inv_r2 + gauss * xi * (8.0 * xr**4 - 4.0 * xr * xr - 6.0) * inv_r
    a2 = 8.0 * xi * xr * xr * (2.0 - xr * xr) * gauss * inv_r
    b0 = erfc * inv_r
    b1 = (b0 + 2.0 * xi * gauss) * inv_r2
    b2 = (3.0 * b1 + 4.0 * xi**3 * gauss) * inv_r2
    b3 = (5.0 * b2 + 8.0 * xi**5 * gauss) * inv_r2
    f1 = -q * (a1 + a2) / 3.0 * inv_r + c * b2
    f2 = q * a1 * inv_r2 * inv_r - c * b3
    f3 = q * a2 * inv_r + 2.0 * c * b2
    return f1, f2, f3


@jit(inline="always")
def pair_velocity(d0, d1, d2, r, xi, q, c):
    """Real-space velocity (u0, u1, u2) at separation (d0, d1, d2), |d| = r > 0."""
    f1, f2, f3 = radial_functions(r, xi, q, c)
    radial = f1 + f2 * d2 * d2
    return radial * d0, radial * d1, radial * d2 + f3 * d2


@jit()
def _real_space(dx, xi, q, c, out):
    for p in range(dx.shape[0]):
        d0, d1, d2 = dx[p, 0], dx[p, 1], dx[p, 2]
        r = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        out[p, 0], out[p, 1], out[p, 2] = pair_velocity(d0, d1, d2, r, xi, q, c)


def real_space(dx, xi: float, q: float, c: float) -> np.ndarray:
    """Real-space part (K, 3) of the split kernel at separations dx (K, 3), none zero.
    xi = 0 gives the free-space far field."""
    dx = np.ascontiguousarray(dx, dtype=np.float64).reshape(-1, 3)
    out = np.empty_like(dx)
    _real_space(dx, float(xi), float(q), float(c), out)
    return out


def fourier(k, xi: float, q: float, c: float) -> np.ndarray:
    """Fourier multiplier M(k), complex (K, 3), at wave vectors k (K, 3); zero at k = 0
    (zero mean flow). M is purely imaginary and odd in k."""
    k = np.asarray(k, dtype=np.float64)
    k2 = np.einsum("...i,...i->...", k, k)
    safe = np.where(k2 > 0, k2, 1.0)
    kz = k[..., 2]
    t = k2 / (4.0 * xi * xi)
    gauss = np.exp(-t)
    phi = (1.0 + t + 2.0 * t * t) * gauss  # k^4/8xi^4 = 2 t^2
    coef = np.where(k2 > 0, 4.0 * np.pi * kz / safe, 0.0)
    mult = (-(2.0 * q * phi * kz / safe + c * kz * gauss))[..., None] * k
    mult[..., 2] += 2.0 * q * phi
    return 1j * coef[..., None] * mult
