"""Every analysis of a run, each declared once as an `Analysis` (as the report's figures are
`Figure`s): its name, how it is computed from the shared `Steady` state of one trajectory, and
what it gives the outputs: summary entries, blocking flags, provenance items, curves
(``analysis/curves.npz``) and figures. `ANALYSES` is their order (that of the figures and of
the curves in the file).

Everything an analysis writes is read from its result alone, never from the trajectory. No
analysis holds every frame: those that use every frame accumulate a chunk of frames at a time
(``Steady.chunks``, frames.CHUNK_BYTES), the subsampled ones read only their frames
(``Steady.frames``), so the memory does not grow with the run's length.

Frame use: the MSD, velocities and contacts use every frame (every step for contacts) after
t_discard; p(r, z), occupancy and minimum separation use at most ``*_max_frames`` frames spread
evenly over the steady state. Their cost grows with the frame count, while frames a few a/U0
apart are nearly independent samples of the structure, so a few hundred frames give the
statistics; the errors (blocking or grouping over the frames used) reflect the subsample.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dipsim.analysis.columns import ColumnFile
from dipsim.analysis.contacts import (
    DEFINITIONS,
    LOG_DEFINITIONS,
    SIGN,
    SIGN_DEFINITIONS,
    ContactAngles,
    ContactSeries,
    ContactStatistics,
    is_attractive_by_sign,
    shell_contacts,
)
from dipsim.analysis.frames import chunk_frames, subsample
from dipsim.analysis.min_separation import MinimumSeparation
from dipsim.analysis.msd import MeanSquaredDisplacement, fft_columns
from dipsim.analysis.occupancy import REPORTED_MEAN_COUNTS, Occupancy, default_mean_counts
from dipsim.analysis.pair_distribution import PairDistribution
from dipsim.analysis.stress import COMPONENTS, StressStatistics, plot_contributions
from dipsim.analysis.velocity import VelocityStatistics, frame_moments
from dipsim.cell_list import neighbor_pairs
from dipsim.config import PhysicsConfig
from dipsim.particle_stress import MOMENT_CONTRIBUTIONS
from dipsim.periodic_box import wrap
from dipsim.stress import contact_stress

if TYPE_CHECKING:
    from dipsim.analysis.summary import AnalysisParameters
    from dipsim.records import Trajectory
    from dipsim.trajectory import TrajectoryReader

# Theta_c / pi of the sensitivity study (issue #14): f is reported at each, per definition
THETA_C_FRACTIONS = (0.05, 0.08, 0.11, 0.14, 0.2)

_CONTACT_UNITS = {
    "per_step": "1 per step",
    "onset": "new contacts per particle per step",
    "shell": "1 per frame",
    "approach": "new contacts per particle per step",
}


@dataclasses.dataclass(frozen=True)
class Steady:
    """The steady state of one trajectory, what every analysis reads: the frames from ``start``
    (``dt_frame`` apart) and the steps first_step < s <= last_step; the contact pairs several
    analyses share are found once, on first use. ``traj`` is a whole Trajectory or a
    TrajectoryReader of the file: per-frame scalars and ``read(start, stop)``."""

    traj: Trajectory | TrajectoryReader
    params: AnalysisParameters
    t_discard: float
    start: int
    dt_frame: float
    first_step: int
    last_step: int

    @property
    def L(self) -> float:
        return self.traj.box_length

    @property
    def N(self) -> int:
        return self.traj.n_particles

    @property
    def F(self) -> int:
        return len(self.traj.step) - self.start

    def chunks(self, first: int | None = None):
        """The frames from ``first`` (default ``start``) to the end, chunk_frames(N) at a time
        (Trajectory pieces with the contacts of the steps they cover)."""
        n, size = len(self.traj.step), chunk_frames(self.N)
        for a in range(self.start if first is None else first, n, size):
            yield self.traj.read(a, min(a + size, n))

    @property
    def scratch_dir(self) -> Path | None:
        """Where the MSD's scratch file goes: beside the run's trajectory, else TMPDIR."""
        path = getattr(self.traj, "path", None)
        return None if path is None else Path(path).parent

    def each_frame(self, indices):
        """Positions (N, 3) of the steady-state frames ``indices``, one at a time."""
        for k in indices:
            yield self.traj.read(self.start + k, self.start + k + 1).positions[0]

    def frames(self, indices) -> np.ndarray:
        """Positions of the steady-state frames ``indices`` (subsampled: a bounded number)."""
        x = np.empty((len(indices), self.N, 3))
        for row, frame in enumerate(self.each_frame(indices)):
            x[row] = frame
        return x

    @functools.cached_property
    def physics(self) -> dict:
        return self.traj.metadata.get("config", {}).get("physics", {})

    @property
    def mechanism(self) -> str:
        return self.physics.get("mechanism", PhysicsConfig.mechanism)

    @property
    def shell_distance(self) -> float:
        d_c = self.physics.get("contact_distance", PhysicsConfig.contact_distance)
        return d_c + self.params.contact_shell_delta

    @property
    def shell_indices(self) -> np.ndarray:
        """The frames of the ``shell`` contacts (and of the overlaps)."""
        return subsample(self.F, self.params.contact_shell_max_frames)

    @functools.cached_property
    def shell(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(frame, Theta, R) of the pairs closer than the shell distance in the shell frames."""
        return shell_contacts(self.each_frame(self.shell_indices), self.L, self.shell_distance)

    @property
    def approach_frames(self) -> int:
        """The look-back of the approach angles: contact_approach_max_time in frames."""
        return int(np.ceil(self.params.contact_approach_max_time / self.dt_frame - 1e-9))

    @functools.cached_property
    def contact_series(self) -> ContactSeries:
        """Per-step contact counts of the definitions that read the log, at every Theta_c
        reported, from one pass over the frames (from the approach look-back before the
        steady state)."""
        p, frames = self.params, self.approach_frames
        thetas = (p.theta_c, *(q * np.pi for q in THETA_C_FRACTIONS))
        series = ContactSeries(
            self.first_step,
            self.last_step,
            thetas,
            self.mechanism,
            self.L,
            p.contact_approach_distance,
            frames,
        )
        for chunk in self.chunks(max(0, self.start - frames)):
            series.add(chunk)
        return series.finish()


