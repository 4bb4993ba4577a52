"""dipsim.run and dipsim.analyze: what `dipsim run` and `dipsim analyze` make, from Python."""

import json
import subprocess
import sys

import numpy as np
import pytest
import tomli_w

import dipsim
from dipsim.cli import main
from dipsim.config import parse_config
from dipsim.errors import InputError
from dipsim.layout import ANALYSIS_DIR, CURVES_FILE, SUMMARY_FILE, TRAJECTORY
from dipsim.trajectory import read_trajectory

RAW = {
    "system": {"n_particles": 40, "volume_fraction": 0.2, "seed": 3},
    "run": {"dt": 0.02, "t_total": 1.0, "t_discard": 0.2},
    "output": {"every": 2},
}


def test_import_dipsim_gives_the_entry_points():
    """The bare `python -c "import dipsim; dipsim.run"` of the issue."""
    code = "import dipsim; dipsim.run; dipsim.analyze; dipsim.VelocityModel"
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    """RAW run and analysed through the command line."""
    tmp = tmp_path_factory.mktemp("cli")
    (tmp / "c.toml").write_text(tomli_w.dumps(RAW))
    assert main(["run", str(tmp / "c.toml"), "--out", str(tmp / "run"), "--quiet"]) == 0
    assert main(["analyze", str(tmp / "run"), "--no-figures"]) == 0
    return tmp


@pytest.mark.parametrize("form", ["path", "dict", "RunConfig"])
def test_run_and_analyze_make_what_the_commands_make(cli_run, tmp_path, form):
    """Each form of the configuration gives the command's trajectory (bitwise) and summary."""
    config = {"path": cli_run / "c.toml", "dict": RAW, "RunConfig": parse_config(RAW)}[form]
    out = dipsim.run(config, tmp_path / "run", quiet=True, nthreads=2)
    assert out == tmp_path / "run"
    mine, theirs = (read_trajectory(d / "run" / TRAJECTORY) for d in (tmp_path, cli_run))
    np.testing.assert_array_equal(mine.positions, theirs.positions)
    summary = dipsim.analyze(out, figures=False)
    written = json.loads((out / ANALYSIS_DIR / SUMMARY_FILE).read_text())
    assert summary == written
    assert written == json.loads((cli_run / "run" / ANALYSIS_DIR / SUMMARY_FILE).read_text())
    assert (out / ANALYSIS_DIR / CURVES_FILE).is_file()


def test_run_refuses_a_config_of_another_type(tmp_path):
    with pytest.raises(InputError, match="^config: a TOML path, a dict or a RunConfig"):
        dipsim.run(42, tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_velocity_model_is_exported_beside_the_velocities_function():
    """dipsim.velocities is the function (docs/model.md §8); the class it hides is
    dipsim.VelocityModel, the same one `from dipsim.velocities import VelocityModel` gives."""
    from dipsim.velocities import VelocityModel

    assert dipsim.VelocityModel is VelocityModel
    x = np.array([[1.0, 1.0, 1.0], [4.0, 1.0, 1.0]])
    with dipsim.VelocityModel(2, 12.0) as model:
        np.testing.assert_array_equal(model.evaluate(x), dipsim.velocities(x, 12.0))
