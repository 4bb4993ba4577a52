"""`dipsim sweep` (the driver, dipsim.sweep): runs on real dask LocalClusters, resume after a
killed worker, no work on a rerun, extensions, bad files and options refused, failures reported.

The runs use a stand-in velocity model (the free-space far-field pair sum of tests/standins.py):
scheduling, resuming and reporting do not depend on the physics. Worker processes import the
factories below from this module (dask pickles them by reference); they inherit sys.path, which
holds tests/ under pytest.
"""

import functools
import json
import os
import signal
import threading
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

import dipsim
import dipsim.commands.sweep
import dipsim.sweep
from dipsim.cli import main
from dipsim.errors import InputError
from dipsim.layout import CHECKPOINT, LOG, REPORT_FILE, STATUS_FILE, SWEEP_FILE, TRAJECTORY
from dipsim.report import build_report
from dipsim.sweep import CURVES, load_sweep, run_sweep
from dipsim.trajectory import read_trajectory
from standins import FarFieldPairModel

REPO = Path(__file__).resolve().parents[1]
PHI = [0.1, 0.3, 0.5]
# N = 160 is the smallest N with occupancy cells of <N> = 20 (N/8), so every figure has data
TINY = {
    "sweep": {"volume_fraction": PHI},
    "system": {"n_particles": 160, "seed": 3},
    "run": {"dt": 0.02, "t_total": 4.0, "t_discard": 1.0, "checkpoint_interval": 0.0},
    "output": {"every": 5},
}
FIGURES = (
    "fig1_snapshots.png",
    "fig2a_diffusivity.png",
    "fig2b_velocity_std.png",
    "fig5_pair_distribution.png",
    "fig6a_occupancy.png",
    "fig6b_sigma_N.png",
    "fig9a_contacts.png",
    "fig9b_repulsive_fraction.png",
    "fig9c_contact_angles.png",
    "fig10a_radial_velocity.png",
    "fig10b_min_separation.png",
)


def far_field_model(config):
    """Stand-in velocity model: free-space far-field pair sum (tests/standins.py)."""
    return FarFieldPairModel(config.system.box_length, config.physics.mechanism)


class _Slow:
    def __init__(self, model, seconds):
        self.model, self.seconds = model, seconds

    def evaluate(self, x):
        time.sleep(self.seconds)
        return self.model.evaluate(x)


def slow_far_field_model(config):
    """far_field_model, 10 ms slower per evaluation (same numbers): time to kill a worker."""
    return _Slow(far_field_model(config), 0.01)


DEATHS = "DIPSIM_TEST_DEATHS"  # folder counting the attempts at the dying point
DYING_POINT, DEATH_AT = 0.3, (3, 40)  # its first two attempts die at these evaluations


class _Dying:
    def __init__(self, model, at):
        self.model, self.at, self.calls = model, at, 0

    def evaluate(self, x):
        self.calls += 1
        if self.calls == self.at:
            os.kill(os.getpid(), signal.SIGKILL)
        return self.model.evaluate(x)


def dying_model(config):
    """far_field_model; at phi = 0.3 its worker process is SIGKILLed in the first two attempts:
    at evaluation 3 (only the step-0 checkpoint is written) and at 40 of the resumed run."""
    model = far_field_model(config)
    if config.system.volume_fraction != DYING_POINT:
        return model
    attempts = Path(os.environ[DEATHS])
    attempt = len(list(attempts.iterdir()))
    (attempts / str(attempt)).touch()
    return _Dying(model, DEATH_AT[attempt]) if attempt < len(DEATH_AT) else model


def two_thread_model(config, nthreads=1):
    """far_field_model, refusing any thread count but 2 (the sweep's --threads reaches it)."""
    if nthreads != 2:
        raise RuntimeError(f"stand-in built with nthreads = {nthreads}, not 2")
    return far_field_model(config)


def failing_model(config):
    """far_field_model, except that it raises at phi > 0.4."""
    if config.system.volume_fraction > 0.4:
        raise RuntimeError(f"stand-in failure at phi = {config.system.volume_fraction}")
    return far_field_model(config)


def write_sweep(path: Path, raw: dict) -> Path:
    path.write_text(tomli_w.dumps(raw))
    return path