def _nothing(result) -> dict:
    return {}


@dataclasses.dataclass(frozen=True)
class Plot:
    """One figure of ``dipsim analyze``: PNG name, ``draw(result, ax)``, size (inches), drawn
    when ``when(result)``."""

    image: str
    draw: Callable[[Any, Any], object]
    size: tuple[float, float] = (5, 4)
    when: Callable[[Any], bool] = lambda result: True


@dataclasses.dataclass(frozen=True)
class Analysis:
    """One analysis: ``compute(steady)`` -> its result; from the result its summary entries,
    its ``blocking_converged`` flags, its items of the provenance's analysis record, its curves
    and its figures. No two analyses write the same key."""

    name: str
    compute: Callable[[Steady], Any]
    summary: Callable[[Any], dict] = _nothing
    converged: Callable[[Any], dict] = _nothing
    provenance: Callable[[Any], dict] = _nothing
    curves: Callable[[Any], dict] = _nothing
    figures: tuple[Plot, ...] = ()


def _entry(value, error, units: str, **flags) -> dict:
    def num(v):
        v = float(v)
        return v if math.isfinite(v) else None

    return {"value": num(value), "error": num(error), "units": units, **flags}


# --- MSD and velocities -------------------------------------------------------------------


def _msd(s: Steady) -> MeanSquaredDisplacement:
    """Over every steady frame: the positions turned particle-major on a scratch file, then
    the FFT a batch of particle columns at a time."""
    p = s.params
    msd = MeanSquaredDisplacement(p.msd_window, p.msd_slope_tolerance, p.msd_max_lag_fraction)
    with ColumnFile(s.F, s.N, fft_columns(s.F), s.scratch_dir) as columns:
        for chunk in s.chunks():
            columns.append(chunk.positions)
        return msd.compute_columns(columns.blocks, s.F, s.dt_frame)


