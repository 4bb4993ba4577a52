"""The registry of analyses: what each entry declares reaches the summary and the curves, and
no two entries write the same key (one would silently replace the other's)."""

from collections import Counter

import numpy as np
import pytest

from dipsim.analysis.curves import curve_arrays
from dipsim.analysis.registry import ANALYSES
from dipsim.analysis.summary import summarize
from dipsim.analysis.synthetic import ou_frames
from dipsim.trajectory import TrajectoryWriter, read_trajectory

L = 10.0
PARTS = ("summary", "converged", "provenance", "curves")


@pytest.fixture(scope="module")
def analysed(tmp_path_factory):
    """summarize of a small synthetic run with contacts: (summary, results, curves)."""
    path = tmp_path_factory.mktemp("registry") / "trajectory.gsd"
    with TrajectoryWriter(path, L, {"t_discard": 1.0}) as w:
        for frame in ou_frames(40, 400, L, every=5, dt=0.01, contact_rate=3.0, seed=2):
            w.append(frame)
    summary, results = summarize(read_trajectory(path))
    return summary, results, curve_arrays(results)


def declared(part: str, results) -> list[dict]:
    return [getattr(a, part)(results[a.name]) for a in ANALYSES]


@pytest.mark.parametrize("part", PARTS)
def test_no_two_entries_write_the_same_key(analysed, part):
    _, results, _ = analysed
    counts = Counter(k for keys in declared(part, results) for k in keys)
    assert not [k for k, n in counts.items() if n > 1]


def test_each_entrys_keys_reach_the_outputs_and_nothing_else_does(analysed):
    summary, results, curves = analysed
    written = {
        "summary": summary,
        "converged": summary["blocking_converged"],
        "provenance": summary["provenance"]["analysis"],
        "curves": curves,
    }
    for part, target in written.items():
        for analysis, entries in zip(ANALYSES, declared(part, results), strict=True):
            for key, value in entries.items():
                assert key in target, (analysis.name, part, key)
                if part == "curves":
                    assert np.array_equal(target[key], value, equal_nan=True), (analysis.name, key)
                else:
                    assert target[key] == value, (analysis.name, part, key)
    # the summary's top level is the entries' keys, the flags and the provenance only
    declared_keys = {k for entries in declared("summary", results) for k in entries}
    assert set(summary) == declared_keys | {"blocking_converged", "provenance"}
    assert set(summary["blocking_converged"]) == {
        k for entries in declared("converged", results) for k in entries
    }
    assert set(curves) == {k for entries in declared("curves", results) for k in entries}


def test_names_and_figures_are_distinct():
    assert len({a.name for a in ANALYSES}) == len(ANALYSES)
    images = [p.image for a in ANALYSES for p in a.figures]
    assert len(set(images)) == len(images)
