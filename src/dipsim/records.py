"""The data records passed between the engine, the trajectory files and the analyses (no I/O).

- :class:`FrameData`: one trajectory frame as the engine hands it to the writer;
- :class:`Trajectory`: a run read back (the contacts as a :class:`~dipsim.contact_log.ContactLog`).

Contact tables (:class:`~dipsim.contact_log.Contacts`) and logs live in `contact_log`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from dipsim.contact_log import ContactLog, Contacts


@dataclass(frozen=True)
class FrameData:
    """One trajectory frame. Positions unwrapped, float64, units a; velocities units U0."""

    step: int
    time: float
    positions: np.ndarray
    velocities: np.ndarray
    min_separation: float
    ev_iterations: int = 0
    steps_covered: int = 0
    contacts: Contacts = field(default_factory=Contacts)
    displacement_sq: np.ndarray = field(default_factory=lambda: np.zeros(3))
    contact_moment: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    particle_stress: np.ndarray | None = (
        None  # (3, 3, 3) particle_stress.MOMENT_CONTRIBUTIONS, or none
    )


# the arrays of a Trajectory with one row per frame
_PER_FRAME = ("step", "time", "positions", "velocities", "min_separation", "ev_iterations")
_PER_FRAME = (*_PER_FRAME, "steps_covered")
# None in older schemas
_OPTIONAL_PER_FRAME = ("displacement_sq", "contact_moment", "particle_stress")


@dataclass(frozen=True)
class Trajectory:
    """A whole run read back: float64 arrays, positions unwrapped (F, N, 3)."""

    step: np.ndarray
    time: np.ndarray
    box_length: float
    positions: np.ndarray
    velocities: np.ndarray
    min_separation: np.ndarray
    ev_iterations: np.ndarray
    steps_covered: np.ndarray
    contacts: ContactLog
    metadata: dict
    displacement_sq: np.ndarray | None = None  # (F, 3); None in schema 1
    contact_moment: np.ndarray | None = None  # (F, 3, 3); None before schema 3
    # (F, 3, 3, 3) by particle_stress.MOMENT_CONTRIBUTIONS, NaN where not evaluated; None
    # before schema 4
    particle_stress: np.ndarray | None = None

    @property
    def t_discard(self) -> float:
        return float(self.metadata.get("t_discard", 0.0))

    @property
    def n_particles(self) -> int:
        return self.positions.shape[1]

    def read(self, start: int = 0, stop: int | None = None) -> Trajectory:
        """Frames [start, stop) with the contacts of the steps they cover, as
        :meth:`dipsim.trajectory.TrajectoryReader.read` gives them from the file."""
        k = range(len(self.step))[start:stop]
        a, b = k.start, max(k.start, k.stop)
        first = int(self.step[a] - self.steps_covered[a]) if b > a else self.contacts.first_step
        last = int(self.step[b - 1]) if b > a else first
        optional = {
            name: None if getattr(self, name) is None else getattr(self, name)[a:b]
            for name in _OPTIONAL_PER_FRAME
        }
        return dataclasses.replace(
            self,
            **{name: getattr(self, name)[a:b] for name in _PER_FRAME},
            **optional,
            contacts=self.contacts.in_steps(first, last),
        )