def _msd_summary(msd: MeanSquaredDisplacement) -> dict:
    diff = "a*U0 (a^2 per a/U0)"
    found = bool(msd.window_found)  # else D is half the slope of a not yet linear MSD
    out = {}
    for a, name in enumerate("xyz"):
        out[f"D_{name}{name}"] = _entry(msd.D[a], msd.D_error[a], diff, diffusive_window=found)
    out["D_transverse"] = _entry(
        msd.D_transverse, msd.D_transverse_error, diff, diffusive_window=found
    )
    for a, name in enumerate("xyz"):
        out[f"msd_exponent_{name}"] = _entry(msd.exponent[a], float("nan"), "1")
    out["diffusive_window"] = {
        "start": msd.window[0],
        "end": msd.window[1],
        "found": found,
        "units": "a/U0",
    }
    return out


MSD = Analysis(
    "msd",
    _msd,
    summary=_msd_summary,
    converged=lambda msd: {
        **{f"D_{n}{n}": b.converged for n, b in zip("xyz", msd.blocks, strict=False)},
        "D_transverse": msd.blocks[3].converged,
    },
    curves=lambda msd: {
        "msd_lag_time": np.asarray(msd.lag_time, np.float64),
        "msd": np.asarray(msd.msd, np.float64),
        "msd_window": np.asarray(msd.window, np.float64),
        "msd_window_found": np.array(bool(msd.window_found)),
    },
    figures=(Plot("msd.png", MeanSquaredDisplacement.plot),),
)


def _velocity_summary(vel: VelocityStatistics) -> dict:
    out = {}
    for a, name in enumerate("xyz"):
        out[f"velocity_std_{name}"] = _entry(vel.std[a], vel.std_error[a], "U0")
    for a, name in enumerate("xyz"):
        out[f"velocity_mean_{name}"] = _entry(vel.mean[a], vel.mean_error[a], "U0")
    out["velocity_max_frame_mean"] = _entry(vel.max_frame_mean.max(), float("nan"), "U0")
    return out


def _velocity(s: Steady) -> VelocityStatistics:
    moments = [frame_moments(chunk.velocities) for chunk in s.chunks()]
    return VelocityStatistics().compute_moments(
        *(np.concatenate(m) for m in zip(*moments, strict=True))
    )


VELOCITY = Analysis(
    "velocity",
    _velocity,
    summary=_velocity_summary,
    converged=lambda vel: {
        f"velocity_std_{n}": b.converged for n, b in zip("xyz", vel.variance_blocks, strict=True)
    },
)


def _displacement_velocity(s: Steady) -> VelocityStatistics | None:
    """The velocity of the steps' displacements (schemas 2 and 3; None in schema 1)."""
    t = s.traj
    if t.displacement_sq is None:
        return None
    per_frame = t.displacement_sq[s.start + 1 :] / (s.N * t.steps_covered[s.start + 1 :, None])
    return VelocityStatistics().compute_mean_squares(per_frame)


def _displacement_velocity_summary(moved: VelocityStatistics | None) -> dict:
    out = {}
    for a, name in enumerate("xyz"):
        value, error = (moved.std[a], moved.std_error[a]) if moved else (np.nan, np.nan)
        out[f"displacement_velocity_std_{name}"] = _entry(value, error, "U0")
    return out


DISPLACEMENT_VELOCITY = Analysis(
    "displacement_velocity", _displacement_velocity, summary=_displacement_velocity_summary
)


# --- stress -------------------------------------------------------------------------------

STRESS_UNITS = "eps E0^2"  # = eta U0 / a


#: The summary's stress contributions: the sphere moments and DEP virial (schema 4), the
#: contacts (schema 3) and their total, at the frames that carry the moments.
STRESS_CONTRIBUTIONS = (*MOMENT_CONTRIBUTIONS, "contact", "total")


def _stress(s: Steady) -> dict[str, StressStatistics | None]:
    """Each stress contribution the trajectory carries, per frame: the contact stress of the
    steps each steady-state frame covers (schema >= 3), the moments and DEP virial at the frames
    that carry them (schema 4, every ``output.stress_every``-th frame), and the total at those
    frames (their moments + the contact stress of the steps up to them)."""
    t = s.traj
    out: dict[str, StressStatistics | None] = dict.fromkeys(STRESS_CONTRIBUTIONS)
    if t.contact_moment is None:
        return out
    covered = t.steps_covered[s.start + 1 :]
    dt = (t.time[-1] - t.time[s.start]) / (s.last_step - s.first_step)  # the time step
    contact = contact_stress(t.contact_moment[s.start + 1 :], dt, s.L**3, covered)
    out["contact"] = StressStatistics().compute(contact)
    moments = None if t.particle_stress is None else t.particle_stress[s.start + 1 :]
    rows = np.zeros(0, bool) if moments is None else np.isfinite(moments).all(axis=(1, 2, 3))
    if rows.sum() >= 2:
        for k, name in enumerate(MOMENT_CONTRIBUTIONS):
            out[name] = StressStatistics().compute(moments[rows, k])
        out["total"] = StressStatistics().compute(moments[rows].sum(axis=1) + contact[rows])
    return out


