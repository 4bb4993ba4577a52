"""Snapshots and movies of a run (paper fig. 1 and its online movies): ``dipsim render``.

Spheres of radius a are drawn to scale on an orthographic 3D view of the periodic box (wrapped
positions, box outline, an arrow for the field E0 along z), coloured by height z or by speed
|u| (the velocity stored with the frame, units U0). Movies are MP4 files written by
matplotlib's FFMpegWriter with the ffmpeg that the imageio-ffmpeg wheel carries (a system
ffmpeg is not needed). ``--out`` may name a file or an existing directory.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import gsd.hoomd
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.animation import FFMpegWriter

from dipsim.errors import InputError
from dipsim.layout import RENDER_DIR, TRAJECTORY, replacing
from dipsim.periodic_box import wrap
from dipsim.plotting import plot_snapshot, save_figure
from dipsim.trajectory import read_trajectory

COLORS = {"height": (r"$z$ $(a)$", "viridis"), "speed": (r"$|\mathbf{u}|$ $(U_0)$", "magma")}


@dataclass(frozen=True)
class Snapshot:
    """One frame: positions (N, 3) in [-L/2, L/2), speeds (N,), box side, time, frame index."""

    positions: np.ndarray
    speed: np.ndarray
    box_length: float
    time: float
    frame: int

    def values(self, color: str) -> np.ndarray:
        return self.positions[:, 2] if color == "height" else self.speed


def _trajectory(run_dir) -> Path:
    path = Path(run_dir) / TRAJECTORY
    if not path.is_file():
        raise InputError(f"RUN_DIR = {run_dir}: has no {TRAJECTORY}")
    return path


def _readable(path: Path, read):
    """read(path); a damaged or truncated file (gsd's RuntimeError, a short read) is one line.
    An unreadable file (permissions) stays an OSError, which the CLI explains."""
    try:
        return read(path)
    except PermissionError:
        raise
    except (OSError, RuntimeError, KeyError, ValueError) as err:
        raise InputError(f"{path}: cannot be read ({err})") from None


def frame_count(run_dir) -> int:
    """Number of frames in RUN_DIR/trajectory.gsd."""

    def count(path):
        with gsd.hoomd.open(path, mode="r") as f:
            return len(f)

    return _readable(_trajectory(run_dir), count)


def load_snapshot(run_dir, frame: int = -1) -> Snapshot:
    """Frame ``frame`` (negative: from the end) of a run directory."""
    n = frame_count(run_dir)
    if not -n <= frame < n:
        raise InputError(f"--frame: {frame} is out of range; the run has {n} frames")
    k = frame % n
    traj = _readable(_trajectory(run_dir), lambda path: read_trajectory(path, k, k + 1))
    L = traj.box_length
    x = wrap(traj.positions[0], L)
    speed = np.linalg.norm(traj.velocities[0], axis=1)
    return Snapshot(x - 0.5 * L, speed, L, float(traj.time[0]), k)


def _check_color(color: str) -> None:
    if color not in COLORS:
        raise InputError(f"--color: {color!r} is not one of {', '.join(COLORS)}")


def draw_snapshot(ax, snap: Snapshot, color: str = "height", vmax=None):
    """The snapshot on a 3D Axes (fixed colour range: z in [-L/2, L/2], speed in [0, vmax])."""
    _check_color(color)
    label, cmap = COLORS[color]
    h = 0.5 * snap.box_length
    vmin, vmax = (-h, h) if color == "height" else (0.0, vmax)
    sc = plot_snapshot(
        ax, snap.positions, snap.box_length, snap.values(color), label, cmap, vmin, vmax
    )
    ax.set_title(rf"$t = {snap.time:g}$ $a/U_0$", fontsize="medium")
    return sc


def _output(run_dir, out, name: str) -> Path:
    """Where to write ``name``: ``out`` if it is a file name with name's suffix, out/name if it
    is a directory, RUN_DIR/render/name by default; its folder is made."""
    if out is None:
        out = Path(run_dir) / RENDER_DIR / name
    elif Path(out).is_dir():
        out = Path(out) / name
    out = Path(out)
    suffix = Path(name).suffix
    if out.suffix.lower() != suffix:
        raise InputError(
            f"--out: {out}: this is written as {suffix}; name a {suffix} file or a directory"
        )
    out.parent.mkdir(parents=True, exist_ok=True)
    return out


def render_png(run_dir, frame: int = -1, color: str = "height", out=None) -> Path:
    """PNG of one frame; default RUN_DIR/render/frame_K.png. Returns the path written."""
    _check_color(color)
    snap = load_snapshot(run_dir, frame)
    out = _output(run_dir, out, f"frame_{snap.frame}.png")
    fig = plt.figure(figsize=(6, 5.5))
    draw_snapshot(fig.add_subplot(projection="3d"), snap, color)
    with replacing(out) as tmp:
        save_figure(fig, tmp)
    return out


def ffmpeg_available() -> bool:
    """Whether an ffmpeg is at hand: imageio-ffmpeg's (made matplotlib's), else the system's."""
    try:
        import imageio_ffmpeg

        plt.rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        pass  # matplotlib looks for a system ffmpeg
    return FFMpegWriter.isAvailable()


def render_movie(run_dir, color: str = "height", out=None, stride: int = 1, fps: int = 20) -> Path:
    """MP4 of every ``stride``-th frame; default RUN_DIR/render/movie_COLOR.mp4."""
    _check_color(color)
    if stride < 1:
        raise InputError(f"--stride: must be >= 1, got {stride}")
    if fps < 1:
        raise InputError(f"--fps: must be >= 1, got {fps}")
    if not ffmpeg_available():
        raise InputError("--movie: needs ffmpeg: pip install imageio-ffmpeg (it carries one)")
    frames = range(0, frame_count(run_dir), stride)
    snaps = [load_snapshot(run_dir, k) for k in frames]
    speed_max = max(float(np.percentile(s.speed, 99.5)) for s in snaps) or 1.0
    out = _output(run_dir, out, f"movie_{color}.mp4")
    fig = plt.figure(figsize=(6, 5.5))
    ax = fig.add_subplot(projection="3d")
    sc = draw_snapshot(ax, snaps[0], color, speed_max)
    writer = FFMpegWriter(fps=fps, metadata={"title": f"dipsim {Path(run_dir).name}"})
    try:
        with replacing(out) as tmp, writer.saving(fig, str(tmp), dpi=100):
            for snap in snaps:
                sc._offsets3d = tuple(snap.positions.T)
                sc.set_array(snap.values(color))
                ax.set_title(rf"$t = {snap.time:g}$ $a/U_0$", fontsize="medium")
                writer.grab_frame()
    finally:
        plt.close(fig)
    return out
