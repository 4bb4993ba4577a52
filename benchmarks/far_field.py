"""Real-space sum, cell list and periodic far field: timings (medians), printed as tables.

    .venv/bin/python benchmarks/far_field.py [--quick]

Configurations are uniform random points at the stated volume fraction (the far-field and cell
list costs depend on the density, not on overlaps).
"""

from __future__ import annotations

import argparse
import platform
import time

import finufft
import numpy as np

from dipsim.cell_list import neighbor_pairs
from dipsim.far_field.parameters import far_field_parameters
from dipsim.far_field.plan import FarFieldPlan, direct_velocities
from dipsim.far_field.real_space import RealSpaceSum

# Wall time by default; --cpu: this process's CPU time, less disturbed by other jobs on a
# shared machine (all work here is single-threaded).
CLOCK = time.perf_counter


def median_time(fn, repeats: int, clock=None) -> float:
    """Median time of fn() over `repeats` calls, after one warm-up call (``clock``: default
    this module's CLOCK)."""
    clock = clock or CLOCK
    fn()
    times = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return float(np.median(times))


def box_side(n: int, phi: float) -> float:
    """L with phi = n (4/3) pi / L^3 (a = 1)."""
    return (n * 4.0 / 3.0 * np.pi / phi) ** (1.0 / 3.0)


def bench_cell_list(sizes, phi=0.5, r_cut=4.0, repeats=5):
    rng = np.random.default_rng(1)
    print(f"\ncell list, phi = {phi}, r_cut = {r_cut}")
    print(f"{'N':>8} {'L':>8} {'pairs':>10} {'time [ms]':>10} {'ns/pair':>8}")
    for n in sizes:
        L = box_side(n, phi)
        x = rng.uniform(0, L, (n, 3))
        k = len(neighbor_pairs(x, L, r_cut)[0])
        t = median_time(lambda x=x, L=L: neighbor_pairs(x, L, r_cut), repeats)
        print(f"{n:>8} {L:>8.2f} {k:>10} {t * 1e3:>10.2f} {t / k * 1e9:>8.1f}")


def bench_real_space(cases, phi=0.5, tol=1e-6):
    """RealSpaceSum.evaluate alone (DIP, xi from tol as in FarFieldPlan), per pair within r_cut;
    r_cut None means L/2 (all pairs). cells: cells per side chosen by the cost model (0: the
    minimum-image all-pairs loop)."""
    rng = np.random.default_rng(3)
    print(f"\nreal-space sum (ewald_real), phi = {phi}, tol = {tol}, 1 thread")
    head = ("N", "L", "r_cut", "cells", "pairs", "time", "ns/pair")
    print("{:>7} {:>7} {:>6} {:>5} {:>10} {:>10} {:>8}".format(*head))
    for n, r_cut in cases:
        L = box_side(n, phi)
        r_cut = L / 2 if r_cut is None else r_cut
        x = rng.uniform(0, L, (n, 3))
        pairs = len(neighbor_pairs(x, L, r_cut)[0])
        p = far_field_parameters(n, L, "dip", tol, r_cut=r_cut)
        plan = RealSpaceSum(n, L, r_cut, p.xi, p.q, p.c, p.kernel_degree)
        t = median_time(lambda plan=plan, x=x: plan.evaluate(x), 9 if n <= 10_000 else 3)
        row = (n, L, r_cut, plan.m, pairs, t * 1e3, t / pairs * 1e9)
        print("{:>7} {:>7.2f} {:>6.2f} {:>5} {:>10} {:>8.2f}ms {:>8.1f}".format(*row))


def bare_nufft(plan: FarFieldPlan, x: np.ndarray):
    """What FINUFFT alone would cost for the same Fourier sum (the previous implementation):
    modes |m_i| <= m_max, eps = tol/10 (what it needed to meet tol), upsampfac 1.25,
    FFTW_ESTIMATE, one thread: setpts on both plans, type 1 (one transform) and type 2 (two:
    u_x + i u_y and u_z)."""
    shape = (2 * plan.mesh.m_max + 1,) * 3
    opts = dict(eps=plan.tol / 10, nthreads=1, upsampfac=1.25, fftw=64)
    t1 = finufft.Plan(1, shape, n_trans=1, isign=-1, **opts)
    t2 = finufft.Plan(2, shape, n_trans=2, isign=1, **opts)
    pts = [np.ascontiguousarray(2 * np.pi / plan.L * x[:, d]) for d in range(3)]
    ones = np.ones(len(x), dtype=complex)
    s = np.empty(shape, dtype=complex)
    modes = np.ones((2, *shape), dtype=complex)
    u = np.empty((2, len(x)), dtype=complex)

    def run():
        t1.setpts(*pts)
        t2.setpts(*pts)
        t1.execute(ones, out=s)
        t2.execute(modes, out=u)

    return run