def _stress_curves(stress: dict) -> dict:
    """The mean tensor and its blocked error per contribution (STRESS_CONTRIBUTIONS order;
    NaN where the trajectory lacks one)."""
    nan = np.full((3, 3), np.nan)
    return {
        "stress_mean": np.array([st.mean if st else nan for st in stress.values()]),
        "stress_error": np.array([st.error if st else nan for st in stress.values()]),
    }


def _stress_summary(stress: dict) -> dict:
    out = {}
    nan = (np.nan, np.nan)
    for contribution, st in stress.items():
        pairs = {
            k: (st.mean[a, b], st.error[a, b]) if st else nan for k, (a, b) in COMPONENTS.items()
        }
        for k in ("normal_stress_difference", "pressure"):
            pairs[k] = (getattr(st, k), getattr(st, f"{k}_error")) if st else nan
        out[contribution] = {k: _entry(*v, STRESS_UNITS) for k, v in pairs.items()}
    return {"stress": out}


STRESS = Analysis(
    "stress",
    _stress,
    summary=_stress_summary,
    curves=_stress_curves,
    figures=(Plot("stress.png", plot_contributions, (6, 4), lambda stress: any(stress.values())),),
    converged=lambda stress: {
        f"stress_{c}_{k}": b.converged
        for c, st in stress.items()
        if st
        for k, b in st.blocks.items()
    },
)


# --- structure ----------------------------------------------------------------------------


def _pair_distribution(s: Steady) -> PairDistribution:
    p = s.params
    # whole bins inside the minimum-image cell
    bins_fit = np.floor(0.5 * s.L / p.pair_bin_width * (1.0 + 1e-12))
    extent = min(p.pair_extent, p.pair_bin_width * bins_fit)
    return PairDistribution(extent, p.pair_bin_width).compute(
        s.frames(subsample(s.F, p.pair_max_frames)), s.L
    )


PAIR_DISTRIBUTION = Analysis(
    "pair_distribution",
    _pair_distribution,
    provenance=lambda pair: {"pair_extent_used": pair.r_edges[-1], "pair_frames": pair.n_frames},
    curves=lambda pair: {
        "pair_r_edges": pair.r_edges,
        "pair_z_edges": pair.z_edges,
        "pair_p": pair.p,
        "pair_p_error": pair.p_error,
    },
    figures=(Plot("pair_distribution.png", PairDistribution.plot, (6, 5)),),
)


def _occupancy(s: Steady) -> Occupancy:
    p = s.params
    return Occupancy(
        default_mean_counts(largest=min(20.0, s.N / 8.0)), p.occupancy_cells, p.occupancy_seed
    ).compute(s.frames(subsample(s.F, p.occupancy_max_frames)), s.L)


def _occupancy_summary(occ: Occupancy) -> dict:
    out = {"occupancy_exponent": _entry(occ.exponent, occ.exponent_error, "1")}
    for m in REPORTED_MEAN_COUNTS:
        value, error = occ.sigma_at(m) if np.isclose(occ.mean_counts, m).any() else (np.nan,) * 2
        out[f"sigma_N_{m:g}"] = _entry(value, error, "particles")
    return out


def _occupancy_curves(occ: Occupancy) -> dict:
    dist = np.zeros((len(occ.distributions), max(len(d) for d in occ.distributions)))
    for k, d in enumerate(occ.distributions):
        dist[k, : len(d)] = d
    return {
        "occupancy_mean_counts": occ.mean_counts,
        "occupancy_distributions": dist,
        "occupancy_sigma": np.asarray(occ.sigma),
        "occupancy_sigma_error": np.asarray(occ.sigma_error),
    }


