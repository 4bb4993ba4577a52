"""The far-field accuracy budget, the error models, and every parameter they fix (docs/model.md §4).

One requested accuracy tol (the largest velocity error relative to the velocity scale max |u|)
is shared out once, by `error_budget`, among the approximations of the spectral Ewald sum;
`far_field_parameters` then resolves, as a pure function of (n, L, mechanism, tol), the cheapest
(by a one-thread cost model) set of parameters whose modelled errors fit their shares.

Error models (fitted and checked in benchmarks/far_field_error.py): each part's rms error per
particle follows from the kernels themselves for uncorrelated positions of number density
rho = n / L^3 (Kolafa & Perram, Mol. Simul. 9, 351 (1992); Deserno & Holm, J. Chem. Phys. 109,
7694 (1998)):

- real space: d_R^2 = rho int_(r > r_cut) |K_xi(r)|^2 d^3r (`real_rms`);
- Fourier space: d_F^2 = (n / V^2) sum_(k outside the mesh's modes) |M(k)|^2 (`fourier_rms`);
- window (`mesh.window_error`): the window's own error, a fraction of the Fourier part's rms
  d_M (`fourier_part_rms`), plus the aliases of the modes at the grid's Nyquist frequency,
  ``_EDGE_ALIAS`` times their truncation rms;
- rounding: single-precision FFTs add `mesh.SINGLE_FFT_ERROR` d_M (double precision: none
  modelled, ~1e-16).

A part's largest error over the 3 n components is modelled as ``_PEAK`` sqrt(2 ln 3n) times its
rms, in units of the free pair's velocity at contact (`velocity_scale`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass

import numpy as np

from dipsim.cell_list import check_box
from dipsim.errors import InputError
from dipsim.far_field.kernels import fourier, real_space
from dipsim.far_field.mesh import SINGLE_FFT_ERROR, fft_size, grid_size, window, window_error
from dipsim.far_field.real_space import choose_cells, kernel_degree
from dipsim.mechanisms import check_mechanism, lambda4_strength, stokes_dipole_strength


def strengths(mechanism: str) -> tuple[float, float]:
    """(q, c): lambda^2 strength q (Q = q (e e - I/3)) and lambda^4 strength c."""
    check_mechanism(mechanism)
    return stokes_dipole_strength(mechanism), lambda4_strength(mechanism)


def check_tol(tol) -> float:
    """tol as a float in (0, 0.1], or InputError."""
    tol = float(tol)
    if not (0.0 < tol <= 0.1):
        raise InputError(f"tol: must lie in (0, 0.1], got {tol}")
    return tol


@dataclass(frozen=True)
class ErrorBudget:
    """Largest error allowed to each approximation, relative to max |u| (kernel: to the local
    kernel)."""

    tol: float
    fourier: float  # truncation of the Fourier sum at m_max, and the aliases at the grid's edge
    real: float  # truncation of the real-space sum at r_cut
    window: float  # the mesh's spreading and interpolation window
    kernel: float  # the polynomial erfcx/exp of the real-space kernel
    rounding: float  # single-precision FFTs, where their round-off fits (else double)
    reasons: str


# Why each share is what it is. The parts add to tol; tests/test_far_field_plan.py holds the
# total to tol against the direct Ewald sum.
BUDGET_REASONS = (
    "Real-space truncation 0.3 tol: its model (the kernel's squared tail times the number "
    "density) put the largest error at 1-4 times the measured one.",
    "Fourier truncation with the aliases at the grid's Nyquist frequency 0.3 tol: the model of "
    "the first modes cut off (11 times their rms with the aliases) at 1-4 times the measured.",
    "Window 0.3 tol: its error per width, relative to the Fourier part's rms, was measured "
    "within 0.7-1 of its model; the three shares add to 0.9 tol.",
    "Kernel tol/100: the degree-9 polynomials (~1e-10 of the local kernel) are used where that "
    "leaves a factor 10 to spare, the degree-12 ones (round-off) below.",
    "Rounding 0.09 tol, the rest: the mesh's FFTs run in single precision where their modelled "
    "round-off (1.5 float32 eps of the Fourier part's rms; 0.26-0.9 eps measured) fits it, in "
    "double precision elsewhere (tol below ~5e-5).",
)
_SHARE = 0.3


def error_budget(tol: float) -> ErrorBudget:
    """How tol is shared out (`BUDGET_REASONS`): the one place these fractions are decided."""
    tol = check_tol(tol)
    return ErrorBudget(
        tol=tol,
        fourier=_SHARE * tol,
        real=_SHARE * tol,
        window=_SHARE * tol,
        kernel=tol / 100,
        rounding=0.09 * tol,
        reasons=" ".join(BUDGET_REASONS),
    )


# Quadratures of the rms models: cos(theta) to the field (exact for the kernels' polynomials in
# it), xi (r - r_cut) or k / k_max on [0, 4] / [0, 1], tangential wave numbers (Gauss-Hermite).
_MU, _MU_W = np.polynomial.legendre.leggauss(8)
_T, _T_W = np.polynomial.legendre.leggauss(48)
_H, _H_W = np.polynomial.hermite.hermgauss(12)

# Largest error over 3n components = _PEAK sqrt(2 ln 3n) rms / velocity_scale: measured
# 0.3-1 times the truth at N = 200 and 1000, phi 0.05-0.59 (benchmarks/far_field_error.py; the
# spread is max |u| / velocity_scale, 0.65-1.8 in hard-sphere packings).
_PEAK = 1.1
# The window's aliases of the first modes beyond m_max (the grid's Nyquist frequency, P = 2
# m_max + 2): measured 2-10 times those modes' truncation rms.
_EDGE_ALIAS = 10.0
_CONTACT = 2.0  # the velocity scale's separation (sphere contact, units a)
_XI_RANGE = (1e-3, 1e2)  # where xi is sought (1/a; the chosen ones lie in 0.1-2)
_MIN_CUT = 4.0  # smallest r_cut: beyond two diameters g(r) ~ 1, as the real-space model assumes


def _directions(r):
    """Separations r (R,) x the quadrature's directions: (R, len(_MU), 3)."""
    s = np.sqrt(1.0 - _MU**2)
    unit = np.stack([s, np.zeros_like(s), _MU], axis=-1)
    return np.asarray(r, dtype=float)[:, None, None] * unit


