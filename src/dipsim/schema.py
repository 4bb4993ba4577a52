"""Schema versions of the analysis outputs, (major, minor) as gsd versions its files.

A new minor only adds entries (a reader of the same major ignores what it does not know); a new
major changes what entries mean, so a reader refuses a major it does not know. Each file carries
its version under ``VERSION_KEY``: ``analysis/summary.json`` as a JSON list [major, minor],
``analysis/curves.npz`` as an int array [major, minor]. A file without one was written before
versions were (the shipped results/): it reads as 1.0.
"""

from __future__ import annotations

from dipsim.errors import InputError

VERSION_KEY = "schema_version"
SUMMARY_VERSION = (1, 2)  # analysis/summary.json (1.1: the "stress" entries; 1.2: by moment)
CURVES_VERSION = (1, 1)  # analysis/curves.npz (1.1: stress_mean, stress_error)
UNVERSIONED = (1, 0)  # a file written before versions were


def check_version(path, value, current: tuple[int, int]) -> tuple[int, int]:
    """(major, minor) of a file's ``VERSION_KEY`` entry ``value`` (None: `UNVERSIONED`);
    InputError naming the file unless its major is ``current``'s."""
    if value is None:
        return UNVERSIONED
    try:
        if isinstance(value, str | bytes):
            raise TypeError
        major, minor = (int(v) for v in value)
    except (TypeError, ValueError):
        raise InputError(f"{path}: {VERSION_KEY} {value!r} is not [major, minor]") from None
    if major != current[0]:
        raise InputError(
            f"{path}: schema version {major}.{minor}; this dipsim reads {current[0]}.x "
            f"(it writes {current[0]}.{current[1]})"
        )
    return major, minor
