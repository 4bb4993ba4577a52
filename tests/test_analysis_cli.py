"""`dipsim analyze RUN_DIR` end to end on a synthetic run written with TrajectoryWriter."""

import json

import numpy as np
import pytest

from dipsim.analysis import curve_arrays, run_analysis
from dipsim.analysis.contacts import DEFINITIONS
from dipsim.analysis.registry import STRESS_CONTRIBUTIONS
from dipsim.analysis.summary import AnalysisParameters, summarize
from dipsim.analysis.synthetic import ou_frames
from dipsim.cli import main
from dipsim.contact_log import ContactLog
from dipsim.errors import EXIT_USAGE, InputError
from dipsim.records import Trajectory
from dipsim.schema import CURVES_VERSION, SUMMARY_VERSION, VERSION_KEY
from dipsim.trajectory import TrajectoryWriter, read_trajectory

L = 10.0
KEYS = (
    "D_xx",
    "D_yy",
    "D_zz",
    "velocity_std_x",
    "velocity_std_y",
    "velocity_std_z",
    "min_separation",
    "contacts_per_particle",
    "repulsive_fraction",
    "occupancy_exponent",
    "sigma_N_5",
    "sigma_N_10",
    "sigma_N_15",
    "sigma_N_20",
)
FIGURES = (
    "msd.png",
    "pair_distribution.png",
    "occupancy.png",
    "number_fluctuations.png",
    "contact_angles.png",
)
# analysis/curves.npz: the keys documented in dipsim.analysis.curves and read by dipsim.report
CURVE_KEYS = {
    "msd_lag_time",
    "msd",
    "msd_window",
    "msd_window_found",
    "pair_r_edges",
    "pair_z_edges",
    "pair_p",
    "pair_p_error",
    "occupancy_mean_counts",
    "occupancy_distributions",
    "occupancy_sigma",
    "occupancy_sigma_error",
    "contact_angle_edges",
    "contact_angle_per_step",
    "contact_angle_onset",
    "contact_angle_shell",
    "contact_angle_approach",
    "snapshot_positions",
    "snapshot_speed",
    "snapshot_time",
    "stress_mean",
    "stress_error",
    "snapshot_frame",
    "snapshot_box_length",
}
SIGMA = (1.0, 1.0, 0.5)
TAU = 0.2


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    path = tmp_path_factory.mktemp("run")
    meta = {"seed": 7, "config": {"system": {"seed": 7}}, "t_discard": 2.0}
    with TrajectoryWriter(path / "trajectory.gsd", L, metadata=meta) as w:
        for frame in ou_frames(
            200, 1200, L, every=5, dt=0.01, sigma=SIGMA, tau=TAU, contact_rate=2.0, seed=11
        ):
            w.append(frame)
    return path


