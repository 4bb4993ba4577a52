"""Cost of one time step, split into far field / near field / integrator / excluded volume / output.

    .venv/bin/python benchmarks/step.py [--quick] [--large] [--model real] [--settle S]

Cases: N = 1000 at phi = 0.1, 0.3, 0.5, 0.59; ``--large`` adds N = 10^4 and 10^5 at phi = 0.3
(packing 10^5 spheres takes ~2 min; few steps are measured there), ``--quick`` keeps N = 1000
with fewer steps. Each case runs in a fresh subprocess, so the peak resident memory reported
(``ru_maxrss``: the packing, the velocity model, the step, one GSD frame) is its own.

The default velocity model is a stand-in (Gaussian random velocities of standard deviation
0.5 U0, mean removed, a fixed seed): it drives overlaps like a suspension does, so the
excluded-volume and bookkeeping costs are representative; its own time is not. ``--model
farfield`` uses the periodic far field alone (``dipsim.far_field.plan.FarFieldPlan``, DIP, tol
1e-6); ``--model real`` uses ``dipsim.velocities.VelocityModel`` (DIP, tol 1e-6, r_nf = 4), its
far field and near-field corrections timed apart. Initial states are the LS packings of
``dipsim.packing``; ``--settle S`` first runs S untimed steps (the excluded volume needs more
sweeps once the suspension has clustered: ~2x at phi = 0.59 after 300 steps). Output is one
GSD frame (min separation + frame write) every ``EVERY`` steps, the first at the first measured
step, shown per step (frame cost / EVERY); a checkpoint's cost is shown per call. Times are
means over the measured steps in ms, after two warm-up steps (numba compilation, cache loads).
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dipsim.excluded_volume import SKIN, ExcludedVolume, min_separation
from dipsim.integrators import SimulationState, adams_bashforth2
from dipsim.packing import random_packing
from dipsim.periodic_box import wrap
from dipsim.records import FrameData
from dipsim.rundir import write_checkpoint
from dipsim.trajectory import TrajectoryWriter

DC, TOL, DT, EVERY, WARMUP = 2.005, 1e-6, 0.01, 10, 2
PARTS = ("far", "near", "integrate", "ev", "output")


class RandomVelocities:
    """Stand-in model: u ~ N(0, 0.5^2) per component, sum removed (deterministic seed)."""

    def __init__(self, seed=0):
        self.rng = np.random.default_rng(seed)

    def evaluate(self, x):
        u = self.rng.normal(0.0, 0.5, x.shape)
        return u - u.mean(axis=0)


def make_model(kind, n, L, nthreads=1):
    """(far, near): the velocity u = far(x) + near(x) of the model ``kind``."""
    if kind == "standin":
        return RandomVelocities().evaluate, np.zeros_like
    if kind == "farfield":
        from dipsim.far_field.parameters import far_field_parameters
        from dipsim.far_field.plan import FarFieldPlan

        plan = FarFieldPlan(far_field_parameters(n, L, "dip", 1e-6), nthreads=nthreads)
        return plan.evaluate, np.zeros_like
    from dipsim.velocities import VelocityModel

    model = VelocityModel(n, L, "dip", 1e-6, 4.0, nthreads=nthreads)
    return model.far_field.evaluate, model.near_field


def run_case(n, phi, steps, model_kind, settle, workdir, nthreads=1) -> dict:
    """Pack, settle, time ``steps`` steps (after WARMUP); the numbers of one table row."""
    L = (n * 4.0 / 3.0 * np.pi / phi) ** (1.0 / 3.0)
    t0 = time.perf_counter()
    x, _ = random_packing(n, L, DC, seed=1)
    t_pack = time.perf_counter() - t0
    rss_packed = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    far, near = make_model(model_kind, n, L, nthreads)
    state = SimulationState(0, 0.0, x)
    plan = ExcludedVolume(L, DC, TOL, 1000)
    t = {k: [] for k in PARTS if k != "output"}
    frames = []
    iters = []
    with TrajectoryWriter(Path(workdir) / "traj.gsd", L, {}) as writer:
        for step in range(settle + WARMUP + steps):
            measured = step >= settle + WARMUP
            t0 = time.perf_counter()
            xw = wrap(state.positions, L)
            u_far = far(xw)
            t1 = time.perf_counter()
            u = u_far + near(xw)
            t2 = time.perf_counter()
            y = adams_bashforth2(state.positions, u, state.previous_velocity, DT)
            t3 = time.perf_counter()
            ev = plan(y, step + 1)
            t4 = time.perf_counter()
            if measured and (step - settle - WARMUP) % EVERY == 0:
                r_min = min_separation(state.positions, L, DC + SKIN)
                writer.append(FrameData(step, state.time, state.positions, u, r_min))
                frames.append(time.perf_counter() - t4)
            state = SimulationState(step + 1, (step + 1) * DT, ev.positions, u)
            if measured:
                for key, dt in zip(t, np.diff([t0, t1, t2, t3, t4]), strict=True):
                    t[key].append(dt)
                iters.append(ev.iterations)
        t0 = time.perf_counter()
        write_checkpoint(Path(workdir) / "ck.npz", state, u, writer.checkpoint_token(), {})
        t_ck = time.perf_counter() - t0
    row = {"n": n, "phi": phi, "steps": steps, "settle": settle, "pack_s": t_pack}
    row.update({k: 1e3 * float(np.mean(v)) for k, v in t.items()})
    row["output"] = 1e3 * float(np.mean(frames)) / EVERY
    row["total"] = sum(row[k] for k in PARTS)
    row.update(ckpt=1e3 * t_ck, it=float(np.median(iters)), itmax=int(np.max(iters)))
    row["rss_packed_mib"] = rss_packed / 1024  # ru_maxrss is in KiB on Linux
    row["rss_peak_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return row


def print_row(r):
    shares = " ".join(f"{100 * r[k] / r['total']:>4.0f}%" for k in PARTS)
    print(
        f"{r['n']:>7} {r['phi']:>5.2f} {r['pack_s']:>7.1f} "
        + " ".join(f"{r[k]:>8.2f}" for k in (*PARTS, "total", "ckpt"))
        + f" {r['it']:>5.0f} {r['itmax']:>5d}  {shares}  {r['rss_peak_mib']:>6.0f}"
        + f" ({r['rss_packed_mib']:.0f})",
        flush=True,
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="N = 1000 only, fewer steps")
    parser.add_argument("--large", action="store_true", help="add N = 10^4 and 10^5, phi 0.3")
    parser.add_argument("--model", choices=("standin", "farfield", "real"), default="standin")
    parser.add_argument("--settle", type=int, default=0, help="untimed steps before timing")
    parser.add_argument("--threads", type=int, default=1, help="far-field threads")
    parser.add_argument("--case", nargs=3, type=float, help=argparse.SUPPRESS)  # N phi steps
    args = parser.parse_args()
    if args.case:  # one case, in this (fresh) process: the row as JSON on stdout
        n, phi, steps = int(args.case[0]), args.case[1], int(args.case[2])
        with tempfile.TemporaryDirectory() as workdir:
            row = run_case(n, phi, steps, args.model, args.settle, workdir, args.threads)
            print(json.dumps(row))
        return
    cases = [(1000, phi, 30 if args.quick else 60) for phi in (0.1, 0.3, 0.5, 0.59)]
    if args.large:
        cases += [(10_000, 0.3, 10), (100_000, 0.3, 3)]
    print(
        f"one time step, model = {args.model}, far field on {args.threads} thread(s), dt = {DT},"
        f" frame every {EVERY} steps, ms"
    )
    print(f"{platform.processor() or platform.machine()}, numpy {np.__version__}")
    print(
        f"{'N':>7} {'phi':>5} {'pack[s]':>7} "
        + " ".join(f"{h:>8}" for h in (*PARTS, "total", "ckpt"))
        + f" {'it':>5} {'itmax':>5}  "
        + " ".join(f"{k[:4]:>5}" for k in PARTS)
        + "  peak RSS MiB (after packing)"
    )
    for n, phi, steps in cases:
        cmd = [sys.executable, __file__, "--model", args.model, "--settle", str(args.settle)]
        cmd += ["--threads", str(args.threads)]
        cmd += ["--case", str(n), str(phi), str(steps)]
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        print_row(json.loads(out.strip().splitlines()[-1]))


if __name__ == "__main__":
    main()