def point_files(sweep_dir: Path) -> dict:
    """{relative path: (mtime_ns, size)} of every file in the point directories."""
    return {
        str(p.relative_to(sweep_dir)): (p.stat().st_mtime_ns, p.stat().st_size)
        for name in PHI
        for p in (sweep_dir / f"phi{name:g}").rglob("*")
        if p.is_file()
    }


def assert_same_points(sweep_dir, reference_dir):
    """Every point's trajectory, summary and curves bitwise equal to the reference sweep's."""
    for phi in PHI:
        name = f"phi{phi:g}"
        a = read_trajectory(sweep_dir / name / TRAJECTORY)
        b = read_trajectory(reference_dir / name / TRAJECTORY)
        for field in ("step", "positions", "velocities", "min_separation", "steps_covered"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=name)
        np.testing.assert_array_equal(a.contacts.multiplicity, b.contacts.multiplicity)
        np.testing.assert_array_equal(a.contacts.classes, b.contacts.classes)
        np.testing.assert_array_equal(a.contacts.onsets.theta, b.contacts.onsets.theta)
        sa, sb = (
            json.loads((d / name / "analysis" / "summary.json").read_text())
            for d in (sweep_dir, reference_dir)
        )
        assert sa == sb
        with np.load(sweep_dir / name / "analysis" / CURVES) as ca:
            with np.load(reference_dir / name / "analysis" / CURVES) as cb:
                for key in cb.files:
                    np.testing.assert_array_equal(ca[key], cb[key], err_msg=key)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The tiny sweep on the default LocalCluster (2 worker processes, 1 thread each)."""
    tmp = tmp_path_factory.mktemp("reference")
    path = write_sweep(tmp / "tiny.toml", TINY)
    result = run_sweep(path, tmp / "tiny", workers=2, model_factory=far_field_model, quiet=True)
    return result


def sweep_on(cluster, raw: dict, sweep_dir: Path, path: Path):
    """Run sweep file ``raw`` (written to ``path``) into ``sweep_dir`` on the shared cluster."""
    return run_sweep(
        write_sweep(path, raw),
        sweep_dir,
        scheduler=cluster.scheduler_address,
        model_factory=far_field_model,
        quiet=True,
    )


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as c:
        yield c


def test_tiny_sweep_completes_and_its_report_has_every_figure(reference):
    assert [o.status for o in reference.outcomes] == ["done"] * 3
    sweep_dir = reference.directory
    status = json.loads((sweep_dir / STATUS_FILE).read_text())
    assert [p["name"] for p in status["points"]] == ["phi0.1", "phi0.3", "phi0.5"]
    for phi, o in zip(PHI, reference.outcomes, strict=True):
        run = sweep_dir / o.name
        summary = json.loads((run / "analysis" / "summary.json").read_text())
        assert summary["provenance"]["run"]["config"]["system"]["volume_fraction"] == phi
        assert np.isfinite(summary["D_zz"]["value"]) and np.isfinite(summary["D_zz"]["error"])
        traj = read_trajectory(run / TRAJECTORY)
        assert traj.step[-1] == 200 and len(traj.step) == 41  # t_total / dt, every 5
        with np.load(run / "analysis" / CURVES) as c:
            assert c["msd"].shape == (len(traj.step) - 10, 3)  # frames after t_discard = 1
    report = build_report(sweep_dir)  # fig. 10a from the exact pair functions (pair_table)
    text = report.read_text()
    for name in FIGURES:
        assert (report.parent / name).stat().st_size > 5000, name
        assert f"]({name})" in text, name
    assert "Skipped" not in text and "Points without results" not in text
    tables = [[]]
    for line in text.splitlines():
        if line.startswith("|"):
            tables[-1].append(line.count("|"))
        elif tables[-1]:
            tables.append([])
    assert len(tables) > 10 and all(len(set(t)) <= 1 for t in tables)  # well-formed tables
    # the numbers behind fig. 2a are the runs' own summaries
    s = json.loads((sweep_dir / "phi0.3" / "analysis" / "summary.json").read_text())
    assert f"{s['D_zz']['value']:.4g} ± {s['D_zz']['error']:.2g}" in text


def test_rerun_of_a_finished_sweep_does_no_work(reference, monkeypatch):
    sweep_dir = reference.directory
    before = point_files(sweep_dir)

    def no_cluster(*args):
        raise AssertionError("a finished sweep started a cluster")

    monkeypatch.setattr(dipsim.sweep, "connect_client", no_cluster)  # the driver's name for it
    result = run_sweep(sweep_dir.parent / "tiny.toml", sweep_dir, model_factory=far_field_model)
    assert [o.status for o in result.outcomes] == ["skipped"] * 3
    assert point_files(sweep_dir) == before


def _wait_for_a_running_point(sweep_dir: Path, client, timeout=120.0):
    """(worker address, point name) of a run that has checkpointed but not finished."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        for phi in PHI:
            name = f"phi{phi:g}"
            run = sweep_dir / name
            if (run / CHECKPOINT).is_file() and "finished" not in (run / LOG).read_text():
                for worker, keys in client.processing().items():
                    # task keys are dipsim-point-NAME-TAG (dipsim.sweep._compute)
                    if any(str(k).startswith(f"dipsim-point-{name}-") for k in keys):
                        return worker, name
        time.sleep(0.02)
    raise AssertionError("no point started running")


