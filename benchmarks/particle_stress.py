"""Cost of the particle stress (`particle_stress.ParticleStress.evaluate`) against a time step.

    .venv/bin/python benchmarks/particle_stress.py [--quick] [--tol T ...] [--cpu]

Cases: N = 1000 at phi = 0.1, 0.3, 0.5 and N = 200, 3000 at phi 0.3, each at tol 1e-4 and 1e-6
(the stress's sums at the far field's tolerance, as a run uses them), on an LS packing of
``dipsim.packing``. Per row: the median ms of ParticleStress.evaluate (DIP, r_nf = 4) after one
warm-up call, its sums' r_cut and m_max; the median ms of one time step of the production model
in the same process (``benchmarks/step.py``'s ``make_model("real")``: `velocities.VelocityModel`
far + near field, then Adams-Bashforth 2 and the excluded volume, after WARMUP steps); and the
stress's share of the cost per frame at the defaults, the stress every ``output.stress_every`` =
5 frames of ``output.every`` = 10 steps: stress / (50 x step).
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from dipsim.config import OutputConfig  # noqa: E402
from dipsim.excluded_volume import ExcludedVolume  # noqa: E402
from dipsim.integrators import adams_bashforth2  # noqa: E402
from dipsim.packing import random_packing  # noqa: E402
from dipsim.particle_stress import ParticleStress  # noqa: E402
from dipsim.periodic_box import wrap  # noqa: E402
from far_field import median_time  # noqa: E402
from step import DC, DT, TOL, WARMUP, make_model  # noqa: E402

CLOCK = time.perf_counter  # --cpu: time.process_time (a loaded machine)
CASES = [(1000, 0.1), (1000, 0.3), (1000, 0.5), (200, 0.3), (3000, 0.3)]
STEPS_PER_STRESS = OutputConfig().every * OutputConfig().stress_every


def median_ms(fn, repeats: int) -> float:
    """Median ms of fn() over `repeats` calls, after one warm-up call, by CLOCK."""
    return 1e3 * median_time(fn, repeats, CLOCK)


def step_ms(n, L, x, tol, steps) -> float:
    """Median ms of one step of the production model + excluded volume from x."""
    far, near, _ = make_model("real", n, L, 1, tol)
    plan = ExcludedVolume(L, DC, TOL, 1000)
    positions, previous = x, None
    times = []
    for step in range(WARMUP + steps):
        t0 = CLOCK()
        xw = wrap(positions, L)
        u = far(xw) + near(xw)
        y = adams_bashforth2(positions, u, previous, DT)
        positions, previous = plan(y, step + 1).positions, u
        if step >= WARMUP:
            times.append(CLOCK() - t0)
    return 1e3 * float(np.median(times))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats and steps")
    parser.add_argument("--tol", type=float, nargs="+", default=[1e-4, 1e-6])
    parser.add_argument("--cpu", action="store_true", help="CPU time instead of wall time")
    args = parser.parse_args()
    if args.cpu:
        global CLOCK
        CLOCK = time.process_time
    repeats, steps = (3, 3) if args.quick else (7, 7)
    print(
        f"ParticleStress.evaluate (DIP, r_nf = 4) and one production step (VelocityModel DIP +"
        f" AB2 + excluded volume), medians of {repeats} / {steps}, ms of"
        f" {'CPU' if args.cpu else 'wall'} time; frame: stress every {STEPS_PER_STRESS} steps"
    )
    print(f"{platform.processor() or platform.machine()}, numpy {np.__version__}")
    print(
        f"{'N':>6} {'phi':>5} {'tol':>7} {'r_cut':>6} {'m_max':>5} {'stress':>9} {'step':>9}"
        f" {'stress/(' + str(STEPS_PER_STRESS) + ' step)':>18}"
    )
    for n, phi in CASES:
        L = (n * 4.0 * math.pi / 3.0 / phi) ** (1.0 / 3.0)
        x, _ = random_packing(n, L, DC, seed=1)
        for tol in args.tol:
            stress = ParticleStress(n, L, "dip", tol)
            t_stress = median_ms(lambda s=stress, y=x: s.evaluate(y), repeats)
            t_step = step_ms(n, L, x, tol, steps)
            p = stress.sums.parameters
            print(
                f"{n:>6} {phi:>5.2f} {tol:>7.0e} {p.r_cut:>6.2f} {p.m_max:>5} {t_stress:>9.1f}"
                f" {t_step:>9.1f} {t_stress / (STEPS_PER_STRESS * t_step):>18.4f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
