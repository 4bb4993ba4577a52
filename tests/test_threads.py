"""Thread count of the numba kernels: capped at the cores numba started with."""

import numba

from dipsim.threads import use_threads


def test_requests_are_capped_and_applied():
    top = numba.config.NUMBA_NUM_THREADS
    assert use_threads(10 * top) == top
    assert numba.get_num_threads() == top
    assert use_threads(1) == 1
    assert numba.get_num_threads() == 1
    assert use_threads(0) == 1  # at least one thread