def test_killed_worker_is_rescheduled_and_results_equal_an_undisturbed_sweep(
    reference, cluster, tmp_path
):
    from distributed import Client

    path = write_sweep(tmp_path / "tiny.toml", TINY)
    sweep_dir = tmp_path / "tiny"
    box = {}

    def go():
        box["result"] = run_sweep(
            path,
            sweep_dir,
            scheduler=cluster.scheduler_address,
            model_factory=slow_far_field_model,
            quiet=True,
        )

    thread = threading.Thread(target=go)
    with Client(cluster) as client:
        pids = client.run(os.getpid)
        thread.start()
        victim, killed = _wait_for_a_running_point(sweep_dir, client)
        os.kill(pids[victim], signal.SIGKILL)
        thread.join(timeout=300)
    assert not thread.is_alive()
    assert [o.status for o in box["result"].outcomes] == ["done"] * 3
    # the killed run went on from its checkpoint on another (or the restarted) worker
    assert "resumed at step" in (sweep_dir / killed / LOG).read_text()
    assert_same_points(sweep_dir, reference.directory)


def test_point_whose_worker_dies_twice_ends_equal_to_an_undisturbed_sweep(
    reference, tmp_path, monkeypatch
):
    from distributed import LocalCluster

    deaths = tmp_path / "deaths"
    deaths.mkdir()
    monkeypatch.setenv(DEATHS, str(deaths))  # before the workers start: they inherit it
    path = write_sweep(tmp_path / "tiny.toml", TINY)
    sweep_dir = tmp_path / "tiny"
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        result = run_sweep(
            path,
            sweep_dir,
            scheduler=cluster.scheduler_address,
            model_factory=dying_model,
            quiet=True,
        )
    assert [o.status for o in result.outcomes] == ["done"] * 3
    assert len(list(deaths.iterdir())) == 3  # two deaths, then the attempt that finished
    log = (sweep_dir / f"phi{DYING_POINT:g}" / LOG).read_text()
    assert log.count("resumed at step") == 2 and "resumed at step 0 of" in log
    assert_same_points(sweep_dir, reference.directory)


def test_analyze_only_reanalyses_finished_points_and_runs_nothing(reference, tmp_path, capsys):
    import fcntl
    import shutil

    sweep_dir = tmp_path / "tiny"
    shutil.copytree(reference.directory, sweep_dir)
    (sweep_dir / "phi0.1" / "analysis" / "summary.json").unlink()  # an analysis to redo
    (sweep_dir / "phi0.5" / CHECKPOINT).unlink()  # no longer finished: must not be run
    before = point_files(sweep_dir)
    path = write_sweep(tmp_path / "tiny.toml", TINY)
    with open(sweep_dir / "configs" / "phi0.3.lock", "a") as held:  # phi0.3 "is being run"
        fcntl.flock(held, fcntl.LOCK_EX)
        assert main(["sweep", str(path), "--out", str(sweep_dir), "--analyze-only"]) == 0
    assert "3 points: 1 analysed, 2 not finished, 0 failed" in capsys.readouterr().out
    after = point_files(sweep_dir)
    changed = {k for k in after if after[k] != before.get(k)}
    assert changed and all(k.startswith("phi0.1/analysis/") for k in changed)  # nothing run
    summary = json.loads((sweep_dir / "phi0.1" / "analysis" / "summary.json").read_text())
    want = json.loads((reference.directory / "phi0.1" / "analysis" / "summary.json").read_text())
    assert summary == want  # the same analysis, redone


