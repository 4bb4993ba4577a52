"""Periodic far-field velocities: Hasimoto–Ewald sums of both kernel families (docs/model.md §4).

    u_alpha = sum_(beta, images) [lambda^2 + lambda^4 far-field kernel](x_alpha - x_beta)

with zero mean flow, split by `far_field.kernels` into a real-space and a Fourier-space sum.

- `method="direct"`: the reference. Real space over all pairs and enough images, Fourier space
  over an explicit ball of wave vectors, in float64; truncations erfc-small (about 1e-12 of the
  velocity scale). O(N^2); for N up to about 10^3.
- `method="spectral"` (default): `FarFieldPlan`. Real space by `far_field.real_space.RealSpaceSum`
  (vectorized pair sum over a cell list); Fourier space by the particle mesh of
  `far_field.mesh.FourierMesh` (spread, one real FFT, an inverse complex and an inverse real FFT,
  interpolate). O(N log N).
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from dipsim.cell_list import check_box, check_distinct, check_positions
from dipsim.errors import InputError
from dipsim.far_field.kernels import fourier, pair_velocity
from dipsim.far_field.mesh import FourierMesh
from dipsim.far_field.parameters import (
    FarFieldParameters,
    check_tol,
    far_field_parameters,
    strengths,
)
from dipsim.far_field.real_space import RealSpaceSum
from dipsim.jit import jit
from dipsim.periodic_box import minimum_image_separation, wrap

METHODS = ("spectral", "direct")

# Direct sum: xi r_c = k_max / (2 xi) = _DIRECT_S, so that truncated terms are below ~1e-12.
_DIRECT_S = 6.5


# --- direct reference ---------------------------------------------------------------------


@jit()
def _direct_real(x, L, xi, q, c, r_cut, n_img, u):
    """Real-space sum over all ordered pairs (alpha, beta) and images n in [-n_img, n_img]^3 of
    the minimum image, r < r_cut (self images included: they cancel)."""
    n = x.shape[0]
    rc2 = r_cut * r_cut
    inv_l = 1.0 / L
    for a in range(n):
        for b in range(n):
            e0, e1, e2 = minimum_image_separation(x, a, b, L, inv_l)
            for i0 in range(-n_img, n_img + 1):
                for i1 in range(-n_img, n_img + 1):
                    for i2 in range(-n_img, n_img + 1):
                        d0 = e0 + i0 * L
                        d1 = e1 + i1 * L
                        d2 = e2 + i2 * L
                        r2 = d0 * d0 + d1 * d1 + d2 * d2
                        if r2 >= rc2 or r2 == 0.0:
                            continue
                        v0, v1, v2 = pair_velocity(d0, d1, d2, math.sqrt(r2), xi, q, c)
                        u[a, 0] += v0
                        u[a, 1] += v1
                        u[a, 2] += v2


def half_space_modes(m_max: int) -> np.ndarray:
    """Integer wave vectors m != 0 with |m| <= m_max, one of each pair (m, -m): (K, 3)."""
    r = np.arange(-m_max, m_max + 1)
    m = np.stack(np.meshgrid(r, r, r, indexing="ij"), axis=-1).reshape(-1, 3)
    positive = (m[:, 0] > 0) | ((m[:, 0] == 0) & ((m[:, 1] > 0) | ((m[:, 1] == 0) & (m[:, 2] > 0))))
    return m[positive & (np.einsum("ij,ij->i", m, m) <= m_max * m_max)]


def direct_velocities(x, L: float, q: float, c: float, xi: float | None = None) -> np.ndarray:
    """Reference Ewald sum, (N, 3), for positions x (N, 3) in a box of side L.

    Real space up to r_cut = s/xi, Fourier space up to k_max = 2 xi s, s = 6.5: the neglected
    terms carry erfc(s) ~ exp(-s^2) ~ 5e-19 times polynomial factors. Default xi = s/L (real
    space within one box length). The pairs (k, -k) combine into
    u = -(2/V) sum_(half space) Im M(k) Im[exp(i k.x_alpha) S(k)].
    """
    x = wrap(x, L)
    check_distinct(x, L)  # the sums below skip r = 0, so a coincident pair would go unseen
    n = x.shape[0]
    xi = _DIRECT_S / L if xi is None else float(xi)
    r_cut = _DIRECT_S / xi
    u = np.zeros((n, 3))
    _direct_real(x, L, xi, q, c, r_cut, int(np.floor(r_cut / L + 0.5)), u)
    k = 2.0 * np.pi / L * half_space_modes(int(np.ceil(2.0 * xi * _DIRECT_S * L / (2.0 * np.pi))))
    mult = fourier(k, xi, q, c).imag
    chunk = max(1, 2**22 // n)
    for s in range(0, len(k), chunk):
        phase = x @ k[s : s + chunk].T  # (N, K)
        cos, sin = np.cos(phase), np.sin(phase)
        im = sin * cos.sum(axis=0) - cos * sin.sum(axis=0)  # Im[exp(i k.x_alpha) S(k)]
        u -= (2.0 / L**3) * (im @ mult[s : s + chunk])
    return u


# --- spectral plan --------------------------------------------------------------------------


class FarFieldPlan:
    """Reusable set-up of the spectral far field, built from a `FarFieldParameters`
    (`far_field.parameters.far_field_parameters`: the accuracy budget, r_cut from the cost
    model, the mesh), kept as ``parameters``; the real-space sum and the mesh (`mesh`, a
    `far_field.mesh.FourierMesh`) are built from it once. nthreads: threads (with two or more,
    the real-space row blocks are shared out while the mesh runs, see `evaluate`; the velocities
    are bitwise the same for any number). A context manager: leaving it (or `close`) ends the
    pool threads; a closed plan still evaluates, on the calling thread.
    """

    def __init__(self, parameters: FarFieldParameters, *, nthreads: int = 1):
        p = self.parameters = parameters
        if int(nthreads) < 1:
            raise InputError(f"nthreads: must be a positive integer, got {nthreads}")
        self.n, self.L, self.tol, self.mechanism = p.n, p.box_length, p.tol, p.mechanism
        self.q, self.c, self.r_cut, self.xi = p.q, p.c, p.r_cut, p.xi
        self.nthreads = int(nthreads)
        # with T threads: the mesh on the calling thread (its numba kernels and FFTs on
        # T - T // 2 threads: its FFTs are serial on small grids) while T // 2 pool threads run
        # real-space row blocks; the calling thread joins them when the mesh is done (N = 1000,
        # phi 0.5, two threads: see docs/benchmarks.md)
        self._helpers = self.nthreads // 2
        self._pool = ThreadPoolExecutor(self._helpers) if self._helpers else None
        args = (p.box_length, p.r_cut, p.xi, p.q, p.c, p.kernel_degree)
        self._real = RealSpaceSum(p.n, *args, cells=p.cells)
        window = (p.window_width, p.window_beta)
        mesh_threads = self.nthreads - self._helpers
        self.mesh = FourierMesh(p.box_length, p.xi, p.q, p.c, p.m_max, *window, mesh_threads,
                                p.fft_precision)  # fmt: skip

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        """End the pool threads (waiting for them); the plan goes on without them."""
        if self._pool is not None:
            self._pool.shutdown()
        self._pool, self._helpers = None, 0

    def evaluate(self, x) -> np.ndarray:
        """Far-field velocities (N, 3) at positions x (N, 3) (any real values: wrapped)."""
        work = self._real.start(x)
        helpers = [self._pool.submit(work.drain) for _ in range(self._helpers)]
        fourier = self.fourier_part(x)  # numba kernels release the GIL
        work.drain()
        for h in helpers:
            h.result()
        u = work.result() + fourier
        if not np.isfinite(u).all():  # a check per step that costs nothing when all is well
            check_distinct(x, self.L)
        return u

    def real_part(self, x) -> np.ndarray:
        """Real-space sum alone (N, 3) (`far_field.real_space.RealSpaceSum`)."""
        return self._real.evaluate(x)

    def fourier_part(self, x) -> np.ndarray:
        """Fourier-space sum alone (N, 3) (`far_field.mesh.FourierMesh`; x wrapped)."""
        return self.mesh.evaluate(x)


def far_field_velocities(x, L, mechanism: str = "dip", tol: float = 1e-6, method="spectral"):
    """Periodic far-field velocities (N, 3), units U0, of particles at x (N, 3) in [0, L)^3.

    mechanism in {"dip", "icep", "dep"}; tol: accuracy relative to the velocity scale
    (spectral); method "spectral" (FarFieldPlan) or "direct" (reference Ewald sum, O(N^2)).
    """
    x = check_positions(x)
    L = check_box(L)
    tol = check_tol(tol)
    q, c = strengths(mechanism)
    if method == "direct":
        return direct_velocities(x, L, q, c)
    if method == "spectral":
        return FarFieldPlan(far_field_parameters(x.shape[0], L, mechanism, tol)).evaluate(x)
    raise InputError(f"method: {method!r} is not one of {', '.join(METHODS)}")
