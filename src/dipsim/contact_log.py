"""Compact contact records (trajectory schema 3): per step, how many contacts fall in each angle
class; per contact event, its pair, onset and end (docs/model.md, "Contacts").

A contact at step s is a pair (i, j) resolved by excluded volume in the step into s; a pair
recorded several times in one step is one contact, with the angle of its first record. What the
contact analyses need, stored without the per-step pair and separation (schema 1 kept 32 bytes
per contact per step, schema 2 a byte):

- ``count[s]``: the contacts at each step;
- the angle classes of each step's contacts as a sparse histogram: the step's nonempty classes
  in increasing order (``classes``, uint8; how many: ``class_count[s]``) and the contacts in each
  (``multiplicity``). Class k: Theta in [k, k + 1) x ANGLE_BIN (ANGLE_BIN = pi/200, 100 classes
  over [0, pi/2]). At most 100 entries per step (~500 B) whatever the number of contacts, and
  one per contact when they are few. "Theta < Theta_c" is "class < k" exactly when Theta_c =
  k pi/200 (0.11 pi: k = 22), so per-step counts at any such Theta_c, and the time-weighted
  P(Theta) at that resolution, are the numbers schemas 1 and 2 give;
- events: a contact *starts* at step s when the pair is in contact at s and not at s - 1, and
  *ends* at s when it is in contact at s and not at s + 1; each with the pair, the step, Theta
  and R (before correction) in float64, as schema 1 has them.

:class:`ContactTracker` turns the excluded-volume records of consecutive steps into this form;
it carries the last step's contacts over (its ``state()`` goes into a checkpoint), so a run
written in pieces gives the same log as one written at once. Schema-1 files are read through
the same tracker, schema-2 files (one class per contact) through :func:`sparse_histogram`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

ANGLE_BINS = 100
ANGLE_BIN = np.pi / (2 * ANGLE_BINS)
_EDGE_FRACTIONS = np.arange(ANGLE_BINS + 1) / (2 * ANGLE_BINS)  # edge k = (k / 200) pi
ANGLE_EDGES = _EDGE_FRACTIONS * np.pi
CONTACT_FIELDS = ("step", "i", "j", "R", "theta")
CONTACT_DTYPES = (np.int64, np.uint32, np.uint32, np.float64, np.float64)


def angle_bin(theta: np.ndarray) -> np.ndarray:
    """The class k of each angle: ANGLE_EDGES[k] <= theta < ANGLE_EDGES[k + 1] (pi/2: the last).
    k from theta / ANGLE_BIN, then set against the edges themselves (the quotient may round
    across an edge): the bisection's answer, ~6x faster."""
    theta = np.asarray(theta, np.float64)
    k = np.clip(np.floor(theta * (1.0 / ANGLE_BIN)), 0, ANGLE_BINS - 1)
    k = np.nan_to_num(k, nan=ANGLE_BINS - 1).astype(np.int64)  # NaN sorts last, as bisected
    k -= (theta < ANGLE_EDGES[k]) & (k > 0)
    k += (theta >= ANGLE_EDGES[k + 1]) & (k < ANGLE_BINS - 1)
    return k.astype(np.uint8)


def bin_of_threshold(theta_c: float) -> int | None:
    """k with theta_c == ANGLE_EDGES[k] bitwise (theta_c = (k/200) pi), or None."""
    k = int(round(theta_c / ANGLE_BIN))
    return k if 0 < k < ANGLE_BINS and ANGLE_EDGES[k] == theta_c else None


@dataclass(frozen=True)
class Contacts:
    """A table of contacts: step, pair (i, j), R (units a, before correction) and Theta in
    [0, pi/2]. The excluded-volume records of steps, and the onsets and ends of a log."""

    step: np.ndarray = field(default_factory=lambda: np.empty(0, np.int64))
    i: np.ndarray = field(default_factory=lambda: np.empty(0, np.uint32))
    j: np.ndarray = field(default_factory=lambda: np.empty(0, np.uint32))
    R: np.ndarray = field(default_factory=lambda: np.empty(0, np.float64))
    theta: np.ndarray = field(default_factory=lambda: np.empty(0, np.float64))

    def __len__(self) -> int:
        return len(self.step)

    def in_steps(self, first_step: int, last_step: int) -> Contacts:
        """The rows with first_step < step <= last_step."""
        mine = (self.step > first_step) & (self.step <= last_step)
        return Contacts(*(getattr(self, k)[mine] for k in CONTACT_FIELDS))

    @staticmethod
    def concatenate(parts: list[Contacts]) -> Contacts:
        return Contacts(
            *(
                np.concatenate([getattr(p, k) for p in parts] or [np.empty(0, t)]).astype(t)
                for k, t in zip(CONTACT_FIELDS, CONTACT_DTYPES, strict=True)
            )
        )


