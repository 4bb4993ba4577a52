"""Benchmark of `dipsim analyze` on a synthetic run of the size named in the task.

Default: N = 1000 particles, 10^5 steps written every 10 steps (10^4 frames), box at phi = 0.3,
OU velocities and `--contacts` contact records per step. Prints the time of each analysis of
the registry on the file read a chunk at a time (median of ``--repeat`` runs, each from a fresh
steady state, so the passes several analyses share are counted in each), and the time and peak
RSS of the whole command (one run, in a child process), plus the FFT MSD against the O(T^2)
direct MSD on a smaller series, measured in the same run.

    .venv/bin/python benchmarks/analyze.py [--particles 1000] [--frames 10000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dipsim.analysis.msd import msd_fft
from dipsim.analysis.registry import ANALYSES
from dipsim.analysis.summary import AnalysisParameters, steady_state
from dipsim.analysis.synthetic import ou_frames
from dipsim.trajectory import TrajectoryReader, TrajectoryWriter

COMMAND = "import sys; from dipsim.cli import main; sys.exit(main(sys.argv[1:]))"


def _time(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def _write_run(run_dir: Path, n, frames, every, contacts, phi=0.3):
    L = (n * 4.0 / 3.0 * np.pi / phi) ** (1.0 / 3.0)
    dt = 0.01
    meta = {"seed": 1, "t_discard": 100.0 * frames * every * dt / 500.0}  # t_discard/t_total
    with TrajectoryWriter(run_dir / "trajectory.gsd", L, metadata=meta) as w:
        for frame in ou_frames(
            n, frames, L, every=every, dt=dt, tau=1.0, contact_rate=contacts, seed=1
        ):
            w.append(frame)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, default=1000)
    ap.add_argument("--frames", type=int, default=10_000)
    ap.add_argument("--every", type=int, default=10)
    ap.add_argument("--contacts", type=float, default=50.0, help="contact records per step")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    p = AnalysisParameters()
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp)
        t = time.perf_counter()
        _write_run(run_dir, args.particles, args.frames, args.every, args.contacts)
        print(
            f"synthetic run written in {time.perf_counter() - t:.1f} s "
            f"({(run_dir / 'trajectory.gsd').stat().st_size / 2**20:.0f} MiB)"
        )

        rows = []
        r = args.repeat
        with TrajectoryReader(run_dir / "trajectory.gsd") as traj:
            steady = steady_state(traj, p)
            for analysis in ANALYSES:
                fn = lambda a=analysis: a.compute(steady_state(traj, p))  # noqa: E731
                rows.append((analysis.name, _time(fn, r)))
        t = time.perf_counter()
        command = [sys.executable, "-c", COMMAND, "analyze", str(run_dir)]
        subprocess.run(command, check=True, capture_output=True)
        rows.append(("dipsim analyze (whole command, 1 run)", time.perf_counter() - t))
        peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024

        print(
            f"\nN = {steady.N}, {len(traj.step)} frames ({steady.F} after t_discard), "
            f"{steady.last_step - steady.first_step} steady steps; medians of {r}"
        )
        print(f"{'stage':48s} {'time [s]':>10s}")
        for name, sec in rows:
            print(f"{name:48s} {sec:10.2f}")
        print(f"peak RSS of dipsim analyze: {peak / 2**30:.2f} GiB")

    # FFT MSD against the direct O(T^2) sum on a smaller series, same run
    rng = np.random.default_rng(0)
    series = np.cumsum(rng.normal(size=(2000, 200)), axis=0)
    t_fft = _time(lambda: msd_fft(series), r)
    t_direct = _time(
        lambda: [np.mean((series[m:] - series[: -m or None]) ** 2) for m in range(len(series))], 1
    )
    print(
        f"\nMSD of T = 2000, N = 200: FFT {t_fft * 1e3:.1f} ms, direct {t_direct * 1e3:.0f} ms, "
        f"ratio {t_direct / t_fft:.0f}x"
    )


if __name__ == "__main__":
    main()
