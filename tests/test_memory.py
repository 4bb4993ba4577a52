"""The memory estimate: refusals are one line (available memory monkeypatched, nothing
allocated), and the estimate against the peak resident size of small real runs."""

import subprocess
import sys
import textwrap

import pytest
import tomli_w

import dipsim.memory
from dipsim.cli import main
from dipsim.config import parse_config
from dipsim.memory import analysis_bytes, check_memory, run_bytes


def config(n, phi=0.3, t_total=0.2, every=5):
    return {
        "system": {"n_particles": n, "volume_fraction": phi, "seed": 1},
        "run": {"dt": 0.01, "t_total": t_total, "t_discard": 0.0},
        "output": {"every": every},
    }


@pytest.mark.parametrize(
    ("raw", "available"),
    [
        (config(20_000_000), 23.6e9),  # the run the kernel killed at 23.6 GB
        (config(1_000_000_000), 1e12),  # an ArrayMemoryError traceback before
        (config(20_000, t_total=1e5, every=1), 64e9),  # fits to run; its analysis does not
    ],
)
def test_a_run_that_cannot_fit_is_one_line_and_writes_nothing(
    raw, available, tmp_path, monkeypatch, capsys
):
    monkeypatch.setattr(dipsim.memory, "available_bytes", lambda: int(available))
    (tmp_path / "c.toml").write_text(tomli_w.dumps(raw))
    assert main(["run", str(tmp_path / "c.toml"), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("dipsim run: error: system.n_particles = ")
    assert "GB are available" in err
    assert not (tmp_path / "r").exists()


def test_the_analysis_estimate_is_the_one_that_can_decide(monkeypatch):
    c = parse_config(config(20_000, t_total=1e5, every=1))
    assert analysis_bytes(c) > run_bytes(c)  # so the third row above is the analysis's
    monkeypatch.setattr(dipsim.memory, "available_bytes", lambda: 10**15)
    check_memory(c)  # fits: no error


# Peak RSS of a process that ran the configuration, minus that of a process that ran its
# baseline (a quarter of the spheres at the same density for the run, so the same kernels; a
# tiny analysis), each in a fresh interpreter: whatever numba compiles or loads costs both the
# same, so the difference is the arrays (a high-water mark inside one process would hide a
# smaller second run behind the first's compilation). Held against the estimate's difference:
# within [0.8, 2] times what was used (the estimate adds phases that peak one after another:
# 1.1x here, 1.3-1.6x over a 100-sphere baseline at N = 4000..30000, phi 0.1..0.45; 0.8 leaves
# room for the allocator's spread between runs).
LOW, HIGH = 0.8, 2.0
MEASURE = """
import json, sys
from pathlib import Path
from dipsim.config import parse_config
from dipsim.memory import analysis_bytes, run_bytes
from dipsim.rundir import execute_config

def peak():  # VmHWM: this image's own high-water mark (ru_maxrss keeps the forking pytest's)
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024

tmp, raw, which = Path(sys.argv[1]), json.loads(sys.argv[2]), sys.argv[3]
small = {**raw, "system": {**raw["system"], "n_particles": 100}}
# the run's baseline: a quarter of its spheres, the same density, so the same kernels
warm = {**raw, "system": {**raw["system"], "n_particles": raw["system"]["n_particles"] // 4}}
{body}
"""
RUN = """
c = parse_config(warm if which == "baseline" else raw)
execute_config(c, tmp / which, quiet=True)
print(peak(), run_bytes(c))
"""
ANALYSIS = """
from dipsim.analysis.run import run_analysis
from dipsim.analysis.synthetic import ou_frames
from dipsim.trajectory import TrajectoryWriter

def write(path, c):
    path.mkdir()
    L, frames = c.system.box_length, c.run.n_steps // c.output.every + 1
    meta = {"seed": 1, "config": c.to_dict(), "t_discard": c.run.t_discard}
    with TrajectoryWriter(path / "trajectory.gsd", L, metadata=meta) as w:
        for f in ou_frames(c.system.n_particles, frames, L, every=c.output.every, dt=c.run.dt,
                           sigma=(1.0, 1.0, 0.5), tau=0.2, contact_rate=2.0, seed=2):
            w.append(f)

c = parse_config(small if which == "baseline" else raw)
write(tmp / which, c)
run_analysis(tmp / which, figures=False)
print(peak(), analysis_bytes(c))
"""


@pytest.mark.parametrize(
    ("body", "raw"),
    [
        (RUN, config(8000, phi=0.1, t_total=0.02, every=1)),
        (
            ANALYSIS,
            {
                **config(1000, phi=0.1, t_total=50.0, every=5),
                "run": {"dt": 0.01, "t_total": 50.0, "t_discard": 2.0},
            },
        ),
    ],
    ids=["run", "analysis"],
)
def test_the_estimate_bounds_the_measured_peak_within_a_factor(body, raw, tmp_path):
    import json

    script = textwrap.dedent(MEASURE).replace("{body}", textwrap.dedent(body))

    def measure(which):
        (where := tmp_path / f"{which}{len(list(tmp_path.iterdir()))}").mkdir()
        out = subprocess.run(
            [sys.executable, "-c", script, str(where), json.dumps(raw), which],
            capture_output=True,
            text=True,
            timeout=600,
            check=True,
        )
        return map(float, out.stdout.split()[-2:])

    measure("baseline")  # fills numba's cache, if it is cold, so that both read it
    (base, base_estimate), (peak, estimate) = measure("baseline"), measure("run")
    used, estimated = peak - base, estimate - base_estimate
    assert LOW * used <= estimated <= HIGH * used, (used, estimated)
