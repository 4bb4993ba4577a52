"""The curves behind the report's figures (``analysis/curves.npz``) from ``summarize``'s objects."""

from __future__ import annotations

import numpy as np

from dipsim.analysis.registry import collect


def curve_arrays(results: dict) -> dict[str, np.ndarray]:
    """The curves behind the report's figures, each analysis's of the registry, from
    ``summarize``'s results.

    MSD per axis (``msd_lag_time``, ``msd`` (T, 3), ``msd_window``, ``msd_window_found``),
    p(r, z) (``pair_r_edges``, ``pair_z_edges``, ``pair_p`` and ``pair_p_error`` (n_r, n_z)),
    occupancy
    (``occupancy_mean_counts`` (M,), ``occupancy_distributions`` (M, K) = P(N = k), zero-padded,
    ``occupancy_sigma``, ``occupancy_sigma_error``), the contact angle distribution P(Theta)
    (``contact_angle_edges`` (101,), ``contact_angle_per_step``, ``contact_angle_onset``,
    ``contact_angle_shell``, ``contact_angle_approach`` (100,): densities over [0, pi/2]), and
    the last frame
    (``snapshot_positions`` (N, 3) in [-L/2, L/2), ``snapshot_speed``, ``snapshot_time``,
    ``snapshot_frame``, ``snapshot_box_length``), so a report can be drawn without trajectories.
    """
    return collect("curves", results)
