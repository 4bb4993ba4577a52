"""dipsim.sweep.cluster: the size of a local cluster; the steady heap of its workers."""

import os
import subprocess
import sys

import pytest

import dipsim.sweep.cluster
from dipsim.sweep.cluster import local_workers


def test_a_local_cluster_has_a_worker_per_threads_cores_at_most_one_per_point(monkeypatch):
    monkeypatch.setattr(dipsim.sweep.cluster, "local_cores", lambda: 16)
    assert [local_workers(13, t) for t in (1, 2, 3, 16, 32)] == [13, 8, 5, 1, 1]
    assert local_workers(1, 1) == 1


HEAP_PROBE = """
import resource, sys
import numpy as np
from dipsim.sweep.cluster import steady_heap
fixed = sys.argv[1] == "steady" and steady_heap()
np.ones(1 << 17)  # 1 MiB: once, so that the heap has grown to it
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(200):
    np.ones(1 << 17)  # allocated, written, freed: a step's temporary array
print(fixed, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc malloc")
def test_a_steady_heap_stops_the_page_faults_of_dasks_malloc_setting():
    """Under dask's MALLOC_TRIM_THRESHOLD_=65536 every freed 1 MiB array is unmapped and its
    256 pages fault in again when the next is written; after steady_heap() they stay mapped."""
    env = {**os.environ, "MALLOC_TRIM_THRESHOLD_": "65536"}
    faults = {}
    for mode in ("dask", "steady"):
        out = subprocess.run(
            [sys.executable, "-c", HEAP_PROBE, mode], env=env, capture_output=True, text=True
        )
        assert out.returncode == 0, out.stderr
        fixed, faults[mode] = out.stdout.split()
        assert fixed == str(mode == "steady")
    assert int(faults["dask"]) >= 200 * 256  # a fault per page of every array
    assert int(faults["steady"]) < 200  # not one per array
