"""The Python entry points of ``dipsim run`` and ``dipsim analyze``: `run` and `analyze` do what
the commands do (`rundir.execute_config`, `analysis.run.run_analysis`), for scripts and
notebooks. The engine is imported when they are called, so ``import dipsim`` stays light.
"""

from __future__ import annotations

import functools
from pathlib import Path


def run(config, out, *, force: bool = False, quiet: bool = False, nthreads: int = 1) -> Path:
    """Run (or resume, or extend) a simulation into the run directory ``out``, as
    ``dipsim run``; returns ``out``.

    config: a TOML file's path, a dict of its tables, or a `dipsim.config.RunConfig`. nthreads:
    threads of the far field (the trajectory is bitwise the same for any). Bad input raises
    InputError before anything is written."""
    from dipsim.config import RunConfig, load_config, parse_config
    from dipsim.errors import InputError
    from dipsim.rundir import default_model, execute_config

    if isinstance(config, dict):
        config = parse_config(config)
    elif isinstance(config, str | Path):
        config = load_config(config)
    elif not isinstance(config, RunConfig):
        raise InputError(f"config: a TOML path, a dict or a RunConfig, got {type(config).__name__}")
    if int(nthreads) < 1:
        raise InputError(f"nthreads: must be a positive integer, got {nthreads}")
    model = functools.partial(default_model, nthreads=int(nthreads))
    execute_config(config, Path(out), force, quiet, model)
    return Path(out)


def analyze(run_dir, params=None, *, figures: bool = True) -> dict:
    """The analyses of a run directory, as ``dipsim analyze``: writes RUN_DIR/analysis/
    (summary.json, curves.npz, the figures unless ``figures`` is False) and returns the
    summary. params: a `dipsim.analysis.AnalysisParameters` (None: the defaults)."""
    from dipsim.analysis.run import run_analysis

    return run_analysis(run_dir, params, figures)[0]
