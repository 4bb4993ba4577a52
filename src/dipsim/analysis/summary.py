"""The summary record of `dipsim analyze` (no I/O here): the steady state of a trajectory,
then every analysis of :mod:`dipsim.analysis.registry` on it."""

from __future__ import annotations

import dataclasses

from dipsim.analysis.contacts import DEFINITIONS, THETA_C
from dipsim.analysis.frames import frame_interval, steady_state_start
from dipsim.analysis.registry import ANALYSES, Steady, collect
from dipsim.errors import InputError
from dipsim.provenance import metadata
from dipsim.records import Trajectory
from dipsim.trajectory import TrajectoryReader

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


def steady_state(traj: Trajectory | TrajectoryReader, params: AnalysisParameters) -> Steady:
    """The frames after t_discard (at least MIN_STEADY_FRAMES) and their steps, which the
    per-step records must cover without a gap."""
    t_discard = traj.t_discard if params.t_discard is None else float(params.t_discard)
    start = steady_state_start(traj.time, t_discard, MIN_STEADY_FRAMES)
    first_step, last_step = int(traj.step[start]), int(traj.step[-1])
    dt_frame = frame_interval(traj.time[start:])
    covered = int(traj.steps_covered[start + 1 :].sum())
    if covered != last_step - first_step:
        raise InputError(
            f"steps_covered: frames after t_discard cover {covered} steps, but the steps run "
            f"from {first_step} to {last_step}; the contact records are incomplete"
        )
    return Steady(traj, params, t_discard, start, dt_frame, first_step, last_step)


def summarize(traj: Trajectory | TrajectoryReader, params: AnalysisParameters | None = None):
    """Run every analysis of the registry on ``traj`` (whole, or a reader of its file);
    returns (summary dict, {name: result})."""
    params = params or AnalysisParameters()
    s = steady_state(traj, params)
    results = {a.name: a.compute(s) for a in ANALYSES}
    summary = collect("summary", results)
    summary["blocking_converged"] = collect("converged", results)
    summary["provenance"] = metadata(
        run=traj.metadata,
        analysis={
            **dataclasses.asdict(params),
            "t_discard_used": s.t_discard,
            "steady_frames": s.F,
            "steady_steps": s.last_step - s.first_step,
            "frame_interval": s.dt_frame,
            "n_particles": s.N,
            "box_length": s.L,
            **collect("provenance", results),
        },
    )
    return summary, results
