"""Shipped table of the exact pair functions and their fast interpolation (docs/model.md §3, §8).

`data/pair_table.npz` holds the exact (A, B, C) of ICEP and DEP (and G, H) from
:func:`dipsim.pair.solver.solve_pair` at separations 2.001 <= r <= R_MAX, equally spaced in
s = log(r - 2) (dense near contact). Between nodes, quintic splines in s interpolate
r^p A, r^p B, r^q C (p = 2 for ICEP and DIP, 4 for DEP; q = 4): scaling out the far-field
decay keeps the interpolated functions of order one. Beyond R_MAX the O(lambda^4) far-field
expansion of :func:`dipsim.mechanisms.far_field_pair_functions` is used; its error there
(measured ~13.5 r^-5 for ICEP A, ~2.3 r^-5 for DEP A) is below 1e-9 absolute. Between contact
(r = 2) and the first node the values at r = 2.001 are used.

The same file holds the six stress functions of :mod:`dipsim.pair.stress` at the same nodes
(`stress_icep`, `stress_dep`, (nodes, 6), and their names `stress_functions`), interpolated the
same way after scaling out r^-3 (ICEP partner terms) or r^-6 (DEP), with the far field of
`pair.stress.far_field_stress_functions` beyond R_MAX (`stress_functions`, `pair_moment`).
"""

from __future__ import annotations

import datetime
import functools
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np
from scipy.interpolate import PPoly, make_interp_spline

from dipsim._version import __version__
from dipsim.errors import InputError
from dipsim.jit import jit
from dipsim.mechanisms import MECHANISMS, check_mechanism, far_field_pair_functions
from dipsim.pair.stress import (
    FUNCTIONS,
    far_field_force_functions,
    far_field_stress_functions,
    pair_stress,
)
from dipsim.provenance import metadata

TABLE_PATH = Path(__file__).resolve().parent / "data" / "pair_table.npz"
R_MIN = 2.001
R_MAX = 120.0
TABLE_TOL = 1e-9
NODE_SPACING = 0.2  # in s = log(r - 2)
SPLINE_DEGREE = 5
_POWERS = {"icep": (2, 2, 4), "dep": (4, 4, 4), "dip": (2, 2, 4)}


def table_separations(spacing: float = NODE_SPACING) -> np.ndarray:
    """Nodes r = 2 + exp(s), s equally spaced from log(R_MIN - 2) to log(R_MAX - 2)."""
    s0, s1 = math.log(R_MIN - 2), math.log(R_MAX - 2)
    n = int(math.ceil((s1 - s0) / spacing)) + 1
    return 2.0 + np.exp(np.linspace(s0, s1, n))


def build_table(r=None, tol: float = TABLE_TOL, progress=None) -> dict:
    """Solve the pair problem at every node; returns the arrays stored in the .npz file.

    progress(i, n, r, seconds) is called after each separation (for the CLI).
    """
    from dipsim.pair.solver import pair_problems, solve_pair  # needed only to regenerate

    r = table_separations() if r is None else np.asarray(r, dtype=float)
    rows, moments = [], []
    start = time.perf_counter()
    for i, ri in enumerate(r):
        t0 = time.perf_counter()
        problems = pair_problems(float(ri), tol)  # one factorization for both
        sol = solve_pair(float(ri), tol, problems=problems)
        moments.append(pair_stress(float(ri), tol, problems=problems))
        rows.append((sol, time.perf_counter() - t0))
        if progress is not None:
            progress(i, len(r), float(ri), rows[-1][1])
    info = metadata(
        table="exact two-sphere pair functions (twin multipoles + Lamb's solution)",
        tolerance=tol,
        created=datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        solver_version=__version__,
        build_seconds=round(time.perf_counter() - start, 1),
    )
    return {
        "r": r,
        "icep": np.array([s.icep for s, _ in rows]),
        "dep": np.array([s.dep for s, _ in rows]),
        "G": np.array([s.G for s, _ in rows]),
        "H": np.array([s.H for s, _ in rows]),
        "force_z": np.array([s.forces["z"] for s, _ in rows]),
        "force_x": np.array([s.forces["x"] for s, _ in rows]),
        "force_xz": np.array([s.forces["xz"] for s, _ in rows]),
        "orders": np.array([s.orders for s, _ in rows]),
        "stress_icep": np.array([m.icep for m in moments]),
        "stress_dep": np.array([m.dep for m in moments]),
        "stress_functions": np.array(FUNCTIONS),
        "solve_seconds": np.array([t for _, t in rows]),
        "metadata_json": np.array(json.dumps(info)),
    }


