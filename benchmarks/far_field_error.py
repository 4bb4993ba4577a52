"""Measured error of the far field's chosen parameters against tol, part by part, and its cost.

    PYTHONPATH=src .venv/bin/python benchmarks/far_field_error.py [--quick] [--large] [--cost]

Configurations: Lubachevsky-Stillinger hard-sphere packings (`dipsim.packing.random_packing`,
diameter 2a). Errors relative to max |u_ref| (docs/model.md §4). Reference: the direct Ewald sum
(`plan.direct_velocities`) for N <= 2000; above, FarFieldPlan at tol 1e-11 ("ref" column).
Parts, each alone (N <= 2000): "real" the real-space truncation (exact kernel cut at r_cut
against cut at 6.5/xi), "four" the Fourier truncation (the exact sum over the mesh's modes
|m_i| <= m_max against all modes to |k| = 13 xi), "win" the window (the mesh against the exact
sum over its modes; with single-precision FFTs, "fft" s, their round-off too), "kern" the
kernel polynomials (the real-space sum against the exact kernel at the same cut). "pred" the
sum of the error models' predictions (parameters.py). "time": FarFieldPlan.evaluate, one
thread, median. --cost: old (e4ea0b3) parameters (FFTs in double precision) against new ones,
evaluation times measured in one process, interleaved.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import importlib.util
import math
import platform
import subprocess
import sys
import time

import numpy as np

from dipsim.far_field.kernels import fourier
from dipsim.far_field.parameters import (
    FarFieldParameters,
    far_field_parameters,
    predicted_errors,
    strengths,
)
from dipsim.far_field.plan import FarFieldPlan, _direct_real, direct_velocities, half_space_modes
from dipsim.packing import random_packing
from dipsim.periodic_box import wrap

_FULL_S = 6.5  # xi r and k / 2 xi where the "full" sums stop: terms below ~1e-18


def box_side(n: int, phi: float) -> float:
    """L with phi = n (4/3) pi / L^3 (a = 1)."""
    return (n * 4.0 / 3.0 * np.pi / phi) ** (1.0 / 3.0)


def median_time(fn, repeats: int) -> float:
    """Median wall time of fn() over `repeats` calls, after one warm-up call."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def fourier_sum(x, L, xi, q, c, modes) -> np.ndarray:
    """Exact Fourier-space sum over the half-space integer modes `modes` (K, 3) (and their
    negatives): u = -(2/V) sum Im M(k) Im[exp(i k.x_a) S(k)] (as in `direct_velocities`)."""
    k = 2.0 * np.pi / L * modes
    mult = fourier(k, xi, q, c).imag
    u = np.zeros((x.shape[0], 3))
    chunk = max(1, 2**22 // x.shape[0])
    for s in range(0, len(k), chunk):
        phase = x @ k[s : s + chunk].T
        cos, sin = np.cos(phase), np.sin(phase)
        im = sin * cos.sum(axis=0) - cos * sin.sum(axis=0)
        u -= (2.0 / L**3) * (im @ mult[s : s + chunk])
    return u


def cube_modes(m_max: int) -> np.ndarray:
    """Half-space integer modes m != 0 with max_i |m_i| <= m_max (the mesh's kept modes)."""
    r = np.arange(-m_max, m_max + 1)
    m = np.stack(np.meshgrid(r, r, r, indexing="ij"), axis=-1).reshape(-1, 3)
    return m[(m[:, 0] > 0) | ((m[:, 0] == 0) & ((m[:, 1] > 0) | ((m[:, 1] == 0) & (m[:, 2] > 0))))]


def exact_real(x, L, xi, q, c, r_cut) -> np.ndarray:
    """Real-space sum with the exact (erfc) kernel over all pairs and images closer than r_cut."""
    u = np.zeros((x.shape[0], 3))
    _direct_real(x, L, xi, q, c, r_cut, int(np.floor(r_cut / L + 0.5)), u)
    return u


def part_errors(x, L, p, plan, ref) -> dict:
    """Each approximation's error alone, max over particles and components / max |ref|."""
    scale = np.abs(ref).max()
    real_cut = exact_real(x, L, p.xi, p.q, p.c, p.r_cut)
    real_full = exact_real(x, L, p.xi, p.q, p.c, _FULL_S / p.xi)
    m_full = int(np.ceil(2.0 * p.xi * _FULL_S * L / (2.0 * np.pi)))
    four_full = fourier_sum(x, L, p.xi, p.q, p.c, half_space_modes(m_full))
    four_cube = fourier_sum(x, L, p.xi, p.q, p.c, cube_modes(p.m_max))
    err = {
        "real": real_full - real_cut,
        "four": four_full - four_cube,
        "win": plan.fourier_part(x) - four_cube,
        "kern": plan.real_part(x) - real_cut,
        "check": real_full + four_full - ref,  # the split itself: round-off
    }
    return {k: np.abs(v).max() / scale for k, v in err.items()}


@functools.lru_cache(maxsize=4)
def packing(n: int, phi: float, seed: int = 1) -> np.ndarray:
    """A Lubachevsky-Stillinger packing of n spheres (diameter 2a) at volume fraction phi."""
    L = box_side(n, phi)
    return wrap(random_packing(n, L, 2.0, seed)[0], L)


@functools.lru_cache(maxsize=4)
def reference(n: int, phi: float, mechanism: str) -> tuple[np.ndarray, str]:
    """The reference velocities of `packing(n, phi)`: the direct Ewald sum for n <= 2000, else
    FarFieldPlan at tol 1e-11."""
    L, x = box_side(n, phi), packing(n, phi)
    if n <= 2000:
        return direct_velocities(x, L, *strengths(mechanism)), "direct"
    return FarFieldPlan(far_field_parameters(n, L, mechanism, 1e-11)).evaluate(x), "plan 1e-11"


def row(n, phi, mechanism, tol, parts=True, repeats=15):
    L, x = box_side(n, phi), packing(n, phi)
    p = far_field_parameters(n, L, mechanism, tol)
    plan = FarFieldPlan(p)
    ref, ref_name = reference(n, phi, mechanism)
    u = plan.evaluate(x)
    total = np.abs(u - ref).max() / np.abs(ref).max()
    e = part_errors(x, L, p, plan, ref) if parts and n <= 2000 else {}
    pred = sum(predicted_errors(p).values())
    t = median_time(lambda: plan.evaluate(x), repeats)
    f = (lambda k: f"{e[k]:8.1e}") if e else (lambda k: f"{'-':>8}")
    print(
        f"{n:>6} {phi:>5} {mechanism:>4} {L:>6.2f} {tol:>7.0e} {p.r_cut:>6.2f} {p.xi:>6.3f}"
        f" {p.grid:>4} {p.window_width:>3} {p.kernel_degree:>3} {p.fft_precision[0]:>4}"
        f" {f('real')} {f('four')} {f('win')} {f('kern')} {pred / tol:>6.2f}"
        f" {total:>8.1e} {total / tol:>6.3f} {t * 1e3:>7.2f} {ref_name}",
        flush=True,
    )
    return total / tol


HEAD = (
    f"{'N':>6} {'phi':>5} {'mech':>4} {'L':>6} {'tol':>7} {'r_cut':>6} {'xi':>6} {'grid':>4}"
    f" {'w':>3} {'deg':>3} {'fft':>4} {'real':>8} {'four':>8} {'win':>8} {'kern':>8} {'pred/t':>6}"
    f" {'err':>8} {'err/tol':>6} {'time ms':>7} ref"
)


def _old_window(error: float) -> tuple[int, float]:
    """`mesh.window` of e4ea0b3: w = ceil(1.25 digits + 2.5), digits = -log10(3 error)."""
    w = min(16, max(4, math.ceil(round(1.25 * -math.log10(3.0 * error) + 2.5, 9))))
    return w, 2.1 * w


def old_parameters_module():
    """far_field/parameters.py of e4ea0b3 (the model before this change), loaded as a module,
    with the window rule of that commit."""
    src = subprocess.run(
        ["git", "show", "e4ea0b3:src/dipsim/far_field/parameters.py"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    spec = importlib.util.spec_from_loader("old_parameters", loader=None)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["old_parameters"] = mod  # dataclasses look their module up
    exec(compile(src, "old_parameters.py", "exec"), mod.__dict__)
    mod.window = _old_window
    return mod


def _current(p):
    """e4ea0b3's parameters as today's record: the same values, its FFTs in double precision."""
    fields = {f.name: getattr(p, f.name) for f in dataclasses.fields(p)}
    return FarFieldParameters(**fields, fft_precision="double")


def cost(cases, repeats=15, rounds=3):
    """Evaluation time of the old and the new parameters, one thread, same process, same
    positions, interleaved in `rounds` rounds of `repeats`: medians of all, wall time and this
    process's CPU time (one thread: less disturbed by other jobs on a shared machine)."""
    old = old_parameters_module()
    new = sys.modules["dipsim.far_field.parameters"]
    print(
        f"\n{'N':>6} {'phi':>5} {'tol':>7}  old r_cut/grid/w   new r_cut/grid/w"
        "   wall old/new ms    CPU old/new ms"
    )
    for n, phi, tol in cases:
        L, x = box_side(n, phi), packing(n, phi)
        plans = [FarFieldPlan(_current(old.far_field_parameters(n, L, "dip", tol)))]
        plans.append(FarFieldPlan(new.far_field_parameters(n, L, "dip", tol)))
        wall, cpu = [[], []], [[], []]
        for _ in range(rounds):
            for i, plan in enumerate(plans):
                plan.evaluate(x)
                for _ in range(repeats):
                    t0, c0 = time.perf_counter(), time.process_time()
                    plan.evaluate(x)
                    wall[i].append(time.perf_counter() - t0)
                    cpu[i].append(time.process_time() - c0)
        o, nw = (pl.parameters for pl in plans)
        w_old, w_new, c_old, c_new = (np.median(t) * 1e3 for t in (*wall, *cpu))
        print(
            f"{n:>6} {phi:>5} {tol:>7.0e}  {o.r_cut:6.2f}/{o.grid:3}/{o.window_width:2}"
            f"      {nw.r_cut:6.2f}/{nw.grid:3}/{nw.window_width:2}"
            f"      {w_old:7.2f} {w_new:7.2f}   {c_old:7.2f} {c_new:7.2f}",
            flush=True,
        )


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="N <= 1000, DIP only")
    parser.add_argument("--large", action="store_true", help="also N = 10^5 (no parts)")
    parser.add_argument("--cost", action="store_true", help="only old against new timings")
    args = parser.parse_args()
    print(f"{platform.node()} {platform.machine()}, {time.ctime()}, wall time, one thread")
    if args.cost:
        cases = [(n, 0.3, tol) for n in (200, 1000, 10_000) for tol in (1e-6, 1e-4)]
        cost([*cases, (200, 0.05, 1e-6), (200, 0.05, 1e-3), (1000, 0.3, 1e-3)])
        return
    sizes = [200, 1000] if args.quick else [200, 1000, 10_000] + ([100_000] if args.large else [])
    print(HEAD)
    worst = 0.0
    for n in sizes:
        for phi in (0.05, 0.3, 0.59):
            for tol in (1e-6, 1e-5, 1e-4, 1e-3):
                worst = max(worst, row(n, phi, "dip", tol, repeats=15 if n <= 10_000 else 3))
    if not args.quick:
        for mechanism in ("icep", "dep"):
            for tol in (1e-6, 1e-3):
                worst = max(worst, row(1000, 0.3, mechanism, tol))
    print(f"largest err/tol: {worst:.3f}")


if __name__ == "__main__":
    main()
