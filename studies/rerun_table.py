"""A rerun of a study against the study, phi by phi: each headline quantity of both with its
blocking error and their difference in combined errors, then per point the largest difference.

    python studies/rerun_table.py results/paper results/paper-tol1e-4 > table.md

Runs of one seed are one realization each: a difference of a few combined blocking errors is
what independent realizations show (docs/validation.md "Far-field tolerance"). D is compared
only where both runs have a diffusive window (else "no window"); the two runs may differ in
length (an `[extend]`ed point), and then the errors differ too.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from dipsim.report.figures import pm
from dipsim.report.groups import collect, group

QUANTITIES = (
    ("D_xx, D_yy", ("D_transverse",), True),
    ("D_zz", ("D_zz",), True),
    ("std u_x", ("velocity_std_x",), False),
    ("std u_z", ("velocity_std_z",), False),
    ("std dx/dt z", ("displacement_velocity_std_z",), False),
    ("contacts / particle", ("contacts_per_particle",), False),
    ("f per step", ("repulsive_fraction",), False),
    ("f onset", ("contacts_by_definition", "onset", "repulsive_fraction"), False),
    ("f approach", ("contacts_by_definition", "approach", "repulsive_fraction"), False),
    ("min separation", ("min_separation",), False),
    ("b (sigma_N ~ <N>^b)", ("occupancy_exponent",), False),
    ("sigma_N(10)", ("sigma_N_10",), False),
)


def groups_by_phi(sweep_dir: Path) -> dict:
    sweep, results, _ = collect(sweep_dir)
    series = next(iter(group(sweep, results).values()))
    return {round(g.phi, 6): g for g in series}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reference", type=Path, help="the study (an exported results dir)")
    parser.add_argument("rerun", type=Path)
    args = parser.parse_args()
    old, new = groups_by_phi(args.reference), groups_by_phi(args.rerun)
    print(f"| phi | quantity | {args.reference} | {args.rerun} | difference / combined error |")
    print("|---|---|---|---|---|")
    worst = []
    for phi in sorted(set(old) & set(new)):
        a, b = old[phi], new[phi]
        sigmas = []
        for name, path, needs_window in QUANTITIES:
            (va, ea), (vb, eb) = a.scalar(*path), b.scalar(*path)
            windows = a.flag(path[0], "diffusive_window") and b.flag(path[0], "diffusive_window")
            if needs_window and not windows:
                versus = "no window"
            elif math.isnan(va) or math.isnan(vb):
                versus = "-"
            else:
                combined = math.hypot(ea, eb)
                s = (vb - va) / combined if combined > 0 else (0.0 if va == vb else math.inf)
                sigmas.append((abs(s), name))
                versus = f"{s:+.1f}"
            print(f"| {phi:g} | {name} | {pm(va, ea)} | {pm(vb, eb)} | {versus} |")
        if sigmas:
            worst.append((phi, max(sigmas), sum(s > 2 for s, _ in sigmas), len(sigmas)))
    print("\nPer point, the largest difference and how many exceed 2 combined errors:\n")
    for phi, (s, name), over, n in worst:
        print(f"- phi = {phi:g}: {s:.1f} ({name}); {over} of {n} beyond 2")


if __name__ == "__main__":
    main()
