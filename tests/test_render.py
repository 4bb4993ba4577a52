"""`dipsim render`: PNG snapshots and MP4 movies of a run (stand-in velocity model)."""

import shutil
import subprocess

import matplotlib.image
import matplotlib.pyplot as plt
import numpy as np
import pytest
import tomli_w

import dipsim.render
from dipsim.cli import main
from dipsim.layout import TRAJECTORY
from dipsim.plotting import sphere_marker_area
from dipsim.render import frame_count, load_snapshot, render_movie, render_png
from dipsim.rundir import execute
from dipsim.trajectory import read_trajectory
from standins import FarFieldPairModel

CONFIG = {
    "system": {"n_particles": 40, "volume_fraction": 0.1, "seed": 5},
    "run": {"dt": 0.02, "t_total": 0.4, "t_discard": 0.0},
    "output": {"every": 5},
}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("render")
    (tmp / "c.toml").write_text(tomli_w.dumps(CONFIG))
    out = tmp / "run"

    def model(config):
        return FarFieldPairModel(config.system.box_length)

    execute(tmp / "c.toml", out, quiet=True, model_factory=model)
    return out


def test_snapshot_is_the_stored_frame(run_dir):
    traj = read_trajectory(run_dir / TRAJECTORY)
    L = traj.box_length
    for frame in (0, 2, -1):
        snap = load_snapshot(run_dir, frame)
        # wrapped into [-L/2, L/2): the same point as the unwrapped position, modulo L
        assert np.all(snap.positions >= -L / 2) and np.all(snap.positions < L / 2)
        shift = (traj.positions[frame] - L / 2 - snap.positions) / L
        np.testing.assert_allclose(shift, np.round(shift), atol=1e-12)
        np.testing.assert_array_equal(snap.speed, np.linalg.norm(traj.velocities[frame], axis=1))
        assert snap.time == traj.time[frame]
        np.testing.assert_array_equal(snap.values("height"), snap.positions[:, 2])
    assert load_snapshot(run_dir, -1).frame == len(traj.step) - 1


@pytest.mark.parametrize("color", ["height", "speed"])
def test_png_is_written(run_dir, color, capsys):
    assert main(["render", str(run_dir), "--frame", "1", "--color", color]) == 0
    path = run_dir / "render" / "frame_1.png"
    assert str(path) in capsys.readouterr().out
    image = matplotlib.image.imread(path)
    assert image.shape[0] > 300 and image.shape[1] > 300
    assert image[..., :3].std() > 0.05  # not blank


def test_sphere_markers_scale_with_the_display_size_of_the_box():
    """Marker diameter = 2a in display units: it halves with L doubled, doubles with the
    figure's size doubled (so the area goes as (size / L)^2)."""

    def area(size, L):
        fig = plt.figure(figsize=(size, size))
        ax = fig.add_subplot(projection="3d")
        ax.set_proj_type("ortho")
        ax.set_box_aspect((1, 1, 1))
        for lim in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
            lim(-L / 2, L / 2)
        fig.canvas.draw()
        a = sphere_marker_area(ax, L)
        plt.close(fig)
        return a

    base = area(4.0, 10.0)
    assert area(4.0, 20.0) == pytest.approx(base / 4, rel=1e-9)
    assert area(8.0, 10.0) == pytest.approx(4 * base, rel=1e-9)


def test_bad_frame_and_color_exit_2(run_dir, capsys):
    for argv in (["--frame", "99"], ["--frame", "-99"]):
        assert main(["render", str(run_dir), *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "--frame: " in err and "has 5 frames" in err
    with pytest.raises(SystemExit) as exit_:  # argparse choices
        main(["render", str(run_dir), "--color", "mass"])
    assert exit_.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert main(["render", str(run_dir.parent / "nothing")]) == 2
    assert "has no trajectory.gsd" in capsys.readouterr().err


def test_movie_without_ffmpeg_is_one_line_exit_2(run_dir, monkeypatch, capsys):
    monkeypatch.setattr(dipsim.render, "ffmpeg_available", lambda: False)
    assert main(["render", str(run_dir), "--movie", "--out", str(run_dir / "m.mp4")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "ffmpeg" in err
    assert not (run_dir / "m.mp4").exists()


def test_movie_is_an_mp4_of_the_frames(run_dir, tmp_path):
    """With the ffmpeg of the imageio-ffmpeg wheel (no system ffmpeg on the test machine)."""
    assert dipsim.render.ffmpeg_available()
    out = render_movie(run_dir, "speed", tmp_path / "movie.mp4", stride=2, fps=5)
    data = out.read_bytes()
    assert data[4:8] == b"ftyp"  # ISO base media (MP4) file
    assert len(data) > 2000
    if shutil.which("ffprobe"):
        probe = subprocess.run(
            ["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0"]
            + ["-show_entries", "stream=nb_read_frames", "-of", "csv=p=0", str(out)],
            capture_output=True,
            text=True,
            check=True,
        )
        assert int(probe.stdout) == len(range(0, frame_count(run_dir), 2))
    assert render_png(run_dir, out=tmp_path / "x.png").is_file()


def test_out_may_be_a_directory(run_dir, tmp_path):
    two = tmp_path / "two"
    two.mkdir()
    assert main(["render", str(run_dir), "--out", str(two)]) == 0
    assert main(["render", str(run_dir), "--movie", "--stride", "50", "--out", str(two)]) == 0
    names = sorted(p.name for p in two.iterdir())
    assert names == [f"frame_{frame_count(run_dir) - 1}.png", "movie_height.mp4"]


def _truncated(run_dir, tmp_path):
    """A copy of the run whose trajectory.gsd was cut short (a full disk, a killed copy)."""
    cut = tmp_path / "cut"
    cut.mkdir()
    data = (run_dir / TRAJECTORY).read_bytes()
    (cut / TRAJECTORY).write_bytes(data[: len(data) // 3])
    return cut


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (lambda run, cut, tmp: [str(cut)], "trajectory.gsd: cannot be read"),
        (lambda run, cut, tmp: [str(cut), "--movie"], "trajectory.gsd: cannot be read"),
        (lambda run, cut, tmp: [str(run), "--out", str(tmp / "x.txt")], "--out: "),
        (lambda run, cut, tmp: [str(run), "--out", str(tmp / "m.png"), "--movie"], "--out: "),
    ],
)
def test_damaged_trajectory_and_wrong_suffix_are_one_line(run_dir, tmp_path, capsys, argv, words):
    cut = _truncated(run_dir, tmp_path)
    (tmp_path / "x.txt").write_text("kept")
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    assert main(["render", *argv(run_dir, cut, tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err, err
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before