def test_analyze_writes_summary_and_figures(run_dir, capsys):
    assert main(["analyze", str(run_dir)]) == 0
    assert "D_xx" in capsys.readouterr().out
    summary = json.loads((run_dir / "analysis" / "summary.json").read_text())
    for key in KEYS:
        assert {"value", "error", "units"} <= set(summary[key]), key
        assert np.isfinite(summary[key]["value"]) and np.isfinite(summary[key]["error"]), key
    for name in FIGURES:
        assert (run_dir / "analysis" / name).stat().st_size > 1000
    assert all(isinstance(v, bool) for v in summary["blocking_converged"].values())
    assert summary["D_xx"]["diffusive_window"] is summary["diffusive_window"]["found"]
    assert summary["run_finished"] is None  # a trajectory without a run's checkpoint
    assert summary["diffusive_window"]["units"] == "a/U0"
    prov = summary["provenance"]
    assert prov["run"]["seed"] == 7 and prov["run"]["config"] == {"system": {"seed": 7}}
    assert prov["analysis"]["t_discard_used"] == 2.0 and "dipsim_version" in prov
    # the synthetic truth: OU velocities, D = sigma^2 tau (1 - 1/N)
    for a, name in enumerate("xyz"):
        D = SIGMA[a] ** 2 * TAU * (1 - 1 / 200)
        entry = summary[f"D_{name}{name}"]
        assert abs(entry["value"] - D) < 4 * entry["error"]
        for kind in ("velocity_std", "displacement_velocity_std"):  # the same in OU frames
            std = summary[f"{kind}_{name}"]
            assert abs(std["value"] - SIGMA[a]) < 4 * std["error"] + 0.02 * SIGMA[a], kind
    # random angles uniform on [0, pi/2]: repulsive with probability 1 - 2 Theta_c / pi
    f = summary["repulsive_fraction"]
    assert abs(f["value"] - 0.78) < 4 * f["error"]
    by = summary["contacts_by_definition"]
    assert set(by) == set(DEFINITIONS) and summary["contact_definition"] == "per_step"
    assert by["per_step"]["repulsive_fraction"] == f
    rate, per_step = (
        by["onset"]["onsets_per_particle_per_time"],
        by["onset"]["contacts_per_particle"],
    )
    assert rate["value"] == pytest.approx(per_step["value"] / 0.01, rel=1e-9)  # dt = 0.01
    assert rate["units"] == "new contacts per particle per a/U0"
    for definition in ("per_step", "onset"):  # onsets: the same random angles
        for q, entry in by[definition]["repulsive_fraction_by_theta_c"].items():
            assert abs(entry["value"] - (1 - 2 * float(q))) < 4 * entry["error"] + 1e-9, (q, entry)
    # approach: the synthetic pairs are random, so is their minimum-image separation when last
    # 4a apart: uniform in the cube [-L/2, L/2)^3 outside the ball R < 4 (not isotropic: the
    # cube's axes are shorter than its diagonals); the oracle samples that region directly
    approach = by["approach"]
    assert approach["count"] + approach["onsets_without_approach"] == by["onset"]["count"]
    dx = np.random.default_rng(3).uniform(-L / 2, L / 2, (2_000_000, 3))
    r = np.linalg.norm(dx, axis=1)
    theta = np.arccos(np.abs(dx[r >= 4.0, 2]) / r[r >= 4.0])
    for q, entry in approach["repulsive_fraction_by_theta_c"].items():
        want = np.mean(theta >= float(q) * np.pi)  # Monte Carlo error < 2e-4
        assert abs(entry["value"] - want) < 4 * entry["error"] + 1e-3, (q, entry, want)


def test_sign_fractions_follow_the_zero_angle_of_the_synthetic_contacts(run_dir):
    """f by the sign of U_r: the synthetic onsets have R uniform on [1.99, 2.005] and Theta
    uniform on [0, pi/2] (dipsim.analysis.synthetic), shell pairs of uniform positions have R
    with density 3 R^2 / r_s^3 and isotropic directions, approach pairs are uniform in the cube
    outside R = 4; each is repulsive above the zero angle Theta_0(R) of U_r (found by root
    finding; R < 2.001 as at 2.001), so f is an average of Theta_0 over the known law."""
    from scipy.optimize import brentq

    from dipsim.analysis.contacts import SIGN_DEFINITIONS
    from dipsim.pair.table import R_MIN, radial_velocity

    def theta0(R):
        u = lambda t: float(radial_velocity(max(R, R_MIN), t))  # noqa: E731
        return brentq(u, 0.0, 0.5 * np.pi, xtol=1e-12)

    assert main(["analyze", str(run_dir), "--no-figures"]) == 0
    by = json.loads((run_dir / "analysis" / "summary.json").read_text())["contacts_by_definition"]
    assert set(SIGN_DEFINITIONS) == {k for k in by if "repulsive_fraction_by_sign" in by[k]}
    mid = lambda a, b, n=200: a + (b - a) * (np.arange(n) + 0.5) / n  # noqa: E731 midpoint rule
    R = mid(2.001, 2.005)
    mean_theta0 = (11 * theta0(2.0) + 4 * np.mean([theta0(r) for r in R])) / 15
    r_s = by["shell"]["shell_distance"]
    R = mid(R_MIN, r_s)
    shell = (R_MIN / r_s) ** 3 * np.cos(theta0(2.0)) + np.mean(
        3 * R**2 / r_s**3 * np.cos([theta0(r) for r in R])
    ) * (r_s - R_MIN)
    # approach: brute force, each onset's pair walked back frame by frame to R >= 4 (a pair
    # inside 4a at the frame before its onset is found near R = 4, not uniform in the cube)
    traj = read_trajectory(run_dir / "trajectory.gsd")
    on = traj.contacts.onsets  # all of them: the synthetic contacts are stationary
    k = np.searchsorted(traj.step, on.step) - 1
    x = traj.positions.astype(np.float64)
    sep = np.full((len(k), 3), np.nan)
    todo = k >= 0
    while todo.any():
        d = x[k[todo], on.i[todo]] - x[k[todo], on.j[todo]]
        d -= L * np.round(d / L)
        done = np.linalg.norm(d, axis=1) >= 4.0
        sep[np.flatnonzero(todo)[done]] = d[done]
        k[todo] -= 1
        todo[np.flatnonzero(todo)[done]] = False
        todo &= k >= 0
    found = np.isfinite(sep[:, 0])
    r = np.linalg.norm(sep[found], axis=1)
    nodes = np.linspace(4.0, np.sqrt(3) * L / 2, 40)  # Theta_0 varies by 0.004 pi over them
    zero = np.interp(r, nodes, [theta0(x) for x in nodes])
    approach = np.mean(np.arccos(np.abs(sep[found, 2]) / r) >= zero)
    want = {"onset": 1 - 2 * mean_theta0 / np.pi, "shell": shell, "approach": approach}
    for definition, f in want.items():
        entry = by[definition]["repulsive_fraction_by_sign"]
        assert abs(entry["value"] - f) < 4 * entry["error"] + 2e-3, (definition, entry, f)
        assert entry["units"] == "1"
    # the Theta_c entries are unchanged beside them
    assert by["onset"]["repulsive_fraction_by_theta_c"]["0.11"]["value"] == pytest.approx(
        by["onset"]["repulsive_fraction"]["value"], rel=1e-12
    )