def velocity_scale(q: float, c: float) -> float:
    """Largest velocity component of the free pair at contact (R = 2a) over orientations: the
    unit of the error models (max |u| of the suspensions measured 0.65-1.8 times it)."""
    u = real_space(_directions([_CONTACT]).reshape(-1, 3), 0.0, q, c)
    return float(np.abs(u).max())


def real_rms(density: float, xi: float, r_cut: float, q: float, c: float) -> float:
    """rms |velocity error| of cutting the real-space sum at r_cut: rho int_(r > r_cut) |K|^2
    d^3r (uncorrelated positions; the kernel averaged over directions)."""
    r = r_cut + 2.0 * (1.0 + _T) / xi  # to xi (r - r_cut) = 4: the rest is below exp(-32)
    u = real_space(_directions(r).reshape(-1, 3), xi, q, c).reshape(len(r), len(_MU), 3)
    k2 = (u**2).sum(axis=-1) @ (0.5 * _MU_W)
    return math.sqrt(density * np.sum((2.0 / xi) * _T_W * 4.0 * math.pi * r * r * k2))


def _face_nodes():
    """Tangential Gauss-Hermite nodes (per unit sqrt(2) xi) of one face, the weights with the
    Gaussian divided out, and the faces' normals and multiplicities: (3, 2 * H^2, 2, ...)."""
    a, b = (g.ravel() for g in np.meshgrid(_H, _H, indexing="ij"))
    weight = np.outer(_H_W * np.exp(_H**2), _H_W * np.exp(_H**2)).ravel()
    zero, one = np.zeros_like(a), np.ones_like(a)
    # faces normal to x (and y alike: 4 faces) and to z (2): tangential nodes, normal unit
    tangential = np.concatenate([np.stack([zero, a, b], -1), np.stack([a, b, zero], -1)])
    normal = np.concatenate([np.stack([one, zero, zero], -1), np.stack([zero, zero, one], -1)])
    faces = np.concatenate([4.0 * weight, 2.0 * weight])
    return tangential, normal, faces


