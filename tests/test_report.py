"""`dipsim report`: seed averaging, the changeover distance, fig. 10a with and without the pair
functions, and a report of a partly finished sweep (one point run in-process, stand-in model)."""

import json
import math
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import tomli_w

import dipsim
from dipsim.analysis.contacts import DEFINITIONS, SIGN_DEFINITIONS
from dipsim.cli import main
from dipsim.layout import (
    ANALYSIS_DIR,
    CONFIGS,
    CURVES_FILE,
    STATUS_FILE,
    SUMMARY_FILE,
    SWEEP_FILE,
    TRAJECTORY,
)
from dipsim.mechanisms import far_field_pair_functions
from dipsim.pair.table import PAIR_SEPARATIONS, changeover_distance
from dipsim.report import Data, Group, PointResult, render
from dipsim.report.figures import FIG9A, FIG9B, FIG10A, pm
from dipsim.sweep import export_results, load_sweep, parse_sweep, run_point
from standins import FarFieldPairModel

RAW = {
    "sweep": {"volume_fraction": [0.1, 0.3]},
    "system": {"n_particles": 160, "seed": 3},
    "run": {"dt": 0.02, "t_total": 4.0, "t_discard": 1.0},
    "output": {"every": 5},
}


def model(config):
    return FarFieldPairModel(config.system.box_length)


def far_field_radial_velocity(r, theta, mechanism="dip"):
    A, B, _ = far_field_pair_functions(np.asarray(r, np.float64), mechanism)
    return 2.0 * (A * np.cos(theta) ** 2 + B)


@pytest.fixture(scope="module")
def partial_sweep(tmp_path_factory):
    """A sweep directory of phi = 0.1, 0.3 where only phi0.3 has been run and analysed."""
    sweep_dir = tmp_path_factory.mktemp("partial")
    sweep = parse_sweep(RAW)
    (sweep_dir / SWEEP_FILE).write_text(sweep.to_toml())
    (sweep_dir / CONFIGS).mkdir()
    point = sweep.points[1]
    config = sweep_dir / CONFIGS / f"{point.name}.toml"
    config.write_text(point.config.to_toml())
    run_point(config, sweep_dir / point.name, model)
    return sweep_dir


def test_seeds_are_averaged_with_independent_errors():
    raw = {**RAW, "sweep": {"volume_fraction": [0.1], "seed": [1, 2]}}
    raw["system"] = {"n_particles": 160}
    sweep = parse_sweep(raw)
    results = tuple(
        PointResult(p, None, {"D_zz": {"value": v, "error": e}, "D_xx": x}, {"c": c})
        for p, v, e, x, c in zip(
            sweep.points,
            (1.0, 2.0),
            (0.3, 0.4),
            ({"value": 1.0, "error": None}, {"value": None, "error": None}),
            (np.array([1.0, 2.0]), np.array([3.0, 4.0, 5.0])),
            strict=True,
        )
    )
    g = Group("", results)
    assert g.scalar("D_zz") == pytest.approx((1.5, 0.25))  # sqrt(0.3^2 + 0.4^2) / 2
    assert all(math.isnan(v) for v in g.scalar("D_xx"))  # undefined in one run
    assert all(math.isnan(v) for v in g.scalar("not_there"))
    np.testing.assert_array_equal(g.curve("c"), [2.0, 3.0, 2.5])  # zero-padded mean
    np.testing.assert_allclose(g.curve_error("c"), np.sqrt([10.0, 20.0, 25.0]) / 2)
    assert g.phi == pytest.approx(0.1)


def _contact_summary(f: float, sign: bool) -> dict:
    """A summary's contact entries: f = f (+ 0.01 per definition), and f by sign if ``sign``."""
    entry = lambda v: {"value": v, "error": 0.01}  # noqa: E731
    by = {}
    for k, d in enumerate(DEFINITIONS):
        by[d] = {"repulsive_fraction": entry(f + 0.01 * k), "contacts_per_particle": entry(1.0)}
        if sign and d in SIGN_DEFINITIONS:
            by[d]["repulsive_fraction_by_sign"] = entry(f - 0.1 - 0.01 * k)
    return {"contacts_by_definition": by}