def test_ballistic_window_is_flagged(run_dir, capsys):
    # longest lag 0.001 x 58 a/U0 = 0.06 < tau = 0.2: the MSD is still ballistic there
    assert main(["analyze", str(run_dir), "--no-figures", "--max-lag-fraction", "0.001"]) == 0
    out = capsys.readouterr().out
    assert "warning: no diffusive regime found" in out
    summary = json.loads((run_dir / "analysis" / "summary.json").read_text())
    assert summary["diffusive_window"]["found"] is False
    for key in ("D_xx", "D_yy", "D_zz", "D_transverse"):  # each says it is not a diffusivity
        assert summary[key]["diffusive_window"] is False
    with np.load(run_dir / "analysis" / "curves.npz") as curves:
        assert not curves["msd_window_found"]


def test_unfinished_run_is_analysed_with_a_warning(tmp_path, capsys):
    from test_rundir import interrupted_run, write_config

    cfg = write_config(tmp_path / "c.toml")
    out = tmp_path / "run"
    interrupted_run(cfg, out, at=150)
    assert main(["analyze", str(out), "--no-figures"]) == 0
    assert "is unfinished" in capsys.readouterr().err
    assert json.loads((out / "analysis" / "summary.json").read_text())["run_finished"] is False


def test_rerun_gives_identical_summary(run_dir):
    assert main(["analyze", str(run_dir), "--no-figures"]) == 0
    first = (run_dir / "analysis" / "summary.json").read_bytes()
    assert main(["analyze", str(run_dir), "--no-figures"]) == 0
    assert (run_dir / "analysis" / "summary.json").read_bytes() == first


def test_analyze_writes_curves_with_the_documented_keys(run_dir):
    assert main(["analyze", str(run_dir), "--no-figures"]) == 0
    # oracle: summarize of the trajectory read independently of the command
    _, results = summarize(read_trajectory(run_dir / "trajectory.gsd"))
    expected = curve_arrays(results)
    with np.load(run_dir / "analysis" / "curves.npz") as c:
        assert set(c.files) == CURVE_KEYS | {VERSION_KEY}
        assert tuple(c[VERSION_KEY]) == CURVES_VERSION
        T = len(c["msd_lag_time"])
        assert c["msd"].shape == (T, 3) and c["msd_window"].shape == (2,)
        n_r, n_z = len(c["pair_r_edges"]) - 1, len(c["pair_z_edges"]) - 1
        assert c["pair_p"].shape == c["pair_p_error"].shape == (n_r, n_z)
        M = len(c["occupancy_mean_counts"])
        assert c["occupancy_distributions"].shape[0] == M
        assert c["occupancy_sigma"].shape == c["occupancy_sigma_error"].shape == (M,)
        assert (
            c["stress_mean"].shape == c["stress_error"].shape == (len(STRESS_CONTRIBUTIONS), 3, 3)
        )
        for key in CURVE_KEYS:  # deterministic analyses: the same numbers exactly
            assert np.array_equal(c[key], expected[key], equal_nan=True), key