def test_longer_sweep_file_extends_its_finished_points(reference, cluster, tmp_path):
    """run.t_total raised (nothing else): every point goes on from its last step, as if it had
    been run to the new length from the start, and is analysed again over the longer run."""
    import shutil

    from dipsim.analysis.run import analysed_config
    from dipsim.rundir import execute

    sweep_dir = tmp_path / "tiny"
    shutil.copytree(reference.directory, sweep_dir)
    raw = {**TINY, "run": {**TINY["run"], "t_total": 5.0}}
    result = sweep_on(cluster, raw, sweep_dir, tmp_path / "longer.toml")
    assert [o.status for o in result.outcomes] == ["done"] * 3
    config = sweep_dir / "configs" / "phi0.3.toml"
    assert tomllib.loads(config.read_text())["run"]["t_total"] == 5.0
    direct = tmp_path / "direct"
    assert execute(config, direct, quiet=True, model_factory=far_field_model) == 0
    a, b = (read_trajectory(d / TRAJECTORY) for d in (sweep_dir / "phi0.3", direct))
    for field in ("step", "positions", "velocities", "min_separation", "steps_covered"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    np.testing.assert_array_equal(a.contacts.multiplicity, b.contacts.multiplicity)
    np.testing.assert_array_equal(a.contacts.classes, b.contacts.classes)
    summary = json.loads((sweep_dir / "phi0.3" / "analysis" / "summary.json").read_text())
    assert summary["provenance"]["run_config"]["run"]["t_total"] == 5.0
    assert summary["provenance"]["run"]["config"]["run"]["t_total"] == 4.0  # as it started
    assert analysed_config(summary).run.t_total == 5.0
    del summary["provenance"]["run_config"]  # a summary from before run_config was recorded
    assert analysed_config(summary).run.t_total == 4.0
    assert summary["provenance"]["analysis"]["steady_steps"] == 200  # (5 - 1) / 0.02
    assert "extending: run.t_total 4 -> 5 a/U0" in (sweep_dir / "phi0.3" / LOG).read_text()
    shorter = {**TINY, "run": {**TINY["run"], "t_total": 3.0}}
    with pytest.raises(InputError, match="holds another sweep"):
        run_sweep(write_sweep(tmp_path / "shorter.toml", shorter), sweep_dir, quiet=True)


def test_values_added_to_a_list_run_only_the_new_points(reference, cluster, tmp_path):
    import shutil

    sweep_dir = tmp_path / "tiny"
    shutil.copytree(reference.directory, sweep_dir)
    before = point_files(sweep_dir)
    raw = {**TINY, "sweep": {"volume_fraction": [*PHI, 0.2]}}
    result = sweep_on(cluster, raw, sweep_dir, tmp_path / "more.toml")
    assert [o.status for o in result.outcomes] == ["skipped"] * 3 + ["done"]
    assert point_files(sweep_dir) == before  # the old points untouched
    assert (sweep_dir / "phi0.2" / "analysis" / CURVES).is_file()
    fewer = {**TINY, "sweep": {"volume_fraction": PHI[:2]}}  # a value removed: refused
    with pytest.raises(InputError, match="holds another sweep"):
        run_sweep(write_sweep(tmp_path / "fewer.toml", fewer), sweep_dir, quiet=True)


def test_extend_runs_points_without_a_diffusive_window_on_and_a_rerun_does_nothing(
    reference, cluster, tmp_path
):
    """[extend]: no point of the tiny sweep has a diffusive window in 3 a/U0 (its MSD is
    ballistic), so each is extended to the doubled steady state 6 (t_total 7), then to the cap
    8, is bitwise the run to t_total 8, and a rerun finds nothing to do."""
    import shutil

    from dipsim.rundir import execute

    sweep_dir = tmp_path / "tiny"
    shutil.copytree(reference.directory, sweep_dir)
    raw, path = {**TINY, "extend": {"max_t_total": 8.0}}, tmp_path / "extend.toml"
    assert [o.status for o in sweep_on(cluster, raw, sweep_dir, path).outcomes] == ["done"] * 3
    for phi in PHI:
        run_dir = sweep_dir / f"phi{phi:g}"
        summary = json.loads((run_dir / "analysis" / "summary.json").read_text())
        assert not summary["diffusive_window"]["found"]
        assert summary["provenance"]["run_config"]["run"]["t_total"] == 8.0
        log = (run_dir / LOG).read_text()
        assert "run.t_total 4 -> 7 a/U0" in log and "run.t_total 7 -> 8 a/U0" in log
    sweep_config = sweep_dir / "configs" / "phi0.5.toml"
    assert tomllib.loads(sweep_config.read_text())["run"]["t_total"] == 4.0  # the sweep's own
    longer = tmp_path / "phi0.5_t8.toml"
    point = tomllib.loads(sweep_config.read_text())
    longer.write_text(tomli_w.dumps({**point, "run": {**point["run"], "t_total": 8.0}}))
    assert execute(longer, tmp_path / "direct", quiet=True, model_factory=far_field_model) == 0
    a, b = (read_trajectory(d / TRAJECTORY) for d in (sweep_dir / "phi0.5", tmp_path / "direct"))
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.contacts.multiplicity, b.contacts.multiplicity)
    np.testing.assert_array_equal(a.contacts.classes, b.contacts.classes)
    before = point_files(sweep_dir)
    assert sweep_on(cluster, raw, sweep_dir, path).count("skipped") == 3
    assert point_files(sweep_dir) == before
    # the extended points stay readable and are analysed again under the same [extend]
    assert run_sweep(path, sweep_dir, quiet=True, analyze_only=True).count("done") == 3