def test_fig9b_draws_every_definition_and_the_sign_where_summaries_have_it():
    """f under each definition (Theta_c), and by the sign of U_r; a point analysed before the
    sign classification is drawn without it, n/a in the table, and named in the notes."""
    sweep = parse_sweep({**RAW, "sweep": {"volume_fraction": [0.1, 0.3]}})
    results = [
        PointResult(p, None, _contact_summary(f, sign), {})
        for p, f, sign in zip(sweep.points, (0.5, 0.9), (False, True), strict=True)
    ]
    groups = [Group("", (r,)) for r in results]
    data = Data(groups, groups)
    fig = FIG9B.draw(data)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert len(labels) == len(DEFINITIONS) + len(SIGN_DEFINITIONS)
    assert all(any(d in label for label in labels) for d in DEFINITIONS)
    assert sum("sign" in label for label in labels) == len(SIGN_DEFINITIONS)
    header, rows = FIG9B.table(data)
    sign_columns = [k for k, h in enumerate(header) if "sign" in h]
    assert [rows[0][k] for k in sign_columns] == ["n/a"] * 3
    assert [rows[1][k] for k in sign_columns] == [pm(0.8 - 0.01 * k, 0.01) for k in (1, 2, 3)]
    notes = " ".join(FIG9B.notes(data))
    assert results[0].point.name in notes and results[1].point.name not in notes
    fig9a = FIG9A.draw(data)  # every definition's contacts, on two panels
    drawn = [t.get_text() for ax in fig9a.axes for t in ax.get_legend().get_texts()]
    assert all(any(d in label for label in drawn) for d in DEFINITIONS)


def test_changeover_distance_finds_the_first_crossing():
    # 3 / (R - 1.5) = 1 at R = 4.5; linear interpolation over 4000 log-spaced points
    assert changeover_distance(lambda r: 3.0 / (r - 1.5)) == pytest.approx(4.5, abs=1e-5)
    # a far-field ratio B / |A + B| = 1/2 never crosses 1
    assert math.isnan(changeover_distance(lambda r: np.full_like(r, 0.5)))


def test_fig10a_is_drawn_from_the_pair_functions_it_is_given(tmp_path):
    section = render(FIG10A, Data([], [], "icep", far_field_radial_velocity), tmp_path)
    assert (tmp_path / section.image).stat().st_size > 5000
    rows = section.table[2:]
    assert len(rows) == len(PAIR_SEPARATIONS)
    assert all(line.count("|") == 5 for line in section.table)  # 4 columns, no stray pipes
    for R, row in zip(PAIR_SEPARATIONS, rows, strict=True):
        cells = [c.strip() for c in row.strip("|").split("|")]
        A, B, _ = far_field_pair_functions(np.array([R]), "icep")
        assert float(cells[1]) == pytest.approx(2 * (A + B)[0], rel=1e-4)  # Theta = 0
        assert float(cells[2]) == pytest.approx(2 * B[0], rel=1e-4)  # Theta = pi/2
    assert "n/a" in section.notes[1]  # the far-field ratio is 1/2 at every R: no changeover


def test_fig10a_from_the_exact_pair_functions(tmp_path):
    section = render(FIG10A, Data([], [], "dip"), tmp_path)
    assert (tmp_path / section.image).stat().st_size > 5000
    for R, row in zip(PAIR_SEPARATIONS, section.table[2:], strict=True):
        cells = [float(c) for c in row.strip("|").split("|")]
        A, B, _ = dipsim.pair_functions(np.array([R]), "dip")
        assert cells[1] == pytest.approx(2 * (A + B)[0], rel=1e-4)  # Theta = 0
        assert cells[2] == pytest.approx(2 * B[0], rel=1e-4)  # Theta = pi/2
    # the changeover distance solves B = |A + B| (ratio 1), to the grid's interpolation error
    r_c = float(section.notes[1].split("R = ")[1].split()[0])
    A, B, _ = dipsim.pair_functions(np.array([r_c]), "dip")
    assert B[0] / abs(A + B)[0] == pytest.approx(1.0, abs=1e-3)