# contacts made a histogram at a time (sparse_histogram): ~24 B of working arrays each, so a
# schema-2 chunk of dense steps (~10^3 contacts per step) is read in ~100 MB
HISTOGRAM_RECORDS = 4_000_000


def sparse_histogram(count, bins):
    """Per-step contact counts ``count`` and the class of each contact ``bins`` (steps in order)
    -> per step its nonempty classes in increasing order with their contact counts:
    (class_count (len(count),) uint8, classes uint8, multiplicity uint32). HISTOGRAM_RECORDS
    contacts at a time, whole steps."""
    count = np.asarray(count, np.int64)
    offsets = np.concatenate([[0], np.cumsum(count)])
    parts, s0 = [], 0
    while s0 < len(count):
        s1 = int(np.searchsorted(offsets, offsets[s0] + HISTOGRAM_RECORDS, side="right")) - 1
        s1 = min(len(count), max(s1, s0 + 1))
        step = np.repeat(np.arange(s1 - s0, dtype=np.int64), count[s0:s1])
        mine = np.asarray(bins[offsets[s0] : offsets[s1]], np.int64)
        key, multiplicity = np.unique(step * ANGLE_BINS + mine, return_counts=True)
        parts.append(
            (
                np.bincount(key // ANGLE_BINS, minlength=s1 - s0).astype(np.uint8),
                (key % ANGLE_BINS).astype(np.uint8),
                multiplicity.astype(np.uint32),
            )
        )
        s0 = s1
    dtypes = (np.uint8, np.uint8, np.uint32)
    return tuple(
        np.concatenate([p[k] for p in parts]) if parts else np.empty(0, t)
        for k, t in enumerate(dtypes)
    )


def _empty(dtype):
    return field(default_factory=lambda: np.empty(0, dtype))


@dataclass(frozen=True)
class ContactLog:
    """Contacts of the steps first_step + 1 .. first_step + len(count) (see the module doc)."""

    first_step: int = 0
    count: np.ndarray = _empty(np.int64)
    class_count: np.ndarray | None = None  # per step; None: zeros (no contacts)
    classes: np.ndarray = _empty(np.uint8)
    multiplicity: np.ndarray = _empty(np.uint32)
    onsets: Contacts = field(default_factory=Contacts)
    ends: Contacts = field(default_factory=Contacts)

    def __post_init__(self):
        if self.class_count is None:
            object.__setattr__(self, "class_count", np.zeros(len(self.count), np.uint8))

    @property
    def last_step(self) -> int:
        return self.first_step + len(self.count)

    @staticmethod
    def of_records(n_particles: int, first_step: int, last_step: int, step, i, j, theta, R=None):
        """The log of raw excluded-volume records of the steps (first_step, last_step]."""
        tracker = ContactTracker(n_particles)
        tracker.step = int(first_step)
        R = np.full(len(step), np.nan) if R is None else R
        t = tracker.add(last_step, step, i, j, theta, R)
        return ContactLog(int(first_step), t.count, *t.histogram, t.onsets, t.ends)

    def offsets(self) -> np.ndarray:
        """Where each step's classes start in ``classes`` (len(count) + 1 entries)."""
        return np.concatenate([[0], np.cumsum(self.class_count, dtype=np.int64)])

    def in_steps(self, first_step: int, last_step: int) -> ContactLog:
        """The log of the steps first_step < s <= last_step (within this log's)."""
        a = min(max(first_step, self.first_step), self.last_step) - self.first_step
        b = min(max(last_step, self.first_step), self.last_step) - self.first_step
        offsets = self.offsets()
        lo, hi = offsets[a], offsets[max(a, b)]
        return ContactLog(
            self.first_step + a,
            self.count[a:b],
            self.class_count[a:b],
            self.classes[lo:hi],
            self.multiplicity[lo:hi],
            self.onsets.in_steps(first_step, last_step),
            self.ends.in_steps(first_step, last_step),
        )

    def angle_counts(self) -> np.ndarray:
        """Contacts per angle class over all the log's steps (ANGLE_BINS,), every step counted."""
        return np.bincount(self.classes, self.multiplicity, minlength=ANGLE_BINS).astype(np.int64)

    def below(self, k: int) -> np.ndarray:
        """Contacts with class < k (Theta < k pi/200) at each step (len(count),)."""
        below = np.where(self.classes < k, self.multiplicity, 0).astype(np.int64)
        return np.diff(np.concatenate([[0], np.cumsum(below)])[self.offsets()])


def _in_sorted(query: np.ndarray, values: np.ndarray) -> np.ndarray:
    """query[k] in values, for values sorted ascending (np.isin's answer; a binary search, ~10x
    faster than np.isin on the ~10^4 keys of ten dense steps)."""
    if len(values) == 0:
        return np.zeros(len(query), bool)
    at = np.minimum(np.searchsorted(values, query), len(values) - 1)
    return values[at] == query


@dataclass(frozen=True)
class TrackedSteps:
    """What :meth:`ContactTracker.add` made of some steps: the contacts per step, the sparse
    histogram of their classes (class_count, classes, multiplicity) and the events."""

    count: np.ndarray
    histogram: tuple[np.ndarray, np.ndarray, np.ndarray]
    onsets: Contacts
    ends: Contacts


class ContactTracker:
    """Excluded-volume records of consecutive steps -> per-step angle classes and events."""

    def __init__(self, n_particles: int, state: dict | None = None):
        self.n = int(n_particles)
        state = state or {}
        self.step = int(state.get("contact_state_step", 0))
        self._pairs = np.asarray(state.get("contact_state_pairs", np.empty(0, np.int64)), np.int64)
        self._theta = np.asarray(state.get("contact_state_theta", np.empty(0)), np.float64)
        self._R = np.asarray(state.get("contact_state_R", np.empty(0)), np.float64)
        order = np.argsort(self._pairs, kind="stable")  # `add` keeps them sorted
        self._pairs, self._theta, self._R = self._pairs[order], self._theta[order], self._R[order]

    def state(self) -> dict[str, np.ndarray]:
        """The last step and its contacts: all a later ``ContactTracker`` needs to go on."""
        return {
            "contact_state_step": np.array(self.step, np.int64),
            "contact_state_pairs": self._pairs,
            "contact_state_theta": self._theta,
            "contact_state_R": self._R,
        }

    def add(self, last_step: int, step, i, j, theta, R) -> TrackedSteps:
        """Records of the steps self.step + 1 .. last_step (any order; steps without a record
        have no contact) -> their counts, classes and events. Contacts still on at last_step
        end in a later call."""
        n, s0, S = self.n, self.step, int(last_step) - self.step
        step = np.asarray(step, np.int64)
        if S < 0 or (len(step) and (step.min() <= s0 or step.max() > last_step)):
            raise ValueError(f"contact records outside the steps ({s0}, {last_step}]")
        i, j = np.asarray(i, np.int64), np.asarray(j, np.int64)
        pair = np.minimum(i, j) * n + np.maximum(i, j)
        nn = n * n
        key = (step - s0) * nn + pair
        # the excluded volume hands its records over sorted by (step, i, j), already unique
        if len(key) > 1 and not np.all(key[1:] > key[:-1]):
            key, first = np.unique(key, return_index=True)
        else:
            first = np.arange(len(key))
        theta_k, R_k = np.asarray(theta, np.float64)[first], np.asarray(R, np.float64)[first]
        # the previous step's contacts at offset 0 (sorted, < nn), then these (offsets
        # 1 .. S, sorted by np.unique): all sorted, as `_in_sorted` needs
        every = np.concatenate([self._pairs, key])
        thetas, Rs = np.concatenate([self._theta, theta_k]), np.concatenate([self._R, R_k])
        offset, pairs = every // nn, every % nn
        before = _in_sorted(every - nn, every)  # in contact at the step before
        after = _in_sorted(every + nn, every)
        new = (offset > 0) & ~before
        over = (offset < S) & ~after  # the last step's contacts may go on
        count = np.bincount(key // nn, minlength=S + 1)[1:].astype(np.int64)
        tracked = TrackedSteps(
            count=count,
            histogram=sparse_histogram(count, angle_bin(theta_k)),  # key: in step order
            onsets=self._events(s0, offset, pairs, thetas, Rs, new),
            ends=self._events(s0, offset, pairs, thetas, Rs, over),
        )
        last = offset == S  # the contacts of last_step (S = 0: the previous ones, unchanged)
        self.step = int(last_step)
        self._pairs, self._theta, self._R = pairs[last], thetas[last], Rs[last]
        return tracked

    def _events(self, s0, offset, pairs, thetas, Rs, where) -> Contacts:
        p = pairs[where]
        return Contacts(
            step=(s0 + offset[where]).astype(np.int64),
            i=(p // self.n).astype(np.uint32),
            j=(p % self.n).astype(np.uint32),
            theta=thetas[where],
            R=Rs[where],
        )
