"""Step rate in a sweep worker's process against a plain `dipsim run`: dask's malloc setting.

    .venv/bin/python benchmarks/sweep_worker.py [--phi 0.55] [--steps 300] [--repeats 3]

Each case runs one N = 1000 point (DIP, dt = 0.01, a frame every 10 steps) for ``--steps``
steps in a fresh process, one thread:

- plain: the environment of this shell (MALLOC_TRIM_THRESHOLD_ removed);
- dask: MALLOC_TRIM_THRESHOLD_=65536, as dask's nanny starts its workers
  (``distributed.nanny.pre-spawn-environ``);
- dask + steady heap: the same, with :func:`dipsim.sweep.steady_heap` called first, as each
  sweep task does.

Prints per case the median over ``--repeats`` of the step rate (from the run's log), the user
and system CPU time per step and the minor page faults per step (packing and start-up
included), and the rate's ratio to plain. The cases alternate, so a load that drifts hits them
alike.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

CASE = """
import json, resource, sys
from dipsim.rundir import execute
from dipsim.sweep import steady_heap
if sys.argv[1] == "steady":
    steady_heap()
execute(sys.argv[2], sys.argv[3], quiet=True)
r = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({"user": r.ru_utime, "sys": r.ru_stime, "faults": r.ru_minflt}))
"""
CASES = {
    "plain": ("plain", None),
    "dask": ("plain", "65536"),
    "dask + steady heap": ("steady", "65536"),
}
RATE = re.compile(r"finished step \d+: \d+ steps in [\d.]+ s \(([\d.]+) steps/s\)")


def run_case(mode: str, trim: str | None, config: Path, out: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "MALLOC_TRIM_THRESHOLD_"}
    if trim is not None:
        env["MALLOC_TRIM_THRESHOLD_"] = trim
    done = subprocess.run(
        [sys.executable, "-c", CASE, mode, str(config), str(out)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    usage = json.loads(done.stdout.strip().splitlines()[-1])
    usage["rate"] = float(RATE.findall((out / "log.txt").read_text())[-1])
    return usage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--phi", type=float, default=0.55)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp) / "point.toml"
        config.write_text(
            f"[system]\nn_particles = 1000\nvolume_fraction = {args.phi}\nseed = 1\n"
            f"[run]\ndt = 0.01\nt_total = {args.steps * 0.01}\nt_discard = 0.0\n"
            "[output]\nevery = 10\n"
        )
        runs = {name: [] for name in CASES}
        for k in range(args.repeats):
            for name, (mode, trim) in CASES.items():
                runs[name].append(run_case(mode, trim, config, Path(tmp) / f"{k}-{mode}-{trim}"))
    print(f"N = 1000, phi = {args.phi}, {args.steps} steps, median of {args.repeats}")
    print("| case | steps/s | user ms/step | sys ms/step | page faults/step | rate / plain |")
    print("|---|---|---|---|---|---|")
    plain = statistics.median(r["rate"] for r in runs["plain"])
    for name, rs in runs.items():
        med = {key: statistics.median(r[key] for r in rs) for key in rs[0]}
        print(
            f"| {name} | {med['rate']:.1f} | {1e3 * med['user'] / args.steps:.1f} | "
            f"{1e3 * med['sys'] / args.steps:.2f} | {med['faults'] / args.steps:.0f} | "
            f"{med['rate'] / plain:.2f} |"
        )


if __name__ == "__main__":
    main()
