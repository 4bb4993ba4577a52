"""The paper's figures and a report with the numbers behind them, from an analysed sweep
(docs/model.md §7): ``dipsim report SWEEP_DIR``.

Reads SWEEP_DIR/sweep.toml (written by ``dipsim sweep``) and, per point, ``analysis/summary.json``
(scalars with errors) and ``analysis/curves.npz`` (MSD, p(r, z), P(N), contact angles, the last
frame; see :func:`dipsim.analysis.curve_arrays`); nothing is rerun. Seeds are averaged and each
combination of the other swept keys is a series (`groups`); the figures show the first series
(the largest values), the tables list every series. The figures are declared in `figures`
(`FIGURES`); this module renders them and writes report.md from them. PNGs go into
SWEEP_DIR/report/ unless ``out`` is given.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from dipsim.analysis.run import analysed_config
from dipsim.layout import REPORT_DIR, REPORT_FILE, atomic_write, replacing
from dipsim.plotting import save_figure
from dipsim.provenance import version_string
from dipsim.report.figures import FIGURES, Data, Figure
from dipsim.report.groups import Group, PointResult, collect, group
from dipsim.sweep import Sweep

__all__ = [
    "Data",
    "Figure",
    "Group",
    "PointResult",
    "Section",
    "build_report",
    "collect",
    "group",
    "render",
]


@dataclass(frozen=True)
class Section:
    """One rendered figure: title, PNG name (None: skipped), markdown table lines, notes."""

    title: str
    image: str | None
    table: list[str]
    notes: list[str]


def markdown_table(header: list[str], rows: list[list[str]]) -> list[str]:
    """Markdown table; a "series" first column is left out when there is a single series."""
    if header[0] == "series" and all(row[0] == "" for row in rows):
        header, rows = header[1:], [row[1:] for row in rows]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


def render(figure: Figure, data: Data, out: Path) -> Section:
    """Draw one figure into out/figure.image and make its section of the report."""
    fig = figure.draw(data)
    image = None
    if fig is not None:
        with replacing(Path(out) / figure.image) as tmp:
            save_figure(fig, tmp)
        image = figure.image
    return Section(figure.title, image, markdown_table(*figure.table(data)), figure.notes(data))


def _parameters(sweep: Sweep, results: list[PointResult], missing) -> list[str]:
    c = sweep.points[0].config.to_dict()
    swept = set(sweep.axes)
    lines = ["## Run parameters", ""]
    per_point = swept | {"n_particles", "box_length", "volume_fraction"}  # in the runs table
    fixed = [
        [f"{table}.{key}", f"{value}"]
        for table, values in c.items()
        for key, value in values.items()
        if key not in swept
        and not (table == "system" and key in per_point)
        and (table, key) != ("run", "t_total")  # per point: a run may have been extended
    ]
    lines += markdown_table(["key (shared by every point)", "value"], fixed)
    lines += ["", "Swept: " + "; ".join(f"{k} = {list(v)}" for k, v in sweep.axes.items())]
    if sweep.analysis:
        lines.append(f"Analysis parameters: {sweep.analysis}")
    lines.append("")
    rows = []
    # by phi, like the figures and the other tables (stable: sweep-file order within a phi)
    for r in sorted(results, key=lambda r: r.point.config.system.volume_fraction):
        s = r.point.config.system
        a = r.summary.get("provenance", {}).get("analysis", {})
        t_total = analysed_config(r.summary).run.t_total  # above the sweep's if extended
        rows.append(
            [r.point.name, f"{s.volume_fraction:.6g}", str(s.n_particles), f"{s.box_length:.6g}"]
            + [str(s.seed), f"{t_total:g}", str(a.get("steady_frames", "?"))]
            + [str(a.get("t_discard_used", "?"))]
        )
    header = [
        "run",
        "phi",
        "N",
        "L (a)",
        "seed",
        "t_total (a/U0)",
        "steady frames",
        "t_discard (a/U0)",
    ]
    lines += markdown_table(header, rows)
    if missing:
        lines += ["", "Points without results (left out of every figure):", ""]
        lines += [f"- `{name}`: {why}" for name, why in missing]
    return lines


def _versions(results: list[PointResult]) -> list[str]:
    runs = set()
    for r in results:
        run = r.summary.get("provenance", {}).get("run", {})
        runs.add(f"{run.get('dipsim_version', '?')} (commit {run.get('git_commit') or 'unknown'})")
    started = f"- runs started with dipsim {', '.join(sorted(runs))}"
    started += " (resumed or extended by the commits in each log.txt)"
    return [f"- report: {version_string()}", started]


def build_report(sweep_dir, out=None) -> Path:
    """Write the figures and report.md into ``out`` (default SWEEP_DIR/report); returns the
    path of report.md."""
    sweep_dir = Path(sweep_dir)
    sweep, results, missing = collect(sweep_dir)
    out = Path(out) if out is not None else sweep_dir / REPORT_DIR
    out.mkdir(parents=True, exist_ok=True)
    series = group(sweep, results)
    data = Data(
        main=next(iter(series.values())),
        all_groups=[g for gs in series.values() for g in gs],
        mechanism=sweep.points[0].config.physics.mechanism,
    )
    lines = [f"# dipsim report: {sweep_dir.resolve().name}", "", *_versions(results), ""]
    if len(series) > 1:
        lines += [f"Figures show the series {next(iter(series))}; tables list every series.", ""]
    lines += _parameters(sweep, results, missing)
    for s in (render(f, data, out) for f in FIGURES):
        lines += ["", f"## {s.title}", ""]
        if s.image is not None:
            lines += [f"![{s.title}]({s.image})", ""]
        lines += s.table + ([""] if s.table else []) + s.notes
    atomic_write(out / REPORT_FILE, ("\n".join(lines) + "\n").encode())
    return out / REPORT_FILE