def save_table(table: dict, path=TABLE_PATH) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **table)
    return path


def load_table(path=TABLE_PATH) -> dict:
    """The stored arrays plus the decoded 'metadata' (provenance) record."""
    with np.load(path) as data:
        table = {k: data[k] for k in data.files}
    table["metadata"] = json.loads(str(table["metadata_json"]))
    return table


@jit(inline="always")
def spline_piece(rr, breaks, lookup, cell):
    """(i, ds) for s = log(rr - 2): the piece i with breaks[i] <= s < breaks[i + 1] (the first
    below it, the last beyond it) and ds = s - breaks[i]. The search starts at lookup[k], k the
    uniform cell of width `cell` (no wider than the narrowest piece) that holds s."""
    s = math.log(rr - 2.0)
    k = min(max(int((s - breaks[0]) / cell), 0), lookup.size - 1)
    i = lookup[k]
    last = breaks.size - 2
    while i < last and s >= breaks[i + 1]:
        i += 1
    return i, s - breaks[i]


@jit(inline="always")
def spline_value(coef, i, c, ds, rr, p):
    """P(ds) rr^-p, P the piece i of function c (coefficients coef[q, i, c], highest degree
    first; the powers used, `_POWERS` and `_STRESS_POWERS`, without pow())."""
    v = coef[0, i, c]
    for q in range(1, coef.shape[0]):
        v = v * ds + coef[q, i, c]
    inv2 = 1.0 / (rr * rr)
    if p == 2:
        v *= inv2
    elif p == 4:
        v *= inv2 * inv2
    elif p == 3:
        v *= inv2 / rr
    elif p == 6:
        v *= inv2 * inv2 * inv2
    elif p != 0:
        v *= rr ** -float(p)
    return v


# Separations per block of `_evaluate_splines`: the pieces of a block are looked up first,
# then evaluated, so that the log and the search of one value overlap the others' (one loop
# doing both: 1.1-1.3x slower on 10^4 separations, measured on a loaded machine).
_SPLINE_BLOCK = 256


