"""dipsim.sweep.file: the points of a sweep file, what can be swept, the shipped sweep files."""

import tomllib

import pytest

from dipsim.config import parse_config
from dipsim.errors import InputError
from dipsim.layout import SWEEP_FILE
from dipsim.sweep.file import load_sweep, parse_sweep
from test_sweep import REPO, write_sweep


def test_points_are_the_product_of_the_swept_lists(tmp_path):
    gsd_like = tmp_path / "start.gsd"
    gsd_like.write_bytes(b"")  # only its existence is checked when the config is resolved
    raw = {
        "sweep": {"seed": [1, 2], "volume_fraction": [0.1, 0.25], "n_particles": [200, 400]},
        "system": {"initial": "start.gsd"},
        "run": {"t_total": 10.0, "t_discard": 2.0},
        "analysis": {"msd_max_lag_fraction": 0.2, "msd_window": [1, 4]},
    }
    sweep = parse_sweep(raw, base_dir=tmp_path)
    assert len(sweep.points) == 8
    assert sweep.points[0].name == "phi0.1_N200_seed1"
    assert sweep.points[-1].name == "phi0.25_N400_seed2"
    for p in sweep.points:
        s = p.config.system
        assert (s.volume_fraction, s.n_particles, s.seed) == (
            p.values["volume_fraction"],
            p.values["n_particles"],
            p.values["seed"],
        )
        assert s.initial == str(gsd_like.resolve())
        # each point is exactly what dipsim run makes of the base with the swept values
        point_raw = {k: dict(v) for k, v in raw.items() if k not in ("sweep", "analysis")}
        point_raw["system"].update(p.values)
        assert p.config == parse_config(point_raw, base_dir=tmp_path)
    params = sweep.analysis_parameters
    assert params.msd_max_lag_fraction == 0.2 and params.msd_window == (1.0, 4.0)
    assert sweep.size_key == "n_particles"
    # the stored sweep resolves to the same points from anywhere (initial made absolute)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    again = load_sweep(write_sweep(elsewhere / SWEEP_FILE, tomllib.loads(sweep.to_toml())))
    assert again.points == sweep.points


def test_run_and_physics_keys_can_be_swept_and_make_series():
    from dipsim.report import PointResult, group

    raw = {
        "sweep": {"volume_fraction": [0.1, 0.3], "dt": [0.01, 0.02], "contact_distance": [2.001]},
        "system": {"box_length": 20.0, "seed": 1},
        "run": {"t_total": 10.0, "t_discard": 2.0},
    }
    sweep = parse_sweep(raw)
    assert [p.name for p in sweep.points] == [
        "phi0.1_dt0.01_dc2.001",
        "phi0.1_dt0.02_dc2.001",
        "phi0.3_dt0.01_dc2.001",
        "phi0.3_dt0.02_dc2.001",
    ]
    for p in sweep.points:
        assert p.config.run.dt == p.values["dt"] and p.config.run.t_total == 10.0
        assert p.config.physics.contact_distance == 2.001
    series = group(sweep, [PointResult(p, None, {}, {}) for p in sweep.points])
    assert list(series) == [
        "dt = 0.02, contact_distance = 2.001",
        "dt = 0.01, contact_distance = 2.001",
    ]
    for groups in series.values():
        assert [g.results[0].point.values["volume_fraction"] for g in groups] == [0.1, 0.3]
    with pytest.raises(InputError, match=r"^run.dt: swept in \[sweep\]"):
        parse_sweep({**raw, "run": {"dt": 0.01}})


def test_far_field_tolerance_can_be_swept():
    """physics.tolerance is a swept key (the tolerance study): each point runs at its own."""
    raw = {
        "sweep": {"volume_fraction": [0.1], "tolerance": [1e-6, 1e-3]},
        "system": {"box_length": 20.0, "seed": 1},
        "run": {"t_total": 10.0, "t_discard": 2.0},
    }
    sweep = parse_sweep(raw)
    assert [p.name for p in sweep.points] == ["phi0.1_tol1e-06", "phi0.1_tol0.001"]
    assert [p.config.physics.tolerance for p in sweep.points] == [1e-6, 1e-3]
    assert sweep.series_keys == ("tolerance",)
    with pytest.raises(InputError, match=r"^physics.tolerance: swept in \[sweep\]"):
        parse_sweep({**raw, "physics": {"tolerance": 1e-5}})


def test_every_example_file_is_valid():
    """Each file in examples/ parses: a sweep file (it has [sweep]) or a run configuration."""
    import tomllib

    from dipsim.config import load_config

    files = sorted((REPO / "examples").glob("*.toml"))
    assert len(files) >= 10
    for path in files:
        if "sweep" in tomllib.loads(path.read_text()):
            assert load_sweep(path).points, path
        else:
            assert load_config(path).system.n_particles > 0, path


def test_shipped_sweeps_resolve():
    paper = load_sweep(REPO / "examples" / "paper.toml")
    phi = [p.config.system.volume_fraction for p in paper.points]
    assert min(phi) == 0.025 and max(phi) == 0.59 and len(phi) >= 12
    timestep = load_sweep(REPO / "examples" / "timestep.toml")
    assert len(timestep.points) == 12 and timestep.series_keys == ("dt",)
    quick = load_sweep(REPO / "examples" / "quick.toml")
    for sweep in (paper, quick):
        for p in sweep.points:
            c = p.config
            assert c.output.every * c.run.dt <= 0.1 + 1e-12  # frames resolve the ballistic MSD
            assert c.system.n_particles >= 160  # occupancy cells up to <N> = 20 (N/8)
            assert c.run.t_total - c.run.t_discard >= 100.0
