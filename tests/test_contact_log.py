"""ContactTracker against a brute-force oracle (Python sets, step by step); pieces and a
checkpointed state give the same log as one call; angle classes at their edges."""

from collections import Counter

import numpy as np
import pytest

from dipsim.contact_log import (
    ANGLE_BINS,
    ANGLE_EDGES,
    CONTACT_DTYPES,
    CONTACT_FIELDS,
    Contacts,
    ContactTracker,
    angle_bin,
    bin_of_threshold,
    sparse_histogram,
)

N = 12


def _records(rng, n_steps):
    """Records of steps 1..n_steps: persistent pairs, pairs given as (j, i) too, duplicates."""
    on, out = {}, []
    for s in range(1, n_steps + 1):
        on = {p: v for p, v in on.items() if rng.random() < 0.75}
        for _ in range(int(rng.integers(0, 3))):
            a, b = rng.choice(N, 2, replace=False)
            on.setdefault(tuple(sorted((int(a), int(b)))), None)
        for a, b in on:
            for _ in range(int(rng.integers(1, 3))):  # recorded once or twice
                flip = rng.random() < 0.5
                out.append((s, b if flip else a, a if flip else b, rng.uniform(0, np.pi / 2)))
    s, i, j, theta = (np.array(c) for c in zip(*out, strict=True))
    return s, i, j, theta, rng.uniform(1.99, 2.005, len(s))


def _brute(records, n_steps):
    """Per step: {pair: (theta, R) of its first record}; then counts, bins, onsets, ends."""
    s, i, j, theta, R = records
    steps = [{} for _ in range(n_steps + 2)]
    for k in range(len(s)):
        steps[s[k]].setdefault((min(i[k], j[k]), max(i[k], j[k])), (theta[k], R[k]))
    count = [len(steps[t]) for t in range(1, n_steps + 1)]
    # per step its classes and how many contacts each holds, in class order
    histogram = [
        sorted(Counter(int(angle_bin(steps[t][p][0])) for p in steps[t]).items())
        for t in range(1, n_steps + 1)
    ]
    bins = (
        [len(h) for h in histogram],
        [k for h in histogram for k, _ in h],
        [m for h in histogram for _, m in h],
    )
    onsets = sorted(
        (t, *p) for t in range(1, n_steps + 1) for p in steps[t] if p not in steps[t - 1]
    )
    ends = sorted((t, *p) for t in range(1, n_steps) for p in steps[t] if p not in steps[t + 1])
    return count, bins, onsets, ends, steps


def _triples(events: Contacts):
    return sorted(zip(events.step.tolist(), events.i.tolist(), events.j.tolist(), strict=True))


def _as_excluded_volume_gives(records):
    """One record per pair and step, i < j, in (step, i, j) order: what the excluded volume
    hands over (the tracker takes them without sorting)."""
    s, i, j, theta, R = records
    key = s * N * N + np.minimum(i, j) * N + np.maximum(i, j)
    _, first = np.unique(key, return_index=True)  # in key order, the first record of each
    return s[first], np.minimum(i, j)[first], np.maximum(i, j)[first], theta[first], R[first]


@pytest.mark.parametrize("order", ["any", "excluded volume"])
def test_tracker_equals_the_brute_force_oracle(rng, order):
    records = _records(rng, 60)
    if order == "excluded volume":
        records = _as_excluded_volume_gives(records)
    t = ContactTracker(N).add(60, *records[:3], *records[3:])
    count, bins, onsets, ends, steps = _brute(records, 60)
    np.testing.assert_array_equal(t.count, count)
    for got, want in zip(t.histogram, bins, strict=True):
        np.testing.assert_array_equal(got, want)
    assert _triples(t.onsets) == onsets and _triples(t.ends) == ends  # the last step's go on
    for events in (t.onsets, t.ends):  # each event carries its step's first record
        for k in range(len(events)):
            pair = (events.i[k], events.j[k])
            assert (events.theta[k], events.R[k]) == steps[events.step[k]][pair]
    assert len(onsets) > 10 and len(ends) > 10


@pytest.mark.parametrize("cuts", [[60], [1, 60], [7, 8, 30, 59, 60], list(range(1, 61))])
def test_pieces_and_a_restored_state_give_the_same_log(rng, cuts):
    s, i, j, theta, R = _records(rng, 60)
    whole = ContactTracker(N).add(60, s, i, j, theta, R)
    tracker, parts, lo = ContactTracker(N), [], 0
    for hi in cuts:
        mine = (s > lo) & (s <= hi)
        parts.append(tracker.add(hi, s[mine], i[mine], j[mine], theta[mine], R[mine]))
        tracker = ContactTracker(N, tracker.state())  # as after a checkpoint
        lo = hi
    np.testing.assert_array_equal(np.concatenate([p.count for p in parts]), whole.count)
    for k in range(3):  # class_count, classes, multiplicity
        got = np.concatenate([p.histogram[k] for p in parts])
        np.testing.assert_array_equal(got, whole.histogram[k])
    for kind in ("onsets", "ends"):
        got = Contacts.concatenate([getattr(p, kind) for p in parts])
        want = getattr(whole, kind)
        assert _triples(got) == _triples(want)
        np.testing.assert_array_equal(np.sort(got.theta), np.sort(want.theta))