def test_damaged_checkpoint_fails_its_point_and_the_others_go_on(reference, tmp_path, capsys):
    import shutil

    sweep_dir = tmp_path / "tiny"
    shutil.copytree(reference.directory, sweep_dir)
    (sweep_dir / "phi0.3" / CHECKPOINT).write_bytes(b"")  # an empty file, as a full disk leaves
    (sweep_dir / "phi0.1" / "analysis" / CURVES).unlink()  # this point has work left
    path = write_sweep(tmp_path / "tiny.toml", TINY)
    result = run_sweep(path, sweep_dir, workers=1, model_factory=far_field_model, quiet=True)
    assert [o.status for o in result.outcomes] == ["done", "failed", "skipped"]
    assert "phi0.3/checkpoint.npz: unreadable checkpoint" in result.outcomes[1].error
    # advice that works for a sweep (it has no --force)
    assert result.outcomes[1].error.endswith(
        f"move {sweep_dir / 'phi0.3'} away to run the point again"
    )
    assert "sweep point phi0.3 failed" in capsys.readouterr().err
    assert (sweep_dir / "phi0.1" / "analysis" / CURVES).is_file()


def test_missing_checkpoint_fails_its_point_and_deletes_nothing(reference, tmp_path):
    import shutil

    sweep_dir = tmp_path / "tiny"
    shutil.copytree(reference.directory, sweep_dir)
    (sweep_dir / "phi0.3" / CHECKPOINT).unlink()
    before = point_files(sweep_dir)
    path = write_sweep(tmp_path / "tiny.toml", TINY)
    result = run_sweep(path, sweep_dir, workers=1, model_factory=far_field_model, quiet=True)
    assert [o.status for o in result.outcomes] == ["skipped", "failed", "skipped"]
    assert "phi0.3/checkpoint.npz: missing, so the run cannot resume" in result.outcomes[1].error
    assert "move" in result.outcomes[1].error and "--force" not in result.outcomes[1].error
    assert point_files(sweep_dir) == before


def test_points_a_concurrent_sweep_finished_are_not_counted_as_run(cluster, tmp_path):
    """Two sweeps of one directory at once: each point is run by one of them; the other waits
    on its lock and counts it as already done."""
    path = write_sweep(tmp_path / "tiny.toml", TINY)
    sweep_dir = tmp_path / "tiny"

    def sweep():
        return run_sweep(
            path,
            sweep_dir,
            scheduler=cluster.scheduler_address,
            model_factory=slow_far_field_model,
            quiet=True,
        )

    results, errors = [], []

    def first_sweep():
        try:
            results.append(sweep())
        except Exception as err:  # a thread's exception is otherwise lost: show it below
            errors.append(err)

    first = threading.Thread(target=first_sweep)
    first.start()
    while not list(sweep_dir.glob(f"phi*/{CHECKPOINT}")):  # the first sweep is running
        time.sleep(0.05)
    results.append(sweep())
    first.join()
    assert not errors and len(results) == 2, errors
    assert all(o.status in ("done", "skipped") for r in results for o in r.outcomes)
    assert sum(r.count("done") for r in results) == len(PHI)