_FACE_TANGENTIAL, _FACE_NORMAL, _FACE_WEIGHT = _face_nodes()


def fourier_rms(n: int, L: float, xi: float, m_max: int, q: float, c: float) -> float:
    """rms |velocity error| of keeping only the modes |m_i| <= m_max: (n / V^2) sum |M(k)|^2 over
    the next two layers of modes on the six faces of that cube (the rest is smaller by
    exp(-(2 pi / L)^2 (2 m_max) / xi^2)), the sum along each face as an integral (Gauss-Hermite,
    the modes' Gaussian decay across the face spans several modes)."""
    layers = 2.0 * math.pi * (m_max + np.array([1.0, 2.0])) / L
    k = (math.sqrt(2.0) * xi) * _FACE_TANGENTIAL + layers[:, None, None] * _FACE_NORMAL
    m2 = (np.abs(fourier(k, xi, q, c)) ** 2).sum(axis=-1)
    total = 2.0 * xi * xi * np.sum(m2 * _FACE_WEIGHT)
    return math.sqrt(n / L**6 * (L / (2.0 * math.pi)) ** 2 * total)


def fourier_part_rms(n: int, L: float, xi: float, m_max: int, q: float, c: float) -> float:
    """rms |velocity| of the Fourier part for uncorrelated positions, modes |k| < k_max =
    2 pi m_max / L: (n / V) int |M(k)|^2 d^3k / (2 pi)^3 (the window error's scale)."""
    k_max = 2.0 * math.pi * m_max / L
    k = 0.5 * k_max * (1.0 + _T)
    m2 = (np.abs(fourier(_directions(k), xi, q, c)) ** 2).sum(axis=-1) @ (0.5 * _MU_W)
    integral = np.sum(0.5 * k_max * _T_W * 4.0 * math.pi * k * k * m2)
    return math.sqrt(n / L**3 * integral / (2.0 * math.pi) ** 3)


def peak(n: int, q: float, c: float) -> float:
    """Largest error over the 3n velocity components per unit rms, relative to max |u|."""
    return _PEAK * math.sqrt(2.0 * math.log(3.0 * n)) / velocity_scale(q, c)


def mode_limit(xi: float, s_fourier: float, L: float) -> int:
    """m_max: the largest mode index per axis, k_max = 2 pi m_max / L >= 2 xi s_fourier."""
    return int(math.ceil(2.0 * xi * s_fourier * L / (2.0 * math.pi)))


def _bisect(f, lo: float, hi: float, steps: int = 30) -> tuple[float, float]:
    """The final bracket (lo, hi) of the root of f (increasing) in [lo, hi], geometric
    bisection: f(lo) < 0 <= f(hi) where it held at the start."""
    for _ in range(steps):
        mid = math.sqrt(lo * hi)
        if f(mid) < 0:
            lo = mid
        else:
            hi = mid
    return lo, hi


# Cost model of one evaluation (seconds per real-space pair, per particle and window weight,
# per grid point and log2 of the grid size for the four FFTs, fold and pad). The constants and
# the measurements behind them are in docs/benchmarks.md ("Cost model"); only their ratios
# matter: they pick the grid. One per-pair constant (the cell-list one), so that the modelled
# cost grows with r_cut and a looser tol can never be modelled slower.
_PAIR_COST, _WEIGHT_COST, _GRID_COST = 30e-9, 3e-9, 4e-9


