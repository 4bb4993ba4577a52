"""The output files of `dipsim analyze` read back (``summary.json``, ``curves.npz``): each a
one-line InputError naming the file when it is damaged or of a schema major this dipsim does
not read (`dipsim.schema`); for the report and for a sweep's extension decision alike."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from dipsim.errors import InputError
from dipsim.schema import CURVES_VERSION, SUMMARY_VERSION, VERSION_KEY, check_version


def read_json(path: Path):
    """A JSON file; InputError (one line naming it) when it is not JSON text."""
    try:
        return json.loads(Path(path).read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise InputError(f"{path}: damaged, not JSON ({err})") from None


def read_summary(path: Path) -> dict:
    """A point's analysis/summary.json; InputError (one line naming it) when damaged or of a
    schema this dipsim does not read (`dipsim.schema`)."""
    summary = read_json(path)
    if not isinstance(summary, dict):
        raise InputError(f"{path}: damaged, not a summary (a JSON {type(summary).__name__})")
    check_version(path, summary.get(VERSION_KEY), SUMMARY_VERSION)
    return summary


def read_curves(path: Path) -> dict:
    """A point's analysis/curves.npz as {name: array}; InputError as for `read_summary`."""
    try:
        with np.load(path, allow_pickle=False) as f:
            curves = {k: f[k] for k in f.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise InputError(f"{path}: damaged, not a readable .npz ({err})") from None
    check_version(path, curves.pop(VERSION_KEY, None), CURVES_VERSION)
    return curves