def test_failed_point_is_reported_and_the_others_finish(cluster, tmp_path, monkeypatch, capsys):
    path = write_sweep(tmp_path / "tiny.toml", TINY)
    sweep_dir = tmp_path / "tiny"
    monkeypatch.setattr(
        dipsim.commands.sweep,
        "run_sweep",
        functools.partial(run_sweep, model_factory=failing_model),
    )
    argv = ["sweep", str(path), "--out", str(sweep_dir), "--scheduler", cluster.scheduler_address]
    assert main([*argv, "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "phi0.5 failed: RuntimeError: stand-in failure at phi = 0.5" in err
    status = {p["name"]: p for p in json.loads((sweep_dir / STATUS_FILE).read_text())["points"]}
    assert [status[n]["status"] for n in ("phi0.1", "phi0.3", "phi0.5")] == [
        "done",
        "done",
        "failed",
    ]
    assert "failing_model" in status["phi0.5"]["traceback"]
    for name in ("phi0.1", "phi0.3"):
        assert (sweep_dir / name / "analysis" / CURVES).is_file()
    # the report leaves the failed point out and says why
    text = build_report(sweep_dir).read_text()
    assert "`phi0.5`: RuntimeError: stand-in failure" in text


BAD = [
    ({"sweep": None}, "sweep: required table"),
    ({"sweep": {"volume_fraction": PHI, "temperature": [1]}}, "sweep.temperature: unknown key"),
    ({"sweep": {"seed": [1]}}, "sweep.volume_fraction: required"),
    ({"sweep": {"volume_fraction": []}}, "sweep.volume_fraction: expected a non-empty list"),
    ({"sweep": {"volume_fraction": 0.1}}, "sweep.volume_fraction: expected a non-empty list"),
    ({"sweep": {"volume_fraction": [0.1, "a"]}}, "sweep.volume_fraction: expected float"),
    ({"sweep": {"volume_fraction": [0.1, 0.1]}}, "sweep.volume_fraction: values must be distinct"),
    ({"sweep": {"volume_fraction": PHI, "seed": [1.5]}}, "sweep.seed: expected int"),
    (
        {"sweep": {"volume_fraction": PHI, "n_particles": [200], "box_length": [20.0]}},
        "sweep: give n_particles or box_length",
    ),
    ({"sweep": {"volume_fraction": PHI, "n_particles": [200]}}, "system.n_particles: swept"),
    (
        {"sweep": {"volume_fraction": PHI, "box_length": [20.0]}},
        "system.n_particles: cannot be combined with sweep.box_length",
    ),
    ({"sweep": {"volume_fraction": [0.1, 0.7]}}, "sweep point phi0.7: system.volume_fraction"),
    ({"system": {"n_particles": 160, "seed": 3, "colour": 1}}, "system.colour: unknown key"),
    ({"runs": {}}, "runs: unknown table"),
    ({"analysis": {"window": [1, 2]}}, "analysis.window: unknown key"),
    ({"analysis": {"msd_max_lag_fraction": 1.5}}, "analysis.msd_max_lag_fraction: max_lag_"),
    # values the analysis refuses are refused before any simulation runs
    (
        {"analysis": {"msd_max_lag_fraction": 0.7}},
        "analysis.msd_max_lag_fraction: max_lag_fraction = 0.7: must lie in (0, 0.5]",
    ),
    ({"analysis": {"msd_window": [3, 2]}}, "analysis.msd_window: window = "),
    ({"analysis": {"msd_window": [0, 1]}}, "analysis.msd_window: window = (0.0, 1.0)"),
    ({"analysis": {"msd_window": [1]}}, "analysis.msd_window: expected [t_start, t_end]"),
    ({"extend": {"max_t_total": 4.0}}, "extend.max_t_total: must be > run.t_total = 4, got 4"),
    ({"extend": {"until": 5}}, "extend.until: unknown key; allowed: max_t_total"),
    ({"extend": {}}, "extend.max_t_total: required key is missing"),
    ({"extend": 8.0}, "extend: must be a table"),
]


@pytest.mark.parametrize(("change", "message"), BAD, ids=[m for _, m in BAD])
def test_bad_sweep_file_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, change, message):
    raw = {**TINY, **change}
    raw = {k: v for k, v in raw.items() if v is not None}
    path = write_sweep(tmp_path / "bad.toml", raw)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert not (tmp_path / "out").exists()


def test_another_sweep_into_an_existing_sweep_directory_is_refused(reference, tmp_path, capsys):
    import shutil

    sweep_dir = tmp_path / "tiny"
    shutil.copytree(reference.directory, sweep_dir)
    before = {p: p.read_bytes() for p in (sweep_dir / SWEEP_FILE, sweep_dir / STATUS_FILE)}
    other = write_sweep(
        tmp_path / "other.toml", {**TINY, "analysis": {"msd_max_lag_fraction": 0.2}}
    )
    assert main(["sweep", str(other), "--out", str(sweep_dir)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds another sweep" in err
    assert {p: p.read_bytes() for p in before} == before
    same = write_sweep(tmp_path / "same.toml", TINY)  # the same sweep again: nothing to do
    assert run_sweep(same, sweep_dir, quiet=True).count("skipped") == 3


def test_bad_options_and_directories_exit_2_and_touch_nothing(tmp_path, capsys):
    path = write_sweep(tmp_path / "tiny.toml", TINY)
    (tmp_path / "not_toml.toml").write_text("[sweep\n")
    used = tmp_path / "used"
    used.mkdir()
    (used / "notes.txt").write_text("mine")
    other = tmp_path / "other"
    (other / "phi0.3").mkdir(parents=True)
    (other / SWEEP_FILE).write_text(load_sweep(path).to_toml())  # this sweep, a point changed
    changed = load_sweep(path).points[1].config.to_dict()
    changed["run"]["dt"] = 0.01
    (other / "phi0.3" / "config.toml").write_text(tomli_w.dumps(changed))
    fresh = ["--out", str(tmp_path / "fresh")]
    cases = [
        ([*fresh, "--workers", "0"], "--workers: must be >= 1"),
        ([*fresh, "--threads", "0"], "--threads: must be a positive integer"),
        ([*fresh, "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "--workers: sizes"),
        ([*fresh, "--scheduler", str(tmp_path / "s.json")], "scheduler file"),
        (["--out", str(used)], "is not empty and holds no sweep.toml"),
        (["--out", str(other)], "sweep point phi0.3: --out:"),
    ]
    for extra, message in cases:
        assert main(["sweep", str(path), *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err, err
    assert main(["sweep", str(tmp_path / "not_toml.toml")]) == 2
    assert "not valid TOML" in capsys.readouterr().err
    assert main(["sweep", str(tmp_path / "missing.toml")]) == 2
    assert "cannot read" in capsys.readouterr().err
    assert not (tmp_path / "fresh").exists()
    assert sorted(p.name for p in used.iterdir()) == ["notes.txt"]
    assert sorted(p.name for p in other.iterdir()) == ["phi0.3", SWEEP_FILE]
    assert (other / SWEEP_FILE).read_text() == load_sweep(path).to_toml()


def test_threads_reach_every_point(reference, tmp_path):
    """--threads N: each point's model gets N far-field threads (the stand-in refuses any other
    count), its trajectory and analysis as with one thread (the local cluster's size:
    test_sweep_cluster.py)."""
    path = write_sweep(tmp_path / "tiny.toml", TINY)
    result = run_sweep(path, tmp_path / "tiny", model_factory=two_thread_model, threads=2)
    assert [o.status for o in result.outcomes] == ["done"] * 3, result.outcomes
    assert_same_points(result.directory, reference.directory)


@pytest.mark.validate
def test_quick_example_sweep_and_report(tmp_path):
    """examples/quick.toml with the production model (the lead records the numbers)."""
    t0 = time.monotonic()
    result = run_sweep(REPO / "examples" / "quick.toml", tmp_path / "quick")
    wall = time.monotonic() - t0
    assert [o.status for o in result.outcomes] == ["done"] * len(result.outcomes)
    report = build_report(result.directory)
    print(f"quick sweep: {wall:.0f} s wall; report {report}")
    print(report.read_text())
    pair_figure = hasattr(dipsim, "radial_velocity")
    for name in FIGURES:
        assert (report.parent / name).is_file() == (pair_figure or "fig10a" not in name), name
    assert (report.parent / REPORT_FILE).is_file()