def modelled_cost(n: int, L: float, r_cut: float, grid: int, w: int) -> float:
    """Seconds of one evaluation on one thread by the cost model."""
    pairs = 0.5 * n * (n - 1) * min(1.0, 4.0 * math.pi * r_cut**3 / (3.0 * L**3))
    return _PAIR_COST * pairs + _WEIGHT_COST * n * w**3 + _GRID_COST * grid**3 * math.log2(grid**3)


@dataclass(frozen=True)
class _Candidate:
    cost: float
    r_cut: float
    xi: float
    m_max: int
    w: int
    beta: float


def _candidate(n, L, q, c, budget, grid, r_cut=None):
    """The parameters on a grid of P = `grid` points (m_max = P/2 - 1, so that the first modes
    cut off sit at the grid's Nyquist frequency): the largest xi whose Fourier error fits its
    share, the shortest r_cut in [4a, L/2] for it, the narrowest window; None where none fits.
    Given r_cut: that xi, where the real-space share holds at r_cut with it."""
    m_max, scale = grid // 2 - 1, peak(n, q, c)
    if m_max < 1:
        return None

    def fourier_excess(xi):  # increasing in xi
        return (1.0 + _EDGE_ALIAS) * scale * fourier_rms(n, L, xi, m_max, q, c) - budget.fourier

    def real_excess(r, xi):  # decreasing in r and in xi
        return scale * real_rms(n / L**3, xi, r, q, c) - budget.real

    xi = _bisect(fourier_excess, *_XI_RANGE)[0]
    if r_cut is None:
        lo, hi = min(_MIN_CUT, L / 2), L / 2
        if real_excess(hi, xi) > 0:
            return None
        if real_excess(lo, xi) > 0:
            lo = _bisect(lambda r: -real_excess(r, xi), lo, hi)[1]
        r_cut = lo
    elif real_excess(r_cut, xi) > 0:
        return None
    part = scale * fourier_part_rms(n, L, xi, m_max, q, c)
    w, beta = window(budget.window / part)
    if grid < w + 1:
        return None
    return _Candidate(modelled_cost(n, L, r_cut, grid, w), r_cut, xi, m_max, w, beta)


@functools.lru_cache(maxsize=256)  # a pure function of its arguments
def cheapest(n: int, L: float, q: float, c: float, budget: ErrorBudget, r_cut=None) -> _Candidate:
    """The least modelled cost over the grids (even 5-smooth sizes, from 6 up, until the grid
    alone costs more than the best so far), each with its cheapest parameters (`_candidate`).
    The cost is one thread's whatever the thread count, so that a configuration has one
    trajectory on any machine and a run resumed on other threads continues it bitwise."""
    best = None
    grid = fft_size(6)
    while best is None or _GRID_COST * grid**3 * math.log2(grid**3) < best.cost:
        cand = _candidate(n, L, q, c, budget, grid, r_cut)
        if cand is not None and (best is None or cand.cost < best.cost):
            best = cand
        grid = fft_size(grid + 1)
        if grid > 2**20:  # no such mesh fits in any memory: some input is absurd
            raise InputError(f"tol: {budget.tol} needs a mesh of more than 2^60 points")
    return best


