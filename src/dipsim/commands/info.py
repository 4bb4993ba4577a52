"""``dipsim info``: version, commit and the versions of the numerical libraries in use."""

from __future__ import annotations

import importlib.metadata

from dipsim.provenance import metadata, version_string

NAME = "info"
HELP = "print the dipsim version, git commit and dependency versions"

_DEPENDENCIES = ("numpy", "scipy", "numba", "gsd", "spheropack", "matplotlib", "dask")


def configure(parser):
    del parser  # no options


def run(args) -> int:
    del args
    print(version_string())
    print(f"python {metadata()['python']}")
    for name in _DEPENDENCIES:
        try:
            print(f"{name} {importlib.metadata.version(name)}")
        except importlib.metadata.PackageNotFoundError:
            print(f"{name} (not installed)")
    return 0