OCCUPANCY = Analysis(
    "occupancy",
    _occupancy,
    summary=_occupancy_summary,
    provenance=lambda occ: {"occupancy_mean_counts": occ.mean_counts.tolist()},
    curves=_occupancy_curves,
    figures=(
        Plot("occupancy.png", Occupancy.plot, when=lambda occ: (occ.mean_counts == 15.0).any()),
        Plot("number_fluctuations.png", Occupancy.plot_fluctuations),
    ),
)


# --- contacts -----------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class ContactResults:
    """Contacts under every definition (``headline``: params.contact_definition's), their
    repulsive fraction f at each Theta_c of THETA_C_FRACTIONS and by the pair's own sign, and
    the settings the summary states beside them."""

    definition: str
    by_definition: dict[str, ContactStatistics]
    by_theta_c: dict[str, dict[str, tuple[float, float]]]  # definition -> f"{q:g}" -> (f, error)
    by_sign: dict[str, tuple[float, float]]  # SIGN_DEFINITIONS -> (f, error)
    shell_distance: float
    approach_distance: float
    onsets_without_approach: int  # pair never r_far apart within the look-back
    step_time: float  # dt: onsets per step -> per a/U0

    @property
    def headline(self) -> ContactStatistics:
        return self.by_definition[self.definition]


def _fraction(c: ContactStatistics) -> tuple[float, float]:
    return c.repulsive_fraction, c.repulsive_fraction_error


def _contact_statistics(s: Steady, definition: str, theta_c: float) -> ContactStatistics:
    stats = ContactStatistics(theta_c, definition=definition)
    if definition == "shell":
        frame, theta, _ = s.shell
        n = len(s.shell_indices)
        total = np.bincount(frame, minlength=n)
        att = np.bincount(frame[theta < theta_c], minlength=n)
        return stats.from_series(total, att, s.N)
    c = s.contact_series
    return stats.from_moments(c.moments[definition, float(theta_c)], s.N)


def _sign_statistics(s: Steady, definition: str) -> ContactStatistics:
    """f by the pair's own sign of U_r at the (R, Theta) the definition reads."""
    stats = ContactStatistics(definition=definition)
    if definition == "shell":
        frame, theta, R = s.shell
        att = is_attractive_by_sign(R, theta, s.mechanism)
        return stats.from_events(frame, att, len(s.shell_indices), s.N)
    c = s.contact_series
    return stats.from_moments(c.moments[definition, SIGN], s.N)


def _contacts(s: Steady) -> ContactResults:
    t = s.traj
    return ContactResults(
        definition=s.params.contact_definition,
        by_definition={d: _contact_statistics(s, d, s.params.theta_c) for d in DEFINITIONS},
        by_theta_c={
            d: {
                f"{q:g}": _fraction(_contact_statistics(s, d, q * np.pi)) for q in THETA_C_FRACTIONS
            }
            for d in DEFINITIONS
        },
        by_sign={d: _fraction(_sign_statistics(s, d)) for d in SIGN_DEFINITIONS},
        shell_distance=s.shell_distance,
        approach_distance=s.params.contact_approach_distance,
        onsets_without_approach=s.contact_series.without_approach,
        step_time=(t.time[-1] - t.time[s.start]) / max(s.last_step - s.first_step, 1),
    )


def _contacts_summary(c: ContactResults) -> dict:
    h = c.headline
    out = {
        "contacts_per_particle": _entry(
            h.per_particle["total"], h.per_particle_error["total"], "1 per step"
        )
    }
    for kind in ("attractive", "repulsive"):
        out[f"{kind}_contacts_per_particle"] = _entry(
            h.per_particle[kind], h.per_particle_error[kind], "1 per step"
        )
    for kind in ("total", "attractive", "repulsive"):
        out[f"{kind}_contacts_per_step"] = _entry(
            h.per_step[kind], h.per_step_error[kind], "pairs per step"
        )
    out["repulsive_fraction"] = _entry(*_fraction(h), "1")
    out["contact_definition"] = c.definition
    by = {
        d: {
            "contacts_per_particle": _entry(
                s.per_particle["total"], s.per_particle_error["total"], _CONTACT_UNITS[d]
            ),
            "repulsive_fraction": _entry(*_fraction(s), "1"),
            "repulsive_fraction_by_theta_c": {
                q: _entry(*f, "1") for q, f in c.by_theta_c[d].items()
            },
            "count": s.n_contacts,
        }
        for d, s in c.by_definition.items()
    }
    for d, f in c.by_sign.items():
        by[d]["repulsive_fraction_by_sign"] = _entry(*f, "1")
    by["shell"]["shell_distance"] = c.shell_distance
    by["approach"]["approach_distance"] = c.approach_distance
    by["approach"]["onsets_without_approach"] = c.onsets_without_approach
    onset = c.by_definition["onset"]
    by["onset"]["onsets_per_particle_per_time"] = _entry(
        onset.per_particle["total"] / c.step_time,
        onset.per_particle_error["total"] / c.step_time,
        "new contacts per particle per a/U0",  # comparable across time steps, unlike per step
    )
    out["contacts_by_definition"] = by
    return out