def test_a_state_in_any_order_gives_the_same_log(rng):
    """The tracker searches its carried-over contacts as a sorted array: a state written in
    another order (shuffled here, its theta and R with it) must give the same events."""
    s, i, j, theta, R = _records(rng, 40)
    first = ContactTracker(N)
    first.add(20, s[s <= 20], i[s <= 20], j[s <= 20], theta[s <= 20], R[s <= 20])
    state = first.state()
    assert len(state["contact_state_pairs"]) > 2
    shuffled = dict(state)
    order = rng.permutation(len(state["contact_state_pairs"]))
    for key in ("contact_state_pairs", "contact_state_theta", "contact_state_R"):
        shuffled[key] = state[key][order]
    late = s > 20
    want = ContactTracker(N, state).add(40, s[late], i[late], j[late], theta[late], R[late])
    got = ContactTracker(N, shuffled).add(40, s[late], i[late], j[late], theta[late], R[late])
    for kind in ("onsets", "ends"):
        a, b = getattr(got, kind), getattr(want, kind)
        assert _triples(a) == _triples(b)
        np.testing.assert_array_equal(a.theta, b.theta)
        np.testing.assert_array_equal(a.R, b.R)


def test_records_outside_the_steps_are_refused():
    tracker = ContactTracker(N)
    tracker.step = 10
    with pytest.raises(ValueError, match="outside the steps"):
        tracker.add(20, [10], [0], [1], [0.1], [2.0])
    with pytest.raises(ValueError, match="outside the steps"):
        tracker.add(20, [21], [0], [1], [0.1], [2.0])


def test_angle_classes_at_their_edges():
    below = np.nextafter(ANGLE_EDGES[1:-1], 0)
    np.testing.assert_array_equal(angle_bin(ANGLE_EDGES[1:-1]), np.arange(1, ANGLE_BINS))
    np.testing.assert_array_equal(angle_bin(below), np.arange(0, ANGLE_BINS - 1))
    assert angle_bin([0.0, np.pi / 2]).tolist() == [0, ANGLE_BINS - 1]
    assert bin_of_threshold(0.11 * np.pi) == 22 and bin_of_threshold(0.2 * np.pi) == 40
    assert bin_of_threshold(0.11 * np.pi + 1e-15) is None


def test_contacts_concatenate_field_by_field():
    a = Contacts(
        np.array([1]),
        np.array([0], np.uint32),
        np.array([1], np.uint32),
        np.array([2.0]),
        np.array([0.1]),
    )
    b = Contacts(
        np.array([2, 3]),
        np.array([2, 3], np.uint32),
        np.array([4, 5], np.uint32),
        np.array([1.9, 2.0]),
        np.array([0.2, 0.3]),
    )
    c = Contacts.concatenate([a, b])
    assert len(c) == 3 and c.step.tolist() == [1, 2, 3] and c.j.tolist() == [1, 4, 5]
    assert len(Contacts.concatenate([])) == 0
    # dtypes are the table's whatever the parts hold (a log is built from int64 indices)
    d = Contacts.concatenate(
        [Contacts(*(np.asarray(getattr(a, k), np.float64) for k in CONTACT_FIELDS))]
    )
    assert [getattr(d, k).dtype for k in CONTACT_FIELDS] == [np.dtype(t) for t in CONTACT_DTYPES]


@pytest.mark.parametrize("records", [1, 3, 17, 10**6])
def test_the_histogram_is_made_in_pieces_of_whole_steps(rng, records, monkeypatch):
    """sparse_histogram against the per-step Counter of classes, for any piece size (a step
    with more contacts than a piece is a piece of its own): bounded working memory on dense
    schema-2 chunks, the same histogram."""
    import dipsim.contact_log

    count = rng.integers(0, 9, 50)
    count[[3, 4, 20]] = 0  # steps without contacts
    bins = rng.integers(0, ANGLE_BINS, count.sum()).astype(np.uint8)
    monkeypatch.setattr(dipsim.contact_log, "HISTOGRAM_RECORDS", records)
    class_count, classes, multiplicity = sparse_histogram(count, bins)
    offsets = np.concatenate([[0], np.cumsum(count)])
    lo = 0
    for s in range(len(count)):
        want = sorted(Counter(bins[offsets[s] : offsets[s + 1]].tolist()).items())
        got = list(
            zip(
                classes[lo : lo + class_count[s]].tolist(),
                multiplicity[lo : lo + class_count[s]].tolist(),
                strict=True,
            )
        )
        assert got == want, s
        lo += class_count[s]
    assert lo == len(classes) and multiplicity.sum() == count.sum()
