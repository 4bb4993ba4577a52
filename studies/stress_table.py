"""Markdown tables of the particle stress of an analysed sweep (docs/stress.md): per point the
total Sigma^p_xx, _zz, N, Pi and N / (9 pi n) (n S0 the lone spheres' stress), then N and Pi by
contribution. Units eps E0^2; errors one blocked standard error, as in summary.json.

    python studies/stress_table.py SWEEP_DIR [SWEEP_DIR ...] > tables.md

Several sweeps (the study and its checks) go into the same tables, one row per point.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from dipsim.analysis.registry import STRESS_CONTRIBUTIONS
from dipsim.layout import ANALYSIS_DIR, SUMMARY_FILE
from dipsim.sweep import load_sweep


def _pm(value, error, digits=4) -> str:
    if value is None:
        return "-"
    return f"{value:.{digits}g} ± {error:.2g}" if error is not None else f"{value:.{digits}g}"


def _entry(summary, contribution, name):
    e = summary["stress"][contribution][name]
    return e["value"], e["error"]


def _points(sweep_dirs):
    for d in sweep_dirs:
        sweep = load_sweep(d / "sweep.toml")
        for p in sorted(sweep.points, key=lambda p: (p.values["volume_fraction"], p.name)):
            path = d / p.name / ANALYSIS_DIR / SUMMARY_FILE
            if path.is_file():
                yield d.name, p, json.loads(path.read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep_dirs", type=Path, nargs="+")
    args = parser.parse_args()
    points = list(_points(args.sweep_dirs))
    head = ["sweep", "point", "phi", "Sigma_xx", "Sigma_zz", "N", "Pi", "N / (9 pi n)"]
    print("| " + " | ".join(head) + " |")
    print("|---" * len(head) + "|")
    for sweep, p, s in points:
        phi = p.values["volume_fraction"]
        scale = 9 * math.pi * 3 * phi / (4 * math.pi)
        n_value, n_error = _entry(s, "total", "normal_stress_difference")
        cells = [sweep, p.name, f"{phi:g}"]
        cells += [_pm(*_entry(s, "total", k)) for k in ("xx", "zz")]
        cells += [_pm(n_value, n_error), _pm(*_entry(s, "total", "pressure"))]
        cells += [_pm(n_value / scale, n_error / scale) if n_value is not None else "-"]
        print("| " + " | ".join(cells) + " |")
    print()
    for name, label in (("normal_stress_difference", "N"), ("pressure", "Pi")):
        head = ["sweep", "point", "phi", *(f"{label} {c}" for c in STRESS_CONTRIBUTIONS)]
        print("| " + " | ".join(head) + " |")
        print("|---" * len(head) + "|")
        for sweep, p, s in points:
            cells = [sweep, p.name, f"{p.values['volume_fraction']:g}"]
            cells += [_pm(*_entry(s, c, name)) for c in STRESS_CONTRIBUTIONS]
            print("| " + " | ".join(cells) + " |")
        print()


if __name__ == "__main__":
    main()
