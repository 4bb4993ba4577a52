"""All analyses of one trajectory and the summary record of `dipsim analyze` (no I/O here).

Frame use: the MSD, velocities and contacts use every frame (every step for contacts) after
t_discard; p(r, z), occupancy and minimum separation use at most ``*_max_frames`` frames spread
evenly over the steady state. Their cost grows with the frame count, while frames a few a/U0
apart are nearly independent samples of the structure, so a few hundred frames give the
statistics; the errors (blocking or grouping over the frames used) reflect the subsample.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from dipsim.analysis.contacts import (
    DEFINITIONS,
    SIGN_DEFINITIONS,
    THETA_C,
    ContactAngles,
    ContactStatistics,
    approach_pairs,
    is_attractive_by_sign,
    shell_contacts,
)
from dipsim.analysis.frames import frame_interval, steady_state_start, subsample
from dipsim.analysis.min_separation import MinimumSeparation
from dipsim.analysis.msd import MeanSquaredDisplacement
from dipsim.analysis.occupancy import REPORTED_MEAN_COUNTS, Occupancy, default_mean_counts
from dipsim.analysis.pair_distribution import PairDistribution
from dipsim.analysis.velocity import VelocityStatistics
from dipsim.config import PhysicsConfig
from dipsim.errors import InputError
from dipsim.periodic_box import wrap
from dipsim.provenance import metadata
from dipsim.records import Trajectory

MIN_STEADY_FRAMES = 16


@dataclasses.dataclass(frozen=True)
class AnalysisParameters:
    """Parameters of `dipsim analyze` (recorded in the summary's provenance)."""

    t_discard: float | None = None  # None: the run's own t_discard
    msd_window: tuple[float, float] | None = None  # None: found automatically
    msd_slope_tolerance: float = 0.1
    msd_max_lag_fraction: float = 0.05
    pair_extent: float = 5.0  # clipped to the whole bins within L/2
    pair_bin_width: float = 0.1
    pair_max_frames: int = 200
    occupancy_cells: int = 1000
    occupancy_max_frames: int = 100
    occupancy_seed: int = 0
    min_separation_max_frames: int = 1000
    theta_c: float = THETA_C
    contact_definition: str = "per_step"  # the headline contact keys; all are reported
    contact_shell_delta: float = 0.07  # "shell" contacts: R < d_c + delta (units a)
    contact_shell_max_frames: int = 1000
    contact_approach_distance: float = 4.0  # "approach": the angle when last >= this apart (a)
    contact_approach_max_time: float = 40.0  # how far back to look for it (a/U0)

    def __post_init__(self):
        if self.contact_definition not in DEFINITIONS:
            raise InputError(
                f"contact_definition = {self.contact_definition!r}: one of {', '.join(DEFINITIONS)}"
            )
        if not self.contact_shell_delta > 0:
            raise InputError(f"contact_shell_delta = {self.contact_shell_delta}: must be > 0")
        if not self.contact_approach_distance > 2.0:
            raise InputError(
                f"contact_approach_distance = {self.contact_approach_distance}: must be > 2 (a)"
            )
        if not self.contact_approach_max_time > 0:
            raise InputError(
                f"contact_approach_max_time = {self.contact_approach_max_time}: must be > 0"
            )


# Theta_c / pi of the sensitivity study (issue #14): f is reported at each, per definition
THETA_C_FRACTIONS = (0.05, 0.08, 0.11, 0.14, 0.2)


def _entry(value, error, units: str, **flags) -> dict:
    def num(v):
        v = float(v)
        return v if math.isfinite(v) else None

    return {"value": num(value), "error": num(error), "units": units, **flags}


_CONTACT_UNITS = {
    "per_step": "1 per step",
    "onset": "new contacts per particle per step",
    "shell": "1 per frame",
    "approach": "new contacts per particle per step",
}


def _fraction(c: ContactStatistics) -> tuple[float, float]:
    return c.repulsive_fraction, c.repulsive_fraction_error


def summarize(traj: Trajectory, params: AnalysisParameters | None = None):
    """Run every analysis on ``traj``; returns (summary dict, {name: analysis object})."""
    params = params or AnalysisParameters()
    t_discard = traj.t_discard if params.t_discard is None else float(params.t_discard)
    start = steady_state_start(traj.time, t_discard, MIN_STEADY_FRAMES)
    L = traj.box_length
    N = traj.n_particles
    dt_frame = frame_interval(traj.time[start:])
    x = traj.positions[start:]
    F = x.shape[0]

    msd = MeanSquaredDisplacement(
        params.msd_window, params.msd_slope_tolerance, params.msd_max_lag_fraction
    ).compute(x, dt_frame)
    vel = VelocityStatistics().compute(traj.velocities[start:])
    first_step, last_step = int(traj.step[start]), int(traj.step[-1])
    covered = int(traj.steps_covered[start + 1 :].sum())
    if covered != last_step - first_step:
        raise InputError(
            f"steps_covered: frames after t_discard cover {covered} steps, but the steps run "
            f"from {first_step} to {last_step}; the contact records are incomplete"
        )
    physics = traj.metadata.get("config", {}).get("physics", {})
    d_c = physics.get("contact_distance", PhysicsConfig.contact_distance)
    mechanism = physics.get("mechanism", PhysicsConfig.mechanism)
    r_shell = d_c + params.contact_shell_delta
    shell_x = x[subsample(F, params.contact_shell_max_frames)]
    shell_frame, shell_theta, shell_R = shell_contacts(shell_x, L, r_shell)

    onsets = traj.contacts.onsets.in_steps(first_step, last_step)
    approach_frames = int(np.ceil(params.contact_approach_max_time / dt_frame - 1e-9))
    approach_R, approach_theta = approach_pairs(
        onsets, traj.step, traj.positions, L, params.contact_approach_distance, approach_frames
    )

    def contact_statistics(definition: str, theta_c: float) -> ContactStatistics:
        stats = ContactStatistics(theta_c, definition=definition)
        if definition == "approach":
            return stats.compute_approach(onsets.step, approach_theta, first_step, last_step, N)
        if definition == "shell":
            total = np.bincount(shell_frame, minlength=len(shell_x))
            att = np.bincount(shell_frame[shell_theta < theta_c], minlength=len(shell_x))
            return stats.from_series(total, att, N)
        return stats.compute(traj.contacts, first_step, last_step, N)

    def sign_statistics(definition: str) -> ContactStatistics:
        """f by the pair's own sign of U_r at the (R, Theta) the definition reads."""
        stats = ContactStatistics(definition=definition)
        if definition == "shell":
            att = is_attractive_by_sign(shell_R, shell_theta, mechanism)
            return stats.from_events(shell_frame, att, len(shell_x), N)
        index, R, theta = onsets.step - first_step - 1, onsets.R, onsets.theta
        if definition == "approach":
            found = np.isfinite(approach_theta)
            index, R, theta = index[found], approach_R[found], approach_theta[found]
        att = is_attractive_by_sign(R, theta, mechanism)
        return stats.from_events(index, att, last_step - first_step, N)

    contacts = contact_statistics(params.contact_definition, params.theta_c)
    by_definition = {d: contact_statistics(d, params.theta_c) for d in DEFINITIONS}
    angles = ContactAngles().compute(traj.contacts, first_step, last_step)
    angles.compute_shell(shell_theta)
    angles.compute_approach(approach_theta)
    moved = None  # the displacement velocity (schema 2 trajectories)
    if traj.displacement_sq is not None:
        per_frame = traj.displacement_sq[start + 1 :] / (N * traj.steps_covered[start + 1 :, None])
        moved = VelocityStatistics().compute_mean_squares(per_frame)
    # whole bins inside the minimum-image cell
    bins_fit = np.floor(0.5 * L / params.pair_bin_width * (1.0 + 1e-12))
    extent = min(params.pair_extent, params.pair_bin_width * bins_fit)
    pair = PairDistribution(extent, params.pair_bin_width).compute(
        x[subsample(F, params.pair_max_frames)], L
    )
    occ = Occupancy(
        default_mean_counts(largest=min(20.0, N / 8.0)),
        params.occupancy_cells,
        params.occupancy_seed,
    ).compute(x[subsample(F, params.occupancy_max_frames)], L)
    minsep = MinimumSeparation().compute(x[subsample(F, params.min_separation_max_frames)], L)

    diff = "a*U0 (a^2 per a/U0)"
    found = bool(msd.window_found)  # else D is half the slope of a not yet linear MSD
    s = {}
    for a, name in enumerate("xyz"):
        s[f"D_{name}{name}"] = _entry(msd.D[a], msd.D_error[a], diff, diffusive_window=found)
    s["D_transverse"] = _entry(
        msd.D_transverse, msd.D_transverse_error, diff, diffusive_window=found
    )
    for a, name in enumerate("xyz"):
        s[f"msd_exponent_{name}"] = _entry(msd.exponent[a], float("nan"), "1")
    s["diffusive_window"] = {
        "start": msd.window[0],
        "end": msd.window[1],
        "found": bool(msd.window_found),
        "units": "a/U0",
    }
    s["blocking_converged"] = {
        **{f"D_{n}{n}": b.converged for n, b in zip("xyz", msd.blocks, strict=False)},
        "D_transverse": msd.blocks[3].converged,
        **{
            f"velocity_std_{n}": b.converged
            for n, b in zip("xyz", vel.variance_blocks, strict=True)
        },
        "min_separation": minsep.block.converged,
        **{f"{k}_contacts_per_step": b.converged for k, b in contacts.blocks.items()},
    }
    for a, name in enumerate("xyz"):
        s[f"velocity_std_{name}"] = _entry(vel.std[a], vel.std_error[a], "U0")
    for a, name in enumerate("xyz"):
        s[f"velocity_mean_{name}"] = _entry(vel.mean[a], vel.mean_error[a], "U0")
    s["velocity_max_frame_mean"] = _entry(vel.max_frame_mean.max(), float("nan"), "U0")
    for a, name in enumerate("xyz"):
        value, error = (moved.std[a], moved.std_error[a]) if moved else (np.nan, np.nan)
        s[f"displacement_velocity_std_{name}"] = _entry(value, error, "U0")
    s["min_separation"] = _entry(minsep.mean, minsep.error, "a")
    s["contacts_per_particle"] = _entry(
        contacts.per_particle["total"], contacts.per_particle_error["total"], "1 per step"
    )
    for kind in ("attractive", "repulsive"):
        s[f"{kind}_contacts_per_particle"] = _entry(
            contacts.per_particle[kind], contacts.per_particle_error[kind], "1 per step"
        )
    for kind in ("total", "attractive", "repulsive"):
        s[f"{kind}_contacts_per_step"] = _entry(
            contacts.per_step[kind], contacts.per_step_error[kind], "pairs per step"
        )
    s["repulsive_fraction"] = _entry(
        contacts.repulsive_fraction, contacts.repulsive_fraction_error, "1"
    )
    s["contact_definition"] = params.contact_definition
    s["contacts_by_definition"] = {
        d: {
            "contacts_per_particle": _entry(
                c.per_particle["total"], c.per_particle_error["total"], _CONTACT_UNITS[d]
            ),
            "repulsive_fraction": _entry(c.repulsive_fraction, c.repulsive_fraction_error, "1"),
            "repulsive_fraction_by_theta_c": {
                f"{q:g}": _entry(*_fraction(contact_statistics(d, q * np.pi)), "1")
                for q in THETA_C_FRACTIONS
            },
            "count": c.n_contacts,
        }
        for d, c in by_definition.items()
    }
    for d in SIGN_DEFINITIONS:
        s["contacts_by_definition"][d]["repulsive_fraction_by_sign"] = _entry(
            *_fraction(sign_statistics(d)), "1"
        )
    s["contacts_by_definition"]["shell"]["shell_distance"] = r_shell
    s["contacts_by_definition"]["approach"]["approach_distance"] = params.contact_approach_distance
    s["contacts_by_definition"]["approach"]["onsets_without_approach"] = int(
        np.isnan(approach_theta).sum()  # pair never r_far apart within the look-back
    )
    step_time = (traj.time[-1] - traj.time[start]) / max(last_step - first_step, 1)  # dt
    onset = by_definition["onset"]
    s["contacts_by_definition"]["onset"]["onsets_per_particle_per_time"] = _entry(
        onset.per_particle["total"] / step_time,
        onset.per_particle_error["total"] / step_time,
        "new contacts per particle per a/U0",  # comparable across time steps, unlike per step
    )
    overlaps = np.bincount(shell_contacts(shell_x, L, 2.0)[0], minlength=len(shell_x))
    s["overlaps_per_particle"] = _entry(  # pairs with R < 2a in the frames (schemes soft, none)
        2.0 * overlaps.mean() / N, 2.0 * overlaps.std() / N / np.sqrt(len(overlaps)), "1 per frame"
    )
    s["occupancy_exponent"] = _entry(occ.exponent, occ.exponent_error, "1")
    for m in REPORTED_MEAN_COUNTS:
        value, error = occ.sigma_at(m) if np.isclose(occ.mean_counts, m).any() else (np.nan,) * 2
        s[f"sigma_N_{m:g}"] = _entry(value, error, "particles")
    s["provenance"] = metadata(
        run=traj.metadata,
        analysis={
            **dataclasses.asdict(params),
            "t_discard_used": t_discard,
            "steady_frames": F,
            "steady_steps": last_step - first_step,
            "frame_interval": dt_frame,
            "pair_extent_used": pair.r_edges[-1],
            "pair_frames": pair.n_frames,
            "occupancy_mean_counts": occ.mean_counts.tolist(),
            "n_particles": N,
            "box_length": L,
        },
    )
    last_x = wrap(traj.positions[-1], L) - 0.5 * L
    results = {
        "snapshot": {  # the last frame, for figures made without the trajectory
            "positions": last_x.astype(np.float32),
            "speed": np.linalg.norm(traj.velocities[-1], axis=1).astype(np.float32),
            "time": float(traj.time[-1]),
            "frame": len(traj.time) - 1,
            "box_length": L,
        },
        "msd": msd,
        "velocity": vel,
        "contacts": contacts,
        "contacts_by_definition": by_definition,
        "contact_angles": angles,
        "pair_distribution": pair,
        "occupancy": occ,
        "min_separation": minsep,
    }
    return s, results
