"""Particle stress statistics of a run: the mean of each contribution's stress tensor, its
normal stress difference N = Sigma_zz - (Sigma_xx + Sigma_yy)/2 and particle pressure
Pi = -tr(Sigma)/3, each with a blocked error over the frames (units eps E0^2; sign convention
and contributions: `dipsim.stress`, docs/model.md §5)."""

from __future__ import annotations

import copy

import numpy as np

from dipsim.analysis.base import Analysis
from dipsim.analysis.blocking import BlockAverage
from dipsim.errors import InputError
from dipsim.stress import normal_stress_difference, particle_pressure

COMPONENTS = {"xx": (0, 0), "yy": (1, 1), "zz": (2, 2), "xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}


class StressStatistics(Analysis):
    """Mean stress of a series of per-frame tensors (F, 3, 3) with blocked errors: ``mean``,
    ``error`` (3, 3), ``normal_stress_difference`` and ``pressure`` with their ``*_error``,
    ``blocks`` {name: BlockAverage} (the components, ``N`` and ``Pi``)."""

    def __init__(self, blocking: BlockAverage | None = None):
        self.blocking = blocking or BlockAverage()

    def compute(self, stress) -> StressStatistics:
        s = np.asarray(stress, np.float64)
        if s.ndim != 3 or s.shape[1:] != (3, 3) or s.shape[0] < 2:
            raise InputError(f"stress of shape {s.shape}: need (F >= 2, 3, 3)")
        series = {name: s[:, a, b] for name, (a, b) in COMPONENTS.items()}
        series["N"] = normal_stress_difference(s)
        series["Pi"] = particle_pressure(s)
        self.blocks = {k: copy.copy(self.blocking).compute(v) for k, v in series.items()}
        self.mean, self.error = np.zeros((3, 3)), np.zeros((3, 3))
        for name, (a, b) in COMPONENTS.items():
            block = self.blocks[name]
            self.mean[a, b] = self.mean[b, a] = block.mean
            self.error[a, b] = self.error[b, a] = block.error
        self.normal_stress_difference = self.blocks["N"].mean
        self.normal_stress_difference_error = self.blocks["N"].error
        self.pressure = self.blocks["Pi"].mean
        self.pressure_error = self.blocks["Pi"].error
        return self


def plot_contributions(stress: dict, ax):
    """Bars of Sigma_xx, _yy, _zz, N and Pi with their errors for each contribution of
    ``stress`` ({name: StressStatistics or None}; dipsim.plotting.plot_stress_contributions)."""
    from dipsim.plotting import plot_stress_contributions

    rows = {c: st for c, st in stress.items() if st}
    values = [[*np.diag(st.mean), st.normal_stress_difference, st.pressure] for st in rows.values()]
    errors = [
        [*np.diag(st.error), st.normal_stress_difference_error, st.pressure_error]
        for st in rows.values()
    ]
    return plot_stress_contributions(ax, list(rows), values, errors)
