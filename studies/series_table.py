"""A markdown table of the headline numbers of an analysed sweep, one row per point, grouped by
phi, for comparing series (time step, system size, contact distance ...; docs/validation.md).

    python studies/series_table.py SWEEP_DIR [--lags 10 50] [--definitions] > table.md

Columns: velocity std x, z (DIP velocity and displacement / dt), contacts per particle, f,
minimum separation, D_xx, D_zz (* = no diffusive window) and the MSD per axis at fixed lags
(units a^2; a/U0 for the lags); with --definitions also f at onset, in the shell and by
approach (Theta_c = 0.11 pi) and the onsets per particle per a/U0. Errors by blocking, as in
summary.json.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from dipsim.layout import ANALYSIS_DIR, CURVES_FILE, SUMMARY_FILE
from dipsim.sweep import load_sweep

_OTHER_DEFINITIONS = ("onset", "shell", "approach")  # besides per_step, the headline f


def _pm(entry, digits=4) -> str:
    if not entry or entry.get("value") is None:
        return "-"
    v, e = entry["value"], entry.get("error")
    star = "*" if entry.get("diffusive_window") is False else ""
    return f"{v:.{digits}g} ± {e:.2g}{star}" if e is not None else f"{v:.{digits}g}{star}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep_dir", type=Path)
    parser.add_argument("--lags", type=float, nargs="*", default=[10.0, 50.0])
    parser.add_argument("--definitions", action="store_true", help="f under each definition")
    args = parser.parse_args()
    sweep = load_sweep(args.sweep_dir / "sweep.toml")
    keys = [k for k in sweep.axes if k != "volume_fraction"]
    head = ["phi", *keys, "std u_x", "std u_z", "std dx/dt x", "std dx/dt z", "contacts/particle"]
    head += ["f", "min sep", "D_xx", "D_zz"] + [f"MSD x, z at {lag:g}" for lag in args.lags]
    if args.definitions:
        head += [f"f {d}" for d in _OTHER_DEFINITIONS] + ["onsets / particle / (a/U0)"]
    print("| " + " | ".join(head) + " |")
    print("|---" * len(head) + "|")
    for p in sorted(sweep.points, key=lambda p: (p.values["volume_fraction"], p.name)):
        out = args.sweep_dir / p.name / ANALYSIS_DIR
        if not (out / SUMMARY_FILE).is_file():
            continue
        s = json.loads((out / SUMMARY_FILE).read_text())
        with np.load(out / CURVES_FILE) as c:
            lag, msd = c["msd_lag_time"], c["msd"]
        cells = [f"{p.values['volume_fraction']:g}", *(f"{p.values[k]:g}" for k in keys)]
        cells += [_pm(s.get(k)) for k in ("velocity_std_x", "velocity_std_z")]
        cells += [
            _pm(s.get(k)) for k in ("displacement_velocity_std_x", "displacement_velocity_std_z")
        ]
        cells += [_pm(s.get(k)) for k in ("contacts_per_particle", "repulsive_fraction")]
        cells += [_pm(s.get("min_separation"), 6), _pm(s.get("D_xx")), _pm(s.get("D_zz"))]
        for t in args.lags:
            k = int(np.argmin(np.abs(lag - t)))
            cells.append("-" if abs(lag[k] - t) > 0.05 * t else f"{msd[k, 0]:.3g}, {msd[k, 2]:.3g}")
        if args.definitions:
            by = s.get("contacts_by_definition", {})
            cells += [_pm(by.get(d, {}).get("repulsive_fraction")) for d in _OTHER_DEFINITIONS]
            cells.append(_pm(by.get("onset", {}).get("onsets_per_particle_per_time")))
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
