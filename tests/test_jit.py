"""numba's cache decided in one place: a read-only install without a writable cache imports."""

import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import dipsim

_IMPORT_ALL = (
    "import numpy as np, dipsim, dipsim.analysis, dipsim.excluded_volume;"
    "from dipsim.periodic_box import minimum_image_vectors;"
    "print(minimum_image_vectors(np.array([[7.0, -6.0, 1.0]]), 10.0).tolist())"
)


def _read_only_copy(tmp_path: Path) -> Path:
    """src/dipsim copied with no cache directory numba can write, even for root (which ignores
    permissions): every package's __pycache__ is a plain file, so numba's in-tree locator cannot
    make the directory, and the user cache lies under a plain file; then chmod a-w."""
    src = tmp_path / "src"
    shutil.copytree(
        Path(dipsim.__file__).parent, src / "dipsim", ignore=shutil.ignore_patterns("__pycache__")
    )
    for package in (src / "dipsim").rglob("__init__.py"):
        (package.parent / "__pycache__").write_text("")
    (tmp_path / "blocker").write_text("")
    for path in [src, *src.rglob("*")]:
        path.chmod(path.stat().st_mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    return src


def test_a_read_only_install_imports_and_computes_without_a_cache(tmp_path):
    """Without a writable numba cache (no NUMBA_CACHE_DIR) dipsim imports, warns once, and its
    numba functions run (minimum image of (7, -6, 1) in a box of 10 is (-3, 4, 1))."""
    src = _read_only_copy(tmp_path)
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(
        PYTHONPATH=str(src),
        PYTHONDONTWRITEBYTECODE="1",
        XDG_CACHE_HOME=str(tmp_path / "blocker" / "cache"),
        HOME=str(tmp_path / "blocker"),
    )
    done = subprocess.run(
        [sys.executable, "-c", _IMPORT_ALL], env=env, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[[-3.0, 4.0, 1.0]]"
    assert done.stderr.count("numba has no writable cache directory") == 1, done.stderr
