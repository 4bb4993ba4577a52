"""The file names of run and sweep directories, and the one way dipsim replaces a file.

    RUN_DIR/config.toml, trajectory.gsd, checkpoint.npz, log.txt      (dipsim run)
    RUN_DIR/analysis/summary.json, curves.npz, *.png                 (dipsim analyze)
    RUN_DIR/render/                                                   (dipsim render)
    SWEEP_DIR/sweep.toml, status.json, configs/NAME.toml, NAME/       (dipsim sweep)
    SWEEP_DIR/report/report.md, fig*.png                              (dipsim report)

Every output file is written to a temporary file beside it, flushed to disk and renamed over it
(:func:`replacing`, :func:`atomic_write`): a reader or a killed writer sees the old file or the
new one, never half of one, and a failed write leaves no temporary file behind (one left by a
killed writer is removed by :func:`remove_stale_temporaries`). :func:`locked` is the one lock of
run and sweep directories.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
from collections.abc import Callable, Iterator
from pathlib import Path

CONFIG = "config.toml"
TRAJECTORY = "trajectory.gsd"
CHECKPOINT = "checkpoint.npz"
LOG = "log.txt"
ANALYSIS_DIR = "analysis"
SUMMARY_FILE = "summary.json"
CURVES_FILE = "curves.npz"
RENDER_DIR = "render"
SWEEP_FILE = "sweep.toml"
STATUS_FILE = "status.json"
CONFIGS = "configs"
REPORT_DIR = "report"
REPORT_FILE = "report.md"
_TEMPORARY = re.compile(r"\..+\.(\d+)\.tmp(\.[^.]*)?")  # the names of replacing(); group 1: PID


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def replacing(path) -> Iterator[Path]:
    """A temporary path beside ``path`` with its suffix (.NAME.PID.tmp.SUFFIX) to write into;
    when the block ends without an error it is flushed to disk and renamed over ``path``
    (the directory flushed too); otherwise it is removed."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
    try:
        yield tmp
        _fsync(tmp)
        os.replace(tmp, path)
        _fsync(path.parent)
    finally:
        tmp.unlink(missing_ok=True)


def atomic_write(path, data: bytes | Callable) -> None:
    """Replace ``path`` by ``data`` (bytes, or ``data(fh)`` writing into a binary file)."""
    with replacing(path) as tmp, open(tmp, "wb") as fh:
        data(fh) if callable(data) else fh.write(data)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def remove_stale_temporaries(directory) -> None:
    """Remove the temporary files of :func:`replacing` in ``directory`` whose writers are dead
    (killed before they could remove them); call it holding the directory's :func:`locked`."""
    for path in Path(directory).iterdir():
        match = _TEMPORARY.fullmatch(path.name)
        if match and path.is_file() and not _alive(int(match[1])):
            path.unlink(missing_ok=True)


@contextlib.contextmanager
def locked(path, wait: bool = True) -> Iterator[bool]:
    """Exclusive advisory lock (flock) on ``path``, a directory or a lock file created if need
    be; released by the kernel if the process dies. Yields True holding it, or False at once,
    holding nothing, if another process holds it and ``wait`` is False."""
    path = Path(path)
    fd = os.open(path, os.O_RDONLY | (0 if path.is_dir() else os.O_CREAT), 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        yield True
    finally:
        os.close(fd)