def test_report_of_a_partial_sweep_lists_the_missing_point(partial_sweep, capsys):
    assert main(["report", str(partial_sweep)]) == 0
    assert "report.md" in capsys.readouterr().out
    text = (partial_sweep / "report" / "report.md").read_text()
    assert "- `phi0.1`: not analysed" in text
    for name in ("fig1_snapshots.png", "fig2a_diffusivity.png", "fig10b_min_separation.png"):
        assert (partial_sweep / "report" / name).is_file()
    assert dipsim.__version__ in text
    config = load_sweep(partial_sweep / SWEEP_FILE).points[1].config
    assert f"| run.dt | {config.run.dt} |" in text


def test_report_of_nothing_is_one_line_exit_2(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    assert "has no sweep.toml" in capsys.readouterr().err
    (tmp_path / SWEEP_FILE).write_text(tomli_w.dumps(RAW))
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no analysed points" in err


def _copy(partial_sweep, tmp_path) -> Path:
    shutil.copytree(partial_sweep, tmp_path / "sweep")
    return tmp_path / "sweep"


def _set_version(analysis: Path, name: str, version) -> None:
    if name == SUMMARY_FILE:
        summary = json.loads((analysis / name).read_text())
        (analysis / name).write_text(json.dumps({**summary, "schema_version": version}))
    else:
        with np.load(analysis / name) as f:
            curves = {k: f[k] for k in f.files}
        np.savez(analysis / name, **{**curves, "schema_version": np.array(version)})


@pytest.mark.parametrize("name", [SUMMARY_FILE, CURVES_FILE])
def test_report_reads_a_newer_minor_and_refuses_a_newer_major_in_one_line(
    partial_sweep, tmp_path, capsys, name
):
    """Schema versions (dipsim.schema): a minor only adds entries, a major changes them."""
    sweep_dir = _copy(partial_sweep, tmp_path)
    analysis = sweep_dir / "phi0.3" / ANALYSIS_DIR
    _set_version(analysis, name, [1, 7])
    assert main(["report", str(sweep_dir)]) == 0
    _set_version(analysis, name, [2, 0])
    before = (sweep_dir / "report" / "report.md").read_bytes()
    assert main(["report", str(sweep_dir)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert f"{analysis / name}: schema version 2.0; this dipsim reads 1.x" in err
    assert (sweep_dir / "report" / "report.md").read_bytes() == before


@pytest.mark.parametrize(
    ("name", "damage"),
    [
        (f"phi0.3/{ANALYSIS_DIR}/{SUMMARY_FILE}", b'{"D_xx": {"val'),  # cut short
        (f"phi0.3/{ANALYSIS_DIR}/{SUMMARY_FILE}", b"[1, 2]"),
        (f"phi0.3/{ANALYSIS_DIR}/{CURVES_FILE}", b"PK\x03\x04 cut short"),
        (STATUS_FILE, b"\xff\xfe not text"),
        (STATUS_FILE, b'{"points": [{"name": "phi0.1"}]}'),
    ],
)
def test_report_of_a_damaged_file_is_one_line_naming_it(
    partial_sweep, tmp_path, capsys, name, damage
):
    sweep_dir = _copy(partial_sweep, tmp_path)
    (sweep_dir / name).write_bytes(damage)
    assert main(["report", str(sweep_dir)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{sweep_dir / name}: damaged" in err, err


def test_exported_results_redraw_the_report_without_trajectories(partial_sweep, tmp_path):
    dest = tmp_path / "results"
    assert main(["report", str(partial_sweep), "--export", str(dest)]) == 0
    files = {str(p.relative_to(dest)) for p in dest.rglob("*") if p.is_file()}
    assert not any(f.endswith((".gsd", "checkpoint.npz")) for f in files)
    assert {"sweep.toml", "phi0.3/analysis/summary.json", "phi0.3/log.txt"} <= files
    assert (dest / "report" / "fig1_snapshots.png").stat().st_size > 5000  # from curves.npz
    assert "- `phi0.1`: not analysed" in (dest / "report" / "report.md").read_text()


def test_a_point_being_extended_is_not_exported_over_its_last_results(partial_sweep, tmp_path):
    """Its config.toml already has the longer t_total, its summary not yet: dest keeps both."""
    sweep_dir = tmp_path / "sweep"
    shutil.copytree(partial_sweep, sweep_dir)
    dest = tmp_path / "results"
    assert export_results(sweep_dir, dest) == ["phi0.3"]
    before = {p: p.read_bytes() for p in (dest / "phi0.3").rglob("*") if p.is_file()}
    point = sweep_dir / "phi0.3"
    (point / "config.toml").write_text(
        (point / "config.toml").read_text().replace("t_total = 4.0", "t_total = 7.0")
    )
    later = (point / "analysis" / CURVES_FILE).stat().st_mtime_ns + 10**9
    os.utime(point / TRAJECTORY, ns=(later, later))  # frames appended after the analysis
    assert export_results(sweep_dir, dest) == []
    assert {p: p.read_bytes() for p in (dest / "phi0.3").rglob("*") if p.is_file()} == before


def test_the_report_gives_each_point_the_length_it_was_run_to(partial_sweep, tmp_path):
    """An extended point ran past the sweep file's t_total: its row says so, and run.t_total is
    not listed among the keys shared by every point."""
    sweep_dir = tmp_path / "sweep"
    shutil.copytree(partial_sweep, sweep_dir)
    config = sweep_dir / CONFIGS / "phi0.3.toml"
    config.write_text(config.read_text().replace("t_total = 4.0", "t_total = 6.0"))
    run_point(config, sweep_dir / "phi0.3", model)  # extended from 4 to 6 a/U0, analysed again
    assert main(["report", str(sweep_dir)]) == 0
    text = (sweep_dir / "report" / "report.md").read_text()
    assert "| run.t_total |" not in text
    assert load_sweep(sweep_dir / SWEEP_FILE).points[1].config.run.t_total == 4.0
    assert "| phi0.3 | 0.3 | 160 |" in text and "| 3 | 6 | " in text


RESULTS = Path(__file__).resolve().parents[1] / "results"
SHIPPED_SWEEPS = sorted(str(p.parent.relative_to(RESULTS)) for p in RESULTS.rglob(SWEEP_FILE))


@pytest.mark.parametrize(
    "shipped",
    # ~20 s each: the paper's in the fast tier, every other shipped sweep in the validate tier
    [s if s == "paper" else pytest.param(s, marks=pytest.mark.validate) for s in SHIPPED_SWEEPS],
)
def test_shipped_results_redraw_their_report(shipped, tmp_path):
    """Each results/ folder holds what `dipsim report` needs (no trajectories): the report is
    redrawn from the committed files alone, every analysed point in it."""
    from dipsim.report import build_report, collect

    folder = RESULTS / shipped
    _, results, _ = collect(folder)
    text = build_report(folder, tmp_path).read_text()
    assert (tmp_path / "fig1_snapshots.png").stat().st_size > 5000
    assert not list(folder.rglob("*.gsd"))
    lines = text.splitlines()
    start = lines.index(next(x for x in lines if x.startswith("| run | phi |") and "t_total" in x))
    runs = [[c.strip() for c in x.strip("|").split("|")] for x in lines[start + 2 :]]
    runs = runs[: next((i for i, r in enumerate(runs) if len(r) < 8), len(runs))]
    assert sorted(r[0] for r in runs) == sorted(r.point.name for r in results)
    phis = [float(r[1]) for r in runs]
    assert phis == sorted(phis)  # the runs table is in phi order, like the figures