@dataclass(frozen=True)
class FarFieldParameters:
    """Everything the spectral far field is built from (lengths in a, wave numbers in 1/a).

    xi: Ewald splitting parameter; r_cut: real-space cut-off (s_real = xi r_cut); m_max: modes
    per axis (s_fourier = k_max / 2 xi, k_max = 2 pi m_max / L); grid: mesh points per axis;
    window_width (grid points) and window_beta: the exponential-of-semicircle window;
    kernel_degree: of the real-space kernel polynomials; cells: cell-list cells per side (0: all
    pairs); fft_precision: of the mesh's FFTs (`mesh.FFT_PRECISIONS`); q, c: kernel strengths;
    budget: how tol was shared out."""

    n: int
    box_length: float
    mechanism: str
    tol: float
    q: float
    c: float
    s_real: float
    s_fourier: float
    r_cut: float
    xi: float
    m_max: int
    grid: int
    window_width: int
    window_beta: float
    kernel_degree: int
    cells: int
    fft_precision: str
    budget: ErrorBudget

    def as_dict(self) -> dict:
        """A JSON-ready record (trajectory metadata, `dipsim info --far-field`)."""
        return asdict(self)


def rounding_error(n: int, L: float, xi: float, m_max: int, q: float, c: float) -> float:
    """Modelled largest error of single-precision FFTs, relative to max |u|: `peak` times
    `mesh.SINGLE_FFT_ERROR` times the Fourier part's rms."""
    return peak(n, q, c) * SINGLE_FFT_ERROR * fourier_part_rms(n, L, xi, m_max, q, c)


def predicted_errors(p: FarFieldParameters) -> dict:
    """The models' largest error of each part of the budget, relative to max |u| (fourier: the
    truncation and the aliases at the grid's edge; kernel: its budget; rounding: of
    single-precision FFTs, 0 in double precision)."""
    scale = peak(p.n, p.q, p.c)
    L = p.box_length
    part = fourier_part_rms(p.n, L, p.xi, p.m_max, p.q, p.c)
    edge = fourier_rms(p.n, L, p.xi, p.grid // 2 - 1, p.q, p.c)
    return {
        "real": scale * real_rms(p.n / L**3, p.xi, p.r_cut, p.q, p.c),
        "fourier": scale * (fourier_rms(p.n, L, p.xi, p.m_max, p.q, p.c) + _EDGE_ALIAS * edge),
        "window": scale * window_error(p.window_width) * part,
        "kernel": p.budget.kernel,
        "rounding": (
            rounding_error(p.n, L, p.xi, p.m_max, p.q, p.c) if p.fft_precision == "single" else 0.0
        ),
    }


def far_field_parameters(
    n: int, L, mechanism: str = "dip", tol: float = 1e-6, r_cut=None
) -> FarFieldParameters:
    """Resolve the spectral far field for n particles in a cube of side L (units a).

    The thread count is not an input: one configuration has one far field on any machine.
    The grid, xi, r_cut and the window from the cost model over the error models (`cheapest`);
    given r_cut (0 < r_cut <= L/2), xi from the real-space model at that r_cut instead."""
    n_ = int(n)
    if n_ < 1:
        raise InputError(f"n: need at least 1 particle, got {n}")
    L = check_box(L)
    budget = error_budget(tol)
    q, c = strengths(mechanism)
    if r_cut is not None and not 0.0 < r_cut <= L / 2:
        raise InputError(f"r_cut: must lie in (0, L/2] = (0, {L / 2}], got {r_cut}")
    best = cheapest(n_, L, q, c, budget, None if r_cut is None else float(r_cut))
    w, beta = best.w, best.beta
    rounding = rounding_error(n_, L, best.xi, best.m_max, q, c)
    return FarFieldParameters(
        n=n_,
        box_length=L,
        mechanism=mechanism,
        tol=budget.tol,
        q=q,
        c=c,
        s_real=best.xi * best.r_cut,
        s_fourier=math.pi * best.m_max / (best.xi * L),
        r_cut=best.r_cut,
        xi=best.xi,
        m_max=best.m_max,
        grid=grid_size(best.m_max, w),
        window_width=w,
        window_beta=beta,
        kernel_degree=kernel_degree(budget.kernel),
        cells=choose_cells(n_, L, best.r_cut),
        fft_precision="single" if rounding <= budget.rounding else "double",
        budget=budget,
    )