def test_run_analysis_returns_what_it_writes(run_dir):
    summary, results = run_analysis(run_dir, figures=False)
    assert json.loads((run_dir / "analysis" / "summary.json").read_text()) == summary
    assert summary[VERSION_KEY] == list(SUMMARY_VERSION)
    assert {"msd", "pair_distribution", "occupancy"} <= set(results)


def test_bad_input_exits_2_and_keeps_results(run_dir, tmp_path, capsys):
    assert main(["analyze", str(tmp_path / "missing")]) == EXIT_USAGE
    assert main(["analyze", str(tmp_path)]) == EXIT_USAGE  # no trajectory.gsd
    (tmp_path / "trajectory.gsd").write_bytes(b"not a gsd file")
    assert main(["analyze", str(tmp_path)]) == EXIT_USAGE
    before = (run_dir / "analysis" / "summary.json").read_bytes()
    curves = (run_dir / "analysis" / "curves.npz").read_bytes()
    assert main(["analyze", str(run_dir), "--t-discard", "1e6"]) == EXIT_USAGE
    assert (run_dir / "analysis" / "summary.json").read_bytes() == before
    assert (run_dir / "analysis" / "curves.npz").read_bytes() == curves
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and all(line.startswith("dipsim analyze: error:") for line in err)


def test_summary_checks_steps_covered(run_dir):
    traj = read_trajectory(run_dir / "trajectory.gsd")
    broken = traj.__class__(**{**traj.__dict__, "steps_covered": traj.steps_covered * 0})
    with pytest.raises(InputError, match="steps_covered"):
        summarize(broken, AnalysisParameters(occupancy_max_frames=2))


def test_pair_extent_is_clipped_to_whole_bins_in_half_box():
    L = 9.93
    frames = list(ou_frames(100, 40, L, seed=1))
    traj = Trajectory(
        step=np.array([f.step for f in frames]),
        time=np.array([f.time for f in frames]),
        box_length=L,
        positions=np.array([f.positions for f in frames]),
        velocities=np.array([f.velocities for f in frames]),
        min_separation=np.zeros(len(frames)),
        ev_iterations=np.zeros(len(frames), np.int64),
        steps_covered=np.array([f.steps_covered for f in frames]),
        contacts=ContactLog(0, np.zeros(frames[-1].step, np.int64)),
        metadata={},
    )
    summary, results = summarize(traj, AnalysisParameters(occupancy_max_frames=2))
    assert results["pair_distribution"].r_edges[-1] == pytest.approx(4.9)
    assert summary["contacts_per_particle"]["value"] == 0.0


@pytest.mark.parametrize(
    ("option", "value", "words"),
    [
        ("--t-discard", "-5", "t_discard = -5: must be >= 0"),
        ("--slope-tolerance", "nan", "slope_tolerance = nan: must be positive and finite"),
        ("--slope-tolerance", "inf", "slope_tolerance = inf: must be positive and finite"),
    ],
)
def test_out_of_range_options_are_one_line_and_keep_results(run_dir, option, value, words, capsys):
    before = {p: p.read_bytes() for p in run_dir.rglob("*") if p.is_file()}
    assert main(["analyze", str(run_dir), option, value, "--no-figures"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"dipsim analyze: error: {words}" in err, err
    assert {p: p.read_bytes() for p in run_dir.rglob("*") if p.is_file()} == before


def test_a_config_that_is_not_utf8_is_one_line_and_writes_nothing(run_dir, tmp_path, capsys):
    (tmp_path / "trajectory.gsd").write_bytes((run_dir / "trajectory.gsd").read_bytes())
    (tmp_path / "config.toml").write_bytes("# résumé\n".encode("latin-1"))
    assert main(["analyze", str(tmp_path), "--no-figures"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error: config: config.toml is not UTF-8 text" in err
    assert not (tmp_path / "analysis").exists()
