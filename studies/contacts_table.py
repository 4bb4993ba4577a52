"""The contact sensitivity table of issue #14 (docs/contacts.md): one row per analysed point of
any number of sweeps, grouped by phi, with the physics that varies between them.

    python studies/contacts_table.py results/contacts/* results/paper > table.md

Columns: the sweep, N, dt, excluded-volume scheme, d_c, near-field cutoff, seed, the averaged
time (t_total - t_discard, a/U0); f under the three contact definitions (per step, at onset with
the number of onsets, in the shell R < d_c + delta, by the approach angle with the number of
onsets classified and of those without an approach) with blocking errors; excluded-volume
contacts per particle per step; contact onsets per particle per a/U0; overlaps per particle
(R < 2a, per frame), the DIP velocity std along the field, that of the displacement per step /
dt (after excluded volume) and the mean nearest-neighbour distance R_min. tau is the time spent in
attractive (repulsive) contact per attractive (repulsive) onset: (contacts per step in the class)
x dt / (onsets per step in the class). Then f per step = f_on tau_rep / (f_on tau_rep + (1 - f_on)
tau_att) with f_on the fraction at onset: the definitions differ by how long each class lasts.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from series_table import _pm

from dipsim.analysis.run import analysed_config
from dipsim.layout import ANALYSIS_DIR, SUMMARY_FILE
from dipsim.sweep import load_sweep

HEAD = [
    "phi", "sweep", "N", "dt", "EV", "d_c", "r_nf", "seed", "t avg",
    "f per step", "f at onset (events)", "f shell", "f at approach (events, none)",
    "contacts / particle",
    "onsets / particle / (a/U0)", "tau att, rep (a/U0)", "overlaps / particle", "std u_z",
    "std dx/dt z", "R_min",
]  # fmt: skip


def _durations(by: dict, dt: float) -> str:
    """tau_att, tau_rep: a/U0 in contact of each class per onset of that class."""
    step, onset = by["per_step"], by["onset"]
    f_step, f_on = step["repulsive_fraction"]["value"], onset["repulsive_fraction"]["value"]
    n_step, n_on = step["contacts_per_particle"]["value"], onset["contacts_per_particle"]["value"]
    if not n_on or f_step is None or f_on is None:
        return "-"
    taus = [n_step * g_step * dt / (n_on * g_on) if g_on > 0 else float("nan")
            for g_step, g_on in ((1 - f_step, 1 - f_on), (f_step, f_on))]  # fmt: skip
    return f"{taus[0]:.2g}, {taus[1]:.2g}"


def _approach(by: dict) -> str:
    """f by approach angle (events classified, events whose pair was never r_far apart)."""
    a = by.get("approach")  # analyses before it have none
    if a is None:
        return "-"
    return f"{_pm(a['repulsive_fraction'], 3)} ({a['count']}, {a['onsets_without_approach']})"


def rows(sweep_dir: Path):
    """(phi, cells) for each analysed point of one sweep directory."""
    sweep = load_sweep(sweep_dir / "sweep.toml")
    for p in sweep.points:
        path = sweep_dir / p.name / ANALYSIS_DIR / SUMMARY_FILE
        if not path.is_file():
            continue
        s = json.loads(path.read_text())
        cfg = analysed_config(s)  # an extended run's t_total; defaults for older summaries
        sysc, phys, run = cfg.system, cfg.physics, cfg.run
        by = s["contacts_by_definition"]
        onset = by["onset"]
        # onsets per particle per a/U0 (summaries before it was recorded: per step / dt)
        rate = onset.get("onsets_per_particle_per_time") or {
            "value": onset["contacts_per_particle"]["value"] / run.dt,
            "error": onset["contacts_per_particle"]["error"] / run.dt,
        }
        phi = p.values["volume_fraction"]
        cells = [f"{phi:g}", sweep_dir.name, str(sysc.n_particles), f"{run.dt:g}"]
        cells += [phys.excluded_volume, f"{phys.contact_distance:g}"]
        cells += [f"{phys.near_field_cutoff:g}", str(sysc.seed), f"{run.t_total - run.t_discard:g}"]
        cells += [_pm(by["per_step"]["repulsive_fraction"], 3)]
        cells += [f"{_pm(onset['repulsive_fraction'], 3)} ({onset['count']})"]
        cells += [_pm(by["shell"]["repulsive_fraction"], 3), _approach(by)]
        cells += [_pm(s["contacts_per_particle"], 3), _pm(rate, 3)]
        cells += [_durations(by, run.dt)]
        cells += [_pm(s["overlaps_per_particle"], 2), _pm(s["velocity_std_z"], 3)]
        cells += [_pm(s["displacement_velocity_std_z"], 3), _pm(s["min_separation"], 4)]
        yield phi, cells


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep_dirs", type=Path, nargs="+")
    args = parser.parse_args()
    table = [r for d in args.sweep_dirs if (d / "sweep.toml").is_file() for r in rows(d)]
    print("| " + " | ".join(HEAD) + " |")
    print("|---" * len(HEAD) + "|")
    for _, cells in sorted(table, key=lambda r: r[0]):
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
