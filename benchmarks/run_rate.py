"""Steps per second of whole runs (everything `dipsim run` does), current code against a baseline.

    .venv/bin/python benchmarks/run_rate.py [--phi 0.1 0.3 0.5 0.59] [--settle 10] [--steps 1000]
        [--tol 1e-4] [--baseline REV] [--repeats 3]

`benchmarks/step.py` times the parts of a step one by one; a study's cost is that of its runs,
which also log the contacts of every step, write frames, evaluate the particle stress every
``output.stress_every`` frames and checkpoint. Per phi (N = 1000, examples/paper.toml's
physics, run and output, at ``--tol``), one run is first settled for ``--settle`` a/U0 (the
clustering raises the excluded volume's sweeps), then copies of it are extended by ``--steps``
steps (`dipsim run` extending a finished run), each in a fresh process, with this checkout's
dipsim and, with ``--baseline REV``, with the dipsim of git revision REV (a detached worktree,
as in `step.py`), interleaved ``--repeats`` times. The rate is the one each extension logs
(wall time of its steps alone: packing and imports left out; a first round untimed, so that
numba has compiled and cached both codes). Prints
per case the median ms per step and, with a baseline, the ratio new / baseline.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

from step import baseline_checkout, remove_checkout

REPO = Path(__file__).resolve().parent.parent
PAPER = REPO / "examples" / "paper.toml"
# the last line a run logs: "finished step S: K steps in T s (R steps/s); ..."
_RATE = re.compile(r"finished step \d+: (\d+) steps in ([\d.]+) s")


def write_config(path: Path, phi: float, tol: float, t_total: float) -> None:
    """examples/paper.toml's run configuration at phi, tol and t_total (no [sweep], [extend]
    or [analysis]: a single run)."""
    raw = tomllib.loads(PAPER.read_text())
    lines = []
    tables = {
        "system": {**raw["system"], "volume_fraction": phi},
        "physics": {**raw["physics"], "tolerance": tol},
        "run": {**raw["run"], "t_total": t_total, "t_discard": 0.0},  # no analysis here
        "output": raw["output"],
    }
    for name, table in tables.items():
        lines.append(f"[{name}]")
        lines += [f"{k} = {v!r}".replace("'", '"') for k, v in table.items()]
    path.write_text("\n".join(lines) + "\n")


def run(config: Path, out: Path, src: Path | None = None) -> float:
    """`dipsim run config --out out` in a fresh process (dipsim from src if given); ms per step
    of the steps it ran, from its log."""
    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(src), *filter(None, [env.get("PYTHONPATH")])])
    cmd = [sys.executable, "-m", "dipsim", "run", str(config), "--out", str(out), "--quiet"]
    subprocess.run(cmd, check=True, capture_output=True, text=True, env=env)
    steps, wall = _RATE.findall((out / "log.txt").read_text())[-1]
    return 1e3 * float(wall) / int(steps)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phi", type=float, nargs="+", default=[0.1, 0.3, 0.5, 0.59])
    parser.add_argument("--settle", type=float, default=10.0, help="a/U0 before timing")
    parser.add_argument("--steps", type=int, default=1000, help="steps timed per run")
    parser.add_argument("--tol", type=float, default=1e-4, help="far-field tol")
    parser.add_argument("--baseline", metavar="REV", help="also time git revision REV")
    parser.add_argument("--repeats", type=int, default=3, help="runs per case and code")
    args = parser.parse_args()
    dt = tomllib.loads(PAPER.read_text())["run"]["dt"]
    print(
        f"whole runs, N = 1000, examples/paper.toml at tol {args.tol:g}: {args.steps} steps after"
        f" {args.settle:g} a/U0, ms of wall time per step, medians of {args.repeats}"
    )
    print(f"{platform.processor() or platform.machine()}, python {platform.python_version()}")
    codes = {"current": None}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        if args.baseline:
            codes["baseline"] = baseline_checkout(args.baseline, str(tmp)) / "src"
            print(f"baseline: {args.baseline}")
        try:
            print(f"{'phi':>5} " + " ".join(f"{c:>9}" for c in codes) + "   ratio")
            for phi in args.phi:
                settled = tmp / f"settled{phi}"
                write_config(tmp / "settle.toml", phi, args.tol, args.settle)
                run(tmp / "settle.toml", settled)
                t_total = args.settle + args.steps * dt
                write_config(tmp / "extend.toml", phi, args.tol, t_total)
                times = {c: [] for c in codes}
                warm_up = phi == args.phi[0]  # a first round untimed: numba compiles, caches
                for _ in range(args.repeats + warm_up):
                    for code, src in codes.items():
                        copy = tmp / "copy"
                        shutil.rmtree(copy, ignore_errors=True)
                        shutil.copytree(settled, copy)
                        times[code].append(run(tmp / "extend.toml", copy, src))
                if warm_up:
                    times = {c: t[1:] for c, t in times.items()}
                med = {c: statistics.median(t) for c, t in times.items()}
                ratio = f"   {med['current'] / med['baseline']:.2f}" if args.baseline else ""
                print(f"{phi:>5.2f} " + " ".join(f"{m:>9.2f}" for m in med.values()) + ratio)
        finally:
            if args.baseline:
                remove_checkout(codes["baseline"].parent)


if __name__ == "__main__":
    main()
