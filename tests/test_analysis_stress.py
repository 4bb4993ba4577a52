"""Stress statistics: known means and errors of synthetic tensor series; a real run's contact
stress in its summary (repulsive contacts: a positive particle pressure), recomputed from the
trajectory's push moments; older trajectories give empty entries."""

import math
from pathlib import Path

import numpy as np
import pytest

from dipsim.analysis.stress import StressStatistics
from dipsim.analysis.summary import summarize
from dipsim.api import run
from dipsim.errors import InputError
from dipsim.records import FrameData
from dipsim.trajectory import TrajectoryWriter, read_trajectory

DATA = Path(__file__).parent / "data"


def test_means_and_errors_of_independent_tensors(rng):
    n = 4096
    mean = np.array([[1.0, 0.2, -0.1], [0.2, 2.0, 0.3], [-0.1, 0.3, -3.0]])
    noise = rng.normal(size=(n, 3, 3))
    series = mean + 0.5 * (noise + noise.transpose(0, 2, 1)) / math.sqrt(2)  # symmetric
    st = StressStatistics().compute(series)
    # independent samples: the error is std / sqrt(n) within its own uncertainty (~4 %, 3x)
    np.testing.assert_allclose(st.mean, mean, atol=5 * 1.0 / math.sqrt(n))
    diagonal_std = np.std(series[:, 0, 0])
    assert st.error[0, 0] == pytest.approx(diagonal_std / math.sqrt(n), rel=0.15)
    assert st.normal_stress_difference == pytest.approx(-3.0 - 1.5, abs=5 / math.sqrt(n))
    assert st.pressure == pytest.approx(0.0, abs=5 / math.sqrt(n))
    assert st.blocks["Pi"].mean == st.pressure


def test_a_series_of_the_wrong_shape_is_one_line():
    with pytest.raises(InputError, match="need"):
        StressStatistics().compute(np.zeros((5, 3)))


def test_a_run_summarizes_its_contact_stress(tmp_path):
    config = {
        "system": {"n_particles": 64, "volume_fraction": 0.4, "seed": 3},
        "run": {"dt": 0.01, "t_total": 2.0, "t_discard": 0.5},
        "output": {"every": 2},
    }
    out = run(config, tmp_path / "run", quiet=True)
    traj = read_trajectory(out / "trajectory.gsd")
    summary, _ = summarize(traj)
    contact = summary["stress"]["contact"]
    # recomputed from the raw push moments: -(6 pi / (V dt)) per step, frames after t_discard
    steady = traj.time > 0.5 + 1e-9
    moments = traj.contact_moment[steady].sum(axis=0) / traj.steps_covered[steady].sum()
    pressure = 6 * math.pi / (traj.box_length**3 * 0.01) * np.trace(moments) / 3
    assert contact["pressure"]["value"] == pytest.approx(pressure, rel=1e-12)
    assert contact["pressure"]["value"] > 0 and contact["pressure"]["units"] == "eps E0^2"
    for name in ("xx", "yy", "zz"):
        assert contact[name]["value"] < 0  # repulsive contacts compress
    assert summary["blocking_converged"]["stress_contact_Pi"] in (True, False)


def test_older_trajectories_have_no_stress():
    summary, _ = summarize(read_trajectory(DATA / "schema2_synthetic.gsd"))
    assert summary["stress"]["contact"]["pressure"]["value"] is None
    assert summary["stress"]["icep_moment"]["pressure"]["value"] is None  # no moments
    assert summary["stress"]["total"]["pressure"]["value"] is None


def test_a_dilute_run_gives_the_lone_spheres_stress(tmp_path):
    """27 spheres on a cubic lattice 30a apart (phi = 1.6e-4): the summary's ICEP moments are
    n S0 = 9 pi n (ee - I/3) (docs/model.md §3.4) up to the partners' corrections, O(phi) with
    lattice-sum coefficients of order one (tolerance 10 phi), the DEP parts ~0 (r^-6 moments),
    and the total is the moments' sum (no contacts)."""
    L = 90.0
    g = (np.arange(3) + 0.5) * L / 3
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    start = tmp_path / "lattice.gsd"
    with TrajectoryWriter(start, L) as w:
        w.append(FrameData(step=0, time=0.0, positions=x, velocities=0 * x, min_separation=30.0))
    config = {
        "system": {
            "box_length": L,
            "volume_fraction": 27 * 4 * math.pi / 3 / L**3,
            "seed": 1,
            "initial": str(start),
        },
        "run": {"dt": 0.01, "t_total": 1.0, "t_discard": 0.0},
        "output": {"every": 2, "stress_every": 1},
    }
    out = run(config, tmp_path / "run", quiet=True)
    summary, _ = summarize(read_trajectory(out / "trajectory.gsd"))
    stress = summary["stress"]
    n = 27 / L**3
    s0, phi = 9 * math.pi * n, 4 * math.pi / 3 * n
    icep = stress["icep_moment"]
    assert icep["zz"]["value"] == pytest.approx(2 * s0 / 3, rel=10 * phi)
    assert icep["xx"]["value"] == pytest.approx(-s0 / 3, rel=10 * phi)
    assert icep["normal_stress_difference"]["value"] == pytest.approx(s0, rel=10 * phi)
    assert abs(icep["pressure"]["value"]) < 10 * phi * s0
    for name in ("dep_moment", "dep_virial", "contact"):
        assert abs(stress[name]["zz"]["value"]) < 10 * phi * s0, name
    assert stress["total"]["zz"]["value"] == pytest.approx(icep["zz"]["value"], rel=10 * phi)


def test_a_run_without_stress_evaluations_has_only_the_contacts(tmp_path):
    config = {
        "system": {"n_particles": 64, "volume_fraction": 0.3, "seed": 3},
        "run": {"dt": 0.01, "t_total": 0.5, "t_discard": 0.1},
        "output": {"every": 2, "stress_every": 0},
    }
    out = run(config, tmp_path / "run", quiet=True)
    traj = read_trajectory(out / "trajectory.gsd")
    assert np.isnan(traj.particle_stress).all()
    summary, _ = summarize(traj)
    assert summary["stress"]["icep_moment"]["pressure"]["value"] is None
    assert summary["stress"]["contact"]["pressure"]["value"] is not None
