"""Contact statistics from the excluded-volume records (SPEC 5, 6; seed section 3).

A contact is a pair (i, j) resolved by excluded volume in a time step, with the angle Theta in
[0, pi/2] between the line of centres and the field: attractive if Theta < Theta_c, repulsive if
Theta >= Theta_c (Theta_c = 0.11 pi, seed; the boundary itself, of measure zero, counts as
repulsive). A pair recorded more than once in the same step (several excluded-volume iterations)
is one contact, classified by its first record.

Per step s of the steady state, n_tot(s), n_att(s), n_rep(s) count contact pairs; steps with no
record count as zeros. Reported: the means of these series (pairs per step) and the contacts per
particle, 2 n / N (each contact touches two particles: the mean number of contacts a particle is
in per step). The repulsive fraction is the ratio of means f = <n_rep> / <n_tot>; its error is the
delta-method error, the block-averaged standard error of u(s) = (n_rep(s) - f n_tot(s)) / <n_tot>.
All errors by Flyvbjerg–Petersen blocking of the per-step series.
"""

from __future__ import annotations

import copy

import numpy as np

from dipsim.analysis.blocking import BlockAverage
from dipsim.errors import InputError
from dipsim.trajectory import Contacts

THETA_C = 0.11 * np.pi


def is_attractive(theta, theta_c: float = THETA_C) -> np.ndarray:
    """True where a contact at angle theta is attractive (theta < theta_c)."""
    return np.asarray(theta) < theta_c


class ContactStatistics:
    """Total, attractive and repulsive contacts per step and per particle; repulsive fraction."""

    def __init__(self, theta_c: float = THETA_C, blocking: BlockAverage | None = None):
        if not 0.0 < theta_c < 0.5 * np.pi:
            raise InputError(f"theta_c = {theta_c}: must lie in (0, pi/2)")
        self.theta_c = float(theta_c)
        self.blocking = blocking or BlockAverage()

    def compute(
        self, contacts: Contacts, first_step: int, last_step: int, n_particles: int
    ) -> ContactStatistics:
        """Statistics over the steps first_step < s <= last_step (contacts of later frames)."""
        n_steps = int(last_step) - int(first_step)
        if n_steps < 2:
            raise InputError(f"steps ({first_step}, {last_step}]: need at least 2 steps")
        if n_particles < 2:
            raise InputError(f"n_particles = {n_particles}: need at least 2")
        total = np.zeros(n_steps)
        att = np.zeros(n_steps)
        step = np.asarray(contacts.step, np.int64)
        order = None  # trajectories hold the records in step order; others are sorted first
        if not _in_order(step, self.chunk_records):
            order = np.argsort(step, kind="stable")  # stable: first records stay first
            step = step[order]
        lo, hi = np.searchsorted(step, [first_step + 1, last_step + 1])
        for a, b in self._chunks(step, int(lo), int(hi)):
            rows = slice(a, b) if order is None else order[a:b]
            self._count(contacts, rows, step[a:b] - first_step - 1, n_particles, total, att)
        self.n_steps = n_steps
        self.n_contacts = int(total.sum())
        self.blocks = {
            name: copy.copy(self.blocking).compute(series)
            for name, series in (("total", total), ("attractive", att), ("repulsive", total - att))
        }
        self.per_step = {k: b.mean for k, b in self.blocks.items()}
        self.per_step_error = {k: b.error for k, b in self.blocks.items()}
        self.per_particle = {k: 2.0 * v / n_particles for k, v in self.per_step.items()}
        self.per_particle_error = {k: 2.0 * v / n_particles for k, v in self.per_step_error.items()}
        mean_total = self.per_step["total"]
        if mean_total > 0:
            self.repulsive_fraction = self.per_step["repulsive"] / mean_total
            u = (total - att - self.repulsive_fraction * total) / mean_total
            self.repulsive_fraction_error = copy.copy(self.blocking).compute(u).error
        else:
            self.repulsive_fraction = float("nan")
            self.repulsive_fraction_error = float("nan")
        return self

    # records per chunk (~60 bytes each of working memory): the counts are made a chunk of whole
    # steps at a time, so memory does not grow with the run (dense runs record ~10^3 per step)
    chunk_records = 4_000_000

    def _chunks(self, step, lo: int, hi: int):
        """[a, b) ranges of sorted records lo .. hi - 1, about chunk_records each, whole steps."""
        a = lo
        while a < hi:
            b = a + self.chunk_records
            if b >= hi:
                b = hi
            else:
                b = int(np.searchsorted(step, step[b], side="left"))  # back to a step's start
                if b <= a:  # one step holds more than chunk_records: take it whole
                    b = int(np.searchsorted(step, step[a], side="right"))
            yield a, b
            a = b

    def _count(self, contacts, rows, s, n_particles, total, att):
        """Add the records `rows` (whole steps; s their steps counted from 0) to the per-step
        counts: a pair recorded several times in one step counts once, classified by its first
        record."""
        i = np.asarray(contacts.i[rows], np.int64)
        j = np.asarray(contacts.j[rows], np.int64)
        key = (s * n_particles + np.minimum(i, j)) * n_particles + np.maximum(i, j)
        key, first = np.unique(key, return_index=True)
        s = key // (n_particles * n_particles)
        attractive = is_attractive(np.asarray(contacts.theta[rows])[first], self.theta_c)
        total += np.bincount(s, minlength=len(total))
        att += np.bincount(s[attractive], minlength=len(att))


def _in_order(step, chunk: int) -> bool:
    """Whether step is non-decreasing (checked chunk by chunk: no full-length temporaries)."""
    for a in range(0, max(len(step) - 1, 0), chunk):
        b = min(len(step), a + chunk + 1)
        if np.any(step[a + 1 : b] < step[a : b - 1]):
            return False
    return True
