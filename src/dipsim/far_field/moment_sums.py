"""Periodic sums of the O(r^-3) far-field moments of the particle stress (docs/model.md §3.4,
"Suspension level"), units a = eps E0^2 = eta = 1, e = z.

Every sphere beta imposes on sphere alpha (R = x_alpha - x_beta, d = R/r, c = d . e), to first
order in the reflections, the kernels (all even in R, each r^-3 times a zero angular mean):

- its dipole field dE = p_j d_i d_j (1/r), p = -e/2 (the insulating sphere's dipole):
  dE = (e - 3 c d)/(2 r^3);
- the strain of its stresslet flow S0 = 9 pi (ee - I/3) (u = -(3/8 pi) x (x.S0.x)/r^5):
  e^inf = (1/8 pi)[S0_im d_l d_m + S0_lm d_i d_m](1/r) - (1/8 pi) S0_mn d_i d_l d_m d_n r
        = -(3/8 pi r^3)[(d.S0.d)(I - 5 dd) + d (S0 d) + (S0 d) d];
- its pressure at the centre p = -(1/4 pi) S0_jk d_j d_k (1/r), giving T = -(4 pi/3) p
  = (d.S0.d)/r^3;
- and the point-dipole DEP force F = -grad U, U = pi (1 - 3 c^2)/r^3, whose virial
  W = R (x) F (units eps E0^2 a^3) is summed for the force part of the stress.

The ICEP moment the field and strain give is 9 pi [e dE + dE e - (2/3)(e.dE) I] + (20/3) pi e^inf.

The lattice sums over all ordered pairs alpha != beta and all periodic images are conditionally
convergent; dipsim takes them with the k = 0 term left out: the potential and the velocity are
periodic, so the mean field is E0 and the mean strain zero (the electrodes fix the potential drop;
the box does not deform). This is the spherical pair sum plus the mean-field term -n <K^(k)> of
each kernel (<K^(k)> its Fourier transform's mean over directions): the Lorentz field (4 pi/3) n p
for dE, the mean strain n S0/5 for e^inf (Batchelor & Green, J. Fluid Mech. 56, 401, 1972),
nothing for T (tests/test_far_field_moment_sums.py measures it). Split by Ewald with parameter xi
(1/r = erfc(xi r)/r + erf(xi r)/r; for the biharmonic r the split whose real part has
D r = erfc(xi r)/r, D = (1/r) d/dr, i.e. Fourier screening (1 + k^2/4 xi^2) exp(-k^2/4 xi^2),
Hasimoto 1959):

    real space, B_l = (-D)^l erfc(xi r)/r (`kernels`' B functions), x the separation:
        dE = -(1/2)[(x.e) x B2 - e B1]
        e^inf = (1/8 pi)[-(S0 x (x) x + x (x) S0 x) B2 - (x.S0.x) I B2 + x (x) x (x.S0.x) B3]
        T = (x.S0.x) B2/3,   F = pi [2 (x.e) e B2 - (x.e)^2 x B3 + x B2],  W = x (x) F
    Fourier, G = exp(-k^2/4 xi^2), k^ = k/|k|, c_k = k^.e, sum over k != 0 of (1/V) |S(k)|^2 times
        dE: 2 pi k^ c_k G
        e^inf: [-(k^ (x) S0 k^ + S0 k^ (x) k^)/2 + k^ (x) k^ (k^.S0.k^)(1 + k^2/4 xi^2)] G
        T: -(4 pi/3)(k^.S0.k^) G
        W: 4 pi^2 G [c_k^2 I + 2 c_k e (x) k^ - 2 c_k^2 k^ (x) k^ - c_k^2 k (x) k/(2 xi^2)]
    self terms (alpha = beta, no image): dE 2 xi^3/(3 sqrt pi) e per sphere, the others zero.

W's Fourier form is the transform of -x_i d_j U: the virial of the images (the strain derivative
of the Ewald energy, Nymand & Linse, J. Chem. Phys. 112, 6152, 2000). The real-space sum runs
over the minimum-image pairs closer than r_cut <= L/2; its error and the Fourier part's fall as
exp(-s^2), s = xi r_cut = k_max/(2 xi) (`moment_sum_parameters`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dipsim.errors import InputError
from dipsim.jit import jit

S0 = 9.0 * math.pi  # the isolated ICEP stresslet's amplitude (pair.stress.ISOLATED_ICEP_STRESSLET)
FAXEN_STRESSLET = 20.0 * math.pi / 3.0  # stresslet of a rigid sphere per unit strain (Faxen)
_SQRT_PI = math.sqrt(math.pi)
# one-thread costs (seconds) of a real-space pair and a (sphere, wave vector) term, measured
# with benchmarks/particle_stress.py on VM-4; they only balance r_cut against the grid
_PAIR_COST, _MODE_COST = 60e-9, 2.7e-9


@dataclass(frozen=True)
class MomentSumParameters:
    """Ewald parameter xi (1/a), real-space cut-off (a), largest wave index m_max, and s."""

    xi: float
    r_cut: float
    m_max: int
    s: float


def moment_sum_parameters(
    n_particles: int, box_length: float, tol: float, r_min: float = 0.0
) -> MomentSumParameters:
    """Parameters for relative error ~tol of each sum: s = sqrt(ln(1/tol)) + 0.5 (both parts'
    relative errors ~exp(-s^2)), r_cut in [max(r_min, 2), L/2] minimising the modelled cost
    N (rho (2 pi/3) r_cut^3 pair + (2 pi/3) m_max^3 mode costs), xi = s/r_cut,
    k_max = 2 s xi = 2 pi m_max / L. A pure function of its arguments."""
    if not 0 < tol < 1:
        raise InputError(f"tol: must lie in (0, 1), got {tol!r}")
    L = float(box_length)
    s = math.sqrt(math.log(1.0 / tol)) + 0.5
    rho = n_particles / L**3
    lo, hi = max(r_min, 2.0), 0.5 * L
    if lo > hi:
        raise InputError(f"box_length: L/2 = {hi:g} is below the pair cut-off {lo:g}")

    def m_of(r_cut):
        return max(1, math.ceil(2.0 * s * s / r_cut * L / (2.0 * math.pi)))

    def cost(r_cut):
        return rho * r_cut**3 * _PAIR_COST + m_of(r_cut) ** 3 * _MODE_COST

    grid = np.linspace(lo, hi, 64)
    r_cut = float(grid[np.argmin([cost(r) for r in grid])])
    return MomentSumParameters(s / r_cut, r_cut, m_of(r_cut), s)


@jit(inline="always")
def _b_functions(r, xi, xi3, xi5):
    """B1, B2, B3 of erfc(xi r)/r (docs/model.md §4; xi = 0: 1/r^3, 3/r^5, 15/r^7), with
    xi3 = xi^3 and xi5 = xi^5."""
    xr = xi * r
    gauss = math.exp(-xr * xr) / _SQRT_PI
    inv_r2 = 1.0 / (r * r)
    b0 = math.erfc(xr) / r
    b1 = (b0 + 2.0 * xi * gauss) * inv_r2
    b2 = (3.0 * b1 + 4.0 * xi3 * gauss) * inv_r2
    b3 = (5.0 * b2 + 8.0 * xi5 * gauss) * inv_r2
    return b1, b2, b3


@jit()
def _real_space(dx, r, xi, r_near, out):
    """Sums over the pairs (dx, r) of the real-space kernels, each pair counted for both of
    its spheres (the kernels are even): out[0:3] dE, out[3:12] e^inf, out[12] T, out[13:22] W,
    and out[22:31] the far-field DEP moment M_DEP of the pairs with r >= r_near
    (`pair.stress.far_field_stress_functions`). Scalar accumulators, one pass."""
    c_s = 2.0 / (8.0 * math.pi)
    xi3, xi5 = xi**3, xi**5
    f0 = f1 = f2 = 0.0
    e00 = e01 = e02 = e11 = e12 = e22 = 0.0
    tr = 0.0
    g00 = g01 = g02 = g11 = g12 = g22 = h0 = h1 = h2 = 0.0
    m00 = m01 = m02 = m11 = m12 = m22 = 0.0
    for p in range(dx.shape[0]):
        x0, x1, x2 = dx[p, 0], dx[p, 1], dx[p, 2]
        rp = r[p]
        b1, b2, b3 = _b_functions(rp, xi, xi3, xi5)
        # dE = -(1/2)[(x.e) x B2 - e B1], both spheres
        f0 -= x2 * x0 * b2
        f1 -= x2 * x1 * b2
        f2 -= x2 * x2 * b2 - b1
        # S0 x / s0 with S0 = s0 (ee - I/3), and x.S0.x / s0
        s_0, s_1, s_2 = -x0 / 3.0, -x1 / 3.0, 2.0 * x2 / 3.0
        xsx = x0 * s_0 + x1 * s_1 + x2 * s_2
        q = xsx * b3
        e00 += -2.0 * s_0 * x0 * b2 + x0 * x0 * q - xsx * b2
        e01 += -(s_0 * x1 + x0 * s_1) * b2 + x0 * x1 * q
        e02 += -(s_0 * x2 + x0 * s_2) * b2 + x0 * x2 * q
        e11 += -2.0 * s_1 * x1 * b2 + x1 * x1 * q - xsx * b2
        e12 += -(s_1 * x2 + x1 * s_2) * b2 + x1 * x2 * q
        e22 += -2.0 * s_2 * x2 * b2 + x2 * x2 * q - xsx * b2
        tr += xsx * b2
        # W = x (x) F, F = pi [g x + 2 (x.e) B2 e], g = B2 - (x.e)^2 B3:
        # W = pi [g x (x) x + 2 B2 (x.e) x (x) e]
        g = b2 - x2 * x2 * b3
        g00 += g * x0 * x0
        g01 += g * x0 * x1
        g02 += g * x0 * x2
        g11 += g * x1 * x1
        g12 += g * x1 * x2
        g22 += g * x2 * x2
        h = b2 * x2
        h0 += h * x0
        h1 += h * x1
        h2 += h * x2
        if rp >= r_near:
            # M_DEP = (F.d)[(5/2) dd - I/2] / r^2, F.d = 6 pi (1/2 - (3/2) c^2) r^-4
            inv2 = 1.0 / (rp * rp)
            a = (0.5 - 1.5 * x2 * x2 * inv2) * inv2 * inv2 * inv2
            m00 += a * (2.5 * x0 * x0 * inv2 - 0.5)
            m01 += a * 2.5 * x0 * x1 * inv2
            m02 += a * 2.5 * x0 * x2 * inv2
            m11 += a * (2.5 * x1 * x1 * inv2 - 0.5)
            m12 += a * 2.5 * x1 * x2 * inv2
            m22 += a * (2.5 * x2 * x2 * inv2 - 0.5)
    s0 = S0 * c_s
    out[0] += f0
    out[1] += f1
    out[2] += f2
    for k, v in enumerate((e00, e01, e02, e01, e11, e12, e02, e12, e22)):
        out[3 + k] += s0 * v
    out[12] += 2.0 * S0 * tr / 3.0
    pi2 = 2.0 * math.pi  # pi, both spheres
    for k, v in enumerate((g00, g01, g02, g01, g11, g12, g02, g12, g22)):
        out[13 + k] += pi2 * v
    out[13 + 2] += 2.0 * pi2 * h0
    out[13 + 5] += 2.0 * pi2 * h1
    out[13 + 8] += 2.0 * pi2 * h2
    dep = 12.0 * math.pi
    for k, v in enumerate((m00, m01, m02, m01, m11, m12, m02, m12, m22)):
        out[22 + k] += dep * v


@jit()
def _structure_factor_sum(x, L, m_index, weights, out):
    """sum over the wave vectors k = 2 pi m/L of the half space (m_index (K, 3), and -k by
    symmetry) of weights[k, :] |S(k)|^2, S(k) = sum_beta exp(i k . x_beta), into out."""
    n = x.shape[0]
    m_max = 0
    for q in range(m_index.shape[0]):
        for d in range(3):
            m_max = max(m_max, abs(m_index[q, d]))
    width = 2 * m_max + 1
    cos = np.empty((3, width, n))
    sin = np.empty((3, width, n))
    for d in range(3):
        for b in range(n):
            phase = 2.0 * math.pi * x[b, d] / L
            for m in range(-m_max, m_max + 1):
                cos[d, m + m_max, b] = math.cos(m * phase)
                sin[d, m + m_max, b] = math.sin(m * phase)
    for q in range(m_index.shape[0]):
        ix, iy, iz = m_index[q, 0] + m_max, m_index[q, 1] + m_max, m_index[q, 2] + m_max
        re, im = 0.0, 0.0
        for b in range(n):
            ar, ai = cos[0, ix, b], sin[0, ix, b]
            br, bi = cos[1, iy, b], sin[1, iy, b]
            cr, ci = cos[2, iz, b], sin[2, iz, b]
            pr, pi_ = ar * br - ai * bi, ar * bi + ai * br
            re += pr * cr - pi_ * ci
            im += pr * ci + pi_ * cr
        power = re * re + im * im
        for c in range(weights.shape[1]):
            out[c] += weights[q, c] * power


def half_space_modes(m_max: int) -> np.ndarray:
    """Integer wave vectors m (K, 3) with 0 < |m| <= m_max, one of each pair +-m."""
    r = np.arange(-m_max, m_max + 1)
    m = np.stack(np.meshgrid(r, r, r, indexing="ij"), axis=-1).reshape(-1, 3)
    m = m[np.einsum("ki,ki->k", m, m) <= m_max * m_max]
    key = m[:, 2] * (2 * m_max + 1) ** 2 + m[:, 1] * (2 * m_max + 1) + m[:, 0]
    return np.ascontiguousarray(m[key > 0], dtype=np.int64)


def fourier_multipliers(k: np.ndarray, xi: float) -> np.ndarray:
    """(K, 22) Fourier kernels at wave vectors k (K, 3), none zero, in `_real_space`'s layout:
    dE (3), e^inf (9), T (1), W (9) (module docstring)."""
    k = np.asarray(k, dtype=np.float64)
    k2 = np.einsum("ki,ki->k", k, k)
    kh = k / np.sqrt(k2)[:, None]
    g = np.exp(-k2 / (4.0 * xi * xi))
    ck = kh[:, 2]
    e = np.array([0.0, 0.0, 1.0])
    s0 = S0 * (np.outer(e, e) - np.eye(3) / 3.0)
    sk = kh @ s0
    ksk = np.einsum("ki,ki->k", kh, sk)
    field = 2.0 * math.pi * (ck * g)[:, None] * kh
    outer = kh[:, :, None] * sk[:, None, :]
    kk = kh[:, :, None] * kh[:, None, :]
    strain = (
        -0.5 * (outer + np.swapaxes(outer, 1, 2))
        + kk * (ksk * (1.0 + k2 / (4 * xi * xi)))[:, None, None]
    )
    strain *= g[:, None, None]
    trace = -(4.0 * math.pi / 3.0) * ksk * g
    ek = e[None, :, None] * kh[:, None, :]
    virial = (
        (ck * ck)[:, None, None] * np.eye(3)
        + 2.0 * ck[:, None, None] * ek
        - 2.0 * (ck * ck)[:, None, None] * kk
        - (ck * ck / (2.0 * xi * xi))[:, None, None] * (k[:, :, None] * k[:, None, :])
    ) * (4.0 * math.pi**2 * g)[:, None, None]
    return np.concatenate(
        [field, strain.reshape(-1, 9), trace[:, None], virial.reshape(-1, 9)], axis=1
    )


@dataclass(frozen=True)
class MomentSums:
    """Sums over all ordered pairs alpha != beta and their images (units as the module):
    ``field`` (3,) of dE, ``strain`` (3, 3) of e^inf, ``trace`` of T, ``virial`` (3, 3) of W;
    ``dep_moment`` (3, 3) the far-field DEP moments of the real-space pairs beyond r_near;
    ``moment`` (3, 3) = the ICEP moments they give, sum of 9 pi [e dE + dE e - (2/3)(e.dE) I]
    + (20/3) pi e^inf + T I."""

    field: np.ndarray
    strain: np.ndarray
    trace: float
    virial: np.ndarray
    dep_moment: np.ndarray

    @property
    def moment(self) -> np.ndarray:
        e = np.array([0.0, 0.0, 1.0])
        ed = np.outer(e, self.field)
        s = S0 * (ed + ed.T - (2.0 / 3.0) * float(self.field @ e) * np.eye(3))
        return s + FAXEN_STRESSLET * self.strain + self.trace * np.eye(3)


_SIZE = 31  # the entries of `_real_space`'s output


def _unpack(out: np.ndarray) -> MomentSums:
    return MomentSums(
        out[0:3].copy(),
        out[3:12].reshape(3, 3).copy(),
        float(out[12]),
        out[13:22].reshape(3, 3).copy(),
        out[22:31].reshape(3, 3).copy(),
    )


def real_space_sums(dx, r, xi: float, r_near: float = math.inf) -> MomentSums:
    """The real-space part summed over the unordered pairs (dx (K, 3), r (K,)), both ways;
    xi = 0 gives the free-space kernels; the DEP moments of the pairs with r >= r_near."""
    out = np.zeros(_SIZE)
    dx = np.ascontiguousarray(dx, np.float64).reshape(-1, 3)
    _real_space(dx, np.ascontiguousarray(r, np.float64), float(xi), float(r_near), out)
    return _unpack(out)


class MomentSumPlan:
    """The periodic sums (k = 0 left out) for N spheres in a cube of side L at relative
    accuracy ~tol: the wave vectors and their kernels are set up once, `evaluate(x, pairs)`
    per frame. ``r_min``: the smallest real-space cut-off the caller's pair list needs."""

    def __init__(self, n_particles: int, box_length: float, tol: float = 1e-6, r_min=0.0):
        self.n_particles = int(n_particles)
        self.box_length = float(box_length)
        self.parameters = moment_sum_parameters(n_particles, box_length, tol, r_min)
        p = self.parameters
        self._modes = half_space_modes(p.m_max)
        k = 2.0 * math.pi / self.box_length * self._modes
        # both halves of k-space and 1/V (the first 22 entries: no real-space-only DEP moments)
        self._weights = np.ascontiguousarray(
            2.0 / self.box_length**3 * fourier_multipliers(k, p.xi)
        )
        self._self = np.zeros(_SIZE)
        self._self[2] = self.n_particles * 2.0 * p.xi**3 / (3.0 * _SQRT_PI)

    def fourier(self, x) -> MomentSums:
        """The Fourier part minus the self terms."""
        out = np.zeros(_SIZE)
        x = np.ascontiguousarray(x, np.float64)
        _structure_factor_sum(x, self.box_length, self._modes, self._weights, out)
        return _unpack(out - self._self)

    def evaluate(self, x, dx, r, r_near: float = math.inf) -> MomentSums:
        """The sums for positions x (N, 3) whose minimum-image pairs closer than r_cut are
        (dx, r) (pairs beyond add their negligible real-space terms); DEP moments of the pairs
        beyond r_near."""
        real = real_space_sums(dx, r, self.parameters.xi, r_near)
        four = self.fourier(x)
        return MomentSums(
            *(
                getattr(real, f) + getattr(four, f)
                for f in ("field", "strain", "trace", "virial", "dep_moment")
            )
        )