@jit(parallel=True)
def _evaluate_splines(r, breaks, coef, lookup, cell, powers, r_min, out):
    """out[c, j] = P_c(log(max(r_j, r_min) - 2)) r_j^-powers[c] (`spline_piece`,
    `spline_value`): piecewise polynomials, s beyond the last break on the last polynomial.
    Each value is computed alone (numba prange over blocks), so the thread count does not
    change it."""
    n = r.size
    for blk in numba.prange((n + _SPLINE_BLOCK - 1) // _SPLINE_BLOCK):
        lo = blk * _SPLINE_BLOCK
        hi = min(lo + _SPLINE_BLOCK, n)
        piece = np.empty(hi - lo, np.int64)
        offset = np.empty(hi - lo)
        for j in range(lo, hi):
            piece[j - lo], offset[j - lo] = spline_piece(max(r[j], r_min), breaks, lookup, cell)
        for j in range(lo, hi):
            rr = max(r[j], r_min)
            for c in range(coef.shape[2]):
                out[c, j] = spline_value(coef, piece[j - lo], c, offset[j - lo], rr, powers[c])


class PiecewiseSplines:
    """Quintic splines in s = log(r - 2) of r^p f for k functions f tabulated at nodes r, as
    piecewise polynomials (numba, `_evaluate_splines`); r < r[0] takes the first node's values,
    and beyond r[-1] the last polynomial goes on (the callers switch to the far field)."""

    def __init__(self, r, values, powers):
        r = np.asarray(r, dtype=float)
        self.r_min, self.r_max = float(r[0]), float(r[-1])
        self._powers = np.array(powers, dtype=np.int64)
        s = np.log(r - 2.0)
        spline = make_interp_spline(s, values * r[:, None] ** self._powers, SPLINE_DEGREE)
        cols = [PPoly.from_spline((spline.t, spline.c[:, k], spline.k)) for k in range(len(powers))]
        x = cols[0].x
        c = np.stack([p.c for p in cols], -1)  # (degree + 1, intervals, k)
        # keep the intervals of positive length inside the table
        keep = (np.diff(x) > 0) & (x[:-1] >= s[0]) & (x[1:] <= s[-1])
        breaks = np.append(x[:-1][keep], s[-1])
        cell = float(np.min(np.diff(breaks)))
        edges = breaks[0] + cell * np.arange(int(np.ceil((breaks[-1] - breaks[0]) / cell)))
        lookup = np.clip(np.searchsorted(breaks, edges, side="right") - 1, 0, len(breaks) - 2)
        self._pieces = (breaks, np.ascontiguousarray(c[:, keep, :]), lookup, cell)

    @property
    def pieces(self) -> tuple:
        """(breaks, coef, lookup, cell) for `spline_piece` and `spline_value` in numba code."""
        return self._pieces

    @property
    def powers(self) -> np.ndarray:
        """The power p of each function (its spline holds r^p f)."""
        return self._powers

    def evaluate(self, r: np.ndarray) -> np.ndarray:
        """(k, n) values at separations r (1-d; r < r_min clamped, no far-field switch)."""
        r = np.ascontiguousarray(r, dtype=float)
        out = np.empty((self._powers.size, r.size))
        breaks, coef, lookup, cell = self._pieces
        _evaluate_splines(r, breaks, coef, lookup, cell, self._powers, self.r_min, out)
        return out


class PairInterpolant:
    """Quintic splines in s = log(r - 2) of the scaled pair functions of one table
    (`PiecewiseSplines`, r^-p scaled out as `_POWERS`)."""

    def __init__(self, table: dict):
        self.r = np.asarray(table["r"], dtype=float)
        self.r_min, self.r_max = float(self.r[0]), float(self.r[-1])
        values = {"icep": table["icep"], "dep": table["dep"]}
        values["dip"] = values["icep"] + values["dep"]
        self._splines = {m: PiecewiseSplines(self.r, values[m], _POWERS[m]) for m in MECHANISMS}

    def splines(self, mechanism: str) -> PiecewiseSplines:
        """The splines of r^p (A, B, C) of `mechanism` (p: `PiecewiseSplines.powers`)."""
        return self._splines[mechanism]

    def evaluate(self, r: np.ndarray, mechanism: str) -> np.ndarray:
        """(3, n) values at separations r (1-d; r < R_MIN clamped, no far-field switch)."""
        return self.splines(mechanism).evaluate(r)

    def __call__(self, r, mechanism: str) -> np.ndarray:
        """(n, 3) values at table-range separations r (1-d)."""
        return self.evaluate(r, mechanism).T


@functools.cache
def _interpolant() -> PairInterpolant:
    return PairInterpolant(load_table())


def pair_splines(mechanism: str = "dip") -> PiecewiseSplines:
    """The shipped table's splines of `mechanism` (what `pair_functions` evaluates up to
    R_MAX), for numba kernels (`PiecewiseSplines.pieces`)."""
    return _interpolant().splines(check_mechanism(mechanism))


def _check_r(r) -> np.ndarray:
    r = np.asarray(r, dtype=float)
    if np.isnan(r).any():
        raise InputError("r: separations must not be NaN")
    if (r < 2.0).any():
        raise InputError(
            f"r: separations must be >= 2 (contact, units a); got min {float(np.min(r))}"
        )
    return r


def pair_functions(r, mechanism: str = "dip", far_field: bool = False):
    """(A, B, C) of `mechanism` at separations r (units a; velocities in U0), vectorized.

    Exact two-sphere values from the shipped table (interpolated to ~1e-6 relative or 1e-9
    absolute) for 2 <= r <= R_MAX (r < 2.001 takes the values at 2.001), the O(lambda^4)
    far field beyond. far_field=True returns the O(lambda^4) expansion everywhere.
    """
    check_mechanism(mechanism)
    r = _check_r(r)
    if far_field:
        return far_field_pair_functions(r, mechanism)
    flat = r.ravel()
    interp = _interpolant()
    out = interp.evaluate(flat, mechanism)
    far = flat > interp.r_max
    if far.any():
        out[:, far] = far_field_pair_functions(flat[far], mechanism)
    return tuple(out[k].reshape(r.shape) for k in range(3))


def radial_velocity(r, theta, mechanism: str = "dip"):
    """Relative radial velocity U_r = 2 (A(r) cos^2 theta + B(r)) of a pair (docs/model.md §2)."""
    theta = np.asarray(theta, dtype=float)
    if np.isnan(theta).any():
        raise InputError("theta: angles must not be NaN")
    A, B, _ = pair_functions(r, mechanism)
    return 2.0 * (A * np.cos(theta) ** 2 + B)


#: Far-field decay scaled out of each stress function before interpolation (`FUNCTIONS`):
#: ICEP S1 -> 9 pi, the partner terms ~r^-3; DEP ~r^-6 (docs/model.md §3.4). The Maxwell force
#: functions decay as r^-4.
_STRESS_POWERS = {"icep": (0, 3, 3, 3, 3, 3), "dep": (6,) * 6, "dip": (0, 3, 3, 3, 3, 3)}
_FORCE_POWERS = (4, 4, 4)
_STRESS_KEYS = ("stress_icep", "stress_dep", "stress_functions", "force_xz")


class _ScaledSplines:
    """`PiecewiseSplines` of k functions with the far field far(r) -> (k, n) beyond the last
    node."""

    def __init__(self, r, values, powers, far):
        self._splines = PiecewiseSplines(r, values, powers)
        self._far = far

    def __call__(self, r) -> np.ndarray:
        r = np.asarray(r, dtype=float)
        flat = r.ravel()
        out = self._splines.evaluate(flat)
        far = flat > self._splines.r_max
        if far.any():
            out[:, far] = self._far(flat[far])
        return out.reshape(out.shape[:1] + r.shape)


class StressInterpolant:
    """Splines of the six stress functions of one table per mechanism (`pair.stress.FUNCTIONS`,
    r^-p scaled out as `_STRESS_POWERS`) and of the Maxwell force functions (fA, fB, fC),
    with the far field beyond the last node and the first node's values below it. The table
    must carry the stress arrays and force_xz (`build_table`)."""

    def __init__(self, table: dict):
        missing = [k for k in _STRESS_KEYS if k not in table]
        if missing:
            raise InputError(
                f"pair table: lacks {', '.join(missing)}; rebuild it with dipsim pair --regenerate"
            )
        names = tuple(str(v) for v in table["stress_functions"])
        r = np.asarray(table["r"], dtype=float)
        values = {"icep": np.asarray(table["stress_icep"]), "dep": np.asarray(table["stress_dep"])}
        if names != FUNCTIONS or any(v.shape != (r.size, len(FUNCTIONS)) for v in values.values()):
            raise InputError(
                f"pair table: stress arrays must be ({r.size}, {len(FUNCTIONS)}) functions "
                f"{', '.join(FUNCTIONS)}; got {names} and shapes "
                f"{[v.shape for v in values.values()]}"
            )
        if np.shape(table["force_xz"]) != (r.size, 3):
            raise InputError(
                f"pair table: force_xz must be ({r.size}, 3), got {np.shape(table['force_xz'])}"
            )
        values["dip"] = values["icep"] + values["dep"]
        self._stress = {
            m: _ScaledSplines(
                r,
                values[m],
                _STRESS_POWERS[m],
                functools.partial(far_field_stress_functions, mechanism=m),
            )
            for m in MECHANISMS
        }
        # F on sphere 1 = [fA c^2 + fB] d + fC c (e - c d): E = z' gives fA + fB, x' fB, the
        # field at 45 degrees fC/2 across d (as abc_from_velocities)
        fb = np.asarray(table["force_x"])[:, 2]
        forces = np.stack(
            [np.asarray(table["force_z"])[:, 2] - fb, fb, 2 * np.asarray(table["force_xz"])[:, 0]],
            1,
        )
        self._force = _ScaledSplines(r, forces, _FORCE_POWERS, far_field_force_functions)

    def __call__(self, r, mechanism: str) -> np.ndarray:
        """(6,) + r.shape stress functions at separations r >= 2."""
        check_mechanism(mechanism)
        return self._stress[mechanism](r)

    def forces(self, r) -> np.ndarray:
        """(3,) + r.shape Maxwell force functions (fA, fB, fC) at separations r >= 2."""
        return self._force(r)


@functools.cache
def _stress_interpolant() -> StressInterpolant:
    return StressInterpolant(load_table())


def stress_functions(r, mechanism: str = "dip", far_field: bool = False) -> np.ndarray:
    """The six stress functions S1, S2, S3, S4, T1, T2 (docs/model.md §3.4; units
    eps E0^2 a^3) of `mechanism` at separations r (units a), shape (6,) + r.shape: the shipped
    table's splines for r <= R_MAX (r < 2.001 takes the values at 2.001), the far field beyond
    (far_field=True: everywhere)."""
    check_mechanism(mechanism)
    r = _check_r(r)
    if far_field:
        return far_field_stress_functions(r, mechanism)
    return _stress_interpolant()(r, mechanism)


def force_functions(r, far_field: bool = False) -> np.ndarray:
    """(fA, fB, fC), shape (3,) + r.shape, of the DEP (Maxwell) force on a sphere of a pair,
    F = [fA cos^2 Theta + fB] d + fC cos Theta (e - cos Theta d) (units eps E0^2 a^2, d from
    the partner to the sphere): the shipped table's splines of r^4 f for r <= R_MAX (the values
    at 2.001 below), the point-dipole far field beyond (far_field=True: everywhere)."""
    r = _check_r(r)
    if far_field:
        return far_field_force_functions(r)
    return _stress_interpolant().forces(r)


def _pair_geometry(separation, e):
    """(r, d, c = d . e, e) of pair vectors (..., 3) and a unit field direction e (3,)."""
    x = np.asarray(separation, dtype=float)
    if x.ndim < 1 or x.shape[-1] != 3:
        raise InputError(f"separation: must have shape (..., 3), got {x.shape}")
    e = np.asarray(e, dtype=float)
    if e.shape != (3,) or not abs(float(e @ e) - 1.0) < 1e-12:
        raise InputError(f"e: must be a unit 3-vector, got {e}")
    r = np.linalg.norm(x, axis=-1)
    _check_r(r)
    d = x / r[..., None]
    return r, d, d @ e, e


def pair_force(separation, e=(0.0, 0.0, 1.0), far_field: bool = False) -> np.ndarray:
    """The DEP force F_ab (..., 3) on sphere a of a pair, separation = x_a - x_b (..., 3, units
    a), field direction e: odd in the separation (F_ba = -F_ab). The virial of
    docs/model.md §3.4 is -R_ab F_ab per pair."""
    r, d, c, e = _pair_geometry(separation, e)
    fa, fb, fc = force_functions(r, far_field)
    return (fa * c * c + fb)[..., None] * d + (fc * c)[..., None] * (e - c[..., None] * d)


def pair_moment(
    separation, e=(0.0, 0.0, 1.0), mechanism: str = "dip", far_field: bool = False
) -> np.ndarray:
    """Moment M = S + T I (..., 3, 3) of a sphere of a pair (units eps E0^2 a^3), for pair
    vectors `separation` (..., 3) (units a; either sign: M is even in d) and the unit field
    direction e (3,), in the basis of docs/model.md §3.4 with `stress_functions` (far_field:
    the far-field functions). It includes the isolated sphere's `pair.stress.isolated_moment`."""
    r, d, c, e = _pair_geometry(separation, e)
    S1, S2, S3, S4, T1, T2 = stress_functions(r, mechanism, far_field)
    eye = np.eye(3)
    dd = d[..., :, None] * d[..., None, :]
    de = d[..., :, None] * e[None, :]
    sym = de + np.swapaxes(de, -1, -2)
    ee = np.outer(e, e)

    def f(v):  # one value per pair, broadcast over the 3 x 3 components
        return np.asarray(v)[..., None, None]

    return (
        f(S1) * (ee - eye / 3)
        + f(S2) * (f(c) * sym - (2 / 3) * f(c * c) * eye)
        + f(S3 * c * c) * (dd - eye / 3)
        + f(S4) * (dd - eye / 3)
        + f(T1 * c * c + T2) * eye
    )


@jit()
def _moment_sum(dx, r, f, out):
    """out += sum over pairs k of the moment of functions f[:, k] (`pair_moment`'s basis, e = z)
    and, in out[3:], of the virial x (x) F with F of forces f[6:9, k] (`pair_force`)."""
    for k in range(dx.shape[0]):
        inv = 1.0 / r[k]
        d = (dx[k, 0] * inv, dx[k, 1] * inv, dx[k, 2] * inv)
        c = d[2]
        s1, s2, s3, s4, t1, t2 = f[0, k], f[1, k], f[2, k], f[3, k], f[4, k], f[5, k]
        fr = f[6, k] * c * c + f[7, k] - f[8, k] * c * c
        force = (fr * d[0], fr * d[1], fr * d[2] + f[8, k] * c)
        iso = -s1 / 3.0 - (2.0 / 3.0) * s2 * c * c - (s3 * c * c + s4) / 3.0 + t1 * c * c + t2
        dd = s3 * c * c + s4
        for i in range(3):
            for j in range(3):
                v = dd * d[i] * d[j]
                if i == 2:
                    v += s2 * c * d[j]
                if j == 2:
                    v += s2 * c * d[i]
                if i == j:
                    v += iso
                    if i == 2:
                        v += s1
                out[0, i, j] += v
                out[1, i, j] += dx[k, i] * force[j]


def pair_function_sums(separation, functions) -> np.ndarray:
    """(2, 3, 3): over pairs k, the sums of the moment of the six stress functions
    functions[:6, k] (`pair_moment`'s basis, e = z) and of the virial x (x) F of the force
    functions functions[6:9, k] (`pair_force`), separations x (K, 3) = x_a - x_b."""
    x = np.ascontiguousarray(separation, dtype=np.float64).reshape(-1, 3)
    r = np.sqrt(np.einsum("ki,ki->k", x, x))
    out = np.zeros((2, 3, 3))
    _moment_sum(x, r, np.ascontiguousarray(functions, dtype=np.float64), out)
    return out


PAIR_SEPARATIONS = (2.01, 2.05, 2.1, 2.2, 2.5, 3.0)  # units a: the curves of paper Fig. 10a


@dataclass(frozen=True)
class RadialVelocityCurves:
    """U_r(Theta) at each separation (len(separations), T) and U_r(pi/2)/|U_r(0)| against R."""

    theta: np.ndarray
    u_r: np.ndarray
    separations: tuple[float, ...]
    ratio_r: np.ndarray
    ratio: np.ndarray


def equator_pole_ratio(u=radial_velocity, mechanism: str = "dip"):
    """R -> U_r(R, pi/2) / |U_r(R, 0)| (> 1: equatorial pairs separate faster than polar ones
    approach) for a radial velocity u(r, theta, mechanism)."""

    def ratio(r):
        r = np.asarray(r, np.float64)
        u_t = u(r, np.full_like(r, np.pi / 2), mechanism)
        return np.asarray(u_t) / np.abs(u(r, np.zeros_like(r), mechanism))

    return ratio


def radial_velocity_curves(
    mechanism: str = "dip", u=radial_velocity, separations=PAIR_SEPARATIONS, n_theta: int = 181
) -> RadialVelocityCurves:
    """The curves of paper Fig. 10a from a radial velocity u(r, theta, mechanism) (the exact
    pair functions by default): Theta on [0, pi/2], the ratio on R = 2.001 .. 10 (log-spaced
    in R - 2)."""
    theta = np.linspace(0.0, 0.5 * np.pi, n_theta)
    u_r = np.array([np.asarray(u(np.full_like(theta, r), theta, mechanism)) for r in separations])
    ratio_r = 2.0 + np.geomspace(0.001, 8.0, 200)
    ratio = equator_pole_ratio(u, mechanism)(ratio_r)
    return RadialVelocityCurves(theta, u_r, tuple(separations), ratio_r, ratio)


def changeover_distance(ratio_fn, r_min=2.01, r_max=6.0, n=4000) -> float:
    """Smallest R where ratio_fn(R) (`equator_pole_ratio`) crosses 1 (linear interpolation on
    a grid uniform in log(R - 2), n points), or nan if it does not in [r_min, r_max]."""
    r = 2.0 + np.geomspace(r_min - 2.0, r_max - 2.0, n)
    d = ratio_fn(r) - 1.0
    k = np.flatnonzero(np.sign(d[:-1]) != np.sign(d[1:]))
    if k.size == 0:
        return math.nan
    k = k[0]
    return float(r[k] - d[k] * (r[k + 1] - r[k]) / (d[k + 1] - d[k]))