def bench_far_field(sizes, phi=0.5, tol=1e-6, repeats=5, nthreads=1):
    rng = np.random.default_rng(2)
    print(f"\nfar field (dip), phi = {phi}, tol = {tol}, {nthreads} thread(s); FINUFFT 1 thread")
    head = ("N", "L", "r_cut", "grid", "w", "setup", "eval", "real", "mesh", "FINUFFT", "eval/FI")
    print("{:>7} {:>6} {:>6} {:>5} {:>3} {:>9} {:>9} {:>9} {:>9} {:>9} {:>7}".format(*head))
    evals = {}
    for n in sizes:
        L = box_side(n, phi)
        x = rng.uniform(0, L, (n, 3))
        t0 = CLOCK()
        plan = FarFieldPlan(far_field_parameters(n, L, "dip", tol), nthreads=nthreads)
        setup = CLOCK() - t0
        reps = 31 if n <= 1000 else (repeats if n <= 10_000 else 3)
        t_eval = median_time(lambda plan=plan, x=x: plan.evaluate(x), reps)
        t_mesh = median_time(lambda plan=plan, x=x: plan.fourier_part(x), reps)
        t_real = median_time(lambda plan=plan, x=x: plan.real_part(x), reps)
        t_nufft = median_time(bare_nufft(plan, x), reps)
        evals[n] = t_eval
        row = (n, L, plan.r_cut, plan.mesh.grid_size, plan.mesh.w, setup * 1e3, t_eval * 1e3)
        print(
            "{:>7} {:>6.1f} {:>6.2f} {:>5} {:>3} {:>7.1f}ms {:>7.1f}ms".format(*row)
            + f" {t_real * 1e3:>7.1f}ms {t_mesh * 1e3:>7.1f}ms {t_nufft * 1e3:>7.1f}ms"
            + f" {t_eval / t_nufft:>7.2f}"
        )
    ns = sorted(evals)
    for a, b in zip(ns, ns[1:], strict=False):
        slope = np.log(evals[b] / evals[a]) / np.log(b / a)
        print(f"exponent of N between {a} and {b}: {slope:.2f}")
    return evals


def bench_cut_scan(n=1000, phi=0.5, tol=1e-6, nthreads=2, spacings=(0.9, 1.0, 1.05, 1.1, 1.2)):
    """FarFieldPlan.evaluate on nthreads at r_cut = the chosen one x each factor, interleaved
    in one process: what the one-thread cost model gives up on more threads."""
    rng = np.random.default_rng(4)
    L = box_side(n, phi)
    x = rng.uniform(0, L, (n, 3))
    chosen = far_field_parameters(n, L, "dip", tol).r_cut
    cuts = [min(L / 2, f * chosen) for f in spacings]
    plans = [
        FarFieldPlan(far_field_parameters(n, L, "dip", tol, r_cut=r), nthreads=nthreads)
        for r in cuts
    ]
    times = {r: [] for r in cuts}
    for _ in range(5):  # interleaved rounds against drift on a shared machine
        for r, plan in zip(cuts, plans, strict=True):
            times[r].append(median_time(lambda plan=plan: plan.evaluate(x), 11))
    print(
        f"\nr_cut scan, N = {n}, phi = {phi}, tol = {tol}, {nthreads} threads (chosen {chosen:.3f})"
    )
    print("{:>7} {:>5} {:>9} {:>8}".format("r_cut", "grid", "eval", "/chosen"))
    base = np.median(times[cuts[spacings.index(1.0)]])
    for r, plan in zip(cuts, plans, strict=True):
        t = np.median(times[r])
        print(f"{r:>7.3f} {plan.mesh.grid_size:>5} {t * 1e3:>7.2f}ms {t / base:>8.3f}")


def bench_direct(evals: dict, n=1000, phi=0.5):
    """Direct Ewald sum at N = n against the spectral evaluations {label: {N: time}}."""
    if any(n not in e for e in evals.values()):
        return
    L = box_side(n, phi)
    x = np.random.default_rng(2).uniform(0, L, (n, 3))
    t = median_time(lambda: direct_velocities(x, L, 1.125, -0.75), 3)
    speedups = ", ".join(f"{t / e[n]:.0f}x ({label})" for label, e in evals.items())
    print(f"\ndirect Ewald sum, N = {n}: {t * 1e3:.0f} ms; spectral speed-up {speedups}")


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="small sizes only")
    parser.add_argument("--cpu", action="store_true", help="CPU time instead of wall time")
    parser.add_argument("--threads", type=int, default=1, help="far-field threads (default 1)")
    parser.add_argument("--cut-scan", action="store_true", help="only the r_cut scan on --threads")
    args = parser.parse_args()
    global CLOCK
    CLOCK = time.process_time if args.cpu else time.perf_counter
    clock = "CPU" if args.cpu else "wall"
    print(f"{platform.node()} {platform.machine()}, {time.ctime()}, {clock} time, medians")
    if args.cut_scan:
        bench_cut_scan(nthreads=args.threads)
        return
    sizes = [1000, 10_000] if args.quick else [1000, 10_000, 100_000]
    cases = [(1000, r) for r in (4.0, 6.0, 6.7, 8.0, None)] + [(10_000, 9.14)]
    bench_real_space(cases if args.quick else [*cases, (100_000, 9.14)])
    bench_cell_list(sizes)
    evals = {"1 thread": bench_far_field(sizes)}
    if args.threads > 1:
        evals[f"{args.threads} threads"] = bench_far_field(sizes, nthreads=args.threads)
        bench_cut_scan(nthreads=args.threads)
    bench_direct(evals)


if __name__ == "__main__":
    main()