CONTACTS = Analysis(
    "contacts",
    _contacts,
    summary=_contacts_summary,
    converged=lambda c: {
        f"{k}_contacts_per_step": b.converged for k, b in c.headline.blocks.items()
    },
)


def _contact_angles(s: Steady) -> ContactAngles:
    counts = s.contact_series.angle_counts
    angles = ContactAngles().compute_counts(**{d: counts[d] for d in LOG_DEFINITIONS})
    return angles.compute_shell(s.shell[1])


CONTACT_ANGLES = Analysis(
    "contact_angles",
    _contact_angles,
    curves=lambda angles: {
        "contact_angle_edges": np.asarray(angles.edges, np.float64),
        **{f"contact_angle_{d}": np.asarray(getattr(angles, d)) for d in DEFINITIONS},
    },
    figures=(Plot("contact_angles.png", ContactAngles.plot),),
)


# --- separations and the last frame -------------------------------------------------------

MIN_SEPARATION = Analysis(
    "min_separation",
    lambda s: MinimumSeparation().compute(
        s.frames(subsample(s.F, s.params.min_separation_max_frames)), s.L
    ),
    summary=lambda minsep: {"min_separation": _entry(minsep.mean, minsep.error, "a")},
    converged=lambda minsep: {"min_separation": minsep.block.converged},
)


def _overlaps(s: Steady) -> tuple[float, float]:
    """Pairs with R < 2a per particle in the shell frames (schemes soft, none), with its error."""
    # counted frame by frame: the pairs themselves are not needed
    frames = s.each_frame(s.shell_indices)
    overlaps = np.array([len(neighbor_pairs(x, s.L, 2.0)[0]) for x in frames], np.int64)
    return 2.0 * overlaps.mean() / s.N, 2.0 * overlaps.std() / s.N / np.sqrt(len(overlaps))


OVERLAPS = Analysis(
    "overlaps",
    _overlaps,
    summary=lambda o: {"overlaps_per_particle": _entry(*o, "1 per frame")},
)


def _snapshot(s: Steady) -> dict:
    """The last frame, for figures made without the trajectory."""
    last = len(s.traj.step) - 1
    t = s.traj.read(last)
    return {
        "positions": (wrap(t.positions[-1], s.L) - 0.5 * s.L).astype(np.float32),
        "speed": np.linalg.norm(t.velocities[-1], axis=1).astype(np.float32),
        "time": float(t.time[-1]),
        "frame": last,
        "box_length": s.L,
    }


SNAPSHOT = Analysis(
    "snapshot",
    _snapshot,
    curves=lambda snap: {f"snapshot_{k}": np.asarray(v) for k, v in snap.items()},
)

ANALYSES = (
    MSD,
    VELOCITY,
    DISPLACEMENT_VELOCITY,
    STRESS,
    PAIR_DISTRIBUTION,
    OCCUPANCY,
    CONTACTS,
    CONTACT_ANGLES,
    MIN_SEPARATION,
    OVERLAPS,
    SNAPSHOT,
)


def collect(part: str, results: dict) -> dict:
    """One output part (``summary``, ``converged``, ``provenance`` or ``curves``) of every
    analysis in registry order, from ``results`` = {name: result}."""
    return {k: v for a in ANALYSES for k, v in getattr(a, part)(results[a.name]).items()}
